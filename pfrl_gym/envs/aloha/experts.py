"""Scripted experts for the ALOHA tasks: timed phases of end-effector goals, tracked in closed loop.

Each expert plans a list of :class:`Phase` at ``reset`` (ACT's scripted policies in
spirit: approach, descend, grasp, carry, meet, hand over or insert). A phase lasts a
fixed number of control steps and gives one :class:`ArmGoal` per arm, computed from
the observation (object poses, EE targets) when the phase starts or, for tracking
phases, at every step. Each action moves an EE target straight at its goal, by a
gain times the remaining distance and at most a speed limit (a saturated
proportional controller), so the noise that :func:`pfrl_gym.envs.make_expert` adds
to the actions is corrected on the next step.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import gymnasium as gym
import numpy as np

from pfrl_gym.envs.aloha.geometry import (
    quat_from_rotvec,
    quat_multiply,
    quat_x,
    quat_y,
    rotate,
    rotation_between,
    x_axis,
)
from pfrl_gym.envs.aloha.tasks import ACTION_DIM_PER_ARM, ARMS

__all__ = ["ArmGoal", "Phase", "BimanualPhaseExpert", "TransferCubeExpert", "InsertionExpert"]

OPEN, CLOSED = 1.0, -1.0


def _shorten(vector: np.ndarray, limit: float) -> np.ndarray:
    """``vector`` scaled down to norm ``limit`` if it is longer."""
    norm = float(np.linalg.norm(vector))
    return vector if norm <= limit else vector * (limit / norm)


@dataclass(frozen=True)
class ArmGoal:
    """Where one arm's EE target should go: position (m), orientation (w, x, y, z), gripper (-1 closed, +1 open)."""

    position: np.ndarray
    quat: np.ndarray
    gripper: float


GoalFn = Callable[[dict[str, np.ndarray], float], tuple[ArmGoal, ArmGoal]]


@dataclass(frozen=True)
class Phase:
    """``steps`` control steps towards the (left, right) goals that ``goals(obs_parts, progress)`` returns.

    ``progress`` is the fraction of the phase already done (0 at its first step).
    ``speed`` is the fraction of the env's maximum EE speed used in this phase and
    ``gains`` the (left, right) fraction of the remaining distance covered per step. With
    ``track`` the goals are recomputed from every observation (to follow an object,
    or a point that moves with ``progress``); otherwise they are computed once, when
    the phase starts.
    """

    name: str
    steps: int
    goals: GoalFn
    speed: float = 1.0
    track: bool = False
    gains: tuple[float, float] = (1.0, 1.0)


class BimanualPhaseExpert:
    """Runs a phase plan; subclasses write :meth:`plan`.

    :param env: an ALOHA env (possibly wrapped); its unwrapped env gives the observation layout and action scales.
    """

    def __init__(self, env: gym.Env):
        unwrapped = env.unwrapped
        if not hasattr(unwrapped, "obs_slices"):
            raise ValueError(
                f"{type(self).__name__} needs an ALOHA env from pfrl_gym.envs.aloha, got {type(unwrapped).__name__}"
            )
        self.obs_slices: dict[str, slice] = unwrapped.obs_slices
        self.translation_scale = float(unwrapped.translation_scale)
        self.rotation_scale = float(unwrapped.rotation_scale)
        self._phases: list[Phase] = []
        self._phase_ends = np.zeros(0, dtype=int)
        self._t = 0
        self._held_goals: tuple[ArmGoal, ArmGoal] | None = None
        self._previous_phase = -1

    def parts(self, observation: np.ndarray) -> dict[str, np.ndarray]:
        """The observation split into its named parts (float64)."""
        observation = np.asarray(observation, dtype=np.float64)
        return {name: observation[part] for name, part in self.obs_slices.items()}

    def plan(self, parts: dict[str, np.ndarray]) -> list[Phase]:
        """The episode's phases, from the first observation."""
        raise NotImplementedError

    @property
    def plan_steps(self) -> int:
        """Control steps the whole plan takes."""
        return int(self._phase_ends[-1]) if len(self._phase_ends) else 0

    @property
    def phase_index(self) -> int:
        """Index of the phase the next action belongs to (the last one once the plan is over)."""
        return min(int(np.searchsorted(self._phase_ends, self._t, side="right")), len(self._phases) - 1)

    @property
    def phase(self) -> Phase:
        """The phase the next action belongs to."""
        return self._phases[self.phase_index]

    def reset(self, observation: np.ndarray, info: dict) -> None:
        self._phases = self.plan(self.parts(observation))
        self._phase_ends = np.cumsum([phase.steps for phase in self._phases])
        self._t = 0
        self._held_goals = None
        self._previous_phase = -1

    def act(self, observation: np.ndarray) -> np.ndarray:
        if not self._phases:
            raise ValueError("call expert.reset(observation, info) after env.reset before expert.act")
        index = self.phase_index
        phase = self._phases[index]
        parts = self.parts(observation)
        if phase.track or index != self._previous_phase:
            first_step = self._phase_ends[index] - phase.steps
            progress = min(max((self._t - first_step) / phase.steps, 0.0), 1.0)
            self._held_goals = phase.goals(parts, progress)
        self._previous_phase = index
        action = np.zeros(len(ARMS) * ACTION_DIM_PER_ARM)
        for k, (arm, goal) in enumerate(zip(ARMS, self._held_goals, strict=True)):
            block = action[k * ACTION_DIM_PER_ARM : (k + 1) * ACTION_DIM_PER_ARM]
            translation = phase.gains[k] * (goal.position - parts[f"{arm}_ee_pos"])
            block[:3] = _shorten(translation, phase.speed * self.translation_scale) / self.translation_scale
            rotation = phase.gains[k] * rotation_between(parts[f"{arm}_ee_quat"], goal.quat)
            block[3:6] = _shorten(rotation, phase.speed * self.rotation_scale) / self.rotation_scale
            block[6] = goal.gripper
        self._t += 1
        return np.clip(action, -1.0, 1.0).astype(np.float32)


class TransferCubeExpert(BimanualPhaseExpert):
    """Right arm grasps the cube from above, lifts it to a meeting point; the left arm takes it over.

    :param env: an ``AlohaTransferCube`` env.
    :param pitch: downward pitch of the right gripper while picking (radians).
    """

    meet_point = np.array([0.0, 0.5, 0.25])
    above = 0.08  # approach height over the cube
    grasp_height = 0.012  # EE target above the cube centre when grasping (keeps the fingertips off the table)
    left_reach = 0.028  # how far the left EE target stops short of the cube centre along x

    def __init__(self, env: gym.Env, pitch: float = np.pi / 3):
        super().__init__(env)
        self.pitch = float(pitch)

    def plan(self, parts: dict[str, np.ndarray]) -> list[Phase]:
        right_pick = quat_y(-self.pitch)
        left_meet = quat_x(np.pi / 2)
        left_wait = ArmGoal(self.meet_point - np.array([0.12, 0.0, 0.0]), left_meet, OPEN)
        right_meet = self.meet_point
        right_away = self.meet_point + np.array([0.15, 0.0, 0.05])

        def cube(p: dict[str, np.ndarray]) -> np.ndarray:
            return p["red_box_joint_pos"]

        def right_at_cube(p: dict[str, np.ndarray], height: float, gripper: float) -> ArmGoal:
            return ArmGoal(cube(p) + np.array([0.0, 0.0, height]), right_pick, gripper)

        def left_at_cube(p: dict[str, np.ndarray], gripper: float) -> ArmGoal:
            return ArmGoal(cube(p) - np.array([self.left_reach, 0.0, 0.0]), left_meet, gripper)

        def left_here(p: dict[str, np.ndarray]) -> ArmGoal:
            return ArmGoal(p["left_ee_pos"], p["left_ee_quat"], CLOSED)

        right_hold = ArmGoal(right_meet, right_pick, CLOSED)
        return [
            Phase("approach", 40, lambda p, _: (left_wait, right_at_cube(p, self.above, OPEN)), track=True),
            Phase("descend", 20, lambda p, _: (left_wait, right_at_cube(p, self.grasp_height, OPEN)), 0.6, track=True),
            Phase("grasp", 15, lambda p, _: (left_wait, right_at_cube(p, self.grasp_height, CLOSED))),
            Phase("lift", 45, lambda p, _: (left_wait, right_hold), 0.6),
            Phase("left_reach", 25, lambda p, _: (left_at_cube(p, OPEN), right_hold), 0.5, track=True),
            Phase("left_grasp", 15, lambda p, _: (left_at_cube(p, CLOSED), right_hold)),
            Phase("release", 10, lambda p, _: (left_here(p), ArmGoal(right_meet, right_pick, OPEN))),
            Phase("retreat", 30, lambda p, _: (left_here(p), ArmGoal(right_away, right_pick, OPEN)), 0.5),
        ]


class InsertionExpert(BimanualPhaseExpert):
    """Left arm grasps the socket, right arm the peg; both lift, the peg is aligned with the socket and pushed in.

    The alignment is closed loop on the observed object poses: every step the right EE
    goal puts the peg's tip on a point of the socket's axis that slides in with the
    phase's progress, turns the peg's axis onto the socket's, and holds the tip at
    the opening while it is off the axis, so a peg that tilted in the gripper or a
    socket pushed by action noise still meets. The 2 cm peg is held by friction alone:
    action noise above about 0.1 shakes it loose (``benchmarks/bimanual.md``).

    :param env: an ``AlohaInsertion`` env.
    :param pitch: downward pitch of both grippers while picking (radians).
    """

    peg_half_length = 0.06
    socket_half_length = 0.06
    peg_grasp_offset = 0.015  # EE target from the peg's centre, along +x (away from its tip)
    socket_grasp_offset = 0.03  # EE target from the socket's centre, along -x (away from its opening)
    grasp_height = 0.012  # EE target above the object's centre when grasping
    above = 0.08
    socket_goal = np.array([-0.06, 0.5, 0.2])  # socket centre while the peg goes in
    standoff = 0.03  # peg tip before the socket opening, while aligning
    pin_depth = 0.02  # the pin's face, inside the socket's opening
    press = 0.003  # how far the peg's tip is aimed past the pin's face
    peg_gain = 0.3  # the right arm's tracking gain while aligning: low, so a peg held by friction is not shaken loose
    entry_tolerance = 0.004  # the peg's tip waits outside the opening while further than this from the socket's axis
    lost_distance = 0.03  # the peg counts as dropped once this far from where the grip holds it

    def __init__(self, env: gym.Env, pitch: float = np.pi / 3):
        super().__init__(env)
        self.pitch = float(pitch)

    def _peg_tip(self, p: dict[str, np.ndarray]) -> np.ndarray:
        return p["red_peg_joint_pos"] + rotate(p["red_peg_joint_quat"], np.array([-self.peg_half_length, 0.0, 0.0]))

    def _socket_point(self, p: dict[str, np.ndarray], outside: float) -> np.ndarray:
        """The point on the socket's axis ``outside`` metres beyond its opening (negative: inside)."""
        offset = np.array([self.socket_half_length + outside, 0.0, 0.0])
        return p["blue_socket_joint_pos"] + rotate(p["blue_socket_joint_quat"], offset)

    def plan(self, parts: dict[str, np.ndarray]) -> list[Phase]:
        left_pick, right_pick = quat_y(self.pitch), quat_y(-self.pitch)
        left_grip = np.array([-self.socket_grasp_offset, 0.0, self.grasp_height])
        right_grip = np.array([self.peg_grasp_offset, 0.0, self.grasp_height])
        latched: dict[str, np.ndarray] = {}  # set at the first aligning step

        def at_objects(p: dict[str, np.ndarray], height: float, gripper: float) -> tuple[ArmGoal, ArmGoal]:
            up = np.array([0.0, 0.0, height])
            return (
                ArmGoal(p["blue_socket_joint_pos"] + left_grip + up, left_pick, gripper),
                ArmGoal(p["red_peg_joint_pos"] + right_grip + up, right_pick, gripper),
            )

        def carry(p: dict[str, np.ndarray], progress: float) -> tuple[ArmGoal, ArmGoal]:
            """Move both objects so that the peg waits in front of the socket's opening."""
            peg_goal = self.socket_goal + np.array(
                [self.socket_half_length + self.standoff + self.peg_half_length, 0, 0]
            )
            return (
                ArmGoal(p["left_ee_pos"] + self.socket_goal - p["blue_socket_joint_pos"], left_pick, CLOSED),
                ArmGoal(p["right_ee_pos"] + peg_goal - p["red_peg_joint_pos"], right_pick, CLOSED),
            )

        def peg_to(start: float, end: float) -> GoalFn:
            """Slide the peg's tip along the socket's axis from ``start`` to ``end`` metres beyond the opening.

            The right EE goal is the desired peg centre plus the grip offset latched when
            aligning starts (not the current EE target plus the error, which would wind up
            against the pin), and its orientation turns the peg's axis onto the socket's.
            The left arm holds the socket where aligning found it.
            """

            def goals(p: dict[str, np.ndarray], progress: float) -> tuple[ArmGoal, ArmGoal]:
                offset = latched.setdefault("grip_offset", p["right_ee_pos"] - p["red_peg_joint_pos"])
                left_hold = ArmGoal(latched.setdefault("left_hold", p["left_ee_pos"]), left_pick, CLOSED)
                if np.linalg.norm(p["red_peg_joint_pos"] + offset - p["right_ee_pos"]) > self.lost_distance:
                    return left_hold, ArmGoal(p["right_ee_pos"], p["right_ee_quat"], CLOSED)  # dropped: stay put
                outside = start + progress * (end - start)
                socket_axis = x_axis(p["blue_socket_joint_quat"])
                miss = self._peg_tip(p) - self._socket_point(p, 0.0)
                if np.linalg.norm(miss - (miss @ socket_axis) * socket_axis) > self.entry_tolerance:
                    outside = max(outside, min(start, self.entry_tolerance))  # wait at the opening
                peg_goal = p["red_peg_joint_pos"] + self._socket_point(p, outside) - self._peg_tip(p)
                turn = np.cross(x_axis(p["red_peg_joint_quat"]), socket_axis)
                right_quat = quat_multiply(quat_from_rotvec(turn), p["right_ee_quat"])
                return left_hold, ArmGoal(peg_goal + offset, right_quat, CLOSED)

            return goals

        inserted = -self.pin_depth - self.press
        return [
            Phase("approach", 40, lambda p, _: at_objects(p, self.above, OPEN), track=True),
            Phase("descend", 20, lambda p, _: at_objects(p, 0.0, OPEN), 0.6, track=True),
            Phase("grasp", 15, lambda p, _: at_objects(p, 0.0, CLOSED)),
            Phase("carry", 40, carry, 0.6),
            Phase("align", 15, peg_to(self.standoff, self.standoff), track=True, gains=(1.0, self.peg_gain)),
            Phase("insert", 35, peg_to(self.standoff, inserted), track=True, gains=(1.0, self.peg_gain)),
            Phase("hold", 20, peg_to(inserted, inserted), track=True, gains=(1.0, self.peg_gain)),
        ]
