"""The MuJoCo stand-in for the Unity ML-Agents Reacher build."""

import os
import sys

# The stand-in never renders, but MuJoCo's import loads an OpenGL context library unless
# MUJOCO_GL says not to, and pyGLFW checks that library's version in a Python subprocess of its
# own, a part of every process's start-up that grows with the machine's load (docs/benchmarks,
# "Start-up"). So MuJoCo is imported here with MUJOCO_GL=disable,
# set for that import only (nothing this process starts inherits it). A user's own MUJOCO_GL
# (egl, osmesa, glfw: to render in the same process) is kept.
if "mujoco" not in sys.modules and "MUJOCO_GL" not in os.environ:
    os.environ["MUJOCO_GL"] = "disable"
    try:
        import mujoco  # noqa: F401
    finally:
        del os.environ["MUJOCO_GL"]

from unity_env.standin.env import StandinReacher

__all__ = ["StandinReacher"]
