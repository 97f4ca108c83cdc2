"""Honest probabilities (issue 28 §1): the compiler measures, on simulated trials of
its own, which node was true when the raw observer named each node; the runtime
reports its probabilities through those counts.  On held-out trials (other
seeds) the reported probabilities are better calibrated than the beam's, the
answers no worse, and no sample far from a change is wrong at p >= 0.99."""

from __future__ import annotations

import numpy as np
import pytest

import featuregraph as fg
from featuregraph.runtime.calibrated import Calibration

__all__: list = []


@pytest.fixture(scope="module")
def graph():
    return fg.compile_graph("point-hole", rollouts=20, seed=1, calibration_trials=2)


def test_the_graph_carries_its_calibration(graph):
    block = graph.document["calibration"]
    assert block["trials_per_action"] == 2 and block["samples"] > 1000
    named = set(block["confusion"]["settled"]) | set(block["confusion"]["fresh"])
    assert named <= set(graph.nodes)
    # every count names a node of the graph, and most are the named node itself
    right = sum(row.get(m, 0) for part in block["confusion"].values() for m, row in part.items())
    total = sum(sum(row.values()) for part in block["confusion"].values() for row in part.values())
    assert total == block["samples"] and right / total > 0.9


def test_the_same_seed_gives_the_same_calibration(graph):
    again = fg.compile_graph("point-hole", rollouts=20, seed=1, calibration_trials=2)
    assert again.dumps() == graph.dumps()
    other = fg.compile_graph("point-hole", rollouts=20, seed=2, calibration_trials=2)
    assert other.document["calibration"] != graph.document["calibration"]


def test_a_row_shares_the_probability_as_the_trials_confused():
    block = {"prior_samples": 20, "fresh_samples": 25, "confusion": {
        "fresh": {"a": {"b": 80}}, "settled": {"a": {"a": 170, "b": 10}}}}
    cal = Calibration(block)
    settled = cal.apply({"a": 0.9, "c": 0.1}, fresh=False)
    assert settled == pytest.approx({"a": 0.9 * 0.95, "b": 0.9 * 0.05, "c": 0.1})
    fresh = cal.apply({"a": 1.0}, fresh=True)                # late answers: mostly b
    assert fresh == pytest.approx({"b": 0.8, "a": 0.2}) and next(iter(fresh)) == "b"
    assert sum(fresh.values()) == pytest.approx(1.0)


def test_held_out_trials_are_better_calibrated(graph):
    raw = fg.evaluate(graph, 2, seed=7, observer_options={"calibrated": False})
    cal = fg.evaluate(graph, 2, seed=7)
    c_raw, c_cal = raw["calibration"], cal["calibration"]
    assert cal["accuracy"] >= raw["accuracy"] - 0.005
    assert c_cal["expected_calibration_error"] <= c_raw["expected_calibration_error"]
    assert c_cal["expected_calibration_error"] <= 0.03
    assert c_cal["wrong_confident_away"] <= min(c_raw["wrong_confident_away"], 0.005)


def test_the_command_line_compiles_with_calibration_by_default(tmp_path, monkeypatch):
    from featuregraph.compiler.cli import main
    from featuregraph.runtime import calibrated
    monkeypatch.setattr(calibrated, "CALIBRATION_TRIALS", 2)     # the release's default
    out = tmp_path / "g.json"
    assert main(["compile", "point-hole", "--rollouts", "10", "-o", str(out), "--quiet"]) == 0
    assert fg.load_graph(out).document["calibration"]["trials_per_action"] == 2
    assert main(["compile", "point-hole", "--rollouts", "10", "--calibration-trials", "0",
                 "-o", str(out), "--quiet"]) == 0
    assert "calibration" not in fg.load_graph(out).document


def test_uncalibrated_is_the_beams_own(graph):
    tr = fg.simulate(fg.load_world("point-hole"), ["down-right"], seed=4, graph=graph)
    a = fg.Observer(graph, action="down-right", calibrated=False)
    b = fg.Observer(graph, action="down-right")
    rows_a = a.observe(tr.t, tr.position, tr.force)
    rows_b = b.observe(tr.t, tr.position, tr.force)
    assert a.raw_probabilities() == a.node_probabilities()
    assert b.raw_probabilities() == a.raw_probabilities()         # the same search
    for r in rows_b:
        assert abs(sum(r.probabilities.values()) - 1.0) < 1e-9
    assert np.mean([max(r.probabilities.values()) for r in rows_b]) <= \
        np.mean([max(r.probabilities.values()) for r in rows_a]) + 1e-12


def test_calibration_trials_on_workers_give_the_same_block():
    """The trials are jobs of their own: on two worker processes the block,
    and the graph, are byte-identical to one process's."""
    import featuregraph as fg
    from featuregraph.geometry.formats import dumps_document
    one = fg.compile_graph("point-hole", rollouts=10, seed=3, calibration_trials=1, workers=1)
    two = fg.compile_graph("point-hole", rollouts=10, seed=3, calibration_trials=1, workers=2)
    assert one.document["calibration"]["samples"] > 0
    assert dumps_document(one.document) == dumps_document(two.document)
