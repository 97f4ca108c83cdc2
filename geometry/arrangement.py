"""Exact boundary of a planar C-obstacle union from labelled candidate curves.

Every contact of a planar body at a fixed orientation sweeps a *candidate*
curve in the (x, y) C-space slice: a segment (a line contact, type A or type B,
thesis eq. 8.33/8.35 at fixed theta), an arc (a disk on an obstacle corner) or
a point (a point robot on a convex corner).  The C-obstacle boundary is the
part of the candidates that is not inside any C-obstacle.  This module

1. splits every candidate at its intersections with every other one (and at
   other candidates' end points lying on it),
2. keeps the sub-pieces whose midpoint is not in the interior of the
   C-obstacle union (an independent predicate supplied by the caller: shapely
   distances to the obstacles themselves, never the candidates),
3. merges coincident sub-pieces of different candidates into one piece that
   holds all their contacts (flush edge-edge contacts, collinear walls),
4. re-joins sub-pieces that were split at a point where nothing else ends,
5. classifies every junction: a smooth continuation (edge into corner arc,
   collinear walls, flush sub-pieces), a point contact the others meet in, or
   a two-contact corner (a 0-dimensional manifold), and
6. polygonises the pieces into faces to find the free-space components and
   which component each boundary piece bounds.

Curves stay exact: arcs are kept as (centre, radius, angles); only the face
polygonisation in step 6 uses chords (:data:`~.tolerances.ARC_SEGMENTS_PER_RADIAN`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import shapely
from shapely.geometry import LineString, Point

from .tolerances import ANGLE_TOL, ARC_SEGMENTS_PER_RADIAN, PROBE, SLACK

#: Two pieces meeting within this angle (radians) continue each other smoothly.
SMOOTH_ANGLE_TOL = ANGLE_TOL

__all__ = ["Curve", "Piece", "Junction", "FreeFace", "BoundaryArrangement", "arrange"]

TWO_PI = 2.0 * math.pi


@dataclass(frozen=True)
class Curve:
    """A candidate curve in a planar C-space slice.

    Attributes
    ----------
    kind : {"segment", "arc", "point"}
    a, b : numpy.ndarray
        Segment end points; for an arc, ``a`` is the centre; for a point, ``a``.
    radius : float
        Arc radius.
    angle0, sweep : float
        Arc start angle and counter-clockwise sweep (radians, ``0 < sweep < 2 pi``).
    contacts : frozenset
        Contacts that hold everywhere on the curve.
    free_normal : numpy.ndarray or None
        For segments: unit normal pointing into free space.  Arcs point
        radially outward; points use it as the free direction.
    companions : frozenset
        For a point curve (a point robot's convex corner): the keys of the two
        edge contacts that meet there.  The point is a contact of its own only
        where exactly those two edges meet it; elsewhere (the corner lies on
        another obstacle's boundary) it is dropped.

    Examples
    --------
    >>> import numpy as np
    >>> seg = Curve("segment", np.array([0.0, 0.0]), np.array([3.0, 4.0]))
    >>> seg.length(), seg.at(0.5).tolist()
    (5.0, [1.5, 2.0])
    >>> arc = Curve("arc", np.zeros(2), radius=1.0, angle0=0.0, sweep=np.pi / 2)
    >>> round(arc.length(), 6), np.round(arc.at(1.0), 12).tolist()
    (1.570796, [0.0, 1.0])
    """

    kind: str
    a: np.ndarray
    b: np.ndarray | None = None
    radius: float = 0.0
    angle0: float = 0.0
    sweep: float = 0.0
    contacts: frozenset = frozenset()
    free_normal: np.ndarray | None = None
    companions: frozenset = frozenset()

    # -- parametrisation on t in [0, 1]
    def at(self, t):
        t = np.asarray(t, float)
        if self.kind == "segment":
            return self.a + np.multiply.outer(t, self.b - self.a)
        if self.kind == "arc":
            ang = self.angle0 + t * self.sweep
            return self.a + self.radius * np.stack([np.cos(ang), np.sin(ang)], axis=-1)
        return np.broadcast_to(self.a, np.shape(t) + (2,)).copy()

    def param(self, p):
        """Parameter of the point of the curve nearest ``p`` (clamped to [0, 1])."""
        p = np.asarray(p, float)
        if self.kind == "segment":
            d = self.b - self.a
            return float(np.clip(np.dot(p - self.a, d) / np.dot(d, d), 0.0, 1.0))
        if self.kind == "arc":
            ang = math.atan2(p[1] - self.a[1], p[0] - self.a[0])
            rel = (ang - self.angle0) % TWO_PI
            if rel > self.sweep:  # outside: snap to the nearer end
                return 0.0 if (TWO_PI - rel) < (rel - self.sweep) else 1.0
            return rel / self.sweep
        return 0.0

    def distance(self, p) -> float:
        """Euclidean distance from ``p`` to the curve."""
        return float(np.linalg.norm(self.at(self.param(p)) - np.asarray(p, float)))

    def tangent(self, t) -> np.ndarray:
        """Unit tangent in the direction of increasing ``t``."""
        if self.kind == "segment":
            d = self.b - self.a
            return d / np.linalg.norm(d)
        if self.kind == "arc":
            ang = self.angle0 + t * self.sweep
            return np.array([-math.sin(ang), math.cos(ang)])
        return np.zeros(2)

    def normal_at(self, t) -> np.ndarray:
        """Unit normal into free space at parameter ``t``."""
        if self.kind == "arc":
            ang = self.angle0 + t * self.sweep
            return np.array([math.cos(ang), math.sin(ang)])
        return np.asarray(self.free_normal, float)

    def length(self) -> float:
        if self.kind == "segment":
            return float(np.linalg.norm(self.b - self.a))
        if self.kind == "arc":
            return self.radius * self.sweep
        return 0.0

    def sub(self, t0, t1) -> "Curve":
        """The part of the curve between parameters ``t0 < t1``."""
        if self.kind == "segment":
            return Curve("segment", self.at(t0), self.at(t1), contacts=self.contacts,
                         free_normal=self.free_normal)
        if self.kind == "arc":
            return Curve("arc", self.a, None, self.radius, self.angle0 + t0 * self.sweep,
                         (t1 - t0) * self.sweep, self.contacts)
        return self

    def bbox(self):
        if self.kind == "segment":
            return np.minimum(self.a, self.b), np.maximum(self.a, self.b)
        if self.kind == "arc":
            r = self.radius
            return self.a - r, self.a + r
        return self.a, self.a

    def polyline(self) -> np.ndarray:
        """Vertices of a polyline through the curve (exact for segments)."""
        if self.kind == "segment":
            return np.vstack([self.a, self.b])
        if self.kind == "arc":
            n = max(2, int(math.ceil(self.sweep * ARC_SEGMENTS_PER_RADIAN)))
            return self.at(np.linspace(0.0, 1.0, n + 1))
        return self.a[None, :]

    def endpoints(self):
        return self.at(0.0), self.at(1.0)


@dataclass
class Piece:
    """A maximal piece of the C-obstacle boundary with one contact set.

    Examples
    --------
    >>> import featuregraph as fg
    >>> from featuregraph.geometry.planar import slice_arrangement
    >>> piece = slice_arrangement(fg.load_world("point-hole")).pieces[0]
    >>> piece.curve.kind, sorted(c.key for c in piece.contacts)
    ('segment', ['E0.0.0'])
    """

    curve: Curve
    contacts: frozenset
    ends: list = field(default_factory=list)   # junction index at t=0 and t=1
    face: int | None = None                   # free face on its free side (-1: unbounded)

    @property
    def dimension(self) -> int:
        return 0 if self.curve.kind == "point" else 1


@dataclass
class Junction:
    """A point where boundary pieces meet.

    Examples
    --------
    >>> import featuregraph as fg
    >>> from featuregraph.geometry.planar import slice_arrangement
    >>> arr = slice_arrangement(fg.load_world("point-hole"))
    >>> corner = next(j for j in arr.junctions if j.kind == "corner")
    >>> len(corner.pieces), sorted(c.key for c in corner.contacts)     # the hole's floor
    (2, ['E0.0.4', 'E0.0.5'])
    """

    point: np.ndarray
    pieces: list            # (piece index, end 0/1) pairs
    kind: str = ""          # "smooth", "point", "corner", "dangling"
    contacts: frozenset = frozenset()


@dataclass
class FreeFace:
    """A free-space component of the slice.

    Examples
    --------
    >>> import featuregraph as fg
    >>> from featuregraph.geometry.planar import slice_arrangement
    >>> face = slice_arrangement(fg.load_world("point-hole")).faces[0]
    >>> face.bounded, face.area                          # the unbounded outside
    (False, None)
    """

    bounded: bool
    representative: np.ndarray
    area: float | None
    polygon: object = None


@dataclass
class BoundaryArrangement:
    """Result of :func:`arrange`.

    Examples
    --------
    >>> import featuregraph as fg
    >>> from featuregraph.geometry.planar import slice_arrangement
    >>> arr = slice_arrangement(fg.load_world("point-hole"))
    >>> len(arr.pieces), len(arr.junctions), len(arr.faces)
    (14, 8, 1)
    """

    pieces: list
    junctions: list
    faces: list             # FreeFace, index 0 is the unbounded component
    links: list             # (kind, i, kind, j): "piece"/"corner"/"face" adjacency pairs

    def corners(self):
        """Junctions that are two-(or more-)contact corners."""
        return [j for j in self.junctions if j.kind == "corner"]


# ----------------------------------------------------------------------------- intersections

def _seg_seg(c1, c2, tol):
    p, r = c1.a, c1.b - c1.a
    q, s = c2.a, c2.b - c2.a
    den = r[0] * s[1] - r[1] * s[0]
    out = []
    if abs(den) > 1e-300:
        qp = q - p
        t = (qp[0] * s[1] - qp[1] * s[0]) / den
        u = (qp[0] * r[1] - qp[1] * r[0]) / den
        lr, ls = math.hypot(*r), math.hypot(*s)
        if -tol / lr <= t <= 1 + tol / lr and -tol / ls <= u <= 1 + tol / ls:
            out.append(p + min(max(t, 0.0), 1.0) * r)
    return out


def _line_circle(a, b, c, rad):
    d = b - a
    f = a - c
    A = d @ d
    B = 2 * f @ d
    C = f @ f - rad * rad
    disc = B * B - 4 * A * C
    if disc < 0:
        if disc > -1e-12 * B * B:
            disc = 0.0
        else:
            return []
    sq = math.sqrt(disc)
    return [(-B - sq) / (2 * A), (-B + sq) / (2 * A)]


def _on_arc(arc, p, tol):
    ang = math.atan2(p[1] - arc.a[1], p[0] - arc.a[0])
    rel = (ang - arc.angle0) % TWO_PI
    slack = tol / max(arc.radius, 1e-300)
    return rel <= arc.sweep + slack or rel >= TWO_PI - slack


def _seg_arc(seg, arc, tol):
    out = []
    for t in _line_circle(seg.a, seg.b, arc.a, arc.radius):
        L = seg.length()
        if -tol / L <= t <= 1 + tol / L:
            p = seg.at(min(max(t, 0.0), 1.0))
            if _on_arc(arc, p, tol):
                out.append(p)
    return out


def _arc_arc(c1, c2, tol):
    d = c2.a - c1.a
    dist = math.hypot(*d)
    r1, r2 = c1.radius, c2.radius
    if dist < tol or dist > r1 + r2 + tol or dist < abs(r1 - r2) - tol:
        return []
    a = (r1 * r1 - r2 * r2 + dist * dist) / (2 * dist)
    h2 = r1 * r1 - a * a
    h = math.sqrt(max(h2, 0.0))
    m = c1.a + a * d / dist
    perp = np.array([-d[1], d[0]]) / dist
    pts = [m + h * perp, m - h * perp] if h > tol else [m]
    return [p for p in pts if _on_arc(c1, p, tol) and _on_arc(c2, p, tol)]


def _intersections(c1, c2, tol):
    k = (c1.kind, c2.kind)
    if "point" in k:
        return []
    if k == ("segment", "segment"):
        return _seg_seg(c1, c2, tol)
    if k == ("segment", "arc"):
        return _seg_arc(c1, c2, tol)
    if k == ("arc", "segment"):
        return _seg_arc(c2, c1, tol)
    return _arc_arc(c1, c2, tol)


# ----------------------------------------------------------------------------- union-find

class _DSU:
    def __init__(self, n):
        self.p = list(range(n))

    def find(self, i):
        while self.p[i] != i:
            self.p[i] = self.p[self.p[i]]
            i = self.p[i]
        return i

    def union(self, i, j):
        a, b = self.find(i), self.find(j)
        if a != b:
            self.p[max(a, b)] = min(a, b)


def _cluster_points(pts, tol):
    """Group points closer than ``tol`` (transitively); return labels 0..k-1."""
    n = len(pts)
    if n == 0:
        return np.zeros(0, int)
    pts = np.asarray(pts, float)
    dsu = _DSU(n)
    order = np.argsort(pts[:, 0], kind="stable")
    xs = pts[order, 0]
    for ii in range(n):
        i = order[ii]
        jj = ii + 1
        while jj < n and xs[jj] - xs[ii] <= tol:
            j = order[jj]
            if abs(pts[i, 1] - pts[j, 1]) <= tol and np.hypot(*(pts[i] - pts[j])) <= tol:
                dsu.union(i, j)
            jj += 1
    roots = {}
    labels = np.empty(n, int)
    for i in range(n):
        r = dsu.find(i)
        labels[i] = roots.setdefault(r, len(roots))
    return labels


def _overlapping_pairs(lo, hi, keep, tol):
    """Index pairs ``(i, j)``, ``i < j``, both ``keep``, whose boxes ``[lo, hi]``
    overlap within ``tol`` (``lo[j] <= hi[i] + tol`` and ``hi[j] >= lo[i] - tol``
    on both axes), sorted: a sweep along x proposes the pairs (each box meets only
    the boxes that start before it ends, with twice the tolerance, so that no
    rounding loses a pair), the test decides them, not all n^2 pairs.

    Examples
    --------
    >>> import numpy as np
    >>> lo = np.array([[0.0, 0.0], [0.5, 0.5], [2.0, 0.0]])
    >>> _overlapping_pairs(lo, lo + 1.0, np.ones(3, bool), 0.0).tolist()
    [[0, 1]]
    """
    idx = np.nonzero(keep)[0]
    if len(idx) < 2:
        return np.zeros((0, 2), int)
    order = idx[np.argsort(lo[idx, 0], kind="stable")]
    end = np.searchsorted(lo[order, 0], hi[order, 0] + 2.0 * tol, side="right")
    count = np.maximum(end - np.arange(len(order)) - 1, 0)
    a = np.repeat(np.arange(len(order)), count)
    first = np.cumsum(count) - count
    b = a + 1 + (np.arange(len(a)) - first[a])
    i = np.minimum(order[a], order[b])
    j = np.maximum(order[a], order[b])
    ok = np.all(lo[j] <= hi[i] + tol, axis=1) & np.all(hi[j] >= lo[i] - tol, axis=1)
    pairs = np.stack([i[ok], j[ok]], axis=1)
    return pairs[np.lexsort((pairs[:, 1], pairs[:, 0]))]


# ----------------------------------------------------------------------------- main entry

def arrange(candidates, inside, tol, free_offset=None, progress=None) -> BoundaryArrangement:
    """Compute the labelled boundary of a planar C-obstacle union.

    Parameters
    ----------
    candidates : list of Curve
        One curve per contact (or contact set), with its contacts.
    inside : callable
        ``inside(points) -> bool array``: True where a C-space point of the
        slice lies in the *interior* of the C-obstacle union (penetration by
        more than the tolerance).  Must be independent of the candidates.
    tol : float
        Length tolerance (coincidence).
    free_offset : float, optional
        Distance from a piece to the probe point on its free side (defaults
        to ``PROBE * tol``).
    progress : callable, optional
        ``progress(done, total)`` while the candidates are split at their
        intersections (the quadratic step), about a hundred calls.

    Returns
    -------
    BoundaryArrangement

    Examples
    --------
    >>> import featuregraph as fg
    >>> from featuregraph.geometry.planar import (obstacle_features, point_disk_candidates,
    ...                                          point_disk_inside)
    >>> world = fg.load_world("point-hole")
    >>> cands = point_disk_candidates(obstacle_features(world), 0.0)
    >>> arr = arrange(cands, point_disk_inside(world, 10 * world.tol.length), world.tol.length)
    >>> len(arr.pieces)
    14
    """
    free_offset = PROBE * tol if free_offset is None else free_offset
    cands = [c for c in candidates if c.kind == "point" or c.length() > tol]
    n = len(cands)
    # 1. split parameters
    splits = [[0.0, 1.0] for _ in range(n)]
    lo = np.array([c.bbox()[0] for c in cands]) if n else np.zeros((0, 2))
    hi = np.array([c.bbox()[1] for c in cands]) if n else np.zeros((0, 2))
    curve = np.array([c.kind != "point" for c in cands], bool)
    pairs = _overlapping_pairs(lo, hi, curve, tol)
    starts = np.searchsorted(pairs[:, 0], np.arange(n + 1))
    every = max(1, n // 100)
    for i in range(n):
        if progress is not None and i % every == 0:
            progress(i, n)
        ci = cands[i]
        for j in pairs[starts[i]:starts[i + 1], 1]:
            cj = cands[j]
            for p in _intersections(ci, cj, tol):
                splits[i].append(ci.param(p))
                splits[j].append(cj.param(p))
            # end points of one lying on the other (T-junctions, collinear overlaps)
            for p in cj.endpoints():
                if ci.distance(p) <= tol:
                    splits[i].append(ci.param(p))
            for p in ci.endpoints():
                if cj.distance(p) <= tol:
                    splits[j].append(cj.param(p))
    if progress is not None:
        progress(n, n)
    # 2. sub-pieces and the inside test at their midpoints
    subs = []   # (candidate index, t0, t1)
    for i, c in enumerate(cands):
        if c.kind == "point":
            subs.append((i, 0.0, 0.0))
            continue
        ts = np.unique(np.clip(np.asarray(splits[i]), 0.0, 1.0))
        L = c.length()
        keep_t = [ts[0]]
        for t in ts[1:]:
            if (t - keep_t[-1]) * L > tol:
                keep_t.append(t)
        keep_t[-1] = 1.0
        for t0, t1 in zip(keep_t[:-1], keep_t[1:]):
            subs.append((i, t0, t1))
    mids = np.array([cands[i].at(0.5 * (t0 + t1)) for i, t0, t1 in subs]) if subs \
        else np.zeros((0, 2))
    keep = ~np.asarray(inside(mids), bool) if len(subs) else np.zeros(0, bool)
    subs = [s for s, k in zip(subs, keep) if k]
    # 3. merge coincident sub-pieces (same end points and midpoint)
    geo = []
    for i, t0, t1 in subs:
        c = cands[i]
        geo.append((c.at(t0), c.at(t1), c.at(0.5 * (t0 + t1))))
    groups = _DSU(len(subs))
    if subs:
        mid_arr = np.array([g[2] for g in geo])
        mlab = _cluster_points(mid_arr, SLACK * tol)
        by = {}
        for k, lab in enumerate(mlab):
            by.setdefault(lab, []).append(k)
        for members in by.values():
            for x in range(len(members)):
                for y in range(x + 1, len(members)):
                    a, b = members[x], members[y]
                    ca, cb = cands[subs[a][0]], cands[subs[b][0]]
                    if ca.kind != cb.kind or not _same_carrier(ca, cb, tol):
                        continue
                    ga, gb = geo[a], geo[b]
                    same = (np.hypot(*(ga[0] - gb[0])) <= SLACK * tol and
                            np.hypot(*(ga[1] - gb[1])) <= SLACK * tol) or \
                           (np.hypot(*(ga[0] - gb[1])) <= SLACK * tol and
                            np.hypot(*(ga[1] - gb[0])) <= SLACK * tol)
                    if same:
                        groups.union(a, b)
    merged = {}
    for k in range(len(subs)):
        merged.setdefault(groups.find(k), []).append(k)
    atoms = []   # (representative sub index, contacts, carrier candidate set)
    for rep, members in sorted(merged.items()):
        contacts = frozenset().union(*(cands[subs[m][0]].contacts for m in members))
        carrier = frozenset(subs[m][0] for m in members)
        atoms.append((rep, contacts, carrier))
    # 4. re-join atoms split where nothing else ends
    end_pts = []
    for rep, _, _ in atoms:
        a, b, _ = geo[rep]
        end_pts.extend([a, b])
    labels = _cluster_points(np.array(end_pts), SLACK * tol) if end_pts else np.zeros(0, int)
    incident = {}
    for k in range(len(atoms)):
        if cands[subs[atoms[k][0]][0]].kind == "point":
            incident.setdefault(labels[2 * k], []).append((k, 0))
            continue
        incident.setdefault(labels[2 * k], []).append((k, 0))
        incident.setdefault(labels[2 * k + 1], []).append((k, 1))
    chain = _DSU(len(atoms))
    for lab, inc in incident.items():
        if len(inc) == 2:
            (k1, _), (k2, _) = inc
            if k1 != k2 and atoms[k1][1] == atoms[k2][1] and atoms[k1][2] == atoms[k2][2]:
                chain.union(k1, k2)
    chains = {}
    for k in range(len(atoms)):
        chains.setdefault(chain.find(k), []).append(k)
    pieces = []
    for members in chains.values():
        rep_sub = subs[atoms[members[0]][0]]
        cand = cands[rep_sub[0]]
        if cand.kind == "point":
            pieces.append(Piece(cand, atoms[members[0]][1]))
            continue
        # all members lie on the same carrier: take the extreme parameters on `cand`
        ts = []
        for m in members:
            i, t0, t1 = subs[atoms[m][0]]
            c = cands[i]
            ts.extend([cand.param(c.at(t0)), cand.param(c.at(t1))])
        t0, t1 = min(ts), max(ts)
        curve = cand.sub(t0, t1)
        curve = Curve(curve.kind, curve.a, curve.b, curve.radius, curve.angle0, curve.sweep,
                      atoms[members[0]][1], curve.free_normal)
        pieces.append(Piece(curve, atoms[members[0]][1]))
    pieces.sort(key=lambda p: (sorted(c.key for c in p.contacts), tuple(np.round(
        p.curve.at(0.5), 12))))
    # 5. junctions (point pieces that are not a lone convex corner are dropped)
    pieces = _drop_hidden_points(pieces, tol)
    end_pts, owners = _piece_ends(pieces)
    labels = _cluster_points(np.array(end_pts), SLACK * tol) if end_pts else np.zeros(0, int)
    jmap = {}
    for lab, (k, e), pt in zip(labels, owners, end_pts):
        jmap.setdefault(lab, []).append((k, e, pt))
    junctions = []
    links = []
    for lab in sorted(jmap, key=lambda l: tuple(np.round(np.mean([x[2] for x in jmap[l]],
                                                                    axis=0), 12))):
        inc = jmap[lab]
        pt = np.mean([x[2] for x in inc], axis=0)
        j = Junction(pt, [(k, e) for k, e, _ in inc])
        jidx = len(junctions)
        for k, e, _ in inc:
            pieces[k].ends[e] = jidx
        point_pieces = [k for k, _, _ in inc if pieces[k].curve.kind == "point"]
        others = [(k, e) for k, e, _ in inc if pieces[k].curve.kind != "point"]
        if point_pieces:
            j.kind = "point"
            for pk in point_pieces:
                for k, _ in others:
                    links.append(("piece", k, "piece", pk))
        elif len(others) == 1:
            j.kind = "dangling"
        elif len(others) == 2 and _smooth(pieces, others):
            j.kind = "smooth"
            links.append(("piece", others[0][0], "piece", others[1][0]))
        else:
            j.kind = "corner"
            j.contacts = frozenset().union(*(pieces[k].contacts for k, _ in others))
            for k, _ in others:
                links.append(("corner", jidx, "piece", k))
        junctions.append(j)
    # snap piece end points to their junction points (exact shared nodes for polygonize)
    for p in pieces:
        if p.curve.kind == "segment":
            a = junctions[p.ends[0]].point
            b = junctions[p.ends[1]].point
            p.curve = Curve("segment", a, b, contacts=p.curve.contacts,
                            free_normal=p.curve.free_normal)
    # 6. faces
    faces = _free_faces(pieces, junctions, inside, free_offset)
    for k, p in enumerate(pieces):
        links.append(("face", p.face, "piece", k))
    return BoundaryArrangement(pieces, junctions, faces, links)


def _same_carrier(c1, c2, tol):
    """Whether two candidates lie on one line (segments) or one circle (arcs)."""
    if c1.kind == "segment":
        d1 = c1.tangent(0.0)
        d2 = c2.tangent(0.0)
        if abs(d1[0] * d2[1] - d1[1] * d2[0]) > SMOOTH_ANGLE_TOL:
            return False
        off = c2.a - c1.a
        return abs(d1[0] * off[1] - d1[1] * off[0]) <= SLACK * tol
    if c1.kind == "arc":
        return np.hypot(*(c1.a - c2.a)) <= SLACK * tol and abs(c1.radius - c2.radius) <= SLACK * tol
    return np.hypot(*(c1.a - c2.a)) <= SLACK * tol


def _piece_ends(pieces):
    end_pts, owners = [], []
    for k, p in enumerate(pieces):
        p.ends = [None, None]
        if p.curve.kind == "point":
            end_pts.append(p.curve.a)
            owners.append((k, 0))
        else:
            a, b = p.curve.endpoints()
            end_pts.extend([a, b])
            owners.extend([(k, 0), (k, 1)])
    return end_pts, owners


def _drop_hidden_points(pieces, tol):
    end_pts, owners = _piece_ends(pieces)
    if not end_pts:
        return pieces
    labels = _cluster_points(np.array(end_pts), SLACK * tol)
    at = {}
    for lab, (k, _) in zip(labels, owners):
        at.setdefault(lab, []).append(k)
    drop = set()
    for lab, ks in at.items():
        for k in ks:
            p = pieces[k]
            if p.curve.kind != "point":
                continue
            others = [pieces[o] for o in ks if o != k]
            keys = [frozenset(c.key for c in o.contacts) for o in others]
            own = p.curve.companions
            if not (len(others) == 2 and all(len(kk) == 1 and kk <= own for kk in keys)
                    and keys[0] != keys[1]):
                drop.add(k)
    return [p for k, p in enumerate(pieces) if k not in drop]


def _smooth(pieces, others):
    (k1, e1), (k2, e2) = others
    c1, c2 = pieces[k1].curve, pieces[k2].curve
    # directions pointing away from the junction along each piece
    d1 = c1.tangent(float(e1)) * (1 if e1 == 0 else -1)
    d2 = c2.tangent(float(e2)) * (1 if e2 == 0 else -1)
    cross = float(d1[0] * d2[1] - d1[1] * d2[0])
    return float(d1 @ d2) < 0.0 and abs(cross) < SMOOTH_ANGLE_TOL


def _free_faces(pieces, junctions, inside, free_offset):
    lines = []
    for p in pieces:
        if p.curve.kind == "point":
            continue
        pts = p.curve.polyline()
        pts[0] = junctions[p.ends[0]].point
        pts[-1] = junctions[p.ends[1]].point
        lines.append(LineString(pts))
    polys = list(shapely.get_parts(shapely.polygonize(lines))) if lines else []
    free = []
    for poly in polys:
        rp = poly.point_on_surface()
        if not bool(inside(np.array([[rp.x, rp.y]]))[0]):
            free.append(poly)
    free.sort(key=lambda q: (round(q.representative_point().x, 12),
                             round(q.representative_point().y, 12)))
    faces = [FreeFace(False, None, None, None)]
    for poly in free:
        rp = poly.point_on_surface()
        faces.append(FreeFace(True, np.array([rp.x, rp.y]), float(poly.area), poly))
    prepared = [f.polygon for f in faces[1:]]
    for q in prepared:
        shapely.prepare(q)
    # exact areas: a face bounded by an arc was polygonised through its chords;
    # add back the circular segments between chords and arc, signed by which side
    # of the arc the face lies on (the free side of an arc is outside its circle)
    sliver = {}
    for p in pieces:
        if p.curve.kind != "arc":
            continue
        n = len(p.curve.polyline()) - 1
        delta = p.curve.sweep / n
        seg_area = n * 0.5 * p.curve.radius ** 2 * (delta - math.sin(delta))
        sliver[id(p)] = seg_area
    for p in pieces:
        if p.curve.kind == "point":
            probe = p.curve.a + free_offset * np.asarray(p.curve.free_normal, float)
        else:
            probe = p.curve.at(0.5) + free_offset * p.curve.normal_at(0.5)
        pt = Point(*probe)
        p.face = 0
        for fi, q in enumerate(prepared):
            if q.contains(pt):
                p.face = fi + 1
                break
        if p.face and id(p) in sliver:
            faces[p.face].area -= sliver[id(p)]
    # the unbounded component: a point far outside everything
    if pieces:
        allpts = np.vstack([p.curve.polyline() for p in pieces])
        far = allpts.max(axis=0) + 0.1 * np.ptp(allpts, axis=0) + free_offset
        faces[0].representative = far
    else:
        faces[0].representative = np.zeros(2)
    return faces
