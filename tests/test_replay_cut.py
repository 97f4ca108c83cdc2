"""The observer stops replaying a new path once its estimators' log-likelihood
bound (``NodeEstimator.ll_bound``) cannot bring it back within the beam's gap.
That is exact only if no update ever scores above the bound, and only if the
beam is then the same as with every replay run to the end: both are checked
here, the bound on some 80 nodes of each of seven worlds (every contact
component type among them, two of them tessellated CAD parts), fed their own samples and samples made to fit as
well as a sample can."""

import math

import numpy as np
import pytest

import featuregraph as fg
from featuregraph.runtime.estimators import NodeEstimator
from featuregraph.runtime.observer import Observer

#: every kind of contact component: lines and points, lines and circles,
#: translating polygons' types A/B, rotating ones' with theta-intervals,
#: planes, cylinders and spheres; and a round peg and bore as CAD exports them at two tessellations (8
#: segments: a non-convex polyhedron of planes; 24: cylinders and cones
#: recognised in the mesh), worlds made elsewhere than the bundled files
WORLDS = ["point-hole", "gearshift-maze", "triangle-block", "peg-in-hole", "wedge-ramp",
          "round-peg-8", "round-peg-24"]


def _world(name):
    if name.startswith("round-peg-"):
        from featuregraph.geometry.world import world_from_dict
        from round_parts import round_peg_world
        return world_from_dict(round_peg_world(int(name.rsplit("-", 1)[1])))
    return fg.load_world(name)


def _samples(obs, world, graph, cs):
    """Conditioned samples of two actions' traces, and the same made easy to
    fit: zero force, zero velocity, no velocity yet, the high-frequency
    signal at a model's mean."""
    out = []
    for seed, action in enumerate(graph.actions[:2], start=1):
        trace = fg.simulate(world, [action], seed=seed, duration=0.6, cspace=cs)
        cond = Observer(graph).conditioner.process(trace.t, trace.position, trace.force)
        for i in range(0, len(cond), 8):
            out.append((cond.position[i], cond.force[i], cond.velocity[i], cond.hf[i]))
    rng = np.random.default_rng(0)
    easy = []
    for x, f, v, hf in out[::3]:
        easy.append((x, np.zeros_like(f), np.zeros_like(v), hf))
        easy.append((x, f * rng.uniform(0.0, 2.0), np.full_like(v, np.nan), hf))
    return out + easy


@pytest.mark.parametrize("name", WORLDS)
def test_no_update_scores_above_the_estimators_bound(name):
    world = _world(name)
    cs = fg.compute_cspace(world)
    graph = fg.compile_graph(world, rollouts=0, backprojection_cells=0, cspace=cs)
    obs = Observer(graph)
    samples = _samples(obs, world, graph, cs)
    means = {m["id"]: m.get("mean") for m in graph.document["models"] if m["kind"] == "hf"}
    checked = 0
    closest = -math.inf
    nodes = list(obs.nodes.values())
    for node in nodes[::max(1, len(nodes) // 80)]:       # about 80, of every kind
        est = NodeEstimator(node, obs.models, obs.noise, obs.dims)
        level = means.get(node["models"]["hf"])
        for i, (x, f, v, hf) in enumerate(samples):
            if level is not None and i % 2:
                hf = np.full_like(hf, level)          # at the model's own mean
            ll, _, _ = est.update(x, f, v, hf)
            if i:                   # the first sample also scores the entry region
                assert ll <= est.ll_bound, (node["id"], i, ll, est.ll_bound)
                closest = max(closest, ll - est.ll_bound)
                checked += 1
    assert checked > 1000
    # a bound far above every update would cut nothing: it comes within 25 of one
    assert closest > -25.0, closest


def _observe(graph, trace, action, cut):
    """The observer's rows, decoded path and resets, and whether each replay ran
    to its end."""
    obs = Observer(graph, action=action)
    replay, finished = obs._replay, []

    def watching(path, samples, floor=None):
        done = replay(path, samples, floor if cut else None)
        finished.append(done)
        return done
    obs._replay = watching
    rows = obs.observe(trace.t, trace.position, trace.force)
    return [tuple(r) for r in rows], obs.decoded(), obs.resets, finished


@pytest.mark.parametrize("name, seed, dropped", [("square-peg", 1, 0.5), ("peg-in-hole", 3, 0.0)])
def test_the_cut_beam_is_the_full_replays_beam(name, seed, dropped):
    """On graphs of few rollouts - where the trace takes an edge the graph lacks
    and the observer branches on most samples (square peg), or resets (peg in
    hole) - the probabilities, fit, decoded path and resets are the same bits
    with and without the cut, and the cut is not idle: it ends more than
    ``dropped`` of the replays early."""
    world = fg.load_world(name)
    cs = fg.compute_cspace(world)
    graph = fg.compile_graph(world, rollouts=10, seed=0, backprojection_cells=0, cspace=cs)
    action = graph.actions[0]
    trace = fg.simulate(world, [action], seed=seed, graph=graph, cspace=cs)
    full = _observe(graph, trace, action, cut=False)
    cut = _observe(graph, trace, action, cut=True)
    assert cut[:3] == full[:3]
    assert all(full[3]) and len(cut[3]) > 50
    assert cut[3].count(False) > dropped * len(cut[3])


def test_the_reset_screen_is_built_before_the_reset():
    """While every path mismatches, the reset screen's nominal models are
    built a share a sample, so the reset's own sample builds none; a reset
    then re-seeds as the screen says."""
    import numpy as np
    graph = fg.compile_graph("point-hole", rollouts=0, backprojection_cells=0)
    obs = Observer(graph, action="down")
    wanted = {nd["models"]["constraint"] for nd in obs.nodes.values() if nd["kind"] != "impact"}
    seen = []
    reset = obs._global_reset

    def watching(k):
        seen.append((len(obs._screen_pending), set(obs._contacts)))
        reset(k)
    obs._global_reset = watching
    n = 1200
    t = np.arange(n) / 1000.0
    push = np.tile([3.0, 0.0], (n, 1))          # a hard push in free space: nothing fits
    obs.update(t, np.tile([0.0, 0.03], (n, 1)), push)
    assert obs.resets >= 1 and seen
    pending, built = seen[0]
    assert pending == 0 and built == wanted
