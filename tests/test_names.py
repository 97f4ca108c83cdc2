"""Node labels a person reads (issue 28 §3): every node of every bundled
world's graph has one, unique within the graph and short; the words follow the
world's geometry (a face's facing from the obstacle's own vertices, the round
peg's bore and chamfer, a cube flat in a corner); inspect and observe show them."""

from __future__ import annotations

import numpy as np
import pytest

import featuregraph as fg
from featuregraph.compiler.cli import main

from world_params import bundled_world_params

__all__: list = []


@pytest.fixture(scope="module")
def point_hole():
    return fg.compile_graph("point-hole", rollouts=0, seed=1)


@pytest.mark.parametrize("name", bundled_world_params())
def test_every_node_has_a_unique_short_label(name):
    graph = fg.compile_graph(name, rollouts=0, seed=1, backprojection_cells=0)
    labels = [n["label"] for n in graph.document["nodes"]]
    assert len(set(labels)) == len(labels) == len(graph.nodes)
    assert max(map(len, labels)) <= 180
    assert all(graph.label(nid) == n.label for nid, n in graph.nodes.items())
    names = {ob["name"] for ob in graph.document["world"]["obstacles"]}
    for n in graph.document["nodes"]:
        if n["kind"] == "contact":          # a contact names the obstacles it touches
            touched = {graph.document["world"]["obstacles"][c["obstacle"]]["name"]
                       for c in n["contacts"]}
            assert all(t in n["label"] for t in touched) and touched <= names


def test_point_hole_words_follow_its_vertices(point_hole):
    """The block's outline: its top at y = 0 either side of the hole, the hole's
    walls at x = -5 and +5 mm and its floor at y = -10 mm."""
    V = np.asarray(point_hole.document["world"]["obstacles"][0]["vertices"], float)
    by_edge = {}
    for k in range(len(V)):
        a, b = V[k], V[(k + 1) % len(V)]
        by_edge[f"E0.0.{k}|f"] = (a, b)
    for nid, (a, b) in by_edge.items():
        label = point_hole.label(nid)
        horizontal = abs(a[1] - b[1]) < 1e-12
        # the solid is left of the counter-clockwise outline: each edge faces right
        if horizontal:             # facing up: the top, or short of it the hole's floor
            word = ("top" if a[1] == V[:, 1].max() else "floor") if b[0] < a[0] \
                else "underside"
        else:
            word = "right-facing side" if b[1] > a[1] else "left-facing side"
        assert label.startswith(f"block-with-hole {word}, fixed"), (nid, label)


@pytest.mark.slow
def test_the_round_pegs_states_are_named_as_a_person_would():
    graph = fg.compile_graph("round-peg", rollouts=0, seed=1, backprojection_cells=0)
    labels = [n.label for n in graph.nodes.values() if n.kind == "contact"]
    assert any("bore wall" in x for x in labels)
    assert any("chamfer" in x for x in labels)
    assert any(x.startswith("block top") for x in labels)
    # the bore's floor faces up as the top does, but lies 20 mm below it
    assert any(x.startswith("block bore wall + block floor") for x in labels)
    assert not any("bore wall + block top" in x for x in labels)


def test_a_cube_flat_in_a_corner():
    graph = fg.compile_graph("box-corner", rollouts=0, seed=1, backprojection_cells=0)
    three = [n.label for n in graph.nodes.values()
             if n.kind == "contact" and n.velocity == "fixed" and
             {c["obstacle"] for c in n.contacts} == {0, 1, 2} and
             all(c["type"] != "edge-edge" for c in n.contacts)]
    assert any(x.count("body flat on") == 3 and "table top" in x for x in three), three[:3]


def test_inspect_and_observe_show_labels(point_hole, tmp_path, capsys):
    g = tmp_path / "g.json"
    point_hole.save(g)
    assert main(["inspect", str(g)]) == 0
    out = capsys.readouterr().out
    assert "starts in: free, at rest (free#0|f), p 1.00" in out
    fg.simulate(fg.load_world("point-hole"), ["down"], seed=3).save(tmp_path / "t.csv")
    assert main(["observe", str(g), str(tmp_path / "t.csv"), "-o", str(tmp_path / "o.csv")]) == 0
    err = capsys.readouterr().err
    assert "(block-with-hole top, fixed, near (" in err
