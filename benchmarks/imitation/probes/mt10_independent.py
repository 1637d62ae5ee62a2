# ruff: noqa  (hand-run probe scripts, kept as they were run; see README.md)
"""mt10_budget.py with the task input layers made independent: task k's first layer on the state is its
own matrix (random start, nn.Linear's scale) instead of the shared ``W + dW_k`` (``dW_k`` from zero); the
shared first layer keeps only its instruction-embedding columns and bias. This is how the reference
learner's per-task first layer (mt10_condition.py, reach 0.92 / 0.88 / 0.86) is built; everything else
(Gaussian NLL, AdamW 3e-4, batches per episode) stays the library's.

    python benchmarks/imitation/probes/mt10_independent.py NAME SEED STAGES KEY=VALUE ...
"""
import math, runpy, sys
from pathlib import Path
import torch as th
import torch.nn.functional as F
sys.path.insert(0, str(Path(__file__).resolve().parents[3]))
from pfrl_gym.algos import trunks

_init, _task_input = trunks.MlpTrunk.__init__, trunks.MlpTrunk._task_input


def _independent_init(self, layout, embed_dim, hidden_sizes, task_input_layers=0):
    _init(self, layout, embed_dim, hidden_sizes, task_input_layers)
    if self.task_input is not None:
        bound = 1.0 / math.sqrt(self.net[0].in_features)
        with th.no_grad():
            self.task_input.uniform_(-bound, bound)


def _independent_task_input(self, state, task):
    # forward adds this to net[0](x) = W_state s + W_context c + b: take W_state s back out
    shared_state = F.linear(state, self.net[0].weight[:, : state.shape[1]])
    return _task_input(self, state, task) - shared_state * (task >= 0).unsqueeze(1).to(state.dtype)


trunks.MlpTrunk.__init__ = _independent_init
trunks.MlpTrunk._task_input = _independent_task_input
runpy.run_path(str(Path(__file__).with_name("mt10_budget.py")), run_name="__main__")
