"""Choose MuJoCo's OpenGL backend before mujoco is imported.

MuJoCo reads ``MUJOCO_GL`` once, when the module is imported, so the choice has to be made
here, first thing in ``lab.sim``. A value the user set is always respected. On a machine
without a display we default to EGL (Mesa's software rasteriser works on servers without a
GPU) and fall back to OSMesa when no EGL library can be found. A program that imported mujoco
first gets the same choice (``follow_if_mujoco_came_first``).
"""

from __future__ import annotations

import ctypes.util
import os
from collections.abc import MutableMapping


def choose_gl_backend(environ: MutableMapping[str, str] = os.environ) -> str:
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


def follow_if_mujoco_came_first(backend: str, chosen_here: bool) -> bool:
    """If ``mujoco`` was imported before ``lab`` without ``MUJOCO_GL``, it chose GLFW, which
    fails on a server: point its renderer at ``backend``'s context instead (the Renderer looks
    up ``GLContext`` in its ``gl_context`` module when it is made; mujoco is pinned, so is that
    module's place). Returns whether it did."""
    import sys

    if not chosen_here or "mujoco" not in sys.modules or backend not in ("egl", "osmesa"):
        return False
    gl_context = sys.modules.get("mujoco.rendering.classic.gl_context")
    if gl_context is None:
        return False
    if backend == "egl":
        from mujoco.egl import GLContext
    else:
        from mujoco.osmesa import GLContext
    gl_context.GLContext = GLContext
    sys.modules["mujoco"].GLContext = GLContext
    return True


_CHOSEN_HERE = not os.environ.get("MUJOCO_GL")
GL_BACKEND = choose_gl_backend()
follow_if_mujoco_came_first(GL_BACKEND, _CHOSEN_HERE)
