"""A point or a disk moving in the plane (pose x, y).

C-space: each obstacle edge offset by the radius along its free normal and an
arc around each convex corner (a point for a point robot), arranged exactly
(:mod:`..planar`, :mod:`..arrangement`); constraints ``n.x - d - r`` and
``|x - p| - r`` (:meth:`nominal_component`: a ``line``, a ``circle`` or a
``point``).
"""

from __future__ import annotations

from ..tolerances import RELATIVE_POINT_RADIUS
from .base import BodyOutline, PlanarKind, round_body_problems

__all__ = ["PlanarPointDisk"]


def planar_start_problems(world, tol, inside):
    """Start-pose problems for a planar body, given the overlap test."""
    out = []
    for i, ob in enumerate(world.obstacles):
        if inside(i):
            out.append((["start", "pose"], f"the start pose is in collision with obstacle "
                        f"{i} ({ob.name!r})"))
    return out


class PlanarPointDisk(PlanarKind):
    """``{"shape": "point"}`` or ``{"shape": "disk", "radius": r}`` in 2-D.

    Examples
    --------
    >>> import featuregraph as fg
    >>> world = fg.load_world("point-hole")
    >>> world.kind.component_type(world, fg.compute_cspace(world).by_id()["V0.0.0"].contacts[0])
    'point'
    """

    name = "planar-point"
    position_columns = ("x", "y")
    force_columns = ("fx", "fy")
    backprojects = True
    shapes = ("point", "disk")

    @classmethod
    def matches(cls, doc):
        return doc["dimension"] == 2 and doc["moving"]["shape"] in ("point", "disk")

    @classmethod
    def moving_problems(cls, doc):
        return round_body_problems(doc)

    def nominal_component(self, world, contact):
        r = float(world.moving.radius)
        if contact.type == "edge":
            return {"type": "line", "normal": [float(v) for v in contact.normal],
                    "offset": float(contact.offset) + r}
        return {"type": "circle" if r > 0 else "point",
                "center": [float(v) for v in contact.point], "radius": r}

    def cspace(self, world, progress=None, **options):
        from ..planar import planar_cspace
        return planar_cspace(world, progress=progress)

    def start_problems(self, world, tol):
        from ..planar import signed_distance_2d
        x, y = world.start_pose[:2]
        r = world.moving.radius
        return planar_start_problems(
            world, tol, lambda i: signed_distance_2d(world.obstacles[i].polygon, x, y) < r - tol)

    def free_inside(self, world, tol):
        from ..planar import point_disk_inside
        return point_disk_inside(world, tol)

    def outline(self, world):
        r = float(world.moving.radius)
        rho = RELATIVE_POINT_RADIUS * world.scale if world.moving.shape == "point" else 0.0
        return BodyOutline(vertices=None, radius=r, sim_radius=rho,
                           size=r if r > 0 else rho, reach=0.0)

    def slice_problem(self, world, features, theta, body, tol):
        from ..planar import point_disk_candidates, point_disk_inside
        return (point_disk_candidates(features, world.moving.radius),
                point_disk_inside(world, tol))

    def c_obstacles(self, world):
        import shapely
        polys = [ob.polygon for ob in world.obstacles]
        if world.moving.radius > 0:
            polys = [p.buffer(world.moving.radius, quad_segs=32) for p in polys]
        return shapely.union_all(polys)
