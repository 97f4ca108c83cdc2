"""Seeded random unions of obstacles and checks that share nothing with the C-space code.

3-D: a floor box and 1-5 more boxes (overlapping the floor and each other,
touching it, rotated about z or about every axis, nested inside another).  The
expected three-contact corners come from the union's boundary, computed by
trimesh's boolean union on the ``manifold3d`` engine: every vertex where three
planes meet and the union fills exactly the seven octants other than the free
one (probed with exact point-box signed distances).  Samples of every manifold
are checked with exact point-box distances: nothing penetrates, and exactly the
obstacles of the manifold's contacts are at distance r.

2-D: clustered polygons (convex, star-shaped, rectangles) that overlap, touch
along an edge, or nest; the union's concave vertices come from shapely.
"""

from __future__ import annotations

import math

import numpy as np
import shapely
import trimesh
from shapely.geometry import Polygon

from featuregraph.geometry.world import rpy_matrix

__all__ = ["MODES", "random_box_union", "spatial_doc", "box_frames", "box_sd", "union_mesh",
           "box_planes", "concave_corners", "expected_corner_points", "missing_corners", "manifold_samples",
           "touching_errors", "random_polygon_union", "planar_concave_vertices"]

MODES = ("overlap", "touch", "yaw", "tilted", "nested")


def random_box_union(seed, mode=None):
    """A floor box (top at z = 0) and 1-5 boxes near the origin, as world obstacles."""
    rng = np.random.default_rng(seed)
    mode = mode or MODES[seed % len(MODES)]
    obs = [{"name": "floor", "box": {"center": [0.0, 0.0, -0.01], "size": [0.2, 0.2, 0.02]}}]
    for k in range(int(rng.integers(1, 6))):
        size = rng.uniform(0.01, 0.06, 3)
        centre = rng.uniform(-0.05, 0.05, 3)
        rpy = [0.0, 0.0, 0.0]
        centre[2] = size[2] / 2 - (0.0 if mode == "touch" else rng.uniform(0.002, 0.008))
        if mode == "yaw":
            rpy[2] = float(rng.uniform(-1.0, 1.0))
        elif mode == "tilted":
            rpy = [float(v) for v in rng.uniform(-0.4, 0.4, 3)]
        elif mode == "nested" and k > 0 and rng.random() < 0.6:
            prev = obs[-1]["box"]
            size = np.array(prev["size"]) * rng.uniform(0.3, 1.3, 3)
            centre = np.array(prev["center"]) + rng.uniform(-0.3, 0.3, 3) * size
        obs.append({"name": f"b{k}", "box": {"center": [float(v) for v in centre],
                                              "size": [float(v) for v in size],
                                              "rpy": rpy}})
    return obs


def spatial_doc(obstacles, radius):
    """A 3-D world document: a point (radius 0) or a sphere among ``obstacles``."""
    moving = {"shape": "sphere", "radius": radius} if radius > 0 else {"shape": "point"}
    return {"format": "featuregraph.world", "version": 1, "name": "union", "dimension": 3,
            "moving": moving, "obstacles": obstacles,
            "start": {"pose": [0.0, 0.0, 0.09], "sigma": [0.001] * 3}, "friction": 0.1,
            "controller": {"type": "generalized-damper", "damping": [1.0] * 3,
                           "cone_half_angle_deg": 5.0},
            "actions": [{"name": "down", "force": [0.0, 0.0, -1.0]}],
            "sensor": {"rate_hz": 1000, "force_sigma": 0.01, "position_sigma": 1e-5}}


def box_frames(obstacles):
    """(centre, rotation, half size) of every box obstacle."""
    out = []
    for ob in obstacles:
        b = ob["box"]
        out.append((np.array(b["center"], float), rpy_matrix(b.get("rpy", [0, 0, 0])),
                    np.array(b["size"], float) / 2))
    return out


def box_sd(frames, X):
    """Exact signed distances from points ``X`` (N, 3) to every box, shape (N, boxes)."""
    X = np.atleast_2d(X)
    cols = []
    for c, R, h in frames:
        q = np.abs((X - c) @ R) - h
        cols.append(np.linalg.norm(np.maximum(q, 0), axis=1) + np.minimum(q.max(1), 0))
    return np.stack(cols, 1)


def union_mesh(obstacles):
    """The boolean union of the boxes (trimesh on the manifold3d engine)."""
    meshes = []
    for c, R, h in box_frames(obstacles):
        m = trimesh.creation.box(extents=2 * h)
        T = np.eye(4)
        T[:3, :3], T[:3, 3] = R, c
        m.apply_transform(T)
        meshes.append(m)
    return trimesh.boolean.union(meshes, engine="manifold")


def _planes(mesh):
    """Plane index of every triangle (coplanar triangles share one) and the planes."""
    planes, of = [], np.empty(len(mesh.faces), int)
    for f, n in enumerate(mesh.face_normals):
        d = float(n @ mesh.vertices[mesh.faces[f, 0]])
        for k, (n2, d2) in enumerate(planes):
            if n @ n2 > 1 - 1e-9 and abs(d - d2) < 1e-9:
                of[f] = k
                break
        else:
            of[f] = len(planes)
            planes.append((n, d))
    return of, planes


def box_planes(frames):
    """(normal, offset) of every face of every box, exactly from the input."""
    out = []
    for c, R, h in frames:
        for k in range(3):
            for s in (-1.0, 1.0):
                n = s * R[:, k]
                out.append((n, float(n @ c + h[k])))
    return out


def concave_corners(mesh, inside, exact_planes=()):
    """Vertices of ``mesh`` where exactly three planes meet concavely.

    ``inside(X)`` says which points are inside the solid.  The mesh's planes
    are replaced by the matching ``exact_planes`` (the boolean engine rounds
    vertices to single precision) and the corner is their exact meet.  At a concave corner
    free space is locally the one octant outside all three planes: a probe
    outside all three is free, a probe inside any one (and outside the other
    two) is solid.

    Returns
    -------
    list of (point, normals (3, 3), offsets (3,))
    """
    mesh = mesh.copy()
    mesh.merge_vertices()
    of, planes = _planes(mesh)
    out = []
    for v in range(len(mesh.vertices)):
        fs = mesh.vertex_faces[v]
        ks = sorted(set(of[fs[fs >= 0]].tolist()))
        if len(ks) != 3:
            continue
        exact = [next(((n2, d2) for n2, d2 in exact_planes
                       if n2 @ planes[k][0] > 1 - 1e-6 and abs(d2 - planes[k][1]) < 1e-6),
                      planes[k]) for k in ks]
        N = np.array([n for n, _ in exact])
        d = np.array([d for _, d in exact])
        if abs(np.linalg.det(N)) < 1e-6:
            continue
        p = np.linalg.solve(N, d)
        probes = []
        for i in range(4):
            s = np.ones(3)
            if i < 3:
                s[i] = -1.0
            u = np.linalg.solve(N, s)
            probes.append(p + 1e-7 * u / np.linalg.norm(u))
        solid = inside(np.array(probes))
        if solid[:3].all() and not solid[3]:
            out.append((p, N, d))
    return out


def expected_corner_points(obstacles, radius, tol=1e-9):
    """C-space points of every concave corner of the union that a body of ``radius``
    reaches: the corner itself for a point; for a sphere the point at distance r
    from the three planes, kept when it is free and its three feet lie on the
    union's surface (else the sphere cannot touch all three faces there)."""
    frames = box_frames(obstacles)

    def inside(X):
        return box_sd(frames, X).min(1) < 0

    out = []
    for p, N, d in concave_corners(union_mesh(obstacles), inside, box_planes(frames)):
        if radius == 0:
            out.append(p)
            continue
        X = np.linalg.solve(N, d + radius)
        feet = X - radius * N
        if box_sd(frames, X).min() >= radius - tol and \
                np.all(np.abs(box_sd(frames, feet).min(1)) < tol):
            out.append(X)
    return out


def missing_corners(cs, expected, tol):
    """Expected corner points with no three-contact point manifold within ``tol``."""
    got = [np.array(m.geometry["point"]) for m in cs.manifolds
           if m.dimension == 0 and len(m.contacts) >= 3]
    return [X for X in expected if not any(np.linalg.norm(P - X) < tol for P in got)]


def manifold_samples(m):
    """(points, kind) of a 3-D manifold: patch interior samples, curve vertices
    (``end`` for the two ends), corner points and point-robot edge segments."""
    g = m.geometry
    if g["type"].endswith("patch"):
        P = np.array(g["samples"])
        return P, ["patch"] * len(P)
    if g["type"] == "curve":
        P = np.array(g["points"])
        kinds = ["end"] + ["interior"] * (len(P) - 2) + ["end"]
        return P, kinds[:len(P)]
    if g["type"] == "point":
        return np.array([g["point"]]), ["point"]
    if g["type"] == "segment":
        a, b = np.array(g["start"]), np.array(g["end"])
        return a + np.linspace(0.1, 0.9, 5)[:, None] * (b - a), ["patch"] * 5
    return np.zeros((0, 3)), []


def touching_errors(obstacles, radius, cs):
    """Worst error per sample kind: the largest of the penetration, the gap of a
    declared contact's obstacle and how near an undeclared obstacle comes (not
    for a curve's ends, which may be corners where a third obstacle touches)."""
    frames = box_frames(obstacles)
    worst = {}
    for m in cs.manifolds:
        if not m.contacts:
            continue
        want = sorted({c.obstacle for c in m.contacts})
        P, kinds = manifold_samples(m)
        if not len(P):
            continue
        sd = box_sd(frames, P) - radius
        others = np.delete(sd, want, axis=1)
        for i, kind in enumerate(kinds):
            near = -others[i].min() if others.shape[1] and kind != "end" else -math.inf
            err = max(-sd[i].min(), np.abs(sd[i, want]).max(), near)
            if err > worst.get(kind, (-math.inf,))[0]:
                worst[kind] = (float(err), m.id, P[i].tolist())
    return worst


def random_polygon_union(seed):
    """2-5 polygons clustered so that they overlap, touch along an edge, or nest."""
    rng = np.random.default_rng(seed)
    polys = []
    for k in range(int(rng.integers(2, 6))):
        c = rng.uniform(-1.0, 1.0, 2)
        kind = rng.integers(3)
        if kind == 0:
            pts = c + rng.uniform(0.4, 1.0) * rng.uniform(-1, 1, (7, 2))
            v = np.asarray(shapely.MultiPoint(pts).convex_hull.exterior.coords)[:-1]
        elif kind == 1:
            ang = np.sort(rng.uniform(0, 2 * math.pi, int(rng.integers(5, 9))))
            rad = rng.uniform(0.5, 1.2) * rng.uniform(0.35, 1.0, len(ang))
            v = c + np.stack([rad * np.cos(ang), rad * np.sin(ang)], 1)
        else:
            s = rng.uniform(0.3, 1.0, 2)
            v = np.array([c - s, [c[0] + s[0], c[1] - s[1]], c + s, [c[0] - s[0], c[1] + s[1]]])
        if polys and rng.random() < 0.3:
            # touching: a rectangle on the first obstacle's top edge
            top = max(np.asarray(polys[0])[:, 1])
            x0 = float(rng.uniform(-1.0, 0.5))
            w, h = rng.uniform(0.2, 0.8, 2)
            v = np.array([[x0, top], [x0 + w, top], [x0 + w, top + h], [x0, top + h]])
        v = np.round(v, 6)
        if Polygon(v).is_valid and Polygon(v).area > 0.05:
            polys.append(v.tolist())
    return [{"name": f"p{k}", "vertices": v} for k, v in enumerate(polys)]


def planar_concave_vertices(obstacles):
    """Vertices of the union's boundary where the free side's angle exceeds pi
    (the concave corners a point robot can sit in against two edges)."""
    u = shapely.union_all([Polygon(o["vertices"]) for o in obstacles])
    out = []
    for poly in shapely.get_parts(u):
        for ring in [poly.exterior, *poly.interiors]:
            c = np.asarray(ring.coords)[:-1]
            for i in range(len(c)):
                a, p, b = c[i - 1], c[i], c[(i + 1) % len(c)]
                u1, u2 = a - p, b - p
                if np.linalg.norm(u1) == 0 or np.linalg.norm(u2) == 0:
                    continue
                mid = p + 1e-6 * (u1 / np.linalg.norm(u1) + u2 / np.linalg.norm(u2))
                cross = u1[0] * u2[1] - u1[1] * u2[0]
                if abs(cross) < 1e-12 * np.linalg.norm(u1) * np.linalg.norm(u2):
                    continue
                # concave from the free side: the bisector between the two edges
                # (the smaller angle) points into free space
                if not u.contains(shapely.Point(mid)):
                    out.append(p)
    return out
