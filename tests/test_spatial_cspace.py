"""3-D worlds: sphere among polyhedra, checked against trimesh's exact closest points,
fcl signed distances and analytic areas (Steiner's formula, shapely footprints)."""

from __future__ import annotations

import json
import math
from functools import lru_cache

import fcl
import numpy as np
import pytest
import shapely
import trimesh
from shapely.geometry import Point, Polygon, box

from geometry_checks import check_graph

from featuregraph.geometry.cspace import compute_cspace
from featuregraph.geometry.formats import validate_document
from featuregraph.geometry.world import load_world, world_from_dict
from featuregraph.worlds import bundled_world_paths


@lru_cache(maxsize=None)
def bundled(name):
    world = load_world(bundled_world_paths()[name])
    return world, compute_cspace(world)


def _fcl_objects(world):
    """fcl triangle-mesh (BVH) objects: exact surface collision, convex or not."""
    out = []
    for ob in world.obstacles:
        m = ob.trimesh()
        bvh = fcl.BVHModel()
        bvh.beginModel(len(m.vertices), len(m.faces))
        bvh.addSubModel(m.vertices, m.faces)
        bvh.endModel()
        out.append((fcl.CollisionObject(bvh, fcl.Transform()), m))
    return out


def _touching(world, X, tol):
    """Contact keys touching a sphere at X, from trimesh's exact closest points.

    The closest point is classified against the mesh itself: a corner vertex where
    three or more planes meet, an edge between two non-coplanar faces, or a facet."""
    r = world.moving.radius
    keys = set()
    for oi, ob in enumerate(world.obstacles):
        mesh = ob.trimesh()
        cp, dist, tri = trimesh.proximity.closest_point(mesh, X[None, :])
        if abs(dist[0] - r) > tol:
            continue
        p = cp[0]
        near_v = np.nonzero(np.linalg.norm(mesh.vertices - p, axis=1) < tol)[0]
        normals = {tuple(np.round(mesh.face_normals[f], 9)) for v in near_v
                   for f in mesh.vertex_faces[v] if f >= 0}
        if len(near_v) and len(normals) >= 3:
            keys.add(f"P{oi}.{int(near_v[0])}")
            continue
        edge_hit = None
        for (a, b), (f1, f2) in zip(mesh.face_adjacency_edges, mesh.face_adjacency):
            if np.allclose(mesh.face_normals[f1], mesh.face_normals[f2], atol=1e-9):
                continue
            pa, pb = mesh.vertices[a], mesh.vertices[b]
            t = np.clip((p - pa) @ (pb - pa) / ((pb - pa) @ (pb - pa)), 0, 1)
            if np.linalg.norm(pa + t * (pb - pa) - p) < tol:
                edge_hit = (min(a, b), max(a, b))
        if edge_hit is not None:
            keys.add(("edge", oi, edge_hit))
            continue
        keys.add(("face", oi, tuple(np.round(mesh.face_normals[tri[0]], 9))))
    return keys


def _declared(world, m):
    """The same vocabulary for a manifold's declared contacts."""
    out = set()
    for c in m.contacts:
        if c.type == "vertex":
            out.add(c.key)
        elif c.type == "edge":
            a, b = dict(c.extra)["vertices"]
            out.add(("edge", c.obstacle, (a, b)))
        else:
            out.add(("face", c.obstacle, tuple(np.round(c.normal, 9))))
    return out


def _edge_keys_match(got, want):
    """An edge contact names a maximal edge; the classifier names the mesh edge on it."""
    def norm(keys):
        out = set()
        for k in keys:
            out.add(k[:2] if isinstance(k, tuple) and k[0] == "edge" else k)
        return out
    return norm(got) == norm(want)


def _feature_distance_indep(world, c, X):
    """Distance from X to one contact's feature: the face's own triangles through
    trimesh's exact closest point, the edge segment, or the corner point."""
    if c.type == "vertex":
        return float(np.linalg.norm(X - np.asarray(c.point)))
    if c.type == "edge":
        pa, pb = np.asarray(dict(c.extra)["points"]).reshape(2, 3)
        t = np.clip((X - pa) @ (pb - pa) / ((pb - pa) @ (pb - pa)), 0, 1)
        return float(np.linalg.norm(pa + t * (pb - pa) - X))
    ob = world.obstacles[c.obstacle]
    tris = list(dict(c.extra)["triangles"])
    sub = trimesh.Trimesh(ob.vertices, ob.faces[tris], process=False)
    return float(trimesh.proximity.closest_point(sub, X[None])[1][0])


def check_spatial(world, cs):
    tol = world.tol.sample
    r = world.moving.radius
    objs = _fcl_objects(world)
    shrunk = fcl.Sphere(r - 1e-6 * world.scale)

    def no_penetration(X):
        # the shrunk sphere meets no obstacle surface, and its centre is in none
        s = fcl.CollisionObject(shrunk, fcl.Transform(np.asarray(X, float)))
        for o, mesh in objs:
            hit = fcl.collide(o, s, fcl.CollisionRequest(), fcl.CollisionResult())
            assert hit == 0, (X, "penetrates")
            assert not bool(mesh.contains(np.asarray(X, float)[None])[0]), (X, "inside")

    for m in cs.manifolds:
        if m.is_free:
            continue
        want = _declared(world, m)
        if m.dimension == 2:
            pts = m.geometry["samples"]
        elif m.dimension == 1:
            P = np.asarray(m.geometry["points"])
            # points next to a curve's ends are where it meets the next curve
            # (possibly smoothly, through a face's own edge): skip those
            far = np.minimum(np.linalg.norm(P - P[0], axis=1),
                             np.linalg.norm(P - P[-1], axis=1)) > 1e-4 * world.scale
            pts = P[far]   # (a curve shorter than that is only a junction: skipped)
        else:
            pts = [m.geometry["point"]]
        for X in pts:
            X = np.asarray(X, float)
            no_penetration(X)
            got = _touching(world, X, tol)
            if m.dimension == 2:
                assert _edge_keys_match(got, want), (m.id, X, got, want)
            else:
                # every declared contact holds: distance r to that feature itself
                for c in m.contacts:
                    d = _feature_distance_indep(world, c, X)
                    assert abs(d - r) < tol, (m.id, c.key, d - r)


@pytest.mark.parametrize("name", ["guarded-corner", "wedge-ramp"])
def test_bundled_spatial_manifolds(name):
    world, cs = bundled(name)
    check_spatial(world, cs)
    check_graph(cs)
    doc = json.loads(json.dumps(cs.to_json()))
    validate_document(doc, "cspace")


def test_guarded_corner_structure_and_areas():
    world, cs = bundled("guarded-corner")
    r = world.moving.radius
    by = cs.by_id()
    # the table top minus the two walls' footprints grown by r (walls are taller than r)
    fp = shapely.union_all([box(-0.1, -0.1, 0.1, -0.08), box(0.07, -0.08, 0.09, 0.1)])
    want = box(-0.12, -0.12, 0.12, 0.12).difference(fp.buffer(r, quad_segs=2048)).area
    assert by["F0.10"].geometry["area"] == pytest.approx(want, rel=1e-4)
    # the inner face of wall-x is interrupted by wall-y: two pieces of its
    # line with the table
    assert {"F0.10+F1.6#0", "F0.10+F1.6#1"} <= set(by)
    # the two three-contact corners of Fig 9.2 (table, wall-x, each face of wall-y)
    corners = sorted(tuple(np.round(m.geometry["point"], 12))
                     for m in cs.manifolds if len(m.contacts) == 3)
    assert corners == [(0.065, -0.075, 0.005), (0.095, -0.075, 0.005)]
    # a table corner is an exact sphere octant
    assert by["P0.0"].geometry["area"] == pytest.approx(math.pi * r * r / 2, rel=1e-12)


def test_single_box_steiner_formula():
    """One box: 6 faces, 12 edge cylinders, 8 corner octants, nothing clipped; the
    total area is Steiner's A + r * sum(L * pi/2) + 4 pi r^2."""
    size = np.array([0.3, 0.2, 0.1])
    r = 0.02
    doc = {"format": "featuregraph.world", "version": 1, "name": "box", "dimension": 3,
           "moving": {"shape": "sphere", "radius": r},
           "obstacles": [{"name": "b", "box": {"center": [0.0, 0.0, 0.0],
                                               "size": size.tolist(),
                                               "rpy": [0.3, -0.2, 0.5]}}],
           "start": {"pose": [1.0, 1.0, 1.0], "sigma": [0, 0, 0]}, "friction": 0.1,
           "controller": {"type": "generalized-damper", "damping": [1, 1, 1],
                          "cone_half_angle_deg": 5},
           "actions": [{"name": "a", "force": [0, 0, 0]}],
           "sensor": {"rate_hz": 1000, "force_sigma": 0.01, "position_sigma": 1e-5}}
    world = world_from_dict(doc)
    cs = compute_cspace(world)
    counts = cs.counts()
    assert counts["1-contact"] == 26 and counts["free"] == 1 and "2-contact" not in counts
    total = sum(m.geometry["area"] for m in cs.manifolds if m.contacts)
    sx, sy, sz = size
    A = 2 * (sx * sy + sy * sz + sx * sz)
    steiner = A + r * 4 * (sx + sy + sz) * math.pi / 2 + 4 * math.pi * r * r
    assert total == pytest.approx(steiner, rel=1e-9)
    check_spatial(world, cs)
    check_graph(cs)


@pytest.mark.parametrize("name", ["guarded-corner", "wedge-ramp"])
def test_point_robot_3d(name):
    """A point among the same polyhedra: faces clipped by the obstacles standing on
    them, edges as 1-D manifolds, concave meets as two-contact lines, and the
    corners where three planes meet."""
    world, _ = bundled(name)
    doc = json.loads(json.dumps(world.document))
    doc["moving"] = {"shape": "point"}
    w = world_from_dict(doc, folder=world.folder)
    cs = compute_cspace(w)
    tol = w.tol.sample
    meshes = [ob.trimesh() for ob in w.obstacles]
    for m in cs.manifolds:
        if m.is_free:
            continue
        geo = m.geometry
        if m.dimension == 2:
            pts = geo["samples"]
        elif geo["type"] == "segment":
            a, b = np.array(geo["start"]), np.array(geo["end"])
            pts = [a + t * (b - a) for t in (0.25, 0.5, 0.75)]
        elif geo["type"] == "curve":
            pts = geo["points"][1:-1] or geo["points"]
        else:
            pts = [geo["point"]]
        for X in pts:
            X = np.asarray(X, float)
            for c in m.contacts:
                if c.type == "face":
                    assert abs(np.dot(c.normal, X) - c.offset) < tol, (m.id, c.key)
                d = trimesh.proximity.closest_point(meshes[c.obstacle], X[None])[1][0]
                assert d < tol, (m.id, c.key, d)
            if m.dimension == 2:
                got = _touching(w, X, tol)
                assert _edge_keys_match(got, _declared(w, m)), (m.id, got)
    check_graph(cs)
    three = [m for m in cs.manifolds if len(m.contacts) == 3]
    for m in three:  # three independent planes meet at each
        normals = [np.asarray(c.normal) for c in m.contacts]
        assert abs(np.linalg.det(np.array(normals))) > 1e-6
    meets = [m for m in cs.manifolds if m.dimension == 0 and len(m.contacts) >= 2]
    if name == "guarded-corner":
        # the table meets the six free-standing vertical wall edges; three planes
        # meet where wall-y stands against wall-x; wall-y's two top edges meet
        # wall-x's face
        assert len(three) == 2 and len(meets) == 10
        feet = [m for m in meets if {c.type for c in m.contacts} == {"face", "edge"}
                and m.geometry["point"][2] == pytest.approx(0.0, abs=1e-12)]
        assert len(feet) == 6


@pytest.mark.parametrize("name", ["guarded-corner", "wedge-ramp"])
def test_true_boundary_points_lie_on_face_manifolds(name):
    """Random points of the true C-obstacle boundary over obstacle faces (a surface
    point pushed out by r along its normal, kept when no obstacle is closer than r)
    lie inside the region of a face manifold of that face."""
    world, cs = bundled(name)
    r = world.moving.radius
    tol = world.tol.sample
    meshes = [ob.trimesh() for ob in world.obstacles]
    by_key = {}
    for m in cs.manifolds:
        if len(m.contacts) == 1 and m.contacts[0].type == "face":
            by_key.setdefault(m.contacts[0].key, []).append(m)
    checked = 0
    for oi, mesh in enumerate(meshes):
        facet_of = {}
        for g in mesh.facets:
            for t in g:
                facet_of[int(t)] = int(min(g))
        pts, tri = trimesh.sample.sample_surface(mesh, 200, seed=oi)
        for p, t in zip(pts, tri):
            n = mesh.face_normals[t]
            X = p + r * n
            if any(trimesh.proximity.closest_point(mm, X[None])[1][0] < r - tol or
                   bool(mm.contains(X[None])[0]) for mm in meshes):
                continue
            key = f"F{oi}.{facet_of.get(int(t), int(t))}"
            e1 = np.cross(n, [1.0, 0, 0] if abs(n[0]) < 0.9 else [0, 1.0, 0])
            e1 /= np.linalg.norm(e1)
            e2 = np.cross(n, e1)
            uv = np.array([X @ e1, X @ e2])
            inside = False
            for m in by_key.get(key, []):
                B = np.asarray(m.geometry["boundary"])
                holes = [np.asarray(h) for h in m.geometry.get("holes", [])]
                poly = Polygon(np.c_[B @ e1, B @ e2], [np.c_[h @ e1, h @ e2] for h in holes])
                if poly.buffer(r / 2).contains(Point(uv)):
                    inside = True
            assert inside, (name, key, X)
            checked += 1
    assert checked > 100


def _world3(obstacles, r, start):
    return world_from_dict({
        "format": "featuregraph.world", "version": 1, "name": "t", "dimension": 3,
        "moving": {"shape": "sphere", "radius": r} if r > 0 else {"shape": "point"},
        "obstacles": obstacles, "start": {"pose": start, "sigma": [0, 0, 0]},
        "friction": 0.1,
        "controller": {"type": "generalized-damper", "damping": [1, 1, 1],
                       "cone_half_angle_deg": 5},
        "actions": [{"name": "a", "force": [0, 0, 0]}],
        "sensor": {"rate_hz": 1000, "force_sigma": 0.01, "position_sigma": 1e-5}})


@pytest.mark.parametrize("seed", [0, 1] + [pytest.param(s, marks=pytest.mark.slow) for s in (2, 3)])
def test_random_boxes(seed):
    """Seeded random boxes, some overlapping, randomly rotated."""
    rng = np.random.default_rng(40 + seed)
    obs = []
    for i in range(3):
        obs.append({"name": f"b{i}", "box": {
            "center": rng.uniform(-0.06, 0.06, 3).round(4).tolist(),
            "size": rng.uniform(0.03, 0.09, 3).round(4).tolist(),
            "rpy": rng.uniform(-0.6, 0.6, 3).round(3).tolist()}})
    r = float(rng.uniform(0.004, 0.012))
    world = _world3(obs, r, [1.0, 1.0, 1.0])
    cs = compute_cspace(world)
    check_spatial(world, cs)
    check_graph(cs)


def _extrude(poly, height):
    """A closed, outward-wound prism over a simple polygon (shapely triangulation)."""
    ring = np.asarray(shapely.geometry.polygon.orient(poly, 1.0).exterior.coords)[:-1]
    n = len(ring)
    V = np.vstack([np.c_[ring, np.zeros(n)], np.c_[ring, np.full(n, height)]])
    index = {tuple(p): i for i, p in enumerate(ring)}
    F = []
    for tri in shapely.get_parts(shapely.constrained_delaunay_triangles(poly)):
        c = np.asarray(shapely.geometry.polygon.orient(tri, 1.0).exterior.coords)[:3]
        i, j, k = (index[tuple(p)] for p in c)
        F.append([i, k, j])            # bottom, facing down
        F.append([i + n, j + n, k + n])  # top, facing up
    for i in range(n):
        j = (i + 1) % n
        F.append([i, j, j + n])
        F.append([i, j + n, i + n])
    mesh = trimesh.Trimesh(V, np.array(F), process=False)
    assert mesh.is_watertight and mesh.volume > 0
    return mesh


def test_concave_polyhedron_from_faces():
    """An L-shaped prism given as vertices and faces: its concave edge is labelled
    against the prism itself and gives a two-contact line of its two faces."""
    L = shapely.Polygon([(0, 0), (0.06, 0), (0.06, 0.02), (0.02, 0.02), (0.02, 0.06),
                         (0, 0.06)])
    mesh = _extrude(L, 0.03)
    world = _world3([{"name": "L", "vertices": mesh.vertices.round(9).tolist(),
                      "faces": mesh.faces.tolist()}], 0.005, [0.2, 0.2, 0.2])
    cs = compute_cspace(world)
    check_spatial(world, cs)
    check_graph(cs)
    two = [m for m in cs.manifolds if len(m.contacts) == 2]
    # the concave edge's line of its two faces, and at each end of it, where the
    # sphere wraps under (over) the saddle corner, the curve of the two convex
    # edges that meet the concave one there
    faces2 = [m for m in two if {c.type for c in m.contacts} == {"face"}]
    edges2 = [m for m in two if {c.type for c in m.contacts} == {"edge"}]
    assert len(faces2) == 1 and len(edges2) == 2 and len(two) == 3
    for m in edges2:
        P = np.asarray(m.geometry["points"])
        z = 0.0 if P[:, 2].min() < 0.015 else 0.03
        s_ = -1 if z == 0.0 else 1
        want = np.array(sorted([(0.02, 0.02, z + s_ * 0.005), (0.025, 0.025, z)]))
        got = np.array(sorted([tuple(P[0]), tuple(P[-1])]))
        # (a curve's end on a patch's domain boundary is a chord intersection:
        # good to about a hundredth of a grid cell)
        assert np.allclose(got, want, atol=2e-5), got
    pts = np.asarray(faces2[0].geometry["points"])
    # the sphere centre runs along the inner corner at x = y = 0.02 + r
    assert np.allclose(pts[:, :2], 0.025, atol=1e-9)
    assert pts[:, 2].min() == pytest.approx(0.0, abs=1e-9)
    assert pts[:, 2].max() == pytest.approx(0.03, abs=1e-9)
