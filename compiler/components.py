"""Building the components of a contact constraint model: one class per ``type``.

The compiler's side of :mod:`featuregraph.runtime.components`: for every
contact of a manifold the world's kind names the component type
(:meth:`~featuregraph.geometry.kinds.base.WorldKind.nominal_component`) and its
builder here writes the component dict of the graph file - the nominal
geometry, the names of the estimated parameters and their prior covariance,
the obstacle's pose error (``obstacle_sigma``) propagated through each
parameter's Jacobian with respect to that pose (the nominal-frame prior of
eq. 8.69-8.70; a planar obstacle turns about its area centroid).  A new
constraint type is one spec (:mod:`featuregraph.geometry.component_specs`: its
fields, parameters and nominal constraint), one builder here and one
estimator there.
"""

from __future__ import annotations

import math

import numpy as np

from featuregraph.geometry.component_specs import SPECS

__all__ = ["ComponentBuilder", "BUILDERS", "build_component", "canonical",
           "obstacle_centroid", "obstacle_sigma_used"]

_X = np.array([[0.0, -1.0], [1.0, 0.0]])


def canonical(v, digits=12):
    """Round for canonical comparison and output (drops -0.0).

    Examples
    --------
    >>> canonical(-0.0), canonical(0.1 + 0.2), canonical([1 / 3, -0.0])
    (0.0, 0.3, [0.333333333333, 0.0])
    """
    if isinstance(v, (list, tuple, np.ndarray)):
        return [canonical(x, digits) for x in v]
    v = float(v)
    if v == 0 or not math.isfinite(v):
        return 0.0
    out = float(f"{v:.{digits}g}")
    return 0.0 if out == 0 else out


def obstacle_centroid(world, index) -> np.ndarray:
    """Centre the obstacle's pose error rotates about: its area (volume) centroid.

    Examples
    --------
    >>> import featuregraph as fg
    >>> obstacle_centroid(fg.load_world("point-hole"), 0).round(6).tolist()
    [-0.0, -0.015345]
    """
    return world.obstacles[index].centroid()


def _pose_cov(world):
    """Covariance of an obstacle's pose error.  Without ``obstacle_sigma`` the
    obstacles are exact: a zero covariance, so the constraint parameters stay
    at the nominal geometry and only the sensor's noise is scored."""
    return np.diag(np.asarray(obstacle_sigma_used(world), float) ** 2)


def obstacle_sigma_used(world) -> list:
    """The obstacle pose sigma the models are built with: the world's
    ``obstacle_sigma``, or zeros (exact obstacles) when the world has none.

    Examples
    --------
    >>> import featuregraph as fg
    >>> obstacle_sigma_used(fg.load_world("point-hole"))
    [0.0002, 0.0002, 0.002]
    """
    s = world.obstacle_sigma
    return [0.0] * 3 if s is None else [float(v) for v in s]


def _cov(J, S):
    return canonical((J @ S @ J.T).tolist())


def _linear_pieces(center, radius, a0, a1, k):
    """K tangent lines approximating an arc (the thesis's maze simplification)."""
    out = []
    for i in range(k):
        ang = a0 + (i + 0.5) * (a1 - a0) / k
        n = np.array([math.cos(ang), math.sin(ang)])
        ends = [a0 + i * (a1 - a0) / k, a0 + (i + 1) * (a1 - a0) / k]
        out.append({"normal": canonical(n),
                    "offset": canonical(n @ np.asarray(center) + radius),
                    "angles": canonical(ends)})
    return out


class ComponentBuilder:
    """Writes one component type's dict from a contact and its nominal
    geometry (the kind's :meth:`~featuregraph.geometry.kinds.base.WorldKind.
    nominal_component`): the geometry rounded, the estimated parameters and
    their prior (subclasses per type).

    Examples
    --------
    >>> import featuregraph as fg
    >>> world = fg.load_world("point-hole")
    >>> cs = fg.compute_cspace(world)
    >>> from featuregraph.compiler.models import ConstraintBuilder
    >>> comp = ConstraintBuilder(world).build(cs.by_id()["E0.0.2"])["components"][0]
    >>> comp["type"], comp["normal"], comp["offset"]
    ('line', [0.0, 1.0], 0.0)
    """

    type = ""

    def build(self, world, contact, nominal, manifold, curved_pieces=0) -> dict:
        raise NotImplementedError

    def parameters(self) -> list:
        """The estimated parameters' names, from the type's spec (empty: a
        corner's coordinates, as many as it has)."""
        return list(SPECS[self.type].parameters)


class LineBuilder(ComponentBuilder):
    """A point or disk on an obstacle edge: ``(phi, d)`` of ``n.x = d + r``."""

    type = "line"

    def build(self, world, c, nominal, manifold, curved_pieces=0):
        n = np.asarray(nominal["normal"], float)
        cen = obstacle_centroid(world, c.obstacle)
        # (phi, d) of n = (cos phi, sin phi), n.x = d; obstacle pose (dx, dy, dtheta)
        J = np.array([[0.0, 0.0, 1.0], [n[0], n[1], float((_X @ n) @ cen)]])
        return {"type": "line", "normal": canonical(n), "offset": canonical(nominal["offset"]),
                "parameters": self.parameters(), "prior_cov": _cov(J, _pose_cov(world))}


class _CornerBuilder(ComponentBuilder):
    """A body on an obstacle corner: its centre (the corner) and radius."""

    def build(self, world, c, nominal, manifold, curved_pieces=0):
        v = np.asarray(nominal["center"], float)
        J = world.kind.point_jacobian(v, obstacle_centroid(world, c.obstacle))
        return {"type": self.type, "center": canonical(v),
                "radius": canonical(nominal["radius"]),
                "parameters": self.parameters() or ["cx", "cy", "cz"][:len(v)],
                "prior_cov": _cov(J, _pose_cov(world))}


class CircleBuilder(_CornerBuilder):
    """A disk on a corner (an arc), optionally with K tangent-line pieces (§9.2)."""

    type = "circle"

    def build(self, world, c, nominal, manifold, curved_pieces=0):
        out = super().build(world, c, nominal, manifold)
        geo = manifold.geometry
        if curved_pieces > 0 and geo.get("type") == "arc":
            out["linear_pieces"] = _linear_pieces(geo["center"], geo["radius"],
                                                  geo["start_angle"], geo["end_angle"],
                                                  curved_pieces)
        return out


class PointBuilder(_CornerBuilder):
    """A point robot on a corner (plane or space)."""

    type = "point"


class _SurfaceBuilder(ComponentBuilder):
    """A curved contact in space: its C-space surface, the estimated point (a
    centre, an axis point, an apex) moving with the obstacle's pose error (a
    translation)."""

    def build(self, world, c, nominal, manifold, curved_pieces=0):
        out = {k: (canonical(v) if not isinstance(v, str) else v) for k, v in nominal.items()}
        if out.get("side") == "outside":
            del out["side"]                                   # the default
        out.update(parameters=self.parameters(), prior_cov=_cov(np.eye(3), _pose_cov(world)))
        return out


class SphereBuilder(_SurfaceBuilder):
    """A sphere on a corner in space; a ball on a ball or in a socket."""

    type = "sphere"


class PlaneBuilder(ComponentBuilder):
    """A point or sphere on a face (``n.x = d + r``), or a polyhedron's contact
    plane: ``d`` estimated."""

    type = "plane"

    def build(self, world, c, nominal, manifold, curved_pieces=0):
        n = np.asarray(nominal["normal"], float)
        return {"type": "plane", "normal": canonical(n), "offset": canonical(nominal["offset"]),
                "parameters": self.parameters(), "prior_cov": _cov(n[None, :], _pose_cov(world))}


class CylinderBuilder(_SurfaceBuilder):
    """A point or sphere on an edge in space (a point robot's: radius 0, its
    line); a round peg beside an edge or a post, or in a bore."""

    type = "cylinder"


class ConeBuilder(_SurfaceBuilder):
    """A round rim in a conical chamfer or seat."""

    type = "cone"


class TypeBBuilder(ComponentBuilder):
    """A moving vertex on an obstacle edge: ``(phi, d, a1, a2)`` of eq. 8.37-8.39."""

    type = "B"

    def build(self, world, c, nominal, manifold, curved_pieces=0):
        n = np.asarray(nominal["n"], float)
        a = np.asarray(nominal["a"], float)                    # eq. 8.37-8.38
        cen = obstacle_centroid(world, c.obstacle)
        # (phi, d, a1, a2) against the obstacle pose: da1 = a2 dphi, da2 = -a1 dphi
        J = np.array([[0.0, 0.0, 1.0], [n[0], n[1], float((_X @ n) @ cen)],
                      [0.0, 0.0, a[1]], [0.0, 0.0, -a[0]]])
        return {"type": "B", "n": canonical(n), "d": canonical(nominal["d"]),
                "a": canonical(a), "moving_vertex": canonical(nominal["moving_vertex"]),
                "parameters": self.parameters(), "prior_cov": _cov(J, _pose_cov(world)),
                "theta_intervals": canonical(manifold.theta_intervals or [])}


class TypeABuilder(ComponentBuilder):
    """An obstacle vertex on a moving edge: the vertex ``q`` (eq. 8.35)."""

    type = "A"

    def build(self, world, c, nominal, manifold, curved_pieces=0):
        q = np.asarray(nominal["obstacle_vertex"], float)
        cen = obstacle_centroid(world, c.obstacle)
        J = np.array([[1.0, 0.0, -(q - cen)[1]], [0.0, 1.0, (q - cen)[0]]])
        return {"type": "A", "n": canonical(nominal["n"]), "d": canonical(nominal["d"]),
                "a": canonical(nominal["a"]), "obstacle_vertex": canonical(q),
                "parameters": self.parameters(), "prior_cov": _cov(J, _pose_cov(world)),
                "theta_intervals": canonical(manifold.theta_intervals or [])}


#: Component type -> its builder.
BUILDERS = {b.type: b for b in (LineBuilder(), CircleBuilder(), PointBuilder(),
                                SphereBuilder(), PlaneBuilder(), CylinderBuilder(),
                                ConeBuilder(), TypeBBuilder(), TypeABuilder())}


def build_component(world, contact, manifold, curved_pieces=0) -> dict:
    """The component dict of one contact of ``manifold`` (its type from the kind).

    Examples
    --------
    >>> import featuregraph as fg
    >>> w = fg.load_world("point-hole")
    >>> m = next(m for m in fg.compute_cspace(w).manifolds if len(m.contacts) == 1)
    >>> build_component(w, m.contacts[0], m)["type"]
    'line'
    """
    nominal = world.kind.nominal_component(world, contact)
    return BUILDERS[nominal["type"]].build(world, contact, nominal, manifold, curved_pieces)
