"""The second physics engine: MuJoCo models of the bundled worlds, checked
against Coulomb's law and the damper worked out by hand, and evaluation
through it."""

import json
import math

import numpy as np
import pytest

import featuregraph as fg
from featuregraph.compiler.cli import main
from featuregraph.projection.damper import RolloutSample, nominal_sample
from featuregraph.projection.engines import engine_for, physics_engine

mujoco = pytest.importorskip("mujoco")

from featuregraph.projection.mujoco_engine import MujocoSimulation, model_xml  # noqa: E402

__all__: list = []


def _sim(world, start, force):
    s = nominal_sample(world, next(iter(world.actions)))
    return MujocoSimulation(world, RolloutSample(np.asarray(start, float),
                                                 s.obstacle_offsets,
                                                 np.asarray(force, float)),
                            1.0 / float(world.sensor["rate_hz"]), engine_for(world))


def _settle(sim, periods):
    for _ in range(periods):
        sim.step()
    return sim


@pytest.mark.parametrize("name", ["point-hole", "planar-assembly", "gearshift-maze",
                                  "guarded-corner", "wedge-ramp"])
def test_models_build_and_start_free(name):
    world = fg.load_world(name)
    sample = nominal_sample(world, next(iter(world.actions)))
    sim = MujocoSimulation(world, sample, 1e-3, engine_for(world))
    assert sim.model.ngeom == len(sim.owners) + 1
    assert set(sim.owners) == set(range(len(world.obstacles)))
    mujoco.mj_forward(sim.model, sim.data)
    assert all(c.dist >= 0 for c in sim.data.contact[:sim.data.ncon])


def test_pressed_onto_a_face_balances_the_command():
    """A point pressed straight down onto point-hole's block top: at rest the
    contact force is minus the command and the point on the face (within the
    position noise)."""
    world = fg.load_world("point-hole")
    sim = _settle(_sim(world, [-0.02, 0.001], [0.0, -1.0]), 300)
    np.testing.assert_allclose(sim.contact_force(), [0.0, 1.0], atol=1e-3)
    assert abs(sim.pose()[1]) < float(world.sensor["position_sigma"])
    assert np.linalg.norm(sim.velocity()) < 1e-4 and sim.in_contact()


@pytest.mark.parametrize("lateral", [0.1, 0.5])
def test_coulomb_on_a_face(lateral):
    """Sticking below mu N; sliding above it with the friction mu times the push
    in every sample (MuJoCo's push chatters while sliding: the means over 0.2 s
    balance the command) and the speed (F_t - mu N) / b."""
    world = fg.load_world("point-hole")
    mu, b = float(world.friction), float(world.damping[0])
    sim = _settle(_sim(world, [-0.045, 0.0], [lateral, -1.0]), 400)   # slides 2 cm, hole-free
    if lateral < mu:
        assert abs(sim.velocity()[0]) < 1e-3 * lateral / b * 10
        assert abs(sim.contact_force()[0] + lateral) < 1e-3
        return
    forces, x0 = [], sim.pose()[0]
    for _ in range(200):
        sim.step()
        forces.append(sim.contact_force())
    forces = np.array(forces)
    pushed = forces[:, 1] > 0.05                 # a sample may fall between two contacts
    assert pushed.mean() > 0.8
    np.testing.assert_allclose(-forces[pushed, 0] / forces[pushed, 1], mu, rtol=0.02)
    assert forces[:, 1].mean() == pytest.approx(1.0, rel=0.02)
    assert (sim.pose()[0] - x0) / 0.2 == pytest.approx((lateral - mu) / b, rel=0.03)


def test_a_light_push_slides_in_contact_every_sample():
    """A point slid along point-hole's block top under a push of 1.5 force
    sigmas: MuJoCo's contact chatters between substeps, but every sensor sample
    holds some of its force (so the truth never flickers to free space) and the
    sample-averaged push stays near the command."""
    world = fg.load_world("point-hole")
    push = 1.5 * float(np.max(world.sensor["force_sigma"]))
    sim = _settle(_sim(world, [-0.045, 0.0], [0.2, -push]), 300)
    touched, normal = [], []
    for _ in range(300):
        sim.step()
        touched.append(sim.in_contact())
        normal.append(sim.contact_force()[1])
    assert all(touched) and sim.velocity()[0] > 0
    assert np.mean(normal) == pytest.approx(push, rel=0.05)
    assert np.std(normal) < 0.4 * push


def test_free_motion_is_the_damper():
    world = fg.load_world("guarded-corner")
    f = np.array([0.0, 0.0, 0.2])
    start = np.asarray(world.start_pose, float)
    sim = _settle(_sim(world, start, f), 50)
    np.testing.assert_allclose(sim.velocity(), f / np.asarray(world.damping), rtol=1e-3)
    np.testing.assert_allclose(sim.contact_force(), 0.0, atol=1e-9)


def test_sphere_in_a_corner_of_boxes():
    """The guarded corner's sphere driven into the corner rests touching three
    boxes, its contact force the command's opposite."""
    world = fg.load_world("guarded-corner")
    act = world.actions["combined"] if "combined" in world.actions else \
        next(iter(world.actions.values()))
    sim = _sim(world, world.start_pose, act)
    for _ in range(60):                       # until it rests (at most 30 s)
        _settle(sim, 500)
        if np.linalg.norm(sim.velocity()) < 1e-6:
            break
    np.testing.assert_allclose(sim.contact_force(), -np.asarray(act)[:3], atol=5e-3)
    assert len(sim.touched) == 3


def test_xml_is_plain_numbers():
    world = fg.load_world("gearshift-maze")
    xml, p, owners = model_xml(world, nominal_sample(world, "a8"), 1e-3,
                               rings=[list(ob.rings) for ob in world.obstacles])
    assert "np." not in xml and p.substeps >= 4 and len(owners) > 10


def test_evaluate_on_mujoco(tmp_path):
    graph = tmp_path / "g.json"
    assert main(["compile", "point-hole", "--rollouts", "10", "-o", str(graph),
                 "--quiet"]) == 0
    out = tmp_path / "report.json"
    assert main(["evaluate", str(graph), "--trials", "1", "--engine", "mujoco", "--seed", "1",
                 "-o", str(out), "--quiet"]) == 0
    report = json.loads(out.read_text())
    assert report["engine"] == "mujoco" and report["trials"] == 5
    assert report["accuracy"] >= 0.9


def test_simulate_on_mujoco(tmp_path):
    """``simulate --engine mujoco`` writes a trace of the trace format from the
    second physics: the same columns, labels of the graph's nodes, the body
    resting where the native engine's rests (the hole's floor under ``down``
    from the world's start), the same bytes for the same seed, and a summary
    line that names the physics."""
    graph = tmp_path / "g.json"
    assert main(["compile", "point-hole", "--rollouts", "10", "-o", str(graph),
                 "--quiet", "--calibration-trials", "0"]) == 0
    g = fg.load_graph(graph)
    paths = {}
    for engine in ("mujoco", "native"):
        paths[engine] = tmp_path / f"{engine}.csv"
        assert main(["simulate", "point-hole", "--action", "down", "--engine", engine,
                     "--graph", str(graph), "--seed", "3", "-o", str(paths[engine]),
                     "--quiet"]) == 0
    again = tmp_path / "again.csv"
    assert main(["simulate", "point-hole", "--action", "down", "--engine", "mujoco",
                 "--graph", str(graph), "--seed", "3", "-o", str(again), "--quiet"]) == 0
    assert again.read_bytes() == paths["mujoco"].read_bytes()
    mj, nat = (fg.read_trace(paths[e]) for e in ("mujoco", "native"))
    assert mj.columns == nat.columns
    assert set(mj.label) <= set(g.nodes)
    assert mj.label[-1] == nat.label[-1] and g.nodes[mj.label[-1]].kind == "contact"
    assert not np.array_equal(mj.position, nat.position)        # another physics
    np.testing.assert_allclose(mj.position[-1], nat.position[-1], atol=2e-3)


def test_simulate_on_mujoco_says_its_physics(capsys, tmp_path):
    out = tmp_path / "t.csv"
    assert main(["simulate", "point-hole", "--action", "down", "--engine", "mujoco",
                 "--duration", "0.1", "-o", str(out)]) == 0
    assert "(mujoco physics)" in capsys.readouterr().err


def test_turning_polygon_agrees_with_the_native_engine():
    """The triangle pushed down onto the block: both engines bring it to rest
    flat on a face under the command, the contact force balancing it."""
    world = fg.load_world("triangle-block")
    action = "down" if "down" in world.actions else next(iter(world.actions))
    sample = nominal_sample(world, action)
    sim = MujocoSimulation(world, sample, 1e-3, engine_for(world))
    _settle(sim, 3000)
    from featuregraph.projection.damper import DamperSimulation, run_simulation
    native = run_simulation(DamperSimulation(world, sample), 3.0)
    end = np.asarray(native["poses"][-1], float)
    np.testing.assert_allclose(sim.pose()[:2], end[:2], atol=5e-4)
    assert abs(sim.pose()[2] - end[2]) < 0.02
    np.testing.assert_allclose(sim.contact_force(), -np.asarray(world.actions[action]),
                               atol=5e-3)


def test_native_report_says_native():
    g = fg.compile_graph("point-hole", rollouts=0)
    assert fg.evaluate(g, 1, actions=["down"], duration=0.2)["engine"] == "native"
    assert math.isfinite(fg.evaluate(g, 1, actions=["down"], duration=0.2,
                                     engine="mujoco")["accuracy"])


# ------------------------------------------------------------------ worlds nobody made
def _drop_and_check(world, sim, distance_to_obstacles, radius, periods=600):
    for _ in range(periods):
        sim.step()
        p = sim.pose()
        assert np.isfinite(p).all()
    # nothing penetrates by more than the contacts' compliance (a quarter sigma)
    # plus a few position sigmas of numerical slack
    psig = float(np.min(np.atleast_1d(world.sensor["position_sigma"])))
    assert distance_to_obstacles(sim.pose()) >= radius - 5 * psig


@pytest.mark.parametrize("seed", range(6))
def test_random_box_unions(seed):
    """A sphere dropped onto seeded unions of boxes (overlapping, touching,
    rotated, nested): it lands, and the exact point-box signed distances say it
    does not sink into any box."""
    from featuregraph.geometry.world import world_from_dict
    from union_checks import box_frames, box_sd, random_box_union, spatial_doc
    obstacles = random_box_union(seed)
    doc = spatial_doc(obstacles, 0.004)
    world = world_from_dict(doc)
    sim = _sim(world, doc["start"]["pose"], [0.05, 0.02, -1.0])
    frames = box_frames(obstacles)
    _drop_and_check(world, sim, lambda p: float(box_sd(frames, p[None])[0].min()), 0.004)
    assert sim.in_contact()


@pytest.mark.parametrize("seed,radius", [(s, r) for s in range(4) for r in (0.0, 0.05)])
def test_random_polygon_unions(seed, radius):
    """A point or a disk dropped onto seeded unions of polygons (overlapping,
    touching along an edge, nested): shapely's distance to the union says it
    does not sink in."""
    import shapely

    from featuregraph.geometry.world import world_from_dict
    from geometry_checks import world_doc
    from union_checks import random_polygon_union
    obstacles = random_polygon_union(seed)
    union = shapely.union_all([shapely.Polygon(o["vertices"]) for o in obstacles])
    top = union.bounds[3]
    moving = {"shape": "disk", "radius": radius} if radius else {"shape": "point"}
    start = [float(union.centroid.x), top + 0.3]
    doc = world_doc(moving, obstacles, start)
    doc["actions"] = [{"name": "down", "force": [0.1, -1.0]}]
    world = world_from_dict(doc)
    sim = _sim(world, start, [0.1, -1.0])
    _drop_and_check(world, sim, lambda p: float(union.distance(shapely.Point(*p))), radius,
                    periods=1500)


def test_box_pressed_into_the_wall_and_table_balances_the_command():
    """box-corner's cube (a MuJoCo convex mesh on slide joints) pushed down and
    along +x: it rests flat on the table against wall-y (the C-obstacle's edge
    at x = 0.06, z = 0.01) with the contact force the command's opposite."""
    world = fg.load_world("box-corner")
    f = np.array([0.1, 0.0, -0.2])
    sim = _settle(_sim(world, [0.05, 0.0, 0.0102], f), 8000)     # 3.3 s of slide
    np.testing.assert_allclose(sim.contact_force(), -f, atol=5e-3)
    np.testing.assert_allclose(sim.pose()[[0, 2]], [0.06, 0.01],
                               atol=2 * float(world.sensor["position_sigma"]))
    assert sim.touched == {0, 2} and np.linalg.norm(sim.velocity()) < 1e-4


@pytest.mark.slow
def test_evaluate_a_polyhedral_body_on_mujoco(tmp_path):
    """The cube's guarded moves simulated by MuJoCo (the body a convex mesh
    among the boxes) and observed with the native graph: at least 95 % of the
    samples right, every trial ending on the right node."""
    graph = tmp_path / "g.json"
    assert main(["compile", "box-corner", "--rollouts", "10", "-o", str(graph),
                 "--quiet"]) == 0
    out = tmp_path / "report.json"
    assert main(["evaluate", str(graph), "--trials", "1", "--engine", "mujoco", "--seed", "1",
                 "-o", str(out), "--quiet"]) == 0
    report = json.loads(out.read_text())
    assert report["engine"] == "mujoco" and report["accuracy"] >= 0.95
    assert report["final_node_correct"] == 1.0


def test_the_force_filter_knows_every_piece_contact():
    """MuJoCo's truth keeps a contact the labeller touches when MuJoCo has its
    obstacle pushing: the filter must know the obstacle of every exact piece's
    contacts (the labeller's names), not only a smooth stratum's surfaces."""
    from round_parts import round_peg_world
    from featuregraph.projection.mujoco_engine import _ForceFilteredLabeller
    world = fg.load_world(round_peg_world(24))
    cs = fg.compute_cspace(world)
    filt = _ForceFilteredLabeller(None, cs.manifolds)
    wall = next(m for m in cs.manifolds if m.id == "S0.0/s0")
    keys = {c.key for p in wall.pieces for c in p.contacts}
    assert len(keys) > 40 and all(filt.obstacle_of[k] == 0 for k in keys)


@pytest.mark.slow
def test_a_round_peg_on_mujoco_is_labelled_by_its_surfaces():
    """A 24-gon peg straight down a 24-gon bore in MuJoCo: the truth labels
    name the wall and, at rest, the wall and the bottom.  The force filter
    knew only a smooth stratum's surface contacts, never touched by name, and
    every label was free, the peg at rest on the bottom included."""
    from round_parts import round_peg_world
    from featuregraph.projection.sensing import simulate_trace
    world = fg.load_world(round_peg_world(24, start=(0.0005, 0.0, 0.02)))
    cs = fg.compute_cspace(world)
    graph = fg.compile_graph(world, rollouts=0, seed=1)
    tr = simulate_trace(world, cs, [("insert", 0.0)], seed=3, duration=4.0,
                        graph_doc=graph.document, engine=physics_engine("mujoco", world))
    labels = list(tr["label"])
    assert labels[-1] == "S0.0/s0+S0.4/s1|f"
    assert sum(label.startswith("S0.0/s0|") for label in labels) > 100
