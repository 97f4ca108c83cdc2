"""A slowly drifting force bias (temperature): the simulated ramp, and the
observer's free-space re-tare that keeps free space one segment."""

import numpy as np
import pytest

import featuregraph as fg
from featuregraph.compiler.evaluate import score_trial
from featuregraph.geometry.errors import ParameterValueError
from featuregraph.projection.sensing import SensorModel, simulate_trace

HOLD_S = 40.0
DRIFT = 10.0            # force sigmas a minute: 6.7 sigma by the end of the hold


@pytest.fixture(scope="module")
def held_trace():
    world = fg.load_world("point-hole")
    graph = fg.compile_graph(world, rollouts=0, seed=1)
    tr = simulate_trace(world, fg.compute_cspace(world), [("down", 0.0)], seed=4,
                        graph_doc=graph.document, hold=HOLD_S,
                        sensor=SensorModel(bias_drift=DRIFT))
    return world, graph, tr


def test_the_ramp_has_the_rate_asked(held_trace):
    world, _, tr = held_trace
    held = tr["t"] < HOLD_S
    slope = np.polyfit(tr["t"][held], tr["force"][held], 1)[0]         # N/s per axis
    sigmas_per_min = np.linalg.norm(slope / world.sensor["force_sigma"]) * 60.0
    assert sigmas_per_min == pytest.approx(DRIFT, rel=0.03)


def test_no_drift_leaves_the_noise_as_it_was():
    world = fg.load_world("point-hole")
    cs = fg.compute_cspace(world)
    a = simulate_trace(world, cs, [("down", 0.0)], seed=5, duration=0.3)
    b = simulate_trace(world, cs, [("down", 0.0)], seed=5, duration=0.3,
                       sensor=SensorModel(bias_drift=0.0))
    assert np.array_equal(a["force"], b["force"])


def _run(graph, tr, **options):
    obs = fg.Observer(graph, action="down", **options)
    res = obs.run(tr["t"], tr["position"], tr["force"], actions=tr["action"])
    return obs, res


def test_free_space_stays_one_segment_under_drift(held_trace):
    _, graph, tr = held_trace
    obs, res = _run(graph, tr)
    held = [next(iter(p)) for t, p in res if t < HOLD_S]
    assert len(set(held)) == 1 and held[0].startswith("free") and obs.resets == 0
    score = score_trial(graph.document, tr, res)
    assert score["correct_models"] / score["samples"] > 0.95     # (two halves of one top)
    # the bias followed: within a sigma of the ramp's end
    ramp_end = tr["force"][tr["t"] < HOLD_S][-2000:].mean(axis=0)
    assert np.linalg.norm(obs.force_bias - ramp_end) < world_sigma(graph)


def world_sigma(graph):
    return float(graph.document["world"]["sensor"]["force_sigma"])


@pytest.mark.slow
def test_without_the_re_tare_the_drift_splits_free_space(held_trace):
    _, graph, tr = held_trace
    obs, res = _run(graph, tr, bias_time_s=0.0)
    held = [next(iter(p)) for t, p in res if t < HOLD_S]
    assert obs.resets > 0 or len(set(held)) > 1


@pytest.mark.parametrize("value", [-1.0, float("nan")])
def test_bad_drift_and_bias_time(value):
    world = fg.load_world("point-hole")
    with pytest.raises(ParameterValueError):
        simulate_trace(world, fg.compute_cspace(world), [("down", 0.0)], duration=0.1,
                       sensor=SensorModel(bias_drift=value))
    with pytest.raises(fg.InputError, match="Observer.*bias_time_s"):
        fg.Observer(fg.compile_graph(world, rollouts=0), bias_time_s=value)
