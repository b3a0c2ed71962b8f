"""The arm's stereo vision (001 §2.3: "60 Hz video-based stereo vision. The pole is marked by
two color blobs which can be tracked in real-time"): blobs found in both eyes' frames,
triangulated to 3-D, and turned into the task's coordinates.

Two paths give the same measurement, the triangulated centres of both blobs (world frame, m):

- ``rendered``: both eyes are rendered off-screen; each blob is segmented by its colour (HSV
  threshold) and located by its image moments; the pixel pairs are triangulated with
  ``cv2.triangulatePoints`` through the cameras' projection matrices (from MuJoCo's).
- ``fast``: the true blob centres are projected through the same projection matrices, given
  Gaussian centroid noise and quantised (``PIXEL_NOISE``, ``PIXEL_QUANTUM``), then
  triangulated the same way.

``tests/domains/test_arm_pole.py`` measures how closely the two agree. ``pole_coordinates``
turns a measurement into the fingertip's position and the pole's tilts, as a vision system
that knows where on the pole its blobs sit would.
"""

from __future__ import annotations

import cv2
import numpy as np

from lab.domains.arm_pole import constants

# HSV windows (OpenCV's 0-180 hue) of the blobs' colours: green and magenta, saturated and
# bright; nothing else in the scene is both.
_HUE_WINDOWS = {"blob_low": (45, 75), "blob_high": (135, 165)}
_MIN_SATURATION, _MIN_VALUE = 120, 80
BLOBS = ("blob_low", "blob_high")


def track_blobs(frame: np.ndarray) -> np.ndarray:
    """The pixel centroids (u, v) of both blobs in an RGB ``frame``, shape (2, 2), in
    ``BLOBS`` order; NaN where a blob is not in view."""
    hsv = cv2.cvtColor(np.ascontiguousarray(frame), cv2.COLOR_RGB2HSV)
    out = np.full((2, 2), np.nan)
    for i, blob in enumerate(BLOBS):
        lo, hi = _HUE_WINDOWS[blob]
        mask = cv2.inRange(hsv, (lo, _MIN_SATURATION, _MIN_VALUE), (hi, 255, 255))
        moments = cv2.moments(mask, binaryImage=True)
        if moments["m00"] > 0:
            out[i] = moments["m10"] / moments["m00"], moments["m01"] / moments["m00"]
    return out


def project(P: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Pixels (..., n, 2) of world ``points`` (n, 3) through the 3 x 4 projection ``P``, or
    through each of a stack of them (..., 3, 4)."""
    homogeneous = points @ np.swapaxes(P[..., :3], -1, -2) + P[..., None, :, 3]
    return homogeneous[..., :2] / homogeneous[..., 2:]


def triangulate(P_left: np.ndarray, P_right: np.ndarray, left: np.ndarray, right: np.ndarray) -> np.ndarray:
    """World points (n, 3) seen at pixels ``left`` and ``right`` (n, 2 each); NaN rows where a
    pixel is NaN."""
    if np.isfinite(left).all() and np.isfinite(right).all():  # the common case, without the masks
        X = cv2.triangulatePoints(P_left, P_right, left.T, right.T)
        return (X[:3] / X[3]).T
    out = np.full((len(left), 3), np.nan)
    seen = np.isfinite(left).all(axis=1) & np.isfinite(right).all(axis=1)
    if seen.any():
        X = cv2.triangulatePoints(P_left, P_right, left[seen].T.astype(np.float64), right[seen].T.astype(np.float64))
        out[seen] = (X[:3] / X[3]).T
    return out


def pole_coordinates(blobs: np.ndarray, pole_length: float,
                     fractions: tuple[float, float] = constants.BLOB_FRACTIONS) -> np.ndarray:
    """The task's coordinates (x, y, theta_x, theta_y) from the two blobs' 3-D centres
    (``blobs``: 6 numbers, low then high, or an (n, 6) array of them): the pole's axis runs
    through both, the fingertip sits ``fractions[0] * pole_length`` below the low one, x and y
    are from the fingertip's home, and theta_x (theta_y) is the axis's tilt toward +x (+y)."""
    blobs = np.asarray(blobs, dtype=np.float64)
    low, high = blobs[..., :3], blobs[..., 3:6]
    axis = high - low
    axis = axis / np.linalg.norm(axis, axis=-1, keepdims=True)
    fingertip = low - fractions[0] * pole_length * axis
    home = np.asarray(constants.FINGERTIP_HOME)
    return np.stack([fingertip[..., 0] - home[0], fingertip[..., 1] - home[1],
                     np.arctan2(axis[..., 0], axis[..., 2]), np.arctan2(axis[..., 1], axis[..., 2])], axis=-1)


def rounded_noisy_pixels(pixels: np.ndarray, rng: np.random.Generator, noise: float,
                         quantum: float = constants.PIXEL_QUANTUM) -> np.ndarray:
    """The fast path's centroid: Gaussian noise of ``noise`` px per coordinate, then rounded
    to a multiple of ``quantum`` px."""
    return np.round((pixels + noise * rng.standard_normal(pixels.shape)) / quantum) * quantum


def in_frame(pixels: np.ndarray, width: int, height: int) -> np.ndarray:
    """Which pixels (..., 2) fall inside a ``width x height`` frame."""
    u, v = pixels[..., 0], pixels[..., 1]
    return (u >= 0) & (u <= width - 1) & (v >= 0) & (v <= height - 1)
