"""Planar features and fixed-orientation C-space slices.

Obstacle features (edges with free-side normals, convex and reflex vertices)
are computed against each obstacle's *own* boundary rings, never against a
convex decomposition, so no seam ever becomes a contact.

For a body at a fixed orientation the C-space slice is the (x, y) plane and
every contact sweeps a curve:

* point / disk: an edge offset by the radius along its free normal (``edge``
  contact), an arc of radius ``r`` around a convex corner (``vertex``; an
  isolated point for a point robot);
* polygon: type B, moving vertex ``p`` on obstacle edge ``e``: the segment
  ``e - R p`` (eq. 8.33 at fixed theta), applicable when both body edges at
  ``p`` lie on the free side of ``e``; type A, obstacle vertex ``q`` on moving
  edge ``k``: the segment ``q - R k`` (eq. 8.35), applicable when both
  obstacle edges at ``q`` lie outside the body's edge.

:func:`slice_arrangement` turns the candidates into the exact boundary with
:func:`~featuregraph.geometry.arrangement.arrange`, using an independent
inside test (shapely distances to the real obstacles, or the placed body
shrunk by the tolerance intersected with them).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import shapely
from shapely.ops import unary_union

from .arrangement import Curve, arrange
from .component_specs import rotation
from .contacts import Contact
from .manifolds import Manifold, assign_ids, clean_float
from .tolerances import SLACK

__all__ = [
    "boundary_distance",
    "RingFeatures",
    "ObstacleFeatures",
    "BodyFeatures",
    "obstacle_features",
    "body_features",
    "rotation",
    "point_disk_candidates",
    "polygon_candidates",
    "point_disk_inside",
    "polygon_inside",
    "slice_arrangement",
    "applicability_intervals",
    "manifolds_from_arrangement",
    "planar_cspace",
    "place_polygon",
    "signed_distance_2d",
]

_X = np.array([[0.0, -1.0], [1.0, 0.0]])  # the cross-product matrix X of eq. 8.36


def place_polygon(vertices, x, y, theta=0.0) -> np.ndarray:
    """World coordinates ``R(theta) v + (x, y)`` of body-frame vertices (eq. 8.30).

    Examples
    --------
    >>> import numpy as np
    >>> place_polygon([[0, 0], [1, 0], [0, 1]], 2.0, 1.0, np.pi / 2).round(12).tolist()
    [[2.0, 1.0], [2.0, 2.0], [1.0, 1.0]]
    """
    c, s = math.cos(theta), math.sin(theta)
    v = np.asarray(vertices, float)
    return v @ np.array([[c, s], [-s, c]]) + np.array([x, y])


def signed_distance_2d(polygon, x, y) -> float:
    """Signed distance from (x, y) to a shapely polygon: negative inside.

    Examples
    --------
    >>> import numpy as np, featuregraph as fg
    >>> world = fg.load_world("point-hole")
    >>> hole = world.obstacles[0].polygon
    >>> round(signed_distance_2d(hole, 0.0, 0.02), 6), round(signed_distance_2d(hole, 0.0, -0.02), 6)
    (0.020616, -0.01)
    """
    pt = shapely.Point(x, y)
    d = polygon.boundary.distance(pt)
    return -d if polygon.contains(pt) else d


def _signed_area(v):
    x, y = v[:, 0], v[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))


@dataclass(frozen=True)
class RingFeatures:
    """Edges and vertices of one ring of an obstacle.

    Attributes
    ----------
    vertices : numpy.ndarray
        ``(n, 2)`` in file order.
    normals : numpy.ndarray
        ``(n, 2)``; row ``j`` is edge ``j``'s unit normal pointing out of the
        obstacle (into free space).
    offsets : numpy.ndarray
        ``normals[j] . x = offsets[j]`` on edge ``j``.
    convex : numpy.ndarray of bool
        Vertex ``j`` is convex seen from the obstacle (a corner the body can
        touch alone).
    reflex : numpy.ndarray of bool
        Vertex ``j`` is reflex (a concave corner of the obstacle).

    Examples
    --------
    >>> import numpy as np, featuregraph as fg
    >>> world = fg.load_world("point-hole")
    >>> ring = obstacle_features(world)[0].rings[0]
    >>> len(ring.vertices), int(ring.convex.sum()), int(ring.reflex.sum())
    (8, 6, 2)
    """

    vertices: np.ndarray
    normals: np.ndarray
    offsets: np.ndarray
    convex: np.ndarray
    reflex: np.ndarray


@dataclass(frozen=True)
class ObstacleFeatures:
    """Features of one planar obstacle: one :class:`RingFeatures` per ring.

    Examples
    --------
    >>> import numpy as np, featuregraph as fg
    >>> world = fg.load_world("point-hole")
    >>> feats = obstacle_features(world)[0]
    >>> feats.index, len(feats.rings)
    (0, 1)
    """

    index: int
    rings: list


def _ring_features(v, interior_left: bool, angle_tol=1e-12):
    d = np.roll(v, -1, axis=0) - v
    L = np.linalg.norm(d, axis=1)
    right = np.stack([d[:, 1], -d[:, 0]], axis=1) / L[:, None]
    normals = right if interior_left else -right
    offsets = np.einsum("ij,ij->i", normals, v)
    dprev = np.roll(d, 1, axis=0)
    cross = (dprev[:, 0] * d[:, 1] - dprev[:, 1] * d[:, 0]) / (np.roll(L, 1) * L)
    s = 1.0 if interior_left else -1.0
    return RingFeatures(v, normals, offsets, s * cross > angle_tol, s * cross < -angle_tol)


def obstacle_features(world) -> list:
    """Features of every obstacle of a planar world.

    Examples
    --------
    >>> import numpy as np, featuregraph as fg
    >>> world = fg.load_world("point-hole")
    >>> [len(f.rings) for f in obstacle_features(world)]
    [1]
    """
    out = []
    for i, ob in enumerate(world.obstacles):
        rings = []
        for k, ring in enumerate(ob.rings):
            ccw = _signed_area(ring) > 0
            interior_left = ccw if k == 0 else not ccw
            rings.append(_ring_features(np.asarray(ring, float), interior_left))
        out.append(ObstacleFeatures(i, rings))
    return out


@dataclass(frozen=True)
class BodyFeatures:
    """Features of a moving polygon in its body frame.

    Attributes
    ----------
    vertices : numpy.ndarray
        ``(n, 2)`` body-frame vertices in file order.
    normals, offsets : numpy.ndarray
        Outward unit normal of body edge ``k`` and ``normals[k] . v = offsets[k]``.
    convex : numpy.ndarray of bool
        Convex body vertices (only these can touch an obstacle edge alone).

    Examples
    --------
    >>> body = body_features([[0, 0], [0.02, 0], [0, 0.01]])
    >>> len(body.vertices), body.normals.shape
    (3, (3, 2))
    """

    vertices: np.ndarray
    normals: np.ndarray
    offsets: np.ndarray
    convex: np.ndarray


def body_features(vertices) -> BodyFeatures:
    """Features of a moving polygon given its body-frame vertices.

    Examples
    --------
    >>> body = body_features([[0, 0], [0.02, 0], [0, 0.01]])
    >>> bool(body.convex.all())
    True
    """
    v = np.asarray(vertices, float)
    rf = _ring_features(v, _signed_area(v) > 0)
    return BodyFeatures(v, rf.normals, rf.offsets, rf.convex)


# ----------------------------------------------------------------------------- candidates

def point_disk_candidates(features, radius: float) -> list:
    """Candidate curves for a point (``radius == 0``) or disk among obstacles.

    Returns
    -------
    list of Curve
        One offset segment per obstacle edge, one arc (or point) per convex
        obstacle vertex, each carrying its single contact.

    Examples
    --------
    >>> import numpy as np, featuregraph as fg
    >>> world = fg.load_world("point-hole")
    >>> cands = point_disk_candidates(obstacle_features(world), 0.0)
    >>> len(cands), sorted({c.kind for c in cands})
    (14, ['point', 'segment'])
    """
    out = []
    for of in features:
        for k, rf in enumerate(of.rings):
            n = len(rf.vertices)
            for j in range(n):
                nrm = rf.normals[j]
                a = rf.vertices[j] + radius * nrm
                b = rf.vertices[(j + 1) % n] + radius * nrm
                c = Contact(f"E{of.index}.{k}.{j}", "edge", of.index, k, j,
                            normal=tuple(nrm), offset=float(rf.offsets[j]))
                out.append(Curve("segment", a, b, contacts=frozenset([c]), free_normal=nrm))
            for j in np.nonzero(rf.convex)[0]:
                j = int(j)
                v = rf.vertices[j]
                c = Contact(f"V{of.index}.{k}.{j}", "vertex", of.index, k, j,
                            point=tuple(v))
                n_in, n_out = rf.normals[j - 1], rf.normals[j]
                if radius > 0:
                    a0 = math.atan2(n_in[1], n_in[0])
                    a1 = math.atan2(n_out[1], n_out[0])
                    sweep = (a1 - a0) % (2 * math.pi)
                    if sweep > math.pi:  # traversal with the interior on the right
                        a0, sweep = a1, 2 * math.pi - sweep
                    out.append(Curve("arc", v.copy(), None, radius, a0, sweep,
                                     frozenset([c])))
                else:
                    bis = n_in + n_out
                    bis = bis / np.linalg.norm(bis)
                    own = frozenset([f"E{of.index}.{k}.{(j - 1) % n}", f"E{of.index}.{k}.{j}"])
                    out.append(Curve("point", v.copy(), contacts=frozenset([c]),
                                     free_normal=bis, companions=own))
    return out


def polygon_candidates(features, body: BodyFeatures, theta: float, angle_tol=1e-9) -> list:
    """Type A and type B candidate segments for a polygon at orientation ``theta``.

    Parameters
    ----------
    features : list of ObstacleFeatures
    body : BodyFeatures
    theta : float
        Body orientation (radians).
    angle_tol : float
        A neighbouring edge within this angle of the contact line still counts
        as on the free side (flush contacts are applicable at their theta).

    Returns
    -------
    list of Curve
        Segments in the (x, y) slice; a type B segment is ``e - R p``, a type A
        segment is ``q - R k``.

    Examples
    --------
    >>> import numpy as np, featuregraph as fg
    >>> world = fg.load_world("point-hole")
    >>> body = body_features([[0, 0], [0.02, 0], [0, 0.01]])
    >>> len(polygon_candidates(obstacle_features(world), body, 0.0))
    21
    """
    R = rotation(theta)
    w = body.vertices @ R.T
    m = body.normals @ R.T
    nb = len(w)
    wd_next = np.roll(w, -1, axis=0) - w
    wd_prev = np.roll(w, 1, axis=0) - w
    wd_next /= np.linalg.norm(wd_next, axis=1)[:, None]
    wd_prev /= np.linalg.norm(wd_prev, axis=1)[:, None]
    out = []
    for of in features:
        for k, rf in enumerate(of.rings):
            v = rf.vertices
            n = len(v)
            # type B: moving vertex i on obstacle edge j
            for j in range(n):
                nrm = rf.normals[j]
                ok = (wd_next @ nrm >= -angle_tol) & (wd_prev @ nrm >= -angle_tol) & body.convex
                for i in np.nonzero(ok)[0]:
                    i = int(i)
                    c = Contact(f"B{of.index}.{k}.{j}/v{i}", "B", of.index, k, j, i,
                                normal=tuple(nrm), offset=float(rf.offsets[j]))
                    out.append(Curve("segment", v[j] - w[i], v[(j + 1) % n] - w[i],
                                     contacts=frozenset([c]), free_normal=nrm))
            # type A: obstacle vertex j on moving edge i
            ud_next = np.roll(v, -1, axis=0) - v
            ud_prev = np.roll(v, 1, axis=0) - v
            ud_next /= np.linalg.norm(ud_next, axis=1)[:, None]
            ud_prev /= np.linalg.norm(ud_prev, axis=1)[:, None]
            for j in np.nonzero(rf.convex)[0]:
                j = int(j)
                ok = (m @ ud_next[j] >= -angle_tol) & (m @ ud_prev[j] >= -angle_tol)
                for i in np.nonzero(ok)[0]:
                    i = int(i)
                    c = Contact(f"A{of.index}.{k}.{j}/e{i}", "A", of.index, k, j, i,
                                point=tuple(v[j]),
                                extra=(("moving_normal", tuple(float(x) for x in body.normals[i])),
                                       ("moving_offset", float(body.offsets[i]))))
                    out.append(Curve("segment", v[j] - w[i], v[j] - w[(i + 1) % nb],
                                     contacts=frozenset([c]), free_normal=-m[i]))
    return out


# ----------------------------------------------------------------------------- inside tests

def _union(world):
    u = unary_union([ob.polygon for ob in world.obstacles])
    shapely.prepare(u)
    return u


def boundary_distance(region):
    """``f(points (N, 2)) -> (N,)``: the distance from each point to the boundary
    of the shapely ``region`` (infinite where it has none), from an R-tree of the
    boundary's segments: the same numbers as shapely's distance to the whole
    boundary, in O(log n) a point instead of O(n).

    Examples
    --------
    >>> import numpy as np, shapely
    >>> f = boundary_distance(shapely.box(0.0, 0.0, 1.0, 1.0))
    >>> f(np.array([[0.5, 0.25], [2.0, 0.5]])).tolist()
    [0.25, 1.0]
    """
    segs = [np.stack([c[:-1], c[1:]], axis=1) for c in
            (shapely.get_coordinates(p) for p in shapely.get_parts(region.boundary))
            if len(c) > 1]
    tree = shapely.STRtree(shapely.linestrings(np.concatenate(segs))) if segs else None

    def distance(pts):
        out = np.full(len(pts), np.inf)
        if tree is not None and len(pts):
            (which, _), d = tree.query_nearest(shapely.points(pts), return_distance=True,
                                               all_matches=False)
            out[which] = d
        return out

    return distance


def point_disk_inside(world, pen_tol: float):
    """Inside test for a point or disk: signed distance to the obstacles < r - tol.

    Returns
    -------
    callable
        ``f(points (N, 2)) -> bool (N,)``.

    Examples
    --------
    >>> import numpy as np, featuregraph as fg
    >>> world = fg.load_world("point-hole")
    >>> inside = point_disk_inside(world, world.tol.length)
    >>> inside(np.array([[0.0, -0.02], [0.0, 0.02]])).tolist()
    [True, False]
    """
    union = _union(world)
    distance = boundary_distance(union)
    r = world.moving.radius

    def inside(pts):
        pts = np.asarray(pts, float)
        if len(pts) == 0:
            return np.zeros(0, bool)
        d = distance(pts)
        sd = np.where(shapely.contains_xy(union, pts[:, 0], pts[:, 1]), -d, d)
        return sd < r - pen_tol

    return inside


def polygon_inside(world, theta: float, pen_tol: float):
    """Inside test for a polygon at ``theta``: the placed body shrunk by the
    tolerance intersects the obstacles.

    Returns
    -------
    callable
        ``f(points (N, 2)) -> bool (N,)``.

    Examples
    --------
    >>> import numpy as np, featuregraph as fg
    >>> peg = fg.load_world("peg-in-hole")
    >>> inside = polygon_inside(peg, 0.0, peg.tol.length)
    >>> inside(np.array([peg.start_pose[:2]])).tolist()
    [False]
    """
    union = _union(world)
    body = shapely.Polygon(world.moving.vertices).buffer(-pen_tol, join_style="mitre")
    bv = np.asarray(body.exterior.coords)
    local = bv @ rotation(theta).T

    def inside(pts):
        pts = np.asarray(pts, float)
        if len(pts) == 0:
            return np.zeros(0, bool)
        coords = local[None, :, :] + pts[:, None, :]
        polys = shapely.polygons(coords)
        return shapely.intersects(union, polys)

    return inside


def slice_arrangement(world, features=None, theta: float = 0.0, body=None, progress=None):
    """The exact C-obstacle boundary of a planar world at orientation ``theta``.

    Parameters
    ----------
    world : World
        A planar world.
    features : list of ObstacleFeatures, optional
        Precomputed :func:`obstacle_features`.
    theta : float
        Orientation of a polygon body (ignored for points and disks).
    body : BodyFeatures, optional
        Precomputed :func:`body_features`.
    progress : callable, optional
        ``progress(done, total)`` while candidates are split (see
        :func:`~featuregraph.geometry.arrangement.arrange`).

    Returns
    -------
    BoundaryArrangement

    Examples
    --------
    >>> import numpy as np, featuregraph as fg
    >>> world = fg.load_world("point-hole")
    >>> arr = slice_arrangement(world)
    >>> len(arr.pieces), len(arr.junctions)
    (14, 8)
    """
    features = obstacle_features(world) if features is None else features
    tol = world.tol.length
    cands, inside = world.kind.slice_problem(world, features, theta, body, SLACK * tol)
    return arrange(cands, inside, tol, progress=progress)


def _half_circle(center):
    """The theta-arc [center - pi/2, center + pi/2] as (start, length)."""
    return (center - math.pi / 2, math.pi)


def _intersect_arcs(a, b):
    """Intersection of two circular arcs given as (start, length <= pi)."""
    (s1, l1), (s2, l2) = a, b
    d = (s2 - s1) % (2 * math.pi)
    out = []
    # arc b starts inside arc a
    if d <= l1:
        out.append((s2, min(l2, l1 - d)))
    # arc a starts inside arc b
    e = (s1 - s2) % (2 * math.pi)
    if e <= l2 and e > 0:
        out.append((s1, min(l1, l2 - e)))
    return [x for x in out if x[1] >= 0]


def _to_intervals(arcs):
    out = []
    for s, length in arcs:
        lo = (s + math.pi) % (2 * math.pi) - math.pi
        hi = lo + length
        if hi <= math.pi:
            out.append([lo, hi])
        else:
            out.append([lo, math.pi])
            out.append([-math.pi, hi - 2 * math.pi])
    return sorted(out)


def applicability_intervals(world, features=None) -> dict:
    """Theta-intervals where each type A / type B contact of a rotating polygon applies.

    The normal-cone condition: a moving vertex p can rest on an obstacle edge
    with normal n only while both body edges at p lie on the free side,
    ``n . R(theta) u >= 0`` for the two edge directions u at p; an obstacle
    vertex q can rest on a moving edge with body normal m only while
    ``R(theta) m . u >= 0`` for the two obstacle edge directions u at q.  Each
    condition is a half circle in theta; their intersection is one arc.

    Returns
    -------
    dict
        Contact key -> sorted list of ``[lo, hi]`` in [-pi, pi] (an arc through
        +-pi is split in two).  Contacts that never apply are absent.

    Examples
    --------
    >>> import featuregraph as fg
    >>> intervals = applicability_intervals(fg.load_world("peg-in-hole"))
    >>> [round(v, 6) for v in intervals["B0.0.0/v0"][0]]
    [-3.141593, -1.570796]
    """
    features = obstacle_features(world) if features is None else features
    body = body_features(world.moving.vertices)
    bv = body.vertices
    nb = len(bv)
    out = {}
    for of in features:
        for k, rf in enumerate(of.rings):
            v = rf.vertices
            n = len(v)
            for j in range(n):
                phi_n = math.atan2(rf.normals[j][1], rf.normals[j][0])
                for i in np.nonzero(body.convex)[0]:
                    i = int(i)
                    arcs = None
                    for u in (bv[(i + 1) % nb] - bv[i], bv[i - 1] - bv[i]):
                        half = _half_circle(phi_n - math.atan2(u[1], u[0]))
                        arcs = [half] if arcs is None else \
                            [x for a in arcs for x in _intersect_arcs(a, half)]
                    if arcs:
                        out[f"B{of.index}.{k}.{j}/v{i}"] = _to_intervals(arcs)
            for j in np.nonzero(rf.convex)[0]:
                j = int(j)
                for i in range(nb):
                    m = body.normals[i]
                    phi_m = math.atan2(m[1], m[0])
                    arcs = None
                    for u in (v[(j + 1) % n] - v[j], v[j - 1] - v[j]):
                        half = _half_circle(math.atan2(u[1], u[0]) - phi_m)
                        arcs = [half] if arcs is None else \
                            [x for a in arcs for x in _intersect_arcs(a, half)]
                    if arcs:
                        out[f"A{of.index}.{k}.{j}/e{i}"] = _to_intervals(arcs)
    return out


def _curve_geometry(curve):
    if curve.kind == "segment":
        return {"type": "segment", "start": [clean_float(v) for v in curve.a],
                "end": [clean_float(v) for v in curve.b]}
    if curve.kind == "arc":
        return {"type": "arc", "center": [clean_float(v) for v in curve.a], "radius": clean_float(curve.radius),
                "start_angle": clean_float(curve.angle0), "end_angle": clean_float(curve.angle0 + curve.sweep)}
    return {"type": "point", "point": [clean_float(v) for v in curve.a]}


def manifolds_from_arrangement(arr):
    """Manifolds and adjacency of a translation-only planar slice.

    Parameters
    ----------
    arr : BoundaryArrangement

    Returns
    -------
    (list of Manifold, list of (str, str))

    Examples
    --------
    >>> import numpy as np, featuregraph as fg
    >>> world = fg.load_world("point-hole")
    >>> manifolds, adjacency = manifolds_from_arrangement(slice_arrangement(world))
    >>> len(manifolds), manifolds[0].id
    (17, 'free#0')
    """
    records = []   # (contacts, dim, sort key, geometry)
    face_rec, piece_rec, corner_rec = {}, {}, {}
    for fi, face in enumerate(arr.faces):
        geo = {"type": "region", "bounded": face.bounded,
               "representative_point": [clean_float(v) for v in face.representative]}
        if face.bounded:
            geo["area"] = clean_float(face.area)
            poly = face.polygon
            geo["polygon"] = [[[clean_float(v) for v in p] for p in np.asarray(r.coords)[:-1]]
                              for r in (poly.exterior, *poly.interiors)]
        face_rec[fi] = len(records)
        records.append(((), 2, (0 if not face.bounded else 1, fi), geo))
    for k, p in enumerate(arr.pieces):
        piece_rec[k] = len(records)
        mid = tuple(np.round(p.curve.at(0.5), 12))
        records.append((tuple(sorted(p.contacts)), p.dimension, mid,
                        _curve_geometry(p.curve)))
    for j, junc in enumerate(arr.junctions):
        if junc.kind != "corner":
            continue
        corner_rec[j] = len(records)
        records.append((tuple(sorted(junc.contacts)), 0, tuple(np.round(junc.point, 12)),
                        {"type": "point", "point": [clean_float(v) for v in junc.point]}))
    ids = assign_ids(records)
    manifolds = [Manifold(ids[i], dim, contacts, geo)
                 for i, (contacts, dim, _, geo) in enumerate(records)]
    table = {"face": face_rec, "piece": piece_rec, "corner": corner_rec}
    adj = set()
    for ka, a, kb, b in arr.links:
        ia, ib = ids[table[ka][a]], ids[table[kb][b]]
        if ia != ib:
            adj.add(tuple(sorted((ia, ib))))
    manifolds.sort(key=lambda m: (bool(m.contacts), -m.dimension, m.id))
    return manifolds, sorted(adj)


def planar_cspace(world, progress=None):
    """Manifolds and adjacency of a planar world whose body does not rotate.

    Parameters
    ----------
    world : World
        A point, disk or non-rotating polygon among planar obstacles.
    progress : callable, optional
        ``progress(done, total)`` while the candidates are split.

    Returns
    -------
    (list of Manifold, list of (str, str))

    Examples
    --------
    >>> import numpy as np, featuregraph as fg
    >>> world = fg.load_world("point-hole")
    >>> manifolds, adjacency = planar_cspace(world)
    >>> sorted({m.dimension for m in manifolds})
    [0, 1, 2]
    """
    return manifolds_from_arrangement(slice_arrangement(world, progress=progress))
