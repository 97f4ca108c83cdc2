"""The runtime observer (thesis §6.4) on hand-made traces through the compiled
guarded-corner graph (free -> table -> wall -> corner, Fig 9.5), its CLI, and its
handling of bad traces."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest

from synthetic_traces import guarded_corner_trace, write_trace

from featuregraph.compiler.cli import main
from featuregraph.geometry.formats import dumps_document
from featuregraph.runtime.graphio import graph_from_document, load_graph
from featuregraph.runtime.observer import Observer
from featuregraph.runtime.traces import Trace, observe_trace


@pytest.fixture(scope="module")
def graph(corner_graph, tmp_path_factory):
    _, _, doc = corner_graph
    path = tmp_path_factory.mktemp("g") / "corner.json"
    path.write_text(dumps_document(doc))
    return load_graph(path), path


def _score(results, tr, settle=0.06):
    """Fraction of conditioned samples whose MAP is the true node (away from the
    first ``settle`` seconds after each true change), and the detection times."""
    times = np.array([r.t for r in results])
    idx = np.round(times * 1000).astype(int)
    maps = [next(iter(r.probabilities), "") for r in results]
    truth = [tr["label"][i] for i in idx]
    change_t = np.array(tr["changes"]) / 1000.0
    away = np.array([np.all((t < change_t) | (t > change_t + settle)) for t in times])
    ok = np.array([m == l for m, l in zip(maps, truth)])
    return float(ok[away].mean()), float(ok.mean()), maps, truth, times


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_tracks_the_three_guarded_moves(graph, seed):
    g, _ = graph
    tr = guarded_corner_trace(seed)
    res = observe_trace(g, Trace(tr["t"], tr["position"], tr["force"], tr["action"],
                                 tr["label"]))
    settled, overall, maps, truth, times = _score(res, tr)
    assert settled > 0.97 and overall > 0.9
    # every true change is picked up within 60 ms, in order
    for k in tr["changes"]:
        want = tr["label"][k + 25] if "|i" in tr["label"][k] else tr["label"][k]
        t0 = k / 1000.0
        hit = [t for t, m in zip(times, maps) if t0 <= t <= t0 + 0.08 and m == want]
        assert hit, (t0, want)
    assert maps[-1] == "F0.10+F1.6+F2.0|f"
    probs = res[-1][1]
    assert abs(sum(probs.values()) - 1.0) < 1e-9


def test_contact_estimates_carry_the_objects_pose(graph):
    """§9.1.3: a wall 1 mm (two prior sigmas) off its nominal place is found from the
    constraint estimate of the path that tracks it."""
    g, _ = graph
    tr = guarded_corner_trace(4)
    P = tr["position"].copy()
    at_wall = np.array([lab.startswith("F0.10+F1.6") for lab in tr["label"]])
    P[at_wall, 1] += 0.001                      # the wall stands 1 mm further out
    # the approach along the table ends 1 mm earlier
    obs = Observer(g, action="down")
    cur = None
    for i in range(len(tr["t"])):
        if tr["action"][i] != cur:
            cur = tr["action"][i]
            obs.set_action(cur)
        obs.update(tr["t"][i], P[i], tr["force"][i])
    assert obs.best() == "F0.10+F1.6+F2.0|f"
    est = {tuple(np.round(e["normal"], 6)): e["offset"] for e in obs.estimates()}
    assert est[(0.0, 1.0, 0.0)] == pytest.approx(-0.075 + 0.001, abs=2e-5)
    assert est[(0.0, 0.0, 1.0)] == pytest.approx(0.005, abs=2e-5)


def test_observe_cli_writes_node_probabilities(graph, tmp_path):
    _, gpath = graph
    tr = guarded_corner_trace(5)
    trace = tmp_path / "t.csv"
    write_trace(trace, tr)
    out = tmp_path / "p.csv"
    assert main(["observe", str(gpath), str(trace), "-o", str(out), "--quiet"]) == 0
    rows = list(csv.reader(out.open()))
    header = rows[0]
    assert header[:4] == ["t", "map", "fit", "unexplained"] and "F0.10+F1.6+F2.0|f" in header
    body = rows[1:]
    assert len(body) == len(tr["t"]) // 4
    assert body[-1][1] == "F0.10+F1.6+F2.0|f"
    for r in body[::50]:
        assert abs(sum(float(x) for x in r[4:]) - 1.0) < 1e-4
    # the graph's own world: its samples fit (the fit near 1, none unexplained)
    fits = np.array([float(r[2]) for r in body])
    assert np.median(fits) < 2.0 and all(r[3] == "0" for r in body)

def test_observe_cli_action_argument(graph, corner_graph, tmp_path):
    """Without an action column --action gives the one in force: a simulated trace of
    the single "combined" command (table, wall, corner) ends in the corner, through
    the combined command's own edges."""
    from featuregraph.projection.sensing import simulate_trace
    world, cs, doc = corner_graph
    _, gpath = graph
    sim = simulate_trace(world, cs, [("combined", 0.0)], seed=2, graph_doc=doc, rest_time=0.5)
    assert sim["label"][-1] == "F0.10+F1.6+F2.0|f"
    trace = tmp_path / "t.csv"
    write_trace(trace, {"t": sim["t"], "position": sim["position"], "force": sim["force"],
                        "action": sim["action"], "label": sim["label"]}, with_action=False)
    out = tmp_path / "p.csv"
    assert main(["observe", str(gpath), str(trace), "-o", str(out), "--quiet",
                 "--action", "combined"]) == 0
    rows = list(csv.reader(out.open()))
    nodes = set(load_graph(gpath).nodes)
    assert {r[1] for r in rows[1:]} <= nodes
    assert rows[-1][1] == "F0.10+F1.6+F2.0|f"


def _bad(tmp_path, gpath, text, capsys):
    trace = tmp_path / "bad.csv"
    trace.write_text(text)
    out = tmp_path / "o.csv"
    code = main(["observe", str(gpath), str(trace), "-o", str(out), "--quiet"])
    err = capsys.readouterr().err
    assert code == 2 and not out.exists() and "Traceback" not in err
    return err


def test_bad_traces_exit_2_naming_line_and_column(graph, tmp_path, capsys):
    _, gpath = graph
    head = "t,x,y,z,fx,fy,fz,action\n"
    ok = "0.0,0,0,0.03,0,0,0,down\n"
    err = _bad(tmp_path, gpath, head + ok + "0.001,0,zero,0.03,0,0,0,down\n", capsys)
    assert "line 3, column y" in err and "not a number" in err
    err = _bad(tmp_path, gpath, head + ok + "0.001,0,0,nan,0,0,0,down\n", capsys)
    assert "line 3, column z" in err and "not finite" in err
    err = _bad(tmp_path, gpath, head + ok + "0.0,0,0,0.03,0,0,0,down\n", capsys)
    assert "line 3, column t" in err and "does not increase" in err
    err = _bad(tmp_path, gpath, head + ok + "0.001,0,0,0.03,0,0,0,fly\n", capsys)
    assert "line 3, column action" in err and "unknown action 'fly'" in err
    # a planar trace for this 3-D graph: the columns it lacks are named
    err = _bad(tmp_path, gpath, "t,x,y,fx,fy\n0,0,0,0,0\n", capsys)
    assert "missing column 'z'" in err and "missing column 'fz'" in err
    err = _bad(tmp_path, gpath, head + "0.0,0,0,0.03,0,0\n", capsys)
    assert "line 2" in err
    # an unknown --action, and a graph of an unknown version
    trace = tmp_path / "ok.csv"
    trace.write_text(head + ok)
    assert main(["observe", str(gpath), str(trace), "--action", "fly", "--quiet"]) == 2
    doc = json.loads(gpath.read_text())
    doc["version"] = 99
    g2 = tmp_path / "v99.json"
    g2.write_text(json.dumps(doc))
    assert main(["observe", str(g2), str(trace), "--quiet"]) == 2
    assert "version 99" in capsys.readouterr().err


def test_action_switch_changes_the_edges(graph):
    """Under 'down' alone the table is a dead end (the rollouts rested there), so
    the observer cannot follow the later moves the way it does with the switches."""
    g, _ = graph
    obs = Observer(g, action="down")
    assert obs.successors("F0.10|f") == {}
    assert "F0.10|m" in obs.successors("F0.10|f", action="to-wall")
    with pytest.raises(ValueError):
        obs.set_action("fly")


def test_polygon_constraints_match_the_geometry():
    """The runtime's type A / type B residuals (eq. 8.33, 8.35) equal the compiler's
    constraint functions at random poses, up to the sign and scale convention."""
    from featuregraph.geometry.constraints import constraint_for
    from featuregraph.geometry.cspace import compute_cspace
    from featuregraph.geometry.world import load_world
    from featuregraph.compiler.graph import build_graph_document
    from featuregraph.runtime.components import make_component
    from featuregraph.worlds import bundled_world_paths
    world = load_world(bundled_world_paths()["triangle-block"])
    cs = compute_cspace(world)
    doc = build_graph_document(world, cs)
    models = {m["id"]: m for m in doc["models"]}
    by_id = cs.by_id()
    rng = np.random.default_rng(0)
    checked = 0
    for n in doc["nodes"]:
        if n["kind"] != "contact" or len(by_id[n["manifold"]].contacts) != 1:
            continue
        comp = models[n["models"]["constraint"]]["components"][0]
        ref = constraint_for(world, by_id[n["manifold"]].contacts[0])
        c = make_component(comp, 1e-10)
        for _ in range(5):
            x = np.array([rng.uniform(-0.05, 0.05), rng.uniform(-0.05, 0.05),
                          rng.uniform(-3, 3)])
            val, _, grad = c.residual(x)
            assert val == pytest.approx(ref.value(x), abs=1e-12)
            g = np.asarray(ref.cotangent(x), float).ravel()
            np.testing.assert_allclose(grad / np.linalg.norm(grad), g / np.linalg.norm(g),
                                       atol=1e-9)
        checked += 1
    assert checked >= 20


def test_run_helper_equals_the_streaming_updates(graph):
    g, _ = graph
    tr = guarded_corner_trace(6)
    n = 3000
    a = Observer(g, action="down").run(tr["t"][:n], tr["position"][:n], tr["force"][:n],
                                       actions=tr["action"][:n])
    b = Observer(g, action="down")
    got = []
    for i in range(0, n, 7):                      # any chunking gives the same answer
        got.append(b.update(tr["t"][i:i + 7], tr["position"][i:i + 7], tr["force"][i:i + 7]))
    assert a[-1][1] == got[-1]
    assert len(a) == n // 4


def test_global_reset_recovers_from_a_wrong_start(graph):
    """§9.3: started in the corner (a dead end under to-corner) while the fingertip
    actually slides along the table, every path mismatches; the observer resets and
    finds the table."""
    g, _ = graph
    tr = guarded_corner_trace(7)
    sel = [i for i, lab in enumerate(tr["label"]) if lab == "F0.10|m"]
    i0, i1 = sel[0] + 100, sel[-1]
    obs = Observer(g, action="to-corner")
    obs.paths = [obs._new_path("F0.10+F1.6+F2.0|f", 0, 0.0)]
    res = obs.run(tr["t"][i0:i1], tr["position"][i0:i1], tr["force"][i0:i1])
    assert obs.resets >= 1
    tail = [next(iter(p)) for _, p in res[-100:]]
    assert tail.count("F0.10|m") > 90


@pytest.mark.parametrize("name", ["peg-in-hole", "point-hole"])
def test_observers_of_one_graph_share_only_what_never_changes(name):
    """What an observer builds from the graph alone (the nodes' estimators in
    the prior state, entry regions, contact models) is kept on the graph for
    its next observer: a trace observed after another on the same graph object
    gives what it gives on a fresh copy, bit for bit, the shared models are
    never updated, and a pickled graph leaves them behind."""
    import dataclasses
    import pickle

    import featuregraph as fg
    world = fg.load_world(name)
    graph = fg.compile_graph(world, rollouts=5, seed=1, calibration_trials=0)
    first = fg.simulate(world, [graph.actions[0]], seed=1, graph=graph, duration=0.8)
    second = fg.simulate(world, [graph.actions[-1]], seed=2, graph=graph, duration=0.8)
    observe_trace(graph, first)                     # builds the shared prototypes
    shared = graph.shared(next(iter(graph._shared)))
    protos = dict(shared["prototypes"])
    assert protos and all(p.constraint is None or all(c.kf.n == 0 for c in p.constraint.components)
                          for p in protos.values())
    warm = observe_trace(graph, second)
    cold = observe_trace(dataclasses.replace(graph), second)
    assert [(r.t, r.probabilities, r.fit) for r in warm] == \
        [(r.t, r.probabilities, r.fit) for r in cold]
    assert all(shared["prototypes"][n] is p for n, p in protos.items())
    assert all(p.constraint is None or all(c.kf.n == 0 for c in p.constraint.components)
               for p in shared["prototypes"].values())    # still the prior state
    again = pickle.loads(pickle.dumps(graph))
    assert again._shared == {} and again.document == graph.document
