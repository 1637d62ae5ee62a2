"""Quaternion helpers for the ALOHA envs and experts, (w, x, y, z) order as in MuJoCo, world-frame rotations."""

from __future__ import annotations

import mujoco
import numpy as np

__all__ = ["quat_multiply", "quat_from_rotvec", "rotation_between", "rotate", "x_axis", "quat_x", "quat_y"]


def quat_multiply(left: np.ndarray, right: np.ndarray) -> np.ndarray:
    """``left * right``: the rotation ``right`` followed by ``left`` (both world frame)."""
    out = np.empty(4)
    mujoco.mju_mulQuat(out, left, right)
    return out


def quat_from_rotvec(rotvec: np.ndarray) -> np.ndarray:
    """The rotation of ``|rotvec|`` radians about ``rotvec``."""
    angle = float(np.linalg.norm(rotvec))
    if angle < 1e-12:
        return np.array([1.0, 0.0, 0.0, 0.0])
    out = np.empty(4)
    mujoco.mju_axisAngle2Quat(out, rotvec / angle, angle)
    return out


def rotation_between(current: np.ndarray, target: np.ndarray) -> np.ndarray:
    """World-frame rotation vector taking quaternion ``current`` to ``target``, the short way round."""
    inverse, rotvec = np.empty(4), np.empty(3)
    mujoco.mju_negQuat(inverse, current / np.linalg.norm(current))
    error = quat_multiply(target, inverse)
    if error[0] < 0:
        error = -error
    mujoco.mju_quat2Vel(rotvec, error, 1.0)
    return rotvec


def rotate(quat: np.ndarray, vector: np.ndarray) -> np.ndarray:
    """``vector`` rotated by ``quat``."""
    out = np.empty(3)
    mujoco.mju_rotVecQuat(out, vector, quat / np.linalg.norm(quat))
    return out


def x_axis(quat: np.ndarray) -> np.ndarray:
    """A body's x axis in world coordinates (the long axis of the peg and of the socket)."""
    return rotate(quat, np.array([1.0, 0.0, 0.0]))


def quat_x(angle: float) -> np.ndarray:
    """Rotation of ``angle`` radians about the world x axis."""
    return np.array([np.cos(angle / 2), np.sin(angle / 2), 0.0, 0.0])


def quat_y(angle: float) -> np.ndarray:
    """Rotation of ``angle`` radians about the world y axis (positive pitches the left gripper's fingers down)."""
    return np.array([np.cos(angle / 2), 0.0, np.sin(angle / 2), 0.0])
