"""Probe (issue #16): does adding A_prog turn PF-GRPO's update away from the success gradient?

    python benchmarks/probes/gradient_alignment.py [--tasks assembly-v3 ...] [--batches 3]

For each task, from the BC start of ``benchmarks/mw-ft-targets-none-iter-std`` (seed 0) with the zoo's
PF-GRPO config (field_kwargs failure_targets none), after the field's warm-up: ``--batches``
iterations of rollouts (4 groups x 8, fresh group seeds each), each scored as PF-GRPO scores it.
On each batch, the policy gradient of the surrogate at the rollout policy (ratio 1, so no clip is
active and the gradient is linear in the advantage) is ``g(A) = mean_i A_i grad log pi(a_i | s_i)``
(over chunks), for A = A_GRPO, the field's A_prog (raw, eq. progress_advantage), the same centred and
scaled to unit std over the iteration (mw-ft-targets-none-iter-std), and the dense-reward oracle
(``dense_progress``, unit std). Reported:

- ``cos(g_GRPO, g_GRPO')``: between two independent batches: how consistent the success signal is;
- ``cos(g_X, g_GRPO')``: the update of ``A_GRPO + lambda * X`` on one batch against the success
  gradient of ANOTHER batch (the direction that raises success, estimated without its noise): if
  adding X lowers it below the GRPO row, X turns the update away from success;
- ``|g_X| / |g_GRPO|``: X's share of the gradient.

Averaged over all ordered pairs of batches. A first-order view: Adam's preconditioning and the
epochs after the first step are left out. Writes ``benchmarks/probes/gradient_alignment.md``.
"""

from __future__ import annotations

import argparse
import itertools
import sys
from pathlib import Path

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from _report import write_report  # noqa: E402
from _start import pf_grpo_from_bc  # noqa: E402

from pfrl_gym.algos.pf_grpo import PFGRPO, dense_progress, grpo_advantages, shape_progress_advantages  # noqa: E402
from pfrl_gym.data import Trajectory  # noqa: E402
from pfrl_gym.progress import advantages_from_values  # noqa: E402

RUNS = Path(__file__).resolve().parents[1] / "mw-ft-targets-none-iter-std" / "runs"
TASKS = ("assembly-v3", "peg-unplug-side-v3", "coffee-pull-v3", "peg-insert-side-v3")
LAMBDAS = (0.25, 1.0)


def bc_model(task: str) -> Path:
    env_name = f"pfrl_gym-MetaWorld-{task}"
    return next((RUNS / env_name / "bc" / "seed0" / "logs" / "bc").glob(f"{env_name}_*/{env_name}.zip"))


def policy_gradient(model: PFGRPO, episodes, advantages: list[np.ndarray]) -> torch.Tensor:
    """``mean_i A_i grad log pi(a_i | s_i)`` over the batch's chunks, flattened."""
    policy = model.policy
    policy.set_training_mode(True)
    observations = torch.as_tensor(np.concatenate([e.observations[:-1] for e in episodes]))
    actions = torch.as_tensor(np.concatenate([e.actions for e in episodes]))
    advantage = torch.as_tensor(np.concatenate(advantages))
    log_prob, _ = policy.evaluate_actions(observations, actions, model.temperature)
    policy.optimizer.zero_grad(set_to_none=True)
    (advantage * log_prob).mean().backward()
    return torch.cat([p.grad.flatten() for p in policy.parameters() if p.grad is not None]).clone()


def batch_gradients(model: PFGRPO) -> dict[str, torch.Tensor]:
    """One iteration's rollouts, scored as PF-GRPO scores them; the gradient of each advantage term."""
    episodes, stats, _, _ = model.collect_and_score()
    model.iteration += 1
    scored = [Trajectory(e.features, e.success, e.task) for e in episodes]
    values = model.progress_field.trajectory_values(scored)
    raw = advantages_from_values(values, [e.num_steps for e in episodes], stride=1)
    groups = [e.group for e in episodes]
    terms = {
        "A_GRPO": [
            np.full(e.num_steps, a, np.float32)
            for e, a in zip(episodes, grpo_advantages(stats.successes).reshape(-1), strict=True)
        ],
        "A_prog raw": raw,
        "A_prog iteration-std": shape_progress_advantages(raw, groups, "iteration", "std"),
        "dense oracle (std)": shape_progress_advantages(dense_progress(episodes), groups, "none", "std"),
    }
    gradients = {name: policy_gradient(model, episodes, a) for name, a in terms.items()}
    gradients["success rate"] = torch.tensor(float(stats.successes.mean()))
    return gradients


def cosine(a: torch.Tensor, b: torch.Tensor) -> float:
    return float(torch.nn.functional.cosine_similarity(a, b, dim=0))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tasks", nargs="+", default=list(TASKS))
    parser.add_argument("--batches", type=int, default=3)
    args = parser.parse_args()
    torch.set_num_threads(1)
    rows = [
        "| task | rollout success | term X | cos(g_GRPO + λX, g_GRPO') λ=0.25 | λ=1 | cos(g_X, g_GRPO') "
        "| norm g_X / g_GRPO |",
        "|---|---:|---|---:|---:|---:|---:|",
    ]
    for task in args.tasks:
        env_id = f"pfrl_gym/MetaWorld-{task}"
        model = pf_grpo_from_bc(bc_model(task), env_id, seed=0)
        batches = [batch_gradients(model) for _ in range(args.batches)]
        model.group_env.close()
        pairs = list(itertools.permutations(range(args.batches), 2))
        success = np.mean([float(b["success rate"]) for b in batches])
        grpo = np.mean([cosine(batches[i]["A_GRPO"], batches[j]["A_GRPO"]) for i, j in pairs])
        rows.append(f"| {task} | {success:.2f} | A_GRPO alone (λ=0) | {grpo:.2f} | {grpo:.2f} | {grpo:.2f} | 1.00 |")
        for term in ("A_prog raw", "A_prog iteration-std", "dense oracle (std)"):
            mixed = [
                np.mean([cosine(batches[i]["A_GRPO"] + lam * batches[i][term], batches[j]["A_GRPO"]) for i, j in pairs])
                for lam in LAMBDAS
            ]
            alone = np.mean([cosine(batches[i][term], batches[j]["A_GRPO"]) for i, j in pairs])
            share = np.mean([float(b[term].norm() / b["A_GRPO"].norm()) for b in batches])
            rows.append(f"| {task} | | {term} | {mixed[0]:.2f} | {mixed[1]:.2f} | {alone:.2f} | {share:.2f} |")
        print("\n".join(rows[-4:]), flush=True)
    body = f"""
`python benchmarks/probes/gradient_alignment.py {" ".join(sys.argv[1:])}`

{__doc__.split(chr(10) + chr(10), 1)[1].strip()}

{chr(10).join(rows)}
"""
    write_report("probes/gradient_alignment.md", "Gradient alignment of PF-GRPO's advantage terms (issue #16)", body)


if __name__ == "__main__":
    main()
