"""What every world kind provides (:class:`WorldKind`).

A *kind* is what the moving body is and how it moves: a point or disk in the
plane, a translating polygon, a rotating polygon, a point or sphere in space.
It fixes the pose's coordinates and the trace columns, which C-space solver
and which constraint equations apply, how a start pose is tested against the
obstacles, and which simulation engine of :mod:`featuregraph.projection`
rolls it out.  Code outside the kind modules asks the world's kind
(``world.kind``) instead of testing its dimension or its body's shape.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np

from ..cones import cone_direction, cone_direction_3d

#: A face is named by the axis its normal is within 30 degrees of (cosine).
FACING_COS = 0.8660254037844387

__all__ = ["WorldKind", "PlanarKind", "SpatialKind", "BodyOutline", "round_body_problems", "solid_field_problems"]


@dataclass(frozen=True)
class BodyOutline:
    """A planar body as a physics engine and a labeller see it.

    Attributes
    ----------
    vertices : numpy.ndarray or None
        The polygon in the body frame, ``(n, 2)`` in file order; None for a
        point or disk.
    radius : float
        A disk's radius (0 for a point or a polygon).
    sim_radius : float
        The radius a point is simulated with (obstacles shrunk by it;
        :data:`~featuregraph.geometry.tolerances.RELATIVE_POINT_RADIUS`), 0
        otherwise.
    size : float
        The body's size for the simulation step (a tenth of it per step).
    reach : float
        The polygon's farthest vertex from the reference point (0 otherwise).

    Examples
    --------
    >>> import featuregraph as fg
    >>> o = fg.load_world("point-hole").kind.outline(fg.load_world("point-hole"))
    >>> o.vertices is None, o.radius, o.sim_radius > 0
    (True, 0.0, True)
    """

    vertices: object
    radius: float
    sim_radius: float
    size: float
    reach: float


def round_body_problems(doc: dict) -> list:
    """Fields a point, disk or sphere body must not have: a polygon's
    ``vertices`` and ``rotation``, and a point's ``radius``.

    Examples
    --------
    >>> round_body_problems({"moving": {"shape": "point", "radius": 0.01}})
    [(['moving', 'radius'], 'a point has no radius')]
    """
    mv = doc["moving"]
    out = [(["moving", k], f"only a polygon body has {k!r}")
           for k in ("vertices", "rotation") if k in mv]
    if mv["shape"] == "point" and "radius" in mv:
        out.append((["moving", "radius"], "a point has no radius"))
    return out + solid_field_problems(doc)


def solid_field_problems(doc: dict) -> list:
    """A polyhedron's ``faces`` or a box's ``size`` on a body of another shape.

    Examples
    --------
    >>> solid_field_problems({"moving": {"shape": "polygon", "size": [1, 1, 1]}})
    [(['moving', 'size'], "only a box body has 'size'")]
    """
    mv = doc["moving"]
    owner = {"faces": "polyhedron", "mesh": "polyhedron", "size": "box"}
    return [(["moving", k], f"only a {shape} body has {k!r}")
            for k, shape in owner.items() if k in mv and mv["shape"] != shape]


class WorldKind(ABC):
    """Base class of the world kinds (one subclass per kind, one module each).

    Attributes
    ----------
    name : str
        The kind's name (``"planar-point"``).
    dimension : int
        The workspace's (2 or 3).
    position_columns, force_columns : tuple of str
        The trace file's pose and generalized-force columns (contract).
    rotates : bool
        The pose has an angle (x, y, theta).
    backprojects : bool
        Back-projection partitions of free space (Def. 5.4) are computed.
    shapes : tuple of str
        The ``moving.shape`` values the kind takes.
    engine : str
        The simulation engine family of :mod:`featuregraph.projection.engines`
        (``"planar"``: pymunk; ``"spatial"``: the quasi-static damper).
    obstacle_form : str
        How the world's obstacles are given: ``"polygon"`` (rings in the
        plane) or ``"polyhedron"`` (boxes and meshes in space).
    body_ring : bool
        The body is a polygon given by its ``vertices`` (checked as a ring).
    body_solid : bool
        The body is a convex polyhedron (a ``box`` or ``vertices`` and
        ``faces``, checked closed, outward and convex).
    cspace_picture : str
        Which picture ``plot cspace`` draws: ``"planar"`` (the arrangement),
        ``"slice"`` (a rotating body's slice at one angle) or ``"spatial"``.
    facings : tuple of (str, str)
        Per axis, the words for a face whose outward normal points along it,
        negative then positive (:meth:`facing`).

    Examples
    --------
    >>> import featuregraph as fg
    >>> kind = fg.load_world("peg-in-hole").kind
    >>> kind.name, kind.position_columns, kind.engine, kind.backprojects
    ('rotating-polygon', ('x', 'y', 'theta'), 'planar', False)
    """

    name = "abstract"
    dimension = 0
    position_columns: tuple = ()
    force_columns: tuple = ()
    rotates = False
    backprojects = False
    shapes: tuple = ()
    obstacle_form = "polygon"
    body_ring = False
    body_solid = False
    cspace_picture = "planar"
    engine = ""
    facings: tuple = ()

    # ----------------------------------------------------------- identity
    @classmethod
    @abstractmethod
    def matches(cls, doc: dict) -> bool:
        """Whether a (schema-valid) world document is of this kind."""

    @classmethod
    def moving_problems(cls, doc: dict) -> list:
        """``(field path, message)`` for a moving body this kind cannot take:
        the shapes of the other dimension, fields the shape does not have."""
        return []

    def __repr__(self) -> str:
        return f"<world kind {self.name}>"

    def __eq__(self, other) -> bool:
        return type(self) is type(other)

    def __hash__(self) -> int:
        return hash(type(self))

    # ----------------------------------------------------------- coordinates
    @property
    def dof(self) -> int:
        """Generalized coordinates of the pose."""
        return len(self.position_columns)

    @property
    def translation_dims(self) -> int:
        """Translational coordinates (the pose's first ones)."""
        return self.dimension

    def translation(self, v) -> np.ndarray:
        """The translational part of a pose-sized vector (a velocity, a force)."""
        return np.asarray(v, float)[..., :self.translation_dims]

    def body_speed(self, world, v) -> float:
        """How fast the body moves for a pose-rate ``v``: its translation's speed
        (a rotating kind adds the turn's speed at the rim)."""
        u = self.translation(v)
        return math.sqrt(float(u @ u))            # numpy's norm, as it does it

    def command_in_cone(self, force, half_angle_deg, rng) -> np.ndarray:
        """A commanded force with its direction drawn uniformly in the cone
        (the planar kinds: one angle, one draw of ``rng``)."""
        return cone_direction(force, half_angle_deg, rng.random())

    def rim(self, world) -> float:
        """The body's largest distance from its reference point (0 for a point;
        what a turn moves the body's boundary by, per radian)."""
        return float(world.moving.radius)

    def body_points(self, world):
        """Points of the body (body frame) that bound it, for the world's scale."""
        return None

    def body_angle(self, pose) -> float:
        """The body's orientation at ``pose`` (radians; 0 for kinds that do not
        turn)."""
        return 0.0

    # ----------------------------------------------------------- 3-D frames
    def pose_from_frame(self, position, quat_xyzw) -> np.ndarray:
        """The world's poses, shape (n, dof), of body frames given in 3-D (a
        robot's pose topic: positions (n, 3), orientations (n, 4) as quaternions
        ``(x, y, z, w)``): the translation's coordinates (a turning kind adds
        its angle)."""
        return np.asarray(position, float)[:, :self.translation_dims].copy()

    def frame_from_pose(self, pose) -> tuple:
        """``(position (n, 3), quaternion (n, 4))`` of poses (n, dof): the
        inverse of :meth:`pose_from_frame` (the other coordinates 0, the
        orientation the world's own unless the kind turns)."""
        pose = np.atleast_2d(np.asarray(pose, float))
        position = np.zeros((len(pose), 3))
        position[:, :self.translation_dims] = pose[:, :self.translation_dims]
        quat = np.zeros((len(pose), 4))
        quat[:, 3] = 1.0
        return position, quat

    def generalized_from_wrench(self, force, torque) -> np.ndarray:
        """The generalized forces (n, dof) of world-frame wrenches (each (n, 3),
        the torque about the body's reference point), eq. 4.9: the force's
        translational components (a turning kind adds the torque about z)."""
        return np.asarray(force, float)[:, :self.translation_dims].copy()

    def wrench_from_generalized(self, generalized) -> tuple:
        """``(force (n, 3), torque (n, 3))`` of generalized forces (n, dof): the
        inverse of :meth:`generalized_from_wrench` (components the kind does not
        model are 0)."""
        g = np.atleast_2d(np.asarray(generalized, float))
        force = np.zeros((len(g), 3))
        force[:, :self.translation_dims] = g[:, :self.translation_dims]
        return force, np.zeros((len(g), 3))

    # ----------------------------------------------------------- geometry
    @abstractmethod
    def cspace(self, world, progress=None, **options):
        """``(manifolds, adjacency)`` of the world's C-space."""

    @abstractmethod
    def nominal_component(self, world, contact) -> dict:
        """One contact's constraint component, its nominal geometry only: the
        ``type`` (``line``, ``circle``, ``point``, ``plane``, ``cylinder``,
        ``cone``, ``sphere``, ``B``, ``A``) and its spec's fields
        (:mod:`..component_specs`), unrounded.  The compiler writes it (with
        the estimated parameters and their prior) and the C-space solvers
        evaluate it (:func:`..constraints.constraint_for`)."""

    def constraint(self, world, contact):
        """The constraint equations of one contact (:mod:`..constraints`)."""
        from ..constraints import constraint_for
        return constraint_for(world, contact)

    def component_type(self, world, contact) -> str:
        """The constraint component type of one contact (:meth:`nominal_component`)."""
        return self.nominal_component(world, contact)["type"]

    def facing(self, normal) -> str:
        """The word for a face with this outward normal: its axis's
        (:attr:`facings`) where the normal is within 30 degrees of one, else
        ``slope``.

        Examples
        --------
        >>> import featuregraph as fg
        >>> kind = fg.load_world("box-corner").kind
        >>> kind.facing([0.0, 0.0, 1.0]), kind.facing([-1.0, 0.0, 0.0]), kind.facing([1, 0, 1])
        ('top', '-x face', 'slope')
        """
        n = np.asarray(normal, float)
        k = int(np.argmax(np.abs(n)))
        if abs(n[k]) < FACING_COS * float(np.linalg.norm(n)):
            return "slope"
        return self.facings[k][int(n[k] > 0)]

    def point_jacobian(self, point, centroid) -> np.ndarray:
        """How a point of an obstacle moves with the obstacle's pose error: the
        planar kinds' pose ``(dx, dy, dtheta)`` turns it about the centroid."""
        v = np.asarray(point, float) - np.asarray(centroid, float)
        return np.array([[1.0, 0.0, -v[1]], [0.0, 1.0, v[0]]])

    def world_problems(self, world) -> list:
        """``(field path, message)`` for obstacles the kind cannot take."""
        return []

    def decomposed(self, world) -> dict:
        """Obstacle name -> the convex pieces its C-obstacle was cut into, for
        the obstacles the kind had to split (none here)."""
        return {}

    def start_problems(self, world, tol) -> list:
        """``(field path, message)`` where the start pose overlaps an obstacle."""
        return []

    def free_inside(self, world, tol):
        """``inside(points) -> bool array`` for poses inside the C-obstacles of an
        exact (x, y) slice, or ``None`` when the kind has none (pi(0) is then
        put on the unbounded free component)."""
        return None


class PlanarKind(WorldKind):
    """A kind whose body moves in the plane among polygons: what the planar
    engine (pymunk) and labeller, the exact slices and back-projection need of
    it, beyond :class:`WorldKind`.

    Examples
    --------
    >>> import featuregraph as fg
    >>> isinstance(fg.load_world("point-hole").kind, PlanarKind)
    True
    >>> isinstance(fg.load_world("guarded-corner").kind, PlanarKind)
    False
    """

    dimension = 2
    engine = "planar"
    facings = (("left-facing side", "right-facing side"), ("underside", "top"))

    @abstractmethod
    def outline(self, world) -> BodyOutline:
        """The body for the planar engine (:class:`BodyOutline`)."""

    @abstractmethod
    def slice_problem(self, world, features, theta, body, tol):
        """``(candidates, inside)`` of the exact C-obstacle boundary of a planar
        world at orientation ``theta`` (:func:`~featuregraph.geometry.planar.
        slice_arrangement`): the candidate curves and the inside test at ``tol``."""

    @abstractmethod
    def c_obstacles(self, world):
        """The union of the C-obstacles of a planar translating body (shapely)."""


class SpatialKind(WorldKind):
    """A kind whose body moves in space (x, y, z) among polyhedra, without
    turning: the 3-D command cone and obstacle pose errors as translations.

    Examples
    --------
    >>> import featuregraph as fg
    >>> kinds = [fg.load_world(n).kind for n in ("guarded-corner", "box-corner")]
    >>> [isinstance(k, SpatialKind) for k in kinds], kinds[1].position_columns
    ([True, True], ('x', 'y', 'z'))
    """

    dimension = 3
    facings = (("-x face", "+x face"), ("-y face", "+y face"), ("underside", "top"))
    position_columns = ("x", "y", "z")
    force_columns = ("fx", "fy", "fz")
    obstacle_form = "polyhedron"
    cspace_picture = "spatial"

    def command_in_cone(self, force, half_angle_deg, rng):
        """Uniform over the cone's spherical cap (two draws of ``rng``)."""
        return cone_direction_3d(force, half_angle_deg, rng.random(), rng.random())

    def point_jacobian(self, point, centroid):
        """A 3-D obstacle's pose error is a translation (x, y, z)."""
        return np.eye(3)
