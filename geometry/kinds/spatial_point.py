"""A point or a sphere moving in space (pose x, y, z) among polyhedra.

C-space: face patches offset by the radius, cylinders about edges, spheres
about corners, their two-contact curves and three-contact points
(:mod:`..spatial`); constraints ``n.x - d - r``, ``|x - p(x)| - r``
(:meth:`SpatialPointSphere.nominal_component`: a ``plane``, a ``cylinder``,
a ``sphere`` or a ``point``).
"""

from __future__ import annotations

import numpy as np

from .base import SpatialKind, round_body_problems

__all__ = ["SpatialPointSphere"]


class SpatialPointSphere(SpatialKind):
    """``{"shape": "point"}`` or ``{"shape": "sphere", "radius": r}`` in 3-D.

    Examples
    --------
    >>> import featuregraph as fg
    >>> kind = fg.load_world("guarded-corner").kind
    >>> kind.name, kind.position_columns, kind.engine
    ('spatial-point', ('x', 'y', 'z'), 'spatial')
    """

    name = "spatial-point"
    shapes = ("point", "sphere")
    engine = "spatial"

    @classmethod
    def matches(cls, doc):
        return doc["dimension"] == 3 and doc["moving"]["shape"] in ("point", "sphere")

    @classmethod
    def moving_problems(cls, doc):
        return round_body_problems(doc)

    def nominal_component(self, world, contact):
        """A face's plane offset by the radius, an edge's cylinder about its
        line, a corner's sphere (a point robot's: radius 0)."""
        r = float(world.moving.radius)
        if contact.type == "face":
            return {"type": "plane", "normal": [float(v) for v in contact.normal],
                    "offset": float(contact.offset) + r}
        if contact.type == "edge":
            pa, pb = np.asarray(dict(contact.extra)["points"], float).reshape(2, 3)
            return {"type": "cylinder", "axis_point": pa.tolist(),
                    "axis_direction": ((pb - pa) / np.linalg.norm(pb - pa)).tolist(),
                    "radius": r}
        return {"type": "sphere" if r > 0 else "point",
                "center": [float(v) for v in contact.point], "radius": r}

    def cspace(self, world, progress=None, **options):
        from ..spatial import spatial_cspace
        return spatial_cspace(world, progress=progress, **options)

    def start_problems(self, world, tol):
        import trimesh
        r = world.moving.radius
        out = []
        for i, ob in enumerate(world.obstacles):
            sd = float(trimesh.proximity.signed_distance(ob.trimesh(),
                                                         world.start_pose[None, :3])[0])
            if sd > tol or -sd < r - tol:          # trimesh: positive inside
                out.append((["start", "pose"], f"the start pose is in collision with "
                            f"obstacle {i} ({ob.name!r})"))
        return out
