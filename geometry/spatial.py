"""C-space manifolds of a point or sphere among polyhedra (3-D worlds).

Features are read from each obstacle's own boundary with trimesh: planar
*facets* (coplanar adjacent triangles), *feature edges* between two facets
(convex or concave), and *corner vertices* where three or more facets meet
(convex when all their edges are).  Candidate one-contact patches are

* a facet offset by r along its normal (``face`` contact, plane n.x = d + r),
* a cylinder of radius r around a convex edge between its two facet normals
  (``edge``; for a point the edge segment itself),
* a sphere of radius r around a convex corner over its normal cone (``vertex``;
  for a point the corner itself).

Each patch has an exact 2-D parameter domain (the facet polygon in plane
coordinates; the rectangle (s, phi) of the cylinder; the gnomonic image of the
normal cone, a straight-edged polygon because great circles project to lines).
The part of a patch that is not inside another C-obstacle is
``{f >= 0}``, ``f(X) = dist(X, obstacles) - r`` (-1 inside an obstacle, by
winding number): ``f`` is 0 on the patch and drops below 0 where another
feature comes closer than r.  It is contoured on a grid of the domain
(contourpy) and every contour vertex is moved onto the true boundary by
bisection along its grid line, so vertices are exact to 1e-12 of a cell and the
clip curves (lines, circles, ellipses) are polylines through exact points.

Connected parts of a patch are separate manifolds.  A clipped boundary chain is
labelled by the other feature that attains distance r there; chains of the two
patches with the same pair of contacts form a two-contact curve; where a chain's
label changes there is a three-contact point, refined by Gauss-Newton on the
three constraint functions.  Free-space components are found by flood-filling
a voxel grid of safely-free cells.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import shapely
from shapely.geometry import Point, Polygon, box

from .constraints import constraint_for
from .contacts import Contact
from .manifolds import Manifold, assign_ids
from .mesh3d import closest_on_triangles, winding_numbers
from .polytope import mesh_facets
from .tolerances import MATCH, NEAR, PROBE, SLACK, SOLVE

__all__ = ["SpatialFeatures", "spatial_features", "spatial_cspace", "DEFAULT_CELLS",
           "MAX_CELLS", "feature_contact", "free_components", "free_records", "plane_basis",
           "interior_samples"]

#: Grid cells across the longest side of a patch domain (at least).
DEFAULT_CELLS = 64
#: Face domains get cells of at most r / 8, but never more than this many across.
MAX_CELLS = 256
#: Contoured patch parts smaller than this many grid cells (area) are dropped.
MIN_PART_CELLS = 0.05


def _f(v):
    v = float(v)
    return 0.0 if v == 0 else v


@dataclass
class Facet:
    """A flat face of an obstacle: its coplanar triangles, outward plane
    ``normal . x = offset``, an in-plane frame (``origin``, ``e1``, ``e2``) and
    its outline in that frame; ``contact`` is its face contact.

    Examples
    --------
    >>> import numpy as np, featuregraph as fg
    >>> world = fg.load_world("guarded-corner")            # a table and two walls
    >>> facet = spatial_features(world).facets[0]
    >>> facet.normal.round(12).tolist() in ([1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0],
    ...                                      [0, 0, 1], [0, 0, -1])
    True
    """

    obstacle: int
    index: int              # smallest triangle index of the facet
    tris: list
    normal: np.ndarray
    offset: float
    e1: np.ndarray
    e2: np.ndarray
    origin: np.ndarray
    polygon: Polygon        # in (u, v) plane coordinates
    contact: Contact = None


@dataclass
class FeatureEdge:
    """An edge between two facets that are not coplanar (mesh vertices ``a``,
    ``b`` at ``pa``, ``pb``); ``convex`` when the solid's angle there is below
    pi (a fingertip can rest on it).

    Examples
    --------
    >>> import numpy as np, featuregraph as fg
    >>> world = fg.load_world("guarded-corner")            # a table and two walls
    >>> edge = spatial_features(world).edges[0]
    >>> bool(edge.convex)
    True
    """

    obstacle: int
    index: int
    a: int
    b: int
    pa: np.ndarray
    pb: np.ndarray
    facets: tuple           # (facet i, facet j) positions in the obstacle's facet list
    convex: bool
    contact: Contact = None


@dataclass
class Corner:
    """A mesh vertex where feature edges meet, with its facets and edges;
    ``convex`` when the solid is convex there.

    Examples
    --------
    >>> import numpy as np, featuregraph as fg
    >>> world = fg.load_world("guarded-corner")            # a table and two walls
    >>> len(spatial_features(world).corners)           # 8 per box
    24
    """

    obstacle: int
    vertex: int
    point: np.ndarray
    facets: list
    edges: list
    convex: bool
    contact: Contact = None


@dataclass
class SpatialFeatures:
    """Facets, feature edges and corners of every obstacle, plus lookup tables.

    Examples
    --------
    >>> import numpy as np, featuregraph as fg
    >>> world = fg.load_world("guarded-corner")            # a table and two walls
    >>> feats = spatial_features(world)
    >>> len(feats.facets), len(feats.edges), len(feats.corners)
    (18, 36, 24)
    """

    facets: list = field(default_factory=list)      # all obstacles
    edges: list = field(default_factory=list)
    corners: list = field(default_factory=list)
    tri_A: np.ndarray = None
    tri_B: np.ndarray = None
    tri_C: np.ndarray = None
    tri_facet: np.ndarray = None                    # global facet index per triangle
    tri_obstacle: np.ndarray = None
    tri_verts: np.ndarray = None                    # (M, 3) vertex ids (obstacle-local)
    edge_of: dict = field(default_factory=dict)     # (obstacle, a, b) -> global edge index
    corner_of: dict = field(default_factory=dict)   # (obstacle, v) -> global corner index
    vertex_edge: dict = field(default_factory=dict)  # (obstacle, v) -> global edge index
    meshes: list = field(default_factory=list)
    edge_by_key: dict = field(default_factory=dict)   # contact key -> FeatureEdge
    facet_by_key: dict = field(default_factory=dict)  # contact key -> global facet index
    table_cache: tuple = field(default=None, repr=False, compare=False)

    def feature_table(self):
        """Every triangle's features as numbers: ``(ids, keys)``, ``ids[t, region]``
        the number of :func:`feature_contact` ``(self, t, region)``'s key in
        ``keys`` (sorted, so numbers sort as keys do); made once.

        Examples
        --------
        >>> import featuregraph as fg
        >>> feats = spatial_features(fg.load_world("guarded-corner"))
        >>> ids, keys = feats.feature_table()
        >>> ids.shape, keys[ids[0, 6]] == feature_contact(feats, 0, 6).key
        ((36, 7), True)
        """
        if self.table_cache is None:
            M = len(self.tri_A)
            names = [[feature_contact(self, t, r).key for r in range(7)] for t in range(M)]
            keys = sorted({k for row in names for k in row})
            number = {k: i for i, k in enumerate(keys)}
            ids = np.array([[number[k] for k in row] for row in names], np.int64).reshape(M, 7)
            self.table_cache = (ids, keys)
        return self.table_cache


def plane_basis(n):
    """Two unit vectors that complete the unit normal ``n`` to a right-handed frame.

    Examples
    --------
    >>> e1, e2 = plane_basis(np.array([0.0, 0.0, 1.0]))
    >>> e1.tolist(), e2.tolist()
    ([0.0, 1.0, 0.0], [-1.0, 0.0, 0.0])
    """
    a = np.array([1.0, 0.0, 0.0]) if abs(n[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    e1 = np.cross(n, a)
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(n, e1)
    return e1, e2


def _loops(edges):
    """Chain undirected boundary edges into closed vertex loops."""
    nxt = {}
    for a, b in edges:
        nxt.setdefault(a, []).append(b)
        nxt.setdefault(b, []).append(a)
    seen = set()
    loops = []
    for start in sorted(nxt):
        if start in seen:
            continue
        loop = [start]
        seen.add(start)
        prev, cur = None, start
        while True:
            cands = [x for x in nxt[cur] if x != prev]
            nx_ = cands[0] if cands else None
            if nx_ is None or nx_ == start:
                break
            if nx_ in seen:
                break
            loop.append(nx_)
            seen.add(nx_)
            prev, cur = cur, nx_
        loops.append(loop)
    return loops


def spatial_features(world, progress=None) -> SpatialFeatures:
    """Read facets, feature edges and corners of every obstacle of a 3-D world;
    ``progress(done, total)`` after each obstacle.

    Examples
    --------
    >>> import numpy as np, featuregraph as fg
    >>> world = fg.load_world("guarded-corner")            # a table and two walls
    >>> len(spatial_features(world).tri_A)              # two triangles per box face
    36
    """
    import trimesh
    feats = SpatialFeatures()
    A, B, C, tf, to, tv = [], [], [], [], [], []
    for oi, ob in enumerate(world.obstacles):
        mesh = trimesh.Trimesh(ob.vertices, ob.faces, process=False)
        feats.meshes.append(mesh)
        V, F = mesh.vertices, mesh.faces
        # flat faces: edge-adjacent triangles on one plane within NEAR lengths (trimesh's
        # own facets merge triangles up to 5e-5 world units off the plane, which for
        # small worlds joins faces a C-obstacle keeps apart)
        groups = [list(f.triangles) for f in mesh_facets(V, F, NEAR * world.tol.length)]
        facet_local = np.empty(len(F), int)
        base = len(feats.facets)
        for k, g in enumerate(groups):
            facet_local[g] = k
            n = mesh.face_normals[g[0]].copy()
            d = float(n @ V[F[g[0], 0]])
            # boundary edges of the facet: triangle edges used once inside the facet
            count = {}
            for t in g:
                for i in range(3):
                    e = tuple(sorted((int(F[t, i]), int(F[t, (i + 1) % 3]))))
                    count[e] = count.get(e, 0) + 1
            bedges = [e for e, c in count.items() if c == 1]
            e1, e2 = plane_basis(n)
            origin = V[F[g[0], 0]]
            rings = []
            for loop in _loops(bedges):
                uv = [((V[v] - origin) @ e1, (V[v] - origin) @ e2) for v in loop]
                if len(uv) >= 3:
                    rings.append(uv)
            rings.sort(key=lambda r: -abs(Polygon(r).area))
            poly = Polygon(rings[0], rings[1:]) if rings else Polygon()
            poly = shapely.make_valid(poly) if not poly.is_valid else poly
            fct = Facet(oi, g[0], g, n, d, e1, e2, origin, poly)
            fct.contact = Contact(f"F{oi}.{g[0]}", "face", oi, feature=g[0],
                                  normal=tuple(_f(x) for x in n), offset=d,
                                  extra=(("triangles", tuple(g)),))
            feats.facets.append(fct)
        # feature edges: mesh edges between different facets, merged per facet pair
        pair_edges = {}
        for (t1, t2), (va, vb), cvx in zip(mesh.face_adjacency, mesh.face_adjacency_edges,
                                          mesh.face_adjacency_convex):
            f1, f2 = int(facet_local[t1]), int(facet_local[t2])
            if f1 == f2:
                continue
            key = (min(f1, f2), max(f1, f2))
            pair_edges.setdefault(key, []).append((int(min(va, vb)), int(max(va, vb)),
                                                   bool(cvx)))
        local_edges = []
        for key in sorted(pair_edges):
            segs = pair_edges[key]
            # chain collinear mesh edges into maximal segments
            adj = {}
            for a, b, _ in segs:
                adj.setdefault(a, []).append(b)
                adj.setdefault(b, []).append(a)
            done = set()
            for a, b, cvx in segs:
                if (a, b) in done:
                    continue
                chain = {a, b}
                stack = [a, b]
                while stack:
                    x = stack.pop()
                    for y in adj[x]:
                        e = (min(x, y), max(x, y))
                        done.add(e)
                        if y not in chain:
                            chain.add(y)
                            stack.append(y)
                ends = [v for v in chain if len(adj[v]) == 1] or sorted(chain)[:2]
                ea, eb = sorted(ends)[:2]
                local_edges.append((ea, eb, key, cvx, sorted(chain)))
        local_edges.sort(key=lambda e: (e[0], e[1]))
        ends_of = {}                            # vertex -> this obstacle's edges ending there
        for k, (ea, eb, key, cvx, chain) in enumerate(local_edges):
            gi = len(feats.edges)
            fe = FeatureEdge(oi, k, ea, eb, V[ea].copy(), V[eb].copy(),
                             (base + key[0], base + key[1]), cvx)
            fe.contact = Contact(f"L{oi}.{ea}-{eb}", "edge", oi, feature=k,
                                 extra=(("vertices", (ea, eb)),
                                        ("points", tuple(_f(x) for x in
                                                         np.concatenate([V[ea], V[eb]])))))
            feats.edges.append(fe)
            for v in sorted({ea, eb}):
                ends_of.setdefault(v, []).append(gi)
            for i in range(len(chain)):
                for j in range(len(chain)):
                    feats.edge_of[(oi, min(chain[i], chain[j]), max(chain[i], chain[j]))] = gi
            for v in chain:
                feats.vertex_edge[(oi, v)] = gi
        # corners: vertices where three or more facets meet
        vfacets = {}
        for t in range(len(F)):
            for v in F[t]:
                vfacets.setdefault(int(v), set()).add(base + int(facet_local[t]))
        for v in sorted(vfacets):
            if len(vfacets[v]) < 3:
                continue
            inc = ends_of.get(v, [])
            convex = all(feats.edges[gi].convex for gi in inc)
            cn = Corner(oi, v, V[v].copy(), sorted(vfacets[v]), inc, convex)
            cn.contact = Contact(f"P{oi}.{v}", "vertex", oi, feature=v,
                                 point=tuple(_f(x) for x in V[v]))
            feats.corner_of[(oi, v)] = len(feats.corners)
            feats.corners.append(cn)
        A.append(V[F[:, 0]])
        B.append(V[F[:, 1]])
        C.append(V[F[:, 2]])
        tf.append(base + facet_local)
        to.append(np.full(len(F), oi))
        tv.append(F.copy())
        if progress is not None:
            progress(oi + 1, len(world.obstacles))
    feats.edge_by_key = {e.contact.key: e for e in feats.edges}
    feats.facet_by_key = {f.contact.key: i for i, f in enumerate(feats.facets)}
    feats.tri_A, feats.tri_B, feats.tri_C = np.vstack(A), np.vstack(B), np.vstack(C)
    feats.tri_facet = np.concatenate(tf)
    feats.tri_obstacle = np.concatenate(to)
    feats.tri_verts = np.vstack(tv)
    return feats


class _Field:
    """f(X) = dist(X, obstacles) - r, -1 inside; and the nearest feature."""

    def __init__(self, world, feats, lo=None, hi=None, exclude_facets=()):
        self.world, self.feats = world, feats
        self.exclude_facets = frozenset(exclude_facets)
        self.r = world.moving.radius
        tri = np.stack([feats.tri_A, feats.tri_B, feats.tri_C], 1)
        tlo, thi = tri.min(1), tri.max(1)
        if lo is None:
            self.tri = np.arange(len(tri))
            self.meshes = list(feats.meshes)
        else:
            # only triangles and obstacles that can come within r of the box matter
            m = self.r * 1.01 + world.tol.length
            sel = np.all(tlo <= hi + m, axis=1) & np.all(thi >= lo - m, axis=1)
            if self.exclude_facets:
                sel &= ~np.isin(feats.tri_facet, list(self.exclude_facets))
            self.tri = np.nonzero(sel)[0]
            self.meshes = [mesh for mesh in feats.meshes
                           if np.all(mesh.bounds[0] <= hi + m) and np.all(mesh.bounds[1] >= lo - m)]
        self.A, self.B, self.C = feats.tri_A[self.tri], feats.tri_B[self.tri], feats.tri_C[self.tri]

    def restricted(self, X, exclude_facets=()):
        """The same field, valid for points near the set ``X`` only (faster),
        ignoring the triangles of ``exclude_facets`` (global facet indices)."""
        X = np.atleast_2d(X)
        return _Field(self.world, self.feats, X.min(0), X.max(0), exclude_facets)

    def value(self, X):
        X = np.atleast_2d(X)
        if len(self.tri) == 0:
            f = np.full(len(X), np.inf)
        else:
            d, _ = closest_on_triangles(X, self.A, self.B, self.C)
            f = d.min(axis=1) - self.r
        for mesh in self.meshes:
            inside = winding_numbers(X, mesh.vertices, mesh.faces) > 0.5
            f = np.where(inside, -1.0, f)
        return f

    def nearest_features(self, X, exclude=None, slack=0.0, reach=np.inf):
        """Contacts of the nearest features other than ``exclude``.

        The minimum is taken over the features not excluded, so a point where
        only the excluded (own) features touch still finds the feature that
        comes nearest next (a contour chord cutting a corner of a clipped
        patch lies in free space, where no other feature is at exactly r).

        Parameters
        ----------
        X : array_like, shape (N, 3)
        exclude : set of str, optional
            Contact keys to leave out.
        slack : float
            Features within ``slack`` of the minimum are all returned.
        reach : float
            Only features within ``reach`` of distance ``r`` count.

        Returns
        -------
        list of set of Contact
        """
        X = np.atleast_2d(X)
        if len(self.tri) == 0:
            return [set() for _ in range(len(X))]
        d, region = closest_on_triangles(X, self.A, self.B, self.C)
        out = []
        for i in range(len(X)):
            found, dmin = set(), None
            for t in np.argsort(d[i], kind="stable"):
                if dmin is not None and d[i, t] > dmin + slack:
                    break
                if d[i, t] > self.r + reach:
                    break
                c = self.feature_of(int(self.tri[t]), int(region[i, t]))
                if exclude is not None and c.key in exclude:
                    continue
                dmin = d[i, t] if dmin is None else dmin
                found.add(c)
            out.append(found)
        return out

    def feature_of(self, t, region):
        return feature_contact(self.feats, t, region)


def feature_contact(feats, t, region):
    """The contact feature that holds the closest point of triangle ``t``.

    Parameters
    ----------
    feats : SpatialFeatures
    t : int
        Global triangle index.
    region : int
        Where on the triangle the closest point lies (an index into
        :data:`featuregraph.geometry.mesh3d.REGION_NAMES`).

    Returns
    -------
    Contact
        The facet, feature edge or corner (a triangle edge or vertex inside a
        flat facet or along a straight feature edge belongs to that facet or
        edge).

    Examples
    --------
    >>> import numpy as np, featuregraph as fg
    >>> world = fg.load_world("guarded-corner")            # a table and two walls
    >>> from featuregraph.geometry.mesh3d import closest_on_triangles
    >>> feats = spatial_features(world)
    >>> dist, region = closest_on_triangles(np.array([[0.0, 0.0, 0.01]]), feats.tri_A,
    ...                                     feats.tri_B, feats.tri_C)
    >>> t = int(np.argmin(dist[0]))
    >>> c = feature_contact(feats, t, region[0, t])
    >>> c.type, c.normal
    ('face', (0.0, 0.0, 1.0))
    """
    oi = int(feats.tri_obstacle[t])
    verts = feats.tri_verts[t]
    if region == 6:
        return feats.facets[feats.tri_facet[t]].contact
    if region >= 3:
        i, j = {3: (0, 1), 4: (0, 2), 5: (1, 2)}[region]
        a, b = sorted((int(verts[i]), int(verts[j])))
        gi = feats.edge_of.get((oi, a, b))
        if gi is not None:
            return feats.edges[gi].contact
        return feats.facets[feats.tri_facet[t]].contact
    v = int(verts[region])
    ci = feats.corner_of.get((oi, v))
    if ci is not None:
        return feats.corners[ci].contact
    gi = feats.vertex_edge.get((oi, v))
    if gi is not None:
        return feats.edges[gi].contact
    return feats.facets[feats.tri_facet[t]].contact


# ----------------------------------------------------------------------------- patches

@dataclass
class _Patch:
    contact: Contact
    domain: Polygon
    to3d: object            # (N, 2) -> (N, 3)
    normal3d: object        # (N, 2) -> (N, 3) outward unit normal (into free space)
    kind: str
    radius: float = 0.0
    exclude: frozenset = frozenset()   # facets that cannot clip this patch (convexity)
    probe: float = 0.0                 # point robots: test just off the surface
    own: frozenset = frozenset()       # keys of the patch's own feature and its sub-features

    def probe3d(self, uv):
        """Where the inside test is evaluated: on the patch, or (for a point robot)
        ``probe`` along its free normal."""
        X = self.to3d(uv)
        return X if self.probe == 0 else X + self.probe * self.normal3d(uv)


def _face_patch(fct, r, feats):
    o, e1, e2, n = fct.origin, fct.e1, fct.e2, fct.normal

    def to3d(uv):
        uv = np.atleast_2d(uv)
        return o + uv[:, :1] * e1 + uv[:, 1:2] * e2 + r * n

    def normal3d(uv):
        return np.broadcast_to(n, (len(np.atleast_2d(uv)), 3))

    me = feats.facet_by_key[fct.contact.key]
    excl = set()
    for fe in feats.edges:
        if fe.convex and me in fe.facets:
            excl.update(fe.facets)
    for cn in feats.corners:
        if cn.convex and me in cn.facets:
            excl.update(cn.facets)
    excl.discard(me)
    own = frozenset([e.contact.key for e in feats.edges if me in e.facets] +
                    [c.contact.key for c in feats.corners if me in c.facets])
    return _Patch(fct.contact, fct.polygon, to3d, normal3d, "face", r, frozenset(excl),
                  own=own)


def _edge_patch(fe, r, feats):
    n1 = feats.facets[fe.facets[0]].normal
    n2 = feats.facets[fe.facets[1]].normal
    t = fe.pb - fe.pa
    L = float(np.linalg.norm(t))
    t = t / L
    w = n2 - (n2 @ n1) * n1
    w /= np.linalg.norm(w)
    phi = math.acos(max(-1.0, min(1.0, float(n1 @ n2))))

    # parameters (s, a): s along the edge, a = r * phi arc length round it (metres)
    def normal3d(sp):
        sp = np.atleast_2d(sp)
        ang = sp[:, 1:2] / r
        return np.cos(ang) * n1 + np.sin(ang) * w

    def to3d(sp):
        sp = np.atleast_2d(sp)
        return fe.pa + sp[:, :1] * t + r * normal3d(sp)

    excl = set(fe.facets)
    for v in (fe.a, fe.b):
        ci = feats.corner_of.get((fe.obstacle, v))
        if ci is not None and feats.corners[ci].convex:
            excl.update(feats.corners[ci].facets)
    own = frozenset([feats.facets[f].contact.key for f in fe.facets] +
                    [feats.corners[feats.corner_of[(fe.obstacle, v)]].contact.key
                     for v in (fe.a, fe.b) if (fe.obstacle, v) in feats.corner_of])
    return _Patch(fe.contact, box(0.0, 0.0, L, r * phi), to3d, normal3d, "edge", r,
                  frozenset(excl), own=own)


def _corner_patch(cn, r, feats):
    normals = [feats.facets[f].normal for f in cn.facets]
    m = np.mean(normals, axis=0)
    m /= np.linalg.norm(m)
    e1, e2 = plane_basis(m)
    # gnomonic coordinates scaled by r (metres)
    pts = r * np.array([[(nn @ e1) / (nn @ m), (nn @ e2) / (nn @ m)] for nn in normals])
    dom = shapely.MultiPoint(pts).convex_hull
    if dom.geom_type != "Polygon" or dom.area <= 0:
        return None

    def normal3d(uv):
        uv = np.atleast_2d(uv) / r
        d = m + uv[:, :1] * e1 + uv[:, 1:2] * e2
        return d / np.linalg.norm(d, axis=1)[:, None]

    def to3d(uv):
        return cn.point + r * normal3d(uv)

    own = frozenset([feats.facets[f].contact.key for f in cn.facets] +
                    [feats.edges[g].contact.key for g in cn.edges])
    return _Patch(cn.contact, dom, to3d, normal3d, "vertex", r, frozenset(cn.facets),
                  own=own)


# ----------------------------------------------------------------------------- clipping

def _clip(patch, field, cells, eps):
    """Kept region of a patch domain: polygon(s) with vertices on the true boundary."""
    import contourpy
    minx, miny, maxx, maxy = patch.domain.bounds
    span = max(maxx - minx, maxy - miny)
    h = span / cells
    # at least 8 cells per radius: clip curves have curvature radius >= r
    if field.r > 0:
        h = min(h, max(field.r / 8.0, span / MAX_CELLS))
    pad = 2 * h
    xs = np.arange(minx - pad, maxx + pad + h, h)
    ys = np.arange(miny - pad, maxy + pad + h, h)
    XX, YY = np.meshgrid(xs, ys)
    uv = np.stack([XX.ravel(), YY.ravel()], 1)
    X3 = patch.probe3d(uv)
    field = field.restricted(X3, patch.exclude)
    F = field.value(X3).reshape(XX.shape)
    if np.all(F >= -eps):
        kept = patch.domain
    else:
        gen = contourpy.contour_generator(xs, ys, F, fill_type="OuterOffset")
        polys, offsets = gen.filled(-eps, np.inf)
        rings_all = []
        for pts, offs in zip(polys, offsets):
            rings = [pts[offs[k]:offs[k + 1]] for k in range(len(offs) - 1)]
            rings = [_refine_ring(r_, xs, ys, h, patch, field, eps) for r_ in rings]
            rings_all.append(Polygon(rings[0], rings[1:]))
        kept = shapely.union_all([shapely.make_valid(p) for p in rings_all]) \
            if rings_all else Polygon()
        kept = kept.intersection(patch.domain)
    # a sliver thinner than the grid resolves (a twentieth of a cell's area) is
    # an artefact of contouring, not a place the body can be in contact
    parts = [p for p in shapely.get_parts(kept) if p.geom_type == "Polygon" and
             p.area > MIN_PART_CELLS * h * h and p.area > 1e-8 * patch.domain.area]
    return parts, h, field


def _clip_face_exact(patch, fct, feats, field, cells, tol):
    """Kept region of a point robot's face patch, exactly.

    For a point, the kept part of a facet is the facet polygon less every
    obstacle's cross-section by the plane ``probe`` above it (the plane
    sections of the meshes, polygonised, each face kept when its interior
    point is inside that mesh by winding number; section vertices are snapped
    to a grid of ``tol`` so that the segments of one section close up).  Every
    vertex is exact to ``tol``, so
    corners smaller than any grid cell (a wall ending a millimetre past
    another one) are not rounded away.

    Returns the same ``(parts, h, field)`` as :func:`_clip`; ``h`` is the grid
    cell that would have been used, kept as the scale of later matching.
    """
    import trimesh
    minx, miny, maxx, maxy = patch.domain.bounds
    h = max(maxx - minx, maxy - miny) / cells
    n = fct.normal
    origin = fct.origin + patch.probe * n
    removed = []
    for mesh in feats.meshes:
        heights = (mesh.vertices - origin) @ n
        if heights.min() >= 0 or heights.max() <= 0:
            continue
        segs = trimesh.intersections.mesh_plane(mesh, n, origin)
        if len(segs) == 0:
            continue
        rel = segs - fct.origin
        uv = np.stack([rel @ fct.e1, rel @ fct.e2], -1)
        noded = shapely.union_all(shapely.set_precision(shapely.linestrings(uv), tol))
        for face in shapely.get_parts(shapely.polygonize(shapely.get_parts(noded))):
            rp = np.array(face.representative_point().coords[0])
            X = origin + rp[0] * fct.e1 + rp[1] * fct.e2
            if winding_numbers(X[None, :], mesh.vertices, mesh.faces)[0] > 0.5:
                removed.append(face)
    kept = patch.domain
    if removed:
        kept = shapely.make_valid(kept.difference(shapely.union_all(removed)))
    parts = [p for p in shapely.get_parts(kept) if p.geom_type == "Polygon" and
             p.area > (1e-6 * h) ** 2 and p.area > 1e-8 * patch.domain.area]
    ring = np.asarray(patch.domain.exterior.coords)
    return parts, h, field.restricted(patch.probe3d(ring), patch.exclude)


def _refine_ring(ring, xs, ys, h, patch, field, eps):
    """Move contour vertices (on grid lines) onto f = -eps by bisection."""
    ring = np.array(ring, float)
    gx = (ring[:, 0] - xs[0]) / h
    gy = (ring[:, 1] - ys[0]) / h
    on_x = np.abs(gx - np.round(gx)) < 1e-7     # vertex on a vertical grid line
    on_y = np.abs(gy - np.round(gy)) < 1e-7
    lo = ring.copy()
    hi = ring.copy()
    vert = on_x & ~on_y
    horiz = on_y & ~on_x
    lo[vert, 1] = ys[0] + np.floor(gy[vert]) * h
    hi[vert, 1] = lo[vert, 1] + h
    lo[horiz, 0] = xs[0] + np.floor(gx[horiz]) * h
    hi[horiz, 0] = lo[horiz, 0] + h
    move = vert | horiz
    if not np.any(move):
        return ring
    a, b = lo[move], hi[move]

    def g(uv):
        return field.value(patch.probe3d(uv)) + eps

    fa = g(a)
    fb = g(b)
    ok = (fa >= 0) != (fb >= 0)
    for _ in range(44):
        mid = 0.5 * (a + b)
        fm = g(mid)
        same = (fm >= 0) == (fa >= 0)
        a = np.where(same[:, None], mid, a)
        fa = np.where(same, fm, fa)
        b = np.where(same[:, None], b, mid)
    sel = np.nonzero(move)[0]
    # keep the point on the kept side (f >= -eps)
    best = np.where((fa >= 0)[:, None], a, b)
    ring[sel[ok]] = best[ok]
    return ring


# ----------------------------------------------------------------------------- assembly

def spatial_cspace(world, cells=DEFAULT_CELLS, progress=None):
    """Manifolds and adjacency of a point or sphere among polyhedra.

    The stages, one job each: the contact patches of every feature
    (:func:`_patches`), each clipped to where it is the nearest contact
    (:func:`_clipped_parts`); the parts' boundaries as chains labelled by the
    other contact (:func:`_boundary_chains`), the chains of one contact pair
    joined into two-contact curves (:func:`_curves`) and their label changes
    refined into three-contact points (:func:`_three_contact_points`); the free
    components (:func:`_free_of_parts`); the records with their ids
    (:func:`_records`) and the adjacency (:func:`_adjacency`).

    Parameters
    ----------
    world : World
        A 3-D world.
    cells : int
        Grid cells across the longest side of each patch domain.
    progress : callable, optional
        ``progress(done, total)`` after each patch.

    Returns
    -------
    (list of Manifold, list of (str, str))

    Examples
    --------
    >>> import numpy as np, featuregraph as fg
    >>> world = fg.load_world({
    ...     "format": "featuregraph.world", "version": 1, "name": "table", "dimension": 3,
    ...     "moving": {"shape": "point"},
    ...     "obstacles": [{"name": "table", "box": {"center": [0, 0, -0.01],
    ...                                             "size": [0.2, 0.2, 0.02]}}],
    ...     "start": {"pose": [0, 0, 0.03], "sigma": [0.002, 0.002, 0.002]}, "friction": 0.2,
    ...     "controller": {"type": "generalized-damper", "damping": [20, 20, 20],
    ...                    "cone_half_angle_deg": 3},
    ...     "actions": [{"name": "down", "force": [0, 0, -0.2]}],
    ...     "sensor": {"rate_hz": 1000, "force_sigma": 0.005, "position_sigma": 2e-5}})
    >>> manifolds, adjacency = spatial_cspace(world)
    >>> len(manifolds), sorted({m.dimension for m in manifolds})
    (27, [0, 1, 2, 3])
    """
    feats = spatial_features(world)
    field_ = _Field(world, feats)
    tol = world.tol.length
    parts, local_fields = _clipped_parts(world, feats, field_, _patches(world, feats), cells,
                                         progress)
    chains, transitions = _boundary_chains(world, feats, parts, local_fields)
    curves, curve_of_chain = _curves(chains, parts, tol)
    points, smooth_curve_pairs = _three_contact_points(world, feats, field_, transitions,
                                                       curve_of_chain)
    _snap_curve_ends(curves, points, parts, tol)
    lines, corners0 = ([], []) if world.moving.radius > 0 else \
        _point_robot_features(world, feats, field_, tol)
    points += [[frozenset(contacts), pt, set()] for contacts, pt in corners0]
    comp_of_part, n_free, free_info = _free_of_parts(world, parts, field_)
    recs, at = _records(n_free, free_info, parts, curves, lines, points)
    ids = assign_ids(recs)
    manifolds = [Manifold(ids[i], dim, contacts, geo) for i, (contacts, dim, _, geo)
                 in enumerate(recs)]
    adj = _adjacency(world, feats, ids, at, comp_of_part, parts, curves, lines, points,
                     smooth_curve_pairs)
    manifolds.sort(key=lambda m: (bool(m.contacts), -m.dimension, m.id))
    return manifolds, adj


def _patches(world, feats) -> list:
    """Every feature's contact patch: the faces', and for a sphere the convex
    edges' cylinders and convex corners' spheres (a point robot's faces are
    probed just off them)."""
    r = world.moving.radius
    patches = [_face_patch(f, r, feats) for f in feats.facets]
    if r > 0:
        patches += [_edge_patch(e, r, feats) for e in feats.edges if e.convex]
        patches += [p for p in (_corner_patch(c, r, feats) for c in feats.corners
                                if c.convex) if p is not None]
    else:
        for p in patches:
            p.probe = PROBE * world.tol.length
    return patches


def _clipped_parts(world, feats, field_, patches, cells, progress) -> tuple:
    """``(parts, local_fields)``: each patch clipped to where its contact is
    the nearest, as ``(patch, polygon, cell size)`` parts, and the nearby
    features' field each part was clipped with."""
    tol = world.tol.length
    parts, local_fields = [], []
    for k, patch in enumerate(patches):
        if world.moving.radius == 0 and patch.kind == "face":
            fct = feats.facets[feats.facet_by_key[patch.contact.key]]
            polys, h, local = _clip_face_exact(patch, fct, feats, field_, cells, tol)
        else:
            polys, h, local = _clip(patch, field_, cells, SLACK * tol)
        for poly in polys:
            parts.append((patch, poly, h))
            local_fields.append(local)
        if progress is not None:
            progress(k + 1, len(patches))
    return parts, local_fields


def _boundary_chains(world, feats, parts, local_fields) -> tuple:
    """``(chains, transitions)`` of every part's boundary rings
    (:func:`_ring_chains`)."""
    chains, transitions = [], []
    for pi_, (patch, poly, h) in enumerate(parts):
        for ring in [poly.exterior, *poly.interiors]:
            _ring_chains(world, feats, pi_, parts[pi_], local_fields[pi_], ring, chains,
                         transitions)
    return chains, transitions


def _ring_labels(world, patch, h, local, pts) -> list:
    """The other contact nearest each edge of a ring (``None`` on the patch
    domain's own border); a point robot is labelled from just off its face,
    where the face of the other obstacle, not its edge, is nearest."""
    tol = world.tol.length
    mids = 0.5 * (pts + np.roll(pts, -1, axis=0))
    dom_b = patch.domain.boundary
    on_dom = np.array([dom_b.distance(Point(m)) < 1e-6 * h for m in mids])
    nearest = local.nearest_features(patch.probe3d(mids),
                                     exclude={patch.contact.key} | set(patch.own),
                                     slack=SLACK * tol, reach=2 * h)
    labels = []
    for k in range(len(mids)):
        cands = [] if on_dom[k] else sorted(nearest[k])
        labels.append(cands[0] if cands else None)
    return labels


def _ring_chains(world, feats, pi_, part, local, ring, chains, transitions):
    """One boundary ring of part ``pi_`` split into runs of one label: each
    labelled run a chain ``(part, own contact, other contact, (N, 3) points,
    closed)`` (appended to ``chains``); where the label changes from one
    feature to another, the part's own contact and both labels hold, a
    three-contact point ``(contacts, position, chain a, chain b)`` (appended
    to ``transitions``)."""
    patch, _, h = part
    tol = world.tol.length
    pts = np.asarray(ring.coords)[:-1]
    if len(pts) < 2:
        return
    labels = _ring_labels(world, patch, h, local, pts)
    n = len(labels)
    start = next((k for k in range(n) if labels[k] != labels[k - 1]), None)
    if start is None:
        if labels[0] is not None:
            chains.append((pi_, patch.contact, labels[0],
                           patch.to3d(np.vstack([pts, pts[:1]])), True))
        return
    k = start
    runs = []   # (label, chain index or None, first vertex, last vertex)
    while True:
        lab = labels[k]
        run = [k]
        j = (k + 1) % n
        while labels[j] == lab and j != start:
            run.append(j)
            j = (j + 1) % n
        idx = run + [(run[-1] + 1) % n]
        if lab is not None:
            chains.append((pi_, patch.contact, lab,
                           _project_pair(world, feats, (patch.contact, lab),
                                         patch.to3d(pts[idx]), tol,
                                         local if world.moving.radius > 0 else None), False))
            runs.append((lab, len(chains) - 1, idx[0], idx[-1]))
        else:
            runs.append((None, None, idx[0], idx[-1]))
        k = j
        if k == start:
            break
    for (la, ca, _, _), (lb, cb, startb, _) in zip(runs, runs[1:] + runs[:1]):
        if la is not None and lb is not None and la != lb:
            transitions.append((frozenset([patch.contact, la, lb]),
                                patch.to3d(pts[startb:startb + 1])[0], ca, cb))


def _curves(chains, parts, tol) -> tuple:
    """``(curves, curve_of_chain)``: two-contact curves ``[pair, points, parts,
    closed]`` from the chains of one contact pair that coincide."""
    curves = []
    curve_of_chain = {}
    for ch, (pi_, own, other, pts3, closed) in enumerate(chains):
        pair = frozenset([own, other])
        placed = False
        for ci, cv in enumerate(curves):
            if cv[0] != pair:
                continue
            if _polyline_distance(cv[1], pts3) < 4 * parts[pi_][2] + PROBE * tol:
                cv[2].add(pi_)
                curve_of_chain[ch] = ci
                # the two patches' chains of one curve may be cut differently
                # (a label run broken on one side): keep the longer
                if _arc_length(pts3) > _arc_length(cv[1]):
                    cv[1], cv[3] = pts3, closed
                placed = True
                break
        if not placed:
            curve_of_chain[ch] = len(curves)
            curves.append([pair, pts3, {pi_}, closed])
    return curves, curve_of_chain


def _three_contact_points(world, feats, field_, transitions, curve_of_chain) -> tuple:
    """``(points, smooth_curve_pairs)``: the label transitions refined into
    three-contact points ``[contacts, position, curves]`` (repeats merged),
    and the curve pairs that continue each other smoothly where a
    transition is no such point (a face and its own edge both at ``r``)."""
    r = world.moving.radius
    tol = world.tol.length
    points = [[cset, pos.copy(), {curve_of_chain[ca], curve_of_chain[cb]}]
              for cset, pos, ca, cb in transitions]
    smooth_curve_pairs = []
    genuine = []
    for pt in points:
        if r == 0:
            if _point_robot_meet(feats, pt, tol):
                genuine.append(pt)
            continue
        pt[1] = _solve3(world, feats, sorted(pt[0]), pt[1])
        grads = np.array([_constraint3(world, feats, c, pt[1])[1] for c in pt[0]])
        real = all(abs(_feature_distance(feats, c, pt[1]) - r) < PROBE * tol for c in pt[0]) \
            and field_.value(pt[1])[0] >= -PROBE * tol
        if np.linalg.matrix_rank(grads, tol=1e-6) >= 3 and real and \
                not _has_incident_pair(feats, pt[0]):
            genuine.append(pt)
        else:
            cis = sorted(pt[2])
            smooth_curve_pairs.extend((a, b) for i, a in enumerate(cis) for b in cis[i + 1:])
    merged = []
    for pt in genuine:
        for q in merged:
            if q[0] == pt[0] and np.linalg.norm(q[1] - pt[1]) < MATCH * tol:
                q[2] |= pt[2]
                break
        else:
            merged.append(pt)
    return merged, smooth_curve_pairs


def _point_robot_meet(feats, pt, tol) -> bool:
    """A point robot's transition ``pt`` moved (in place) to the exact meet of
    its contacts; whether that is a real point of two or more contacts.  A
    point touching both faces of a convex edge touches the edge: the meet of
    a plane with that edge is a point of its own."""
    for fe in feats.edges:
        fk = {feats.facets[f].contact for f in fe.facets}
        if fe.convex and fk <= pt[0]:
            pt[0] = (pt[0] - fk) | {fe.contact}
    pt[1] = _meet_point(pt[0], pt[1])
    real = all(_feature_distance(feats, c, pt[1]) < PROBE * tol for c in pt[0])
    return real and len(pt[0]) >= 2


def _free_of_parts(world, parts, field_) -> tuple:
    """``(component of each part, free components, their info)``: the voxel
    flood fill of free space, each part anchored on its free side."""
    r = world.moving.radius
    lo = np.min([ob.vertices.min(0) for ob in world.obstacles], axis=0) - 2 * r - world.tol.margin
    hi = np.max([ob.vertices.max(0) for ob in world.obstacles], axis=0) + 2 * r + world.tol.margin
    anchors = []
    for patch, poly, _ in parts:
        rp = poly.representative_point()
        uv = np.array([[rp.x, rp.y]])
        anchors.append((patch.to3d(uv)[0], patch.normal3d(uv)[0]))
    return free_components(lambda X, reach: field_.value(X), lo, hi, anchors)


def _part_geometry(patch, poly, X) -> dict:
    """A part's record geometry: area, representative point, interior samples
    and its boundary (a face's whole, a curved patch's thinned to about 48)."""
    ring = np.asarray(poly.exterior.coords)
    step = 1 if patch.kind == "face" else max(1, len(ring) // 48)
    geo = {"type": f"{patch.kind}-patch",
           "area": float(_patch_area(patch, poly)),
           "representative_point": [float(v) for v in X],
           "samples": [[float(v) for v in p] for p in patch.to3d(interior_samples(poly))],
           "boundary": [[float(v) for v in p] for p in patch.to3d(ring[::step])]}
    if patch.kind == "face" and poly.interiors:
        geo["holes"] = [[[float(v) for v in p] for p in patch.to3d(np.asarray(h.coords))]
                        for h in poly.interiors]
    return geo


def _records(n_free, free_info, parts, curves, lines, points) -> tuple:
    """``(records, at)``: the manifold records (free components, parts,
    curves, a point robot's lines, points) and, per group, each one's record
    index (``at["part"]``, ``at["curve"]``, ``at["line"]``, ``at["point"]``)."""
    recs = free_records(n_free, free_info)
    at = {"part": [], "curve": [], "line": [], "point": []}
    for patch, poly, _ in parts:
        rp = poly.representative_point()
        X = patch.to3d(np.array([[rp.x, rp.y]]))[0]
        at["part"].append(len(recs))
        recs.append(((patch.contact,), 2, (tuple(np.round(X, 12)),),
                     _part_geometry(patch, poly, X)))
    for pair, pts3, pset, closed in curves:
        step = max(1, len(pts3) // 32)
        geo = {"type": "curve", "closed": bool(closed),
               "points": [[float(v) for v in p] for p in pts3[::step]] +
               ([] if (len(pts3) - 1) % step == 0 else [[float(v) for v in pts3[-1]]])}
        at["curve"].append(len(recs))
        recs.append((tuple(sorted(pair)), 1, (tuple(np.round(pts3[len(pts3) // 2], 12)),),
                     geo))
    for contacts, (a, b), _ in lines:
        at["line"].append(len(recs))
        recs.append((contacts, 1, (tuple(np.round(0.5 * (a + b), 12)),),
                     {"type": "segment", "start": [float(v) for v in a],
                      "end": [float(v) for v in b]}))
    for cset, pt, _ in points:
        at["point"].append(len(recs))
        recs.append((tuple(sorted(cset)), 0, (tuple(np.round(pt, 12)),),
                     {"type": "point", "point": [float(v) for v in pt]}))
    return recs, at


def _adjacency(world, feats, ids, at, comp_of_part, parts, curves, lines, points,
               smooth_curve_pairs) -> list:
    """The sorted id pairs of adjacent manifolds: parts and their free
    component, curves and the parts they bound, points and their curves,
    smooth curve and patch junctions, a point robot's lines and corners."""
    tol = world.tol.length
    adj = set()

    def link(i, j):
        a, b = ids[i], ids[j]
        if a != b:
            adj.add((a, b) if a < b else (b, a))

    part_rec, curve_rec, line_rec, point_rec = at["part"], at["curve"], at["line"], at["point"]
    for pi_ in range(len(parts)):
        link(part_rec[pi_], comp_of_part[pi_])
    for ci, (pair, pts3, pset, closed) in enumerate(curves):
        for pi_ in pset:
            link(curve_rec[ci], part_rec[pi_])
        # the patch of each contact of the pair that the curve bounds
        for pj, (patch, poly, h) in enumerate(parts):
            if patch.contact in pair and pj not in pset:
                X = patch.to3d(np.asarray(poly.exterior.coords))
                if _polyline_distance(X, pts3) < PROBE * tol + 4 * h:
                    link(curve_rec[ci], part_rec[pj])
    for k, (cset, pt, cis) in enumerate(points):
        for ci in cis:
            link(point_rec[k], curve_rec[ci])
    for a, b in smooth_curve_pairs:
        link(curve_rec[a], curve_rec[b])
    # point robots: edges and concave edges bound the faces they belong to; corners
    # end the edges and curves that meet there
    for li, (contacts, (a, b), face_keys) in enumerate(lines):
        seg = np.array([a, 0.5 * (a + b), b])
        for pj, (patch, poly, h) in enumerate(parts):
            if patch.contact.key in face_keys:
                X = patch.to3d(np.asarray(poly.exterior.coords))
                if _polyline_distance(seg, X) < PROBE * tol + 2 * h:
                    link(line_rec[li], part_rec[pj])
        for k, (cset, pt, _) in enumerate(points):
            if min(np.linalg.norm(pt - a), np.linalg.norm(pt - b)) < PROBE * tol:
                link(line_rec[li], point_rec[k])
    if world.moving.radius == 0:
        for k, (cset, pt, _) in enumerate(points):
            for ci, (pair, pts3, pset, closed) in enumerate(curves):
                if min(np.linalg.norm(pts3[0] - pt), np.linalg.norm(pts3[-1] - pt)) < \
                        PROBE * tol + 4 * max(parts[q][2] for q in pset):
                    link(point_rec[k], curve_rec[ci])
    # smooth junctions between patches (a face and the cylinder of its edge, ...)
    for pa in range(len(parts)):
        for pb in range(pa + 1, len(parts)):
            if parts[pa][0].kind != parts[pb][0].kind and \
                    _smooth_neighbours(parts[pa], parts[pb], feats, tol):
                link(part_rec[pa], part_rec[pb])
    return sorted(adj)


def _snap_curve_ends(curves, points, parts, tol):
    """End each two-contact curve exactly at the three-contact points it meets.

    A clip chain ends at the contour vertex where its label changes, which
    lies on the next feature's surface, not on the point where all three
    constraints hold.  Each end of an open curve is replaced (in place) by
    the nearest three-contact point that holds the curve's two contacts,
    when that point is within a few cells and nearer this end than the other.
    """
    for pair, P, pset, closed in curves:
        if closed or not points:
            continue
        reach = 4 * max(parts[q][2] for q in pset) + PROBE * tol
        cands = [pos for cset, pos, _ in points if pair <= cset]
        for end, other in ((0, -1), (-1, 0)):
            if not cands:
                break
            dist = [np.linalg.norm(P[end] - pos) for pos in cands]
            k = int(np.argmin(dist))
            if dist[k] < reach and dist[k] <= np.linalg.norm(P[other] - cands[k]):
                P[end] = cands[k]


def _point_robot_features(world, feats, field_, tol, samples=256):
    """Point robot: kept pieces of edges (1-D) and corners (0-D).

    A convex edge is a one-contact manifold, a concave edge the two-contact line
    of its two faces; a convex corner a one-contact point, a corner whose edges
    are all concave the point of all its faces.  A piece is kept where a probe
    just off the surface, along the bisector of the face normals, is outside
    every obstacle; its ends are found by bisection.
    """
    delta = PROBE * tol
    lines = []
    for fe in feats.edges:
        n1 = feats.facets[fe.facets[0]].normal
        n2 = feats.facets[fe.facets[1]].normal
        bis = n1 + n2
        bis /= np.linalg.norm(bis)
        d = fe.pb - fe.pa

        def inside(t):
            return field_.value(fe.pa + np.outer(t, d) + delta * bis) < 0

        ts = np.linspace(0.0, 1.0, samples + 1)
        ins = inside(ts)
        face_keys = {feats.facets[fe.facets[0]].contact.key,
                     feats.facets[fe.facets[1]].contact.key}
        contacts = (fe.contact,) if fe.convex else tuple(sorted(
            [feats.facets[fe.facets[0]].contact, feats.facets[fe.facets[1]].contact]))
        k = 0
        while k <= samples:
            if ins[k]:
                k += 1
                continue
            j = k
            while j + 1 <= samples and not ins[j + 1]:
                j += 1
            lo = ts[k] if k == 0 else _bisect_t(inside, ts[k - 1], ts[k])
            hi = ts[j] if j == samples else _bisect_t(inside, ts[j + 1], ts[j])
            if (hi - lo) * np.linalg.norm(d) > SLACK * tol:
                lines.append((contacts, (fe.pa + lo * d, fe.pa + hi * d), face_keys))
            k = j + 1
    corners = []
    for cn in feats.corners:
        inc = [feats.edges[g] for g in cn.edges]
        if not (cn.convex or all(not e.convex for e in inc)):
            continue
        nsum = np.sum([feats.facets[f].normal for f in cn.facets], axis=0)
        nsum /= np.linalg.norm(nsum)
        if field_.value(cn.point + delta * nsum)[0] < 0:
            continue
        contacts = (cn.contact,) if cn.convex else tuple(sorted(
            feats.facets[f].contact for f in cn.facets))
        corners.append((contacts, cn.point.copy()))
    return lines, corners


def _bisect_t(inside, t_in, t_out, iters=50):
    """Parameter of the boundary between an inside and an outside sample."""
    a, b = float(t_in), float(t_out)
    for _ in range(iters):
        m = 0.5 * (a + b)
        if bool(inside(np.array([m]))[0]):
            a = m
        else:
            b = m
    return b


def _patch_area(patch, poly):
    """Surface area of a part.

    Face and edge parameters are isometric (plane coordinates; length along
    the edge and arc length round it), so the area is the domain's.  A corner
    patch uses the gnomonic Jacobian ``(1 + |u/r|^2)^(-3/2)`` integrated with
    a 3-point rule on a fine triangulation of the domain.
    """
    if patch.kind in ("face", "edge"):
        return float(poly.area)

    def solid_angle(ring):
        P = patch.normal3d(np.asarray(ring.coords)[:-1])
        p0 = P[0]
        total = 0.0
        for a, b in zip(P[1:-1], P[2:]):
            num = p0 @ np.cross(a, b)
            den = 1.0 + p0 @ a + a @ b + b @ p0
            total += 2.0 * math.atan2(num, den)
        return abs(total)

    omega = solid_angle(poly.exterior) - sum(solid_angle(h) for h in poly.interiors)
    return patch.radius ** 2 * omega


def interior_samples(poly, k=9):
    """Up to ``k`` points well inside a polygon (deterministic grid).

    Examples
    --------
    >>> len(interior_samples(box(0.0, 0.0, 1.0, 1.0)))
    9
    """
    inner = poly.buffer(-0.05 * math.sqrt(poly.area)) if poly.area > 0 else poly
    if inner.is_empty:
        inner = poly
    minx, miny, maxx, maxy = inner.bounds
    out = [np.array(poly.representative_point().coords[0])]
    for x in np.linspace(minx, maxx, 5)[1:-1]:
        for y in np.linspace(miny, maxy, 5)[1:-1]:
            if inner.contains(Point(x, y)):
                out.append(np.array([x, y]))
    return np.array(out[:k])


def _arc_length(P):
    """Length of a 3-D polyline."""
    return float(np.sum(np.linalg.norm(np.diff(P, axis=0), axis=1)))


def _polyline_distance(P, Q):
    """How far apart two 3-D polylines are: the larger of the two one-sided minimum
    vertex distances (0 when they share vertices; small when they run together)."""
    da = min(np.min(np.linalg.norm(Q - p, axis=1)) for p in P[:: max(1, len(P) // 8)])
    db = min(np.min(np.linalg.norm(P - q, axis=1)) for q in Q[:: max(1, len(Q) // 8)])
    return max(da, db)


def _smooth_neighbours(pa, pb, feats, tol):
    """A face or corner patch and an edge cylinder of that face/corner that meet."""
    (p1, poly1, h1), (p2, poly2, h2) = pa, pb
    c1, c2 = p1.contact, p2.contact
    keys = {c1.type: c1, c2.type: c2}
    if "edge" not in keys:
        return False
    edge = feats.edge_by_key[keys["edge"].key]
    other = keys.get("face") or keys.get("vertex")
    if other is None:
        return False
    if other.type == "face":
        fidx = feats.facet_by_key[other.key]
        if fidx not in edge.facets:
            return False
    else:
        if other.key not in (f"P{edge.obstacle}.{edge.a}", f"P{edge.obstacle}.{edge.b}"):
            return False
    X1 = p1.to3d(np.asarray(poly1.exterior.coords))
    X2 = p2.to3d(np.asarray(poly2.exterior.coords))
    d = np.min(np.linalg.norm(X1[:, None, :] - X2[None, ::max(1, len(X2) // 64), :], axis=2))
    return d < PROBE * tol + 2 * max(h1, h2)


def _constraint3(world, feats, contact, X):
    """Value and gradient of a contact's constraint (:func:`.constraints.constraint_for`);
    the gradient NaN where it is not defined (on an edge's line, at a corner)."""
    con = constraint_for(world, contact)
    grad = con.cotangent(X)
    if not np.any(grad):
        return -world.moving.radius, np.full(3, np.nan)
    return con.value(X), grad


def _meet_point(contacts, X0):
    """Least-squares meet of planes (faces), lines (edges) and points (corners)
    nearest X0: the exact multi-contact point of a point robot."""
    rows, rhs = [], []
    for c in contacts:
        if c.type == "face":
            rows.append(np.asarray(c.normal))
            rhs.append(c.offset)
        elif c.type == "edge":
            pa, pb = np.asarray(dict(c.extra)["points"]).reshape(2, 3)
            t = (pb - pa) / np.linalg.norm(pb - pa)
            for e in plane_basis(t):
                rows.append(e)
                rhs.append(e @ pa)
        else:
            for e in np.eye(3):
                rows.append(e)
                rhs.append(e @ np.asarray(c.point))
    A, b = np.array(rows), np.array(rhs)
    # minimum-norm correction from X0 (the meet may be a line if under-determined)
    step = np.linalg.pinv(A) @ (b - A @ X0)
    return X0 + step


def _has_incident_pair(feats, contacts):
    """Whether two of the contacts are a feature and one of its own sub-features
    (a face and its edge or corner, an edge and its end corner).  Touching both
    means touching the larger one at its boundary: the curves there continue each
    other smoothly and there is no three-contact point."""
    keys = {c.key for c in contacts}
    for fe in feats.edges:
        if fe.contact.key in keys:
            if any(feats.facets[f].contact.key in keys for f in fe.facets):
                return True
            if any(f"P{fe.obstacle}.{v}" in keys for v in (fe.a, fe.b)):
                return True
    for cn in feats.corners:
        if cn.contact.key in keys and any(feats.facets[f].contact.key in keys
                                          for f in cn.facets):
            return True
    touched_edges = [fe for fe in feats.edges if fe.contact.key in keys]
    for i, e1 in enumerate(touched_edges):
        for e2 in touched_edges[i + 1:]:
            if e1.obstacle == e2.obstacle and {e1.a, e1.b} & {e2.a, e2.b}:
                return True   # two edges of one corner: touched at that corner
    for fe in feats.edges:
        if fe.convex and all(feats.facets[f].contact.key in keys for f in fe.facets):
            return True       # two faces of one convex edge: touched at that edge
    return False


def _feature_distance(feats, contact, X):
    """Exact distance from X to the contact's feature itself (facet polygon,
    edge segment or corner point), not to its infinite plane or line."""
    if contact.type == "vertex":
        return float(np.linalg.norm(X - np.asarray(contact.point)))
    if contact.type == "edge":
        pa, pb = np.asarray(dict(contact.extra)["points"]).reshape(2, 3)
        d = pb - pa
        t = np.clip((X - pa) @ d / (d @ d), 0.0, 1.0)
        return float(np.linalg.norm(pa + t * d - X))
    fct = feats.facets[feats.facet_by_key[contact.key]]
    rel = X - fct.origin
    h = float(rel @ fct.normal)
    uv = Point(rel @ fct.e1, rel @ fct.e2)
    inplane = fct.polygon.distance(uv)
    return math.hypot(h, inplane)


def _project_pair(world, feats, contacts, P, tol, field=None):
    """Move curve points onto both contacts' constraints (min-norm Gauss-Newton).

    The contoured points satisfy the patch's own constraint exactly and the
    other to within the contour level (and, for a point robot, the probe
    offset); this makes both exact.  Edges and corners are skipped for a point
    robot, whose distance to them is not differentiable on the curve.
    """
    if world.moving.radius == 0 and any(c.type != "face" for c in contacts):
        return P
    out = np.array(P, float)
    for k in range(len(out)):
        X = out[k].copy()
        for _ in range(6):
            vals, grads = zip(*(_constraint3(world, feats, c, X) for c in contacts))
            J = np.array(grads)
            if not np.all(np.isfinite(J)):
                break
            step = np.linalg.pinv(J) @ (-np.array(vals))
            X = X + step
            if np.linalg.norm(step) < world.tol.newton_step:
                break
        # a correction larger than the contour's own error means the label is
        # ambiguous there (a face giving way to its own edge): keep the point
        if np.all(np.isfinite(X)) and np.linalg.norm(X - out[k]) < NEAR * tol and \
                (field is None or field.value(X)[0] >= -SOLVE * tol):
            out[k] = X
    return out


def _solve3(world, feats, contacts, X0):
    """Gauss-Newton on the contacts' constraint functions from X0 (kept if it fails)."""
    X = np.array(X0, float)
    for _ in range(30):
        vals, grads = zip(*(_constraint3(world, feats, c, X) for c in contacts))
        J = np.array(grads)
        if not (np.all(np.isfinite(J)) and np.all(np.isfinite(vals))):
            return np.array(X0, float)
        step, *_ = np.linalg.lstsq(J, -np.array(vals), rcond=None)
        if np.linalg.norm(step) > 0.1 * world.scale:
            return np.array(X0, float)
        X = X + step
        if np.linalg.norm(step) < world.tol.newton_step:
            break
    return X


def free_records(n_free, info):
    """``(contacts, dimension, sort key, geometry)`` records of the free
    components that :func:`free_components` found (``free#0`` unbounded).

    Examples
    --------
    >>> [r[3] for r in free_records(2, {1: [0.0, 0.0, 1.0]})]
    [{'type': 'region', 'bounded': False}, {'type': 'region', 'bounded': True, 'representative_point': [0.0, 0.0, 1.0]}]
    """
    recs = []
    for k in range(n_free):
        geo = {"type": "region", "bounded": k != 0}
        if k != 0:
            geo["representative_point"] = [float(v) for v in info[k]]
        recs.append(((), 3, (0 if k == 0 else 1, k), geo))
    return recs


def free_components(value, lo, hi, anchors, target_cells=48):
    """Label free space by flood fill of safely-free voxels; map anchors to labels.

    Parameters
    ----------
    value : callable
        ``value(X (N, 3), reach) -> (N,)``: the distance to the obstacles less
        the body's radius (negative inside), exact up to ``reach`` (beyond it,
        any number above ``reach``).
    lo, hi : array_like, shape (3,)
        A box holding every obstacle with room around it.
    anchors : list of (point, normal)
        A point on each boundary part and its normal into free space.
    target_cells : int
        Voxels across the box's longest side.

    Returns
    -------
    comp_of_part : list of int
        Record index of the free component on each anchor's free side (0 = unbounded).
    n_free : int
    info : dict
        Representative points of bounded components.

    Examples
    --------
    >>> import numpy as np
    >>> ball = lambda X, reach: np.linalg.norm(X, axis=1) - 1.0   # free outside the unit ball
    >>> free_components(ball, [-2, -2, -2], [2, 2, 2], [(np.array([1.0, 0, 0]),
    ...                                                 np.array([1.0, 0, 0]))])[:2]
    ([0], 1)
    """
    from scipy import ndimage
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    h = float(np.max(hi - lo)) / target_cells
    axes = [np.arange(lo[k] + h / 2, hi[k], h) for k in range(3)]
    G = np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 3)
    reach = h * math.sqrt(3) / 2
    f = value(G, reach).reshape(len(axes[0]), len(axes[1]), len(axes[2]))
    free = f > reach
    labels, n = ndimage.label(free)
    border = set(np.unique(np.concatenate([labels[0].ravel(), labels[-1].ravel(),
                                           labels[:, 0].ravel(), labels[:, -1].ravel(),
                                           labels[:, :, 0].ravel(),
                                           labels[:, :, -1].ravel()]))) - {0}
    order = {}
    for lab in sorted(border):
        order[lab] = 0
    k = 1
    info = {}
    for lab in range(1, n + 1):
        if lab not in order:
            order[lab] = k
            idx = np.argwhere(labels == lab)[0]
            info[k] = [axes[d][idx[d]] for d in range(3)]
            k += 1
    comp = []
    for P, nrm in anchors:
        X = np.asarray(P, float) + 1.5 * h * np.asarray(nrm, float)
        idx = np.clip(np.round((X - lo - h / 2) / h).astype(int), 0,
                      np.array(labels.shape) - 1)
        best = 0
        sl = tuple(slice(max(0, i - 2), i + 3) for i in idx)
        cand = labels[sl]
        vals = cand[cand > 0]
        if len(vals):
            best = order[int(np.bincount(vals).argmax())]
        comp.append(best)
    # a component that bounds no patch is an artefact of the voxel size (a
    # passage narrower than a cell): drop it and renumber
    used = sorted(set(comp) | {0})
    renum = {old: new for new, old in enumerate(used)}
    info = {renum[c]: info[c] for c in used if c in info}
    return [renum[c] for c in comp], len(used), info
