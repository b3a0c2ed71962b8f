"""Choose MuJoCo's OpenGL backend before mujoco is imported.

MuJoCo reads ``MUJOCO_GL`` once, when the module is imported, so the choice has to be made
here, first thing in ``lab.sim``. A value the user set is always respected. On a machine
without a display we default to EGL (Mesa's software rasteriser works on servers without a
GPU) and fall back to OSMesa when no EGL library can be found.
"""

from __future__ import annotations

import ctypes.util
import os


def choose_gl_backend(environ: os._Environ | dict = os.environ) -> str:
    """Set ``MUJOCO_GL`` in ``environ`` if unset and return the backend in effect."""
    if environ.get("MUJOCO_GL"):
        return environ["MUJOCO_GL"]
    if environ.get("DISPLAY") or environ.get("WAYLAND_DISPLAY"):
        backend = "glfw"
    elif ctypes.util.find_library("EGL") or not ctypes.util.find_library("OSMesa"):
        backend = "egl"
    else:
        backend = "osmesa"
    environ["MUJOCO_GL"] = backend
    if backend == "osmesa":
        # PyOpenGL picks its platform from this variable; it must agree with MuJoCo's.
        environ.setdefault("PYOPENGL_PLATFORM", "osmesa")
    return backend


GL_BACKEND = choose_gl_backend()
