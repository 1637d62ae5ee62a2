# ruff: noqa  (hand-run probe scripts, kept as they were run; see README.md)
"""mt10_budget.py with the reference learner's loss: the Gaussian head's imitation loss replaced by the
squared error of its mean in env action units (benchmarks/reference_bc.py's MSE) instead of the NLL in units
of the demos' action std. The log-std then gets no gradient (calibrate_std still sets it at the end;
deterministic success does not read it). Everything else stays the library's.

    python benchmarks/imitation/probes/mt10_mse.py NAME SEED STAGES KEY=VALUE ...
"""
import runpy, sys
from pathlib import Path
sys.path.insert(0, str(Path(__file__).resolve().parents[3]))
from pfrl_gym.algos import heads


def _mse(self, h, actions):
    return (self.distribution(h).mean - actions).pow(2).mean(dim=-1)


heads.GaussianChunkHead.imitation_loss = _mse
runpy.run_path(str(Path(__file__).with_name("mt10_budget.py")), run_name="__main__")
