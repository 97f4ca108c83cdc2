"""Exact boundary strata of a union of convex polytopes (a point among C-obstacles).

A convex body translating among convex obstacles is a point among their
C-obstacles ``K_i = O_i (+) (-M)`` (:mod:`.polytope`), each a convex polytope
``{x : n_f . x <= d_f}``.  The boundary of their union is a polyhedral surface,
and this module cuts it into the contact manifolds of thesis §4.2 exactly, with
no grid and no probing, so that obstacles that are *flush* (the tops of a
ring of blocks round a hole, a block standing on a base with its sides in
line) come out right:

* **Planes.**  Facets of all the ``K_i`` on one plane with one outward normal
  (within ``SLACK`` lengths) are one plane of the boundary.
* **Faces** (2-D).  On a plane, the boundary is the union of its facets less
  every other polytope's part on the free side: the cross-section of a ``K_j``
  that crosses the plane, or the face of one that stands on it.  That region is
  cut into the cells of the facets' overlay: each cell is covered by one set of
  facets, and its contacts are theirs (a cube on two flush blocks touches
  both).  Cells of one plane that share a border (a *seam*) are adjacent; the
  seam is no manifold of its own, because the surface does not bend there and
  no contact can push across it that the cells' own do not.
* **Creases** (1-D).  Where two non-parallel planes' faces both reach their
  common line, the surface bends: a convex edge of one ``K_i`` or the concave
  meet of two.  A crease is cut where a polytope starts or stops touching its
  line; each piece's contacts are those of every facet, of every polytope,
  that holds its midpoint (a C-edge holds its two faces' contacts, as in
  :mod:`.kinds.spatial_polyhedron`).  Pieces of one line that meet end to end
  are adjacent.
* **Corners** (0-D).  Where creases of different directions meet: the exact
  meet of their planes, with the contacts of every facet through it.
* **Free space**: voxel flood fill (:func:`.spatial.free_components`).

Cells thinner and creases shorter than the probe length (``Tolerances.probe``, the smallest
feature a world may have) are rounding, and dropped; crease ends are moved
along their line onto the plane that ends them, and ends within ``SOLVE``
lengths are one point.

A non-convex obstacle comes as one piece per triangle
(:func:`.polytope.piece_c_obstacles`): facets marked ``inner`` there bound a
piece but never the union (they neither cover a plane nor hold a point), and
``filled`` drops a face cell where the body would be wholly inside such an
obstacle, a region no piece covers.  Pieces of one flat face give the same
contacts, so their cells and crease pieces are merged by contact set.

Every stratum's contact set is *exact membership*: the facets that hold its
points, the same test python-fcl makes of the body against each obstacle.
Faces are polygons in plane coordinates rounded to the coincidence tolerance
(``grid``), creases and corners are the planes' exact meets.
"""

from __future__ import annotations

import functools

from dataclasses import dataclass

import numpy as np
import shapely
from shapely.geometry import LineString, Point

from .manifolds import Manifold, assign_ids
from .mesh3d import closest_on_triangles
from .spatial import free_components, free_records, interior_samples, plane_basis
from .tolerances import ANGLE_TOL, SLACK, SOLVE

__all__ = ["union_cspace"]

#: Facet-by-point entries per block when polytopes are tested against a point set.
MEET_BLOCK = 1 << 22
#: Contact-set unions kept while cells are merged (each may hold thousands of keys).
SAME_CACHE = 1024


@dataclass
class _Polytope:
    """One convex C-obstacle as half-spaces, with its facets' contacts."""

    vertices: np.ndarray
    triangles: np.ndarray
    normals: np.ndarray         # (F, 3) outward
    offsets: np.ndarray         # (F,)
    facet_vertices: list        # per facet: vertex ids
    contacts: list              # per facet: tuple of Contact
    edges: np.ndarray           # (E, 2) triangle edges
    inner: frozenset            # facets never on the boundary (a non-convex obstacle's piece)
    lo: np.ndarray              # the bounding box
    hi: np.ndarray

    @classmethod
    def of(cls, co):
        tris = np.asarray(co.triangles, int)
        edges = np.unique(np.sort(np.vstack([tris[:, [0, 1]], tris[:, [1, 2]],
                                             tris[:, [0, 2]]]), axis=1), axis=0)
        V = np.asarray(co.vertices, float)
        return cls(V, tris,
                   np.array([f.normal for f, _ in co.facets], float),
                   np.array([f.offset for f, _ in co.facets], float),
                   [list(f.vertices) for f, _ in co.facets],
                   [tuple(c) for _, c in co.facets], edges, frozenset(co.inner),
                   V.min(axis=0), V.max(axis=0))

    def holds(self, X, tau):
        """The boundary facets whose planes hold ``X``, if ``X`` is in the polytope."""
        h = self.normals @ X - self.offsets
        if np.max(h) > tau:
            return []
        return [int(j) for j in np.flatnonzero(np.abs(h) <= tau) if j not in self.inner]

    def line_interval(self, X0, t, tau):
        """``(lo, hi)`` of the parameters ``s`` with ``X0 + s t`` in the polytope, or None.

        A facet parallel to the line holds it within ``tau``; a facet that
        crosses the line bounds the interval where it crosses, with no slack: a
        facet at a grazing angle ``a`` to the line would otherwise stretch the
        interval by ``tau / sin a`` (6 um at the 2.8 degrees of a 64-gon's
        facets and a float32 mesh's ``tau``), past the corner where it ends."""
        A = self.normals @ t
        b = self.offsets - self.normals @ X0
        flat = np.abs(A) <= ANGLE_TOL
        if np.any(b[flat] < -tau):
            return None
        up, down = (A > 0) & ~flat, (A < 0) & ~flat
        hi = float(np.min(b[up] / A[up])) if np.any(up) else np.inf
        lo = float(np.max(b[down] / A[down])) if np.any(down) else -np.inf
        return (lo, hi) if lo <= hi else None

    def section(self, normal, offset, tau):
        """Points of the polytope on the plane ``normal . x = offset`` that bound
        its part on the plane's free side: its cross-section if it crosses the
        plane, its face on the plane if it stands on it; ``None`` if it lies below."""
        h = self.vertices @ normal - offset
        if np.max(h) <= tau:
            return None
        on = self.vertices[np.abs(h) <= tau]
        if np.min(h) >= -tau:
            return on
        a, b = self.edges[:, 0], self.edges[:, 1]
        cross = ((h[a] < -tau) & (h[b] > tau)) | ((h[b] < -tau) & (h[a] > tau))
        a, b = a[cross], b[cross]
        w = (h[a] / (h[a] - h[b]))[:, None]
        return np.vstack([on, self.vertices[a] + w * (self.vertices[b] - self.vertices[a])])


class _Polytopes(list):
    """The C-obstacles as a list, with their bounding boxes and facet planes
    stacked so that the ones that can meet a point set are found in a few
    array operations, not one Python test per polytope."""

    def __init__(self, polys):
        super().__init__(polys)
        self.lo = np.array([P.lo for P in polys], float).reshape(-1, 3)
        self.hi = np.array([P.hi for P in polys], float).reshape(-1, 3)
        counts = np.array([len(P.offsets) for P in polys], int)
        self.first = np.concatenate([[0], np.cumsum(counts)[:-1]]).astype(int)
        self.count = counts
        self.normals = np.vstack([P.normals for P in polys]) if polys else np.zeros((0, 3))
        self.offsets = np.concatenate([P.offsets for P in polys]) if polys else np.zeros(0)
        self.vertex_first, self.vertex_count, self.vertices = _stacked(
            [P.vertices for P in polys], 3)
        self.edge_first, self.edge_count, self.edges = _stacked(
            [P.edges + f for P, f in zip(polys, self.vertex_first)], 2)
        # the boxes' shadows on the two widest axes, in an R-tree
        spread = np.ptp(np.vstack([self.lo, self.hi]), axis=0) if len(polys) else np.ones(3)
        self.axes = np.sort(np.argsort(spread, kind="stable")[-2:])
        a, b = self.axes
        self.tree = shapely.STRtree(shapely.box(self.lo[:, a], self.lo[:, b],
                                                self.hi[:, a], self.hi[:, b]))

    def rows(self, ks, first, count):
        """The stacked rows of the polytopes ``ks`` and, per row, its place in ``ks``."""
        counts = count[ks]
        rows = np.repeat(first[ks] - (np.cumsum(counts) - counts), counts) + \
            np.arange(int(counts.sum()))
        return rows, np.repeat(np.arange(len(ks)), counts)

    def near(self, lo, hi):
        """Indices (ascending) of the polytopes whose boxes meet the box ``[lo, hi]``."""
        a, b = self.axes
        ks = np.sort(self.tree.query(shapely.box(lo[a], lo[b], hi[a], hi[b])))
        return ks[np.all(self.lo[ks] <= hi, axis=1) & np.all(self.hi[ks] >= lo, axis=1)]

    def meeting(self, points, tau):
        """Indices of the polytopes that may meet the convex hull of ``points``:
        those whose boxes meet its box and none of whose facet planes has every
        point more than ``tau`` outside (such a plane separates them)."""
        points = np.atleast_2d(points)
        ks = self.near(points.min(axis=0) - tau, points.max(axis=0) + tau)
        if len(ks) == 0:
            return ks
        if 4 * len(ks) < len(self):                  # a few: their facets only
            rows, owner = self.rows(ks, self.first, self.count)
        else:                                         # most: every facet, no gathering
            rows, owner = slice(None), None
        normals, offsets = self.normals[rows], self.offsets[rows]
        lowest = np.full(len(offsets), np.inf)
        step = max(1, MEET_BLOCK // max(len(offsets), 1))
        for s in range(0, len(points), step):
            P = points[s:s + step]
            lowest = np.minimum(lowest, np.min(normals @ P.T - offsets[:, None], axis=1))
        if owner is None:
            separated = np.logical_or.reduceat(lowest > tau, self.first)
            return ks[~separated[ks]]
        separated = np.zeros(len(ks), bool)
        separated[owner[lowest > tau]] = True
        return ks[~separated]

    def sections(self, ks, normal, offset, tau):
        """:meth:`_Polytope.section` of each polytope ``ks`` at once: a list of
        point arrays (``None`` where it lies below the plane), each in the
        order the single-polytope call gives."""
        vrows, vowner = self.rows(ks, self.vertex_first, self.vertex_count)
        h = np.full(len(self.vertices), np.nan)
        h[vrows] = self.vertices[vrows] @ normal - offset
        top = np.full(len(ks), -np.inf)
        low = np.full(len(ks), np.inf)
        np.maximum.at(top, vowner, h[vrows])
        np.minimum.at(low, vowner, h[vrows])
        on = vrows[np.abs(h[vrows]) <= tau]
        erows, eowner = self.rows(ks, self.edge_first, self.edge_count)
        a, b = self.edges[erows, 0], self.edges[erows, 1]
        cross = ((h[a] < -tau) & (h[b] > tau)) | ((h[b] < -tau) & (h[a] > tau))
        cross &= low[eowner] < -tau
        a, b, eowner = a[cross], b[cross], eowner[cross]
        w = (h[a] / (h[a] - h[b]))[:, None]
        V = self.vertices
        X = np.vstack([V[on], V[a] + w * (V[b] - V[a])])
        owner = np.concatenate([vowner[np.abs(h[vrows]) <= tau], eowner])
        order = np.argsort(owner, kind="stable")
        split = np.searchsorted(owner[order], np.arange(len(ks) + 1))
        return [X[order[split[i]:split[i + 1]]] if top[i] > tau else None
                for i in range(len(ks))]


def _stacked(arrays, width):
    """``(first, count, stacked)`` of a list of row arrays."""
    count = np.array([len(a) for a in arrays], int)
    first = np.concatenate([[0], np.cumsum(count)[:-1]]).astype(int)
    stacked = np.vstack(arrays) if arrays else np.zeros((0, width))
    return first, count, stacked


def _hulls(groups, grid=None):
    """The convex hull of each point group (in plane coordinates), on the
    ``grid`` if one is given."""
    if not groups:
        return []
    coords = np.vstack(groups)
    index = np.repeat(np.arange(len(groups)), [len(g) for g in groups])
    # a line through each group's points has their hull, and is made without
    # a geometry per point (every group has two points or more)
    hulls = shapely.convex_hull(shapely.linestrings(coords, indices=index))
    return list(hulls if grid is None else shapely.set_precision(hulls, grid))


@dataclass
class _Plane:
    """One plane of the boundary: its frame and the facets ``(polytope, facet)`` on it."""

    normal: np.ndarray
    offset: float
    e1: np.ndarray
    e2: np.ndarray
    members: list

    @property
    def origin(self):
        return self.normal * self.offset

    def uv(self, X):
        rel = np.atleast_2d(X) - self.origin
        return np.stack([rel @ self.e1, rel @ self.e2], axis=-1)

    def to3d(self, uv):
        uv = np.atleast_2d(uv)
        return self.origin + uv[:, :1] * self.e1 + uv[:, 1:2] * self.e2


def _planes(polys, tau):
    """Group every facet with the facets of other polytopes on its plane, same
    side (the first plane found that holds it, in the facets' order)."""
    planes, normals, offsets = [], np.zeros((0, 3)), np.zeros(0)
    for k, P in enumerate(polys):
        for j, (n, d) in enumerate(zip(P.normals, P.offsets)):
            if j in P.inner:
                continue
            V = P.vertices[P.facet_vertices[j]]
            held = (normals @ n > 0) & \
                (np.max(np.abs(V @ normals.T - offsets), axis=0, initial=0.0) <= tau)
            if np.any(held):
                planes[int(np.argmax(held))].members.append((k, j))
                continue
            e1, e2 = plane_basis(n)
            planes.append(_Plane(n.copy(), float(d), e1, e2, [(k, j)]))
            normals, offsets = np.vstack([normals, n]), np.append(offsets, float(d))
    return planes


def _polygons(geom):
    return [p for p in shapely.get_parts(geom) if p.geom_type == "Polygon" and p.area > 0]


def _areal(geom):
    """The polygonal part of an overlay's result (its stray lines and points dropped)."""
    parts = _polygons(geom)
    return shapely.MultiPolygon(parts) if parts else shapely.Polygon()


def _face_cells(plane, polys, tau, grid, thin, contact_set, contact_keys):
    """The kept region of a plane, cut into ``(polygon, covering facets)``
    cells; cells whose facets give the same contacts are one.

    ``contact_set(k, j)`` numbers facet ``j`` of polytope ``k`` by its set of
    contacts, ``contact_keys(numbers)`` is the union of those sets.  Facets
    with one number (triangles of one flat face of a non-convex obstacle, cut
    into many pieces) are one outline first: a cell's
    contacts are the union of its outlines' sets either way, and the outlines
    of the pieces of a large face would otherwise cross one another
    quadratically often.  The cells are then the faces of the arrangement of
    the outlines and the kept region's border (their linework noded on the
    ``grid`` and polygonised), each labelled by the outlines that hold its
    interior point."""
    corners = [polys[k].vertices[polys[k].facet_vertices[j]] for k, j in plane.members]
    facet_polys = _hulls([plane.uv(V) for V in corners], grid)
    kept = _kept_region(plane, polys, tau, grid, corners, facet_polys)
    if kept.area <= 0:
        return []
    outlines, owners, numbers = _outlines(plane, facet_polys, grid, contact_set,
                                          contact_keys)
    lines = shapely.union_all([o.boundary for o in outlines] + [kept.boundary], grid_size=grid)
    faces = _polygons(shapely.polygonize(shapely.get_parts(lines)))
    points = [f.representative_point() for f in faces]
    inside = shapely.contains(kept, points)
    pairs = shapely.STRtree(outlines).query(points, predicate="within")
    held = {}
    for f, i in zip(*pairs):
        held.setdefault(int(f), set()).add(int(i))
    merged = {}
    for f, face in enumerate(faces):
        if not inside[f] or f not in held:
            continue
        label = contact_keys(frozenset(numbers[i] for i in held[f]))
        geoms, used = merged.setdefault(label, ([], set()))
        geoms.append(face)
        used.update(held[f])
    out = []
    for geoms, used in merged.values():
        members = frozenset(m for i in used for m in owners[i])
        out += [(p, members) for p in _polygons(shapely.union_all(geoms, grid_size=grid))
                if 2 * p.area / p.length >= thin]    # slivers are rounding, not faces
    return out


def _kept_region(plane, polys, tau, grid, corners, facet_polys):
    """The plane's facets less every other polytope's section through it."""
    cover = _areal(shapely.union_all(facet_polys))
    hull = shapely.convex_hull(shapely.multipoints(plane.uv(np.vstack(corners))))
    ks = polys.meeting(plane.to3d(shapely.get_coordinates(hull)), tau)   # the others miss it
    sections = [pts for pts in polys.sections(ks, plane.normal, plane.offset, tau)
                if pts is not None and len(pts) >= 3]
    cuts = np.array([c for c in _hulls([plane.uv(pts) for pts in sections])   # snapped below
                     if c.geom_type == "Polygon"], dtype=object)
    if len(cuts) == 0 or cover.is_empty:
        return cover
    shapely.prepare(cover)
    cuts = cuts[shapely.intersects(cover, cuts)]
    # only their part over the cover's box matters (a rectangle's cut of a
    # convex polygon is convex, and its new edges are ``tau``, many grid steps,
    # outside the cover): the union then grows with the cover, not with the
    # sections, which reach far beyond a narrow facet
    lo_u, lo_v, hi_u, hi_v = cover.bounds
    cuts = shapely.clip_by_rect(cuts, lo_u - tau, lo_v - tau, hi_u + tau, hi_v + tau)
    return _areal(shapely.difference(cover, shapely.union_all(cuts, grid_size=grid),
                                     grid_size=grid) if len(cuts) else cover)


def _outlines(plane, facet_polys, grid, contact_set, contact_keys):
    """The plane's facets joined by contact set: ``(outlines, owners, numbers)``,
    per outline its region, its facets ``(polytope, facet)`` and its number.

    An outline inside another whose contacts include its own is dropped (its
    facets go to the other): it changes no cell's contacts.  On a non-convex
    obstacle's flat face, each piece's facet holds the contacts of its own
    triangle and the face's large pieces those of the whole face."""
    by_number = {}
    for i, (k, j) in enumerate(plane.members):
        fp = facet_polys[i]
        if fp.geom_type == "Polygon" and fp.area > 0:
            by_number.setdefault(contact_set(k, j), []).append(i)
    outlines, owners, numbers = [], [], []
    for number, idx in by_number.items():
        region = facet_polys[idx[0]] if len(idx) == 1 else \
            _areal(shapely.union_all([facet_polys[i] for i in idx], grid_size=grid))
        if region.area > 0:
            outlines.append(region)
            owners.append([plane.members[i] for i in idx])
            numbers.append(number)
    keys = [contact_keys(frozenset([n])) for n in numbers]
    inner, outer = shapely.STRtree(outlines).query(outlines, predicate="within")
    dropped = set()
    for i, j in zip(inner.tolist(), outer.tolist()):
        if i != j and i not in dropped and j not in dropped and keys[i] <= keys[j]:
            dropped.add(i)
            owners[j] = owners[j] + owners[i]
    kept = [i for i in range(len(outlines)) if i not in dropped]
    return [outlines[i] for i in kept], [owners[i] for i in kept], [numbers[i] for i in kept]


def _line_pieces(plane, region, X0, t, s_lo, s_hi):
    """Parameter intervals ``[s0, s1]`` of the line ``X0 + s t`` inside ``region``
    (a polygon in the plane's coordinates)."""
    a, b = plane.uv(X0 + s_lo * t)[0], plane.uv(X0 + s_hi * t)[0]
    line = LineString([a, b])
    out = []
    for part in shapely.get_parts(region.intersection(line)):
        if part.geom_type != "LineString" or part.length <= 0:
            continue
        ends = [s_lo + line.project(Point(c)) for c in (part.coords[0], part.coords[-1])]
        out.append((min(ends), max(ends)))
    return _merged(out, 0.0)


def _merged(intervals, gap):
    """Intervals that overlap or come within ``gap`` of each other joined."""
    out = []
    for lo, hi in sorted(intervals):
        if out and lo <= out[-1][1] + gap:
            out[-1] = (out[-1][0], max(out[-1][1], hi))
        else:
            out.append((lo, hi))
    return out


def _overlap(A, B, min_len):
    out = []
    for a0, a1 in A:
        for b0, b1 in B:
            lo, hi = max(a0, b0), min(a1, b1)
            if hi - lo >= min_len:
                out.append((lo, hi))
    return sorted(out)


def _membership(polys, X, tau):
    """Every ``(polytope, facet)`` whose facet holds ``X``."""
    return frozenset((int(k), j) for k in polys.meeting(X, tau)
                     for j in polys[k].holds(X, tau))


def _creases(planes, regions, polys, tau, min_len, same, progress=None):
    """Straight crease pieces: ``(start, end, direction, planes, members)``;
    ``progress(a)`` after the lines of each plane ``a``."""
    boxes = []
    for pl, reg in zip(planes, regions):
        if reg.is_empty:
            boxes.append(None)
            continue
        minx, miny, maxx, maxy = reg.bounds
        C = pl.to3d(np.array([[minx, miny], [minx, maxy], [maxx, miny], [maxx, maxy]]))
        boxes.append((C.min(axis=0) - tau, C.max(axis=0) + tau))
    pieces = []
    has = np.array([b is not None for b in boxes], bool)
    los = np.array([b[0] if b is not None else np.full(3, np.inf) for b in boxes]).reshape(-1, 3)
    his = np.array([b[1] if b is not None else np.full(3, -np.inf) for b in boxes]).reshape(-1, 3)
    normals = np.array([pl.normal for pl in planes]).reshape(-1, 3)
    for a, pa in enumerate(planes):
        if not has[a]:
            if progress is not None:
                progress(a)
            continue
        meet = has[a + 1:] & np.all(np.maximum(los[a], los[a + 1:]) <=
                                    np.minimum(his[a], his[a + 1:]), axis=1)
        meet &= np.linalg.norm(np.cross(pa.normal, normals[a + 1:]), axis=1) > ANGLE_TOL
        for b in a + 1 + np.flatnonzero(meet):
            b = int(b)
            pb = planes[b]
            lo, hi = np.maximum(boxes[a][0], boxes[b][0]), np.minimum(boxes[a][1], boxes[b][1])
            cr = np.cross(pa.normal, pb.normal)
            t = cr / np.linalg.norm(cr)
            N = np.array([pa.normal, pb.normal])
            X0 = np.linalg.pinv(N) @ np.array([pa.offset, pb.offset])
            corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1])
                                for z in (lo[2], hi[2])])
            s = (corners - X0) @ t
            s_lo, s_hi = float(s.min()) - 1.0 * tau, float(s.max()) + 1.0 * tau
            both = _overlap(_line_pieces(pa, regions[a], X0, t, s_lo, s_hi),
                            _line_pieces(pb, regions[b], X0, t, s_lo, s_hi), min_len)
            for s0, s1 in both:
                pieces += _split_by_membership(polys, X0, t, s0, s1, (a, b), tau, min_len,
                                               same)
        if progress is not None:
            progress(a)
    return pieces


def _split_by_membership(polys, X0, t, s0, s1, pair, tau, min_len, same):
    """Cut ``[s0, s1]`` where a polytope starts or stops holding the line (cuts
    closer than ``min_len`` are one); merge neighbouring sub-pieces whose
    memberships give the same contacts (``same``)."""
    cuts = {s0, s1}
    A, B = X0 + s0 * t, X0 + s1 * t
    for k in polys.meeting(np.array([A, B]), tau):   # the others miss the piece
        iv = polys[k].line_interval(X0, t, tau)
        if iv is not None:
            cuts.update(c for c in iv if s0 + min_len < c < s1 - min_len)
    kept = [s0]
    for c in sorted(cuts)[1:]:
        if c - kept[-1] >= min_len:
            kept.append(c)
    kept[-1] = s1
    cuts = kept
    runs = []
    for u, v in zip(cuts, cuts[1:]):
        mem = _membership(polys, X0 + 0.5 * (u + v) * t, tau)
        if runs and same(runs[-1][2]) == same(mem):
            runs[-1][1] = v
            runs[-1][2] = runs[-1][2] | mem
        else:
            runs.append([u, v, mem])
    return [(X0 + u * t, X0 + v * t, t, pair, mem) for u, v, mem in runs if mem]


def _dots(N, x):
    """``N @ x`` row by row, summed as one 3-vector's ``n @ x`` is (the same
    bits; a matrix product may add in another order)."""
    return (N[:, 0] * x[0] + N[:, 1] * x[1]) + N[:, 2] * x[2]


def _snap_end(X, t, pair, stacked, reach):
    """A crease end moved along its line ``t`` onto the nearest plane that
    crosses the line within ``reach`` of it (the corner it ends at); else
    unchanged.  ``stacked``: the planes' ``(normals, offsets)`` as arrays."""
    N, c = stacked
    dot = _dots(N, t)
    gap = _dots(N, X) - c
    ok = (np.abs(gap) <= reach) & (np.abs(dot) > ANGLE_TOL)
    ok[list(pair)] = False
    q = np.flatnonzero(ok)
    if len(q) == 0:
        return X
    step = -gap[q] / dot[q]
    step = step[np.abs(step) <= reach]
    if len(step) == 0:
        return X
    return X + step[int(np.argmin(np.abs(step)))] * t


def _corners(pieces, planes, polys, tau, reach, same):
    """Snap crease ends onto the planes' meets (in place) and cluster them
    (within ``same``); where creases of two directions meet, a corner.

    Returns ``(corners, clusters, corner_of)``: corners as ``(point, members)``,
    clusters as ``[point, [(piece, end 0 or 1)]]``, and the corner of each
    cluster that is one."""
    clusters = []
    stacked = (np.array([pl.normal for pl in planes]).reshape(-1, 3),
               np.array([pl.offset for pl in planes], float))
    at = np.empty((2 * len(pieces), 3))          # the clusters' points, in order
    for p, piece in enumerate(pieces):
        for e in (0, 1):
            X = _snap_end(piece[e], piece[2], piece[3], stacked, reach)
            piece[e] = X
            near = np.flatnonzero(np.linalg.norm(at[:len(clusters)] - X, axis=1) <= same)
            if len(near):
                clusters[int(near[0])][1].append((p, e))
            else:
                at[len(clusters)] = X
                clusters.append([X, [(p, e)]])
    corners, corner_of = [], {}
    for ci, (X, members) in enumerate(clusters):
        dirs = [pieces[p][2] for p, _ in members]
        if not any(np.linalg.norm(np.cross(dirs[0], d)) > ANGLE_TOL for d in dirs[1:]):
            continue
        mem = _membership(polys, X, tau)
        if mem:
            corner_of[ci] = len(corners)
            corners.append((X, mem))
    return corners, clusters, corner_of


def _field(polys):
    """``value(X, reach)``: the distance to the union (``-1`` inside), exact up to
    ``reach``; beyond it a number above ``reach`` (what
    :func:`.spatial.free_components` needs).

    Each polytope meets only the points near its box (a k-d tree over the
    points): their largest plane distance bounds the distance from below and
    is exact inside; where the least bound is within ``reach``, the nearest
    triangles of the polytopes within reach give it exactly.  Time and memory
    grow with the points near the polytopes, not with points times polytopes."""
    from scipy.spatial import cKDTree
    tris = [np.stack([P.vertices[P.triangles[:, k]] for k in range(3)]) for P in polys]
    lo = np.array([P.lo for P in polys])
    hi = np.array([P.hi for P in polys])
    centre, radius = 0.5 * (lo + hi), 0.5 * np.linalg.norm(hi - lo, axis=1)

    def value(X, reach):
        X = np.asarray(X, float)
        out = np.full(len(X), np.inf)
        close = []                               # (polytope, rows whose bound is within reach)
        nearby = cKDTree(X).query_ball_point(centre, radius + reach) if len(X) else \
            [[] for _ in polys]
        for k, rows in enumerate(nearby):
            rows = np.sort(np.asarray(rows, int))
            gap = np.maximum(np.maximum(lo[k] - X[rows], X[rows] - hi[k]), 0.0)
            rows = rows[np.einsum("ij,ij->i", gap, gap) <= reach * reach]
            if len(rows) == 0:
                continue
            P = polys[k]
            bound = np.max(X[rows] @ P.normals.T - P.offsets, axis=1)
            np.minimum.at(out, rows, bound)
            close.append((k, rows[bound <= reach]))
        near = (out >= 0) & (out <= reach)
        best = np.full(len(X), np.inf)
        for k, rows in close:
            rows = rows[near[rows]]
            if len(rows):
                A, B, C = tris[k]
                d, _ = closest_on_triangles(X[rows], A, B, C)
                np.minimum.at(best, rows, d.min(axis=1))
        out[near] = np.minimum(best[near], np.nextafter(reach, np.inf))
        out[out < 0] = -1.0
        out[np.isinf(out)] = np.nextafter(reach, np.inf)
        return out

    return value


def _contacts(polys, members):
    """The facets' contacts, once each, in order (a contact's key names it)."""
    by_key = {c.key: c for k, j in members for c in polys[k].contacts[j]}
    return tuple(by_key[key] for key in sorted(by_key))


def union_cspace(world, cobstacles, progress=None, filled=None):
    """Manifolds and adjacency of a point among convex polytopes, exactly.

    Parameters
    ----------
    world : World
        Gives the tolerances (:attr:`World.tol`).
    cobstacles : list of CObstacle
        Convex polytopes whose facets carry their contacts
        (:func:`.polytope.c_obstacle`).
    progress : callable, optional
        ``progress(done, total)`` after each plane (faces, then creases).
    filled : callable, optional
        ``filled(points (N, 3)) -> bool (N,)``: poses inside the C-obstacles
        but in none of the pieces (a body wholly inside a non-convex obstacle,
        whose pieces cover only its surface).  A face cell there is dropped:
        each cell lies wholly in such a region or wholly out of it, because the
        region's border is on the pieces.

    Returns
    -------
    (list of Manifold, list of (str, str))

    Examples
    --------
    >>> import featuregraph as fg
    >>> from featuregraph.geometry.polytope import box_mesh, c_obstacle
    >>> world = fg.load_world("box-corner")
    >>> cube = box_mesh([0.02, 0.02, 0.02])
    >>> blocks = [box_mesh([0.04, 0.04, 0.02], c) for c in ([0, 0, 0], [0.04, 0, 0])]
    >>> cos = [c_obstacle(i, *b, *cube, 1e-12) for i, b in enumerate(blocks)]  # flush tops
    >>> manifolds, adjacency = union_cspace(world, cos)
    >>> top = [m for m in manifolds if m.dimension == 2 and
    ...        all(c.to_json().get("normal", [0, 0, 0])[2] > 0.5 or
    ...            c.to_json().get("moving_normal", [0, 0, 0])[2] < -0.5 for c in m.contacts)]
    >>> sorted(sorted({c.obstacle for c in m.contacts}) for m in top)    # on one, both, the other
    [[0], [0, 1], [1]]
    """
    tol = world.tol.length
    tau, grid, thin, one_point = SLACK * tol, tol, world.tol.probe, SOLVE * tol
    polys = _Polytopes([_Polytope.of(co) for co in cobstacles])

    interned = {}                 # each facet's contact set, numbered once
    kid = [[interned.setdefault(frozenset(c.key for c in cs), len(interned))
            for cs in P.contacts] for P in polys]
    key_sets = list(interned)

    @functools.lru_cache(maxsize=SAME_CACHE)
    def union_of(ids):
        return frozenset().union(*(key_sets[i] for i in ids))

    def same(members):
        """The contact keys of a set of facets (what makes two cells one);
        the union is made once per set of distinct contact sets (the last
        ``SAME_CACHE`` kept: a large plane's unions hold thousands of keys)."""
        return union_of(frozenset(kid[k][j] for k, j in members))

    planes = _planes(polys, tau)
    cells, regions = [], []
    for q, pl in enumerate(planes):
        found = _face_cells(pl, polys, tau, grid, thin, lambda k, j: kid[k][j], union_of)
        if filled is not None and found:
            inside = filled(np.array([pl.to3d([p.representative_point().coords[0]])[0]
                                      for p, _ in found]))
            found = [c for c, drop in zip(found, inside) if not drop]
        cells += [(q, poly, S) for poly, S in found]
        regions.append(shapely.union_all([p for p, _ in found]).buffer(tau) if found
                       else shapely.Polygon())
        if progress is not None:
            progress(q + 1, 2 * len(planes))
    step = None if progress is None else (lambda a: progress(len(planes) + a + 1,
                                                              2 * len(planes)))
    pieces = [list(p) for p in _creases(planes, regions, polys, tau, thin, same, step)]
    corners, clusters, corner_of = _corners(pieces, planes, polys, tau, thin, one_point)
    # free space, anchored just off each cell
    V = np.vstack([P.vertices for P in polys])
    lo, hi = V.min(axis=0) - world.tol.margin, V.max(axis=0) + world.tol.margin
    anchors = []
    for q, poly, _ in cells:
        rp = poly.representative_point()
        anchors.append((planes[q].to3d([[rp.x, rp.y]])[0], planes[q].normal))
    comp_of_cell, n_free, free_info = free_components(_field(polys), lo, hi, anchors)
    recs = free_records(n_free, free_info)
    first_cell = len(recs)
    for (q, poly, S), (X, _) in zip(cells, anchors):
        recs.append((_contacts(polys, S), 2, (tuple(np.round(X, 12)),),
                     _cell_geometry(planes[q], poly, X)))
    first_piece = len(recs)
    for A, B, _, _, mem in pieces:
        recs.append((_contacts(polys, mem), 1, (tuple(np.round(0.5 * (A + B), 12)),),
                     {"type": "segment", "start": [float(v) for v in A],
                      "end": [float(v) for v in B]}))
    first_corner = len(recs)
    for X, mem in corners:
        recs.append((_contacts(polys, mem), 0, (tuple(np.round(X, 12)),),
                     {"type": "point", "point": [float(v) for v in X]}))
    ids = assign_ids(recs)
    manifolds = [Manifold(ids[i], dim, contacts, geo)
                 for i, (contacts, dim, _, geo) in enumerate(recs)]
    links = _links(planes, cells, pieces, clusters, corner_of, comp_of_cell, tau, thin)
    adj = set()
    offsets = {"free": 0, "cell": first_cell, "piece": first_piece, "corner": first_corner}
    for (ka, ia), (kb, ib) in links:
        a, b = ids[offsets[ka] + ia], ids[offsets[kb] + ib]
        if a != b:
            adj.add((a, b) if a < b else (b, a))
    manifolds.sort(key=lambda m: (bool(m.contacts), -m.dimension, m.id))
    return manifolds, sorted(adj)


def _cell_geometry(plane, poly, X):
    geo = {"type": "face-patch", "area": float(poly.area),
           "representative_point": [float(v) for v in X],
           "samples": [[float(v) for v in p] for p in plane.to3d(interior_samples(poly))],
           "boundary": [[float(v) for v in p]
                        for p in plane.to3d(np.asarray(poly.exterior.coords))]}
    if poly.interiors:
        geo["holes"] = [[[float(v) for v in p] for p in plane.to3d(np.asarray(h.coords))]
                        for h in poly.interiors]
    return geo


def _links(planes, cells, pieces, clusters, corner_of, comp_of_cell, tau, thin):
    """Adjacency as pairs of ``(kind, index)``: cells and their free component,
    cells across seams, creases and the cells they bound, creases end to end,
    corners and their creases."""
    links = [(("cell", i), ("free", comp_of_cell[i])) for i in range(len(cells))]
    by_plane = {}
    for i, (q, poly, _) in enumerate(cells):
        by_plane.setdefault(q, []).append(i)
    for members in by_plane.values():
        for x, i in enumerate(members):
            grown = cells[i][1].buffer(tau)
            for j in members[x + 1:]:
                if grown.intersection(cells[j][1].boundary).length >= thin:
                    links.append((("cell", i), ("cell", j)))
    for p, (A, B, _, pair, _) in enumerate(pieces):
        for q in pair:
            mid = Point(planes[q].uv(0.5 * (A + B))[0])
            links += [(("piece", p), ("cell", i)) for i in by_plane.get(q, [])
                      if cells[i][1].distance(mid) <= tau]
    for ci, (_, members) in enumerate(clusters):
        if ci in corner_of:
            links += [(("corner", corner_of[ci]), ("piece", p)) for p, _ in members]
        else:
            ps = sorted({p for p, _ in members})
            links += [(("piece", a), ("piece", b)) for x, a in enumerate(ps) for b in ps[x + 1:]]
    return links
