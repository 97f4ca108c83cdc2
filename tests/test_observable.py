"""The simulated truth as the sensor sees it: contacts in force by their push
(analytic decompositions), motion by the observer's velocity noise."""

import numpy as np
import pytest

import featuregraph as fg
from featuregraph.geometry.observability import MOTION_SIGMAS
from featuregraph.projection.observable import ObservableTruth
from featuregraph.projection.sensing import simulate_trace
from featuregraph.runtime.signals import Conditioner


@pytest.fixture(scope="module")
def hole():
    world = fg.load_world("point-hole")
    return world, ObservableTruth(world, fg.compute_cspace(world).manifolds)


def test_orthogonal_corner_keeps_each_wall_by_its_own_push(hole):
    _, truth = hole
    corner = {"E0.0.3", "E0.0.4"}            # the hole's right wall (-x) and its bottom (+y)
    x = np.array([0.0048, -0.01])
    assert truth.in_force(corner, x, np.array([-0.001, 0.5])) == corner       # a light push
    assert truth.in_force(corner, x, np.array([0.0, 0.5])) == {"E0.0.4"}      # no load
    assert truth.in_force(corner, x, np.array([0.5, 0.5])) == {"E0.0.4"}      # a pull
    assert truth.in_force(corner, x, np.zeros(2)) == set()
    push = truth.pushes(corner, x, np.array([-0.001, 0.5]))
    sigma = truth.force_sigma                # the wall's push along -x in noise units
    assert push["E0.0.3"] == pytest.approx(0.001 / sigma[0])


def test_flush_peg_keeps_the_corner_that_carries_the_load():
    world = fg.load_world("peg-in-hole")
    truth = ObservableTruth(world, fg.compute_cspace(world).manifolds)
    flush = {"B0.0.2/v0", "B0.0.2/v1"}       # the peg's bottom edge on the block's top
    x = np.array([0.04, 0.0, 0.0])
    # all of a 1 N push through vertex 1 at (+10 mm, 0): its moment is +0.01 N m
    assert truth.in_force(flush, x, np.array([0.0, 1.0, 0.01])) == {"B0.0.2/v1"}
    assert truth.in_force(flush, x, np.array([0.0, 1.0, -0.01])) == {"B0.0.2/v0"}
    assert truth.in_force(flush, x, np.array([0.0, 1.0, 0.0])) == flush
    push = truth.pushes(flush, x, np.array([0.0, 1.0, 0.0]))
    assert push["B0.0.2/v0"] == pytest.approx(push["B0.0.2/v1"])


def test_unknown_keys_are_kept(hole):
    _, truth = hole
    assert truth.in_force({"E9.9.9"}, np.zeros(2), np.zeros(2)) == {"E9.9.9"}


def test_motion_by_the_velocity_noise(hole):
    world, truth = hole
    s = float(world.sensor["position_sigma"])
    v_sigma = Conditioner(float(world.sensor["rate_hz"]), 2, 0.02).noise(s, s)["velocity"]
    assert not truth.moving(np.array([0.9 * MOTION_SIGMAS * v_sigma, 0.0]))
    assert truth.moving(np.array([0.0, -1.1 * MOTION_SIGMAS * v_sigma]))


def test_a_held_start_is_free_and_at_rest(hole):
    world, _ = hole
    doc = fg.compile_graph("point-hole", rollouts=0).document
    tr = simulate_trace(world, fg.compute_cspace(world), [("down", 0.0)], seed=2,
                        graph_doc=doc, hold=0.2)
    held = [lab for t, lab in zip(tr["t"], tr["label"]) if t < 0.19]
    assert set(held) == {"free#0|f"}
    assert tr["label"][-1] == "E0.0.6|f"          # pressed onto the block's top at the end
