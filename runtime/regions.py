"""Where a free-space partition begins: its back-projection region (thesis Def. 5.4).

A graph's free space is split by action into partitions - the regions of the
plane from which the action leads to the same outcomes - and their nodes share
every measurement model, so the forces, velocities and vibration of free flight
cannot tell them apart.  Where the flight *starts* can: the body's position at a
partition instance's first sample must lie in that partition's region.  The
observer scores it once per instance as a Gaussian tail in the distance outside
the region (0 inside), with the uncertainty of the instance's start - the
position noise and the body's travel, at its measured velocity, over the
change time's uncertainty :data:`CHANGE_TIME_S`.
"""

from __future__ import annotations

import math

import numpy as np

from featuregraph.geometry.errors import ParameterValueError

__all__ = ["EntryRegion", "region_geometry", "CHANGE_TIME_S"]


def _crossings(starts, steps, end_y, p):
    """Per edge (``starts``, ``steps``: ``(n, 2)``; ``end_y``: its end's y),
    whether the ray from ``p`` towards +x crosses it (even-odd rule)."""
    ax, ay, by = starts[:, 0], starts[:, 1], end_y
    crosses = (ay > p[1]) != (by > p[1])
    with np.errstate(divide="ignore", invalid="ignore"):
        x = ax + (p[1] - ay) * steps[:, 0] / steps[:, 1]
    return crosses & (p[0] < x)

#: Uncertainty of an instance's start time (s): about the change detector's delay.
CHANGE_TIME_S = 0.02


def region_geometry(region):
    """A graph's ``partition.region`` (polygons as lists of rings, outer first)
    as one shapely geometry.

    Examples
    --------
    >>> region_geometry([[[[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]]]).area
    1.0
    """
    import shapely
    return shapely.union_all([shapely.Polygon(p[0], p[1:]) for p in region])


class EntryRegion:
    """A partition's region, scored at the first position of an instance.

    Parameters
    ----------
    region : list
        The graph's ``partition.region``: polygons, each a list of rings of
        ``[x, y]`` (outer first).
    position_sigma : float
        Standard deviation of the (conditioned) position, m.

    Examples
    --------
    >>> square = [[[[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]]]
    >>> r = EntryRegion(square, 0.1)
    >>> r.log_likelihood([0.5, 0.5]), round(r.log_likelihood([1.2, 0.5]), 6)
    (0.0, -2.0)
    >>> round(r.log_likelihood([1.2, 0.5], velocity=[5.0, 0.0]), 6)   # 0.1 m of travel
    -1.0
    """

    __slots__ = ("polygons", "starts", "steps", "length2", "position_sigma", "_firsts",
                 "_end_y")

    def __init__(self, region, position_sigma):
        if not (position_sigma > 0 and math.isfinite(position_sigma)):
            raise ParameterValueError("EntryRegion: position_sigma must be a positive number")
        #: each polygon's rings as ``(n, 2)`` arrays, outer first
        self.polygons = [[np.asarray(r, float).reshape(-1, 2) for r in p] for p in region]
        rings = [r for p in self.polygons for r in p]
        self.starts = np.vstack(rings)                       # every ring's edges
        ends = [np.roll(r, -1, axis=0) for r in rings]
        self.steps = np.vstack([b - r for b, r in zip(ends, rings)])
        self._end_y = np.concatenate([b[:, 1] for b in ends])
        # each polygon's first edge: its rings' edges follow one another
        sizes = [sum(len(r) for r in poly) for poly in self.polygons]
        self._firsts = np.concatenate([[0], np.cumsum(sizes)[:-1]]).astype(np.intp)
        length2 = np.einsum("ij,ij->i", self.steps, self.steps)
        self.length2 = np.where(length2 > 0, length2, 1.0)   # (a repeated point: u = 0)
        self.position_sigma = float(position_sigma)

    def distance(self, p) -> float:
        """The distance of ``p`` outside the region (0 inside or on its
        boundary): the nearest ring edge's, where no polygon holds ``p``.

        A polygon holds ``p`` where a ray from it crosses the polygon's rings,
        its holes' with its outer one's, an odd number of times (inside the
        outer ring and in none of its holes: a valid polygon's holes lie
        inside it and apart), every polygon's crossings counted in one pass."""
        p = np.asarray(p, float)[:2]
        hits = _crossings(self.starts, self.steps, self._end_y, p).astype(np.intp)
        if np.any(np.add.reduceat(hits, self._firsts) % 2):
            return 0.0
        rel = p - self.starts
        u = np.clip(np.einsum("ij,ij->i", rel, self.steps) / self.length2, 0.0, 1.0)
        gap = rel - u[:, None] * self.steps
        return float(np.sqrt(np.min(np.einsum("ij,ij->i", gap, gap))))

    def log_likelihood(self, x, velocity=None) -> float:
        """``-d^2 / (2 s^2)`` for the distance ``d`` of ``x[:2]`` outside, ``s``
        the position noise and the travel ``|v| CHANGE_TIME_S`` combined."""
        d = self.distance(x)
        if d <= 0:
            return 0.0
        speed = 0.0
        if velocity is not None:
            v = np.asarray(velocity, float)[:2]
            speed = float(np.hypot(v[0], v[1])) if np.all(np.isfinite(v)) else 0.0
        s = math.hypot(self.position_sigma, speed * CHANGE_TIME_S)
        return -0.5 * (d / s) ** 2
