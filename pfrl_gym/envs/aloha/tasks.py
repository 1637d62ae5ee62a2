"""ALOHA bimanual tasks (transfer-cube, insertion) on the ``mujoco`` bindings, with state observations.

The MJCF models are the end-effector (mocap) variants that ``gym-aloha`` bundles: two
ViperX 300s arms whose gripper links are welded to mocap bodies. An action moves
each arm's mocap target, the *end-effector (EE) target*, by a bounded translation
and rotation and sets its gripper opening; physics then pulls the arm after the
target through the weld. The EE target point sits between the fingers (the weld's
offset in the bundled models), so "put the EE target on the object" means "grasp
it here".

Control runs at 50 Hz (``substeps`` physics steps of 2 ms each), as in ACT, and no
frame is rendered inside ``step``. Stages follow ACT's contact-based rewards
(``info["stage"]`` in 0-4, ``reward = stage / 4``); stage 4 is success, and a
gripper "touches" an object when either of its fingers does (ACT looks at one
finger geom per gripper). Two changes to the bundled models, made at load time: the
welds are stiffened (``WELD_SOLREF``, ``WELD_SOLIMP``: the bundled ones leave the
gripper centimetres behind its target), and the objects start at rest on the table
instead of being dropped from 3 cm.

Action, per arm (left first, then right), all in ``[-1, 1]``::

    [dx, dy, dz]      EE target translation, world frame, times ``translation_scale`` metres
    [rx, ry, rz]      EE target rotation vector, world frame, times ``rotation_scale`` radians
    gripper           -1 closed ... +1 open (absolute finger position command)

Observation, a flat float32 vector (named slices in ``env.unwrapped.obs_slices``)::

    left_qpos (7), right_qpos (7)      6 arm joints + gripper opening in [0, 1]
    left_qvel (7), right_qvel (7)      joint velocities, gripper velocity in openings/s
    left_ee_pos (3), left_ee_quat (4), right_ee_pos (3), right_ee_quat (4)   EE targets
    <object>_pos (3), <object>_quat (4), <object>_vel (6)   per object (linear, angular)

The assets come from the ``gym-aloha`` package, located without importing it (its
Python modules need ``dm_control``); install it with ``pip install --no-deps gym-aloha``.
"""

from __future__ import annotations

import importlib.util
import os
from pathlib import Path
from typing import Any, ClassVar

import gymnasium as gym
import mujoco
import numpy as np
from gymnasium import spaces

from pfrl_gym.envs.aloha.geometry import quat_from_rotvec, quat_multiply

__all__ = ["AlohaBimanualEnv", "AlohaTransferCubeEnv", "AlohaInsertionEnv", "aloha_assets_dir", "ARMS"]

ARMS = ("left", "right")
ACTION_DIM_PER_ARM = 7
MAX_STAGE = 4
# ACT's start pose of one arm: 6 joints, then the two finger slides (nearly closed).
_START_ARM_QPOS = np.array([0.0, -0.96, 1.16, 0.0, -0.3, 0.0, 0.02239, -0.02239])
_ARM_JOINTS = (
    "waist",
    "shoulder",
    "elbow",
    "forearm_roll",
    "wrist_angle",
    "wrist_rotate",
    "left_finger",
    "right_finger",
)
_FINGER_GEOMS = ("10_left_gripper_finger", "10_right_gripper_finger")
# EE targets are clipped to this box (metres, world frame). The table top is z = 0 and its
# collision hull 3 cm thick; the fingertips reach up to 3 cm below the EE target, so the
# floor keeps a gripper pressed on the table from pushing objects through it.
WORKSPACE_LOW = np.array([-0.5, 0.2, 0.01])
WORKSPACE_HIGH = np.array([0.5, 0.8, 0.5])
# The bundled welds (solimp 0.25) leave a gripper centimetres behind its target against the
# arms' joint friction; these stiffer settings track to about a millimetre within 0.2 s.
WELD_SOLREF = (0.01, 1.0)
WELD_SOLIMP = (0.95, 0.99, 0.001)


def aloha_assets_dir() -> Path:
    """The folder of ``gym-aloha``'s MJCF models, found without importing ``gym_aloha``."""
    spec = importlib.util.find_spec("gym_aloha")
    locations = list(spec.submodule_search_locations or []) if spec is not None else []
    for location in locations:
        assets = Path(location) / "assets"
        if assets.is_dir():
            return assets
    raise ModuleNotFoundError(
        "the ALOHA envs need the MJCF models of the gym-aloha package; install them with "
        "`pip install --no-deps gym-aloha` (--no-deps keeps dm-control from changing your mujoco)"
    )


class _ContactTable:
    """Which named geom groups touch, read from ``data.contact`` in one vectorised pass."""

    def __init__(self, model: mujoco.MjModel, groups: dict[str, tuple[str, ...]]):
        self.index = {name: i for i, name in enumerate(groups)}
        self._label = np.full(model.ngeom, len(groups), dtype=np.intp)  # last label: any other geom
        for name, geom_names in groups.items():
            for geom_name in geom_names:
                geom = model.geom(geom_name).id
                if self._label[geom] != len(groups):
                    raise ValueError(f"geom {geom_name!r} is in two contact groups")
                self._label[geom] = self.index[name]
        self._touching = np.zeros((len(groups) + 1, len(groups) + 1), dtype=bool)

    def update(self, data: mujoco.MjData) -> None:
        self._touching[:] = False
        if data.ncon:
            labels = self._label[data.contact.geom]
            self._touching[labels[:, 0], labels[:, 1]] = True
            self._touching[labels[:, 1], labels[:, 0]] = True

    def touch(self, group_a: str, group_b: str) -> bool:
        return bool(self._touching[self.index[group_a], self.index[group_b]])


class AlohaBimanualEnv(gym.Env):
    """Base class of the ALOHA end-effector tasks; subclasses place objects and define stages.

    :param translation_scale: EE target translation per step for a unit action (metres).
    :param rotation_scale: EE target rotation per step for a unit action (radians).
    :param substeps: physics steps (2 ms each) per control step; 10 gives ACT's 50 Hz.
    :param terminate_on_success: end the episode when stage 4 is reached.
    :param render_mode: ``None`` or ``"rgb_array"``.
    :param camera: MJCF camera for ``render`` (``top``, ``angle``, ``front_close``, ``left_pillar``, ``right_pillar``).
    :param width: rendered frame width (at most 640, the models' offscreen buffer).
    :param height: rendered frame height (at most 480).
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 50}
    model_file: ClassVar[str]
    instruction: ClassVar[str]
    task_name: ClassVar[str]
    objects: ClassVar[tuple[str, ...]]  # free-joint names, in observation order
    contact_groups: ClassVar[dict[str, tuple[str, ...]]]  # task geoms; the fingers are added

    def __init__(
        self,
        translation_scale: float = 0.01,
        rotation_scale: float = 0.05,
        substeps: int = 10,
        terminate_on_success: bool = True,
        render_mode: str | None = None,
        camera: str = "top",
        width: int = 640,
        height: int = 480,
    ):
        if translation_scale <= 0 or rotation_scale <= 0:
            raise ValueError(
                f"translation_scale and rotation_scale must be > 0, got {translation_scale} and {rotation_scale}"
            )
        if int(substeps) != substeps or substeps < 1:
            raise ValueError(f"substeps must be a positive integer, got {substeps}")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        self.translation_scale = float(translation_scale)
        self.rotation_scale = float(rotation_scale)
        self.substeps = int(substeps)
        self.terminate_on_success = bool(terminate_on_success)
        self.render_mode = render_mode

        self.model = mujoco.MjModel.from_xml_path(str(aloha_assets_dir() / self.model_file))
        self.data = mujoco.MjData(self.model)
        self.control_dt = self.model.opt.timestep * self.substeps
        self.metadata = {**self.metadata, "render_fps": int(round(1.0 / self.control_dt))}
        if camera not in {self.model.camera(i).name for i in range(self.model.ncam)}:
            raise ValueError(f"unknown camera {camera!r}; use one of the model's cameras, e.g. 'top' or 'angle'")
        if not (0 < width <= self.model.vis.global_.offwidth and 0 < height <= self.model.vis.global_.offheight):
            raise ValueError(
                f"render size {width}x{height} exceeds the models' offscreen buffer "
                f"{self.model.vis.global_.offwidth}x{self.model.vis.global_.offheight}"
            )
        self.camera, self.width, self.height = camera, int(width), int(height)
        self._renderer: mujoco.Renderer | None = None
        self._index_model()

        self.action_space = spaces.Box(-1.0, 1.0, shape=(len(ARMS) * ACTION_DIM_PER_ARM,), dtype=np.float32)
        self.observation_space = self._make_observation_space()
        self._ee_pos = np.zeros((len(ARMS), 3))
        self._ee_quat = np.zeros((len(ARMS), 4))
        self._stage = 0

    # ------------------------------------------------------------------ model indexing
    def _index_model(self) -> None:
        model = self.model
        self._arm_qpos = [np.array([model.joint(f"vx300s_{arm}/{j}").qposadr[0] for j in _ARM_JOINTS]) for arm in ARMS]
        self._arm_qvel = [np.array([model.joint(f"vx300s_{arm}/{j}").dofadr[0] for j in _ARM_JOINTS]) for arm in ARMS]
        finger = model.joint("vx300s_left/left_finger")
        self._finger_low, self._finger_high = (float(v) for v in finger.range)
        # Per arm, the weld from its mocap body (the EE target) to its gripper link.
        self._mocap_id, self._gripper_body, self._weld_pos, self._weld_quat = [], [], [], []
        for arm in ARMS:
            gripper = model.body(f"vx300s_{arm}/gripper_link").id
            mocap_body = model.body(f"mocap_{arm}").id
            weld = next(
                i for i in range(model.neq) if model.eq_obj1id[i] == mocap_body and model.eq_obj2id[i] == gripper
            )
            self._mocap_id.append(int(model.body_mocapid[mocap_body]))
            self._gripper_body.append(gripper)
            self._weld_pos.append(model.eq_data[weld, 3:6].copy())
            self._weld_quat.append(model.eq_data[weld, 6:10].copy())
            model.eq_solref[weld] = WELD_SOLREF
            model.eq_solimp[weld, :3] = WELD_SOLIMP
        # Finger actuators, in order (left finger, right finger) per arm; the right finger mirrors the left.
        self._finger_actuators = []
        for arm in ARMS:
            joints = [model.joint(f"vx300s_{arm}/{j}").id for j in ("left_finger", "right_finger")]
            self._finger_actuators.append(
                np.array([next(a for a in range(model.nu) if model.actuator_trnid[a, 0] == j) for j in joints])
            )
        self._object_qpos = {name: model.joint(name).qposadr[0] for name in self.objects}
        self._object_qvel = {name: model.joint(name).dofadr[0] for name in self.objects}
        fingers = {f"{arm}_finger_{i}": (f"vx300s_{arm}/{g}",) for arm in ARMS for i, g in enumerate(_FINGER_GEOMS)}
        self._contacts = _ContactTable(model, {**self.contact_groups, **fingers})

    def _make_observation_space(self) -> spaces.Box:
        blocks: list[tuple[str, int, float | np.ndarray, float | np.ndarray]] = []
        blocks += [(f"{arm}_qpos", 7, -np.inf, np.inf) for arm in ARMS]
        blocks += [(f"{arm}_qvel", 7, -np.inf, np.inf) for arm in ARMS]
        for arm in ARMS:
            blocks += [(f"{arm}_ee_pos", 3, WORKSPACE_LOW, WORKSPACE_HIGH), (f"{arm}_ee_quat", 4, -1.0, 1.0)]
        for name in self.objects:
            blocks += [
                (f"{name}_pos", 3, -np.inf, np.inf),
                (f"{name}_quat", 4, -1.0, 1.0),
                (f"{name}_vel", 6, -np.inf, np.inf),
            ]
        self.obs_slices: dict[str, slice] = {}
        lows, highs, start = [], [], 0
        for name, size, low, high in blocks:
            self.obs_slices[name] = slice(start, start + size)
            lows.append(np.broadcast_to(low, (size,)))
            highs.append(np.broadcast_to(high, (size,)))
            start += size
        return spaces.Box(
            np.concatenate(lows).astype(np.float32), np.concatenate(highs).astype(np.float32), dtype=np.float32
        )

    # ------------------------------------------------------------------ task hooks
    def _place_objects(self) -> None:
        """Write the objects' start poses into ``self.data.qpos`` using ``self.np_random``."""
        raise NotImplementedError

    def _compute_stage(self) -> int:
        """The task's reward stage (0-4) from the current contacts (``self._contacts``)."""
        raise NotImplementedError

    def _set_object_pose(self, name: str, position: np.ndarray) -> None:
        """Place free body ``name`` at ``position``, upright (ACT does not rotate the objects)."""
        adr = self._object_qpos[name]
        self.data.qpos[adr : adr + 3] = position
        self.data.qpos[adr + 3 : adr + 7] = (1.0, 0.0, 0.0, 0.0)

    # ------------------------------------------------------------------ gym API
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        model, data = self.model, self.data
        mujoco.mj_resetData(model, data)
        for k in range(len(ARMS)):
            data.qpos[self._arm_qpos[k]] = _START_ARM_QPOS
            data.ctrl[self._finger_actuators[k]] = _START_ARM_QPOS[6:]
        self._place_objects()
        mujoco.mj_kinematics(model, data)
        for k in range(len(ARMS)):  # put each EE target where the weld already holds the gripper
            inverse_weld = np.empty(4)
            mujoco.mju_negQuat(inverse_weld, self._weld_quat[k])
            self._ee_quat[k] = quat_multiply(data.xquat[self._gripper_body[k]], inverse_weld)
            offset = np.empty(3)
            mujoco.mju_rotVecQuat(offset, self._weld_pos[k], self._ee_quat[k])
            self._ee_pos[k] = np.clip(data.xpos[self._gripper_body[k]] - offset, WORKSPACE_LOW, WORKSPACE_HIGH)
        self._write_mocap()
        mujoco.mj_forward(model, data)
        self._contacts.update(data)
        self._stage = self._compute_stage()
        return self._observation(), self._info()

    def step(self, action: np.ndarray):
        action = np.asarray(action, dtype=np.float64)
        if action.shape != self.action_space.shape:
            raise ValueError(f"action must have shape {self.action_space.shape}, got {action.shape}")
        action = np.clip(action, -1.0, 1.0).reshape(len(ARMS), ACTION_DIM_PER_ARM)
        self._ee_pos = np.clip(self._ee_pos + self.translation_scale * action[:, :3], WORKSPACE_LOW, WORKSPACE_HIGH)
        for k in range(len(ARMS)):
            rotated = quat_multiply(quat_from_rotvec(self.rotation_scale * action[k, 3:6]), self._ee_quat[k])
            self._ee_quat[k] = rotated / np.linalg.norm(rotated)
            opening = self._finger_low + 0.5 * (action[k, 6] + 1.0) * (self._finger_high - self._finger_low)
            self.data.ctrl[self._finger_actuators[k]] = (opening, -opening)
        self._write_mocap()
        mujoco.mj_step(self.model, self.data, nstep=self.substeps)
        self._contacts.update(self.data)
        self._stage = self._compute_stage()
        success = self._stage == MAX_STAGE
        terminated = success and self.terminate_on_success
        return self._observation(), self._stage / MAX_STAGE, terminated, False, self._info()

    def render(self) -> np.ndarray | None:
        if self.render_mode != "rgb_array":
            return None
        if self._renderer is None:
            failure = None
            try:
                self._renderer = mujoco.Renderer(self.model, height=self.height, width=self.width)
            except Exception as error:  # raised below, so that the half-built Renderer is freed here
                failure = f"{type(error).__name__}: {error}"
            if failure is not None:
                raise RuntimeError(
                    f"MuJoCo offscreen rendering failed (MUJOCO_GL={os.environ.get('MUJOCO_GL')!r}): {failure}. "
                    "Without a display, set MUJOCO_GL=egl (GPU or Mesa EGL) or MUJOCO_GL=osmesa (software) "
                    "before starting Python, or make the env with render_mode=None."
                )
        self._renderer.update_scene(self.data, camera=self.camera)
        return self._renderer.render()

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    # ------------------------------------------------------------------ helpers
    @property
    def stage(self) -> int:
        """The current reward stage (0-4)."""
        return self._stage

    def _gripper_touches(self, group: str, arm: str) -> bool:
        """Either finger of ``arm``'s gripper touches ``group``."""
        return self._contacts.touch(group, f"{arm}_finger_0") or self._contacts.touch(group, f"{arm}_finger_1")

    def _gripper_holds(self, group: str, arm: str) -> bool:
        """Both fingers of ``arm``'s gripper touch ``group``."""
        return self._contacts.touch(group, f"{arm}_finger_0") and self._contacts.touch(group, f"{arm}_finger_1")

    def _write_mocap(self) -> None:
        for k, mocap in enumerate(self._mocap_id):
            self.data.mocap_pos[mocap] = self._ee_pos[k]
            self.data.mocap_quat[mocap] = self._ee_quat[k]

    def _info(self) -> dict[str, Any]:
        return {"is_success": self._stage == MAX_STAGE, "stage": self._stage}

    def _observation(self) -> np.ndarray:
        data = self.data
        width = self._finger_high - self._finger_low
        parts = []
        for k in range(len(ARMS)):
            qpos = data.qpos[self._arm_qpos[k]]
            parts += [qpos[:6], [(qpos[6] - self._finger_low) / width]]
        for k in range(len(ARMS)):
            qvel = data.qvel[self._arm_qvel[k]]
            parts += [qvel[:6], [qvel[6] / width]]
        for k in range(len(ARMS)):
            parts += [self._ee_pos[k], self._ee_quat[k]]
        for name in self.objects:
            qpos_adr, qvel_adr = self._object_qpos[name], self._object_qvel[name]
            parts += [data.qpos[qpos_adr : qpos_adr + 7], data.qvel[qvel_adr : qvel_adr + 6]]
        return np.concatenate(parts).astype(np.float32)


class AlohaTransferCubeEnv(AlohaBimanualEnv):
    """The right arm picks up a cube and hands it over to the left arm (ACT's transfer-cube).

    Stages: 1 right gripper touches the cube, 2 ... and the cube is off the table,
    3 left gripper touches the cube, 4 (success) both left fingers hold the cube off the
    table (ACT asks one left finger to touch it; "held by the left gripper" asks a grasp).
    The cube starts at x in [0, 0.2], y in [0.4, 0.6] (ACT's range), resting on the table.
    """

    model_file = "bimanual_viperx_end_effector_transfer_cube.xml"
    instruction = "transfer the cube from the right arm to the left arm"
    task_name = "aloha-transfer-cube"
    objects = ("red_box_joint",)
    contact_groups = {"cube": ("red_box",), "table": ("table",)}
    cube_half_size = 0.02

    def _place_objects(self) -> None:
        x, y = self.np_random.uniform((0.0, 0.4), (0.2, 0.6))
        self._set_object_pose("red_box_joint", np.array([x, y, self.cube_half_size]))

    def _compute_stage(self) -> int:
        on_table = self._contacts.touch("cube", "table")
        if self._gripper_holds("cube", "left") and not on_table:
            return 4
        if self._gripper_touches("cube", "left"):
            return 3
        if self._gripper_touches("cube", "right"):
            return 1 if on_table else 2
        return 0


class AlohaInsertionEnv(AlohaBimanualEnv):
    """The left arm picks up a socket, the right arm a peg, and they insert the peg (ACT's insertion).

    Stages: 1 left gripper touches the socket and right gripper the peg, 2 ... with both
    off the table, 3 peg touches socket with both off the table, 4 (success) peg touches
    the pin inside the socket. Stage 4 is a contact: with ``terminate_on_success=False``
    a peg held by friction may rest a millimetre short of the pin afterwards. Peg x in
    [0.1, 0.2], socket x in [-0.2, -0.1], both y in [0.4, 0.6] (ACT's ranges), resting
    on the table.
    """

    model_file = "bimanual_viperx_end_effector_insertion.xml"
    instruction = "insert the peg into the socket"
    task_name = "aloha-insertion"
    objects = ("red_peg_joint", "blue_socket_joint")
    contact_groups = {
        "peg": ("red_peg",),
        "socket": ("socket-1", "socket-2", "socket-3", "socket-4"),
        "pin": ("pin",),
        "table": ("table",),
    }
    peg_rest_height = 0.01
    socket_rest_height = 0.022

    def _place_objects(self) -> None:
        peg_x, peg_y, socket_x, socket_y = self.np_random.uniform((0.1, 0.4, -0.2, 0.4), (0.2, 0.6, -0.1, 0.6))
        self._set_object_pose("red_peg_joint", np.array([peg_x, peg_y, self.peg_rest_height]))
        self._set_object_pose("blue_socket_joint", np.array([socket_x, socket_y, self.socket_rest_height]))

    def _compute_stage(self) -> int:
        c = self._contacts
        if c.touch("peg", "pin"):
            return 4
        lifted = not c.touch("peg", "table") and not c.touch("socket", "table")
        if c.touch("peg", "socket") and lifted:
            return 3
        if self._gripper_touches("socket", "left") and self._gripper_touches("peg", "right"):
            return 2 if lifted else 1
        return 0
