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
RELATIVE_LABEL_TOL : float
    A simulated body within ``RELATIVE_LABEL_TOL * scale`` of a contact is
    labelled in it (rollouts are integrated, not exact).
RELATIVE_MARGIN : float
    Slack added to bounding boxes and reach tests (``* scale``).
RELATIVE_COLLISION_SLOP : float
    pymunk's allowed overlap of shapes (``* scale``).
RELATIVE_ROUNDING : float
    The rounding of a coordinate of the world's size (``* scale``): below it a
    quantity is zero (an area's square root, a ray's hit parameter, a change
    of an iterate).
RELATIVE_NEWTON_STEP : float
    A Newton correction shorter than ``RELATIVE_NEWTON_STEP * scale`` has
    converged.

The solvers also widen the coincidence tolerance ``length`` by named factors
(never by local numbers), loosest last:

SLACK : float
    Inside and overlap tests, clustering of computed intersections and
    same-carrier checks: a few roundings of ``length``.
SOLVE : float
    A point solved onto a surface is still on it.
PROBE : float
    Offsets that probe which side of a boundary a point is on, and points
    found by different solvers (Newton from different starts) being one.
NEAR : float
    Features of neighbouring slices or samples being one feature, and the
    short pieces that vanish between them.
MATCH : float
    The loosest: a critical event's point matched to a sampled slice's corner.
CONVERGED : float
    A Newton step of a slice point shorter than ``CONVERGED * length`` has
    converged.
SMOOTH_TURN_DEG : float
    Facets of a mesh that meet turning by at most this many degrees may be
    one smooth surface (:mod:`.surfaces`): the angle beyond which thesis
    Fig. 8.6 tells two contact frames apart 98 % of the time.
BOUND_ROUNDING : float
    The relative rounding allowed a log-likelihood bound (the observer's
    replay cut, :attr:`featuregraph.runtime.estimators.NodeEstimator.ll_bound`):
    a bound is widened by it, and a path is dropped only below it.
DEPENDENT_NORMALS : float
    Contact normals whose Gram determinant is below this fraction of the
    product of its diagonal are dependent (one plane twice, two walls facing
    each other): their pushes are solved by least squares, not the normal
    equations.
RELATIVE_POINT_RADIUS : float
    A point body is simulated as a disk of this radius (times the scale)
    among obstacles shrunk by it, so that it cannot tunnel through a corner.
INPUT_NOISE : float
    A world whose coordinates come rounded (a binary STL stores single
    precision: 6e-8 of a coordinate, 1.8e-9 m at 30 mm, 18 times the 1e-10
    m that ``RELATIVE_LENGTH_TOL`` gives a 0.1 m world) makes the planes and
    points derived from them wrong by up to this many roundings: facets of
    one flat face no longer coplanar, a peg's side no longer parallel to the
    bore's.  The coincidence length is then this many roundings, and the
    probe (the thinnest cell, the shortest crease) ``SOLVE`` of those, no
    longer ``PROBE``: the 25 um wall strips of a 128-segment bore must stay.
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
    "DEPENDENT_NORMALS",
    "BOUND_ROUNDING",
    "SMOOTH_TURN_DEG",
    "RELATIVE_LABEL_TOL",
    "RELATIVE_MARGIN",
    "RELATIVE_COLLISION_SLOP",
    "RELATIVE_ROUNDING",
    "RELATIVE_NEWTON_STEP",
    "SLACK",
    "SOLVE",
    "PROBE",
    "NEAR",
    "MATCH",
    "CONVERGED",
    "RELATIVE_MIN_FEATURE",
    "MAX_MAGNITUDE",
    "MIN_POSITIVE",
    "MAX_RATE_HZ",
    "INPUT_NOISE",
    "Tolerances",
]

RELATIVE_LENGTH_TOL = 1e-9
RELATIVE_SAMPLE_TOL = 1e-7
ANGLE_TOL = 1e-9
ARC_SEGMENTS_PER_RADIAN = 64
RELATIVE_POINT_RADIUS = 0.005
DEPENDENT_NORMALS = 1e-12
BOUND_ROUNDING = 1e-9
SMOOTH_TURN_DEG = 20.0
RELATIVE_LABEL_TOL = 1e-4
RELATIVE_MARGIN = 1e-3
RELATIVE_COLLISION_SLOP = 1e-6
RELATIVE_ROUNDING = 1e-12
RELATIVE_NEWTON_STEP = 1e-15
SLACK = 10
SOLVE = 100
PROBE = 1e3
NEAR = 1e4
MATCH = 1e5
CONVERGED = 1e-3
RELATIVE_MIN_FEATURE = 1e-6
MAX_MAGNITUDE = 1e9
MIN_POSITIVE = 1e-100
MAX_RATE_HZ = 1e6
INPUT_NOISE = 16.0


@dataclass(frozen=True)
class Tolerances:
    """Absolute tolerances for one world.

    Parameters
    ----------
    scale : float
        Characteristic length of the world (metres or the world's units).
    input_rounding : float, optional
        How far the world's coordinates may be off what they stand for (0:
        exact; a binary STL's single precision, :attr:`.World.input_rounding`).

    Attributes
    ----------
    length : float
        Coincidence tolerance (same point, contact holds): ``RELATIVE_LENGTH_TOL``
        of the scale, or ``INPUT_NOISE`` roundings where that is more.
    sample : float
        Tolerance for independent checks of sampled points.
    angle : float
        Parallelism tolerance in radians.
    slack : float
        ``SLACK`` times ``length``.
    probe : float
        ``PROBE`` times ``length`` for exact input; ``SOLVE`` times it where
        the input's rounding widened ``length``, and never less than for
        exact input.
    fit : float
        How far a mesh vertex may lie off a smooth primitive it is taken to
        be on (``SLACK`` times ``probe``).
    label, margin, collision_slop, rounding, newton_step : float
        The ``RELATIVE_*`` ones times the scale.

    Examples
    --------
    >>> t = Tolerances(2.0)
    >>> t.length, t.label
    (2e-09, 0.0002)
    >>> s = Tolerances(0.1, input_rounding=0.03 * 2.0 ** -24)     # float32 at 30 mm
    >>> f"{s.length:.2e}", round(s.probe / s.length), round(t.probe / t.length)
    ('2.86e-08', 100, 1000)
    """

    scale: float
    input_rounding: float = 0.0

    @property
    def _exact_length(self) -> float:
        return RELATIVE_LENGTH_TOL * self.scale

    @property
    def length(self) -> float:
        return max(self._exact_length, INPUT_NOISE * self.input_rounding)

    @property
    def sample(self) -> float:
        return RELATIVE_SAMPLE_TOL * self.scale

    @property
    def angle(self) -> float:
        return ANGLE_TOL

    @property
    def slack(self) -> float:
        return SLACK * self.length

    @property
    def probe(self) -> float:
        return max(PROBE * self._exact_length, SOLVE * self.length)

    @property
    def fit(self) -> float:
        return SLACK * self.probe

    @property
    def label(self) -> float:
        return RELATIVE_LABEL_TOL * self.scale

    @property
    def margin(self) -> float:
        return RELATIVE_MARGIN * self.scale

    @property
    def collision_slop(self) -> float:
        return RELATIVE_COLLISION_SLOP * self.scale

    @property
    def rounding(self) -> float:
        return RELATIVE_ROUNDING * self.scale

    @property
    def newton_step(self) -> float:
        return RELATIVE_NEWTON_STEP * self.scale
