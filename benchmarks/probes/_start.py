"""What the probes share: a PF-GRPO model started from a benchmark's BC run, its field warmed up."""

from __future__ import annotations

from pathlib import Path

from pfrl_gym.algos.pf_grpo import PFGRPO
from pfrl_gym.zoo.algos import get_algo
from pfrl_gym.zoo.config import resolve_config

#: first iteration index of a probe: group seeds no run of the suites used at their budget (on Meta-World the
#: variations are seed % 50, so a probe's starts repeat variations the runs saw)
FRESH = 1000


def pf_grpo_from_bc(bc_model: Path, env_id: str, seed: int = 0) -> PFGRPO:
    """The zoo's PF-GRPO for ``env_id`` from the BC model at ``bc_model``, after the field's warm-up.

    Its iteration counter starts at :data:`FRESH`, so its groups are new starts.
    """
    config = resolve_config(get_algo("pf_grpo"), env_id).hyperparams
    params = {k: v for k, v in config.items() if k not in ("policy", "policy_kwargs")}
    model = PFGRPO.from_pretrained(bc_model, env_id, seed=seed, **params)
    model.warm_up_field(model.field_warmup_updates, model.pf_batch_size, model._encoder())
    model.iteration = FRESH
    return model
