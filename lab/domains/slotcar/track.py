"""The slotcar track's geometry: a closed centreline of straights and circular arcs, by arc length.

000 gives only the length (14 m, §4.1, Fig. 2A). The layout is ours (``constants.TRACK``): a
rounded rectangle whose four corners have different radii, with a chicane (right, left, right)
in the home straight, so the speed a car can carry varies along the lap as on a real club
track. The track runs counter-clockwise from the start line at the origin, heading +x.

Everything here is plain geometry on numpy arrays (no simulator): the model generator
(``models/slotcar/generate.py``) lays the slot's walls and paints the surface from it, the
domain turns a car position into arc position, and the expert plans its speed on it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Segment:
    """A straight (``radius == 0``) or a circular arc turning by ``angle`` rad (> 0 left)."""

    length: float
    radius: float = 0.0
    angle: float = 0.0

    @property
    def curvature(self) -> float:
        """Signed curvature 1/m (> 0 turning left)."""
        return 0.0 if self.radius == 0.0 else math.copysign(1.0 / self.radius, self.angle)


def straight(length: float) -> Segment:
    if not length > 0:
        raise ValueError(f"a straight needs a positive length, got {length}")
    return Segment(length)


def arc(radius: float, degrees: float) -> Segment:
    if not (radius > 0 and degrees != 0):
        raise ValueError(f"an arc needs a positive radius and a non-zero angle, got {radius}, {degrees}")
    angle = math.radians(degrees)
    return Segment(radius * abs(angle), radius, angle)


class Track:
    """A closed centreline made of ``segments``, starting at ``(0, 0)`` heading +x.

    Raises:
        ValueError: if the segments do not close (end where they start, heading where they
            started, within ``tolerance`` metres and radians).
    """

    def __init__(self, segments: tuple[Segment, ...], tolerance: float = 1e-9):
        if not segments:
            raise ValueError("a track needs at least one segment")
        self.segments = tuple(segments)
        starts, x, y, heading = [], 0.0, 0.0, 0.0
        for seg in self.segments:
            starts.append((x, y, heading))
            x, y, heading = _advance(x, y, heading, seg, seg.length)
        gap = math.hypot(x, y)
        turn = heading - 2.0 * math.pi
        if gap > tolerance or abs(turn) > tolerance:
            raise ValueError(f"the track does not close: it ends {gap:.3g} m from its start, heading off by "
                             f"{turn:.3g} rad (the turns must add up to one full left turn)")
        self._starts = np.array(starts)
        self._offsets = np.concatenate([[0.0], np.cumsum([s.length for s in self.segments])])
        self.length = float(self._offsets[-1])
        self._nearest_memo: dict[tuple[float, float], tuple[float, float]] = {}

    # ------------------------------------------------------------------ by arc length
    def _locate(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        s = np.mod(np.asarray(s, dtype=np.float64), self.length)
        index = np.clip(np.searchsorted(self._offsets, s, side="right") - 1, 0, len(self.segments) - 1)
        return index, s - self._offsets[index]

    def pose(self, s) -> np.ndarray:
        """``(..., 3)``: x, y (m) and heading (rad, unwrapped within a lap) at arc position ``s``."""
        index, along = self._locate(s)
        out = np.empty(index.shape + (3,))
        for i in np.unique(index):
            mask = index == i
            x0, y0, h0 = self._starts[i]
            out[mask] = np.stack(_advance(x0, y0, h0, self.segments[i], along[mask]), axis=-1)
        return out

    def heading(self, s: float) -> float:
        """The centreline's heading (rad, unwrapped within a lap) at one arc position ``s``."""
        s = float(s) % self.length
        i = min(int(np.searchsorted(self._offsets, s, side="right")) - 1, len(self.segments) - 1)
        seg, h0 = self.segments[i], float(self._starts[i, 2])
        return h0 if seg.radius == 0.0 else h0 + math.copysign(1.0, seg.angle) * (s - float(self._offsets[i])) / seg.radius

    def arc_step(self, s_from, s_to):
        """The signed arc length (m) from ``s_from`` to ``s_to`` the short way round the lap, in
        [-length/2, length/2) (floats or arrays): how far a car moved between two readings."""
        half = self.length / 2
        return (s_to - s_from + half) % self.length - half

    def curvature(self, s) -> np.ndarray:
        """Signed curvature (1/m) at arc position ``s``."""
        index, _ = self._locate(s)
        return np.array([seg.curvature for seg in self.segments])[index]

    def offset_points(self, s, lateral: float) -> np.ndarray:
        """``(..., 2)`` points ``lateral`` m to the left of the centreline at ``s``."""
        pose = self.pose(s)
        return pose[..., :2] + lateral * np.stack([-np.sin(pose[..., 2]), np.cos(pose[..., 2])], axis=-1)

    # ---------------------------------------------------------------- from a position
    def project(self, xy) -> tuple[np.ndarray, np.ndarray]:
        """The nearest centreline point of each ``(..., 2)`` position: ``(s, lateral)``, its arc
        position and the signed distance to its left (m)."""
        xy = np.asarray(xy, dtype=np.float64)
        flat = xy.reshape(-1, 2)
        found = np.array([self.nearest(float(x), float(y)) for x, y in flat]).reshape(-1, 2)
        return found[:, 0].reshape(xy.shape[:-1]), found[:, 1].reshape(xy.shape[:-1])

    def nearest(self, x: float, y: float) -> tuple[float, float]:
        """``project`` of one position, as Python floats: ``(s, lateral)``."""
        # A race asks for the guide's place several times per control step (reward, deslotted,
        # info): the last few answers are kept, keyed by the exact position.
        key = (x, y)
        found = self._nearest_memo.get(key)
        if found is None:
            if len(self._nearest_memo) >= 8:
                self._nearest_memo.clear()
            found = self._nearest_memo[key] = self._nearest(x, y)
        return found

    def _nearest(self, x: float, y: float) -> tuple[float, float]:
        # Per segment in Python floats (a car's position at every control step: numpy's call
        # overhead on a dozen segments would cost more than the arithmetic).
        best = (math.inf, 0.0, 0.0)
        for (x0, y0, h0), offset, seg in zip(self._starts.tolist(), self._offsets.tolist(), self.segments):
            if seg.radius == 0.0:
                c, s_ = math.cos(h0), math.sin(h0)
                along = min(max((x - x0) * c + (y - y0) * s_, 0.0), seg.length)
                px, py, heading = x0 + along * c, y0 + along * s_, h0
            else:
                side = 1.0 if seg.angle > 0 else -1.0  # the centre lies to the left of a left turn
                cx, cy = x0 - side * seg.radius * math.sin(h0), y0 + side * seg.radius * math.cos(h0)
                start = math.atan2(y0 - cy, x0 - cx)
                swept = (side * (math.atan2(y - cy, x - cx) - start)) % (2.0 * math.pi)  # from the start
                if swept > abs(seg.angle):  # beyond the arc: the nearer end
                    swept = abs(seg.angle) if swept - abs(seg.angle) < 2.0 * math.pi - swept else 0.0
                along = seg.radius * swept
                px, py = cx + seg.radius * math.cos(start + side * swept), cy + seg.radius * math.sin(start + side * swept)
                heading = h0 + side * swept
            d = math.hypot(x - px, y - py)
            if d < best[0]:
                lateral = -(x - px) * math.sin(heading) + (y - py) * math.cos(heading)
                best = (d, (offset + along) % self.length, lateral)
        return best[1], best[2]

    def bounds(self, margin: float = 0.0) -> tuple[float, float, float, float]:
        """``(x_min, x_max, y_min, y_max)`` of the centreline, widened by ``margin``."""
        points = self.pose(np.linspace(0.0, self.length, 4001))
        return (float(points[:, 0].min() - margin), float(points[:, 0].max() + margin),
                float(points[:, 1].min() - margin), float(points[:, 1].max() + margin))


def _advance(x0, y0, h0, seg: Segment, along):
    """The pose ``along`` metres into ``seg`` from the pose ``(x0, y0, h0)``."""
    along = np.asarray(along, dtype=np.float64)
    if seg.radius == 0.0:
        return x0 + along * math.cos(h0), y0 + along * math.sin(h0), h0 + 0.0 * along
    side = math.copysign(1.0, seg.angle)
    heading = h0 + side * along / seg.radius
    x = x0 + side * seg.radius * (np.sin(heading) - math.sin(h0))
    y = y0 - side * seg.radius * (np.cos(heading) - math.cos(h0))
    if along.ndim == 0:
        return float(x), float(y), float(heading)
    return x, y, heading
