"""The polyhedral C-space's strata grouped by the smooth surfaces they touch.

A translating polyhedron's C-space (:mod:`.polyunion`) has a manifold for
every facet pair that can touch: a 64-segment peg in a 64-segment bore has a
face for each strip of the peg against each strip of the bore, and a crease
between each two.  Those are one contact state: *the peg's side against the
bore's wall*.  With each mesh's smooth surfaces recognised
(:func:`.surfaces.smooth_surfaces`), every polyhedral contact stands for a
*surface feature pair*: the obstacle surfaces its obstacle feature lies on
(one for a face or an edge inside a smooth surface; two for an edge where two
surfaces meet, such as a bore's rim; more for a corner) against the body
surfaces its body feature lies on.  A manifold's *features* are, for each of
its C-space planes, what the contacts on that plane share
(:func:`plane_features`), and adjacent manifolds with the same features are
one stratum (:func:`surface_strata`), as are manifolds with the same curved
features that come within the label length of each other (where two
tessellated rims meet, the ring of creases of their contact can come out as
strands that overlap by a facet's width without sharing an end; no simulated
contact tells them apart): the same strata whatever the tessellation, once
the surfaces are recognised (32, 64 and 128 segments give one set).

The strata are exact unions of the exact polyhedral manifolds.  What one
stands for on the smooth parts is :func:`c_surface`: the C-space surface of
its principal pair (:func:`principal_pair`), where
:func:`.surface_pairs.c_surface` has a closed form for it (Lozano-Perez's
C-obstacle of two primitives); :mod:`.surface_cspace` makes each such stratum
one manifold.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .polytope import contact_plane, feature_edges, mesh_facets
from .surface_pairs import c_surface as pair_surface
from .surface_pairs import feature_of
from .surfaces import smooth_surfaces

#: Point-by-segment entries per block when strata are measured against each other.
PAIR_BLOCK = 1 << 20

__all__ = ["SurfaceMap", "Stratum", "surface_maps", "surface_strata", "contact_features",
           "plane_features", "principal_pair", "c_surface"]


@dataclass
class SurfaceMap:
    """One mesh's smooth surfaces and where each of its features lies.

    Attributes
    ----------
    surfaces : list of Surface
    of_triangle : numpy.ndarray
        Triangle -> its surface.
    of_vertex : dict
        Vertex -> the surfaces of the triangles round it.
    of_edge : dict
        A feature edge's ends ``(a, b)`` (sorted) -> the surfaces of its two faces.
    facets : list of PolyFacet
        The mesh's flat faces (a convex body's edges are found between them).
    vertices : numpy.ndarray
        The mesh's vertices.
    faces : numpy.ndarray
        Its triangles.

    Examples
    --------
    >>> import trimesh
    >>> m = trimesh.creation.cylinder(radius=0.01, height=0.03, sections=32)
    >>> sm = SurfaceMap.of(m.vertices, m.faces, 1e-10)
    >>> [s.kind for s in sm.surfaces], len(set(sm.of_triangle.tolist()))
    (['cylinder', 'plane', 'plane'], 3)
    """

    surfaces: list
    of_triangle: np.ndarray
    of_vertex: dict
    of_edge: dict
    facets: list
    vertices: np.ndarray
    faces: np.ndarray

    @classmethod
    def of(cls, vertices, faces, tol, fit_tol=None):
        V, F = np.asarray(vertices, float), np.asarray(faces, int)
        surfaces = smooth_surfaces(V, F, tol, fit_tol=fit_tol)
        of_triangle = np.empty(len(F), int)
        for k, s in enumerate(surfaces):
            of_triangle[list(s.triangles)] = k
        of_vertex = {}
        for t, tri in enumerate(F):
            for v in tri:
                of_vertex.setdefault(int(v), set()).add(int(of_triangle[t]))
        facets = mesh_facets(V, F, tol)
        facet_of = {t: f for f in facets for t in f.triangles}
        of_edge = {tuple(sorted(ends)): frozenset(int(of_triangle[p]) for p in pair)
                   for ends, pair in feature_edges(F, facet_of).values()}
        return cls(surfaces, of_triangle, {v: frozenset(s) for v, s in of_vertex.items()},
                   of_edge, facets, V, F)

    @property
    def curved(self) -> bool:
        """Whether any surface is not a plane."""
        return any(s.kind != "plane" for s in self.surfaces)

    def triangles(self, indices) -> list:
        """The mesh triangles of surfaces ``indices`` (sorted)."""
        return sorted(int(t) for k in indices for t in self.surfaces[k].triangles)

    def feature(self, indices, tol) -> dict:
        """The feature (:func:`.surface_pairs.feature_of`) where the surfaces
        ``indices`` meet, ``tol`` the fit of their shared vertices."""
        indices = sorted(indices)
        shared = frozenset.intersection(*[frozenset(self.faces[list(self.surfaces[k].triangles)]
                                                    .ravel().tolist()) for k in indices])
        return feature_of([self.surfaces[k] for k in indices], self.vertices, sorted(shared), tol)

    def face(self, index):
        return frozenset([int(self.of_triangle[index])])

    def vertex(self, v):
        return self.of_vertex[int(v)]

    def edge(self, a, b):
        """The surfaces of an edge: a feature edge's faces, or (a convex body's
        edge) the faces holding both ends."""
        key = (min(int(a), int(b)), max(int(a), int(b)))
        if key in self.of_edge:
            return self.of_edge[key]
        return frozenset(int(self.of_triangle[f.index]) for f in self.facets
                         if a in f.vertices and b in f.vertices)


@dataclass(frozen=True)
class Stratum:
    """Adjacent manifolds with one set of surface feature pairs.

    Attributes
    ----------
    members : tuple of str
        The manifolds' ids (sorted).
    dimension : int
        The largest of theirs.
    features : frozenset
        ``(obstacle, obstacle surfaces, body surfaces)`` of each contact.

    Examples
    --------
    >>> s = Stratum(("E1", "F1", "F2"), 2, frozenset([(0, frozenset([3]), frozenset([0]))]))
    >>> s.dimension, len(s.members)
    (2, 3)
    """

    members: tuple
    dimension: int
    features: frozenset


def surface_maps(world, tol=None) -> tuple:
    """``(obstacle maps, body map)``: every mesh's :class:`SurfaceMap`, at the
    facet coincidence length ``tol`` (default ``world.tol.slack``).

    Examples
    --------
    >>> import featuregraph as fg
    >>> maps, body = surface_maps(fg.load_world("box-corner"))
    >>> len(maps), any(m.curved for m in maps), body.curved
    (3, False, False)
    """
    tol = world.tol.slack if tol is None else tol
    fit = world.tol.fit
    return ([SurfaceMap.of(o.vertices, o.faces, tol, fit) for o in world.obstacles],
            SurfaceMap.of(world.moving.vertices, world.moving.faces, tol, fit))


def contact_features(contact, obstacle_maps, body_map):
    """A polyhedral contact's ``(obstacle, obstacle surfaces, body surfaces)``.

    Examples
    --------
    >>> import featuregraph as fg
    >>> w = fg.load_world("box-corner")
    >>> maps = [SurfaceMap.of(o.vertices, o.faces, 1e-12) for o in w.obstacles]
    >>> body = SurfaceMap.of(w.moving.vertices, w.moving.faces, 1e-12)
    >>> m = next(m for m in fg.compute_cspace(w).manifolds if m.dimension == 2)
    >>> vf = next(c for c in m.contacts if c.type == "vertex-face")   # a cube corner on a face
    >>> _, on_obstacle, on_body = contact_features(vf, maps, body)
    >>> len(on_obstacle), len(on_body)
    (1, 3)
    """
    j = contact.to_json()
    ob = obstacle_maps[contact.obstacle]
    if j["type"] == "vertex-face":
        return contact.obstacle, ob.face(j["face"]), body_map.vertex(j["moving_vertex"])
    if j["type"] == "face-vertex":
        return contact.obstacle, ob.vertex(j["vertex"]), body_map.face(j["moving_face"])
    if j["type"] == "edge-edge":
        return contact.obstacle, ob.edge(*j["edge"]), body_map.edge(*j["moving_edge"])
    raise ValueError(f"contact type {j['type']!r} is not a polyhedral contact")


def plane_features(contacts, obstacle_maps, body_map, plane, slack, reach,
                   features=None) -> frozenset:
    """A manifold's features, one per C-space plane and obstacle: the surfaces
    that every contact on that plane shares on each side.  A cube flat on a
    table holds its corners on the table's face and the table's corners on its
    bottom, all on one plane: that is one feature, the table's top against the
    cube's bottom, whichever triangles of the table lie under it (a
    triangulated face's vertices, far from the cube, are on the plane too).
    ``plane(contact) -> (n, c)``; planes within ``slack`` over ``reach`` are one;
    ``features(contact)``, if given, is :func:`contact_features` (kept per contact).

    Examples
    --------
    >>> import featuregraph as fg
    >>> from featuregraph.geometry.polytope import contact_plane
    >>> w = fg.load_world("box-corner")
    >>> maps = [SurfaceMap.of(o.vertices, o.faces, 1e-12) for o in w.obstacles]
    >>> body = SurfaceMap.of(w.moving.vertices, w.moving.faces, 1e-12)
    >>> bf = w.kind.body_facets(w)
    >>> def plane(c):
    ...     return contact_plane(c, w.obstacles[c.obstacle].vertices, w.moving.vertices, bf)
    >>> m = next(m for m in fg.compute_cspace(w).manifolds if m.dimension == 2)
    >>> [(len(o), len(b)) for _, o, b in plane_features(m.contacts, maps, body, plane,
    ...                                                  1e-9, 1.0)]       # face on face
    [(1, 1)]
    """
    table = _ContactTable(plane, features if features is not None else
                          (lambda c: contact_features(c, obstacle_maps, body_map)))
    return table.plane_features(contacts, slack, reach)


class _ContactTable:
    """Each contact's plane and features, found once per contact key (a
    contact is in many manifolds) and kept as arrays (grown by doubling)."""

    def __init__(self, plane, feature):
        self.plane, self.feature = plane, feature
        self.index, self.features = {}, []
        self.normals, self.offsets = np.zeros((16, 3)), np.zeros(16)
        self.obstacles = np.zeros(16, int)

    def _add(self, c):
        i = len(self.features)
        if i == len(self.offsets):
            self.normals = np.vstack([self.normals, np.zeros_like(self.normals)])
            self.offsets = np.concatenate([self.offsets, np.zeros_like(self.offsets)])
            self.obstacles = np.concatenate([self.obstacles, np.zeros_like(self.obstacles)])
        n, offset = self.plane(c)
        f = self.feature(c)
        self.normals[i], self.offsets[i], self.obstacles[i] = n, offset, f[0]
        self.features.append(f)
        self.index[c.key] = i
        return i

    def rows(self, contacts):
        index = self.index
        return np.asarray([index[c.key] if c.key in index else self._add(c) for c in contacts],
                          int)

    def plane_features(self, contacts, slack, reach):
        """:func:`plane_features`: contacts on one plane (within ``slack`` over
        ``reach`` of the first of them) and obstacle are one group, in order."""
        rows = self.rows(contacts)
        N, C, O = self.normals[rows], self.offsets[rows], self.obstacles[rows]
        out, free = [], np.arange(len(rows))
        while len(free):
            i = free[0]
            gap = np.linalg.norm(N[free] - N[i], axis=1) * reach + np.abs(C[free] - C[i])
            mine = (O[free] == O[i]) & (gap <= slack)
            fs = [self.features[r] for r in dict.fromkeys(rows[free[mine]].tolist())]
            out.append((int(O[i]), frozenset.intersection(*[a for _, a, _ in fs]),
                        frozenset.intersection(*[b for _, _, b in fs])))
            free = free[~mine]
        return frozenset(out)


def surface_strata(world, manifolds, adjacency, tol=None, maps=None) -> list:
    """The strata of a polyhedral C-space (see the module): free components
    are strata of their own, contact manifolds joined across adjacencies
    where their feature sets agree, and where curved feature sets agree
    within the label length (``world.tol.label``).

    Parameters
    ----------
    world : World
        A translating polyhedron's world (its meshes).
    manifolds, adjacency
        Its C-space's (:func:`featuregraph.compute_cspace`).
    tol : float, optional
        The facet coincidence length (default ``world.tol.slack``).
    maps : tuple, optional
        ``(obstacle maps, body map)`` already made at ``tol``.

    Returns
    -------
    list of Stratum
        Sorted by their first member.

    Examples
    --------
    >>> import featuregraph as fg
    >>> w = fg.load_world("box-corner")
    >>> cs = fg.compute_cspace(w)
    >>> len(surface_strata(w, cs.manifolds, cs.adjacency)) == len(cs.manifolds)   # all flat
    True
    """
    maps, body = surface_maps(world, tol) if maps is None else maps
    body_facets = world.kind.body_facets(world)

    def plane(c):
        return contact_plane(c, world.obstacles[c.obstacle].vertices, world.moving.vertices,
                             body_facets)

    def feature(c):
        return contact_features(c, maps, body)

    table = _ContactTable(plane, feature)
    feats = {m.id: table.plane_features(m.contacts, world.tol.probe, world.scale)
             for m in manifolds}
    parent = {m.id: m.id for m in manifolds}

    def root(x):
        while parent[x] != x:
            parent[x] = parent[parent[x]]
            x = parent[x]
        return x

    for a, b in adjacency:
        if feats[a] and feats[a] == feats[b]:
            ra, rb = root(a), root(b)
            if ra != rb:
                parent[max(ra, rb)] = min(ra, rb)
    for a, b in _near_pairs(manifolds, feats, root, maps, body, world.tol.label):
        ra, rb = root(a), root(b)
        if ra != rb:
            parent[max(ra, rb)] = min(ra, rb)
    groups = {}
    for m in manifolds:
        groups.setdefault(root(m.id), []).append(m)
    out = [Stratum(tuple(sorted(m.id for m in g)), max(m.dimension for m in g), feats[g[0].id])
           for g in groups.values()]
    return sorted(out, key=lambda s: s.members[0])



def _curved(features, obstacle_maps, body_map):
    """Whether a feature set touches a surface that is not a plane."""
    return any(obstacle_maps[o].surfaces[k].kind != "plane" for o, on, _ in features
               for k in on) or any(body_map.surfaces[k].kind != "plane"
                                   for _, _, own in features for k in own)


def _outline(manifold):
    """A polyhedral manifold's geometry as segments ``(K, 2, 3)`` (a point as
    one of length zero, a face as its boundary's)."""
    geo = manifold.geometry or {}
    kind = geo.get("type")
    if kind == "segment":
        return np.array([[geo["start"], geo["end"]]], float)
    if kind == "point":
        return np.array([[geo["point"], geo["point"]]], float)
    if kind == "face-patch":
        ring = np.asarray(geo["boundary"], float)
        return np.stack([ring[:-1], ring[1:]], axis=1)
    return np.zeros((0, 2, 3))


def _point_segment_distance(P, S):
    """Least distance of points ``P (N, 3)`` to segments ``S (K, 2, 3)``."""
    best = np.inf
    if len(S) == 0:
        return best
    A, D = S[:, 0], S[:, 1] - S[:, 0]
    dd = np.einsum("kj,kj->k", D, D)
    step = max(1, PAIR_BLOCK // len(S))
    for s in range(0, len(P), step):
        R = P[s:s + step, None] - A[None]
        t = np.clip(np.einsum("nkj,kj->nk", R, D) / np.where(dd > 0, dd, 1.0), 0.0, 1.0)
        E = R - t[..., None] * D[None]
        best = min(best, float(np.sqrt(np.min(np.einsum("nkj,nkj->nk", E, E)))))
    return best


def _apart(Sa, Sb, reach):
    """Whether the boxes of two segment sets are more than ``reach`` apart."""
    Pa, Pb = Sa.reshape(-1, 3), Sb.reshape(-1, 3)
    return bool(np.any(Pa.min(axis=0) > Pb.max(axis=0) + reach) or
                np.any(Pb.min(axis=0) > Pa.max(axis=0) + reach))


def _near_pairs(manifolds, feats, root, obstacle_maps, body_map, reach):
    """Groups with one set of curved-surface features that are not adjacent
    but come within ``reach`` (the label length: no simulated contact tells
    them apart) as pairs of member ids to join.  Where the facets of two
    tessellated rims meet, the ring of creases of their contact can come out
    as strands that overlap by a facet's width without sharing an end."""
    by_feats = {}
    for m in manifolds:
        f = feats[m.id]
        if f and m.contacts and _curved(f, obstacle_maps, body_map):
            by_feats.setdefault(f, {}).setdefault(root(m.id), []).append(m)
    pairs = []
    for groups in by_feats.values():
        if len(groups) < 2:
            continue
        roots = sorted(groups)
        outline = {r: np.concatenate([_outline(m) for m in groups[r]]) for r in roots}
        for x, a in enumerate(roots):
            for b in roots[x + 1:]:
                Sa, Sb = outline[a], outline[b]
                if _apart(Sa, Sb, reach):
                    continue
                gap = min(_point_segment_distance(Sa.reshape(-1, 3), Sb),
                          _point_segment_distance(Sb.reshape(-1, 3), Sa))
                if gap <= reach:
                    pairs.append((a, b))
    return pairs


def principal_pair(features):
    """``(obstacle, obstacle surfaces, body surfaces)`` that every contact of a
    stratum lies on (a strip of a peg's side in a bore also names the rims its
    ends are on; every contact shares the bore's wall and the peg's side), or
    None when the contacts share none (several obstacles, or a state of two
    surfaces of one obstacle: a peg on a hole's bottom and against its wall).

    Examples
    --------
    >>> f = frozenset([(0, frozenset([5]), frozenset([1, 2])),
    ...                (0, frozenset([5, 6]), frozenset([1]))])
    >>> principal_pair(f)
    (0, frozenset({5}), frozenset({1}))
    """
    if not features or len({o for o, _, _ in features}) != 1:
        return None
    o = next(iter(features))[0]
    common_o = frozenset.intersection(*[a for _, a, _ in features])
    common_b = frozenset.intersection(*[b for _, _, b in features])
    return (o, common_o, common_b) if common_o and common_b else None


def c_surface(stratum, obstacle_maps, body_map, body_vertices, tol):
    """The C-space surface a stratum stands for on the smooth parts: its
    principal pair's (:func:`principal_pair`, :func:`.surface_pairs.c_surface`),
    as a constraint component's nominal geometry (``type`` ``plane``,
    ``cylinder``, ``cone`` or ``sphere``; curved ones with ``side``), or None;
    ``tol`` is how far a rim's vertices may lie off its circle.

    Examples
    --------
    >>> import featuregraph as fg
    >>> w = fg.load_world("box-corner")
    >>> cs = fg.compute_cspace(w)
    >>> maps = [SurfaceMap.of(o.vertices, o.faces, w.tol.slack) for o in w.obstacles]
    >>> body = SurfaceMap.of(w.moving.vertices, w.moving.faces, w.tol.slack)
    >>> s = next(s for s in surface_strata(w, cs.manifolds, cs.adjacency) if s.dimension == 2)
    >>> c_surface(s, maps, body, w.moving.vertices, w.tol.probe)["type"]
    'plane'
    """
    pair = principal_pair(stratum.features)
    if pair is None:
        return None
    o, os_, bs = pair
    return pair_surface(obstacle_maps[o].feature(os_, tol), body_map.feature(bs, tol),
                        body_vertices)
