"""Rotating polygons: (x, y, theta) manifolds checked against placed-body geometry,
an independent fixed-theta Minkowski slice, and analytic counts for convex pairs."""

from __future__ import annotations

import json
import math
from functools import lru_cache

import numpy as np
import pytest
import shapely
from shapely.geometry import Polygon

from featuregraph.geometry.cspace import compute_cspace
from featuregraph.geometry.formats import validate_document
from featuregraph.geometry.rotating import critical_thetas
from featuregraph.geometry.world import load_world, world_from_dict
from featuregraph.worlds import bundled_world_paths

from geometry_checks import (check_graph, minkowski_boundary, placed_body,
                             polygon_contact_holds, polygon_touching, random_star, world_doc)


@lru_cache(maxsize=None)
def bundled(name):
    world = load_world(bundled_world_paths()[name])
    return world, compute_cspace(world)


def _no_penetration(world, x, theta, tol):
    body = Polygon(placed_body(world, x, theta)).buffer(-tol, join_style="mitre")
    return not any(body.intersects(ob.polygon) for ob in world.obstacles)


def check_rotating(world, cs):
    """Sampled points of every manifold: exactly the declared contacts touch and
    nothing penetrates (placed-body shapely checks).  Samples within 1e-4 rad of a
    theta-interval end or a critical theta are nearly flush - the next feature is
    closer than the checking tolerance there - and are skipped."""
    tol = world.tol.sample
    crit = np.array(critical_thetas(world))

    def _near_end(m, th, margin=1e-4):
        return any(abs(th - e) < margin for iv in m.theta_intervals for e in iv) or \
            bool(np.any(np.abs((crit - th + math.pi) % (2 * math.pi) - math.pi) < margin))

    for m in cs.manifolds:
        if m.is_free:
            continue
        declared = set(m.contact_keys)
        geo = m.geometry
        if geo["type"] == "ruled-surface":
            assert len(m.contacts) == 1
            for smp in geo["samples"]:
                if _near_end(m, smp["theta"]):
                    continue
                a, b = np.array(smp["start"]), np.array(smp["end"])
                if np.hypot(*(b - a)) < 100 * tol:  # a sliver: every point is near a corner
                    continue
                for t in (0.25, 0.5, 0.75):
                    x = a + t * (b - a)
                    assert _no_penetration(world, x, smp["theta"], tol), m.id
                    got = polygon_touching(world, x, tol, smp["theta"])
                    assert got == declared, (m.id, smp["theta"], got)
                assert any(lo - 1e-7 <= smp["theta"] <= hi + 1e-7
                           for lo, hi in m.theta_intervals), m.id
        elif geo["type"] == "curve":
            assert len(m.contacts) == 2
            for x, y, th in geo["samples"]:
                if _near_end(m, th):
                    continue
                assert _no_penetration(world, (x, y), th, tol), m.id
                assert all(polygon_contact_holds(world, k, (x, y), tol, th) for k in declared)
                assert polygon_touching(world, (x, y), tol, th) <= declared
        elif geo["type"] == "segment":  # flush edge-edge, at one theta
            th = geo["theta"]
            assert m.theta_intervals == [[th, th]]
            a, b = np.array(geo["start"]), np.array(geo["end"])
            for t in (0.3, 0.5, 0.7):
                x = a + t * (b - a)
                assert _no_penetration(world, x, th, tol), m.id
                assert polygon_touching(world, x, tol, th) == declared, m.id
        else:
            x, y, th = geo["point"]
            assert len(m.contacts) >= 3
            assert _no_penetration(world, (x, y), th, tol), m.id
            assert all(polygon_contact_holds(world, k, (x, y), tol, th) for k in declared), m.id


def check_slices_against_minkowski(world, cs, thetas):
    """Every point of the independent fixed-theta boundary is covered: its touching
    contact set is a manifold whose theta-intervals contain theta."""
    tol = world.tol.sample
    by_contacts = {}
    for m in cs.manifolds:
        by_contacts.setdefault(frozenset(m.contact_keys), []).append(m)
    for th in thetas:
        boundary = minkowski_boundary(world, th).boundary
        for line in shapely.get_parts(boundary):
            c = np.asarray(line.coords)
            for p in 0.5 * (c[1:] + c[:-1]):
                got = frozenset(polygon_touching(world, p, tol, th))
                assert got, (th, p)
                ms = by_contacts.get(got, [])
                assert any(lo - 1e-7 <= th <= hi + 1e-7 for m in ms
                           for lo, hi in m.theta_intervals), (th, sorted(got))


@pytest.mark.parametrize("name", ["triangle-block", "peg-in-hole"])
def test_bundled_rotating_manifolds(name):
    world, cs = bundled(name)
    check_rotating(world, cs)
    rng = np.random.default_rng(3)
    check_slices_against_minkowski(world, cs, list(rng.uniform(-math.pi, math.pi, 12)))
    doc = json.loads(json.dumps(cs.to_json()))
    validate_document(doc, "cspace")
    ids = {m["id"] for m in doc["manifolds"]}
    assert all(a in ids and b in ids for a, b in doc["adjacency"])
    free = [m for m in cs.manifolds if m.is_free]
    assert len(free) == 1  # everything is reachable from outside
    check_graph(cs)


def test_peg_in_hole_thin_insertion_slice():
    """The peg fits into the hole only for |theta| below the jamming angle."""
    world, cs = bundled("peg-in-hole")
    check_slices_against_minkowski(world, cs, [0.0, 0.002, -0.005, 0.009])
    # the bottom of the hole: peg vertex 0 and 1 on the hole bottom edge (edge 4), flush
    flush = [m for m in cs.manifolds if set(m.contact_keys) == {"B0.0.4/v0", "B0.0.4/v1"}]
    assert len(flush) == 1 and flush[0].theta_intervals == [[0.0, 0.0]]
    geo = flush[0].geometry
    # 0.4 mm of lateral play at the bottom: x from -0.0002 to 0.0002, y = -0.03
    xs = sorted([geo["start"][0], geo["end"][0]])
    assert xs == pytest.approx([-0.0002, 0.0002], abs=1e-12)
    assert geo["start"][1] == pytest.approx(-0.03, abs=1e-12)


def test_triangle_block_analytic():
    """Convex triangle vs convex quadrilateral: nothing is clipped, so there are
    12 type B and 12 type A surfaces, 12 flush angles each with 3 two-contact flush
    segments and 2 three-contact end points, and the vertex-vertex curves of each
    (moving vertex p, obstacle vertex q) span 2 pi - alpha_p - beta_q of theta."""
    world, cs = bundled("triangle-block")
    dims = {}
    for m in cs.manifolds:
        dims.setdefault((m.dimension, len(m.contacts), m.geometry["type"]), []).append(m)
    assert len(dims[(2, 1, "ruled-surface")]) == 24
    assert len(dims[(1, 2, "segment")]) == 36
    assert len(dims[(0, 3, "point")]) == 24
    curves = dims[(1, 2, "curve")]
    assert len(curves) == 36
    body = np.asarray(world.moving.vertices)
    obst = np.asarray(world.obstacles[0].rings[0])

    def angle(v, i):
        a, b = v[(i + 1) % len(v)] - v[i], v[i - 1] - v[i]
        return math.acos(a @ b / np.linalg.norm(a) / np.linalg.norm(b))

    span = {}
    for m in curves:
        ps, qs = set(), set()
        for c in m.contacts:
            if c.type == "B":
                ps.add(c.moving)
                qs |= {c.feature, (c.feature + 1) % 4}
            else:
                qs.add(c.feature)
                ps |= {c.moving, (c.moving + 1) % 3}
        # the shared vertex of the two contacts' features
        bs = [c for c in m.contacts if c.type == "B"]
        as_ = [c for c in m.contacts if c.type == "A"]
        if len(bs) == 2:
            p = bs[0].moving
            q = ({bs[0].feature, (bs[0].feature + 1) % 4} &
                 {bs[1].feature, (bs[1].feature + 1) % 4}).pop()
        elif len(as_) == 2:
            q = as_[0].feature
            p = ({as_[0].moving, (as_[0].moving + 1) % 3} &
                 {as_[1].moving, (as_[1].moving + 1) % 3}).pop()
        else:
            p, q = bs[0].moving, as_[0].feature
        span[(p, q)] = span.get((p, q), 0.0) + sum(hi - lo for lo, hi in m.theta_intervals)
    assert len(span) == 12
    for (p, q), total in span.items():
        assert total == pytest.approx(2 * math.pi - angle(body, p) - angle(obst, q), abs=1e-6)


def test_concave_body_and_obstacle_rotating():
    """A concave (star) body rotating against a concave obstacle: clipped surfaces and
    three-contact points where a surface vanishes between two corners."""
    rng = np.random.default_rng(11)
    while True:
        body = np.round(random_star(rng, np.zeros(2), 0.4, 5), 6)
        if Polygon(body).is_valid:
            break
    doc = world_doc({"shape": "polygon", "rotation": True, "vertices": body.tolist()},
                    [{"name": "u", "vertices": [[-1, -1], [1, -1], [1, 1], [0.4, 1],
                                                [0.4, -0.2], [-0.4, -0.2], [-0.4, 1],
                                                [-1, 1]]}], [5.0, 5.0, 0.0])
    world = world_from_dict(doc)
    cs = compute_cspace(world, base_step=math.radians(3))
    check_rotating(world, cs)
    check_slices_against_minkowski(world, cs, list(rng.uniform(-math.pi, math.pi, 6)))
    assert any(m.dimension == 0 for m in cs.manifolds)
