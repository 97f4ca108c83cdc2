"""Back-projection partitions of free space (thesis Def. 5.4, Figs 5.3-5.4) and the
gear-shift maze under the thesis's action 1 (§9.2)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import shapely

from geometry_checks import world_doc

from featuregraph.compiler.graph import build_graph_document
from featuregraph.geometry.cspace import compute_cspace
from featuregraph.geometry.formats import dumps_document, validate_document
from featuregraph.geometry.world import load_world, world_from_dict
from featuregraph.projection.backproject import (_first_hits, backproject_action,
                                                 c_obstacles, cone_rays)
from featuregraph.projection.forward import ForwardProjection
from featuregraph.worlds import bundled_world_paths

HOLE = {"E0.0.3", "E0.0.4", "E0.0.5", "E0.0.3+E0.0.4", "E0.0.4+E0.0.5"}


def test_c_obstacles_match_minkowski_sums():
    sq = [[0, 0], [0.04, 0], [0.04, 0.03], [0, 0.03]]
    disk = world_from_dict(world_doc({"shape": "disk", "radius": 0.005},
                                     [{"name": "b", "vertices": sq}], [0.1, 0.1]))
    c = c_obstacles(disk)
    # area of a convex polygon grown by r: A + P r + pi r^2 (up to the arc chords)
    r = 0.005
    exact = 0.04 * 0.03 + 2 * (0.04 + 0.03) * r + math.pi * r * r
    assert c.area == pytest.approx(exact, rel=2e-3)
    tri = [[0.0, 0.0], [0.01, 0.0], [0.0, 0.02]]
    poly = world_from_dict(world_doc({"shape": "polygon", "vertices": tri, "rotation": False},
                                     [{"name": "b", "vertices": sq}], [0.1, 0.1]))
    got = c_obstacles(poly)
    # convex: the hull of all pairwise sums of obstacle and reflected body vertices
    ref = shapely.MultiPoint([np.add(a, np.negative(b)) for a in sq for b in tri]).convex_hull
    assert got.symmetric_difference(ref).area < 1e-12


def test_first_hits_match_shapely_ray_casts():
    world = load_world(bundled_world_paths()["point-hole"])
    poly = world.obstacles[0].polygon
    ring = np.asarray(poly.exterior.coords)
    A, B = ring[:-1], ring[1:]
    rng = np.random.default_rng(5)
    P = np.column_stack([rng.uniform(-0.06, 0.06, 300), rng.uniform(0.001, 0.03, 300)])
    P = P[~shapely.contains_xy(poly, P[:, 0], P[:, 1])]
    for ang in (-80.0, -63.0, -100.0, -135.0):
        d = np.array([math.cos(math.radians(ang)), math.sin(math.radians(ang))])
        T, J = _first_hits(P, d, A, B, 1e-12)
        for p, t, j in zip(P, T, J):
            hit = shapely.LineString([p, p + d]).intersection(poly.boundary)
            pts = [np.asarray(g.coords[0]) for g in shapely.get_parts(hit)] if \
                not hit.is_empty else []
            if not pts:
                assert j < 0
                continue
            ref = min(float(np.linalg.norm(q - p)) for q in pts)
            assert t == pytest.approx(ref, abs=1e-12)


@pytest.fixture(scope="module")
def hole():
    world = load_world(bundled_world_paths()["point-hole"])
    cs = compute_cspace(world)
    return world, cs, backproject_action(world, cs, "down-right", cells=48)


def test_after_the_hole_edge_only_the_hole_can_come_next(hole):
    """Fig 5.3 vs 5.4: sliding right along the top surface off the hole's edge, the
    body enters a partition whose next contacts are all inside the hole."""
    world, cs, parts = hole
    fp = parts["free#0"]
    just_past = fp.sets[fp.locate([-0.0045, -0.0004])]
    assert just_past and just_past <= HOLE
    # from above the right-hand top surface, the hole is out of reach
    right = fp.sets[fp.locate([0.02, 0.01])]
    assert "E0.0.2" in right and not right & HOLE
    # from above the left-hand top surface: land, slide off into the hole
    left = fp.sets[fp.locate([-0.03, 0.01])]
    assert {"E0.0.6", "V0.0.6", "E0.0.4"} <= left and "E0.0.2" not in left
    # the whole free node would have allowed the other top surface as well
    assert len(fp.sets) > 3


def test_first_contacts_are_in_every_cells_index_set(hole):
    """Independent check: the first surface a cone ray from a free point hits
    (shapely) is one the point's partition can reach."""
    world, cs, parts = hole
    fp = parts["free#0"]
    poly = world.obstacles[0].polygon
    dirs, _ = cone_rays(world, "down-right")
    rng = np.random.default_rng(11)
    names = {m.id: m for m in cs.manifolds}
    checked = 0
    for _ in range(300):
        p = np.array([rng.uniform(-0.055, 0.055), rng.uniform(-0.009, 0.025)])
        if poly.buffer(2e-3).contains(shapely.Point(p)):
            continue
        k = fp.locate(p, reach=0)
        if k is None:
            continue
        for d in dirs:
            hit = shapely.LineString([p, p + 0.5 * d]).intersection(poly.boundary)
            if hit.is_empty:
                continue
            q = min((np.asarray(g.coords[0]) for g in shapely.get_parts(hit)),
                    key=lambda q: np.linalg.norm(q - p))
            # the edge that holds the hit point (away from the corners)
            for j in range(8):
                a = np.asarray(poly.exterior.coords[j])
                b = np.asarray(poly.exterior.coords[j + 1])
                if shapely.LineString([a, b]).distance(shapely.Point(q)) < 1e-12 and \
                        min(np.linalg.norm(q - a), np.linalg.norm(q - b)) > 3e-3:
                    assert f"E0.0.{j}" in names
                    assert f"E0.0.{j}" in fp.sets[k], (p, d, j, sorted(fp.sets[k]))
                    checked += 1
    assert checked > 200


def test_compiled_graph_enters_the_hole_partition(tmp_path):
    world = load_world(bundled_world_paths()["point-hole"])
    cs = compute_cspace(world)
    proj = ForwardProjection(world, cs, seed=2, rollouts=20, chain=0, actions=["down-right"],
                             backprojection_cells=40)
    doc = build_graph_document(world, cs, seed=2, rollouts=20, actions=["down-right"],
                               projection=proj)
    validate_document(json.loads(dumps_document(doc)), "graph")
    nodes = {n["id"]: n for n in doc["nodes"]}
    act = [e for e in doc["edges"] if e["kind"] == "action"]
    # the start is a partition of free space, not the whole free node
    start = doc["start_per_action"]["down-right"]
    assert all(nodes[n].get("action") == "down-right" for n in start)
    # leaving the corner of the hole's edge enters a partition that reaches the hole only
    exits = [e["target"] for e in act if e["source"] == "V0.0.6|f"]
    assert exits
    for x in exits:
        assert nodes[x]["kind"] == "free"
        assert set(nodes[x]["partition"]["reach"]) <= HOLE
        # ... and what the rollouts did next agrees with it
        nxt = [e["target"] for e in act if e["source"] == x]
        assert nxt and all(nodes[t]["manifold"] in HOLE for t in nxt)
    # the partitions carry their regions, inside the box around the block
    for n in doc["nodes"]:
        if n.get("action"):
            assert n["partition"]["area"] > 0 and n["partition"]["region"]


def _segment(cs, start, end, tol=1e-9):
    for m in cs.manifolds:
        g = m.geometry
        if g.get("type") == "segment":
            a, b = np.asarray(g["start"]), np.asarray(g["end"])
            if (np.allclose(a, start, atol=tol) and np.allclose(b, end, atol=tol)) or \
                    (np.allclose(a, end, atol=tol) and np.allclose(b, start, atol=tol)):
                return m.id
    raise AssertionError(f"no segment {start} {end}")


def test_maze_action_1_goes_through_neutral_into_the_tail():
    """§9.2: the thesis's action 1 (our a8, 315 degrees) from the start at the top of
    the left leg: down its right wall, across the neutral crossbar, down the right
    leg's right wall into the tail, and to rest in the tail's end corner."""
    world = load_world(bundled_world_paths()["gearshift-maze"])
    cs = compute_cspace(world)
    r = world.moving.radius
    proj = ForwardProjection(world, cs, seed=3, rollouts=20, chain=0, actions=["a8"],
                             backprojection_cells=48)
    doc = build_graph_document(world, cs, seed=3, rollouts=20, actions=["a8"],
                               projection=proj)
    # the walls, from the maze's own numbers (channel 14 mm, legs at x 0-14 and 46-60,
    # crossbar y 30-44, tail y 0-14 up to x = 86)
    left_wall = _segment(cs, [0.014 - r, 0.044], [0.014 - r, 0.074 - r])
    neutral = _segment(cs, [0.014, 0.03 + r], [0.046, 0.03 + r])
    right_wall = _segment(cs, [0.06 - r, 0.014], [0.06 - r, 0.074 - r])
    tail = _segment(cs, [0.046 + r, r], [0.086 - r, r])
    end = next(m.id for m in cs.manifolds if m.dimension == 0 and "point" in m.geometry
               and np.allclose(m.geometry["point"][:2], [0.086 - r, r], atol=1e-9))
    succ = {}
    for e in doc["edges"]:
        if e["kind"] == "action":
            succ.setdefault(e["source"].split("|")[0], set()).add(e["target"].split("|")[0])

    def reach(m):
        seen, stack = set(), [m]
        while stack:
            for t in succ.get(stack.pop(), ()):
                t = t if ">" not in t else t.split(">")[1]      # through impact nodes
                if t not in seen:
                    seen.add(t)
                    stack.append(t)
        return seen

    # the start is in the left leg's free space (a 3-sigma start touches a wall)
    starts = doc["start_per_action"]["a8"]
    free_start = [n for n in starts if n.startswith("free#1/a8/")]
    assert sum(starts[n] for n in free_start) >= 0.9
    assert all(left_wall in reach(n.split("|")[0]) for n in free_start)
    assert neutral in reach(left_wall)
    assert right_wall in reach(neutral) and tail in reach(neutral)
    assert end in reach(tail)
    # guarded moves do not come back (free space is split by back-projection: as one
    # node it would connect everything, Fig 5.3)
    assert left_wall not in reach(neutral) and neutral not in reach(tail)
    assert doc["stuck"]["a8"].get(f"{end}|f", 0.0) >= 0.9
