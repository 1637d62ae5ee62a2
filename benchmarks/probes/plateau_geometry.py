"""Are the variations a fine-tuned policy never solves the ones farthest from the demonstrations?

    python benchmarks/probes/plateau_geometry.py [--records benchmarks/mw-ft-groups/plateau_variations.jsonl]
        [--demo-variations 10] [--out benchmarks/mw-ft-groups/plateau_geometry.md]

Reads the failed variations of each run from ``plateau_variations.py``'s records, takes the variations that
every run of a task fails, and compares their initial observations with the demonstrations' (the suites'
demos start from variations 0 .. demo_variations - 1). Each object or goal position coordinate that varies
across the task's 50 variations (by more than 1 mm) is standardised over the 50; a variation's distance to
the demos is the Euclidean distance, in those units, to the nearest demo start. Reports the mean distance
of the failed and the solved non-demo variations, and the mean standardised value of each of those coordinates (named by
Meta-World's observation layout) on each side. No policy runs: 50 resets per task. Issue #16; notes in
``benchmarks/mw-ft-groups/notes.md``.
"""

from __future__ import annotations

import argparse
import json
import platform
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np

import pfrl_gym  # noqa: F401  (registers the envs)
from pfrl_gym.envs.metaworld import NUM_VARIATIONS

#: Meta-World v3's 39 observation numbers: hand, gripper, two objects (position, quaternion), the same 18 of the
#: previous frame, goal
OBSERVATION_NAMES = (
    ["hand_x", "hand_y", "hand_z", "gripper"]
    + [f"obj1_{a}" for a in ("x", "y", "z", "qw", "qx", "qy", "qz")]
    + [f"obj2_{a}" for a in ("x", "y", "z", "qw", "qx", "qy", "qz")]
    + [f"prev_{n}" for n in ["hand_x", "hand_y", "hand_z", "gripper"]]
    + [f"prev_obj1_{a}" for a in ("x", "y", "z", "qw", "qx", "qy", "qz")]
    + [f"prev_obj2_{a}" for a in ("x", "y", "z", "qw", "qx", "qy", "qz")]
    + ["goal_x", "goal_y", "goal_z"]
)


def start_observations(env_id: str) -> np.ndarray:
    """``(50, 39)`` first observations of the task's variations (``reset(seed=v)`` is variation ``v``)."""
    env = gym.make(env_id)
    try:
        return np.array([env.reset(seed=v)[0] for v in range(NUM_VARIATIONS)], dtype=np.float64)
    finally:
        env.close()


def geometry(env_id: str, failed: set[int], demo_variations: int) -> dict[str, object]:
    """Distances to the nearest demo start, and standardised varying dims, of failed vs solved variations."""
    observations = start_observations(env_id)
    spread = observations.std(axis=0) > 1e-3  # placements differ by centimetres; solver noise is far below 1 mm
    placement = np.array(
        [
            name.startswith(("obj1_", "obj2_", "goal_")) and name.split("_")[-1] in ("x", "y", "z")
            for name in OBSERVATION_NAMES
        ]
    )
    dims = np.flatnonzero(spread & placement)
    z = (observations[:, dims] - observations[:, dims].mean(axis=0)) / observations[:, dims].std(axis=0)
    distance = np.array([np.linalg.norm(z[:demo_variations] - z[v], axis=1).min() for v in range(NUM_VARIATIONS)])
    held = np.arange(demo_variations, NUM_VARIATIONS)
    low, high = z[:demo_variations].min(axis=0), z[:demo_variations].max(axis=0)
    outside = (z[held] < low) | (z[held] > high)  # (held, dims): beyond the demos' span on that coordinate
    is_failed = np.array([v in failed for v in range(NUM_VARIATIONS)])
    farthest = held[np.argsort(-distance[held])][: max(1, int(is_failed[held].sum()))]
    return {
        "env": env_id,
        "failed": sorted(failed),
        "failed_in_demos": int(is_failed[:demo_variations].sum()),
        "distance_failed": float(distance[held][is_failed[held]].mean()) if is_failed[held].any() else float("nan"),
        "distance_solved": float(distance[held][~is_failed[held]].mean()),
        "farthest_failed": int(is_failed[farthest].sum()),
        "farthest": len(farthest),
        "outside_demo_range": {
            OBSERVATION_NAMES[d]: (
                float(outside[is_failed[held], k].mean()),
                float(outside[~is_failed[held], k].mean()),
            )
            for k, d in enumerate(dims)
        },
        "dims": {
            OBSERVATION_NAMES[d]: (float(z[is_failed, k].mean()), float(z[~is_failed, k].mean()))
            for k, d in enumerate(dims)
        },
    }


def markdown(results: list[dict[str, object]], command: str, demo_variations: int) -> str:
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True).stdout.strip()
    lines = [
        "# Where the plateau's variations lie: distance to the demonstrations",
        "",
        f"Command: `{command}` (commit {commit}, {platform.machine()} {platform.system()}, "
        f"Python {platform.python_version()}). Failed = failed by every run of the task in the records; "
        f"demos start from variations 0-{demo_variations - 1}; distances in units of each placement "
        "coordinate's std over the 50 variations.",
        "",
        "| task | failed (all runs) | of them demo variations | distance to nearest demo, failed | same, solved "
        "| failed among the farthest k (k = failed) |",
        "|---|---|---:|---:|---:|---:|",
    ]
    for r in results:
        lines.append(
            f"| {_task(r)} | {len(r['failed'])} | {r['failed_in_demos']} "
            f"| {r['distance_failed']:.2f} | {r['distance_solved']:.2f} | {r['farthest_failed']} of {r['farthest']} |"
        )
    sections = (
        (
            "Mean standardised start value of each varying placement coordinate, failed / solved variations:",
            "dims",
            "+.2f",
        ),
        (
            "Share of non-demo variations whose start lies beyond the demos' span on a coordinate, failed / solved:",
            "outside_demo_range",
            ".2f",
        ),
    )
    for title, key, number in sections:
        lines += ["", title, ""]
        for r in results:
            values = ", ".join(f"{name} {f:{number}} / {s:{number}}" for name, (f, s) in r[key].items())
            lines.append(f"- {_task(r)}: {values}")
    return "\n".join(lines) + "\n"


def _task(result: dict[str, object]) -> str:
    """The task's short name (``box-close-v3``) in the tables."""
    return str(result["env"]).split("MetaWorld-")[-1]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--records", type=Path, default=Path("benchmarks/mw-ft-groups/plateau_variations.jsonl"))
    parser.add_argument("--demo-variations", type=int, default=10)
    parser.add_argument("--out", type=Path, default=Path("benchmarks/mw-ft-groups/plateau_geometry.md"))
    args = parser.parse_args()
    records = [json.loads(line) for line in args.records.read_text().splitlines() if line.strip()]
    results = []
    for env_id in dict.fromkeys(r["env"] for r in records):
        failed = set.intersection(*[set(r["failed"]) for r in records if r["env"] == env_id])
        results.append(geometry(env_id, failed, args.demo_variations))
    command = "python " + " ".join(sys.argv)
    args.out.write_text(markdown(results, command, args.demo_variations))
    print(args.out.read_text())


if __name__ == "__main__":
    main()
