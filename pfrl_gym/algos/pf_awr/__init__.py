"""PF-AWR: offline PF-RL (``beta=None`` is plain behaviour cloning) and its online recipe (:class:`PFAWROnline`)."""

from pfrl_gym.algos.pf_awr.intervention import ExpertTakeover
from pfrl_gym.algos.pf_awr.online import EPISODE_SOURCES, PFAWROnline
from pfrl_gym.algos.pf_awr.pf_awr import PFAWR
from pfrl_gym.algos.pf_awr.recording import StepRecorder

__all__ = ["EPISODE_SOURCES", "ExpertTakeover", "PFAWR", "PFAWROnline", "StepRecorder"]
