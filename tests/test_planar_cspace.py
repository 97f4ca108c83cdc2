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
from shapely.geometry import Polygon

from geometry_checks import (check_complete, check_cspace, random_convex, random_obstacles,
                             random_star, world_doc)

from featuregraph.geometry.cspace import compute_cspace
from featuregraph.geometry.formats import validate_document
from featuregraph.geometry.world import load_world, world_from_dict
from featuregraph.worlds import bundled_world_paths

PLANAR_TRANSLATING = ["gearshift-maze", "point-hole", "planar-assembly"]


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
    from featuregraph.geometry.cspace import CSpace
    from featuregraph.geometry.planar import manifolds_from_arrangement
    from featuregraph.geometry.planar import slice_arrangement
    world = load_world(bundled_world_paths()[name])
    rng = np.random.default_rng(7)
    thetas = list(rng.uniform(-math.pi, math.pi, 10)) + [0.0, math.pi / 2]
    for th in thetas:
        manifolds, adjacency = manifolds_from_arrangement(slice_arrangement(world, theta=th))
        cs = CSpace(world, manifolds, adjacency)
        check_cspace(world, cs, n_samples=4, theta=th)
        check_complete(world, cs, theta=th)
