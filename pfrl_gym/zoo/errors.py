"""The one error type of the command line: a user mistake, reported as one line without a traceback."""

from __future__ import annotations

__all__ = ["ZooError"]


class ZooError(ValueError):
    """Bad input to ``pfrl-zoo`` (unknown env, algo or hyperparameter, mismatched checkpoint, ...).

    The message names the problem and the fix; :func:`pfrl_gym.zoo.cli.main` prints it as
    ``pfrl-zoo: error: <message>`` and exits with status 2.
    """
