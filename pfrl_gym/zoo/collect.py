"""``pfrl-zoo collect``: scripted-expert demonstrations as a Minari dataset, with a printed summary."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from pfrl_gym.data.demos import collect_demos, dataset_summary
from pfrl_gym.zoo.envs import check_env_id

__all__ = ["collect"]


def collect(
    env_id: str,
    n_episodes: int,
    noise: float = 0.0,
    seed: int = 0,
    path: str | None = None,
    dataset_id: str | None = None,
    env_kwargs: dict[str, Any] | None = None,
    overwrite: bool = False,
    steps_after_success: int = 0,
) -> Path:
    """Collect ``n_episodes`` expert episodes (see :func:`pfrl_gym.data.demos.collect_demos`) and print a summary.

    :return: the dataset folder (pass it to ``pfrl-zoo train --dataset``).
    """
    check_env_id(env_id)
    directory = collect_demos(
        env_id,
        n_episodes,
        noise=noise,
        seed=seed,
        dataset_id=dataset_id,
        path=None if path is None else Path(path).resolve(),  # minari mis-joins relative paths
        env_kwargs=env_kwargs,
        steps_after_success=steps_after_success,
        overwrite=overwrite,
    )
    summary = dataset_summary(directory)
    print(
        f"collected {summary['episodes']} episodes ({summary['steps']} steps) of {summary['expert']} on {env_id} "
        f"with noise {noise:g}: expert success rate {summary['success_rate']:.2f} "
        f"({summary['successes']}/{summary['episodes']})"
    )
    print(f"dataset: {directory}")
    return directory
