"""A convex polyhedron translating in space (pose x, y, z) among convex polyhedra.

The body ``M`` holds its orientation (the controller takes the contact
torques), so its C-space is three-dimensional and exact: the body at ``x``
meets obstacle ``O`` where ``x`` lies in the C-obstacle ``O (+) (-M)``
(:func:`..polytope.c_obstacle`), and the free space is the complement of their
union.  That is the C-space of a *point* among the C-obstacles, cut exactly
into faces, creases and corners by :func:`..polyunion.union_cspace`: each
stratum holds the feature-pair contacts (``vertex-face``, ``face-vertex``,
``edge-edge``) of every C-obstacle facet through it, so a C-edge holds its two
faces' contacts, a C-corner all of its faces', and a face shared by flush
obstacles both obstacles' contacts.  Every contact is a plane in
the translation C-space (:func:`..polytope.contact_plane`): constraints
``n . x - c`` (:meth:`SpatialPolyhedron.nominal_component`, a ``plane``).
The simulation and the labeller work on the :meth:`SpatialPolyhedron.point_world`
(:mod:`..spatial`'s point among the C-obstacle meshes), renamed by
:meth:`SpatialPolyhedron.feature_map`.

A non-convex obstacle's C-obstacle is the union of one convex piece per
triangle of its mesh (:func:`..polytope.piece_c_obstacles`), exactly;
:meth:`SpatialPolyhedron.decomposed` says which were split, and ``cspace``
reports it.  Rotation in 3-D is not covered.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ..tolerances import SLACK
from .base import SpatialKind
from .spatial_point import SpatialPointSphere

__all__ = ["SpatialPolyhedron"]


class SpatialPolyhedron(SpatialKind):
    """``{"shape": "box", "size": [sx, sy, sz]}`` or ``{"shape": "polyhedron",
    "vertices": [...], "faces": [...]}`` (convex), translating in 3-D.

    Examples
    --------
    >>> import featuregraph as fg
    >>> world = fg.load_world("box-corner")
    >>> kind = world.kind
    >>> kind.name, kind.position_columns, kind.engine
    ('spatial-polyhedron', ('x', 'y', 'z'), 'polyhedral')
    >>> [len(co.facets) for co in kind.c_obstacles(world)]          # boxes, as boxes
    [6, 6, 6]
    """

    name = "spatial-polyhedron"
    shapes = ("box", "polyhedron")
    engine = "polyhedral"
    body_solid = True

    @classmethod
    def matches(cls, doc):
        return doc["dimension"] == 3 and doc["moving"]["shape"] in cls.shapes

    @classmethod
    def moving_problems(cls, doc):
        mv = doc["moving"]
        foreign = {"radius", "rotation"} | ({"vertices", "faces", "mesh"} if mv["shape"] == "box"
                                            else {"size"})
        out = [(["moving", k], f"a {mv['shape']} body has no {k!r}")
               for k in sorted(foreign) if k in mv]
        if mv["shape"] == "polyhedron":
            given = [k for k in ("vertices", "faces") if k in mv]
            if "mesh" in mv:
                out += [(["moving", k], f"a body read from a mesh file has no {k!r}")
                        for k in given]
            elif len(given) < 2:
                out.append((["moving"], "a polyhedron body needs 'vertices' and 'faces', "
                            "or a 'mesh' file"))
        return out

    def rim(self, world):
        return float(np.max(np.linalg.norm(np.asarray(world.moving.vertices), axis=1)))

    def body_points(self, world):
        return world.moving.vertices

    # ----------------------------------------------------------- C-obstacles
    def body_facets(self, world) -> list:
        """The moving body's flat faces (:func:`..polytope.mesh_facets`)."""
        from ..polytope import mesh_facets
        return mesh_facets(world.moving.vertices, world.moving.faces, world.tol.length)

    def c_obstacles(self, world) -> list:
        """The :class:`..polytope.CObstacle` pieces, obstacle by obstacle: one
        for a convex obstacle, one per triangle for a non-convex one
        (:func:`..polytope.piece_c_obstacles`); made once per world."""
        return _derived(world, "c_obstacles", self._c_obstacles)

    def _c_obstacles(self, world) -> list:
        from ..polytope import c_obstacle, convexity_problem, piece_c_obstacles
        M, Mf = world.moving.vertices, world.moving.faces
        tol = SLACK * world.tol.length
        out = []
        for i, ob in enumerate(world.obstacles):
            if convexity_problem(ob.vertices, ob.faces, tol) is None:
                out.append(c_obstacle(i, ob.vertices, ob.faces, M, Mf, tol))
            else:
                out += piece_c_obstacles(i, ob.vertices, ob.faces, M, Mf, tol)
        return out

    def decomposed(self, world) -> dict:
        """Obstacle name -> convex pieces of its C-obstacle, for the non-convex ones.

        Examples
        --------
        >>> import featuregraph as fg
        >>> fg.load_world("box-corner").kind.decomposed(fg.load_world("box-corner"))
        {}
        """
        counts = {}
        for co in self.c_obstacles(world):
            counts[co.obstacle] = counts.get(co.obstacle, 0) + 1
        return {world.obstacles[i].name: k for i, k in counts.items() if k > 1}

    def point_world(self, world):
        """The same world with a point among the C-obstacles (its tolerances
        those of ``world``): what the C-space and the simulation solve (made
        once per world)."""
        return _derived(world, "point_world", self._point_world)

    def point_features(self, world, progress=None):
        """The :func:`..spatial.spatial_features` of the :meth:`point_world`
        (made once per world; ``progress(done, total)`` per C-obstacle piece
        while it is made)."""
        from ..spatial import spatial_features
        return _derived(world, "point_features",
                        lambda w: spatial_features(self.point_world(w), progress))

    def _point_world(self, world):
        from ..bodies import MovingBody, Obstacle3D
        cos = self.c_obstacles(world)
        obstacles = [Obstacle3D(world.obstacles[co.obstacle].name + (
            f"#{k}" if len(cos) > len(world.obstacles) else ""), "faces", co.vertices,
            co.triangles) for k, co in enumerate(cos)]
        doc = dict(world.document, moving={"shape": "point"},
                   obstacles=[{"name": ob.name, "vertices": ob.vertices.tolist(),
                               "faces": ob.faces.tolist()} for ob in obstacles])
        pw = dataclasses.replace(world, moving=MovingBody("point"), obstacles=obstacles,
                                 document=doc, kind=SpatialPointSphere())
        pw.__dict__["scale"] = world.scale             # the cached scale: same tolerances
        return pw

    def feature_map(self, world, features=None) -> dict:
        """The point world's contact keys -> the feature-pair contacts they
        stand for: a C-obstacle face its own, an edge its two faces', a
        corner all of its faces' (made once per world, for its own
        :meth:`point_features`)."""
        if features is None or features is self.point_features(world):
            return _derived(world, "feature_map",
                            lambda w: self._feature_map(w, self.point_features(w)))
        return self._feature_map(world, features)

    def _feature_map(self, world, feats) -> dict:
        cos = self.c_obstacles(world)
        normals = [np.array([fc[0].normal for fc in co.facets], float) for co in cos]
        of_facet = []
        for f in feats.facets:             # the C-obstacle facet it lies on (the first of ties)
            own = int(np.argmax(normals[f.obstacle] @ np.asarray(f.normal, float)))
            of_facet.append(cos[f.obstacle].facets[own][1])
        out = {f.contact.key: of_facet[i] for i, f in enumerate(feats.facets)}
        for e in feats.edges:
            out[e.contact.key] = _union(of_facet[k] for k in e.facets)
        for c in feats.corners:
            out[c.contact.key] = _union(of_facet[k] for k in c.facets)
        return out

    # ----------------------------------------------------------- geometry
    def cspace(self, world, progress=None, **options):
        """The exact strata of the C-obstacles' union (:func:`..polyunion.union_cspace`),
        with the strata of smooth surfaces one manifold each
        (:func:`..surface_cspace.surface_cspace`); ``options`` (the point
        solver's grid) do not apply."""
        from ..surface_cspace import surface_cspace
        return surface_cspace(world, *self.flat_cspace(world, progress))

    def flat_cspace(self, world, progress=None):
        """``(manifolds, adjacency)``: the exact polyhedral strata, one per
        facet pair, before the smooth ones are merged."""
        from ..polyunion import union_cspace
        return union_cspace(world, self.c_obstacles(world), progress=progress,
                            filled=self._filled(world))

    def _filled(self, world):
        """``filled(poses)``: the body wholly inside a non-convex obstacle (its
        centroid inside it and, the caller ensures, in none of its pieces);
        None when every obstacle is convex."""
        from ..mesh3d import winding_numbers
        from ..polytope import convexity_problem
        tol = SLACK * world.tol.length
        solids = [ob for ob in world.obstacles
                  if convexity_problem(ob.vertices, ob.faces, tol) is not None]
        if not solids:
            return None
        centre = np.asarray(world.moving.vertices, float).mean(axis=0)

        def filled(X):
            P = np.asarray(X, float) + centre
            return np.any([winding_numbers(P, ob.vertices, ob.faces) > 0.5 for ob in solids],
                          axis=0)

        return filled

    def nominal_component(self, world, contact):
        """A surface contact's C-space surface (``plane``, ``cylinder``,
        ``cone``, ``sphere``: :mod:`..surface_pairs`); a feature-pair
        contact's plane ``n . x = c`` in the C-space (:meth:`contact_plane`)."""
        surface = contact.surface
        if surface is not None and surface["c_surface"]["type"] != "plane":
            return dict(surface["c_surface"])
        n, c = self.contact_plane(world, contact)
        return {"type": "plane", "normal": [float(v) for v in n], "offset": float(c)}

    def contact_plane(self, world, contact):
        """``(n, c)``: the contact's plane ``n . x = c`` in the C-space."""
        from ..polytope import contact_plane
        surface = contact.surface
        if surface is not None:
            c = surface["c_surface"]
            return np.asarray(c["normal"], float), float(c["offset"])
        return contact_plane(contact, world.obstacles[contact.obstacle].vertices,
                             world.moving.vertices, self.body_facets(world))

    # ----------------------------------------------------------- checks
    def start_problems(self, world, tol):
        from ..mesh3d import winding_numbers
        x = np.asarray(world.start_pose, float)[:3]
        depth = {}
        for co in self.c_obstacles(world):
            d = min(float(fc.offset - fc.normal @ x) for fc, _ in co.facets)
            depth[co.obstacle] = max(depth.get(co.obstacle, -np.inf), d)
        out = []
        for i, ob in enumerate(world.obstacles):
            inside = winding_numbers(world.moving.vertices + x, ob.vertices, ob.faces) > 0.99
            if depth[i] > tol or np.any(inside):     # inside a piece, or wholly inside
                out.append((["start", "pose"], f"the body at the start pose overlaps "
                            f"obstacle {i} ({ob.name!r})" + (f" by {depth[i]:.6g}"
                                                              if depth[i] > tol else "")))
        return out


def _derived(world, name, make):
    """``world.derived[name]``, made by ``make(world)`` the first time."""
    cache = world.derived
    if name not in cache:
        cache[name] = make(world)
    return cache[name]


def _union(groups) -> tuple:
    """The sorted union of contact tuples (by key: a key names one contact)."""
    by_key = {c.key: c for g in groups for c in g}
    return tuple(by_key[k] for k in sorted(by_key))
