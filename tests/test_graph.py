"""Feature graphs: models, nodes, path edges, the graph file, inspect and export,
checked against hand counts on small worlds and against the schema."""

from __future__ import annotations

import json
import math
from collections import Counter

import networkx as nx
import numpy as np
import pytest

from geometry_checks import world_doc
from world_params import bundled_world_params

from featuregraph.compiler.cli import main
from featuregraph.compiler.graph import build_graph_document
from featuregraph.compiler.models import ConstraintBuilder, HFBuilder
from featuregraph.geometry.cspace import compute_cspace
from featuregraph.geometry.errors import FormatError
from featuregraph.geometry.formats import dumps_document, validate_document
from featuregraph.geometry.world import load_world, world_from_dict
from featuregraph.runtime.exports import export_graph
from featuregraph.runtime.graphio import graph_from_document, graph_statistics, load_graph
from featuregraph.worlds import bundled_world_paths


def point_in_box():
    doc = world_doc({"shape": "point"},
                    [{"name": "box", "vertices": [[-2, -2], [2, -2], [2, 2], [-2, 2]],
                      "holes": [[[-1, -1], [1, -1], [1, 1], [-1, 1]]]}], [0.0, 0.0])
    doc["obstacle_sigma"] = [0.01, 0.02, 0.001]
    return world_from_dict(doc)


def test_point_in_a_box_hand_counts():
    """A point inside a square channel cut in a block (and the block's outside).

    Manifolds: 2 free, 4 inner walls, 4 inner corners (two lines), 4 outer walls,
    4 outer corner points.  Nodes: walls and free space twice (fixed, moving),
    corners once: 4 + 16 + 8 = 28, plus one impact per move into more constraint:
    8 (free -> wall) + 4 (free -> outer corner) + 8 (wall -> inner corner) +
    8 (wall -> outer corner) = 28.  Edges: 20 twin edges; per free-wall pair 5 + 2,
    per pair into a corner 3, and 2 or 3 moves out of each corner:
    20 + 8*7 + 4*3 + 8*3 + 8*3 + 4*2 + 4*3 = 156."""
    world = point_in_box()
    cs = compute_cspace(world)
    doc = build_graph_document(world, cs)
    validate_document(json.loads(dumps_document(doc)), "graph")
    kinds = Counter(n["kind"] for n in doc["nodes"])
    assert kinds == {"free": 4, "contact": 24, "impact": 28}
    assert len(doc["edges"]) == 156
    assert Counter(m["kind"] for m in doc["models"]) == {"constraint": 17, "velocity": 2,
                                                         "hf": 4}
    # nodes that share all three models: the two free components (fixed / moving),
    # the impacts into each inner corner from its two walls, and into each outer
    # corner from free space and its two walls
    groups = sorted(len(g) for g in doc["ambiguity_groups"])
    assert groups == [2] * 6 + [3] * 4
    outs = sorted(e["target"] for e in doc["edges"] if e["source"] == "E0.1.0|m")
    assert outs == sorted(["free#1|f", "free#1|m", "E0.1.0|f", "E0.1.0+E0.1.1|f",
                           "E0.1.0+E0.1.3|f", "E0.1.0>E0.1.0+E0.1.1|i",
                           "E0.1.0>E0.1.0+E0.1.3|i"])
    for e in doc["edges"]:
        assert e["kind"] == "path" and e["action"] is None
    total = Counter(e["source"] for e in doc["edges"])
    for e in doc["edges"]:
        assert e["probability"] == pytest.approx(1.0 / total[e["source"]])
    # the start is in the channel: pi(0) on its fixed node
    assert doc["initial"] == {"free#1": 1.0}
    by_id = {n["id"]: n for n in doc["nodes"]}
    assert by_id["free#1|f"]["initial_probability"] == 1.0
    # branching under any action is zero until action edges exist
    g = graph_from_document(json.loads(dumps_document(doc)))
    st = graph_statistics(g)
    assert st["branching"]["max"] == 0
    # the channel (2), its walls (8) and corners (4), impacts free->wall (4), wall->corner (8)
    assert st["reachable_from_start"] == 2 + 8 + 4 + 4 + 8


def test_point_hole_hand_counts_and_cli(tmp_path, capsys):
    """point-hole (Fig 5.3): 8 walls, 6 convex corner points, 2 hole-bottom corners,
    one free component: nodes 2 + 16 + 6 + 2 = 26 stationary, 8 + 6 + 16 = 30 impacts."""
    out = tmp_path / "g.json"
    assert main(["compile", "point-hole", "-o", str(out), "--quiet", "--rollouts", "0"]) == 0
    graph = load_graph(out)
    kinds = Counter(n.kind for n in graph.nodes.values())
    assert kinds == {"free": 2, "contact": 24, "impact": 30}
    assert main(["inspect", str(out), "--json"]) == 0
    st = json.loads(capsys.readouterr().out)
    for key in ("nodes", "edges", "models", "branching"):
        assert key in st
    assert st["nodes"] == 56 and set(st["branching"]["per_action"]) == set(graph.actions)
    assert st["branching"]["per_action"]["down"] == {"mean": 0.0, "max": 0,
                                                     "histogram": {"0": 56}}
    assert main(["inspect", str(out)]) == 0
    assert "56 nodes" in capsys.readouterr().out


@pytest.mark.parametrize("name", bundled_world_params())
def test_compile_every_bundled_world(tmp_path, name):
    out = tmp_path / f"{name}.json"
    assert main(["compile", name, "-o", str(out), "--quiet", "--rollouts", "8", "--chain", "3",
                 "--backprojection-cells", "24"]) == 0
    text = out.read_text()
    graph = load_graph(out)
    validate_document(json.loads(text), "graph")
    assert graph.dumps() == text                              # byte-identical round trip
    g = graph.to_networkx()
    assert isinstance(g, nx.MultiDiGraph) and g.number_of_edges() == len(graph.edges)
    assert sum(graph.initial_distribution().values()) == pytest.approx(1.0)
    ids = [n for n in graph.nodes]
    assert len(ids) == len(set(ids))


def test_compile_is_deterministic_whatever_the_workers(tmp_path):
    a, b = tmp_path / "a.json", tmp_path / "b.json"
    for out, w in ((a, "1"), (b, "2")):
        assert main(["compile", "gearshift-maze", "-o", str(out), "--quiet", "--workers", w,
                     "--rollouts", "12", "--seed", "5", "--chain", "4",
                     "--backprojection-cells", "24"]) == 0
    assert a.read_bytes() == b.read_bytes()
    assert any(e["kind"] == "action" for e in json.loads(a.read_text())["edges"])


def test_gearshift_initial_distribution_and_reachability(tmp_path):
    out = tmp_path / "g.json"
    assert main(["compile", "gearshift-maze", "-o", str(out), "--quiet", "--rollouts", "10",
                 "--chain", "2", "--backprojection-cells", "32"]) == 0
    graph = load_graph(out)
    pi = graph.initial_distribution()
    assert list(pi) == ["free#1|f"] and pi["free#1|f"] == 1.0
    st = graph_statistics(graph)
    # nothing outside the block is reachable from inside the channel
    outside = {n.id for n in graph.nodes.values() if n.manifold and
               (n.manifold.startswith("E0.0.") or n.manifold.startswith("V0.0.") or
                n.manifold == "free#0")}
    g = graph.to_networkx()
    import networkx as nx
    start = set(pi) | {n for per in graph.document["start_per_action"].values() for n in per}
    reach = set(start).union(*(nx.descendants(g, s) for s in start))
    assert st["reachable_from_start"] == len(reach)
    assert not reach & outside
    # every node of the channel is reachable, except back-projection partitions that no
    # rollout started in or entered
    inside = {n.id for n in graph.nodes.values() if n.id not in outside}
    missed = inside - reach
    assert missed and all(graph.document["nodes"][i].get("action") for i, n in
                          enumerate(graph.document["nodes"]) if n["id"] in missed)


def test_constraint_models_and_prior_covariance():
    """A line's (phi, d) covariance is the obstacle pose covariance pushed through
    d(n.x = d): checked against finite perturbations of the obstacle."""
    world = point_in_box()
    cs = compute_cspace(world)
    m = cs.by_id()["E0.1.0"]
    model = ConstraintBuilder(world).build(m)
    comp = model["components"][0]
    assert comp["type"] == "line" and model["frame"]["P_N"] == [[0.0], [1.0]]
    assert model["frame"]["tangent"] == [[1.0], [0.0]]
    cov = np.array(comp["prior_cov"])
    # finite-difference Jacobian of (phi, d) w.r.t. (dx, dy, dtheta) about the centroid
    ring = np.asarray(world.obstacles[0].rings[1])
    c = np.asarray(world.obstacles[0].polygon.centroid.coords[0])
    n0 = np.asarray(m.contacts[0].normal)
    p0 = ring[0]

    def params(dx, dy, dth):
        R = np.array([[math.cos(dth), -math.sin(dth)], [math.sin(dth), math.cos(dth)]])
        n = R @ n0
        p = c + R @ (p0 - c) + [dx, dy]
        return np.array([math.atan2(n[1], n[0]), n @ p])

    h = 1e-6
    J = np.array([(params(*(h * e)) - params(*(-h * e))) / (2 * h) for e in np.eye(3)]).T
    S = np.diag(np.array(world.obstacle_sigma) ** 2)
    assert np.allclose(cov, J @ S @ J.T, atol=1e-12)
    corner = ConstraintBuilder(world).build(cs.by_id()["E0.1.0+E0.1.1"])
    assert corner["constraints"] == 2 and np.allclose(
        np.abs(corner["frame"]["P_N"]), np.eye(2))
    assert ConstraintBuilder(world).build(cs.by_id()["free#1"])["type"] == "null"


def test_curved_pieces_option_and_hf_defaults():
    world = load_world(bundled_world_paths()["gearshift-maze"])
    cs = compute_cspace(world)
    arc = next(m for m in cs.manifolds if m.geometry["type"] == "arc")
    model = ConstraintBuilder(world, curved_pieces=2).build(arc)
    comp = model["components"][0]
    assert comp["type"] == "circle" and len(comp["linear_pieces"]) == 2
    for piece in comp["linear_pieces"]:
        a = 0.5 * sum(piece["angles"])
        x = np.asarray(comp["center"]) + comp["radius"] * np.array([math.cos(a), math.sin(a)])
        assert np.dot(piece["normal"], x) == pytest.approx(piece["offset"], abs=1e-12)
    hf = HFBuilder(world).defaults()
    # log|y_d| of differenced white noise: mean log(sqrt2 s) - (gamma + log 2)/2
    s = world.sensor["force_sigma"]
    rng = np.random.default_rng(0)
    f = rng.normal(scale=s, size=400000)
    y = np.log(np.abs(np.diff(f)))
    assert hf["stationary"]["mean"] == pytest.approx(y.mean(), abs=0.01)
    assert hf["stationary"]["noise_var"] == pytest.approx(y[: len(y) // 8 * 8]
                                                          .reshape(-1, 8).mean(1).var(),
                                                          rel=0.1)
    assert hf["moving-contact"]["mean"] > hf["moving-free"]["mean"] > hf["stationary"]["mean"]


def test_exports(tmp_path):
    out = tmp_path / "g.json"
    assert main(["compile", "point-hole", "-o", str(out), "--quiet", "--rollouts", "10",
                 "--chain", "2", "--backprojection-cells", "16"]) == 0
    graph = load_graph(out)
    gml = export_graph(graph, "graphml")
    (tmp_path / "g.graphml").write_text(gml)
    back = nx.read_graphml(tmp_path / "g.graphml")
    assert back.number_of_nodes() == len(graph.nodes)
    assert back.number_of_edges() == len(graph.edges)
    nl = json.loads(export_graph(graph, "node-link"))
    assert len(nl["nodes"]) == len(graph.nodes) and len(nl["edges"]) == len(graph.edges)
    dot = export_graph(graph, "dot")
    assert dot.startswith('digraph "point-hole" {') and dot.count(" -> ") == len(graph.edges)
    for fmt in ("graphml", "dot", "node-link"):
        target = tmp_path / f"x.{fmt}"
        assert main(["export", str(out), "--format", fmt, "-o", str(target)]) == 0
        assert target.stat().st_size > 0


def test_bad_graph_files(tmp_path, capsys):
    out = tmp_path / "g.json"
    assert main(["compile", "point-hole", "-o", str(out), "--quiet", "--rollouts", "0"]) == 0
    doc = json.loads(out.read_text())
    v2 = dict(doc, version=2)
    (tmp_path / "v2.json").write_text(json.dumps(v2))
    with pytest.raises(FormatError, match="version 2 is not supported"):
        load_graph(tmp_path / "v2.json")
    bad = json.loads(out.read_text())
    bad["edges"][0]["target"] = "nowhere"
    bad["nodes"][0]["models"]["hf"] = "H99"
    (tmp_path / "bad.json").write_text(json.dumps(bad))
    assert main(["inspect", str(tmp_path / "bad.json")]) == 2
    err = capsys.readouterr().err
    assert "edges[0].target: unknown node id 'nowhere'" in err
    assert "nodes[0].models.hf: unknown model id 'H99'" in err
    assert main(["inspect", str(tmp_path / "missing.json")]) == 2
    assert main(["compile", "point-hole", "--action", "fly", "-o",
                 str(tmp_path / "n.json")]) == 2
    assert not (tmp_path / "n.json").exists()
    assert "no action named 'fly'" in capsys.readouterr().err


def test_plot_graph(tmp_path):
    out = tmp_path / "g.json"
    assert main(["compile", "point-hole", "-o", str(out), "--quiet", "--rollouts", "10",
                 "--chain", "2", "--backprojection-cells", "16"]) == 0
    png = tmp_path / "g.png"
    assert main(["plot", "graph", str(out), "-o", str(png)]) == 0
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    bp = tmp_path / "bp.png"
    assert main(["plot", "backprojection", str(out), "--action", "down-right", "-o",
                 str(bp)]) == 0
    assert bp.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert main(["plot", "backprojection", str(out), "-o", str(tmp_path / "x.png")]) == 2
    assert not (tmp_path / "x.png").exists()
    assert main(["plot", "graph", str(out), "--action", "nope", "-o", str(png)]) == 2


def test_coarse_graph_and_loss_impacts():
    """Coarse: one node per distinct (constraint, velocity, hf) triple: the 56 nodes of
    the point in a box minus the 24 in its ten ambiguity groups plus one per group = 42.
    Loss impacts: one per move out of a constraint (8 walls -> free, 8 inner corner ->
    wall, 4 outer corner -> free, 8 outer corner -> wall) = 28."""
    world = point_in_box()
    cs = compute_cspace(world)
    coarse = build_graph_document(world, cs, coarse=True)
    validate_document(json.loads(dumps_document(coarse)), "graph")
    assert len(coarse["nodes"]) == 42 and coarse["ambiguity_groups"] == []
    assert sum(len(n["members"]) for n in coarse["nodes"]) == 56
    assert sum(n["initial_probability"] for n in coarse["nodes"]) == pytest.approx(1.0)
    ids = {n["id"] for n in coarse["nodes"]}
    assert all(e["source"] in ids and e["target"] in ids for e in coarse["edges"])
    loss = build_graph_document(world, cs, loss_impacts=True)
    assert sum(1 for n in loss["nodes"] if n.get("loss")) == 28


def test_branching_factor_as_the_contract_defines_it():
    """Distinct action-edge targets other than the node itself, per action; path
    edges do not count; several edges to one target count once."""
    world = point_in_box()
    cs = compute_cspace(world)
    doc = json.loads(dumps_document(build_graph_document(world, cs)))
    a = doc["actions"][0]["name"]
    extra = [("free#1|m", "E0.1.0|m"), ("free#1|m", "E0.1.1|m"), ("free#1|m", "E0.1.1|m"),
             ("free#1|m", "free#1|m"), ("E0.1.0|m", "E0.1.0+E0.1.1|f")]
    for s_, t in extra:
        doc["edges"].append({"source": s_, "target": t, "kind": "action", "action": a,
                             "count": 3, "probability": 0.5})
    st = graph_statistics(graph_from_document(doc))
    n = st["nodes"]
    assert st["branching"]["max"] == 2
    assert st["branching"]["mean"] == pytest.approx(3 / n)
    assert st["branching"]["per_action"][a] == {"mean": pytest.approx(3 / n), "max": 2,
                                                "histogram": {"0": n - 2, "1": 1, "2": 1}}
    assert st["most_branching"][0] == {"node": "free#1|m", "targets": 2}


def test_a_graph_without_observer_limits_is_refused_by_the_observer(tmp_path, capsys):
    """Graphs compiled before the compiler wrote observer_limits still load and
    inspect, but observing one says to recompile it (exit 2, no output file)."""
    import featuregraph as fg
    from featuregraph.geometry.formats import dumps_document
    graph = fg.compile_graph("point-hole", rollouts=0, backprojection_cells=0)
    doc = graph.to_dict()
    doc.pop("observer_limits")
    old = tmp_path / "old.graph.json"
    old.write_text(dumps_document(doc))
    trace = fg.simulate("point-hole", ["down"], seed=0, duration=0.1)
    trace.save(tmp_path / "t.csv")
    assert main(["inspect", str(old), "--json"]) == 0
    capsys.readouterr()
    out = tmp_path / "o.csv"
    assert main(["observe", str(old), str(tmp_path / "t.csv"), "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert "observer_limits" in err and "recompile" in err
    assert not out.exists()
