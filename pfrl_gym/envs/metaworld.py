"""Meta-World v3 tasks as ``pfrl_gym/MetaWorld-<task>`` envs, with Meta-World's scripted experts.

One env id per MT1 task (all 50 of Meta-World v3), e.g. ``pfrl_gym/MetaWorld-peg-insert-side-v3``::

    env = gym.make("pfrl_gym/MetaWorld-reach-v3")          # after ``import pfrl_gym``
    obs, info = env.reset(seed=7)                           # variation 7 % 50, always the same start
    obs, info = env.reset(options={"task_idx": 3})          # variation 3
    obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
    info["is_success"]                                      # bool; Meta-World's info["success"] is a float

Meta-World draws a task's 50 variations (object and goal placements) when its
benchmark is built, from numpy's global RNG. :class:`MetaWorldEnv` builds them
with ``metaworld.MT1(task, seed=benchmark_seed)``, so every env of a run, in
every process, holds the same 50 variations and "variation k" names one start
everywhere (METHOD.md, practical notes on Meta-World). A reset sets the chosen
variation with ``set_task`` and no task sampling, which reproduces the start
bit for bit; identical actions then give identical rollouts.

Speed. Meta-World's ``touching_object`` (called by the reward of most grasping tasks every
step) walks every MuJoCo contact twice in Python; on coffee-pull that was 22% of a rollout's
time, more than ``mj_step``. :func:`bind_fast_contact_check` replaces it on each env with
:func:`touching_object`, which selects the pad-object contacts with one array comparison and
sums their forces in the same order, so rewards are bit-identical (a test checks it).

Registration is cheap: this module imports Meta-World only when an env or an
expert is made.
"""

from __future__ import annotations

import functools
import os
import warnings
from typing import TYPE_CHECKING, Any, Literal

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from pfrl_gym.envs.experts import register_expert
from pfrl_gym.envs.rendering import prefer_headless_gl

if TYPE_CHECKING:
    from metaworld.types import Task

__all__ = [
    "METAWORLD_TASKS",
    "MT10_TASKS",
    "METAWORLD_INSTRUCTIONS",
    "METAWORLD_ID_PREFIX",
    "METAWORLD_HORIZON",
    "METAWORLD_OBS_DIM",
    "NUM_VARIATIONS",
    "MetaWorldEnv",
    "MetaWorldExpert",
    "bind_fast_contact_check",
    "touching_object",
    "MULTITASK_BENCHMARKS",
    "benchmark_tasks",
    "metaworld_env_id",
    "register_metaworld_envs",
    "reset_start",
    "task_variations",
]

METAWORLD_ID_PREFIX = "pfrl_gym/MetaWorld-"
NUM_VARIATIONS = 50
"""Variations per task: Meta-World's ``_N_GOALS``."""
METAWORLD_HORIZON = 500
"""Meta-World's episode length (``SawyerXYZEnv.max_path_length``), the registered ``max_episode_steps``."""
METAWORLD_OBS_DIM = 39
"""Meta-World's observation size (``MetaWorldEnv(relative_positions=True)`` appends 9 more)."""
# relative_positions: goal - hand, object - hand, goal - object (hand 0:3, first object 4:7, goal 36:39)
_MINUENDS = np.r_[36:39, 4:7, 36:39]
_SUBTRAHENDS = np.r_[0:3, 0:3, 4:7]

# Meta-World v3's MT1 / MT50 task names, in Meta-World's order (``metaworld.MT1.ENV_NAMES``).
# Hard-coded so that registration does not import Meta-World; a test checks them against it.
METAWORLD_TASKS: tuple[str, ...] = (
    "assembly-v3",
    "basketball-v3",
    "bin-picking-v3",
    "box-close-v3",
    "button-press-topdown-v3",
    "button-press-topdown-wall-v3",
    "button-press-v3",
    "button-press-wall-v3",
    "coffee-button-v3",
    "coffee-pull-v3",
    "coffee-push-v3",
    "dial-turn-v3",
    "disassemble-v3",
    "door-close-v3",
    "door-lock-v3",
    "door-open-v3",
    "door-unlock-v3",
    "hand-insert-v3",
    "drawer-close-v3",
    "drawer-open-v3",
    "faucet-open-v3",
    "faucet-close-v3",
    "hammer-v3",
    "handle-press-side-v3",
    "handle-press-v3",
    "handle-pull-side-v3",
    "handle-pull-v3",
    "lever-pull-v3",
    "pick-place-wall-v3",
    "pick-out-of-hole-v3",
    "pick-place-v3",
    "plate-slide-v3",
    "plate-slide-side-v3",
    "plate-slide-back-v3",
    "plate-slide-back-side-v3",
    "peg-insert-side-v3",
    "peg-unplug-side-v3",
    "soccer-v3",
    "stick-push-v3",
    "stick-pull-v3",
    "push-v3",
    "push-wall-v3",
    "push-back-v3",
    "reach-v3",
    "reach-wall-v3",
    "shelf-place-v3",
    "sweep-into-v3",
    "sweep-v3",
    "window-open-v3",
    "window-close-v3",
)

# Meta-World's MT10 tasks, in Meta-World's order (``metaworld.env_dict.MT10_V3``).
MT10_TASKS: tuple[str, ...] = (
    "reach-v3",
    "push-v3",
    "pick-place-v3",
    "door-open-v3",
    "drawer-open-v3",
    "drawer-close-v3",
    "button-press-topdown-v3",
    "peg-insert-side-v3",
    "window-open-v3",
    "window-close-v3",
)

# Multi-task envs: one env id per Meta-World multi-task benchmark, every task behind one env
# (pfrl_gym.envs.metaworld_multitask), e.g. ``pfrl_gym/MetaWorld-MT10-v3``.
MULTITASK_BENCHMARKS: dict[str, tuple[str, ...]] = {"MT10-v3": MT10_TASKS, "MT50-v3": METAWORLD_TASKS}

# One short instruction per task. Similar tasks share their verbs and nouns ("pick up ... and
# place it", "push the puck", "press the button", "past the wall") so that a language-conditioned
# policy or progress field can transfer between them.
METAWORLD_INSTRUCTIONS: dict[str, str] = {
    "assembly-v3": "pick up the nut and place it onto the peg",
    "basketball-v3": "pick up the ball and place it into the hoop",
    "bin-picking-v3": "pick up the puck and place it into the other bin",
    "box-close-v3": "pick up the lid and place it onto the box",
    "button-press-topdown-v3": "press the button from the top",
    "button-press-topdown-wall-v3": "press the button from the top past the wall",
    "button-press-v3": "press the button",
    "button-press-wall-v3": "press the button past the wall",
    "coffee-button-v3": "press the button on the coffee machine",
    "coffee-pull-v3": "pull the mug away from the coffee machine",
    "coffee-push-v3": "push the mug under the coffee machine",
    "dial-turn-v3": "turn the dial",
    "disassemble-v3": "pick up the nut and remove it from the peg",
    "door-close-v3": "close the door",
    "door-lock-v3": "turn the lock to lock the door",
    "door-open-v3": "open the door",
    "door-unlock-v3": "turn the lock to unlock the door",
    "hand-insert-v3": "insert the gripper into the hole",
    "drawer-close-v3": "close the drawer",
    "drawer-open-v3": "open the drawer",
    "faucet-open-v3": "turn the faucet handle to open the faucet",
    "faucet-close-v3": "turn the faucet handle to close the faucet",
    "hammer-v3": "pick up the hammer and hit the nail",
    "handle-press-side-v3": "press the handle down from the side",
    "handle-press-v3": "press the handle down",
    "handle-pull-side-v3": "pull the handle up from the side",
    "handle-pull-v3": "pull the handle up",
    "lever-pull-v3": "pull the lever up",
    "pick-place-wall-v3": "pick up the puck and place it at the goal past the wall",
    "pick-out-of-hole-v3": "pick up the puck and lift it out of the hole",
    "pick-place-v3": "pick up the puck and place it at the goal",
    "plate-slide-v3": "slide the plate into the cabinet",
    "plate-slide-side-v3": "slide the plate into the cabinet from the side",
    "plate-slide-back-v3": "slide the plate out of the cabinet",
    "plate-slide-back-side-v3": "slide the plate out of the cabinet to the side",
    "peg-insert-side-v3": "insert the peg into the side hole",
    "peg-unplug-side-v3": "pull the peg out of the side hole",
    "soccer-v3": "push the ball into the goal",
    "stick-push-v3": "pick up the stick and push the thermos to the goal",
    "stick-pull-v3": "pick up the stick and pull the thermos to the goal",
    "push-v3": "push the puck to the goal",
    "push-wall-v3": "push the puck to the goal past the wall",
    "push-back-v3": "pull the puck back to the goal",
    "reach-v3": "reach the goal",
    "reach-wall-v3": "reach the goal past the wall",
    "shelf-place-v3": "pick up the puck and place it on the shelf",
    "sweep-into-v3": "sweep the puck into the hole",
    "sweep-v3": "sweep the puck off the table",
    "window-open-v3": "slide the window open",
    "window-close-v3": "slide the window closed",
}

_POLICY_GAIN_WARNING = r"Constant\(s\) may be too high"
"""Meta-World's scripted policies warn on every saturated action; the env clips it anyway."""


def metaworld_env_id(task_name: str) -> str:
    """The pfrl_gym env id of a Meta-World task, e.g. ``"reach-v3"`` -> ``"pfrl_gym/MetaWorld-reach-v3"``."""
    check_task_name(task_name)
    return METAWORLD_ID_PREFIX + task_name


def task_variations(env: gym.Env) -> int:
    """How many task variations ``env`` has (each is a ``reset(options={"task_idx": k})``).

    The evaluation protocol runs each variation once with deterministic actions.
    """
    count = getattr(env.unwrapped, "num_variations", None)
    if count is None:
        raise ValueError(
            f"{env.unwrapped} has no `num_variations` attribute, so it has no indexed task variations; "
            "use a pfrl_gym/MetaWorld-* env or give the env class a `num_variations` attribute."
        )
    return int(count)


@functools.cache
def benchmark_tasks(task_name: str, benchmark_seed: int = 0) -> tuple[Task, ...]:
    """Meta-World's 50 variations of one task, drawn as ``metaworld.MT1(task_name, seed=benchmark_seed)``.

    Cached per process: building them takes about a second (50 resets of a
    throw-away env). Meta-World restores numpy's global RNG state afterwards.
    """
    import metaworld

    check_task_name(task_name)
    return tuple(metaworld.MT1(task_name, seed=benchmark_seed).train_tasks)


def check_task_name(task_name: str) -> None:
    if task_name not in METAWORLD_INSTRUCTIONS:
        raise ValueError(
            f"unknown Meta-World task {task_name!r}; use one of the 50 MT1 names, e.g. 'reach-v3' or "
            f"'peg-insert-side-v3' (all in pfrl_gym.envs.metaworld.METAWORLD_TASKS)."
        )


def reset_start(seed: int | None, options: dict[str, Any] | None, count: int, rng: np.random.Generator) -> int:
    """The start a reset picks among ``count``: ``options["task_idx"]``, else ``seed % count``, else one from ``rng``.

    :raises ValueError: for an option other than ``task_idx`` or a ``task_idx`` outside ``[0, count)``.
    """
    options = options or {}
    unknown = set(options) - {"task_idx"}
    if unknown:
        raise ValueError(f"unknown reset option(s) {sorted(unknown)}; the only option is 'task_idx'")
    if "task_idx" in options:
        task_idx = options["task_idx"]
        valid = isinstance(task_idx, (int, np.integer)) and not isinstance(task_idx, bool)
        if not valid or not 0 <= task_idx < count:
            raise ValueError(f"options['task_idx'] must be an int in [0, {count}), got {task_idx!r}")
        return int(task_idx)
    if seed is not None:
        return int(seed) % count
    return int(rng.integers(count))


def touching_object(sawyer_env: Any, object_geom_id: int, pad_geom_ids: tuple[int, int] | None = None) -> bool:
    """Whether both gripper pads push on the geom ``object_geom_id`` (Meta-World's ``SawyerXYZEnv.touching_object``).

    The same rule as Meta-World's: the normal forces (``efc_force`` at each contact's
    ``efc_address``) of the contacts between a pad and the object, summed in contact order,
    must be positive for both pads. The contacts are picked with array comparisons on
    ``data.contact.geom`` instead of a Python loop over contact objects.

    :param pad_geom_ids: the left and right pad geoms (``None``: looked up by name).
    """
    data = sawyer_env.data
    pads = _pad_geom_ids(sawyer_env) if pad_geom_ids is None else pad_geom_ids
    contacts = data.contact
    geoms = contacts.geom
    on_object = (geoms == object_geom_id).any(axis=1)
    addresses = contacts.efc_address
    forces = data.efc_force
    pad_forces = [sum(forces[a] for a in addresses[on_object & (geoms == pad).any(axis=1)]) for pad in pads]
    return 0 < pad_forces[0] and 0 < pad_forces[1]


def bind_fast_contact_check(sawyer_env: Any) -> None:
    """Make ``sawyer_env.touching_object`` :func:`touching_object` (this instance only; same results)."""
    sawyer_env.touching_object = functools.partial(touching_object, sawyer_env, pad_geom_ids=_pad_geom_ids(sawyer_env))


def _pad_geom_ids(sawyer_env: Any) -> tuple[int, int]:
    return sawyer_env.data.geom("leftpad_geom").id, sawyer_env.data.geom("rightpad_geom").id


class MetaWorldEnv(gym.Env):
    """One Meta-World v3 task with its 50 variations, goal visible (MT1 observations).

    Observations are Meta-World's 39 numbers (hand xyz, gripper opening, two
    object poses, the same 18 from the previous step, goal xyz) as float32; with
    ``relative_positions`` nine more follow: goal - hand, object - hand and goal - object
    (the first object's position), the differences a reaching or placing controller acts on.
    Actions are ``[dx, dy, dz, gripper]`` in ``[-1, 1]`` (clipped). The episode
    terminates on success when ``terminate_on_success`` and is truncated by
    Meta-World at ``max_episode_steps = 500`` steps (the registered
    ``max_episode_steps`` is the same 500, so both truncate on the same step).

    ``reset(seed=s)`` picks variation ``s % 50``, ``reset(options={"task_idx": k})``
    picks variation ``k`` (and wins over the seed), and a plain ``reset()`` draws
    a variation from the env's seeded RNG.

    :param task_name: a Meta-World v3 task, e.g. ``"reach-v3"`` (see ``METAWORLD_TASKS``).
    :param reward_type: ``"dense"`` for Meta-World's hand-shaped reward (in [0, 10]) or
        ``"sparse"`` for 1.0 on success steps and 0.0 elsewhere.
    :param terminate_on_success: end the episode (``terminated=True``) on the first success.
    :param benchmark_seed: seed of the 50 variations; keep it the same for every env of a run.
    :param relative_positions: append the three difference vectors above to the observation.
        A network given only absolute positions has to learn the subtraction from the few goal
        placements its demonstrations show; on reach-v3 from 10 demonstrations the differences
        raised a plain MLP learner from 0.46 to 0.64 (benchmarks/imitation.md).
    :param render_mode: ``None`` or ``"rgb_array"`` (offscreen MuJoCo; EGL is chosen when no
        ``MUJOCO_GL`` and no display is set).
    :param camera_name: MuJoCo camera for rendering; ``None`` is MuJoCo's free camera (upright).
        Meta-World's ``"corner"`` camera renders its image upside down.
    :param width: rendered image width.
    :param height: rendered image height.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 80}
    num_variations = NUM_VARIATIONS

    def __init__(
        self,
        task_name: str = "reach-v3",
        reward_type: Literal["dense", "sparse"] = "dense",
        terminate_on_success: bool = True,
        benchmark_seed: int = 0,
        relative_positions: bool = False,
        render_mode: str | None = None,
        camera_name: str | None = None,
        width: int = 480,
        height: int = 480,
    ):
        check_task_name(task_name)
        if reward_type not in ("dense", "sparse"):
            raise ValueError(f"reward_type must be 'dense' or 'sparse', got {reward_type!r}")
        if isinstance(benchmark_seed, bool) or not isinstance(benchmark_seed, (int, np.integer)):
            raise ValueError(f"benchmark_seed must be an int (the same for every env of a run), got {benchmark_seed!r}")
        if not 0 <= benchmark_seed < 2**32:
            raise ValueError(f"benchmark_seed must be in [0, 2**32), got {benchmark_seed}")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        if render_mode is not None:
            prefer_headless_gl()

        from metaworld.env_dict import ALL_V3_ENVIRONMENTS

        self.task_name = task_name
        self.instruction = METAWORLD_INSTRUCTIONS[task_name]
        self.reward_type = reward_type
        self.terminate_on_success = bool(terminate_on_success)
        self.benchmark_seed = int(benchmark_seed)
        self.relative_positions = bool(relative_positions)
        self.render_mode = render_mode
        self.task_idx: int | None = None
        self._tasks = benchmark_tasks(task_name, self.benchmark_seed)
        self._env = ALL_V3_ENVIRONMENTS[task_name](
            render_mode=render_mode, camera_name=camera_name, width=width, height=height
        )
        bind_fast_contact_check(self._env)
        # The MT1 tasks switch the goal into the observation. Meta-World's own `observation_space`
        # keeps the goal-hidden bounds (goal fixed at 0) it was built with, so read the bounds
        # after `set_task`: they are the ones Meta-World clips every step observation to.
        self._env.set_task(self._tasks[0])
        bounds = self._env.sawyer_observation_space
        self._obs_low, self._obs_high = bounds.low, bounds.high
        low, high = self._obs_low, self._obs_high
        if self.relative_positions:  # bounds of a - b: [low_a - high_b, high_a - low_b]
            low, high = (
                np.concatenate([low, low[_MINUENDS] - high[_SUBTRAHENDS]]),
                np.concatenate([high, high[_MINUENDS] - low[_SUBTRAHENDS]]),
            )
        self.observation_space = spaces.Box(low.astype(np.float32), high.astype(np.float32), dtype=np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(4,), dtype=np.float32)
        self.max_episode_steps = int(self._env.max_path_length)

    def _observation(self, raw: np.ndarray) -> np.ndarray:
        # Meta-World clips step observations to these bounds but not the reset one: clip both alike.
        observation = np.clip(raw, self._obs_low, self._obs_high)
        if self.relative_positions:
            observation = np.concatenate([observation, observation[_MINUENDS] - observation[_SUBTRAHENDS]])
        return observation.astype(np.float32)

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        task_idx = reset_start(seed, options, self.num_variations, self.np_random)
        self._env.set_task(self._tasks[task_idx])
        raw, _ = self._env.reset()
        self.task_idx = task_idx
        return self._observation(raw), {"is_success": False, "task_idx": task_idx}

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        if self.task_idx is None:
            raise RuntimeError("call reset() before step()")
        action = np.asarray(action, dtype=np.float64)
        if action.shape != (4,):
            raise ValueError(f"action must have shape (4,) ([dx, dy, dz, gripper]), got {action.shape}")
        raw, dense_reward, _, truncated, info = self._env.step(np.clip(action, -1.0, 1.0))
        success = bool(info["success"])
        info["is_success"] = success
        info["task_idx"] = self.task_idx
        reward = float(dense_reward) if self.reward_type == "dense" else float(success)
        terminated = success and self.terminate_on_success
        return self._observation(raw), reward, terminated, bool(truncated), info

    def render(self) -> np.ndarray | None:
        if self.render_mode is None:
            return None
        try:
            return self._env.render()
        except Exception as error:
            raise RuntimeError(
                f"MuJoCo offscreen rendering failed (MUJOCO_GL={os.environ.get('MUJOCO_GL')!r}): {error}. "
                "Set MUJOCO_GL=egl (GPU or Mesa EGL) or MUJOCO_GL=osmesa (software) before starting Python, "
                "or make the env with render_mode=None."
            ) from error

    def close(self) -> None:
        self._env.close()


class MetaWorldExpert:
    """Meta-World's scripted policy for the env's task (``metaworld.policies``), as a ScriptedExpert.

    The policies are stateless: they read the hand, object and goal positions
    from each observation, so ``reset`` only picks the policy of the task the env
    is running (a multi-task env switches tasks between episodes).
    """

    def __init__(self, env: gym.Env):
        from pfrl_gym.envs.metaworld_multitask import MetaWorldMultiTaskEnv

        base = env.unwrapped
        if not isinstance(base, (MetaWorldEnv, MetaWorldMultiTaskEnv)):
            raise ValueError(f"MetaWorldExpert needs a pfrl_gym MetaWorldEnv (pfrl_gym/MetaWorld-* ids), got {base}")
        warnings.filterwarnings("ignore", message=_POLICY_GAIN_WARNING, category=UserWarning)
        self.env = base
        self._policies: dict[str, Any] = {}
        self.policy = self._policy(base.task_name)

    def _policy(self, task_name: str) -> Any:
        if task_name not in self._policies:
            from metaworld.policies import ENV_POLICY_MAP

            self._policies[task_name] = ENV_POLICY_MAP[task_name]()
        return self._policies[task_name]

    def reset(self, observation: np.ndarray, info: dict) -> None:
        self.policy = self._policy(self.env.task_name)

    def act(self, observation: np.ndarray) -> np.ndarray:
        # Meta-World's policies read the goal as the last three numbers: drop relative_positions' extras
        action = self.policy.get_action(np.asarray(observation[:METAWORLD_OBS_DIM], dtype=np.float64))
        return np.clip(action, -1.0, 1.0).astype(np.float32)


def register_metaworld_envs() -> None:
    """Register ``pfrl_gym/MetaWorld-<task>`` for the 50 tasks, ``pfrl_gym/MetaWorld-MT10-v3`` and
    ``pfrl_gym/MetaWorld-MT50-v3`` (all their tasks behind one env), and the expert.

    Idempotent, and imports no Meta-World (the entry point is a string).
    """
    from pfrl_gym.envs import _register

    for task_name in METAWORLD_TASKS:
        _register(
            metaworld_env_id(task_name),
            "pfrl_gym.envs.metaworld:MetaWorldEnv",
            max_episode_steps=METAWORLD_HORIZON,
            task_name=task_name,
        )
    for suffix, tasks in MULTITASK_BENCHMARKS.items():
        _register(
            METAWORLD_ID_PREFIX + suffix,
            "pfrl_gym.envs.metaworld_multitask:MetaWorldMultiTaskEnv",
            max_episode_steps=METAWORLD_HORIZON,
            tasks=tasks,
        )
    register_expert(METAWORLD_ID_PREFIX + "*", MetaWorldExpert)
