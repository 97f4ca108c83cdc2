"""Forward projection: action edges from seeded rollouts, their probabilities and
intervals, stuck outcomes, and the point-hole world's guarded move."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from geometry_checks import world_doc

from featuregraph.compiler.graph import build_graph_document
from featuregraph.geometry.cspace import compute_cspace
from featuregraph.geometry.formats import dumps_document, validate_document
from featuregraph.geometry.world import load_world, world_from_dict
from featuregraph.projection.forward import project_action, wilson_interval
from featuregraph.projection.labels import Labeller
from featuregraph.worlds import bundled_world_paths


def test_wilson_interval_known_values():
    lo, hi = wilson_interval(5, 10)
    assert lo == pytest.approx(0.2366, abs=1e-4) and hi == pytest.approx(0.7634, abs=1e-4)
    assert wilson_interval(0, 20)[0] == 0.0 and wilson_interval(20, 20)[1] == 1.0


def test_point_hole_guarded_move_down():
    """Straight down from above the left top surface: every rollout lands on that
    surface through the impact node and stays there (pushing into it)."""
    world = load_world(bundled_world_paths()["point-hole"])
    cs = compute_cspace(world)
    doc = build_graph_document(world, cs, rollouts=40, projection=lambda a, ids:
                               project_action(world, cs, ids, a, seed=1, rollouts=40)
                               if a == "down" else {"edges": {}, "departures": {},
                                                    "stuck": {}, "visits": {}, "start": {"free#0|f": 1},
                                                    "rollouts": 0, "rule": "skipped"})
    validate_document(json.loads(dumps_document(doc)), "graph")
    down = [e for e in doc["edges"] if e["kind"] == "action" and e["action"] == "down"]
    pairs = {(e["source"], e["target"]): e for e in down}
    assert ("free#0|f", "free#0|m") in pairs
    assert pairs[("free#0|f", "free#0|m")]["probability"] == 1.0
    # the top surface left of the hole is edge 6 of the block
    assert ("free#0|m", "free#0>E0.0.6|i") in pairs
    assert ("free#0>E0.0.6|i", "E0.0.6|f") in pairs
    assert doc["stuck"]["down"] == {"E0.0.6|f": 1.0}
    # probabilities of a source's action edges add up to one; intervals hold them
    by_src = {}
    for e in down:
        by_src[e["source"]] = by_src.get(e["source"], 0.0) + e["probability"]
        lo, hi = e["interval"]
        assert lo <= e["probability"] <= hi
    assert all(v == pytest.approx(1.0) for v in by_src.values())
    assert doc["compiler"]["stopping"]["down"]["rollouts"] <= 40


def test_friction_cone_outcomes():
    """A disk pushed into the floor of an L, the commands spread over a cone that
    straddles the friction cone (stick when steeper than atan(1/mu) = 63.43 deg):
    exactly the rollouts whose sampled command is inside the friction cone stick
    on the floor; the others slide towards the corner (the slowest are still
    sliding when the action's time is up)."""
    from featuregraph.projection.damper import sample_rollout
    mu, centre, cone = 0.5, 55.0, 15.0
    a = math.radians(centre)
    doc = world_doc({"shape": "disk", "radius": 0.005},
                    [{"name": "L", "vertices": [[-0.2, -0.1], [0.1, -0.1], [0.1, 0.1],
                                                 [0.06, 0.1], [0.06, 0.0], [-0.2, 0.0]]}],
                    [0.0, 0.005])
    doc["friction"] = mu
    doc["controller"] = {"type": "generalized-damper", "damping": [20.0, 20.0],
                         "cone_half_angle_deg": cone}
    doc["actions"] = [{"name": "push", "force": [0.2 * math.cos(a), -0.2 * math.sin(a)]}]
    world = world_from_dict(doc)
    cs = compute_cspace(world)
    ids = {f"{m.id}|{v}" for m in cs.manifolds for v in "fm"}
    n = 120
    res = project_action(world, cs, ids, "push", seed=7, rollouts=n, batch=n)
    floor = "E0.0.4"                     # the top of the block the disk starts on
    corner = next(m.id for m in cs.manifolds if len(m.contacts) == 2)
    children = np.random.SeedSequence([7, 0]).spawn(n)
    angles = np.array([math.degrees(math.atan2(-f[1], f[0])) for f in
                       (sample_rollout(world, "push", c).force for c in children)])
    inside = int(np.sum(angles > math.degrees(math.atan(1 / mu))))
    assert res["stuck"].get(f"{floor}|f", 0) == inside
    # the cone's share inside the friction cone, (70 - 63.43) / 30 = 0.219
    p = (centre + cone - math.degrees(math.atan(1 / mu))) / (2 * cone)
    assert abs(inside / n - p) < 3.5 * math.sqrt(p * (1 - p) / n)
    # the steep-but-sliding ones reach the corner and rest there
    fast = int(np.sum(angles < 58.0))
    assert res["stuck"].get(f"{corner}|f", 0) >= fast
    assert (f"{floor}|m", f"{corner}|f") in res["edges"] or \
        (f"{floor}|m", f"{corner}|m") in res["edges"]


def test_labeller_maps_poses_to_manifolds():
    world = load_world(bundled_world_paths()["gearshift-maze"])
    cs = compute_cspace(world)
    lab = Labeller(world, cs.manifolds, 1e-4 * world.scale)
    rings = [[np.asarray(r, float) for r in ob.rings] for ob in world.obstacles]
    r = world.moving.radius
    assert lab.label(rings, np.array([0.007, 0.064])) == "free#1"
    assert lab.label(rings, np.array([r, 0.06])).startswith("E0.1.")
    corner = lab.label(rings, np.array([r, r]))
    assert set(corner.split("+")) == {"E0.1.7", "E0.1.8"}


@pytest.mark.slow
def test_dask_cluster_gives_the_same_graph(tmp_path):
    """Rollouts on a real Dask LocalCluster (loopback) give the local graph byte for byte."""
    distributed = pytest.importorskip("distributed")
    from featuregraph.compiler.cli import main
    local, remote = tmp_path / "local.json", tmp_path / "dask.json"
    opts = ["--chain", "3", "--backprojection-cells", "20"]
    assert main(["compile", "point-hole", "-o", str(local), "--quiet", "--rollouts", "12",
                 "--seed", "4", *opts]) == 0
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  host="127.0.0.1", dashboard_address=None) as cluster:
        assert main(["compile", "point-hole", "-o", str(remote), "--quiet", "--rollouts",
                     "12", "--seed", "4", "--scheduler", cluster.scheduler_address,
                     *opts]) == 0
    assert local.read_bytes() == remote.read_bytes()
    assert main(["compile", "point-hole", "-o", str(tmp_path / "x.json"), "--quiet",
                 "--scheduler", "tcp://127.0.0.1:1"]) == 2
    assert not (tmp_path / "x.json").exists()
