"""The Progress Field (PF-RL's core): plain torch, no Gymnasium or SB3.

- :class:`ProgressField`: head + target head + prototypes + buffer + optimiser
  (``update``, ``advantage``, ``value``, ``save``/``load``).
- :mod:`~pfrl_gym.progress.losses`: the loss terms of eq. pf_loss as pure functions.
- :mod:`~pfrl_gym.progress.baselines`: direct scalar and MLP-readout heads.
- :func:`value_order_correlation`: VOC of a value curve.
"""

from pfrl_gym.progress.baselines import DirectScalarHead, MLPReadoutHead
from pfrl_gym.progress.field import (
    ABLATIONS,
    FAILURE_TARGETS,
    LOSS_TERMS,
    PAPER_TERMS,
    SUCCESS_TARGETS,
    ProgressField,
    ProgressFieldConfig,
    advantages_from_values,
)
from pfrl_gym.progress.head import ProgressFieldHead, ValueHead
from pfrl_gym.progress.metrics import value_order_correlation
from pfrl_gym.progress.prototypes import GoalPrototypes

__all__ = [
    "ABLATIONS",
    "FAILURE_TARGETS",
    "SUCCESS_TARGETS",
    "LOSS_TERMS",
    "PAPER_TERMS",
    "DirectScalarHead",
    "GoalPrototypes",
    "MLPReadoutHead",
    "ProgressField",
    "ProgressFieldConfig",
    "ProgressFieldHead",
    "ValueHead",
    "advantages_from_values",
    "value_order_correlation",
]
