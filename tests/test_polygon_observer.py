"""A rotating polygon in the observer: theta-intervals, friction at the contact
points, and the simulator's contact labels (peg-in-hole, triangle-block)."""

import math

import numpy as np
import pytest
import shapely

from featuregraph.runtime.estimators import NodeEstimator, SensorNoise
from featuregraph.runtime.models import FRICTION_MARGIN, theta_excess


def _circle_distance(theta, intervals, n=200001):
    """theta's distance to the union of the intervals by dense sampling of them."""
    best = math.inf
    for lo, hi in intervals:
        s = np.linspace(lo, hi, n)
        d = np.abs((theta - s + math.pi) % (2 * math.pi) - math.pi)
        best = min(best, float(d.min()))
    return best


@pytest.mark.parametrize("seed", range(5))
def test_theta_excess_is_the_distance_on_the_circle(seed):
    rng = np.random.default_rng(seed)
    a = np.sort(rng.uniform(-math.pi, math.pi, 4))
    ivs = np.array([[a[0], a[1]], [a[2], a[3]]])
    for theta in rng.uniform(-3 * math.pi, 3 * math.pi, 40):
        assert theta_excess(theta, ivs) == pytest.approx(_circle_distance(theta, ivs),
                                                         abs=1e-4)
    # a point interval, and one wrapping through pi as the C-space writes it
    assert theta_excess(0.3, np.array([[0.0, 0.0]])) == pytest.approx(0.3)
    wrap = np.array([[3.0, math.pi], [-math.pi, -3.0]])
    assert theta_excess(math.pi, wrap) == 0.0
    assert theta_excess(-3.05, wrap) == 0.0
    assert theta_excess(0.0, wrap) == pytest.approx(3.0)


def test_theta_interval_uncertainty_from_the_world():
    """The graph's observer_limits carry a rotating polygon's theta-interval
    variance - the obstacle angle's plus its shift through the body's rim - and
    the observer adds its conditioned angle noise; a disk has none."""
    import featuregraph as fg
    from featuregraph.compiler.models import observer_limits
    from featuregraph.runtime.observer import _sensor_noise
    world = fg.load_world("peg-in-hole")
    osig = world.obstacle_sigma
    rim = max(math.hypot(*v) for v in world.moving.vertices)
    lim = observer_limits(world)
    assert lim["theta_interval_var"] == pytest.approx(osig[2] ** 2 + (max(osig[:2]) / rim) ** 2)
    graph = fg.compile_graph(world, rollouts=0)
    nz = {"position": np.array([1e-5, 1e-5, 5e-5]), "force": np.full(3, 0.01),
          "velocity": np.full(3, 1e-3)}
    assert _sensor_noise(graph, nz).theta_sigma == pytest.approx(
        math.sqrt(lim["theta_interval_var"] + 25e-10))
    assert observer_limits(fg.load_world("gearshift-maze"))["theta_interval_var"] is None


def _a_contact_node(theta_intervals):
    """One type A contact: the obstacle corner q = (0, 0) on the body's bottom edge
    (body frame normal (0, -1), offset 0; the pose's reference point on that edge)."""
    comp = {"type": "A", "n": [0.0, -1.0], "d": 0.0, "a": [0.0, 0.0],
            "obstacle_vertex": [0.0, 0.0], "parameters": ["qx", "qy"],
            "prior_cov": (np.eye(2) * 1e-12).tolist(), "theta_intervals": theta_intervals}
    models = {"c": {"type": "constraint", "constraints": 1, "components": [comp]},
              "vf": {"type": "fixed"}, "vm": {"type": "moving"},
              "h": {"type": "hf", "mean": 0.0, "noise_var": 1.0}}
    return models


def _noise(mu=0.2, theta_sigma=1e-3):
    return SensorNoise(position=np.array([1e-5, 1e-5, 5e-5]),
                       force=np.array([0.01, 0.01, 2.5e-4]),
                       velocity=np.array([5e-4, 5e-4, 2e-3]), v_max=np.array([0.2, 0.2, 5.0]),
                       friction_speed=1.5e-3, force_max=3.0, friction=mu,
                       theta_sigma=theta_sigma)


def test_outside_its_theta_interval_a_contact_loses_likelihood():
    models = _a_contact_node([[-1.0, 0.0]])
    node = {"id": "n", "models": {"constraint": "c", "velocity": "vf", "hf": "h"}}
    noise = _noise(theta_sigma=1e-3)
    inside = NodeEstimator(node, models, noise, 3, kinds=("constraint",))
    outside = NodeEstimator(node, models, noise, 3, kinds=("constraint",))
    nan = np.full(3, np.nan)
    # the pose satisfies the constraint at both angles (the corner at the origin
    # on the rotated bottom edge through the reference point); the force is a
    # 1 N push along the normal at each
    xi, xo = np.array([0.0, 0.0, -0.5]), np.array([0.0, 0.0, 0.01])
    fi = inside.constraint.components[0].residual(xi)[2]
    fo = outside.constraint.components[0].residual(xo)[2]
    li, zi, _ = inside.update(xi, fi, nan, nan)
    lo, zo, _ = outside.update(xo, fo, nan, nan)
    # 0.01 rad outside with sigma 1e-3: 10 sigma, 50 nats and 100 of innovation energy
    assert li - lo == pytest.approx(50.0, abs=1e-6)
    assert zo - zi == pytest.approx(100.0, abs=1e-6)


def test_friction_acts_at_the_contact_point_of_a_polygon():
    """A fixed polygon resting on a corner: a friction wrench at the contact point
    (force along the edge, its moment about the reference point) is inside the cone;
    the same tangential magnitude as a pure torque is not."""
    models = _a_contact_node([[-math.pi, math.pi]])
    node = {"id": "n", "models": {"constraint": "c", "velocity": "vf", "hf": "h"}}
    noise = _noise(mu=0.3)
    est = NodeEstimator(node, models, noise, 3, kinds=("constraint",))
    # pose: reference point at (0.02, 0) with theta = 0, so the corner (0, 0) lies on
    # the bottom edge 20 mm to the left of the reference point
    x = np.array([0.02, 0.0, 0.0])
    c, _, grad = est.constraint.components[0].residual(x)
    assert c == pytest.approx(0.0, abs=1e-15)
    # the constraint's gradient is the unit normal force's wrench at the corner
    np.testing.assert_allclose(grad, [0.0, 1.0, -0.02], atol=1e-12)
    (cx, cy), (tx, ty) = est.constraint.components[0].contact(x)
    assert (cx, cy) == (0.0, 0.0) and abs(tx) == pytest.approx(1.0)
    lam, beta = 1.0, 0.25                     # push 1 N, friction 0.25 N < mu * 1 N
    normal = np.array([0.0, 1.0, -0.02])
    w_fric = np.array([1.0, 0.0, (cx - x[0]) * 0.0 - (cy - x[1]) * 1.0])
    f_ok = lam * normal + beta * w_fric * np.sign(tx)
    ll_ok, _ = est.constraint.force_terms(f_ok, None, [grad], x)
    # by hand: push uniform on [0, F] (Occam), friction uniform on the cone's
    # projection widened by the margin, nothing left across it
    sig = noise.force
    ns = normal / sig
    T = np.linalg.svd(ns[None, :])[2][1:].T          # the tangent space (noise units)
    a = T.T @ (w_fric / sig)
    span = noise.friction * lam * np.linalg.norm(a)
    expect = (-math.log(noise.force_max * np.linalg.norm(ns))
              - math.log(2 * (span + FRICTION_MARGIN)) - 0.5 * math.log(2 * math.pi))
    assert ll_ok == pytest.approx(expect, abs=1e-6)
    # the same tangential size as a torque about the reference point: not friction
    f_bad = lam * normal + np.array([0.0, 0.0, np.linalg.norm(beta * w_fric[:2])
                                     * 0.02])
    ll_bad, _ = est.constraint.force_terms(f_bad, None, [grad], x)
    assert ll_bad < ll_ok - 10.0


def _peg_labeller(gap_tol):
    from featuregraph.geometry.cspace import compute_cspace
    from featuregraph.geometry.world import load_world
    from featuregraph.projection.engines import make_labeller
    from featuregraph.worlds import bundled_world_paths
    world = load_world(bundled_world_paths()["peg-in-hole"])
    cs = compute_cspace(world)
    lab = make_labeller(world, cs.manifolds, 2e-4)
    lab.gap_tol = gap_tol
    rings = [ob.rings for ob in world.obstacles]
    return world, lab, rings


def test_a_gap_is_not_a_contact_but_a_pressed_in_body_is():
    """The simulator's labels for a polygon: a damper body pressed into a contact
    sinks up to the (large) tolerance, but a gap larger than the separation tolerance
    is free space, however small the clearance."""
    world, lab, rings = _peg_labeller(1.5e-5)
    body = np.asarray(world.moving.vertices, float)
    block = shapely.Polygon(world.obstacles[0].rings[0])
    wall = {"B0.0.3/v1", "A0.0.3/e1"}     # the bottom-right vertex, the hole's corner
    for dx, gap_expected, expect in ((0.0002 - 1e-4, 1e-4, set()),
                                     (0.0002 + 1e-4, -1e-4, wall),
                                     (0.0002 + 5e-6, -5e-6, wall),
                                     (0.0002 - 5e-6, 5e-6, wall)):
        pose = np.array([dx, -0.01, 0.0])              # in the hole, shifted right
        peg = shapely.Polygon(body + pose[:2])
        # the gap by shapely: the distance apart, or minus the overlap's width
        gap = peg.distance(block) if not peg.intersects(block) else \
            -peg.intersection(block).area / 0.01
        assert gap == pytest.approx(gap_expected, rel=1e-6)
        keys = lab.touching(rings, pose)
        assert keys == expect, (dx, gap, keys)
    # without the separation tolerance the 0.1 mm gap counted as touching the wall
    _, loose, rings = _peg_labeller(None)
    assert loose.touching(rings, np.array([0.0001, -0.01, 0.0])) == wall


def test_type_b_cotangent_is_the_constraints_gradient():
    """Eq. 8.36 against a central difference of C(x) = n . (r + R(theta) p) - d."""
    from featuregraph.geometry.constraints import type_b_cotangent
    rng = np.random.default_rng(3)
    for _ in range(20):
        phi, theta = rng.uniform(-math.pi, math.pi, 2)
        p = rng.uniform(-0.05, 0.05, 2)
        n = np.array([math.cos(phi), math.sin(phi)])

        def c(x):
            ct, st = math.cos(x[2]), math.sin(x[2])
            return float(n @ (x[:2] + np.array([ct * p[0] - st * p[1], st * p[0] + ct * p[1]])))
        x = np.array([*rng.uniform(-0.1, 0.1, 2), theta])
        h = 1e-6
        fd = np.array([(c(x + h * e) - c(x - h * e)) / (2 * h) for e in np.eye(3)])
        np.testing.assert_allclose(type_b_cotangent(phi, p, theta), fd, atol=1e-9)


def test_global_reset_scores_every_node_before_pruning():
    """A global reset re-seeds every node whose contacts hold on the samples
    none of the old paths explained; the beam then keeps the node that fits,
    not the first forty ids, and the nodes left out fit far worse."""
    from featuregraph.compiler.graph import build_graph_document
    from featuregraph.geometry.cspace import compute_cspace
    from featuregraph.geometry.world import load_world
    from featuregraph.projection.sensing import simulate_trace
    from featuregraph.runtime.graphio import graph_from_document
    from featuregraph.runtime.observer import Observer
    from featuregraph.worlds import bundled_world_paths
    world = load_world(bundled_world_paths()["triangle-block"])
    cs = compute_cspace(world)
    graph = graph_from_document(build_graph_document(world, cs, rollouts=0))
    doc = graph.document
    tr = simulate_trace(world, cs, [("down", 0.0)], seed=5, graph_doc=doc, rest_time=1.0)
    labels = tr["label"]
    final = labels[-1]
    first = labels.index(final)
    assert len(labels) - first > 900 and final.endswith("|f")
    cands = sorted(n["id"] for n in doc["nodes"] if n["kind"] != "impact")
    # the node the body rests in is not among the first ids (the old reset's beam)
    assert cands.index(final) >= 40
    obs = Observer(graph, action="down")
    wrong = next(n for n in cands if n.startswith("free") and n.endswith("|m"))
    obs.paths = [obs._new_path(wrong, 0, 0.0)]
    i0 = first + 100
    obs.run(tr["t"][i0:i0 + 400], tr["position"][i0:i0 + 400], tr["force"][i0:i0 + 400])
    # every path mismatching: the reset (what step() does after reset_samples of it)
    obs._global_reset(obs.k - 1)
    seeded = {p.node for p in obs.paths}
    assert final in seeded and len(seeded) < len(cands)
    # the nodes the reset screened out (their contacts do not hold at the last
    # sample) score, replayed on the window as every node once was, below the
    # beam's reach of the best seeded path: the beam would have dropped them too
    best = max(p.ll for p in obs.paths)
    r = obs.recent[0][0]
    for node in sorted(set(cands) - seeded)[::7]:
        path = obs._new_path(node, r, obs.paths[0].ll_start)
        obs._replay(path, list(obs.recent))
        assert path.ll < best - obs.gap, node
    obs._prune()
    # scored on the mismatch window, the resting node is the best right away
    assert obs.best() == final
    res = obs.run(tr["t"][i0 + 400:], tr["position"][i0 + 400:], tr["force"][i0 + 400:])
    assert next(iter(res[-1][1])) == final


def _translating_triangle():
    """triangle-block with its rotation turned off: a translating polygon, pose (x, y)."""
    import json
    from featuregraph.worlds import bundled_world_path
    doc = json.loads(bundled_world_path("triangle-block").read_text())
    doc["moving"]["rotation"] = False
    for block, key in ((doc["start"], "pose"), (doc["start"], "sigma"),
                       (doc["controller"], "damping")):
        block[key] = block[key][:2]
    for a in doc["actions"]:
        a["force"] = a["force"][:2]
    for key in ("force_sigma", "position_sigma"):
        if isinstance(doc["sensor"][key], list):
            doc["sensor"][key] = doc["sensor"][key][:2]
    return doc


def test_a_translating_polygon_runs_through_the_observer():
    """A polygon with "rotation": false (pose x, y): its type A/B components are
    scored at theta = 0 (they read x[2] and raised IndexError before); the
    observer ends in the contact the simulation ends in."""
    import featuregraph as fg
    world = fg.load_world(_translating_triangle())
    assert world.kind.name == "planar-polygon"
    graph = fg.compile_graph(world, rollouts=10, chain=0, backprojection_cells=16)
    action = list(world.actions)[0]
    trace = fg.simulate(world, [action], seed=1, graph=graph)
    probs = fg.Observer(graph, action=action).update(trace.t, trace.position, trace.force)
    assert abs(sum(probs.values()) - 1.0) < 1e-9
    assert next(iter(probs)) == trace["label"][-1]
    report = fg.evaluate(graph, 1, actions=[action], seed=0)
    assert report["accuracy"] > 0.5, report["accuracy"]


def test_a_reset_screens_by_position_only_where_constraints_are_scored():
    """The reset's screen reads positions: the full observer seeds only the
    nodes whose contacts hold; a high-frequency-only ablation (§7.3), which
    scores no positions, seeds every node as before."""
    import numpy as np

    import featuregraph as fg
    graph = fg.compile_graph("point-hole", rollouts=0, backprojection_cells=0)
    probe = fg.Observer(graph, action="down")
    allowed = {n for n, nd in probe.nodes.items() if nd["kind"] != "impact"
               and probe._allowed(n, "down")}
    seeded = {}
    for models in (("constraint", "velocity", "hf"), ("hf",)):
        obs = fg.Observer(graph, action="down", models=models)
        t = np.arange(400) / 1000.0
        obs.update(t, np.tile([0.0, 0.03], (400, 1)), np.zeros((400, 2)))   # in free space
        replayed, replay = set(), obs._replay
        obs._replay = lambda path, samples, floor=None: (replayed.add(path.node),
                                                         replay(path, samples, floor))[1]
        obs._global_reset(obs.k - 1)
        seeded[models[0]] = replayed           # (those out of the beam's reach: cut short)
        assert {p.node for p in obs.paths} <= replayed
    assert seeded["hf"] == allowed
    assert seeded["constraint"] < allowed
    assert all(n.startswith("free") for n in seeded["constraint"])
