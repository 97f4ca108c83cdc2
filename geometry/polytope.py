"""Convex polytopes: facets, convexity, and the C-obstacles of a translating body.

A convex moving body ``M`` that translates (pose ``x``, the body frame's
origin) meets a convex obstacle ``O`` exactly where ``x`` is in the
*C-obstacle* ``O (+) (-M) = {o - m}``, the convex hull of the vertex
differences (Lozano-Perez's configuration-space obstacle, thesis §3.2 and
eq. 8.33-8.35 in three dimensions).  Each facet of it, with outward normal
``n``, is made by the obstacle's features that support ``n`` and the body's that
support ``-n`` (:func:`facet_contacts`):

* an obstacle face and a body vertex: ``vertex-face``, the plane
  ``n . (x + m_v) = d`` of the face;
* an obstacle vertex and a body face: ``face-vertex``, the plane of the body
  face through the vertex (``n`` is minus the face's outward normal);
* an obstacle edge and a body edge (not parallel): ``edge-edge``, the plane of
  their common normal;
* where faces or edges are parallel (a box flat on a table), the facet holds
  every vertex-on-face contact of the two: each is the same plane.

Every contact is a plane ``n . x = c`` in the translation C-space
(:func:`contact_plane`), with ``n`` pointing from the obstacle into free space.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from .bodies import BOX_FACES
from .contacts import Contact

__all__ = ["PolyFacet", "mesh_facets", "hull_mesh", "convexity_problem", "support", "CObstacle",
           "c_obstacle", "piece_c_obstacles", "feature_edges", "facet_contacts",
           "contact_plane", "box_mesh", "convex_patches"]

@dataclass(frozen=True)
class PolyFacet:
    """A flat face of a closed mesh: its outward plane ``normal . x = offset``,
    its triangles (the face's index is the smallest) and vertices.

    Examples
    --------
    >>> verts, faces = box_mesh([2.0, 2.0, 2.0])
    >>> top = [f for f in mesh_facets(verts, faces, 1e-9) if f.normal[2] > 0.5][0]
    >>> top.offset, top.index, sorted(top.vertices)
    (1.0, 10, [1, 3, 5, 7])
    """

    normal: np.ndarray
    offset: float
    triangles: tuple
    vertices: tuple

    @property
    def index(self) -> int:
        return int(self.triangles[0])


def box_mesh(size, center=(0.0, 0.0, 0.0)):
    """``(vertices (8, 3), faces (12, 3))`` of an axis-aligned box.

    Examples
    --------
    >>> v, f = box_mesh([1.0, 2.0, 4.0])
    >>> v.min(axis=0).tolist(), v.max(axis=0).tolist(), len(f)
    ([-0.5, -1.0, -2.0], [0.5, 1.0, 2.0], 12)
    """
    bits = np.array([[(i >> 2) & 1, (i >> 1) & 1, i & 1] for i in range(8)], float)
    return (bits - 0.5) * np.asarray(size, float) + np.asarray(center, float), BOX_FACES.copy()


def mesh_facets(vertices, faces, tol) -> list:
    """The flat faces of a closed, outward-wound mesh: edge-adjacent triangles
    whose planes agree within ``tol`` (in length) are one face.

    Examples
    --------
    >>> v, f = box_mesh([1.0, 1.0, 1.0])
    >>> len(mesh_facets(v, f, 1e-9))
    6
    """
    return _facets_of_many([(vertices, faces)], tol)[0]


def _facets_of_many(meshes, tol) -> list:
    """:func:`mesh_facets` of each of several ``(vertices, faces)`` meshes, in
    one vectorised pass over all of them (their triangles stacked; no edge is
    shared between two meshes, so each face lies in one), each face's
    triangles and vertices numbered in its own mesh."""
    Vs = [np.asarray(v, float) for v, _ in meshes]
    Fs = [np.asarray(f, int).reshape(-1, 3) for _, f in meshes]
    v_start = np.cumsum([0] + [len(v) for v in Vs])
    t_start = np.cumsum([0] + [len(f) for f in Fs])
    V = np.concatenate(Vs) if Vs else np.zeros((0, 3))
    F = np.concatenate([f + v_start[k] for k, f in enumerate(Fs)])
    n = np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]])
    n /= np.linalg.norm(n, axis=1)[:, None]
    d = np.einsum("ij,ij->i", n, V[F[:, 0]])
    a, b = _coplanar_pairs(V, F, n, d, tol)
    graph = coo_matrix((np.ones(len(a)), (a, b)), shape=(len(F), len(F)))
    _, label = connected_components(graph, directed=False)
    order = np.lexsort((np.arange(len(F)), label))
    starts = np.flatnonzero(np.r_[True, label[order][1:] != label[order][:-1]])
    runs = sorted(np.split(order, starts[1:]), key=lambda r: int(r[0]))  # by the smallest
    mesh_of = np.searchsorted(t_start, [int(r[0]) for r in runs], side="right") - 1
    out = [[] for _ in meshes]
    for ts, k in zip(runs, mesh_of.tolist()):
        t0 = int(ts[0])
        out[k].append(PolyFacet(n[t0].copy(), float(d[t0]),
                                tuple((ts - t_start[k]).tolist()),
                                tuple(sorted({int(v) - int(v_start[k]) for v in F[ts].ravel().tolist()}))))
    return out


def _coplanar_pairs(V, F, n, d, tol):
    """Triangle pairs ``(a, b)``, ``a < b``, that share an edge and lie on one
    plane: normals on one side, ``b``'s vertices within ``tol`` of ``a``'s
    plane (every pair of the triangles round an edge)."""
    E = np.sort(np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]]), axis=1)
    T = np.tile(np.arange(len(F)), 3)
    order = np.lexsort((T, E[:, 1], E[:, 0]))
    E, T = E[order], T[order]
    new = np.r_[True, np.any(E[1:] != E[:-1], axis=1)]
    start = np.flatnonzero(new)
    count = np.diff(np.r_[start, len(E)])
    pairs = [(T[s], T[s + 1]) for s in start[count == 2]]
    for s, c in zip(start[count > 2], count[count > 2]):       # a non-manifold edge
        pairs += [(T[s + i], T[s + j]) for i in range(c) for j in range(i + 1, c)]
    if not pairs:
        return np.zeros(0, int), np.zeros(0, int)
    P = np.array(pairs)
    a, b = np.minimum(P[:, 0], P[:, 1]), np.maximum(P[:, 0], P[:, 1])
    off = np.max(np.abs(np.einsum("ikj,ij->ik", V[F[b]], n[a]) - d[a][:, None]), axis=1)
    ok = (np.einsum("ij,ij->i", n[a], n[b]) > 0.0) & (off <= tol)
    return a[ok], b[ok]


def convexity_problem(vertices, faces, tol):
    """Why a closed, outward mesh is not convex (None when it is): a vertex
    above the plane of a face.

    Examples
    --------
    >>> v, f = box_mesh([1.0, 1.0, 1.0])
    >>> convexity_problem(v, f, 1e-9) is None
    True
    >>> v[7] = [0.2, 0.2, 0.2]                      # a corner pushed in
    >>> convexity_problem(v, f, 1e-9)
    'vertex 5 lies 0.393919 above the plane of face 2: the polyhedron is not convex'
    """
    V = np.asarray(vertices, float)
    for fct in mesh_facets(V, faces, tol):
        above = V @ fct.normal - fct.offset
        k = int(np.argmax(above))
        if above[k] > tol:
            return (f"vertex {k} lies {above[k]:.6g} above the plane of face {fct.index}: "
                    "the polyhedron is not convex")
    return None


def support(points, direction, tol) -> np.ndarray:
    """Indices of ``points`` farthest along ``direction`` (within ``tol``).

    Examples
    --------
    >>> v, _ = box_mesh([1.0, 1.0, 1.0])
    >>> support(v, [0.0, 0.0, 1.0], 1e-9).tolist()
    [1, 3, 5, 7]
    """
    h = np.asarray(points, float) @ np.asarray(direction, float)
    return np.flatnonzero(h >= float(np.max(h)) - tol)


@dataclass
class CObstacle:
    """One obstacle's C-obstacle for a translating convex body.

    Attributes
    ----------
    obstacle : int
        The world's obstacle.
    vertices, triangles : numpy.ndarray
        The C-obstacle's mesh (convex, outward-wound).
    facets : list of (PolyFacet, tuple of Contact)
        Each flat face of the mesh and the contacts that make it.
    inner : frozenset of int
        Positions in ``facets`` that are never on the boundary of the whole
        C-obstacle (a piece of a non-convex obstacle's, :func:`piece_c_obstacles`:
        the body at the piece's triangle from inside the obstacle, or at an
        edge that lies inside a flat face).

    Examples
    --------
    >>> co = c_obstacle(3, *box_mesh([1.0, 1.0, 1.0]), *box_mesh([1.0, 1.0, 1.0]), 1e-9)
    >>> co.obstacle, co.vertices.shape, len(co.triangles)           # a box of side 2
    (3, (8, 3), 12)
    """

    obstacle: int
    vertices: np.ndarray
    triangles: np.ndarray
    facets: list
    inner: frozenset = frozenset()


def hull_mesh(points) -> tuple:
    """``(vertices, triangles)`` of the convex hull of ``points``: Qhull's
    triangles, wound outward, on the hull's own vertices (in input order).

    Examples
    --------
    >>> v, f = hull_mesh(np.vstack([box_mesh([1.0, 1.0, 1.0])[0], [[0.0, 0.0, 0.0]]]))
    >>> len(v), len(f), convexity_problem(v, f, 1e-9) is None
    (8, 12, True)
    """
    from scipy.spatial import ConvexHull
    P = np.asarray(points, float)
    hull = ConvexHull(P)
    keep = np.unique(hull.simplices)
    verts = P[keep]
    tris = np.searchsorted(keep, hull.simplices)
    centre = verts.mean(axis=0)            # Qhull's simplices are not oriented
    a, b, c = verts[tris[:, 0]], verts[tris[:, 1]], verts[tris[:, 2]]
    inward = np.einsum("ij,ij->i", np.cross(b - a, c - a), a - centre) < 0
    tris[inward] = tris[inward][:, [0, 2, 1]]
    return verts, tris


def c_obstacle(obstacle, ob_vertices, ob_faces, body_vertices, body_faces, tol) -> CObstacle:
    """The C-obstacle ``O (+) (-M)`` of a convex obstacle and a convex body
    (both closed meshes; the body's vertices in its own frame), its facets
    labelled by the feature pairs that make them.

    Examples
    --------
    >>> O = box_mesh([2.0, 2.0, 2.0])                     # the cube [-1, 1]^3
    >>> M = box_mesh([0.5, 0.5, 0.5], center=[0.0, 0.0, 0.25])
    >>> co = c_obstacle(0, *O, *M, 1e-9)
    >>> co.vertices.min(axis=0).tolist(), co.vertices.max(axis=0).tolist()
    ([-1.25, -1.25, -1.5], [1.25, 1.25, 1.0])
    >>> len(co.facets), sorted(len(c) for _, c in co.facets)
    (6, [8, 8, 8, 8, 8, 8])
    """
    O = np.asarray(ob_vertices, float)
    M = np.asarray(body_vertices, float)
    verts, tris = hull_mesh((O[:, None, :] - M[None, :, :]).reshape(-1, 3))
    tris = tris[np.lexsort(np.sort(tris, axis=1).T[::-1])]
    o_facets = mesh_facets(O, ob_faces, tol)
    m_facets = mesh_facets(M, body_faces, tol)
    facets = [(f, facet_contacts(obstacle, f.normal, O, o_facets, M, m_facets, tol))
              for f in mesh_facets(verts, tris, tol)]
    return CObstacle(obstacle, verts, tris, facets)


def piece_c_obstacles(obstacle, ob_vertices, ob_faces, body_vertices, body_faces,
                      tol) -> list:
    """The C-obstacle of a non-convex obstacle, exactly, as convex pieces: one
    ``p (+) (-M)`` per convex patch ``p`` of its flat faces
    (:func:`convex_patches`: a hole's round floor is one patch, not a fan of
    triangles), whose union is every pose where the body meets the obstacle's
    surface (the poses where the body is wholly inside are never on the
    boundary; a Minkowski sum distributes over the union of the patches'
    triangles, so the patches give the same union as the triangles, with
    fewer, larger pieces).  Each piece's facets carry the
    obstacle's own features (its vertex ids, edges and flat faces); a facet
    whose features do not support its normal on the whole mesh (the body would
    come at ``t`` from inside the obstacle, or at an edge of ``t`` inside a
    flat face) is marked ``inner``: it is never on the C-obstacle's boundary.

    Examples
    --------
    >>> import shapely, trimesh
    >>> L = trimesh.creation.extrude_polygon(shapely.Polygon([(0, 0), (3, 0), (3, 1), (1, 1),
    ...                                                       (1, 3), (0, 3)]), 1.0)   # an L
    >>> pieces = piece_c_obstacles(0, L.vertices, L.faces, *box_mesh([0.5, 0.5, 0.5]), 1e-9)
    >>> len(L.faces), len(pieces), all(co.obstacle == 0 for co in pieces)  # L caps: 2 patches
    (20, 10, True)
    """
    O = np.asarray(ob_vertices, float)
    F = np.asarray(ob_faces, int)
    M = np.asarray(body_vertices, float)
    o_facets = mesh_facets(O, F, tol)
    m_facets = mesh_facets(M, body_faces, tol)
    facet_of = {t: f for f in o_facets for t in f.triangles}
    edges = feature_edges(F, facet_of)
    star = _Star(O, F)
    body_features, kinds = {}, {}
    pieces = []
    patches = [(face, np.array(cycle, int)) for face in o_facets
               for cycle in convex_patches(O, F, face.triangles, face.normal, tol)]
    hulls = [_piece_hull(O[idx], M) for _, idx in patches]
    for (face, idx), (verts, tris), p_facets in zip(patches, hulls, _facets_of_many(hulls, tol)):
        normals = np.array([f.normal for f in p_facets])
        tops, bottoms = _supports(O[idx], normals, tol), _supports(M, -normals, tol)
        facets, inner = [], set()
        for f, top, bottom in zip(p_facets, tops, bottoms):
            feature, ok = _obstacle_feature(O, idx[top], face, edges, star, f.normal, tol, kinds)
            if not ok:
                inner.add(len(facets))
            facets.append((f, _pair_contacts(obstacle, f.normal, O, feature, M, m_facets, tol,
                                             body_features, bottom)))  # one object each
        pieces.append(CObstacle(obstacle, verts, tris, facets, frozenset(inner)))
    return pieces


def _piece_hull(patch, M):
    """``(vertices, triangles)`` of ``patch (+) (-M)``, its triangles sorted."""
    verts, tris = hull_mesh((patch[:, None, :] - M[None, :, :]).reshape(-1, 3))
    return verts, tris[np.lexsort(np.sort(tris, axis=1).T[::-1])]


def _supports(points, normals, tol) -> list:
    """:func:`support` of ``points`` along each of ``normals`` (positions in
    ``points``), all heights in one product."""
    H = points @ normals.T
    return [np.flatnonzero(col >= top - tol) for col, top in zip(H.T, H.max(axis=0).tolist())]


def convex_patches(O, F, triangles, normal, tol) -> list:
    """A flat face's triangles joined into strictly convex polygons (vertex
    cycles in the mesh's winding): each shared edge, in order, is dropped
    where the two polygons it parts make one that is still strictly convex
    (every vertex more than ``tol`` off the chord of its neighbours), the
    greedy decomposition of Hertel and Mehlhorn (1983).

    Examples
    --------
    >>> v, f = box_mesh([1.0, 1.0, 1.0])
    >>> top = [t for t in range(len(f)) if np.all(v[f[t], 2] > 0)]       # two triangles
    >>> [len(c) for c in convex_patches(v, f, top, np.array([0.0, 0.0, 1.0]), 1e-9)]
    [4]
    """
    O = np.asarray(O, float)
    n = np.asarray(normal, float)
    cycles = {int(t): [int(v) for v in F[t]] for t in triangles}
    part = {t: t for t in cycles}

    def find(t):
        while part[t] != t:
            t = part[t]
        return t

    shared = {}
    for t in cycles:
        for k in range(3):
            a, b = cycles[t][k], cycles[t][(k + 1) % 3]
            shared.setdefault((min(a, b), max(a, b)), []).append(t)
    for (a, b), ts in sorted(shared.items()):
        if len(ts) != 2 or find(ts[0]) == find(ts[1]):
            continue
        p, q = find(ts[0]), find(ts[1])
        joined = _joined(cycles[p], cycles[q], a, b)
        if joined is not None and _strictly_convex(O[joined], n, tol):
            cycles[p] = joined
            part[q] = p
            del cycles[q]
    return [tuple(c) for _, c in sorted(cycles.items())]


def _joined(P, Q, a, b):
    """Two cycles that share the edge ``a``-``b`` (opposite ways) as one, or None."""
    if _follows(Q, a, b):
        P, Q = Q, P
    if not (_follows(P, a, b) and _follows(Q, b, a)):
        return None
    i, j = P.index(b), Q.index(a)
    out = P[i:] + P[:i] + (Q[j:] + Q[:j])[1:-1]     # b .. a along P, then a .. b along Q
    return out if len(set(out)) == len(out) else None


def _follows(C, a, b):
    return C[(C.index(a) + 1) % len(C)] == b if a in C else False


def _strictly_convex(X, n, tol):
    prev, nxt = np.roll(X, 1, axis=0), np.roll(X, -1, axis=0)
    chord = nxt - prev
    turn = np.cross(X - prev, nxt - X) @ n           # > 0 where the cycle turns left
    return bool(np.all(turn > tol * np.linalg.norm(chord, axis=1)))


def feature_edges(F, facet_of):
    """Mesh edge -> ``(ends, facets)`` of the obstacle's feature edge through it:
    the maximal straight chain of mesh edges between the same two flat faces
    (``facets`` one face twice for an edge inside a face).

    Examples
    --------
    >>> v, f = box_mesh([1.0, 1.0, 1.0])
    >>> facets = mesh_facets(v, f, 1e-9)
    >>> edges = feature_edges(f, {t: fc for fc in facets for t in fc.triangles})
    >>> len({ends for ends, pair in edges.values() if len(pair) == 2})    # a box's 12 edges
    12
    """
    faces_of = {}
    for t, tri in enumerate(F):
        for k in range(3):
            e = tuple(sorted((int(tri[k]), int(tri[(k + 1) % 3]))))
            faces_of.setdefault(e, []).append(facet_of[t])
    pair = {e: tuple(sorted({f.index for f in fs})) for e, fs in faces_of.items()}
    by_pair = {}
    for e, p in pair.items():
        by_pair.setdefault(p, []).append(e)
    out = {}
    for p, es in by_pair.items():
        adj = {}
        for a, b in es:
            adj.setdefault(a, []).append(b)
            adj.setdefault(b, []).append(a)
        seen = set()
        for e in es:
            if e in seen:
                continue
            chain, stack = {e[0], e[1]}, [e[0], e[1]]
            while stack:                       # a connected run: one feature edge
                x = stack.pop()
                for y in adj[x]:
                    seen.add(tuple(sorted((x, y))))
                    if y not in chain:
                        chain.add(y)
                        stack.append(y)
            ends = sorted(v for v in chain if len(adj[v]) == 1) or sorted(chain)[:2]
            for a in chain:
                for b in adj[a]:
                    out[tuple(sorted((a, b)))] = ((ends[0], ends[-1]), p)
    return out


def _obstacle_feature(O, support_set, own, edges, star, normal, tol, kinds=None):
    """A triangle's support in ``normal`` as the obstacle's own feature,
    ``((kind, feature), ok)``: ``ok`` when a body may touch that feature from
    ``normal``'s side, decided *locally* (from the mesh's triangles that meet
    at it, :class:`_Star`, never from whole flat faces, which need not be
    convex): a face from outside; a mesh edge between two flat faces that is
    convex, with both triangles round it at or below it along ``normal``; a
    vertex with every neighbour at or below it and ``normal`` outside the
    solid there (:meth:`_Star.vertex_supports`).  What lies farther off is
    the other pieces' business: their union covers it.  ``kinds`` (a dict)
    keeps what each support set of each face is, which the pieces of one
    face and of its neighbours meet again."""
    n = np.asarray(normal, float)
    key = (support_set.tobytes(), own.index)
    hit = None if kinds is None else kinds.get(key)
    if hit is None:
        hit = _feature(O, support_set, [own], n, tol)
        if kinds is not None:
            kinds[key] = hit
    kind, feat = hit
    if kind == "face":
        return (kind, feat), float(n @ own.normal) > 0.0
    if kind == "edge":
        a, b = feat
        ends, pair = edges[(a, b)]
        return (kind, ends), len(pair) == 2 and star.edge_supports(a, b, n, tol)
    return (kind, feat), star.vertex_supports(feat, n, tol)


class _Star:
    """The triangles of a closed, outward-wound mesh round each edge and vertex,
    for local support tests.

    Examples
    --------
    >>> v, f = box_mesh([1.0, 1.0, 1.0])
    >>> star = _Star(v, f)
    >>> top = int(np.argmax(v @ [1.0, 1.0, 1.0]))          # the (+,+,+) corner
    >>> star.vertex_supports(top, np.array([1.0, 1.0, 1.0]) / 3 ** 0.5, 1e-9)
    True
    >>> star.vertex_supports(top, np.array([1.0, 1.0, -1.0]) / 3 ** 0.5, 1e-9)
    False
    """

    def __init__(self, vertices, faces):
        self.V = np.asarray(vertices, float)
        self.F = np.asarray(faces, int)
        self.next_of = {}          # vertex -> {a: b} for each triangle (v, a, b) in winding order
        self.third = {}            # directed edge (a, b) -> the third vertex of its triangle
        for tri in self.F:
            for k in range(3):
                v, a, b = (int(tri[(k + j) % 3]) for j in range(3))
                self.next_of.setdefault(v, {})[a] = b
                self.third[(a, b)] = v

    def edge_supports(self, a, b, n, tol):
        """Whether mesh edge ``ab`` is convex and both of its triangles lie at or
        below it along ``n`` (``n`` in the edge's normal cone)."""
        w1, w2 = self.third.get((a, b)), self.third.get((b, a))
        if w1 is None or w2 is None:
            return False
        A = self.V[a]
        top = float(A @ n)
        n1 = _cross3(self.V[b] - A, self.V[w1] - A)
        return bool(float(n1 @ (self.V[w2] - A)) < 0.0 and
                    float(self.V[w1] @ n) <= top + tol and float(self.V[w2] @ n) <= top + tol)

    def vertex_supports(self, v, n, tol):
        """Whether vertex ``v`` is the mesh's local support in ``n``: every
        neighbour at or below it along ``n``, and ``n`` outside the solid (the
        ring of neighbours, projected along ``n``, winds once positively round
        it; a pit's ring winds the other way)."""
        ring = self.next_of.get(v, {})
        P = self.V[v]
        top = float(P @ n)
        if not ring or any(float(self.V[a] @ n) > top + tol for a in ring):
            return False
        return self._winding(v, n, tol) > 0.5

    def _winding(self, v, n, tol):
        """Turns of the ring round ``v`` about ``n`` (neighbours straight below ``v``,
        whose direction the projection loses, skipped)."""
        nxt = self.next_of[v]
        P = self.V[v]
        total, seen = 0.0, set()
        for start in nxt:
            if start in seen:
                continue
            cycle, a = [], start
            while a not in seen and a in nxt:
                seen.add(a)
                cycle.append(a)
                a = nxt[a]
            D = self.V[cycle] - P
            D = D - np.outer(D @ n, n)
            D = D[np.linalg.norm(D, axis=1) > tol]
            E = np.roll(D, -1, axis=0)
            # summed from +0.0 as a dot product is: a ring edge straight across
            # gives sine 0, and arctan2's sign of it is the turn's (+pi)
            sines = 0.0 + (D[:, 1] * E[:, 2] - D[:, 2] * E[:, 1]) * n[0] + \
                (D[:, 2] * E[:, 0] - D[:, 0] * E[:, 2]) * n[1] + \
                (D[:, 0] * E[:, 1] - D[:, 1] * E[:, 0]) * n[2]
            cosines = ((0.0 + D[:, 0] * E[:, 0]) + D[:, 1] * E[:, 1]) + D[:, 2] * E[:, 2]
            for sine, cosine in zip(sines.tolist(), cosines.tolist()):   # in order, as ever
                total += float(np.arctan2(sine, cosine))
        return total / (2.0 * np.pi)


def _cross3(a, b):
    """``a x b`` of two 3-vectors (``np.cross`` costs 20 times more on one pair)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2],
                     a[0] * b[1] - a[1] * b[0]])


def _feature(points, idx, facets, normal, tol):
    """What a support set is: ``("vertex", i)``, ``("edge", (a, b))`` (its
    extreme vertices) or ``("face", facet)`` (the facet with that normal)."""
    P = np.asarray(points, float)[idx]
    if len(idx) == 1:
        return "vertex", int(idx[0])
    centred = P - P.mean(axis=0)
    s = np.linalg.svd(centred, compute_uv=False)
    if s[1] <= tol:
        axis = np.linalg.svd(centred)[2][0]
        t = centred @ axis
        a, b = int(idx[int(np.argmin(t))]), int(idx[int(np.argmax(t))])
        return "edge", (min(a, b), max(a, b))
    face = max(facets, key=lambda f: float(f.normal @ normal))
    return "face", face


def facet_contacts(obstacle, normal, O, o_facets, M, m_facets, tol) -> tuple:
    """The contacts that make the C-obstacle facet with outward ``normal``
    (sorted by key): the obstacle's support in ``normal`` against the body's
    in ``-normal``.

    Examples
    --------
    >>> O, M = box_mesh([2.0, 2.0, 2.0]), box_mesh([0.5, 0.5, 0.5])
    >>> of, mf = mesh_facets(*O, 1e-9), mesh_facets(*M, 1e-9)
    >>> n = np.array([1.0, 1.0, 0.0]) / np.sqrt(2.0)      # an edge against an edge
    >>> [c.key for c in facet_contacts(0, n, O[0], of, M[0], mf, 1e-9)]
    ['EE0.6-7/e0-1']
    """
    n = np.asarray(normal, float)
    return _pair_contacts(obstacle, n, O, _feature(O, support(O, n, tol), o_facets, n, tol),
                          M, m_facets, tol)


def _pair_contacts(obstacle, n, O, o_feature, M, m_facets, tol, body_features=None,
                   body_support=None):
    """The contacts of an obstacle feature ``(kind, feature)`` against the
    body's support in ``-n`` (``body_support``, found when not given; see
    :func:`facet_contacts`); ``body_features`` (a dict) keeps the body's
    feature of each support set seen, each contact made (one object each)
    and the contacts of each pair of flat faces, which every piece of a
    non-convex obstacle meets again."""
    made = {} if body_features is None else body_features
    ko, o = o_feature
    idx = support(M, -n, tol) if body_support is None else body_support
    key = idx.tobytes()
    hit = made.get(key)
    if hit is None:
        hit = made[key] = _feature(M, idx, m_facets, -n, tol)
    km, m = hit
    if ko == "face" and km == "face":
        key = ("face-face", o.index, m.index)     # a large flat face meets each piece again
        if key not in made:
            made[key] = _in_order(
                [_vertex_face(obstacle, o, v, made) for v in m.vertices] +
                [_face_vertex(obstacle, v, O[v], m, made) for v in o.vertices])
        return made[key]
    out = []
    if ko == "face":
        verts = m if km == "edge" else (m,)
        out += [_vertex_face(obstacle, o, v, made) for v in verts]
    if km == "face":
        verts = o if ko == "edge" else (o,)
        out += [made.get(("face-vertex", v, m.index)) or _face_vertex(obstacle, v, O[v], m, made)
                for v in verts]
    if ko == "edge" and km == "edge":
        c = _edge_edge(obstacle, o, m, n)
        out.append(made.setdefault(("edge-edge", c.key, c.normal), c))
    if not out:                      # a vertex against an edge or vertex: not a facet
        raise ValueError(f"a C-obstacle facet of normal {n.tolist()} is made by an obstacle "
                         f"{ko} and a body {km}")
    return _in_order(out)


def _in_order(contacts):
    """Contacts (one object each) without repeats, in their sort order."""
    unique = {id(c): c for c in contacts}
    return tuple(sorted(unique.values(), key=lambda c: (c.key, c.normal or ())))


def _r(v):
    v = float(v)
    return 0.0 if v == 0 else v


def _vertex_face(obstacle, face, vertex, made=None):
    key = ("vertex-face", face.index, int(vertex))
    if made is not None and key in made:
        return made[key]
    c = Contact(f"VF{obstacle}.{face.index}/v{vertex}", "vertex-face", obstacle,
                feature=face.index, moving=int(vertex),
                normal=tuple(_r(x) for x in face.normal), offset=_r(face.offset))
    if made is not None:
        made[key] = c
    return c


def _face_vertex(obstacle, vertex, point, face, made=None):
    key = ("face-vertex", int(vertex), face.index)
    if made is not None and key in made:
        return made[key]
    c = Contact(f"FV{obstacle}.{vertex}/f{face.index}", "face-vertex", obstacle,
                feature=int(vertex), moving=face.index,
                point=tuple(_r(x) for x in point),
                extra=(("moving_normal", tuple(_r(x) for x in face.normal)),))
    if made is not None:
        made[key] = c
    return c


def _edge_edge(obstacle, edge, moving_edge, normal):
    a, b = edge
    i, j = moving_edge
    return Contact(f"EE{obstacle}.{a}-{b}/e{i}-{j}", "edge-edge", obstacle,
                   normal=tuple(_r(x) for x in normal),
                   extra=(("edge", (a, b)), ("moving_edge", (i, j))))


def contact_plane(contact, ob_vertices, body_vertices, body_facets) -> tuple:
    """``(n, c)``: the contact's plane ``n . x = c`` in the translation C-space
    (``n`` from the obstacle into free space).

    Examples
    --------
    >>> O, M = box_mesh([2.0, 2.0, 2.0]), box_mesh([0.5, 0.5, 0.5])
    >>> of, mf = mesh_facets(*O, 1e-9), mesh_facets(*M, 1e-9)
    >>> top = facet_contacts(0, np.array([0.0, 0.0, 1.0]), O[0], of, M[0], mf, 1e-9)
    >>> {tuple(map(float, contact_plane(c, O[0], M[0], mf)[1:])) for c in top}   # z = 1.25
    {(1.25,)}
    """
    O = np.asarray(ob_vertices, float)
    M = np.asarray(body_vertices, float)
    if contact.type == "vertex-face":
        n = np.asarray(contact.normal, float)
        return n, float(contact.offset - n @ M[contact.moving])
    if contact.type == "face-vertex":
        face = next(f for f in body_facets if f.index == contact.moving)
        n = -face.normal
        return n, float(n @ np.asarray(contact.point, float) + face.offset)
    if contact.type == "edge-edge":
        n = np.asarray(contact.normal, float)
        extra = dict(contact.extra)
        return n, float(n @ (O[extra["edge"][0]] - M[extra["moving_edge"][0]]))
    raise ValueError(f"contact type {contact.type!r} is not a polyhedral contact")
