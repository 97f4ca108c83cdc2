"""C-space manifolds of a rotating polygon: (x, y, theta) ruled surfaces and their meets.

Every type A / type B contact sweeps a ruled surface: at each theta a straight
segment (Fig 4.1), applicable on the exact theta-arcs of
:func:`~featuregraph.geometry.planar.applicability_intervals`.  The other
C-obstacles clip it.  This module sweeps theta:

1. Slices.  Exact fixed-theta boundaries (:func:`slice_arrangement`) on a base
   grid, at every *critical* theta where a body edge is antiparallel to an
   obstacle edge (flush edge-edge contacts exist only there), and just either
   side of each critical theta.
2. Events.  Between two neighbouring slices whose *signature* (the contact sets
   of all pieces and corners, and the number of bounded free faces) differs,
   bisect until the gap is below ``min_gap`` radians.  Every change of topology
   of the slice is then bracketed that tightly, so theta-intervals are exact to
   ``min_gap``.
3. Tracking.  Pieces of one contact in neighbouring slices whose extents along
   the contact's own features overlap belong to one surface; corners with the
   same pair of contacts that stay close belong to one two-contact curve; free
   faces that overlap belong to one free component.  Theta wraps around.
4. Meets.  A surface piece that shrinks to nothing between two corners at an
   event is a three-contact point; a corner of a critical slice holding three or
   more contacts is one too.  Pieces of a critical slice holding two contacts are
   the flush edge-edge manifolds.

Manifold dimensions: free components 3, surfaces 2, two-contact curves and
flush segments 1, three-contact points 0.
"""

from __future__ import annotations

import math

import numpy as np
import shapely

from .constraints import stacked_constraints
from .manifolds import Manifold, assign_ids
from .planar import (applicability_intervals, body_features, obstacle_features,
                     polygon_inside, rotation, slice_arrangement)
from .tolerances import CONVERGED, MATCH, NEAR, PROBE, SLACK

__all__ = ["rotating_cspace", "critical_thetas", "DEFAULT_BASE_STEP", "DEFAULT_MIN_GAP"]

#: Base grid spacing of the theta sweep (radians).
DEFAULT_BASE_STEP = math.radians(1.0)
#: Events are bracketed to this many radians.
DEFAULT_MIN_GAP = 1e-8
#: Offset of the slices either side of a critical theta (radians).
CRITICAL_OFFSET = 1e-6

TWO_PI = 2.0 * math.pi


def _wrap(t):
    return (t + math.pi) % TWO_PI - math.pi


def critical_thetas(world, features=None) -> list:
    """Orientations where two contacts can lie on one line.

    These are the thetas where a body edge is antiparallel to an obstacle edge
    (flush edge-edge contacts, and the ends of type A/B applicability), where
    the line through two convex body vertices is parallel to an obstacle edge
    (two type B contacts on one edge), and where the line through two convex
    obstacle vertices is parallel to a body edge (two type A contacts on one
    edge).  Two-contact manifolds at isolated theta happen only here.

    Examples
    --------
    >>> import featuregraph as fg
    >>> thetas = critical_thetas(fg.load_world("triangle-block"))
    >>> len(thetas), round(thetas[0], 6)
    (36, -3.141593)
    """
    features = obstacle_features(world) if features is None else features
    body = body_features(world.moving.vertices)
    phi_b = [math.atan2(m[1], m[0]) for m in body.normals]
    bconv = [body.vertices[i] for i in np.nonzero(body.convex)[0]]
    oconv = [rf.vertices[j] for of in features for rf in of.rings
             for j in np.nonzero(rf.convex)[0]]
    out = set()

    def add(t):
        out.add(round(_wrap(t), 15))

    for of in features:
        for rf in of.rings:
            for n in rf.normals:
                phi_o = math.atan2(n[1], n[0])
                for pb in phi_b:
                    add(phi_o + math.pi - pb)          # R(theta) m = -n
                d_o = math.atan2(n[0], -n[1])          # the edge's direction
                for i in range(len(bconv)):
                    for j in range(i + 1, len(bconv)):
                        u = bconv[j] - bconv[i]
                        base = d_o - math.atan2(u[1], u[0])
                        add(base)
                        add(base + math.pi)
    for i in range(len(oconv)):
        for j in range(i + 1, len(oconv)):
            u = oconv[j] - oconv[i]
            phi_u = math.atan2(u[1], u[0])
            for m in body.normals:
                d_b = math.atan2(m[0], -m[1])
                add(phi_u - d_b)
                add(phi_u - d_b + math.pi)
    # one angle computed two ways differs in the last bits: merge within 1e-12
    merged = []
    for t in sorted(out):
        if not merged or t - merged[-1] > 1e-12:
            merged.append(t)
    if len(merged) > 1 and merged[0] + TWO_PI - merged[-1] <= 1e-12:
        merged.pop()
    return merged


class _Slice:
    __slots__ = ("theta", "arr", "sig", "critical")

    def __init__(self, theta, arr, critical=False):
        self.theta = theta
        self.arr = arr
        self.critical = critical
        pieces = tuple(sorted(tuple(sorted(c.key for c in p.contacts)) for p in arr.pieces))
        corners = tuple(sorted(tuple(sorted(c.key for c in j.contacts))
                               for j in arr.junctions if j.kind == "corner"))
        self.sig = (pieces, corners, len(arr.faces))

    def at_theta(self, theta):
        """The same slice labelled with another (unwrapped) theta."""
        view = _Slice.__new__(_Slice)
        view.theta, view.arr, view.sig, view.critical = theta, self.arr, self.sig, False
        return view


def _piece_extent(world, body, features, contact, piece, theta):
    """Extent [t0, t1] of a piece along its contact's own features (theta-invariant)."""
    R = rotation(theta)
    pts = np.array(piece.curve.endpoints())
    of = features[contact.obstacle].rings[contact.ring]
    if contact.type == "B":
        a = of.vertices[contact.feature]
        b = of.vertices[(contact.feature + 1) % len(of.vertices)]
        world_pts = pts + R @ body.vertices[contact.moving]
    else:
        q = np.asarray(contact.point)
        world_pts = (q - pts) @ R  # body-frame points of the body edge touching q
        a = body.vertices[contact.moving]
        b = body.vertices[(contact.moving + 1) % len(body.vertices)]
    d = b - a
    ts = (world_pts - a) @ d / (d @ d)
    return float(min(ts)), float(max(ts))


class _DSU:
    def __init__(self):
        self.p = {}

    def add(self, x):
        self.p.setdefault(x, x)

    def find(self, x):
        p = self.p
        while p[x] != x:
            p[x] = p[p[x]]
            x = p[x]
        return x

    def union(self, a, b):
        ra, rb = self.find(a), self.find(b)
        if ra != rb:
            if ra < rb:
                self.p[rb] = ra
            else:
                self.p[ra] = rb


def rotating_cspace(world, progress=None, base_step=DEFAULT_BASE_STEP,
                    min_gap=DEFAULT_MIN_GAP):
    """Manifolds and adjacency of a rotating planar polygon among polygons.

    Parameters
    ----------
    world : World
        A planar world whose body is a polygon with ``rotation: true``.
    progress : callable, optional
        ``progress(done, total)`` while slicing the base grid.
    base_step : float
        Base theta grid spacing (radians).
    min_gap : float
        Events are bracketed to this width (radians).

    Returns
    -------
    (list of Manifold, list of (str, str))

    Examples
    --------
    >>> import featuregraph as fg
    >>> manifolds, adjacency = rotating_cspace(fg.load_world("triangle-block"))
    >>> len(manifolds), sorted({m.dimension for m in manifolds})
    (121, [0, 1, 2, 3])
    """
    features = obstacle_features(world)
    body = body_features(world.moving.vertices)
    tol = world.tol.length
    scale = world.scale
    app = applicability_intervals(world, features)
    crit = critical_thetas(world, features)
    n_base = int(math.ceil(TWO_PI / base_step))
    grid = set(-math.pi + (k + 0.5) * TWO_PI / n_base for k in range(n_base))
    for c in crit:
        grid = {g for g in grid if abs(_wrap(g - c)) > 2 * CRITICAL_OFFSET}
        grid.add(_wrap(c - CRITICAL_OFFSET))
        grid.add(_wrap(c + CRITICAL_OFFSET))
    thetas = sorted(grid)

    cache = {}

    def slice_at(th, critical=False):
        if th not in cache:
            cache[th] = _Slice(th, slice_arrangement(world, features, th, body), critical)
        return cache[th]

    slices = []
    for k, th in enumerate(thetas):
        slices.append(slice_at(th))
        if progress is not None:
            progress(k + 1, len(thetas))

    def refine(a, b, depth=0):
        """Slices strictly between a and b (theta b may exceed pi for the wrap gap)."""
        if a.sig == b.sig or (b.theta - a.theta) <= min_gap or depth > 60:
            return []
        if any(a.theta < c < b.theta or a.theta < c + TWO_PI < b.theta for c in crit) and \
                b.theta - a.theta <= 3 * CRITICAL_OFFSET:
            return []
        mid_t = 0.5 * (a.theta + b.theta)
        mid_view = slice_at(_wrap(mid_t)).at_theta(mid_t)
        return refine(a, mid_view, depth + 1) + [mid_view] + refine(mid_view, b, depth + 1)

    seq = []
    for k in range(len(slices)):
        a = slices[k]
        b = slices[(k + 1) % len(slices)]
        if k == len(slices) - 1:
            b = b.at_theta(b.theta + TWO_PI)
        seq.append(a)
        seq.extend(refine(a, b))
    # normalise every slice theta into [-pi, pi)
    for s in seq:
        s.theta = _wrap(s.theta)
    seq.sort(key=lambda s: s.theta)
    crit_slices = [(c, _Slice(c, slice_arrangement(world, features, c, body), True))
                   for c in crit]

    # ------------------------------------------------------------------ tracking
    inside_cache = {}

    def inside_at(th):
        if th not in inside_cache:
            inside_cache[th] = polygon_inside(world, th, SLACK * tol)
        return inside_cache[th]

    dsu = _DSU()
    n = len(seq)
    extents = {}
    for si, s in enumerate(seq):
        for pi_, p in enumerate(s.arr.pieces):
            dsu.add(("p", si, pi_))
            if len(p.contacts) == 1:
                (c,) = p.contacts
                extents[(si, pi_)] = _piece_extent(world, body, features, c, p, s.theta)
        for ji, j in enumerate(s.arr.junctions):
            if _is_curve_point(j):
                dsu.add(("c", si, ji))
        for fi in range(1, len(s.arr.faces)):
            dsu.add(("f", si, fi))
    dsu.add(("f", -1, 0))
    events = []  # (slice a, slice b) pairs that bracket a change
    for si in range(n):
        sj = (si + 1) % n
        a, b = seq[si], seq[sj]
        gap = (b.theta - a.theta) % TWO_PI
        _link(dsu, a, b, si, sj, extents, tol, scale, gap, inside_at)
        if a.sig != b.sig:
            events.append((si, sj))

    # ------------------------------------------------------------------ components
    comps = {}
    for key in list(dsu.p):
        comps.setdefault(dsu.find(key), []).append(key)
    records = []
    for root, members in comps.items():
        kind = root[0]
        if kind == "f":
            if root == ("f", -1, 0) or any(m == ("f", -1, 0) for m in members):
                continue
        records.append((root, members))
    # free components
    manifolds_raw = []   # (contacts, dim, sortkey, geometry, theta list, root)
    unbounded_geo = {"type": "region", "bounded": False}
    manifolds_raw.append(((), 3, (0,), unbounded_geo, None, ("f", -1, 0)))
    for root, members in records:
        kind = root[0]
        thetas_m = sorted({seq[m[1]].theta for m in members})
        if kind == "f":
            m0 = min(members, key=lambda m: seq[m[1]].theta)
            face = seq[m0[1]].arr.faces[m0[2]]
            geo = {"type": "region", "bounded": True,
                   "representative_point": [float(face.representative[0]),
                                            float(face.representative[1]),
                                            float(seq[m0[1]].theta)]}
            manifolds_raw.append(((), 3, (1, round(seq[m0[1]].theta, 12)), geo, thetas_m, root))
        elif kind == "p":
            s0 = seq[members[0][1]]
            piece = s0.arr.pieces[members[0][2]]
            contacts = tuple(sorted(piece.contacts))
            geo = _surface_geometry(seq, members)
            manifolds_raw.append((contacts, 2, (round(min(thetas_m), 12),), geo, thetas_m,
                                  root))
        else:
            s0 = seq[members[0][1]]
            junc = s0.arr.junctions[members[0][2]]
            contacts = tuple(sorted(junc.contacts))
            geo = _curve_geometry(seq, members)
            dim = 1 if len(contacts) == 2 else 0
            manifolds_raw.append((contacts, dim, (round(min(thetas_m), 12),), geo, thetas_m,
                                  root))
    root_to_raw = {raw[5]: i for i, raw in enumerate(manifolds_raw)}
    adjacency_roots = set()

    def adj(ra, rb):
        if ra != rb:
            adjacency_roots.add((ra, rb) if ra < rb else (rb, ra))

    # adjacency inside slices: pieces bound faces, corners join pieces
    for si, s in enumerate(seq):
        for pi_, p in enumerate(s.arr.pieces):
            proot = dsu.find(("p", si, pi_))
            froot = dsu.find(("f", si, p.face)) if p.face else dsu.find(("f", -1, 0))
            adj(proot, froot)
        for ka, a_, kb, b_ in s.arr.links:
            if ka == "corner" and kb == "piece":
                if _is_curve_point(s.arr.junctions[a_]):
                    adj(dsu.find(("c", si, a_)), dsu.find(("p", si, b_)))
            elif ka == "piece" and kb == "piece":
                adj(dsu.find(("p", si, a_)), dsu.find(("p", si, b_)))

    # events: vanishing pieces between corners of three distinct contacts
    extra = []   # (contacts, point(x, y, theta), roots to link)
    for si, sj in events:
        for side, other in ((si, sj), (sj, si)):
            s = seq[side]
            for pi_, p in enumerate(s.arr.pieces):
                if p.curve.kind != "segment" or p.curve.length() > NEAR * tol:
                    continue
                ends = [s.arr.junctions[e] for e in p.ends]
                if any(e.kind != "corner" for e in ends):
                    continue
                contacts = frozenset().union(*(e.contacts for e in ends))
                if len(contacts) < 3:
                    continue
                pt = p.curve.at(0.5)
                th = 0.5 * (seq[si].theta + (seq[si].theta + ((seq[sj].theta - seq[si].theta)
                                                             % TWO_PI)))
                roots = [dsu.find(("p", side, pi_))]
                roots += [dsu.find(("c", side, e)) for e in p.ends
                          if _is_curve_point(s.arr.junctions[e])]
                for ji, j in enumerate(seq[other].arr.junctions):
                    if _is_curve_point(j) and j.contacts <= contacts and \
                            np.hypot(*(j.point - pt)) < MATCH * tol:
                        roots.append(dsu.find(("c", other, ji)))
                extra.append((tuple(sorted(contacts)), (float(pt[0]), float(pt[1]),
                                                       float(_wrap(th))), roots))
    # corners of generic slices that already hold three contacts (the piece between
    # two corners is shorter than the tolerance inside an event bracket)
    for si, s in enumerate(seq):
        for ji, j in enumerate(s.arr.junctions):
            if j.kind != "corner" or len(j.contacts) < 3:
                continue
            roots = [dsu.find(("p", si, k)) for k, _ in j.pieces]
            for sk in ((si - 1) % n, (si + 1) % n):
                for jj, k in enumerate(seq[sk].arr.junctions):
                    if _is_curve_point(k) and k.contacts <= j.contacts and \
                            np.hypot(*(k.point - j.point)) < MATCH * tol:
                        roots.append(dsu.find(("c", sk, jj)))
            extra.append((tuple(sorted(j.contacts)),
                          (float(j.point[0]), float(j.point[1]), float(s.theta)), roots))
    extra = _merge_points(extra, MATCH * tol)
    # critical slices: flush pieces (2 contacts) and corners with >= 3 contacts
    for c, cs_ in crit_slices:
        near = [si for si, s in enumerate(seq) if abs(_wrap(s.theta - c)) <= 2 * CRITICAL_OFFSET]
        flush_idx = {}
        for pi_, p in enumerate(cs_.arr.pieces):
            if len(p.contacts) < 2:
                continue
            roots = []
            for si in near:
                for pj, q in enumerate(seq[si].arr.pieces):
                    if q.contacts <= p.contacts and _segments_close(p.curve, q.curve,
                                                                    NEAR * tol):
                        roots.append(dsu.find(("p", si, pj)))
            a, b = p.curve.endpoints()
            flush_idx[pi_] = ("flush", float(c), pi_)
            roots.append(flush_idx[pi_])   # a self-reference: names the record
            extra.append((tuple(sorted(p.contacts)),
                          {"type": "segment", "theta": float(c), "start": [float(v) for v in a],
                           "end": [float(v) for v in b]}, roots))
        for ji, j in enumerate(cs_.arr.junctions):
            if j.kind != "corner" or len(j.contacts) < 3:
                continue
            roots = []
            for si in near:
                for jj, k in enumerate(seq[si].arr.junctions):
                    if _is_curve_point(k) and k.contacts <= j.contacts and \
                            np.hypot(*(k.point - j.point)) < NEAR * tol:
                        roots.append(dsu.find(("c", si, jj)))
            linked_flush = [flush_idx[pk] for pk, _ in j.pieces if pk in flush_idx]
            extra.append((tuple(sorted(j.contacts)),
                          (float(j.point[0]), float(j.point[1]), float(c)),
                          roots + linked_flush))

    # three-contact points: solve C_i(x, y, theta) = 0 exactly (Newton, eq. 8.33/8.35)
    extra = [(contacts, where if isinstance(where, dict) else
              _solve_point(world, contacts, where, tol), roots)
             for contacts, where, roots in extra]
    extra = _merge_points(extra, PROBE * tol)
    # assemble
    recs = []
    for contacts, dim, skey, geo, ths, root in manifolds_raw:
        recs.append((contacts, dim, skey, (geo, ths)))
    base = len(recs)
    for contacts, where, roots in extra:
        if isinstance(where, dict):
            recs.append((contacts, 1, (round(where["theta"], 12), tuple(where["start"])),
                         (where, None)))
        else:
            recs.append((contacts, 0, (round(where[2], 12), where[0], where[1]),
                         ({"type": "point", "point": list(where)}, None)))
    ids = assign_ids(recs)
    manifolds = []
    for i, (contacts, dim, _, (geo, ths)) in enumerate(recs):
        if i == 0:
            intervals = [[-math.pi, math.pi]]
        elif ths is None:
            th = geo["theta"] if geo["type"] == "segment" else geo["point"][2]
            intervals = [[th, th]]
        else:
            intervals = _theta_intervals(ths, seq, min_gap, app, contacts)
        manifolds.append(Manifold(ids[i], dim, contacts, geo, intervals))
    pairs = set()
    for ra, rb in adjacency_roots:
        ia, ib = root_to_raw.get(ra), root_to_raw.get(rb)
        if ia is not None and ib is not None and ia != ib:
            pairs.add(tuple(sorted((ids[ia], ids[ib]))))
    token_id = {}
    for k, (_, where, roots) in enumerate(extra):
        if isinstance(where, dict):
            for r in roots:
                if isinstance(r, tuple) and r and r[0] == "flush":
                    token_id[r] = ids[base + k]
    for k, (_, _, roots) in enumerate(extra):
        me = ids[base + k]
        for r in roots:
            if isinstance(r, tuple) and r and r[0] == "flush":
                other = token_id[r]
            else:
                idx = root_to_raw.get(r)
                if idx is None:
                    continue
                other = ids[idx]
            if other != me:
                pairs.add(tuple(sorted((me, other))))
    manifolds.sort(key=lambda m: (bool(m.contacts), -m.dimension, m.id))
    return manifolds, sorted(pairs)


def _is_curve_point(j):
    """A junction of a generic slice that lies on a two-contact curve."""
    return j.kind == "corner" and len(j.contacts) == 2


def _solve_point(world, contacts, where, tol):
    """Refine a multi-contact point by Gauss-Newton on its constraint functions."""
    x = np.array(where, float)
    for _ in range(30):
        values, cot, _ = stacked_constraints(world, contacts, x)
        step, *_ = np.linalg.lstsq(cot, -values, rcond=None)
        x = x + step
        if np.linalg.norm(step[:2]) < CONVERGED * tol and abs(step[2]) < 1e-14:
            break
    x[2] = _wrap(x[2])
    return (float(x[0]), float(x[1]), float(x[2]))


def _merge_points(extra, dist):
    """Merge three-contact point records with one contact set that are the same point."""
    out = []
    for contacts, where, roots in extra:
        if isinstance(where, dict):
            out.append((contacts, where, list(roots)))
            continue
        for k, (c2, w2, r2) in enumerate(out):
            if not isinstance(w2, dict) and c2 == contacts and abs(_wrap(w2[2] - where[2])) < 1e-5 and \
                    math.hypot(w2[0] - where[0], w2[1] - where[1]) < dist:
                out[k] = (c2, w2, r2 + roots)
                break
        else:
            out.append((contacts, where, list(roots)))
    return out


def _segments_close(c1, c2, tol):
    a1, b1 = c1.endpoints()
    line = shapely.LineString([a1, b1])
    a2, b2 = c2.endpoints()
    return line.distance(shapely.Point(a2)) < tol or line.distance(shapely.Point(b2)) < tol


def _link(dsu, a, b, si, sj, extents, tol, scale, gap, inside_at=None):
    """Join the pieces, corners and faces of neighbouring slices a and b."""
    # pieces of one contact whose extents overlap
    by_contact = {}
    for pi_, p in enumerate(b.arr.pieces):
        if len(p.contacts) == 1:
            by_contact.setdefault(p.contacts, []).append(pi_)
    slack = 1e-6 + 4.0 * gap
    for pi_, p in enumerate(a.arr.pieces):
        if len(p.contacts) != 1:
            continue
        ea = extents[(si, pi_)]
        for pj in by_contact.get(p.contacts, []):
            eb = extents[(sj, pj)]
            if ea[0] <= eb[1] + slack and eb[0] <= ea[1] + slack:
                dsu.union(("p", si, pi_), ("p", sj, pj))
    # corners with the same contacts that stay close (nearest match)
    bound = 10.0 * scale * gap + NEAR * tol
    cb = {}
    for ji, j in enumerate(b.arr.junctions):
        if _is_curve_point(j):
            cb.setdefault(j.contacts, []).append(ji)
    for ji, j in enumerate(a.arr.junctions):
        if not _is_curve_point(j):
            continue
        best, bestd = None, math.inf
        for jj in cb.get(j.contacts, []):
            d = float(np.hypot(*(b.arr.junctions[jj].point - j.point)))
            if d < bestd:
                best, bestd = jj, d
        if best is not None and bestd <= bound:
            dsu.union(("c", si, ji), ("c", sj, best))
    # corners born or dying in pairs (a two-contact curve turning in theta)
    if a.sig != b.sig:
        for s, idx in ((a, si), (b, sj)):
            by = {}
            for ji, j in enumerate(s.arr.junctions):
                if _is_curve_point(j):
                    by.setdefault(j.contacts, []).append(ji)
            for contacts, js in by.items():
                for x in range(len(js)):
                    for y in range(x + 1, len(js)):
                        pa, pb = s.arr.junctions[js[x]].point, s.arr.junctions[js[y]].point
                        if np.hypot(*(pa - pb)) < bound:
                            dsu.union(("c", idx, js[x]), ("c", idx, js[y]))
    # free faces that overlap
    for fa in range(1, len(a.arr.faces)):
        pa = a.arr.faces[fa].polygon
        for fb in range(1, len(b.arr.faces)):
            if pa.intersects(b.arr.faces[fb].polygon) and \
                    pa.intersection(b.arr.faces[fb].polygon).area > 0:
                dsu.union(("f", si, fa), ("f", sj, fb))
    # a bounded face of one slice that is free but in no bounded face of the other
    # slice lies in that slice's unbounded face
    if inside_at is not None:
        for s, idx, o, oidx in ((a, si, b, sj), (b, sj, a, si)):
            for fa in range(1, len(s.arr.faces)):
                rp = s.arr.faces[fa].representative
                if bool(inside_at(o.theta)(rp[None, :])[0]):
                    continue
                pt = shapely.Point(*rp)
                if not any(o.arr.faces[fb].polygon.contains(pt)
                           for fb in range(1, len(o.arr.faces))):
                    dsu.union(("f", idx, fa), ("f", -1, 0))


def _theta_intervals(ths, seq, min_gap, app, contacts):
    """Merge the sorted slice thetas of a component into intervals.

    Neighbouring slices of the sweep belong to one interval; an interval end
    next to an applicability end of the manifold's contact is snapped to that
    exact value.
    """
    all_thetas = [s.theta for s in seq]
    pos = {t: i for i, t in enumerate(all_thetas)}
    idx = sorted(pos[t] for t in ths)
    n = len(all_thetas)
    if len(idx) == n:
        return [[-math.pi, math.pi]]
    present = set(idx)
    runs = []
    for i in idx:
        if (i - 1) % n not in present:
            j = i
            while (j + 1) % n in present and (j + 1) % n != i:
                j = (j + 1) % n
            runs.append((i, j))
    ends = []
    if len(contacts) == 1:
        ends = [e for iv in app.get(contacts[0].key, []) for e in iv]
    out = []
    for i, j in runs:
        lo, hi = all_thetas[i], all_thetas[j]
        # the true ends lie within the gap to the next slice: snap to an
        # applicability end there, or take the gap's midpoint
        prev_t = all_thetas[(i - 1) % n]
        next_t = all_thetas[(j + 1) % n]
        lo = _snap(prev_t, lo, ends)
        hi = _snap(hi, next_t, ends)
        if hi < lo:
            if lo < math.pi:
                out.append([lo, math.pi])
            if hi > -math.pi:
                out.append([-math.pi, hi])
        else:
            out.append([lo, hi])
    return sorted(out)


def _snap(a, b, ends):
    gap = (b - a) % TWO_PI
    for e in ends:
        if (e - a) % TWO_PI <= gap:
            return e
    return _wrap(a + 0.5 * gap)


def _surface_geometry(seq, members, max_samples=9):
    rows = sorted(((seq[m[1]].theta, seq[m[1]].arr.pieces[m[2]]) for m in members),
                  key=lambda r: r[0])
    pick = np.unique(np.linspace(0, len(rows) - 1, min(max_samples, len(rows))).round()
                     .astype(int))
    samples = []
    for k in pick:
        th, p = rows[k]
        a, b = p.curve.endpoints()
        samples.append({"theta": float(th), "start": [float(v) for v in a],
                        "end": [float(v) for v in b]})
    return {"type": "ruled-surface", "samples": samples}


def _curve_geometry(seq, members, max_samples=17):
    rows = sorted(((seq[m[1]].theta, seq[m[1]].arr.junctions[m[2]].point) for m in members),
                  key=lambda r: r[0])
    pick = np.unique(np.linspace(0, len(rows) - 1, min(max_samples, len(rows))).round()
                     .astype(int))
    return {"type": "curve", "samples": [[float(rows[k][1][0]), float(rows[k][1][1]),
                                          float(rows[k][0])] for k in pick]}
