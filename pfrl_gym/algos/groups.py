"""Groups for GRPO rollouts: ``G`` envs that start every episode from the same state.

GRPO compares the ``G`` rollouts of a group, so they must share their initial
state (METHOD.md, eq. grpo: "groups of ``G`` rollouts from the SAME initial
state"). :class:`GroupRolloutEnv` holds ``n_groups * group_size`` envs in
group-major order (env ``j`` belongs to group ``j // group_size``). Each
iteration resets every member of a group with one shared seed, checks that the
members' first observations are bit-for-bit equal, and runs one full episode
per env: an env that terminates or truncates is masked (never stepped again,
never auto-reset), unlike an SB3 ``VecEnv``.

Seeds. Group ``k`` of iteration ``i`` resets with ``seed + i * n_k + r_k``, where
``n_k`` is the number of groups that run group ``k``'s env id and ``r_k`` is the
rank of group ``k`` among them. With one env id that is ``seed + i * n_groups + k``:
groups differ, iterations differ, and the same iteration index reproduces the
same starts. Counting per env id keeps every task cycling through all its
variations in multi-task runs (``pfrl_gym/MetaWorld-*`` picks variation
``seed % 50``; with a global counter, ten tasks would each see only five).
``reset`` / ``collect_episodes`` also take the groups' seeds from the caller, which is how
PF-GRPO's start curriculum (:mod:`pfrl_gym.algos.start_curriculum`) picks them.

Speed. Rollouts dominate PF-GRPO's wall time on CPU, so the per-step work
besides ``env.step`` is array writes into preallocated buffers: observations of
all envs live in one batch buffer, one ``policy_fn`` call serves all active envs,
and episode arrays are cut from ``(num_envs, max_T + 1, ...)`` storage at the end.
Member envs run in this process; ``make_group_vec_env(..., n_workers=N)`` steps them in N
worker processes instead (:mod:`pfrl_gym.algos.rollout_workers`, the same episodes), through
the two member hooks ``_reset_members`` / ``_step_members``. Throughput of both:
``benchmarks/rollout_throughput.md``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from pfrl_gym.data.trajectory import Trajectory
from pfrl_gym.progress.metrics import task_success_rates
from pfrl_gym.wrappers.action_chunk import ActionChunkWrapper
from pfrl_gym.wrappers.instruction import InstructionWrapper, flat_observation_dim, flatten_observations
from pfrl_gym.wrappers.success import read_success

__all__ = [
    "AUTO_WORKERS",
    "EpisodeStopper",
    "GroupEpisode",
    "GroupRolloutEnv",
    "MemberSpec",
    "ObservationBatch",
    "PolicyFn",
    "RolloutStats",
    "make_group_vec_env",
]

#: ``n_workers`` value for one rollout worker per CPU this process may use (at most one per env)
AUTO_WORKERS = "auto"

ObservationBatch = dict[str, np.ndarray] | np.ndarray
"""A batch of observations in VecEnv layout: an ``(N, ...)`` array, or a dict of them for Dict spaces."""
PolicyFn = Callable[[ObservationBatch], tuple[Any, Any, Any]]
"""``policy_fn(obs_batch) -> (actions (N, D), log_probs (N,), features (N, F) or None)``."""


class EpisodeStopper(Protocol):
    """Ends rollouts before their env does (:meth:`GroupRolloutEnv.collect_episodes`'s ``stopper``).

    ``begin`` is called once per iteration, after the reset, with each member's task; then, at every
    decision step, the stopper sees the active members' rows (their env indices, the features the
    policy returned for their current observations, ``None`` if it returned none, and the flattened
    observations, as :class:`GroupEpisode` stores them) and returns a bool per row: ``True`` ends that
    member's episode there, before it acts (a truncation; its current observation becomes its
    terminal one).
    """

    def begin(self, tasks: Sequence[str]) -> None: ...

    def __call__(self, index: np.ndarray, features: np.ndarray | None, observations: np.ndarray) -> np.ndarray: ...


@dataclass
class GroupEpisode:
    """One rollout of a group member, ``T`` decision steps (action chunks) long.

    :param observations: ``(T + 1, flatdim)`` float32, ``gymnasium.spaces.flatten`` of every
        decision step's observation and the terminal one (the Progress Field's vectors).
    :param actions: ``(T, D)`` float32 chunks as the policy sampled them (before clipping).
    :param log_probs: ``(T,)`` float32 log-probabilities the policy returned (``pi_old``).
    :param features: cached ``h`` per observation, ``(T + 1, F)`` with the terminal's (see
        ``terminal_features`` of :meth:`GroupRolloutEnv.collect_episodes`) or ``(T, F)``
        without; ``None`` when the policy returned none.
    :param success: whether any env step of the episode reported success.
    :param env_steps: env steps executed (the sum of the chunks' ``chunk_steps``).
    :param episode_return: sum of the env rewards.
    :param group: group index within the iteration.
    :param env_index: index of the member env (group-major).
    :param task: task name (``env.unwrapped.task_name``, else the env id).
    :param instruction: the instruction text, ``None`` if the env has none.
    :param seed: the reset seed, shared by the whole group.
    :param rewards: ``(T,)`` float32, the env reward of each decision step (summed over its chunk's env
        steps); not the GRPO reward (that is ``success``), kept for diagnostics such as how the field's
        value follows an env's own shaped reward.
    """

    observations: np.ndarray
    actions: np.ndarray
    log_probs: np.ndarray
    features: np.ndarray | None
    success: bool
    env_steps: int
    episode_return: float
    group: int
    env_index: int
    task: str
    instruction: str | None
    seed: int
    rewards: np.ndarray | None = None

    @property
    def num_steps(self) -> int:
        """``T``: decision steps (action chunks) of the episode."""
        return len(self.actions)

    def to_trajectory(self) -> Trajectory:
        """The episode as a Progress-Field :class:`~pfrl_gym.data.Trajectory` (source ``"rollout"``)."""
        info = {"source": "rollout", "seed": self.seed, "group": self.group, "env_steps": self.env_steps}
        return Trajectory(
            self.observations,
            self.success,
            self.task,
            actions=self.actions,
            instruction=self.instruction,
            info=info,
        )


@dataclass
class RolloutStats:
    """Outcome of one iteration of group rollouts.

    :param successes: ``(n_groups, group_size)`` bool, the trajectory rewards ``R_i`` of eq. grpo.
    :param episode_lengths: ``(n_groups, group_size)`` env steps per episode.
    :param tasks: ``(n_groups,)`` task of each group (``None``: not recorded).
    :param stopped: ``(n_groups, group_size)`` bool, the episodes an :class:`EpisodeStopper` ended
        (``None``: no stopper ran).
    """

    successes: np.ndarray
    episode_lengths: np.ndarray
    tasks: np.ndarray | None = None
    stopped: np.ndarray | None = None

    @property
    def success_rate(self) -> float:
        return float(self.successes.mean())

    @property
    def mean_episode_length(self) -> float:
        """Mean episode length in env steps."""
        return float(self.episode_lengths.mean())

    @property
    def total_env_steps(self) -> int:
        return int(self.episode_lengths.sum())

    @property
    def mixed_groups(self) -> np.ndarray:
        """``(n_groups,)`` bool: the groups holding both a success and a failure (``A_GRPO != 0``)."""
        successes = np.asarray(self.successes, dtype=bool)
        return successes.any(axis=1) & ~successes.all(axis=1)

    @property
    def uniform_groups(self) -> float:
        """Fraction of groups whose outcomes are all equal: A_GRPO is 0 for them (eq. grpo)."""
        return float((~self.mixed_groups).mean())

    @property
    def all_fail_groups(self) -> float:
        """Fraction of groups in which every rollout failed (only A_prog carries signal there)."""
        return float((~self.successes.any(axis=1)).mean())

    def as_dict(self, prefix: str = "rollout/") -> dict[str, float]:
        """Scalars for a logger, e.g. ``{"rollout/success_rate": 0.5, ...}``."""
        names = (
            "success_rate",
            "mean_episode_length",
            "total_env_steps",
            "uniform_groups",
            "all_fail_groups",
        )
        scalars = {prefix + name: float(getattr(self, name)) for name in names}
        if self.stopped is not None:
            scalars[prefix + "stopped_early"] = float(self.stopped.mean())
        if self.tasks is not None:  # multi-task: success per task
            episode_tasks = np.repeat(self.tasks, self.successes.shape[1])
            for task, rate in task_success_rates(episode_tasks, self.successes.ravel()).items():
                scalars[f"{prefix}success_rate/{task}"] = rate
        return scalars


@dataclass(frozen=True)
class MemberSpec:
    """How to build one member env: ``gym.make(env_id, **make_kwargs)`` -> instruction -> action chunks.

    :param instruction: ``None`` for the env's own ``instruction`` attribute, a string for an
        explicit one, ``False`` for no :class:`~pfrl_gym.wrappers.InstructionWrapper`.
    """

    env_id: str
    make_kwargs: dict[str, Any] = field(default_factory=dict)
    instruction: str | bool | None = None
    chunk_size: int = 1
    success_key: str | None = None

    def build(self, base_wrapper: Callable[[gym.Env], gym.Env] | None = None) -> gym.Env:
        """The env; ``base_wrapper`` goes on the ``gym.make`` result, under the instruction and chunk wrappers."""
        env = gym.make(self.env_id, **self.make_kwargs)
        if base_wrapper is not None:
            env = base_wrapper(env)
        if self.instruction is not False:
            env = InstructionWrapper(env, instruction=self.instruction)
        return ActionChunkWrapper(env, self.chunk_size, success_key=self.success_key)


class GroupRolloutEnv:
    """``n_groups`` groups of ``group_size`` envs, one full masked episode per env and iteration.

    Every member env must share one observation space and one ``Box`` action space,
    honour ``reset(seed=...)`` reproducibly, report success in its step info
    (``is_success``, else Meta-World's ``success``: the GRPO reward), and have a time
    limit (``env.spec.max_episode_steps``), so that every episode ends.

    :param envs: ``n_groups * group_size`` envs, group-major (made by :func:`make_group_vec_env`
        for the usual instruction + action-chunk stack).
    :param group_size: ``G``, envs per group.
    :param seed: base of the reset seeds (see the module docstring for the rule).
    :param env_ids: one name per group, used for the seed counters and error messages;
        ``None`` reads each group's ``env.spec.id``.
    """

    def __init__(self, envs: Sequence[gym.Env], group_size: int, seed: int = 0, env_ids: Sequence[str] | None = None):
        _check_positive_int(group_size, "group_size")
        if len(envs) == 0 or len(envs) % group_size != 0:
            raise ValueError(
                f"got {len(envs)} envs for group_size={group_size}; pass n_groups * group_size envs, group-major"
            )
        if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
            raise ValueError(f"seed must be a non-negative int, got {seed!r}")
        self.envs = list(envs)
        self.group_size = int(group_size)
        self.n_groups = len(self.envs) // self.group_size
        self.num_envs = len(self.envs)
        self.seed = int(seed)
        self.env_ids = self._group_env_ids(env_ids)
        self.observation_space = self.envs[0].observation_space
        self.action_space = self.envs[0].action_space
        self._check_spaces()
        self.group_ids = np.repeat(np.arange(self.n_groups), self.group_size)
        self.horizons = np.array([self._horizon(j) for j in range(self.num_envs)])
        self._seed_counts, self._seed_ranks = _seed_counters(self.env_ids)
        self.flat_dim = flat_observation_dim(self.observation_space)
        self.action_dim = int(np.prod(self.action_space.shape))
        self._obs = _allocate(self.observation_space, self.num_envs)
        self.active = np.zeros(self.num_envs, dtype=bool)
        self.group_seeds = np.zeros(self.n_groups, dtype=np.int64)
        self.successes = np.zeros(self.num_envs, dtype=bool)
        self.env_steps = np.zeros(self.num_envs, dtype=np.int64)
        self.returns = np.zeros(self.num_envs, dtype=np.float64)

    # --- construction checks -------------------------------------------------------------

    def _group_env_ids(self, env_ids: Sequence[str] | None) -> list[str]:
        if env_ids is None:
            return [_env_id(self.envs[k * self.group_size]) for k in range(self.n_groups)]
        if isinstance(env_ids, str) or len(env_ids) != self.n_groups:
            raise ValueError(f"env_ids needs one name per group ({self.n_groups}), got {env_ids!r}")
        return [str(env_id) for env_id in env_ids]

    def _check_spaces(self) -> None:
        if not isinstance(self.action_space, spaces.Box):
            raise ValueError(f"group envs need a Box action space, got {self.action_space}")
        _check_observation_space(self.observation_space)
        for j, env in enumerate(self.envs):
            name = self.env_ids[j // self.group_size]
            if env.observation_space != self.observation_space:
                raise ValueError(
                    f"env {j} ({name}) has observation space {env.observation_space}, env 0 has "
                    f"{self.observation_space}; all tasks of a group env must share one observation space"
                )
            if env.action_space != self.action_space:
                raise ValueError(
                    f"env {j} ({name}) has action space {env.action_space}, env 0 has {self.action_space}; "
                    "all tasks must share one action space (and chunk_size)"
                )

    def _horizon(self, j: int) -> int:
        spec = self.envs[j].spec
        horizon = None if spec is None else spec.max_episode_steps
        if horizon is None:
            raise ValueError(
                f"env {j} ({self.env_ids[j // self.group_size]}) has no time limit, so an episode may "
                "never end; register it with max_episode_steps or pass max_episode_steps= to "
                "make_group_vec_env"
            )
        return int(horizon)

    # --- reset and step ------------------------------------------------------------------

    def iteration_seeds(self, iteration: int) -> np.ndarray:
        """``(n_groups,)`` reset seeds of ``iteration``: ``seed + iteration * n_k + r_k``."""
        if isinstance(iteration, bool) or not isinstance(iteration, (int, np.integer)) or iteration < 0:
            raise ValueError(f"iteration must be a non-negative int, got {iteration!r}")
        return self.seed + int(iteration) * self._seed_counts + self._seed_ranks

    def reset(self, iteration: int, seeds: Sequence[int] | np.ndarray | None = None) -> ObservationBatch:
        """Reset every env, each group with its shared seed, and return the ``(num_envs, ...)`` batch.

        :param iteration: picks the groups' seeds (:meth:`iteration_seeds`) unless ``seeds`` is given.
        :param seeds: ``(n_groups,)`` reset seeds chosen elsewhere
            (:class:`~pfrl_gym.algos.start_curriculum.StartCurriculum`).
        :raises ValueError: when the members of a group start from different observations
            (the env cannot reset reproducibly), or ``seeds`` has not one seed per group.
        """
        self.group_seeds = self.iteration_seeds(iteration) if seeds is None else self._given_seeds(seeds)
        self._reset_members(self.group_seeds[self.group_ids])
        self._check_group_starts()
        self.active[:] = True
        self.successes[:] = False
        self.env_steps[:] = 0
        self.returns[:] = 0.0
        return _copy(self._obs)

    def _given_seeds(self, seeds: Sequence[int] | np.ndarray) -> np.ndarray:
        given = np.asarray(seeds)
        if given.shape != (self.n_groups,) or not np.issubdtype(given.dtype, np.integer) or (given < 0).any():
            raise ValueError(f"seeds must be {self.n_groups} non-negative ints, one per group, got {seeds!r}")
        return given.astype(np.int64)

    def _check_group_starts(self) -> None:
        """Bitwise equality of the members' first observations, all groups at once."""
        for array in _leaves(self._obs):
            grouped = np.ascontiguousarray(array).reshape(self.n_groups, self.group_size, -1).view(np.uint8)
            differs = (grouped != grouped[:, :1]).any(axis=(1, 2))
            if differs.any():
                k = int(np.flatnonzero(differs)[0])
                raise ValueError(
                    f"the {self.group_size} envs of group {k} ({self.env_ids[k]}) started from different "
                    f"observations after reset(seed={int(self.group_seeds[k])}): {self.env_ids[k]} cannot "
                    "reset reproducibly, so its rollouts cannot form GRPO groups. Make the env's "
                    "reset(seed=...) deterministic (draw the start from self.np_random after "
                    "super().reset(seed=seed), and for Meta-World build every env with the same "
                    "benchmark_seed)."
                )

    def step(self, actions: np.ndarray) -> tuple[ObservationBatch, np.ndarray, np.ndarray, list[dict[str, Any]]]:
        """Step the active envs with their rows of ``actions``, ``(num_envs, D)`` (other rows are ignored).

        Finished envs are masked: not stepped, their last observation repeated, reward 0,
        info ``{}``. Actions are passed on as given (clip them first; see :meth:`collect_episodes`).

        :return: ``(observations, rewards (num_envs,), done (num_envs,), infos)``, where ``done``
            marks every env whose episode has ended, at this step or before (``~active``).
        """
        actions = np.asarray(actions)
        if actions.shape[0] != self.num_envs or actions[0].size != self.action_dim:
            raise ValueError(
                f"step needs actions of shape ({self.num_envs}, {self.action_dim}) (one row per env, "
                f"masked rows ignored), got {actions.shape}"
            )
        index = np.flatnonzero(self.active)
        rewards = np.zeros(self.num_envs, dtype=np.float32)
        infos: list[dict[str, Any]] = [{} for _ in range(self.num_envs)]
        rewards[index], step_infos = self._advance(index, actions)
        for j, info in zip(index.tolist(), step_infos, strict=True):
            infos[j] = info
        return _copy(self._obs), rewards, ~self.active, infos

    def _advance(self, index: np.ndarray, actions: np.ndarray) -> tuple[list[float], list[dict[str, Any]]]:
        """Step the envs ``index`` (the active ones) with their rows of ``actions``.

        Writes their observations into the batch buffer and updates returns, env steps,
        successes and the mask with one array operation each (the loop only steps envs).
        """
        rewards, ended, successes, chunk_steps, infos = self._step_members(index, actions)
        self.returns[index] += rewards
        self.env_steps[index] += chunk_steps
        self.successes[index] |= successes
        self.active[index[np.asarray(ended, dtype=bool)]] = False
        return rewards, infos

    # --- the member envs (in this process; rollout_workers.WorkerGroupRolloutEnv: in workers) ----

    def _reset_members(self, seeds: np.ndarray) -> None:
        """Reset member ``j`` with ``seeds[j]`` and write its first observation into the batch buffer."""
        for j, env in enumerate(self.envs):
            observation, _ = env.reset(seed=int(seeds[j]))
            _write(self._obs, j, observation)

    def _step_members(
        self, index: np.ndarray, actions: np.ndarray
    ) -> tuple[list[float], list[bool], list[bool], list[int], list[dict[str, Any]]]:
        """Step the members ``index`` with their rows of ``actions``; write their observations.

        :return: per stepped env, in ``index`` order: reward, episode ended, success, env steps
            executed, info.
        """
        rewards, ended, infos = [], [], []
        leaves = list(self._obs.items()) if isinstance(self._obs, dict) else None
        for j in index.tolist():
            observation, reward, terminated, truncated, info = self.envs[j].step(actions[j])
            if leaves is None:
                self._obs[j] = observation
            else:
                for key, array in leaves:
                    array[j] = observation[key]
            rewards.append(float(reward))
            infos.append(info)
            ended.append(terminated or truncated)
        successes = [read_success(info) for info in infos]
        return rewards, ended, successes, [info.get("chunk_steps", 1) for info in infos], infos

    # --- whole episodes ------------------------------------------------------------------

    def collect_episodes(
        self,
        policy_fn: PolicyFn,
        iteration: int,
        clip_actions: bool = True,
        terminal_features: bool = True,
        stopper: EpisodeStopper | None = None,
        seeds: Sequence[int] | np.ndarray | None = None,
    ) -> tuple[list[GroupEpisode], RolloutStats]:
        """Run one full episode per env (``reset(iteration)``, then step until every env is done).

        ``policy_fn`` is called once per decision step on the batch of active envs only,
        and must return ``(actions (n, D), log_probs (n,), features (n, F) or None)`` as
        arrays (numpy, or CPU tensors).

        :param policy_fn: the rollout policy.
        :param iteration: iteration index; picks the groups' reset seeds.
        :param clip_actions: clip actions to the action space before ``env.step`` (the
            episode stores them unclipped, matching their log-probabilities).
        :param terminal_features: call ``policy_fn`` once more, on all terminal observations
            (one batched call, its actions discarded), so that ``features`` has a row per
            observation, terminal included, as the progress advantage needs (eq. progress_advantage).
        :param stopper: ends episodes early (:class:`EpisodeStopper`); an ended episode keeps the
            success it had reached (none: its env had not ended it).
        :param seeds: the groups' reset seeds, instead of ``iteration``'s (:meth:`reset`).
        :return: ``(episodes, stats)``: one :class:`GroupEpisode` per env, in env order.
        """
        self.reset(iteration, seeds)
        tasks = self._member_tasks()
        stopped = np.zeros(self.num_envs, dtype=bool)
        if stopper is not None:
            stopper.begin(tasks)
        observations = self._obs
        max_steps = int(math.ceil(self.horizons.max() / self.chunk_size))
        flat = np.zeros((self.num_envs, max_steps + 1, self.flat_dim), dtype=np.float32)
        actions = np.zeros((self.num_envs, max_steps, self.action_dim), dtype=np.float32)
        log_probs = np.zeros((self.num_envs, max_steps), dtype=np.float32)
        rewards = np.zeros((self.num_envs, max_steps), dtype=np.float32)
        features: np.ndarray | None = None
        lengths = np.zeros(self.num_envs, dtype=np.int64)
        step_actions = np.zeros((self.num_envs, self.action_dim), dtype=self.action_space.dtype)
        low, high = self.action_space.low.ravel(), self.action_space.high.ravel()
        t = 0
        while self.active.any():
            if t == max_steps:
                raise RuntimeError(
                    f"episodes ran past {max_steps} decision steps although the time limits are at most "
                    f"{self.horizons.max()} env steps; an env does not honour its max_episode_steps"
                )
            index = np.flatnonzero(self.active)
            batch = _take(observations, index)
            chunk, log_prob, h = self._call_policy(policy_fn, batch, len(index))
            flat_batch = flatten_observations(self.observation_space, batch)
            if stopper is not None:
                stop = np.asarray(stopper(index, h, flat_batch), dtype=bool).reshape(len(index))
                if stop.any():
                    stopped[index[stop]] = True
                    self.active[index[stop]] = False
                    keep = ~stop
                    index, chunk, log_prob, flat_batch = index[keep], chunk[keep], log_prob[keep], flat_batch[keep]
                    h = None if h is None else h[keep]
                    if not len(index):
                        break
            if h is not None and features is None:
                features = np.zeros((self.num_envs, max_steps + 1, h.shape[1]), dtype=np.float32)
            flat[index, t] = flat_batch
            actions[index, t] = chunk
            log_probs[index, t] = log_prob
            if features is not None:
                features[index, t] = h
            step_actions[index] = np.clip(chunk, low, high) if clip_actions else chunk
            lengths[index] += 1
            rewards[index, t] = self._advance(index, step_actions)[0]
            t += 1
        rows = np.arange(self.num_envs)
        flat[rows, lengths] = flatten_observations(self.observation_space, observations)
        if features is not None and terminal_features:
            features[rows, lengths] = self._call_policy(policy_fn, _copy(observations), self.num_envs)[2]
        episodes = [
            self._episode(j, tasks[j], flat, actions, log_probs, rewards, features, int(lengths[j]), terminal_features)
            for j in range(self.num_envs)
        ]
        stats = RolloutStats(
            successes=self.successes.reshape(self.n_groups, self.group_size).copy(),
            episode_lengths=self.env_steps.reshape(self.n_groups, self.group_size).copy(),
            tasks=np.array([episode.task for episode in episodes[:: self.group_size]]),
            stopped=None if stopper is None else stopped.reshape(self.n_groups, self.group_size),
        )
        return episodes, stats

    def call_member_wrappers(self, wrapper_type: type[gym.Wrapper], method: str) -> list[Any]:
        """``method()`` of the ``wrapper_type`` layer of every member env, in env order.

        How the learner reads what a ``base_wrapper`` of :func:`make_group_vec_env` kept during an
        episode (online PF-AWR's :class:`~pfrl_gym.algos.pf_awr.StepRecorder`), wherever the member
        lives; with workers the results come back through the pipes, so they must pickle.
        """
        return _call_wrappers(self.envs, wrapper_type, method)

    def run_seeded_episodes(
        self, act: Callable[[ObservationBatch], np.ndarray], seeds: Sequence[int]
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[str]]:
        """One episode per seed on the member envs, ``num_envs`` at a time (evaluation, no groups).

        Member ``j`` of a batch resets with its seed, as a single env would with ``reset(seed=...)``;
        members left over in the last batch are reset and then masked. ``act`` maps the batch of
        active envs' observations to their ``(n, D)`` actions, which are clipped to the action space.

        :return: ``(successes, returns, env_steps, tasks)``, one entry per seed, in seed order.
        """
        seeds = np.asarray(seeds, dtype=np.int64).reshape(-1)
        successes = np.zeros(len(seeds), dtype=bool)
        returns = np.zeros(len(seeds), dtype=np.float64)
        lengths = np.zeros(len(seeds), dtype=np.int64)
        tasks: list[str] = []
        low, high = self.action_space.low.ravel(), self.action_space.high.ravel()
        step_actions = np.zeros((self.num_envs, self.action_dim), dtype=self.action_space.dtype)
        for start in range(0, len(seeds), self.num_envs):
            batch = seeds[start : start + self.num_envs]
            n = len(batch)
            self._reset_members(np.concatenate([batch, np.full(self.num_envs - n, batch[-1])]))
            self.active[:] = np.arange(self.num_envs) < n
            self.successes[:], self.env_steps[:], self.returns[:] = False, 0, 0.0
            tasks += self._member_tasks()[:n]
            while self.active.any():
                index = np.flatnonzero(self.active)
                actions = np.asarray(act(_take(self._obs, index)), dtype=np.float32).reshape(len(index), -1)
                step_actions[index] = np.clip(actions, low, high)
                self._advance(index, step_actions)
            successes[start : start + n] = self.successes[:n]
            returns[start : start + n] = self.returns[:n]
            lengths[start : start + n] = self.env_steps[:n]
        return successes, returns, lengths, tasks

    @property
    def chunk_size(self) -> int:
        """``H``: smallest env steps per decision of the members (1 for an env without ActionChunkWrapper)."""
        sizes = []
        for env in self.envs:
            try:
                sizes.append(int(env.get_wrapper_attr("chunk_size")))
            except AttributeError:
                sizes.append(1)
        return min(sizes)

    def _call_policy(
        self, policy_fn: PolicyFn, batch: ObservationBatch, n: int
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
        output = policy_fn(batch)
        if not isinstance(output, tuple) or len(output) != 3:
            raise ValueError("policy_fn must return a tuple (actions, log_probs, features or None)")
        actions = np.asarray(output[0], dtype=np.float32)
        log_probs = np.asarray(output[1], dtype=np.float32)
        if actions.shape[0] != n or actions.size != n * self.action_dim:
            raise ValueError(
                f"policy_fn returned actions of shape {actions.shape} for {n} observations; "
                f"it must return ({n}, {self.action_dim}) (one action chunk per observation)"
            )
        if log_probs.size != n:
            raise ValueError(f"policy_fn returned log_probs of shape {log_probs.shape}; it must return ({n},)")
        features = None if output[2] is None else np.asarray(output[2], dtype=np.float32)
        if features is not None and (features.ndim != 2 or features.shape[0] != n):
            raise ValueError(f"policy_fn returned features of shape {features.shape}; it must return ({n}, F)")
        return actions.reshape(n, self.action_dim), log_probs.reshape(n), features

    def _member_tasks(self) -> list[str]:
        """Each member's task as its last reset set it (a multi-task env switches task on reset)."""
        return [_task_name(env, self.env_ids[group]) for env, group in zip(self.envs, self.group_ids, strict=True)]

    def _episode(
        self,
        j: int,
        task: str,
        flat: np.ndarray,
        actions: np.ndarray,
        log_probs: np.ndarray,
        rewards: np.ndarray,
        features: np.ndarray | None,
        length: int,
        terminal_features: bool,
    ) -> GroupEpisode:
        group = int(self.group_ids[j])
        h = None if features is None else features[j, : length + int(terminal_features)].copy()
        return GroupEpisode(
            observations=flat[j, : length + 1].copy(),
            actions=actions[j, :length].copy(),
            log_probs=log_probs[j, :length].copy(),
            features=h,
            success=bool(self.successes[j]),
            env_steps=int(self.env_steps[j]),
            episode_return=float(self.returns[j]),
            group=group,
            env_index=j,
            task=task,
            instruction=_instruction(self.envs[j]),
            seed=int(self.group_seeds[group]),
            rewards=rewards[j, :length].copy(),
        )

    def close(self) -> None:
        for env in self.envs:
            env.close()

    def __enter__(self) -> GroupRolloutEnv:
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.close()


def make_group_vec_env(
    env_ids: str | Sequence[str],
    n_groups: int,
    group_size: int,
    chunk_size: int = 1,
    seed: int = 0,
    env_kwargs: dict[str, Any] | None = None,
    instruction: bool | str | Sequence[str] = True,
    max_episode_steps: int | None = None,
    success_key: str | None = None,
    base_wrapper: Callable[[gym.Env], gym.Env] | None = None,
    n_workers: int | str = 1,
    pin_workers: bool = True,
) -> GroupRolloutEnv:
    """A :class:`GroupRolloutEnv` of ``gym.make(env_id) -> InstructionWrapper -> ActionChunkWrapper`` envs.

    With several env ids (one policy on many tasks, e.g. Meta-World MT10), groups are
    assigned to tasks round-robin: group ``k`` runs ``env_ids[k % len(env_ids)]``, so
    ``n_groups`` must be at least ``len(env_ids)``; a multiple of it gives every task
    the same number of groups.

    :param env_ids: one Gymnasium id, or a list of them (one task each).
    :param n_groups: groups per iteration.
    :param group_size: ``G``, rollouts per group (the paper uses 8).
    :param chunk_size: ``H``, env steps per action chunk.
    :param seed: base reset seed.
    :param env_kwargs: keyword arguments for every ``gym.make``; for Meta-World pass the
        same ``benchmark_seed`` to all envs of a run (this dict does that).
    :param instruction: ``True``: each env's own ``instruction`` attribute; a string or a
        list of strings (one per env id): explicit instructions; ``False``: no
        :class:`InstructionWrapper` (plain state observations).
    :param max_episode_steps: override of the registered time limit.
    :param success_key: info key of the env's success flag (see :class:`ActionChunkWrapper`);
        ``None`` reads ``is_success``, else Meta-World's ``success``.
    :param base_wrapper: applied to every ``gym.make`` result before the instruction and chunk
        wrappers, so it sees single env steps on raw observations (e.g. online PF-AWR's step recorder);
        read it with :meth:`GroupRolloutEnv.call_member_wrappers`. With workers it must pickle (a
        class defined at module level), as the envs are built in the worker processes.
    :param n_workers: processes the member envs step in (1: this process;
        :class:`~pfrl_gym.algos.rollout_workers.WorkerGroupRolloutEnv` otherwise), or ``"auto"``: one
        per CPU this process may use, at most one per env
        (:func:`~pfrl_gym.algos.rollout_workers.resolve_n_workers`). Same episodes either way.
    :param pin_workers: pin each worker to its own CPU where the process has exactly ``n_workers``
        (:func:`~pfrl_gym.algos.rollout_workers.worker_cpus`).
    """
    ids = [env_ids] if isinstance(env_ids, str) else list(env_ids)
    if not ids or not all(isinstance(env_id, str) for env_id in ids):
        raise ValueError(f"env_ids must be an env id or a non-empty list of env ids, got {env_ids!r}")
    _check_positive_int(n_groups, "n_groups")
    _check_positive_int(group_size, "group_size")
    if n_groups < len(ids):
        raise ValueError(
            f"n_groups={n_groups} is smaller than the {len(ids)} tasks, so some tasks would get no group; "
            f"use n_groups >= {len(ids)} (a multiple of it balances the tasks)"
        )
    instructions = _instructions(instruction, ids)
    make_kwargs = dict(env_kwargs or {})
    if max_episode_steps is not None:
        make_kwargs["max_episode_steps"] = int(max_episode_steps)
    group_env_ids = [ids[k % len(ids)] for k in range(n_groups)]
    specs = [
        MemberSpec(
            ids[k % len(ids)],
            make_kwargs,
            False if instruction is False else instructions[k % len(ids)],
            chunk_size,
            success_key,
        )
        for k in range(n_groups)
        for _ in range(group_size)
    ]
    if n_workers == AUTO_WORKERS:
        from pfrl_gym.algos.rollout_workers import resolve_n_workers

        n_workers = resolve_n_workers(n_workers, len(specs))
    _check_positive_int(n_workers, "n_workers")
    if n_workers > 1:
        from pfrl_gym.algos.rollout_workers import WorkerGroupRolloutEnv

        return WorkerGroupRolloutEnv(
            specs,
            group_size,
            seed=seed,
            env_ids=group_env_ids,
            n_workers=n_workers,
            pin_workers=pin_workers,
            base_wrapper=base_wrapper,
        )
    envs = [spec.build(base_wrapper) for spec in specs]
    return GroupRolloutEnv(envs, group_size, seed=seed, env_ids=group_env_ids)


# --- helpers ---------------------------------------------------------------------------------


def _check_positive_int(value: Any, name: str) -> None:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
        raise ValueError(f"{name} must be a positive int, got {value!r}")


def _instructions(instruction: bool | str | Sequence[str], ids: list[str]) -> list[str | None]:
    if isinstance(instruction, bool):
        return [None] * len(ids)
    if isinstance(instruction, str):
        instruction = [instruction]
    texts = list(instruction)
    if len(texts) != len(ids) or not all(isinstance(text, str) for text in texts):
        raise ValueError(f"instruction must be True, False, or one string per env id ({len(ids)}), got {instruction!r}")
    return texts


def _seed_counters(env_ids: list[str]) -> tuple[np.ndarray, np.ndarray]:
    """Per group: how many groups share its env id (``n_k``), and its rank among them (``r_k``)."""
    counts = np.array([env_ids.count(env_id) for env_id in env_ids], dtype=np.int64)
    ranks = np.array([env_ids[:k].count(env_id) for k, env_id in enumerate(env_ids)], dtype=np.int64)
    return counts, ranks


def _n_workers_setting(n_workers: int | str) -> int | str:
    """An algorithm's ``n_workers`` as it keeps it: ``"auto"`` as is (resolved when its envs are made), else an int."""
    return n_workers if n_workers == AUTO_WORKERS else int(n_workers)


def _call_wrappers(envs: Sequence[gym.Env], wrapper_type: type[gym.Wrapper], method: str) -> list[Any]:
    """``method()`` of the ``wrapper_type`` layer of each env (in this process, or in a rollout worker)."""
    return [getattr(_wrapper_layer(env, wrapper_type), method)() for env in envs]


def _wrapper_layer(env: gym.Env, wrapper_type: type[gym.Wrapper]) -> gym.Wrapper:
    """The ``wrapper_type`` layer of ``env``'s wrapper stack."""
    layer: gym.Env = env
    while isinstance(layer, gym.Wrapper):
        if isinstance(layer, wrapper_type):
            return layer
        layer = layer.env
    raise ValueError(
        f"{env} has no {wrapper_type.__name__} layer; build the group env with base_wrapper={wrapper_type.__name__}"
    )


def _env_id(env: gym.Env) -> str:
    return env.spec.id if env.spec is not None else type(env.unwrapped).__name__


def _task_name(env: gym.Env, env_id: str) -> str:
    return str(getattr(env.unwrapped, "task_name", None) or env_id)


def _instruction(env: gym.Env) -> str | None:
    """The instruction the policy sees: the InstructionWrapper's, else the env's own attribute."""
    try:
        return env.get_wrapper_attr("instruction")
    except AttributeError:
        return None


def _check_observation_space(space: spaces.Space) -> None:
    leaves = space.spaces.values() if isinstance(space, spaces.Dict) else [space]
    if not all(isinstance(leaf, spaces.Box) for leaf in leaves):
        raise ValueError(
            f"group envs need a Box observation space or a flat Dict of Boxes (InstructionWrapper's), got {space}"
        )


def _allocate(space: spaces.Space, n: int) -> ObservationBatch:
    if isinstance(space, spaces.Dict):
        return {key: np.zeros((n, *sub.shape), dtype=sub.dtype) for key, sub in space.spaces.items()}
    return np.zeros((n, *space.shape), dtype=space.dtype)


def _write(buffer: ObservationBatch, j: int, observation: Any) -> None:
    if isinstance(buffer, dict):
        for key, array in buffer.items():
            array[j] = observation[key]
    else:
        buffer[j] = observation


def _take(batch: ObservationBatch, index: np.ndarray) -> ObservationBatch:
    if isinstance(batch, dict):
        return {key: array[index] for key, array in batch.items()}
    return batch[index]


def _copy(batch: ObservationBatch) -> ObservationBatch:
    if isinstance(batch, dict):
        return {key: array.copy() for key, array in batch.items()}
    return batch.copy()


def _leaves(batch: ObservationBatch) -> list[np.ndarray]:
    return list(batch.values()) if isinstance(batch, dict) else [batch]
