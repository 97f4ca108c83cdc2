"""Planar C-space manifolds checked against independent shapely computations.

For every manifold we sample points and check, with code that shares nothing
with the arrangement (shapely distances to the obstacles, the placed body
polygon, hand-written feature distances), that exactly the declared contacts
touch and nothing penetrates.  Completeness: points on the true C-obstacle
boundary (shapely buffer vertices for disks, the union of per-triangle
Minkowski sums - convex hulls of vertex differences - for polygons) lie on
some manifold.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import shapely
from shapely.geometry import LineString, Point, Polygon
from shapely.ops import unary_union

from featuregraph.geometry.cspace import compute_cspace
from featuregraph.geometry.formats import validate_document
from featuregraph.geometry.world import load_world, world_from_dict
from featuregraph.worlds import bundled_world_paths

PLANAR_TRANSLATING = ["gearshift-maze", "point-hole", "planar-assembly"]


# ----------------------------------------------------------------------------- helpers

def world_doc(moving, obstacles, start):
    return {"format": "featuregraph.world", "version": 1, "name": "t", "dimension": 2,
            "moving": moving, "obstacles": obstacles,
            "start": {"pose": list(start), "sigma": [0.0] * len(start)},
            "friction": 0.1,
            "controller": {"type": "generalized-damper", "damping": [1.0] * len(start),
                           "cone_half_angle_deg": 5.0},
            "actions": [{"name": "a", "force": [0.0] * len(start)}],
            "sensor": {"rate_hz": 1000, "force_sigma": 0.01, "position_sigma": 1e-5}}


def sample_geometry(geo, n=7):
    if geo["type"] == "segment":
        a, b = np.array(geo["start"]), np.array(geo["end"])
        t = np.linspace(0.1, 0.9, n)
        return a + t[:, None] * (b - a)
    if geo["type"] == "arc":
        c = np.array(geo["center"])
        ang = np.linspace(geo["start_angle"], geo["end_angle"], n + 2)[1:-1]
        return c + geo["radius"] * np.stack([np.cos(ang), np.sin(ang)], 1)
    if geo["type"] == "point":
        return np.array([geo["point"]])
    return np.zeros((0, 2))


def geometry_distance(geo, p):
    if geo["type"] == "segment":
        return LineString([geo["start"], geo["end"]]).distance(Point(p))
    if geo["type"] == "arc":
        c = np.array(geo["center"])
        ang = math.atan2(p[1] - c[1], p[0] - c[0])
        a0, a1 = geo["start_angle"], geo["end_angle"]
        rel = (ang - a0) % (2 * math.pi)
        if rel <= a1 - a0 + 1e-12:
            return abs(np.hypot(*(np.asarray(p) - c)) - geo["radius"])
        ends = [c + geo["radius"] * np.array([math.cos(a), math.sin(a)]) for a in (a0, a1)]
        return min(np.hypot(*(np.asarray(p) - e)) for e in ends)
    if geo["type"] == "point":
        return float(np.hypot(*(np.asarray(p) - np.asarray(geo["point"]))))
    return math.inf


def ring_list(world):
    """(obstacle, ring, vertices, interior_on_left) for every ring, from scratch."""
    out = []
    for i, ob in enumerate(world.obstacles):
        for k, r in enumerate(ob.rings):
            r = np.asarray(r, float)
            ccw = LineString(np.vstack([r, r[:1]])).is_ccw if False else \
                shapely.LinearRing(r).is_ccw
            out.append((i, k, r, ccw if k == 0 else not ccw))
    return out


def disk_touching(world, x, tol, closed=False):
    """Contacts touching a disk/point at x, from first principles.

    With ``closed``, feature end points count (for corners, where contacts
    meet at the ends of the features)."""
    e = -1.0 if closed else 1.0
    r = world.moving.radius
    keys = set()
    for i, k, ring, left in ring_list(world):
        n = len(ring)
        for j in range(n):
            a, b = ring[j], ring[(j + 1) % n]
            d = b - a
            L = np.hypot(*d)
            nrm = np.array([d[1], -d[0]]) / L * (1 if left else -1)
            t = np.dot(x - a, d) / L ** 2
            if abs(np.dot(x - a, nrm) - r) < tol and e * tol / L < t < 1 - e * tol / L:
                keys.add(f"E{i}.{k}.{j}")
        for j in range(n):
            v, prev, nxt = ring[j], ring[j - 1], ring[(j + 1) % n]
            d0, d1 = v - prev, nxt - v
            turn = (d0[0] * d1[1] - d0[1] * d1[0]) * (1 if left else -1)
            if turn <= 0:
                continue
            n0 = np.array([d0[1], -d0[0]]) * (1 if left else -1)
            n1 = np.array([d1[1], -d1[0]]) * (1 if left else -1)
            u = x - v
            if r == 0:
                if np.hypot(*u) < tol:
                    keys.add(f"V{i}.{k}.{j}")
                continue
            if abs(np.hypot(*u) - r) < tol and np.dot(u, d0) > e * tol * L and \
                    np.dot(u, d1) < -e * tol * L:
                keys.add(f"V{i}.{k}.{j}")
    if r == 0:
        # a convex corner lying on another obstacle is not a corner of the union
        for key in [k for k in keys if k.startswith("V")]:
            i, k, j = map(int, key[1:].split("."))
            if any(o != i and ob.polygon.distance(Point(x)) < tol
                   for o, ob in enumerate(world.obstacles)):
                keys.discard(key)
    if r == 0 and not closed:  # at a lone convex corner the corner alone is the contact
        for key in [k for k in keys if k.startswith("V")]:
            i, k, j = map(int, key[1:].split("."))
            n = len(world.obstacles[i].rings[k])
            keys -= {f"E{i}.{k}.{j}", f"E{i}.{k}.{(j - 1) % n}"}
    return keys


def union_sd(world, x):
    u = unary_union([ob.polygon for ob in world.obstacles])
    d = u.boundary.distance(Point(x))
    return -d if u.contains(Point(x)) else d


def placed_body(world, x, theta=0.0):
    c, s = math.cos(theta), math.sin(theta)
    v = np.asarray(world.moving.vertices) @ np.array([[c, s], [-s, c]]) + np.asarray(x)
    return v


def polygon_touching(world, x, tol, theta=0.0):
    """Type A/B pairs touching at interior points of features, from scratch."""
    body = placed_body(world, x, theta)
    nb = len(body)
    keys = set()
    for i, k, ring, _ in ring_list(world):
        n = len(ring)
        for j in range(n):
            seg = LineString([ring[j], ring[(j + 1) % n]])
            for p in range(nb):
                pt = Point(body[p])
                if seg.distance(pt) < tol and Point(ring[j]).distance(pt) > tol and \
                        Point(ring[(j + 1) % n]).distance(pt) > tol:
                    keys.add(f"B{i}.{k}.{j}/v{p}")
        for j in range(n):
            q = Point(ring[j])
            for e in range(nb):
                seg = LineString([body[e], body[(e + 1) % nb]])
                if seg.distance(q) < tol and Point(body[e]).distance(q) > tol and \
                        Point(body[(e + 1) % nb]).distance(q) > tol:
                    keys.add(f"A{i}.{k}.{j}/e{e}")
    return keys


def minkowski_boundary(world, theta=0.0):
    """True C-obstacle boundary of a translating polygon: union over triangle pairs
    of convex hulls of vertex differences."""
    body = Polygon(placed_body(world, (0, 0), theta))
    btris = list(shapely.get_parts(shapely.constrained_delaunay_triangles(body)))
    pieces = []
    for ob in world.obstacles:
        for tri in shapely.get_parts(shapely.constrained_delaunay_triangles(ob.polygon)):
            ov = np.asarray(tri.exterior.coords)[:3]
            for bt in btris:
                bv = np.asarray(bt.exterior.coords)[:3]
                diffs = (ov[:, None, :] - bv[None, :, :]).reshape(-1, 2)
                pieces.append(shapely.MultiPoint(diffs).convex_hull)
    return unary_union(pieces)


def check_cspace(world, cs, n_samples=7, theta=0.0):
    tol = world.tol.sample
    by = cs.by_id()
    g = cs.graph()
    polygon = world.moving.shape == "polygon"
    for m in cs.manifolds:
        if m.is_free:
            continue
        declared = set(m.contact_keys)
        for p in sample_geometry(m.geometry, n_samples):
            if polygon:
                body = Polygon(placed_body(world, p, theta)).buffer(-tol, join_style="mitre")
                assert not any(body.intersects(ob.polygon) for ob in world.obstacles), \
                    (m.id, p, "penetrates")
                got = polygon_touching(world, p, tol, theta)
                if m.dimension == 0:
                    # a corner: every declared contact touches (possibly at a feature end)
                    assert all(_polygon_contact_holds(world, key, p, tol, theta)
                               for key in declared), \
                        (m.id, declared)
                else:
                    assert got == declared, (m.id, p, got, declared)
            else:
                assert union_sd(world, p) > world.moving.radius - tol, (m.id, p, "penetrates")
                got = disk_touching(world, p, tol)
                if m.dimension == 0 and len(declared) > 1:
                    closed = disk_touching(world, p, tol, closed=True)
                    assert declared <= closed and got <= declared, (m.id, p, closed, declared)
                else:
                    assert got == declared, (m.id, p, got, declared)
    # adjacency: corners contain their pieces' contacts; every 1-contact boundary piece
    # of codimension 1 bounds exactly one free component
    for a, b in cs.adjacency:
        ma, mb = by[a], by[b]
        lo, hi = (ma, mb) if ma.dimension <= mb.dimension else (mb, ma)
        if lo.is_free or hi.is_free:
            continue
    for m in cs.manifolds:
        if m.contacts and m.dimension == 1:
            free_nb = [n for n in g.neighbors(m.id) if by[n].is_free]
            assert len(free_nb) == 1, (m.id, free_nb)
        if m.contacts and m.dimension == 0 and len(m.contacts) >= 2:
            for n in g.neighbors(m.id):
                assert set(by[n].contact_keys) <= set(m.contact_keys), (m.id, n)
                assert geometry_distance(by[n].geometry, m.geometry["point"]) < tol
    assert nx_connected_components_ok(g)


def nx_connected_components_ok(g):
    # every contact manifold is connected to some free component
    import networkx as nx
    for comp in nx.connected_components(g):
        assert any(n.startswith("free") for n in comp), comp
    return True


def _polygon_contact_holds(world, key, x, tol, theta=0.0):
    body = placed_body(world, x, theta)
    typ, rest = key[0], key[1:]
    feat, mov = rest.split("/")
    i, k, j = map(int, feat.split("."))
    ring = np.asarray(world.obstacles[i].rings[k])
    n, nb = len(ring), len(body)
    if typ == "B":
        p = int(mov[1:])
        return LineString([ring[j], ring[(j + 1) % n]]).distance(Point(body[p])) < tol
    e = int(mov[1:])
    return LineString([body[e], body[(e + 1) % nb]]).distance(Point(ring[j])) < tol


def check_complete(world, cs, theta=0.0):
    """Points of the true C-obstacle boundary lie on some manifold."""
    tol = world.tol.sample
    if world.moving.shape == "polygon":
        boundary = minkowski_boundary(world, theta).boundary
        pts = []
        for line in shapely.get_parts(boundary):
            c = np.asarray(line.coords)
            pts.append(c)
            pts.append(0.5 * (c[1:] + c[:-1]))
        pts = np.vstack(pts)
    else:
        u = unary_union([ob.polygon for ob in world.obstacles])
        r = world.moving.radius
        b = u.buffer(r, quad_segs=64).boundary if r > 0 else u.boundary
        pts = np.vstack([np.asarray(line.coords) for line in shapely.get_parts(b)])
    geos = [m.geometry for m in cs.manifolds if not m.is_free]
    for p in pts:
        d = min(geometry_distance(geo, p) for geo in geos)
        assert d < 20 * tol, (p, d)


# ----------------------------------------------------------------------------- bundled

@pytest.mark.parametrize("name", PLANAR_TRANSLATING)
def test_bundled_planar_manifolds_are_exact(name):
    world = load_world(bundled_world_paths()[name])
    cs = compute_cspace(world)
    check_cspace(world, cs)
    check_complete(world, cs)
    doc = cs.to_json()
    validate_document(json.loads(json.dumps(doc)), "cspace")


def test_gearshift_counts_and_start_component():
    world = load_world(bundled_world_paths()["gearshift-maze"])
    cs = compute_cspace(world)
    counts = cs.counts()
    # channel: 14 ring vertices -> 14 walls, 5 arcs at the channel's inner corners,
    # 9 two-contact corners; block outside: 4 walls + 4 arcs; channel + outside free
    assert counts == {"manifolds": 38, "adjacency": 63, "free": 2, "1-contact": 27,
                      "2-contact": 9}
    bounded = [m for m in cs.manifolds if m.is_free and m.geometry["bounded"]]
    assert len(bounded) == 1
    # channel area: C-free of a disk in the channel = the channel eroded by r
    hole = Polygon(world.obstacles[0].rings[1])
    assert bounded[0].geometry["area"] == pytest.approx(
        hole.buffer(-world.moving.radius, quad_segs=4096).area, rel=1e-8)


def test_point_robot_square_analytic():
    doc = world_doc({"shape": "point"},
                    [{"name": "sq", "vertices": [[0, 0], [1, 0], [1, 1], [0, 1]]}], [2.0, 2.0])
    world = world_from_dict(doc)
    cs = compute_cspace(world)
    assert cs.counts() == {"manifolds": 9, "adjacency": 16, "free": 1, "1-contact": 8}
    pts = sorted(tuple(m.geometry["point"]) for m in cs.manifolds if m.dimension == 0)
    assert pts == [(0.0, 0.0), (0.0, 1.0), (1.0, 0.0), (1.0, 1.0)]


def test_translating_box_against_box_flush_edges():
    """w x h box body on a W x H box: the C-obstacle is a (W+w) x (H+h) box whose
    sides are flush edge-edge contacts, each split into three two-contact pieces
    where a body vertex passes an obstacle vertex."""
    doc = world_doc({"shape": "polygon", "rotation": False,
                     "vertices": [[0, 0], [1, 0], [1, 0.5], [0, 0.5]]},
                    [{"name": "b", "vertices": [[0, 0], [3, 0], [3, 2], [0, 2]]}], [5.0, 5.0])
    world = world_from_dict(doc)
    cs = compute_cspace(world)
    check_cspace(world, cs)
    check_complete(world, cs)
    sides = [m for m in cs.manifolds if m.dimension == 1]
    assert len(sides) == 12 and all(len(m.contacts) == 2 for m in sides)
    corners = [m for m in cs.manifolds if m.dimension == 0]
    got = sorted(tuple(np.round(m.geometry["point"], 12)) for m in corners)
    assert got == [(-1.0, -0.5), (-1.0, 2.0), (3.0, -0.5), (3.0, 2.0)]
    total = sum(np.hypot(*(np.subtract(m.geometry["end"], m.geometry["start"]))) for m in sides)
    assert total == pytest.approx(2 * (4 + 2.5))


# ----------------------------------------------------------------------------- random worlds

def random_convex(rng, centre, size, n):
    pts = centre + size * rng.uniform(-1, 1, size=(n, 2))
    hull = shapely.MultiPoint(pts).convex_hull
    return np.asarray(hull.exterior.coords)[:-1]


def random_star(rng, centre, size, n):
    ang = np.sort(rng.uniform(0, 2 * math.pi, n))
    rad = size * rng.uniform(0.35, 1.0, n)
    return centre + np.stack([rad * np.cos(ang), rad * np.sin(ang)], 1)


def random_obstacles(rng, count):
    obs = []
    placed = []
    for i in range(count):
        for _ in range(50):
            c = rng.uniform(-3, 3, 2)
            kind = rng.integers(3)
            if kind == 0:
                v = random_convex(rng, c, rng.uniform(0.4, 1.0), 6)
            elif kind == 1:
                v = random_star(rng, c, rng.uniform(0.5, 1.2), int(rng.integers(5, 9)))
            else:
                s = rng.uniform(0.3, 1.0, 2)
                v = np.array([c - s, [c[0] + s[0], c[1] - s[1]], c + s, [c[0] - s[0], c[1] + s[1]]])
            poly = Polygon(v)
            if poly.is_valid and poly.area > 0.05:
                if rng.random() < 0.5:
                    v = v[::-1]
                obs.append({"name": f"o{i}", "vertices": np.round(v, 6).tolist()})
                placed.append(poly)
                break
    return obs


@pytest.mark.parametrize("seed", range(12))
def test_random_disk_and_point_worlds(seed):
    rng = np.random.default_rng(seed)
    obs = random_obstacles(rng, int(rng.integers(2, 5)))
    r = 0.0 if seed % 3 == 0 else float(rng.uniform(0.05, 0.6))
    moving = {"shape": "point"} if r == 0 else {"shape": "disk", "radius": r}
    world = world_from_dict(world_doc(moving, obs, [20.0, 20.0]))
    cs = compute_cspace(world)
    check_cspace(world, cs, n_samples=5)
    check_complete(world, cs)


@pytest.mark.parametrize("seed", range(8))
def test_random_translating_polygon_worlds(seed):
    rng = np.random.default_rng(100 + seed)
    obs = random_obstacles(rng, int(rng.integers(1, 4)))
    while True:
        body = random_star(rng, np.zeros(2), 0.5, 5) if seed % 2 else \
            random_convex(rng, np.zeros(2), 0.5, 5)
        if Polygon(np.round(body, 6)).is_valid:
            break
    moving = {"shape": "polygon", "rotation": False, "vertices": np.round(body, 6).tolist()}
    world = world_from_dict(world_doc(moving, obs, [20.0, 20.0]))
    cs = compute_cspace(world)
    check_cspace(world, cs, n_samples=5)
    check_complete(world, cs)


@pytest.mark.parametrize("name", ["triangle-block", "peg-in-hole"])
def test_rotating_worlds_fixed_theta_slices(name):
    """For many theta, the exact slice of a rotating world against placed-body checks
    and the per-triangle Minkowski union (an independent fixed-theta slice)."""
    from featuregraph.geometry.cspace import CSpace, manifolds_from_arrangement
    from featuregraph.geometry.planar import slice_arrangement
    world = load_world(bundled_world_paths()[name])
    rng = np.random.default_rng(7)
    thetas = list(rng.uniform(-math.pi, math.pi, 10)) + [0.0, math.pi / 2]
    for th in thetas:
        manifolds, adjacency = manifolds_from_arrangement(slice_arrangement(world, theta=th))
        cs = CSpace(world, manifolds, adjacency)
        check_cspace(world, cs, n_samples=4, theta=th)
        check_complete(world, cs, theta=th)
