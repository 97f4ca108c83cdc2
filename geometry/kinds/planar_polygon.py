"""A polygon translating in the plane (pose x, y; the body keeps its angle).

C-space: the type B segments ``e - p`` (a moving vertex on an obstacle edge,
eq. 8.33) and type A segments ``q - k`` (an obstacle vertex on a moving edge,
eq. 8.35) at theta = 0, arranged exactly (:mod:`..planar`).
"""

from __future__ import annotations

import numpy as np

from .base import BodyOutline, PlanarKind, solid_field_problems
from .planar_point import planar_start_problems

__all__ = ["PlanarPolygon", "polygon_start_problems"]


def polygon_start_problems(world, tol, theta):
    """Start problems of a polygon body placed at the start pose and ``theta``:
    the body shrunk by ``tol`` must not meet an obstacle.

    Examples
    --------
    >>> import featuregraph as fg
    >>> peg = fg.load_world("peg-in-hole")
    >>> polygon_start_problems(peg, peg.tol.length, float(peg.start_pose[2]))
    []
    """
    from ..planar import place_polygon
    from shapely.geometry import Polygon
    x, y = world.start_pose[:2]
    shrunk = Polygon(place_polygon(world.moving.vertices, x, y, theta)).buffer(-tol)

    def overlaps(i):
        return shrunk.intersects(world.obstacles[i].polygon)
    return [(path, msg.replace("the start pose is in collision with",
                               "the body at the start pose overlaps"))
            for path, msg in planar_start_problems(world, tol, overlaps)]


class PlanarPolygon(PlanarKind):
    """``{"shape": "polygon", "vertices": [...]}`` in 2-D, without rotation.

    Examples
    --------
    >>> from featuregraph.geometry.kinds import kind_of
    >>> kind = kind_of({"dimension": 2, "moving": {"shape": "polygon",
    ...                                            "vertices": [[0, 0], [1, 0], [0, 1]]}})
    >>> kind.name, kind.dof, kind.rotates
    ('planar-polygon', 2, False)
    """

    name = "planar-polygon"
    position_columns = ("x", "y")
    force_columns = ("fx", "fy")
    backprojects = True
    shapes = ("polygon",)
    body_ring = True

    @classmethod
    def matches(cls, doc):
        mv = doc["moving"]
        return doc["dimension"] == 2 and mv["shape"] == "polygon" and \
            not mv.get("rotation", False)

    @classmethod
    def moving_problems(cls, doc):
        return ([(["moving", "radius"], "a polygon has no radius")]
                if "radius" in doc["moving"] else []) + solid_field_problems(doc)

    def rim(self, world):
        return float(np.max(np.linalg.norm(np.asarray(world.moving.vertices), axis=1)))

    def body_points(self, world):
        return world.moving.vertices

    def nominal_component(self, world, contact):
        """Type B (a body vertex on an obstacle edge) or A (an obstacle vertex
        on a body edge), with ``a = (n^T X p, n^T p)`` of eq. 8.37-8.38."""
        from ..constraints import X_MATRIX
        if contact.type == "B":
            n = np.asarray(contact.normal, float)
            p = np.asarray(world.moving.vertices, float)[contact.moving]
            return {"type": "B", "n": n.tolist(), "d": float(contact.offset),
                    "a": [float(n @ X_MATRIX @ p), float(n @ p)], "moving_vertex": p.tolist()}
        extra = dict(contact.extra)
        n = np.asarray(extra["moving_normal"], float)
        q = np.asarray(contact.point, float)
        return {"type": "A", "n": n.tolist(), "d": float(extra["moving_offset"]),
                "a": [float(n @ X_MATRIX @ q), float(n @ q)], "obstacle_vertex": q.tolist()}

    def cspace(self, world, progress=None, **options):
        from ..planar import planar_cspace
        return planar_cspace(world, progress=progress)

    def start_problems(self, world, tol):
        return polygon_start_problems(world, tol, 0.0)

    def free_inside(self, world, tol):
        from ..planar import polygon_inside
        return polygon_inside(world, 0.0, tol)

    def outline(self, world):
        V = np.asarray(world.moving.vertices)
        size = 0.1 * float(np.min(np.linalg.norm(V - np.mean(world.moving.vertices, 0),
                                                 axis=1)))
        return BodyOutline(vertices=V, radius=0.0, sim_radius=0.0, size=size,
                           reach=float(np.max(np.linalg.norm(V, axis=1))))

    def slice_problem(self, world, features, theta, body, tol):
        from ..planar import body_features, polygon_candidates, polygon_inside
        body = body_features(world.moving.vertices) if body is None else body
        return polygon_candidates(features, body, theta), polygon_inside(world, theta, tol)

    def c_obstacles(self, world):
        """The Minkowski sums obstacle (+) (-body), as the union of the convex
        hulls of their triangles' pairwise sums."""
        import shapely
        body = shapely.Polygon(-np.asarray(world.moving.vertices, float))
        btri = [np.asarray(t.exterior.coords)[:-1] for t in
                shapely.get_parts(shapely.constrained_delaunay_triangles(body))]
        pieces = []
        for ob in world.obstacles:
            for t in shapely.get_parts(shapely.constrained_delaunay_triangles(ob.polygon)):
                a = np.asarray(t.exterior.coords)[:-1]
                for b in btri:
                    pts = (a[:, None, :] + b[None, :, :]).reshape(-1, 2)
                    pieces.append(shapely.MultiPoint(pts).convex_hull)
        return shapely.union_all(pieces)
