"""Independent geometric checks shared by the C-space tests.

Nothing here uses featuregraph's arrangement code: placed bodies, feature
distances and Minkowski sums are computed from the world's own vertices with
shapely and numpy.
"""

from __future__ import annotations

import math

import networkx as nx
import numpy as np
import shapely
from shapely.geometry import LineString, Point, Polygon
from shapely.ops import unary_union

__all__ = ["world_doc", "sample_geometry", "geometry_distance", "disk_touching", "union_sd",
           "placed_body", "polygon_touching", "minkowski_boundary", "check_cspace",
           "check_complete", "polygon_contact_holds", "random_convex", "random_star",
           "random_obstacles", "check_graph"]


def world_doc(moving, obstacles, start):
    return {"format": "featuregraph.world", "version": 1, "name": "t", "dimension": 2,
            "moving": moving, "obstacles": obstacles,
            "start": {"pose": list(start), "sigma": [0.0] * len(start)},
            "friction": 0.1,
            "controller": {"type": "generalized-damper", "damping": [1.0] * len(start),
                           "cone_half_angle_deg": 5.0},
            "actions": [{"name": "a", "force": [0.0] * len(start)}],
            "sensor": {"rate_hz": 1000, "force_sigma": 0.01, "position_sigma": 1e-5}}


def wall_world(mu, angle_deg, cone=0.0, force=0.2, damping=20.0, radius=0.005):
    """A disk of ``radius`` on the top (y = 0) of a wide block, pushed
    ``angle_deg`` below +x through a damper of ``damping``, friction ``mu``."""
    from featuregraph.geometry.world import world_from_dict
    a = math.radians(angle_deg)
    doc = world_doc({"shape": "disk", "radius": radius},
                    [{"name": "block", "vertices": [[-1, -0.1], [1, -0.1], [1, 0], [-1, 0]]}],
                    [0.0, radius])
    doc["friction"] = mu
    doc["controller"] = {"type": "generalized-damper", "damping": [damping, damping],
                         "cone_half_angle_deg": cone}
    doc["actions"] = [{"name": "push", "force": [force * math.cos(a), -force * math.sin(a)]}]
    return world_from_dict(doc)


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


def _ends(geo):
    if geo["type"] == "segment":
        return [geo["start"], geo["end"]]
    if geo["type"] == "arc":
        c = np.array(geo["center"])
        return [c + geo["radius"] * np.array([math.cos(a), math.sin(a)])
                for a in (geo["start_angle"], geo["end_angle"])]
    return [geo["point"]]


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
            ccw = shapely.LinearRing(r).is_ccw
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
                    assert all(polygon_contact_holds(world, key, p, tol, theta)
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
    # closures meet: an end point of one of two adjacent contact manifolds lies on
    # the other
    for a, b in cs.adjacency:
        ma, mb = by[a], by[b]
        if ma.is_free or mb.is_free:
            continue
        ends_a = _ends(ma.geometry)
        ends_b = _ends(mb.geometry)
        assert min(min(geometry_distance(mb.geometry, p) for p in ends_a),
                   min(geometry_distance(ma.geometry, p) for p in ends_b)) < tol, (a, b)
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
    for comp in nx.connected_components(g):
        assert any(n.startswith("free") for n in comp), comp
    return True


def polygon_contact_holds(world, key, x, tol, theta=0.0):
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




def check_graph(cs, boundary_dim=2):
    """The graph of Def. 5.1: connected; manifolds of ``boundary_dim`` bound free
    space; k-contact manifolds meet (k-1)-contact ones whose contacts they contain."""
    g = cs.graph()
    assert nx.is_connected(g)
    by = cs.by_id()
    for m in cs.manifolds:
        nbrs = [by[n] for n in g.neighbors(m.id)]
        if m.dimension == boundary_dim and m.contacts:
            assert any(n.is_free for n in nbrs), m.id
        if len(m.contacts) >= 2:
            assert any(set(n.contact_keys) < set(m.contact_keys) for n in nbrs), m.id
