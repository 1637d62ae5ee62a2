"""MuJoCo's OpenGL backend choice for headless machines."""

from __future__ import annotations

import os

__all__ = ["prefer_headless_gl"]


def prefer_headless_gl() -> None:
    """Pick EGL for MuJoCo's offscreen renderer when nothing else is configured and there is no display.

    Without ``MUJOCO_GL`` gymnasium tries GLFW first, which needs an X display (and
    aborts the process without one). MuJoCo reads the variable when it is first
    imported, so :mod:`pfrl_gym.envs` calls this at import time, before any env module
    imports mujoco.
    """
    if "MUJOCO_GL" not in os.environ and "DISPLAY" not in os.environ:
        os.environ["MUJOCO_GL"] = "egl"
