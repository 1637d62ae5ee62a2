"""The ``progress_heads`` arm: how good is the learned progress signal, per value parameterisation?

Each head (the Progress Field, the direct scalar head, the MLP-readout head; and with
``ablations`` the field trained without one loss term, the paper's Table "Progress Field
training objectives") is trained for ``offline_steps`` updates on the suite's noisy
demonstrations of the task, on the same raw features (the policy's flat observation with
:class:`~pfrl_gym.algos.common.RawFeatures`), so only the head and its losses differ. Then:

- ``voc_heldout``: value-order correlation (GVL's VOC, Spearman of ``V`` with time) on
  noise-free expert episodes it never saw, goal = their own terminal: does ``V`` rise to the goal?
- ``voc_failures``: VOC on failed rollouts of the parent BC policy (sampled actions, the
  online stage's starting point), goal = the task prototype: what PF-GRPO scores failures with;
- ``reward_corr_failures``: Spearman correlation of ``V`` with the env's own reward per
  decision step on those failures (Meta-World's hand-shaped reward is a progress proxy;
  ``nan`` (shown as a dash) when the reward is constant along failures, e.g. a sparse one).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from pfrl_gym.algos.common import RawFeatures, as_policy_trajectory
from pfrl_gym.data.demos import collect_demos, load_demos
from pfrl_gym.data.trajectory import Trajectory
from pfrl_gym.progress import ProgressField, value_order_correlation
from pfrl_gym.progress.metrics import rank_correlation
from pfrl_gym.zoo.benchmark.suite import Suite
from pfrl_gym.zoo.errors import ZooError

__all__ = ["HEADS", "progress_quality_run"]

#: name -> ProgressField arguments of each compared head
HEADS: dict[str, dict[str, Any]] = {
    "progress field": {"head": "field"},
    "direct scalar": {"head": "scalar"},
    "MLP readout": {"head": "readout"},
}
#: the paper's loss ablations of the field (names of :data:`pfrl_gym.progress.field.ABLATIONS`)
ABLATION_HEADS: dict[str, dict[str, Any]] = {
    "w/o td": {"losses": "no_td"},
    "w/o step": {"losses": "no_step"},
    "w/o con": {"losses": "no_con"},
    "TD only": {"losses": "td_only"},
}
HELDOUT_SEED = 5000
"""First reset seed of the held-out expert episodes (demos use 1000, evaluation 0..49 / 1e6+)."""
FAILURE_ROLLOUTS = 10
FAILURE_SEED = 7000


def _failed_rollouts(model: Any, env: Any, n: int) -> list[Trajectory]:
    """Sampled episodes of ``model`` in ``env`` that failed (decision-level, policy layout)."""
    from pfrl_gym.zoo.plot import rollout_episode

    episodes = [rollout_episode(model, env, FAILURE_SEED + i, deterministic=False) for i in range(n)]
    return [episode for episode in episodes if not episode.success]


def _reward_correlation(failure: Trajectory, values: np.ndarray) -> float:
    """Spearman of ``V_t`` with the reward of the chunk that starts at ``t``; ``nan`` for a constant reward."""
    rewards = failure.info["rewards"]
    if np.ptp(rewards) == 0:
        return float("nan")
    return rank_correlation(values[:-1], rewards)


def _mean(values: list[float]) -> float:
    finite = [v for v in values if np.isfinite(v)]
    return float(np.mean(finite)) if finite else float("nan")


def progress_quality_run(
    suite: Suite, key: Any, folder: Path, parent: dict[str, Any] | None, demos: Path
) -> dict[str, Any]:
    """Train every head on the demos and score it (see the module docstring); the record's body."""
    from pfrl_gym.zoo.enjoy import load_run_model
    from pfrl_gym.zoo.runs import Run

    if parent is None:
        raise ZooError("progress_heads needs the bc run of the same seed (its failures are scored)")
    run = Run.load(parent["run_path"])
    chunk_size = run.config.chunk_size  # the policy's (the failures are its chunks)
    model, setup = load_run_model(run)
    env = setup.make()
    space = env.observation_space
    failures = _failed_rollouts(model, env, FAILURE_ROLLOUTS)
    env.close()
    encoder = RawFeatures(space)
    train = [as_policy_trajectory(t, space) for t in load_demos(demos)]
    heldout_path = collect_demos(
        key.task,
        suite.heldout_episodes,
        noise=0.0,
        seed=HELDOUT_SEED,
        path=(folder / "heldout").resolve(),
        env_kwargs=dict(suite.env_kwargs),
    )
    heldout = [as_policy_trajectory(t, space) for t in load_demos(heldout_path) if t.success]
    heads = dict(HEADS, **(ABLATION_HEADS if suite.ablations else {}))
    scores: dict[str, dict[str, float]] = {}
    for name, head_kwargs in heads.items():
        field = ProgressField(
            feature_dim=train[0].observations.shape[1],
            chunk_size=chunk_size,
            hidden_dim=256,
            seed=key.seed,
            **head_kwargs,
        )
        for trajectory in train:
            field.add(trajectory)
        for _ in range(suite.offline_steps):
            field.update(256, encoder)
        heldout_values = [v for v in field.trajectory_values(heldout, encoder) if v is not None]
        failure_values = field.trajectory_values(failures, encoder)
        scored = [(t, v) for t, v in zip(failures, failure_values, strict=True) if v is not None]
        scores[name] = {
            "voc_heldout": _mean([value_order_correlation(v) for v in heldout_values]),
            "voc_failures": _mean([value_order_correlation(v) for _, v in scored]),
            # V_t against the reward of the chunk that starts at t (the last row has no chunk)
            "reward_corr_failures": _mean([_reward_correlation(t, v) for t, v in scored]),
        }
    return {
        "run_path": str(folder.resolve()),
        "success": float("nan"),
        "scores": scores,
        "heldout_episodes": len(heldout),
        "failures_scored": len(failures),
        "voc_heldout": scores["progress field"]["voc_heldout"],  # the results.csv column
        "parent_success": parent["success"],
    }
