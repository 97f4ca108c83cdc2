"""The reproduction scripts of docs/results.md, each run small (``--quick``) in a
fresh interpreter: their JSON files exist, are complete, and their numbers make
the comparisons docs/results.md makes (at the small sizes' precision)."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import pytest

from featuregraph.geometry.formats import dumps_document

SCRIPTS = Path(__file__).resolve().parents[1] / "docs" / "scripts"


def run(name, tmp_path, *extra):
    proc = subprocess.run([sys.executable, str(SCRIPTS / f"{name}.py"), "--quick",
                           "--out-dir", str(tmp_path), *extra],
                          capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stderr[-3000:]
    d = json.loads((tmp_path / f"{name}.json").read_text())
    assert d == json.loads(proc.stdout)
    assert d["quick"] is True and d["seed"] == 0
    png = tmp_path / d["picture"]
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    return d


@pytest.mark.slow          # a docs/scripts run end to end (the suite's 10 minutes)
def test_page_hinkley_beats_the_low_pass_filter(tmp_path):
    d = run("ph_vs_lowpass", tmp_path)
    eq = d["equal_false_alarm"]
    for s in ("1.0", "1.5", "2.0"):
        assert eq[s]["ph_delay"] < eq[s]["lowpass_delay"]
    # the thesis's pair at s = 1: PH about 28 samples, the lag 29.5-34.5
    assert 26 < eq["1.0"]["ph_delay"] < 31 and 30 < eq["1.0"]["lowpass_delay"] < 37
    mc = d["monte_carlo"]
    # the chains agree with simulation (4 standard errors)
    th = d["thesis_parameters"]
    assert abs(mc["ph_h15_mean_delay"] - th["ph_h15_t_d_markov"]) < 4 * mc["ph_h15_delay_se"]
    assert abs(mc["lowpass_a098_mean_delay"] - th["lowpass_a098_t_d_markov"]) < \
        4 * mc["lowpass_a098_delay_se"]
    for key in ("ph_h4_t_f", "lowpass_a08_t_f"):
        assert abs(mc[key]["simulated"] - mc[key]["markov"]) < 4 * mc[key]["se"]
    # the rise-time bound of the filter is its delay's scale (thesis: 34.5 at a = 0.98)
    assert th["lowpass_a098_rise_time"] == pytest.approx(math.log(0.5) / math.log(0.98))


def test_constraint_tables(tmp_path):
    d = run("constraint_tables", tmp_path)
    rows = {c: {m: t["rows"] for m, t in tt.items()} for c, tt in d["conditions"].items()}
    # flat constraints: the reciprocal estimator is nearly exact
    assert rows["flat"]["constraint_friction"][1]["mean_angle_deg"] < 0.2
    # 1 degree of run-to-run tilt: about the thesis's 1.2 / 0.5 degrees
    assert 0.4 < rows["tilted"]["constraint_friction"][1]["mean_angle_deg"] < 2.5
    assert rows["tilted"]["constraint_friction"][2]["mean_angle_deg"] < 2.0
    # friction ruins the stiffness estimate without compensation (Table 8.2)
    assert rows["flat"]["stiffness_raw"][1]["mean_angle_deg"] > \
        2 * rows["flat"]["stiffness_friction"][1]["mean_angle_deg"]
    for m in ("constraint_friction", "constraint_raw", "constraint_velocity"):
        assert rows["flat"][m][0]["mu"] is None and rows["flat"][m][3]["mu"] is None


@pytest.mark.slow          # a docs/scripts run end to end (the suite's 10 minutes)
def test_degree_of_constraint_script(tmp_path):
    d = run("degree_of_constraint", tmp_path)
    C = d["true_velocity"]["confusion"]
    assert all(abs(sum(r) - 1.0) < 1e-9 for r in C)
    assert min(d["true_velocity"]["diagonal"]) >= 0.8
    assert d["true_velocity"]["diagonal"][0] == 1.0          # a constraint must push
    budget = d["error_budget"]
    assert budget["smoothed_direction_error_deg"]["median"] <= \
        budget["differenced_direction_error_deg"]["median"]


def test_drift_script(tmp_path):
    d = run("drift", tmp_path)
    runs = d["worlds"]["point-hole"]
    assert set(runs) == {"re-tare", "no re-tare"}
    assert all(0.0 <= r["held_accuracy"] <= 1.0 for rs in runs.values() for r in rs)


@pytest.mark.slow          # a docs/scripts run end to end (the suite's 10 minutes)
def test_frame_discrimination_script(tmp_path):
    d = run("frame_discrimination", tmp_path)
    for k in ("1", "2"):
        by = {r["angle_deg"]: r["correct"] for r in d["by_constraints"][k]}
        assert by[20.0] >= 0.9


def test_polygon_accuracy_script(tmp_path):
    d = run("polygon_accuracy", tmp_path)
    for key in ("B", "BB"):
        for L in (1.0, 16.0, 64.0):
            rows = sorted((r for r in d[key] if r["length"] == L), key=lambda r: r["snr"])
            # more signal, smaller errors
            assert rows[-1]["median_angle_deg"] < rows[0]["median_angle_deg"]
    # at SNR 1000 the single contact is found to a hundredth of a degree
    assert all(r["median_angle_deg"] < 0.05 for r in d["B"] if r["snr"] == 1000.0)


@pytest.mark.slow          # a docs/scripts run end to end (the suite's 10 minutes)
def test_guarded_moves_script(tmp_path, corner_graph):
    _, _, doc = corner_graph
    g = tmp_path / "corner.graph.json"
    g.write_text(dumps_document(doc))
    d = run("guarded_moves", tmp_path, "--graph", str(g))
    sc = d["scenarios"]
    assert sc["move_until_contact"]["sequences_correct"] == 2
    # the small test graph (20 rollouts) misses some table -> wall transitions under
    # to-corner: one of the two trials may lose the track there
    assert sc["three_actions"]["final_node_correct"] >= 1
    for s in sc.values():
        assert s["accuracy"] > 0.7
        for r in s["per_trial"]:
            assert r["true_sequence"][-1].endswith("|f")
    for name in d["trial_pictures"].values():
        assert (tmp_path / name).read_bytes()[:4] == b"\x89PNG"


@pytest.mark.slow          # a docs/scripts run end to end (the suite's 10 minutes)
def test_maze_script(tmp_path):
    d = run("maze", tmp_path)
    r = d["report"]
    assert r["trials"] == 2 and r["final_node_correct"] == 1.0
    assert r["accuracy"] > 0.8
    assert r["accuracy"] <= r["accuracy_up_to_equal_models"]
    assert "context_free" in r and "context_free" in d["hf_only"]


@pytest.mark.slow
def test_bag_vs_csv_script(tmp_path):
    d = run("bag_vs_csv", tmp_path)
    from featuregraph.worlds import bundled_world_paths
    assert set(d["worlds"]) == set(bundled_world_paths())       # every bundled world
    for w in d["worlds"].values():
        assert w["bag_accuracy"] >= w["csv_accuracy"] - 0.05
        assert w["bias_max_error"] < 0.01


@pytest.mark.slow
def test_engines_script(tmp_path):
    pytest.importorskip("mujoco")
    d = run("engines", tmp_path)
    for row in d["worlds"].values():
        assert row["mujoco"]["accuracy"] > 0.8 and row["native"]["accuracy"] > 0.8
