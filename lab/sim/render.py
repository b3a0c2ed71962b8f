"""Off-screen rendering with ``mujoco.Renderer`` and MP4 writing with OpenCV.

Shadows and reflections are off unless asked for: with Mesa's software rasteriser they cost
more than the rest of the frame and carry no information for learning. Fog (the model's
``<visual><map fogstart fogend>`` and ``<rgba fog>``) is a scene flag too, off unless asked for:
a view that needs a visibility range (the moth's eye) turns it on; an overview of the same
scene from far above must not.
"""

from __future__ import annotations

import glob
import os
import tempfile
from pathlib import Path

import cv2
import mujoco
import numpy as np


class Renderer:
    """Renders RGB frames of a model from named cameras.

    Args:
        model: the compiled model.
        width, height: frame size in pixels (must fit the model's off-screen buffer,
            ``<visual><global offwidth offheight>``).
        shadows, reflections: enable the costly lighting effects.
        fog: draw the model's fog (linear from ``fogstart`` to ``fogend`` times the model's extent).
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        width: int = 320,
        height: int = 240,
        *,
        shadows: bool = False,
        reflections: bool = False,
        fog: bool = False,
    ):
        offw, offh = model.vis.global_.offwidth, model.vis.global_.offheight
        if width > offw or height > offh:
            raise ValueError(
                f"frame {width}x{height} exceeds the model's off-screen buffer {offw}x{offh}; "
                "raise <visual><global offwidth offheight> in the MJCF"
            )
        self.model = model
        self.camera_names = tuple(model.camera(i).name for i in range(model.ncam))
        try:
            self._renderer = mujoco.Renderer(model, height=height, width=width)
        except Exception as exc:  # the GL context: the usual failure on a headless server
            backend = os.environ.get("MUJOCO_GL", "")
            raise RuntimeError(
                f"off-screen rendering failed with MUJOCO_GL={backend!r} ({type(exc).__name__}: {exc}). "
                "On a server without a display use MUJOCO_GL=egl (needs libEGL, e.g. Debian's libegl1 "
                "with Mesa) or MUJOCO_GL=osmesa (needs libOSMesa); a stale DISPLAY makes lab pick glfw."
            ) from exc
        flags = self._renderer.scene.flags
        flags[mujoco.mjtRndFlag.mjRND_SHADOW] = shadows
        flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = reflections
        flags[mujoco.mjtRndFlag.mjRND_FOG] = fog

    @property
    def scene_flags(self) -> np.ndarray:
        """The scene's rendering flags (``mujoco.mjtRndFlag``: shadows, reflections, fog ...), a copy."""
        return self._renderer.scene.flags.copy()

    def render(self, data: mujoco.MjData, camera: str | int = -1) -> np.ndarray:
        """An ``(height, width, 3)`` uint8 RGB frame; ``camera`` is a name, an index or -1 (free)."""
        if isinstance(camera, str) and camera not in self.camera_names:
            raise ValueError(f"no camera named {camera!r}; cameras: {list(self.camera_names)}")
        self._renderer.update_scene(data, camera=camera)
        return self._renderer.render()  # a fresh array per frame (mujoco.Renderer allocates it): no copy

    def close(self) -> None:
        self._renderer.close()

    def __enter__(self) -> Renderer:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


_TEMP_SUFFIX = ".partial.mp4"  # OpenCV picks the container by the extension


def _remove_dead_writers_files(path: Path) -> None:
    """Temporary videos for ``path`` left by writers that were killed (their process is gone)."""
    for tmp in path.parent.glob(f".{glob.escape(path.name)}.*{_TEMP_SUFFIX}"):
        pid = tmp.name[len(path.name) + 2:].split(".", 1)[0]
        if pid.isdigit() and not _alive(int(pid)):
            tmp.unlink(missing_ok=True)


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # someone else's process
        return True
    return True


class VideoWriter:
    """Writes RGB frames to an MP4 file, atomically: the file appears only on a clean close.

    Use as a context manager; if the block raises, no partial video is left behind.
    """

    def __init__(self, path: str | Path, fps: float):
        self.path = Path(path)
        if self.path.suffix.lower() != ".mp4":
            raise ValueError(f"video path must end in .mp4, got {self.path}")
        if not (np.isfinite(fps) and fps > 0):
            raise ValueError(f"fps must be positive, got {fps}")
        self.fps = float(fps)
        self.frames_written = 0
        self._writer: cv2.VideoWriter | None = None
        self._size: tuple[int, int] | None = None
        self.path.parent.mkdir(parents=True, exist_ok=True)
        _remove_dead_writers_files(self.path)
        # The writer's pid in the name: a killed writer's file is found and removed next time.
        fd, tmp = tempfile.mkstemp(suffix=_TEMP_SUFFIX, prefix=f".{self.path.name}.{os.getpid()}.",
                                   dir=self.path.parent)
        mask = os.umask(0)
        os.umask(mask)
        os.fchmod(fd, 0o666 & ~mask)  # mkstemp makes 0600; a video is meant to be shared
        os.close(fd)
        self._tmp = Path(tmp)

    def write(self, frame: np.ndarray) -> None:
        frame = np.asarray(frame)
        if frame.ndim != 3 or frame.shape[2] != 3 or frame.dtype != np.uint8:
            raise ValueError(f"frame must be (height, width, 3) uint8 RGB, got {frame.shape} {frame.dtype}")
        size = (frame.shape[1], frame.shape[0])
        if self._writer is None:
            self._writer = cv2.VideoWriter(str(self._tmp), cv2.VideoWriter_fourcc(*"mp4v"), self.fps, size)
            if not self._writer.isOpened():
                raise RuntimeError(f"OpenCV could not open an MP4 writer for {self.path}")
            self._size = size
        elif size != self._size:
            raise ValueError(f"frame {self.frames_written} is {size[0]}x{size[1]}, earlier frames {self._size}")
        self._writer.write(cv2.cvtColor(frame, cv2.COLOR_RGB2BGR))
        self.frames_written += 1

    def close(self) -> None:
        if self._writer is None:
            self._tmp.unlink(missing_ok=True)
            raise ValueError(f"no frames written; {self.path} not created")
        self._writer.release()
        os.replace(self._tmp, self.path)

    def abort(self) -> None:
        if self._writer is not None:
            self._writer.release()
        self._tmp.unlink(missing_ok=True)

    def __enter__(self) -> VideoWriter:
        return self

    def __exit__(self, exc_type, *rest) -> None:
        if exc_type is None:
            self.close()
        else:
            self.abort()


def read_video(path: str | Path) -> np.ndarray:
    """All frames of a video as an ``(n, height, width, 3)`` uint8 RGB array."""
    capture = cv2.VideoCapture(str(path))
    if not capture.isOpened():
        raise ValueError(f"cannot open video {path}")
    frames = []
    try:
        while True:
            ok, frame = capture.read()
            if not ok:
                break
            frames.append(cv2.cvtColor(frame, cv2.COLOR_BGR2RGB))
    finally:
        capture.release()
    if not frames:
        raise ValueError(f"video {path} has no readable frames")
    return np.stack(frames)
