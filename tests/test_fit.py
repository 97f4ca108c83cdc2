"""The observer says when no node of its graph explains the input (issue 28 §1):
the fit statistic and the ``unexplained`` flag, on clean traces of the graph's
own world (every sample explained) and on each fault a user meets - wrong
units, a wrong sensor mount, an unremoved bias, another world's trace, a
contact the world does not have - from the API, a CSV and a bag."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest

import featuregraph as fg
from featuregraph.compiler.cli import main
from featuregraph.worlds import bundled_world_paths

__all__: list = []

TURN = np.array([[0.0, -1.0], [1.0, 0.0]])          # a sensor mounted a quarter turn off


@pytest.fixture(scope="module")
def graph():
    return fg.compile_graph("point-hole", rollouts=0, seed=1)


def _unexplained(graph, action, t, position, force):
    rows = fg.Observer(graph, action=action).observe(t, position, force)
    return float(np.mean([r.unexplained for r in rows])), rows


def _trace(action, seed=5, world="point-hole"):
    tr = fg.simulate(fg.load_world(world), [action], seed=seed)
    return tr.t, np.asarray(tr.position), np.asarray(tr.force)


@pytest.mark.parametrize("action", ["down", "down-right", "right", "up"])
@pytest.mark.parametrize("seed", [5, 6])
def test_the_graphs_own_world_is_explained(graph, action, seed):
    frac, rows = _unexplained(graph, action, *_trace(action, seed))
    assert frac == 0.0
    assert np.median([r.fit for r in rows]) < 1.5           # about 1: the models fit


@pytest.mark.parametrize("fault, action, least", [
    ("millimetres", "down", 0.8),          # positions in mm: speeds 1000 times the model's
    ("millimetres", "right", 0.8),
    ("quarter-turn mount", "down", 0.4),   # the push on the top face read as sideways
    ("quarter-turn mount", "down-right", 0.5),
    ("bias 0.3 N", "right", 0.8),          # 60 sigma of force in free space
    ("bias 0.3 N", "up", 0.8),             # ... where a wall is not (5 prior sigmas off)
    ("bias 0.05 N", "right", 0.3),         # 10 sigma
])
def test_each_fault_is_unexplained(graph, fault, action, least):
    t, P, F = _trace(action)
    clean = max(r.fit for r in _unexplained(graph, action, t, P, F)[1])
    if fault == "millimetres":
        P = P * 1000.0
    elif fault == "quarter-turn mount":
        F = F @ TURN.T
    else:
        F = F + [float(fault.split()[1]), 0.0]
    frac, rows = _unexplained(graph, action, t, P, F)
    assert frac >= least, (fault, action, frac)
    assert max(r.fit for r in rows) > 3.0 * clean       # well off the clean trace's worst


@pytest.mark.parametrize("action", ["a1", "a2"])
def test_another_worlds_trace_is_unexplained(graph, action):
    frac, _ = _unexplained(graph, "down", *_trace(action, world="gearshift-maze"))
    assert frac >= 0.4, frac


def test_a_contact_the_world_does_not_have_is_unexplained(graph, tmp_path):
    """A post in the way of ``right`` that the graph's world lacks: the body
    stops against it, pushing where the graph has free space."""
    doc = json.loads(open(bundled_world_paths()["point-hole"]).read())
    doc["obstacles"].append({"name": "post", "vertices": [[0.0, 0.015], [0.01, 0.015],
                                                          [0.01, 0.025], [0.0, 0.025]]})
    path = tmp_path / "with-post.json"
    path.write_text(json.dumps(doc))
    tr = fg.simulate(fg.load_world(path), ["right"], seed=5)
    assert any(key.startswith(("E1.", "V1.")) for lab in tr.label             # it touched
               for key in str(lab).split("+"))
    frac, _ = _unexplained(graph, "right", tr.t, np.asarray(tr.position), np.asarray(tr.force))
    assert frac >= 0.3, frac


def test_observe_writes_the_fit_and_says_how_much_is_unexplained(graph, tmp_path, capsys):
    gpath = tmp_path / "g.json"
    graph.save(gpath)
    tr = fg.simulate(fg.load_world("point-hole"), ["right"], seed=5)
    tr.save(tmp_path / "clean.csv")
    tr.position = np.asarray(tr.position) * 1000.0                    # millimetres
    tr.save(tmp_path / "mm.csv")
    for name, want in (("clean", "every sample fits a node"),
                       ("mm", "% of samples fit no node of this graph: check the world, "
                              "units, sensor mount and bias")):
        out = tmp_path / f"{name}.probs.csv"
        assert main(["observe", str(gpath), str(tmp_path / f"{name}.csv"), "-o", str(out)]) == 0
        assert want in capsys.readouterr().err
        rows = list(csv.DictReader(out.open()))
        assert list(rows[0])[:4] == ["t", "map", "fit", "unexplained"]
        flags = np.array([r["unexplained"] == "1" for r in rows])
        fits = np.array([float(r["fit"]) for r in rows])
        assert np.array_equal(flags, fits > 4.0)
        assert (flags.mean() == 0.0) if name == "clean" else (flags.mean() > 0.8)


def test_a_bag_with_its_bias_left_in_is_unexplained(tmp_path, monkeypatch):
    """The README's bag, observed without ``--bias auto``: its bias stays in the
    forces and the observer says so; with it, every sample is explained."""
    monkeypatch.chdir(tmp_path)
    bias = "0.4,-0.3,1.2,0.02,-0.01,0.005"
    assert main(["compile", "point-hole", "--rollouts", "0", "-o", "g.json", "--quiet"]) == 0
    assert main(["simulate", "point-hole", "--action", "down", "--hold", "0.3", "--format",
                 "mcap", "--mount", "0,0,0.02,3.141592653589793,0,1.5707963267948966",
                 "--bias", bias, "-o", "run.mcap", "--quiet"]) == 0
    fractions = {}
    for flags in ((), ("--bias", "auto")):
        out = tmp_path / f"out{len(flags)}.csv"
        assert main(["observe", "g.json", "run.mcap", *flags, "-o", str(out), "--quiet"]) == 0
        rows = list(csv.DictReader(out.open()))
        fractions[flags] = np.mean([r["unexplained"] == "1" for r in rows])
    assert fractions[()] > 0.7 and fractions[("--bias", "auto")] == 0.0, fractions
