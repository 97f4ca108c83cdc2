"""A polygon translating in the plane (pose x, y; the body keeps its angle).

C-space: the type B segments ``e - p`` (a moving vertex on an obstacle edge,
eq. 8.33) and type A segments ``q - k`` (an obstacle vertex on a moving edge,
eq. 8.35) at theta = 0, arranged exactly (:mod:`..planar`).
"""

from __future__ import annotations

import numpy as np

from ..constraints import planar_constraint
from ..planar import place_polygon, planar_cspace, polygon_inside
from .base import WorldKind
from .planar_point import planar_start_problems

__all__ = ["PlanarPolygon", "polygon_start_problems"]


def polygon_start_problems(world, tol, theta):
    """Start problems of a polygon body placed at the start pose and ``theta``:
    the body shrunk by ``tol`` must not meet an obstacle."""
    from shapely.geometry import Polygon
    x, y = world.start_pose[:2]
    shrunk = Polygon(place_polygon(world.moving.vertices, x, y, theta)).buffer(-tol)

    def overlaps(i):
        return shrunk.intersects(world.obstacles[i].polygon)
    return [(path, msg.replace("the start pose is in collision with",
                               "the body at the start pose overlaps"))
            for path, msg in planar_start_problems(world, tol, overlaps)]


class PlanarPolygon(WorldKind):
    """``{"shape": "polygon", "vertices": [...]}`` in 2-D, without rotation."""

    name = "planar-polygon"
    dimension = 2
    position_columns = ("x", "y")
    force_columns = ("fx", "fy")
    backprojects = True
    shapes = ("polygon",)
    engine = "planar"

    @classmethod
    def matches(cls, doc):
        mv = doc["moving"]
        return doc["dimension"] == 2 and mv["shape"] == "polygon" and \
            not mv.get("rotation", False)

    @classmethod
    def moving_problems(cls, doc):
        return [(["moving", "radius"], "a polygon has no radius")] \
            if "radius" in doc["moving"] else []

    def rim(self, world):
        return float(np.max(np.linalg.norm(np.asarray(world.moving.vertices), axis=1)))

    def body_points(self, world):
        return world.moving.vertices

    def component_type(self, world, contact):
        return contact.type                      # "B" or "A"

    def cspace(self, world, progress=None, **options):
        return planar_cspace(world, progress=progress)

    def constraint(self, world, contact):
        return planar_constraint(world, contact, rotating=False)

    def start_problems(self, world, tol):
        return polygon_start_problems(world, tol, 0.0)

    def free_inside(self, world, tol):
        return polygon_inside(world, 0.0, tol)
