"""Checks of a polyhedral C-space that share nothing with the C-space code:
feature pairs on the raw meshes, python-fcl at every manifold's samples, and
the union of the C-obstacles from manifold3d's Minkowski sum (its planes with
their areas, and its corners)."""

from __future__ import annotations

import numpy as np

from featuregraph.geometry.polytope import hull_mesh

from union_checks import manifold_samples

__all__ = ["plane_of", "segment_distance", "contact_holds", "check_samples", "fcl_hull",
           "offset_bodies", "minkowski_union", "union_strata", "cspace_strata", "strata_differences"]


def plane_of(V, tri):
    """``(unit normal, offset)`` of triangle ``tri``'s plane (its winding's side)."""
    a, b, c = V[tri]
    n = np.cross(b - a, c - a)
    n /= np.linalg.norm(n)
    return n, float(n @ a)


def segment_distance(p, q, r, s):
    """Closest distance of segments pq and rs: the unconstrained least-squares
    pair, else the best of the four end-point projections (exact)."""
    def point_segment(x, a, b):
        d = b - a
        t = np.clip((x - a) @ d / (d @ d), 0.0, 1.0)
        return float(np.linalg.norm(a + t * d - x))

    d1, d2, w = q - p, s - r, p - r
    A = np.array([[d1 @ d1, -(d1 @ d2)], [-(d1 @ d2), d2 @ d2]])
    best = min(point_segment(p, r, s), point_segment(q, r, s), point_segment(r, p, q),
               point_segment(s, p, q))
    if abs(np.linalg.det(A)) > 1e-30:
        u, v = np.linalg.solve(A, [-(d1 @ w), d2 @ w])
        if 0.0 <= u <= 1.0 and 0.0 <= v <= 1.0:
            best = min(best, float(np.linalg.norm(p + u * d1 - (r + v * d2))))
    return best


def contact_holds(c, X, O, Of, M, Mf, tol):
    """Whether one contact's feature pair touches with the body at ``X``: a
    vertex on a face's plane, a vertex on a body face's plane, two edges meeting."""
    j = c.to_json()
    if j["type"] == "vertex-face":
        n, d = plane_of(O, Of[j["face"]])
        return abs(n @ (X + M[j["moving_vertex"]]) - d) < tol
    if j["type"] == "face-vertex":
        n, d = plane_of(M + X, Mf[j["moving_face"]])
        return abs(n @ O[j["vertex"]] - d) < tol
    a, b = j["edge"]
    i, k = j["moving_edge"]
    return segment_distance(O[a], O[b], M[i] + X, M[k] + X) < tol


def check_samples(fcl, world, cs, obstacles, body):
    """Every manifold sample X: ``body(X, kind)`` gives the body shrunk and
    grown by a tolerance, and that tolerance; the shrunk body collides with no
    obstacle, the grown one with exactly the declared ones (not checked at a
    curve's ends and corners, where a third may touch), and each contact's
    feature pair touches on the raw meshes.  Returns the samples checked."""
    M, Mf = world.moving.vertices, world.moving.faces
    checked = 0
    for m in cs.manifolds:
        if m.is_free:
            continue
        declared = {c.obstacle for c in m.contacts}
        P, kinds = manifold_samples(m)
        assert len(P), m.id
        for X, kind in zip(P, kinds):
            inner, outer, tol = body(X, kind)
            for i, o in enumerate(obstacles):
                assert not fcl.collide(inner, o, fcl.CollisionRequest(), fcl.CollisionResult())
                touches = fcl.collide(outer, o, fcl.CollisionRequest(), fcl.CollisionResult())
                if i in declared:
                    assert touches, (m.id, i)
                elif kind not in ("end", "point"):
                    assert not touches, (m.id, i)
            for c in m.contacts:
                ob = world.obstacles[c.obstacle]
                assert contact_holds(c, X, ob.vertices, ob.faces, M, Mf, tol), (m.id, c.key)
            checked += 1
    return checked


def fcl_hull(fcl, V, R=np.eye(3), t=np.zeros(3)):
    """A convex vertex set as an fcl Convex (its hull's triangles)."""
    Vh, Fh = hull_mesh(np.asarray(V, float))
    faces = np.hstack([np.full((len(Fh), 1), 3), Fh]).ravel()
    return fcl.CollisionObject(fcl.Convex(Vh, len(Fh), faces), fcl.Transform(R, t))


def _mf(V, F):
    import manifold3d as mf
    return mf.Manifold(mf.Mesh64(vert_properties=np.asarray(V, np.float64),
                                 tri_verts=np.asarray(F, np.uint32)))


def minkowski_union(obstacles, body_vertices, body_faces):
    """The union of the C-obstacles ``O (+) (-M)`` of meshes ``obstacles``
    (``[(V, F), ...]``, convex or not) for a translating convex body, from
    manifold3d's Minkowski sums in double precision, as ``(V, F)``."""
    import manifold3d as mf
    negM = _mf(-np.asarray(body_vertices, float), np.asarray(body_faces)[:, ::-1])
    sums = [_mf(V, F).minkowski_sum(negM) for V, F in obstacles]
    R = mf.Manifold.batch_boolean(sums, mf.OpType.Add) if len(sums) > 1 else sums[0]
    m = R.to_mesh64()
    return np.asarray(m.vert_properties[:, :3], float), np.asarray(m.tri_verts, int)


def union_strata(V, F, tol):
    """The planes, crease lengths by line, and corners of a closed mesh's
    surface: ``(planes [(n, d, area)], lines {key: length}, corners (K, 3))``;
    triangles on one plane (within ``tol``) are one plane, an edge between two
    planes is a crease, a vertex where three or more planes meet a corner."""
    V, F = np.asarray(V, float), np.asarray(F, int)
    planes, of = [], []
    for tri in F:
        n, d = plane_of(V, tri)
        a, b, c = V[tri]
        area = 0.5 * float(np.linalg.norm(np.cross(b - a, c - a)))
        for k, (n2, d2, _) in enumerate(planes):       # (a thin triangle's normal is rough)
            if n @ n2 > 0.99 and np.max(np.abs(V[tri] @ n2 - d2)) <= tol:
                planes[k] = (n2, d2, planes[k][2] + area)
                of.append(k)
                break
        else:
            of.append(len(planes))
            planes.append((n, d, area))
    by_edge, by_vertex = {}, {}
    for t, tri in enumerate(F):
        for k in range(3):
            by_edge.setdefault(tuple(sorted((int(tri[k]), int(tri[(k + 1) % 3])))),
                               set()).add(of[t])
            by_vertex.setdefault(int(tri[k]), set()).add(of[t])
    lines = {}
    for (a, b), ks in by_edge.items():
        if len(ks) > 1:
            key = _line_key(V[a], V[b], tol)
            lines[key] = lines.get(key, 0.0) + float(np.linalg.norm(V[b] - V[a]))
    corners = np.array([V[v] for v, ks in by_vertex.items() if len(ks) >= 3]).reshape(-1, 3)
    return planes, lines, corners


def _line_key(A, B, tol):
    """A line through ``A`` and ``B``, rounded: its direction (sign fixed) and
    its point nearest the origin, on a grid of ``100 tol``."""
    t = (B - A) / np.linalg.norm(B - A)
    t = -t if t[np.flatnonzero(np.abs(t) > 1e-3)[0]] < 0 else t
    P = A - (A @ t) * t
    q = 100 * tol
    return tuple(np.round(t / 1e-6).astype(int)) + tuple(np.round(P / q).astype(int))


def cspace_strata(cs, tol):
    """The same strata from a C-space's manifolds: each face's plane (its
    contacts' C-space normal, the raw fields; offset through its boundary) with
    the faces' areas summed, crease segments' lengths by line, corner points."""
    planes, lines, corners = [], {}, []
    for m in cs.manifolds:
        if m.is_free:
            continue
        g = m.geometry
        if m.dimension == 2:
            j = m.contacts[0].to_json()
            n = np.array(j["normal"] if "normal" in j else [-v for v in j["moving_normal"]])
            d = float(n @ np.array(g["boundary"][0]))
            for k, (n2, d2, a2) in enumerate(planes):
                if n @ n2 > 1 - 1e-9 and abs(d - d2) <= tol:
                    planes[k] = (n2, d2, a2 + g["area"])
                    break
            else:
                planes.append((n, d, g["area"]))
        elif m.dimension == 1:
            A, B = np.array(g["start"]), np.array(g["end"])
            key = _line_key(A, B, tol)
            lines[key] = lines.get(key, 0.0) + float(np.linalg.norm(B - A))
        else:
            corners.append(g["point"])
    return planes, lines, np.array(corners).reshape(-1, 3)


def strata_differences(want, got, tol, area_rtol=1e-6):
    """What differs between two ``(planes, lines, corners)``: planes of one
    missing from the other or of another area, lines of another length,
    corners with no match within ``tol``.  Empty when they agree."""
    out = []
    scale_area = max(a for _, _, a in want[0])
    for label, A, B in (("missing", want[0], got[0]), ("extra", got[0], want[0])):
        for n, d, a in A:
            if a <= area_rtol * scale_area:
                continue
            def on(P):
                return sum(a2 for n2, d2, a2 in P if n @ n2 > 1 - 1e-9 and abs(d - d2) <= tol)
            a, other = on(A), on(B)
            if abs(other - a) > area_rtol * scale_area:
                out.append(f"plane {n.round(4).tolist()} . x = {d:.6g}: area {a:.6g} "
                           f"{label} ({other:.6g} in the other)")
    for key in sorted(set(want[1]) | set(got[1])):
        a, b = want[1].get(key, 0.0), got[1].get(key, 0.0)
        if abs(a - b) > 10 * tol:
            out.append(f"crease line {key}: length {a:.6g} expected, {b:.6g} found")
    for label, A, B in (("missing", want[2], got[2]), ("extra", got[2], want[2])):
        for X in A:
            if not len(B) or np.min(np.linalg.norm(B - X, axis=1)) > tol:
                out.append(f"corner {np.round(X, 6).tolist()} {label}")
    return out


def offset_bodies(vertices, faces, t):
    """The convex body shrunk and grown by ``t``, as vertex sets: its faces'
    planes moved in, and out, by ``t``.  Every point of the shrunk body is at
    least ``t`` inside, and the grown one holds every point within ``t`` of the
    body, so a contact at any feature (a vertex on an edge as well) is seen."""
    from scipy.spatial import HalfspaceIntersection
    V = np.asarray(vertices, float)
    planes = [plane_of(V, tri) for tri in np.asarray(faces, int)]
    N = np.array([n for n, _ in planes])
    d = np.array([d for _, d in planes])
    centre = V.mean(axis=0)
    return tuple(HalfspaceIntersection(np.hstack([N, -(d + s)[:, None]]), centre).intersections
                 for s in (-t, t))
