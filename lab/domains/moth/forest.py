"""The forest: trunks planted in the ring from a seed, and the distance to the nearest one.

A forest is a seeded draw (dart throwing: uniform positions over the ring's area, each kept if
it leaves ``TREE_MIN_GAP`` of clear ground to every trunk kept before it), so one seed is one
forest for every run, process and machine.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from lab.domains.moth import constants

_MAX_DARTS_PER_TREE = 200


@dataclass(frozen=True)
class Forest:
    """Trunk centres ``xy`` (n, 2) in metres, radii ``radius`` (n,) and grey ``shade`` (n,)."""

    xy: np.ndarray
    radius: np.ndarray
    shade: np.ndarray

    def __post_init__(self):
        n = len(self.radius)
        if self.xy.shape != (n, 2) or self.shade.shape != (n,):
            raise ValueError(f"Forest: xy must be ({n}, 2) and shade ({n},) for {n} radii, "
                             f"got {self.xy.shape} and {self.shade.shape}")

    def __len__(self) -> int:
        return len(self.radius)

    def clearance(self, x: float, y: float) -> np.ndarray:
        """Distance (m) from the point to each trunk's surface (negative inside a trunk)."""
        return np.hypot(self.xy[:, 0] - x, self.xy[:, 1] - y) - self.radius

    def path_clearance(self, start: np.ndarray, end: np.ndarray) -> float:
        """The least distance (m) from the straight path ``start`` -> ``end`` (x, y each) to a
        trunk's surface: a fast flight cannot step over a trunk unseen."""
        start, step = np.asarray(start, dtype=np.float64), np.asarray(end, dtype=np.float64) - start
        offset = self.xy - start
        length2 = float(step @ step)
        t = np.clip(offset @ step / length2, 0.0, 1.0) if length2 > 0 else np.zeros(len(self.radius))
        gap = offset - t[:, None] * step
        return float(np.min(np.hypot(gap[:, 0], gap[:, 1]) - self.radius))

    def nearest(self, x: float, y: float) -> tuple[int, float]:
        """The nearest trunk's index and the distance (m) from the point to its surface."""
        gaps = self.clearance(x, y)
        i = int(np.argmin(gaps))
        return i, float(gaps[i])


def plant(seed: int, *, count: int = constants.TREE_COUNT, inner: float = constants.FOREST_INNER_RADIUS,
          outer: float = constants.FOREST_OUTER_RADIUS, min_gap: float = constants.TREE_MIN_GAP,
          radius_range: tuple[float, float] = constants.TREE_RADIUS_RANGE,
          shade_range: tuple[float, float] = constants.TREE_SHADE_RANGE) -> Forest:
    """The forest of ``seed``: ``count`` trunks wholly inside the ring ``inner``-``outer`` (m).

    Raises:
        ValueError: if the ring cannot hold ``count`` trunks with that gap (the darts run out).
    """
    if not 0 <= inner < outer:
        raise ValueError(f"plant: the ring needs 0 <= inner < outer, got inner={inner}, outer={outer}")
    rng = np.random.default_rng([seed, 0x3077])  # the forest's own stream, apart from the trial's draws
    xy, radius, shade = np.empty((count, 2)), np.empty(count), np.empty(count)
    n, darts = 0, 0
    while n < count:
        darts += 1
        if darts > _MAX_DARTS_PER_TREE * count:
            raise ValueError(f"plant: only {n} of {count} trunks fit in the ring {inner}-{outer} m "
                             f"with {min_gap} m gaps; plant fewer or widen the ring")
        r = rng.uniform(*radius_range)
        # Uniform over the annulus where the whole trunk fits: radius by the square-root rule.
        rho = math.sqrt(rng.uniform((inner + r) ** 2, (outer - r) ** 2))
        phi = rng.uniform(-math.pi, math.pi)
        p = (rho * math.cos(phi), rho * math.sin(phi))
        if n and np.min(np.hypot(xy[:n, 0] - p[0], xy[:n, 1] - p[1]) - radius[:n]) < r + min_gap:
            continue
        xy[n], radius[n], shade[n] = p, r, rng.uniform(*shade_range)
        n += 1
    return Forest(xy, radius, shade)
