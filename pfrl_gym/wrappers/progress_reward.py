"""Dense Progress-Field rewards for any goal-reaching Gymnasium env.

``ProgressRewardWrapper(gym.make(...))`` adds, at every step,
``info["progress_advantage"]`` (eq. progress_advantage with a one-step chunk)::

    A_t = -1 + V_bar(o_{t+1}, g) - V_bar(o_t, g)

and ``info["progress_value"] = V_bar(o_{t+1}, g)``; ``mode`` decides what the reward
becomes: ``"add"`` gives ``r + scale * A_t``, ``"replace"`` gives ``scale * A_t``,
``"info"`` leaves ``r`` alone (the env reward is kept in ``info["env_reward"]``
whenever it changes).

Shaping. ``r + (gamma V(s') - V(s)) - 1`` is potential-based shaping (Ng, Harada & Russell
1999) with potential ``V`` plus a constant step cost. Over an episode the discounted added
terms telescope: ``sum_t gamma^t (gamma V(s_{t+1}) - V(s_t) - 1) = gamma^T V(s_T) - V(s_0) -
(1 - gamma^T) / (1 - gamma)`` (``V(s_T) - V(s_0) - T`` at the default ``gamma = 1``, eq.
progress_advantage). The ``V`` part therefore does not change which policy is optimal for a
learner that discounts with the same ``gamma`` (pass the learner's, e.g. SAC's 0.99); the
``-1`` per step is the step cost that makes ``V`` count steps to the goal (it favours shorter
episodes, as "reach the goal" already does). ``potential="discounted"`` shapes with
``Phi = -(1 - gamma^d) / (1 - gamma)`` of the field's steps ``d = -V`` instead of ``V`` itself (the
same identity with ``Phi`` in place of ``V``; equal at ``gamma = 1``). ``tests/test_progress_reward.py``
checks the identities numerically.

Hindsight replay. For a goal env the wrapper also has ``compute_reward(achieved_goal,
desired_goal, info)``, the env's own reward shaped for any goal, so SB3's ``HerReplayBuffer``
gives a relabelled transition the progress term of its new goal: ``gamma V(ag', g') -
V(ag, g') - 1``. The achieved goal before the step, ``ag``, is read from
``info["progress_achieved_goal"]``, which every step adds; the buffer must keep the infos
(``replay_buffer_kwargs=dict(copy_info_dict=True)``), else ``compute_reward`` says so.

Goals. For a gymnasium-robotics ``GoalEnv`` (dict observations with
``achieved_goal``/``desired_goal``) state features come from ``achieved_goal`` and
goal features from ``desired_goal``; every finished episode is stored relabelled in
hindsight (its goal is where it ended, so a failed episode is a success for that
goal). Goal InfoNCE is off for goal envs (their terminals are different goals, not
one task's success), and a field created here takes the step count of eq. pf_step as an
upper bound (``success_targets="upper"``): a wandering episode's count to where it ended
exceeds the shortest way there, and fitting it exactly made ``V`` over a maze a patchwork
(``benchmarks/goal_envs.md``). For other envs the goal is the task's prototype (EMA of
successful terminal embeddings); until one exists the advantage is 0 and
``info["progress_ready"]`` is False.

The per-env bookkeeping lives in :class:`ProgressShaper`, shared by the
``gymnasium.Wrapper`` (one env) and the SB3 ``VecEnvWrapper`` form
(:mod:`pfrl_gym.wrappers.progress_vec`), which evaluates the field once per batch. The
one-env form reads the field through a numpy copy of its head
(:mod:`pfrl_gym.progress.numpy_head`), rebuilt after each field update, and steps its
bookkeeping on Python scalars (:meth:`ProgressShaper.step_one`): at one row per step torch's
per-operator cost exceeded a Meta-World physics step, and numpy's per-call cost on one-env
arrays was most of what remained (``benchmarks/wrapper_overhead.md``).
"""

from __future__ import annotations

import os
from collections.abc import Callable
from typing import Any

import gymnasium as gym
import numpy as np
import torch
from gymnasium import spaces

from pfrl_gym.data.trajectory import Trajectory
from pfrl_gym.progress import ProgressField
from pfrl_gym.progress.numpy_head import FieldSnapshot, supports_numpy
from pfrl_gym.wrappers.success import read_success

__all__ = ["ProgressRewardWrapper", "ProgressShaper", "MODES", "POTENTIALS", "is_goal_space"]

MODES = ("add", "replace", "info")
POTENTIALS = ("distance", "discounted")
_FIRST_ENV = np.zeros(1, dtype=np.int64)  # the env index of a one-env shaper
Features = Callable[[Any], np.ndarray]


def is_goal_space(space: spaces.Space) -> bool:
    """A gymnasium-robotics style goal observation space."""
    return isinstance(space, spaces.Dict) and {"achieved_goal", "desired_goal"} <= set(space.spaces)


class ProgressShaper:
    """Per-env episode buffers, field evaluation and the online-learning schedule for ``n_envs`` envs.

    :param observation_space: the (single) env's observation space.
    :param n_envs: number of envs stepped together.
    :param progress_field: a :class:`ProgressField`, a path to a saved one, or ``None`` to create
        one from the first observation (``field_kwargs`` passed on).
    :param mode: ``"add"``, ``"replace"`` or ``"info"``.
    :param scale: multiplier of the advantage in the reward.
    :param gamma: discount of the potential, ``A = -1 + gamma Phi(s') - Phi(s)``; the learner's
        discount makes the shaping potential-based under it (the learner's optimal policy unchanged,
        and with it an action gap that shrinks as ``gamma^d`` at ``d`` steps from the goal); 1 (the
        default) is the paper's undiscounted form, whose shortest-path steps score 0 and every other
        step less, whatever the learner's discount. On PointMaze_UMaze plain SAC (gamma 0.99) ended
        higher with 1 (0.88 vs 0.71 over 5 seeds, ``benchmarks/goal-envs/notes.md``, session 38).
    :param potential: ``Phi`` as a function of ``V`` (minus the field's steps to the goal, ``d = -V``):
        ``"distance"``, ``Phi = V`` (eq. progress_advantage); ``"discounted"``, ``Phi = -(1 - gamma^d) /
        (1 - gamma)``, the discounted return of ``d`` steps at the ``-1`` step cost, i.e. the optimal
        value of the shaped task under the learner's ``gamma`` where ``d`` is the true distance. Both are
        the same at ``gamma = 1``; see :meth:`potential_of`.
    :param learn: store finished episodes and update the field; ``False`` freezes it.
    :param features: ``obs -> vector`` for the state features; default: flatten the
        observation (``achieved_goal`` for goal envs).
    :param goal_features: ``obs -> vector`` of the goal (goal envs only; default ``desired_goal``).
    :param success_key: info key of the success flag (default: ``is_success`` or ``success``).
    :param task: task key of the episodes (for prototypes).
    :param update_every: update the field after every this many finished episodes.
    :param gradient_steps: field updates per update round.
    :param updates_per_step: when set, the field updates per env step (summed over envs) instead:
        each round makes ``updates_per_step`` times the env steps since the previous round (the
        fraction carried over), so the field's cost per env step is fixed whatever the episodes'
        length (``gradient_steps`` is then unused). Steps before ``learning_starts`` buy none.
        ``None`` (default): ``gradient_steps`` per round, i.e. per finished episode, which on a
        50-step episode is one update per env step and on a 300-step one a sixth.
    :param batch_size: field batch size.
    :param learning_starts: finished episodes before the first update round.
    :param field_kwargs: keyword arguments of a field created here (``hidden_dim`` defaults to 256
        here, not the paper's 512: the head runs at every env step; goal envs default to
        ``losses=("td", "step", "sub", "stitch")``, ``success_targets="upper"`` and
        ``target_tau=0.05``, each explained where it is set).
    """

    def __init__(
        self,
        observation_space: spaces.Space,
        n_envs: int = 1,
        progress_field: ProgressField | str | os.PathLike | None = None,
        mode: str = "add",
        scale: float = 1.0,
        learn: bool = True,
        features: Features | None = None,
        gamma: float = 1.0,
        potential: str = "distance",
        goal_features: Features | None = None,
        success_key: str | None = None,
        task: int | str = 0,
        update_every: int = 1,
        gradient_steps: int = 50,
        updates_per_step: float | None = None,
        batch_size: int = 256,
        learning_starts: int = 1,
        field_kwargs: dict[str, Any] | None = None,
    ):
        if mode not in MODES:
            raise ValueError(f"unknown mode {mode!r}; choose one of {MODES}")
        if isinstance(progress_field, str | os.PathLike):
            progress_field = ProgressField.load(progress_field)
        if not learn and progress_field is None:
            raise ValueError("learn=False needs a pretrained progress_field (a ProgressField or a path to one)")
        self.goal_env = is_goal_space(observation_space)
        self.observation_space = observation_space
        self.n_envs = n_envs
        self.field = progress_field
        if not 0.0 < gamma <= 1.0:
            raise ValueError(f"gamma must be in (0, 1], got {gamma}")
        if potential not in POTENTIALS:
            raise ValueError(f"unknown potential {potential!r}; choose one of {POTENTIALS}")
        self.mode, self.scale, self.learn, self.gamma = mode, float(scale), learn, float(gamma)
        self.potential = potential
        self.features = features or self._default_features
        self.goal_features = goal_features or (lambda obs: np.asarray(obs["desired_goal"], np.float32))
        self.success_key = success_key
        self.task = task
        self.update_every, self.gradient_steps = update_every, gradient_steps
        if updates_per_step is not None and not updates_per_step > 0:
            raise ValueError(
                f"updates_per_step must be positive (or None for gradient_steps per round), got {updates_per_step}"
            )
        self.updates_per_step = updates_per_step
        self._round_step = 0  # ``steps`` at the last update round (updates_per_step)
        self._update_credit = 0.0  # the fraction of an update that the last round carried over
        self.batch_size, self.learning_starts = batch_size, learning_starts
        self.field_kwargs = dict(field_kwargs or {})
        # raw observations are low-dimensional: a 256-wide head costs a quarter of the paper's
        # 512 per step, which is most of the wrapper's overhead (benchmarks/wrapper_overhead.md)
        self.field_kwargs.setdefault("hidden_dim", 256)
        if self.goal_env:
            # "stitch": TD toward goals from any stored episode, so states that no one episode joins
            # (an early learner's episodes cover the maze piecewise) get a distance instead of folding
            # onto each other (benchmarks/goal-envs/notes.md, session 36)
            self.field_kwargs.setdefault("losses", ("td", "step", "sub", "stitch"))
            # every stored episode is a hindsight success of where it ended; an exploring learner's
            # episode wanders, so its step count to that place only bounds the distance from above
            self.field_kwargs.setdefault("success_targets", "upper")
            # the step counts above only bound distances from above, so the distance scale grows by TD
            # alone, about one target-head lag per step of distance: at the paper's soft-update rate
            # (0.005) a few thousand online updates leave V a bump around the goal, flat beyond it
            # (benchmarks/goal-envs/probes/maze_scale_probe.log: UMaze scale 36 of ~106 steps after
            # 6000 updates; at 0.05 it reaches the scale, and orders the maze better than Euclidean
            # distance, after 3000); 0.2 is faster again (Spearman 0.95 at 500 updates) and got plain SAC to
            # 0.8 on UMaze in a median 10k env steps, not 18k, but over PointMaze_Medium's 100k it ended
            # lower than 0.05 on 4 of 5 seeds (benchmarks/goal-envs/notes.md, session 41)
            self.field_kwargs.setdefault("target_tau", 0.05)
        self.episodes: list[list[np.ndarray]] = [[] for _ in range(n_envs)]
        self.goals: list[np.ndarray | None] = [None] * n_envs
        self.values = np.zeros(n_envs, dtype=np.float32)
        self.ready = np.zeros(n_envs, dtype=bool)
        self.finished_episodes = 0
        self.steps = 0
        self.last_metrics: dict[str, float] = {}
        self._field_snapshot: FieldSnapshot | None = None
        self._goal_embedding: tuple[FieldSnapshot, np.ndarray] | None = None  # one-env form: (snapshot, z_goal)

    # ---------------------------------------------------------------- features
    def _default_features(self, obs: Any) -> np.ndarray:
        if self.goal_env:
            return np.asarray(obs["achieved_goal"], np.float32).ravel()
        return spaces.flatten(self.observation_space, obs).astype(np.float32)

    def _state_features(self, observations: list[Any], env_indices: np.ndarray) -> np.ndarray:
        """``(n, F)`` float32 features of one observation per listed env, checked for NaN/inf."""
        if self.features == self._default_features and isinstance(self.observation_space, spaces.Box):
            states = np.asarray(observations, dtype=np.float32).reshape(len(observations), -1)
        else:
            states = np.stack([np.asarray(self.features(obs), dtype=np.float32).ravel() for obs in observations])
        if not np.isfinite(states).all():
            row, column = np.argwhere(~np.isfinite(states))[0]
            raise ValueError(
                f"observation of env {int(env_indices[row])} at step {self.steps} contains NaN or inf "
                f"(first bad entry at feature index {int(column)}); the env or the features= callable produced it"
            )
        return states

    def _ensure_field(self, feature_dim: int) -> ProgressField:
        if self.field is None:
            self.field = ProgressField(feature_dim=feature_dim, **self.field_kwargs)
        return self.field

    def _checked_field(self, feature_dim: int) -> ProgressField:
        """The field (created on first use), after checking that it reads ``feature_dim`` features."""
        field = self._ensure_field(feature_dim)
        if feature_dim != field.feature_dim:
            raise ValueError(
                f"observations give {feature_dim} features but the progress field reads {field.feature_dim}; "
                f"pass a field built with feature_dim={feature_dim} or a features= callable that matches it"
            )
        return field

    # ------------------------------------------------------------------ values
    def _snapshot(self, field: ProgressField) -> FieldSnapshot | None:
        """The numpy copy of a CPU field's target head for the one-env form, rebuilt after each field update.

        ``None`` (use torch) for several envs, whose batched torch forward is cheaper per row, for a
        field on an accelerator and for heads without a numpy form.
        """
        if self.n_envs != 1 or field.device.type != "cpu" or not supports_numpy(field.target_head):
            return None
        snapshot = self._field_snapshot
        if snapshot is None or snapshot.field is not field or not snapshot.current():
            snapshot = self._field_snapshot = FieldSnapshot(field)
        return snapshot

    def _values(self, states: np.ndarray, env_indices: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``V_bar(o, g)`` for one state per listed env, and whether a goal exists for it.

        The one-env form reads a CPU metric field through its numpy snapshot
        (:mod:`pfrl_gym.progress.numpy_head`): the torch head's values to float32 rounding, without
        torch's per-operator cost at one row per step (nor a ``no_grad`` context's, about 4 us,
        which only the torch branches enter).
        """
        field = self._checked_field(states.shape[1])
        snapshot = self._snapshot(field)
        values = np.zeros(len(env_indices), dtype=np.float32)
        ready = np.zeros(len(env_indices), dtype=bool)
        if self.goal_env:
            goals = np.stack([self.goals[i] for i in env_indices])
            if snapshot is None:
                values = field.value(states, goals, target=True)
            else:
                embeddings = snapshot.embed(np.concatenate([states, goals]))
                values = snapshot.value(embeddings[: len(states)], embeddings[len(states) :])
            return values.astype(np.float32), np.ones(len(env_indices), dtype=bool)
        if field.prototype_ready(self.task):
            task_index = field.task_index(self.task)
            if snapshot is None:
                with torch.no_grad():
                    prototype = field.prototypes.get(task_index)
                    z = field.target_head.embed(torch.as_tensor(states, device=field.device))
                    values = field.target_head.score(z, prototype).cpu().numpy().astype(np.float32)
            else:
                values = snapshot.value(snapshot.embed(states), snapshot.prototype(task_index)).astype(np.float32)
            ready[:] = True
        return values, ready

    def _value_one(self, state: np.ndarray) -> tuple[float, bool]:
        """``V_bar(o, g)`` of the one env's ``(F,)`` state and whether a goal exists, as Python scalars.

        Through the numpy snapshot one row at a time; a goal env's goal embedding is computed
        once per episode and snapshot (the goal is fixed within an episode), so each step embeds
        one row. Without a snapshot (accelerator field, a head with no numpy form) it is
        :meth:`_values` on one row.
        """
        field = self._checked_field(len(state))
        snapshot = self._snapshot(field)
        if snapshot is None:
            values, ready = self._values(state[None], _FIRST_ENV)
            return float(values[0]), bool(ready[0])
        if self.goal_env:
            if self._goal_embedding is None or self._goal_embedding[0] is not snapshot:
                self._goal_embedding = (snapshot, snapshot.embed(self.goals[0]))
            goal = self._goal_embedding[1]
        elif field.prototype_ready(self.task):
            goal = snapshot.prototype(field.task_index(self.task))
        else:
            return 0.0, False
        return float(np.float32(snapshot.value(snapshot.embed(state), goal))), True

    # --------------------------------------------------------------- lifecycle
    def on_reset(self, observations: list[Any], env_indices: np.ndarray) -> list[dict[str, Any]]:
        """Start new episodes for ``env_indices``; returns the info entries to add."""
        states = self._state_features(observations, env_indices)
        for obs, i, state in zip(observations, env_indices, states, strict=True):
            self.episodes[i] = [state]
            if self.goal_env:
                goal = np.asarray(self.goal_features(obs), np.float32).ravel()
                if not np.isfinite(goal).all():
                    raise ValueError(
                        f"the goal of env {int(i)} at reset contains NaN or inf; the env's desired_goal or the "
                        "goal_features= callable produced it"
                    )
                self.goals[i] = goal
                self._goal_embedding = None
        self.values[env_indices], self.ready[env_indices] = self._values(states, env_indices)
        return [{"progress_value": float(self.values[i]), "progress_ready": bool(self.ready[i])} for i in env_indices]

    def on_step(
        self,
        next_observations: list[Any],
        rewards: np.ndarray,
        dones: np.ndarray,
        infos: list[dict[str, Any]],
    ) -> np.ndarray:
        """Shape one step of all envs in place of ``infos``; returns the new rewards.

        ``next_observations[i]`` must be the observation the step reached (for a finished
        episode the terminal observation, not the next episode's reset).
        """
        successes = [read_success(info, self.success_key) for info in infos]
        env_indices = np.arange(self.n_envs)
        states = self._state_features(next_observations, env_indices)
        next_values, next_ready = self._values(states, env_indices)
        ready = self.ready & next_ready
        advantages = np.where(ready, self._advantage(self.values, next_values), 0.0).astype(np.float32)
        rewards = np.asarray(rewards, dtype=np.float32)
        shaped = self._shape(rewards, advantages)
        for i, info in enumerate(infos):
            self._record_step(
                i, states[i], float(advantages[i]), float(next_values[i]), bool(ready[i]), rewards[i], info
            )
        self.values, self.ready = next_values, next_ready
        self.steps += 1
        for i in np.flatnonzero(dones):
            self._finish_episode(i, successes[i])
        return shaped

    def step_one(self, next_observation: Any, reward: float, done: bool, info: dict[str, Any]) -> float:
        """:meth:`on_step` of a one-env shaper on Python scalars: the same info entries, values to float32 rounding.

        The ``gymnasium.Wrapper``'s path: at one env the per-env arrays' numpy calls cost as much
        as the field's forward (``benchmarks/wrapper_overhead.md``). The advantage is computed
        in double precision and rounded once, and the head runs its one-row form, so values can
        differ from :meth:`on_step`'s in the last float32 bit.
        """
        if self.n_envs != 1:
            raise ValueError(f"step_one steps a one-env shaper; this one has {self.n_envs} envs (use on_step)")
        success = read_success(info, self.success_key)
        state = self._state_features([next_observation], _FIRST_ENV)[0]
        next_value, next_ready = self._value_one(state)
        ready = next_ready and bool(self.ready[0])
        advantage = float(np.float32(self._advantage(float(self.values[0]), next_value))) if ready else 0.0
        self._record_step(0, state, advantage, next_value, ready, reward, info)
        self.values[0], self.ready[0] = next_value, next_ready
        self.steps += 1
        if done:
            self._finish_episode(0, success)
        return float(np.float32(self._shape(np.float32(reward), np.float32(advantage))))

    def _record_step(
        self,
        env_index: int,
        state: np.ndarray,
        advantage: float,
        value: float,
        ready: bool,
        reward: float,
        info: dict[str, Any],
    ) -> None:
        """Append the reached state to the env's episode and write the step's entries into ``info``.

        The progress entries, and the env's own reward (float32) wherever ``mode`` changes the reward.
        """
        episode = self.episodes[env_index]
        if self.goal_env and self.features == self._default_features:
            info["progress_achieved_goal"] = episode[-1]
        episode.append(state)
        info["progress_advantage"] = advantage
        info["progress_value"] = value
        info["progress_ready"] = ready
        if self.mode != "info":
            info["env_reward"] = float(np.float32(reward))

    def potential_of(self, values: np.ndarray | float) -> np.ndarray | float:
        """The shaping potential ``Phi`` of field values ``V`` (``potential`` in the class docstring).

        ``"discounted"`` reads ``d = max(-V, 0)`` as steps to the goal and gives ``-(1 - gamma^d) /
        (1 - gamma)``: a learner with discount ``gamma`` paying 1 per step values a state ``d``
        shortest steps from the goal at exactly that, so with a true distance the shaped return
        ``Q(s, a) - Phi(s)`` is the advantage (0 along shortest paths) and the critic fits a residual
        near zero instead of ``d - (1 - gamma^d) / (1 - gamma)``, which grows to tens over a maze.
        """
        if self.potential == "distance" or self.gamma == 1.0:
            return values
        steps = np.maximum(-np.asarray(values, dtype=np.float64), 0.0)
        return -(1.0 - self.gamma**steps) / (1.0 - self.gamma)

    def _advantage(self, values: np.ndarray, next_values: np.ndarray) -> np.ndarray:
        """``A = -1 + gamma Phi(s') - Phi(s)`` (eq. progress_advantage for one step, discounted potential)."""
        return -1.0 + self.gamma * self.potential_of(next_values) - self.potential_of(values)

    def _shape(self, rewards: np.ndarray, advantages: np.ndarray) -> np.ndarray:
        """The reward ``mode`` gives: ``r + scale A``, ``scale A`` or ``r``."""
        if self.mode == "add":
            return rewards + self.scale * advantages
        if self.mode == "replace":
            return self.scale * advantages
        return rewards

    @torch.no_grad()
    def relabelled_rewards(
        self,
        achieved_goal: np.ndarray,
        desired_goal: np.ndarray,
        infos: Any,
        env_compute_reward: Callable[[np.ndarray, np.ndarray, Any], Any],
    ) -> np.ndarray:
        """Shaped rewards of goal-env transitions for a (relabelled) ``desired_goal``.

        ``achieved_goal`` is the goal reached by each step (``ag'``) and ``env_compute_reward``
        the env's own ``compute_reward``; the achieved goal before the step comes from each
        info's ``progress_achieved_goal``. The value is read from the current field, so it is
        what a fresh evaluation of that transition gives now.
        """
        if not self.goal_env:
            raise TypeError("compute_reward is defined for goal envs (achieved_goal / desired_goal observations) only")
        if self.features != self._default_features:
            raise ValueError(
                "compute_reward needs the default goal-env features (the achieved goal); a custom features= "
                "callable cannot be applied to HER's relabelled goals"
            )
        achieved = np.asarray(achieved_goal, np.float32).reshape(-1, self.observation_space["achieved_goal"].shape[0])
        desired = np.asarray(desired_goal, np.float32).reshape(achieved.shape)
        infos = [infos] if isinstance(infos, dict) else list(infos)
        missing = [i for i, info in enumerate(infos) if "progress_achieved_goal" not in info]
        if missing or len(infos) != len(achieved):
            raise ValueError(
                f"compute_reward got {len(achieved)} transitions and {len(infos)} infos, {len(missing)} of them "
                "without 'progress_achieved_goal' (the achieved goal before the step, which every wrapped step "
                "adds); with SB3's HerReplayBuffer pass replay_buffer_kwargs=dict(copy_info_dict=True) to keep them"
            )
        if not len(achieved):  # an empty batch (a HER buffer that relabels none of its samples)
            return np.zeros(0, np.float32)
        one = np.ndim(achieved_goal) == 1
        env_rewards = env_compute_reward(achieved_goal, desired_goal, infos[0] if one else infos)
        previous = np.stack([np.asarray(info["progress_achieved_goal"], np.float32) for info in infos])
        field = self._ensure_field(achieved.shape[1])
        # one forward for the goals before and after each step and the goal they are measured to
        rows = field._features(np.concatenate([previous, achieved, desired]), None)  # checked: shape, finite
        z_before, z_after, z_goal = field.target_head.embed(rows).split(len(achieved))
        values, next_values = (field.target_head.score(z, z_goal).cpu().numpy() for z in (z_before, z_after))
        advantages = self._advantage(values, next_values).astype(np.float32)
        return self._shape(np.asarray(env_rewards, np.float32).reshape(-1), advantages)

    def _finish_episode(self, env_index: int, success: bool) -> None:
        observations = np.stack(self.episodes[env_index])
        self.episodes[env_index] = []
        if not self.learn or len(observations) < 2:
            return
        field = self._ensure_field(observations.shape[1])
        # goal envs: relabel in hindsight; the episode reached wherever it ended
        trajectory = Trajectory(
            observations,
            success=True if self.goal_env else success,
            task=self.task,
            info={"source": "online", "hindsight": self.goal_env and not success},
        )
        field.add(trajectory)
        self.finished_episodes += 1
        if self.finished_episodes < self.learning_starts:
            self._round_step = self.steps
        elif self.finished_episodes % self.update_every == 0:
            for _ in range(self._updates_due()):
                self.last_metrics = field.update(self.batch_size)
            self._refresh_cached_values()

    def _updates_due(self) -> int:
        """Field updates of this round: ``gradient_steps``, or ``updates_per_step`` per env step since the last."""
        if self.updates_per_step is None:
            return self.gradient_steps
        # one ``steps`` tick (on_step / step_one) advances every one of the n_envs envs by an env step
        self._update_credit += self.updates_per_step * (self.steps - self._round_step) * self.n_envs
        self._round_step = self.steps
        due = int(self._update_credit)
        self._update_credit -= due
        return due

    def _refresh_cached_values(self) -> None:
        """Re-evaluate the values cached for running episodes after the field changed."""
        running = np.array([i for i in range(self.n_envs) if self.episodes[i]], dtype=np.int64)
        if len(running):
            states = np.stack([self.episodes[i][-1] for i in running])
            self.values[running], self.ready[running] = self._values(states, running)


class ProgressRewardWrapper(gym.Wrapper, gym.utils.RecordConstructorArgs):
    """Adds Progress-Field advantages to any goal-reaching env's steps (see the module docstring).

    ``env = ProgressRewardWrapper(gym.make("pfrl_gym/MetaWorld-reach-v3"))`` works with any
    SB3 algorithm. ``shaper_options`` are the remaining :class:`ProgressShaper` arguments
    (``features``, ``success_key``, ``update_every``, ``gradient_steps``, ``field_kwargs``, ...);
    ``task`` defaults to the env's ``task_name`` (or its id).
    """

    def __init__(
        self,
        env: gym.Env,
        progress_field: ProgressField | str | os.PathLike | None = None,
        mode: str = "add",
        scale: float = 1.0,
        learn: bool = True,
        **shaper_options: Any,
    ):
        gym.utils.RecordConstructorArgs.__init__(
            self, progress_field=progress_field, mode=mode, scale=scale, learn=learn, **shaper_options
        )
        gym.Wrapper.__init__(self, env)
        shaper_options.setdefault("task", None)
        if shaper_options["task"] is None:
            shaper_options["task"] = default_task(env)
        self.shaper = ProgressShaper(env.observation_space, 1, progress_field, mode, scale, learn, **shaper_options)

    @property
    def progress_field(self) -> ProgressField | None:
        return self.shaper.field

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        obs, info = self.env.reset(seed=seed, options=options)
        info = {**info, **self.shaper.on_reset([obs], np.array([0]))[0]}
        return obs, info

    def compute_reward(self, achieved_goal: np.ndarray, desired_goal: np.ndarray, info: Any) -> np.ndarray | float:
        """The env's ``compute_reward`` shaped for ``desired_goal`` (hindsight replay; module docstring).

        Batched like gymnasium-robotics' (``(N, goal_dim)`` goals and ``N`` infos, as SB3's
        ``HerReplayBuffer`` calls it) or one transition (``(goal_dim,)`` goals and one info dict).
        """
        shaped = self.shaper.relabelled_rewards(
            achieved_goal, desired_goal, info, lambda *args: self.env.unwrapped.compute_reward(*args)
        )
        return float(shaped[0]) if np.ndim(achieved_goal) == 1 else shaped

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        info = dict(info)
        return obs, self.shaper.step_one(obs, reward, terminated or truncated, info), terminated, truncated, info


def default_task(env: gym.Env | None) -> int | str:
    """The env's ``task_name`` attribute, else its registered id, else 0."""
    if env is None:
        return 0
    task = getattr(env.unwrapped, "task_name", None)
    if task is None and env.spec is not None:
        task = env.spec.id
    return task if task is not None else 0
