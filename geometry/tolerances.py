"""All geometric tolerances, in one place.

Tolerances are relative to the size of the world so that a world written in
millimetres-as-metres (0.006) and one written in metres behave the same.  The
world's *scale* is the diagonal of the bounding box of every obstacle, the
moving body and the start pose.

Attributes
----------
RELATIVE_LENGTH_TOL : float
    Two points closer than ``RELATIVE_LENGTH_TOL * scale`` are the same point;
    a contact holds when the gap is below it.
RELATIVE_SAMPLE_TOL : float
    Tolerance used when *checking* sampled points against independent
    distance computations (looser: independent code paths round differently).
ANGLE_TOL : float
    Two directions closer than this (radians) are parallel.
RELATIVE_MIN_FEATURE : float
    An obstacle edge or box side shorter than this fraction of the world's
    scale is refused as degenerate (the geometry resolves 1e-9 of the scale;
    a feature must be far above it).
MAX_MAGNITUDE : float
    No number in a world may exceed this in absolute value (world units):
    coordinates, sizes, forces, damping.  Squares must stay finite.
MIN_POSITIVE : float
    A positive quantity (a sigma, a size, a damping) below this is refused:
    its square or reciprocal is not representable.
MAX_RATE_HZ : float
    Highest sensor rate accepted.
RELATIVE_POINT_RADIUS : float
    A point body is simulated as a disk of this radius (times the scale)
    among obstacles shrunk by it, so that it cannot tunnel through a corner.
ARC_SEGMENTS_PER_RADIAN : int
    Chords per radian when an exact arc must be turned into a polyline (only
    for polygonising free-space faces and for pictures; manifolds stay exact).
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = [
    "RELATIVE_LENGTH_TOL",
    "RELATIVE_SAMPLE_TOL",
    "ANGLE_TOL",
    "ARC_SEGMENTS_PER_RADIAN",
    "RELATIVE_POINT_RADIUS",
    "RELATIVE_MIN_FEATURE",
    "MAX_MAGNITUDE",
    "MIN_POSITIVE",
    "MAX_RATE_HZ",
    "Tolerances",
]

RELATIVE_LENGTH_TOL = 1e-9
RELATIVE_SAMPLE_TOL = 1e-7
ANGLE_TOL = 1e-9
ARC_SEGMENTS_PER_RADIAN = 64
RELATIVE_POINT_RADIUS = 0.005
RELATIVE_MIN_FEATURE = 1e-6
MAX_MAGNITUDE = 1e9
MIN_POSITIVE = 1e-100
MAX_RATE_HZ = 1e6


@dataclass(frozen=True)
class Tolerances:
    """Absolute tolerances for one world.

    Parameters
    ----------
    scale : float
        Characteristic length of the world (metres or the world's units).

    Attributes
    ----------
    length : float
        Coincidence tolerance (same point, contact holds).
    sample : float
        Tolerance for independent checks of sampled points.
    angle : float
        Parallelism tolerance in radians.
    """

    scale: float

    @property
    def length(self) -> float:
        return RELATIVE_LENGTH_TOL * self.scale

    @property
    def sample(self) -> float:
        return RELATIVE_SAMPLE_TOL * self.scale

    @property
    def angle(self) -> float:
        return ANGLE_TOL
