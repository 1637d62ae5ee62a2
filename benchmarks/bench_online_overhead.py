"""Online overhead of PF-GRPO over GRPO: seconds per iteration and per 1k env steps, by phase.

Issue #5 asks for the wall-clock ratio PF-GRPO / GRPO at equal env steps (the paper
reports +4% online overhead). Both algorithms start from the *same* BC checkpoint
(``pfrl-zoo train --algo bc``, made here unless ``--bc-dir`` holds one) with the zoo's
configs (``zoo_configs/pf_grpo.yml`` / ``grpo.yml``: chunk 5, 4 groups of 8, 20 field
updates of 256 tuples per iteration, field width 256). Three variants:

- ``grpo``: ``lambda_prog=0``, which does no Progress-Field work per iteration;
- ``grpo+field``: ``lambda_prog=0, train_field=True``, the field trained and diagnosed but
  read by nothing (what ``--algo grpo`` did before: its ratio to PF-GRPO said nothing);
- ``pf_grpo``: ``lambda_prog=1``.

Their iterations are interleaved (one of each in turn, order rotating), so a change of
the shared machine's load hits all alike; the first iteration of each is a warm-up and
not counted. Iteration ``i`` of every variant resets its groups from the same seeds;
episode lengths differ with the policy (successes stop early), so the ratio is taken per
1k env steps (and all three draw action noise from torch's one global generator, so their
rollouts are not the same samples: success rates differ by chance). Phase seconds are the
``time/<phase>_s`` values PFGRPO logs. Writes
``benchmarks/online_overhead.md``::

    python benchmarks/bench_online_overhead.py
    python benchmarks/bench_online_overhead.py --envs pfrl_gym/MetaWorld-door-open-v3 --iterations 2 \\
        --bc-dir /tmp/bprof --output /tmp/online_overhead.md
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import torch
from stable_baselines3.common.logger import KVWriter, Logger

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _report import write_report  # noqa: E402

import pfrl_gym  # noqa: E402, F401  (registers the package's envs)
from pfrl_gym.algos.pf_grpo import PFGRPO  # noqa: E402
from pfrl_gym.zoo.algos import get_algo  # noqa: E402
from pfrl_gym.zoo.config import model_kwargs, resolve_config  # noqa: E402

ENVS = ("pfrl_gym/MetaWorld-assembly-v3", "pfrl_gym/MetaWorld-door-open-v3")
PHASES = ("rollout", "field_update", "scoring", "diagnostics", "policy_update")
#: variant -> (zoo algo whose config it uses, extra PFGRPO arguments)
VARIANTS: dict[str, tuple[str, dict]] = {
    "grpo": ("grpo", {}),
    "grpo+field": ("grpo", {"train_field": True}),
    "pf_grpo": ("pf_grpo", {}),
}


class _Rows(KVWriter):
    """Keeps every dumped logger row."""

    def __init__(self):
        self.rows: list[dict] = []

    def write(self, key_values, key_excluded, step=0):
        self.rows.append(dict(key_values))

    def close(self):
        pass


def bc_checkpoint(env_id: str, bc_dir: Path, steps: int, demos: int, noise: float) -> Path:
    """The zoo BC run's model for ``env_id`` under ``bc_dir`` (trained with ``pfrl-zoo`` if missing)."""
    name = env_id.replace("/", "-")
    model = bc_dir / "bc" / f"{name}_1" / f"{name}.zip"
    if not model.is_file():
        command = ["pfrl-zoo", "train", "--algo", "bc", "--env", env_id, "-n", str(steps), "--demos", str(demos)]
        command += ["--demo-noise", str(noise), "-f", str(bc_dir)]
        print("$", " ".join(command), flush=True)
        subprocess.run(command, check=True)
    if not model.is_file():
        raise FileNotFoundError(f"the BC run did not write {model}; pass --bc-dir of an existing pfrl-zoo bc run")
    return model


def make_variant(variant: str, env_id: str, checkpoint: Path) -> tuple[PFGRPO, _Rows]:
    """PFGRPO from ``checkpoint`` with the zoo config of the variant's algo, logging into a row recorder."""
    algo, extra = VARIANTS[variant]
    spec = get_algo(algo)
    kwargs = model_kwargs(spec, resolve_config(spec, env_id))
    for key in ("policy", "policy_kwargs"):  # the architecture is the checkpoint's, as in pfrl-zoo train
        kwargs.pop(key, None)
    model = PFGRPO.from_pretrained(checkpoint, env_id, seed=0, device="cpu", **kwargs, **extra)
    rows = _Rows()
    model.set_logger(Logger(None, [rows]))
    return model, rows


def one_iteration(model: PFGRPO) -> float:
    """Run exactly one learn iteration; return its wall-clock seconds."""
    start = time.perf_counter()
    model.learn(1, log_interval=1, reset_num_timesteps=False)
    return time.perf_counter() - start


def measure(env_id: str, checkpoint: Path, iterations: int) -> dict[str, dict[str, float]]:
    """Per variant: seconds per iteration, env steps, and each phase's seconds per iteration (means)."""
    models = {variant: make_variant(variant, env_id, checkpoint) for variant in VARIANTS}
    walls: dict[str, list[float]] = {variant: [] for variant in VARIANTS}
    order = list(VARIANTS)
    for i in range(iterations + 1):
        for variant in order[i % len(order) :] + order[: i % len(order)]:
            wall = one_iteration(models[variant][0])
            if i > 0:  # the first iteration is a warm-up
                walls[variant].append(wall)
    results = {}
    for variant, (model, rows) in models.items():
        counted = rows.rows[1:]
        steps = np.diff([row["time/total_timesteps"] for row in rows.rows])
        result = {
            "seconds": float(np.mean(walls[variant])),
            "env_steps": float(np.mean(steps)),
            "success": float(np.mean([row["rollout/success_rate"] for row in counted])),
        }
        for phase in PHASES:
            result[phase] = float(np.mean([row.get(f"time/{phase}_s", 0.0) for row in counted]))
        result["per_1k"] = 1000.0 * result["seconds"] / result["env_steps"]
        results[variant] = result
        model.group_env.close()
    return results


def pf_share(result: dict[str, float]) -> float:
    """Seconds of the Progress-Field phases over those of the phases GRPO has too, within the same iterations.

    Both sums come from the same iterations, so unlike ratios across variants a change of
    the machine's load hardly moves this one.
    """
    field_work = result["field_update"] + result["scoring"] + result["diagnostics"]
    return field_work / (result["rollout"] + result["policy_update"])


def table(env_id: str, results: dict[str, dict[str, float]]) -> str:
    header = "| variant | s / iteration | env steps / iteration | s / 1k env steps | ratio to grpo (per 1k steps) | "
    header += " | ".join(f"{phase} s" for phase in PHASES) + " | PF phases / GRPO phases | rollout success |"
    lines = [f"### {env_id}", "", header, "|" + "---|" * (7 + len(PHASES))]
    base = results["grpo"]["per_1k"]
    for variant, r in results.items():
        phases = " | ".join(f"{r[phase]:.3f}" for phase in PHASES)
        lines.append(
            f"| {variant} | {r['seconds']:.2f} | {r['env_steps']:.0f} | {r['per_1k']:.3f} | "
            f"{r['per_1k'] / base:.3f} | {phases} | {pf_share(r):.3f} | {r['success']:.2f} |"
        )
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--envs", nargs="+", default=list(ENVS))
    parser.add_argument("--iterations", type=int, default=3, help="counted iterations per variant (after 1 warm-up)")
    parser.add_argument("--bc-dir", type=Path, default=Path("/tmp/online_overhead_bc"))
    parser.add_argument("--bc-steps", type=int, default=300)
    parser.add_argument("--demos", type=int, default=10)
    parser.add_argument("--demo-noise", type=float, default=0.3)
    parser.add_argument("--output", type=Path, default=None, help="default: benchmarks/online_overhead.md")
    args = parser.parse_args()
    torch.set_num_threads(1)
    sections = []
    for env_id in args.envs:
        checkpoint = bc_checkpoint(env_id, args.bc_dir, args.bc_steps, args.demos, args.demo_noise)
        results = measure(env_id, checkpoint, args.iterations)
        sections.append(table(env_id, results))
        print(sections[-1], flush=True)
    body = f"""
From the same BC checkpoint ({args.bc_steps} steps on {args.demos} demos, noise {args.demo_noise}), each
variant runs 1 warm-up + {args.iterations} counted iterations of 4 groups x 8 rollouts (chunk 5), interleaved.
Phase columns are seconds per iteration (PFGRPO's `time/<phase>_s`); `s / iteration` is the wall clock of
`learn` for one iteration (phases plus logging). The ratio divides seconds per 1k env steps by grpo's;
it carries the machine's load changes between iterations (the rollout column shows how much). "PF phases /
GRPO phases" is (field_update + scoring + diagnostics) / (rollout + policy_update) of the same iterations:
the overhead the field adds to a GRPO iteration, robust to load.

{chr(10).join(s + chr(10) for s in sections)}
"""
    if args.output is None:
        write_report("online_overhead.md", "PF-GRPO online overhead over GRPO", body)
    else:
        args.output.write_text(body)
        print(body)


if __name__ == "__main__":
    main()
