"""Probe (issue #16): could the Progress Field end stalled rollouts early, and what would that save?

    python benchmarks/probes/stall_truncation.py --suite-dir benchmarks/mw-ft --arm bc --tasks assembly-v3 ...

On mw-ft's 20-80% starts about half of each group fails, and a failure runs to the 500-step time limit
while a success ends at its success step: failures take most of an iteration's env steps, and most of a
failure's chunks come after the policy stopped making progress (on hand-insert the hand moved less than
5 mm in 83% of the failures' chunks, benchmarks/online-guards/notes.md). A rule that ends a rollout once
``V_bar(o_t, prototype)`` has not reached a new maximum for ``W`` decision steps (the patience) would
give GRPO the same success labels for fewer env steps, if it never ends a rollout that would still
have succeeded. This probe measures both sides on fresh rollouts of a suite's start (``--arm``, seed 0),
with the zoo's PF-GRPO config and its field after the warm-up, ``--batches`` iterations of 4 groups x 8
(group seeds no run of the suites used, though on Meta-World they are variations 0-7: a reset seed picks
variation seed % 50):

- ``saved``: the share of the iteration's env steps the rule would not have run;
- ``successes cut``: the share of successful rollouts the rule would have ended before their success
  (each would become a failure: a wrong GRPO label);
- ``failures cut at``: the median env step at which the rule ends a failure.

A control rule without the field ends a rollout once the hand (Meta-World's observation[0:3]) has moved
less than 1 cm over the last ``W`` decision steps. Writes ``benchmarks/probes/stall_truncation.md``.

``--trained`` asks the same of a finished PF-GRPO run (``--arm bc_pf_grpo``): its final policy, field and
prototypes, as the stop sees them at the end of training. Rollouts still run to their end here (no stopper),
so the successes the rule would have cut, the wrong labels it gives in training, are counted.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))
from _report import write_report  # noqa: E402
from _start import FRESH, pf_grpo_from_bc  # noqa: E402

from pfrl_gym.algos.pf_grpo import PFGRPO  # noqa: E402
from pfrl_gym.data.trajectory import Trajectory  # noqa: E402
from pfrl_gym.zoo.benchmark.runs import RunKey, read_record  # noqa: E402
from pfrl_gym.zoo.runs import Run  # noqa: E402

PATIENCES = (10, 20, 40)  # decision steps (x5 env steps)
HAND_MOVE = 0.01  # metres


def field_stop(values: np.ndarray, patience: int) -> int | None:
    """First decision step at which ``values`` has had no new maximum for ``patience`` steps (None: never)."""
    best = -np.inf
    best_at = 0
    for t, v in enumerate(values):
        if v > best:
            best, best_at = v, t
        elif t - best_at >= patience:
            return t
    return None


def hand_stop(hand: np.ndarray, patience: int) -> int | None:
    """First decision step at which the hand moved less than HAND_MOVE over the last ``patience`` steps."""
    for t in range(patience, len(hand)):
        if np.linalg.norm(hand[t] - hand[t - patience]) < HAND_MOVE:
            return t
    return None


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--suite-dir", default="benchmarks/mw-ft")
    parser.add_argument("--arm", default="bc")
    parser.add_argument("--tasks", nargs="+", required=True, help="Meta-World task names, e.g. assembly-v3")
    parser.add_argument("--batches", type=int, default=2)
    parser.add_argument("--model", default=None, help="the start's model folder (default: the record's run_path)")
    parser.add_argument("--seed", type=int, default=0, help="the record's seed")
    parser.add_argument("--trained", action="store_true", help="the arm is a finished PF-GRPO run: load it as it ended")
    parser.add_argument("--out", default="probes/stall_truncation.md", help="relative to benchmarks/")
    args = parser.parse_args()
    torch.set_num_threads(1)
    rows = []
    for task in args.tasks:
        env_id = f"pfrl_gym/MetaWorld-{task}"
        record = read_record(Path(args.suite_dir).resolve(), RunKey(env_id, args.arm, args.seed))
        if record is None:
            raise SystemExit(f"{args.suite_dir} has no {args.arm} seed {args.seed} record of {env_id}")
        model_path = Run.load(Path(args.model or record["run_path"])).model_path
        if args.trained:
            model = PFGRPO.load(model_path, n_workers=1)
            model.iteration = FRESH
        else:
            model = pf_grpo_from_bc(model_path, env_id)
        episodes = []
        for _ in range(args.batches):
            batch, _ = model.group_env.collect_episodes(model._act, model.iteration)
            episodes += batch
            model.iteration += 1
        field = model.progress_field
        scored = [Trajectory(e.features, False, e.task) for e in episodes]  # every rollout toward the prototype
        values = field.trajectory_values(scored, None)
        total = sum(e.env_steps for e in episodes)
        chunk = model.chunk_size
        for rule in [("field", w) for w in PATIENCES] + [("hand", w) for w in PATIENCES]:
            saved, cut_successes, cut_at = 0, 0, []
            for episode, v in zip(episodes, values, strict=True):
                if rule[0] == "field":
                    stop = field_stop(v[:-1], rule[1])
                else:
                    stop = hand_stop(episode.observations[:-1, :3], rule[1])
                if stop is None:
                    continue
                if episode.success:
                    cut_successes += 1
                else:
                    saved += max(0, episode.env_steps - stop * chunk)
                    cut_at.append(stop * chunk)
            successes = sum(e.success for e in episodes)
            rows.append(
                [
                    task,
                    f"{rule[0]}, W={rule[1]} ({rule[1] * chunk} env steps)",
                    f"{np.mean([e.success for e in episodes]):.2f}",
                    f"{saved / total:.2f}",
                    f"{cut_successes}/{successes}",
                    f"{np.median(cut_at):.0f}" if cut_at else "-",
                ]
            )
        print(*rows[-len(PATIENCES) * 2 :], sep="\n", flush=True)
    header = ["task", "rule", "rollout success", "saved", "successes cut", "failures cut at (median env step)"]
    table = "\n".join("| " + " | ".join(row) + " |" for row in [header, ["---"] * len(header), *rows])
    command = "python benchmarks/probes/stall_truncation.py " + " ".join(sys.argv[1:])
    title = "Ending stalled rollouts early: what the field's patience rule would save"
    write_report(args.out, title, f"`{command}`\n\n{table}")


if __name__ == "__main__":
    main()
