"""The batched planar engine (many rollouts in one pymunk space) against the
analytic Coulomb damper (thesis eq. 4.36), against the one-body engine, and
for isolation and determinism: rollouts sharing a space never touch each
other's obstacles, and a batch's bits depend only on its samples."""

from __future__ import annotations

import math

import numpy as np
import pytest

from geometry_checks import wall_world

import featuregraph as fg
from featuregraph.projection.batch import BATCH_WIDTH, BatchedDamper, batch_step
from featuregraph.projection.damper import (DamperSimulation, RolloutSample, nominal_sample,
                                            rollout_duration, sample_rollout, trajectory)

B = 20.0
R = 0.005


def run(world, samples, duration=0.3, rest=0.05, dt=None):
    dt = dt if dt is not None else batch_step(world, world.actions["push"])
    return BatchedDamper(world, samples, dt).run(duration, rest, 1e-3, 3)


@pytest.mark.parametrize("mu,angle", [(0.5, 20), (0.3, 45), (0.8, 30)])
def test_sliding_speed_matches_coulomb_damper(mu, angle):
    """v = (f_t - mu f_n) / B along the wall, on the wall (y = r), in every
    rollout of a full batch."""
    world = wall_world(mu, angle)
    recs = run(world, [nominal_sample(world, "push")] * BATCH_WIDTH, duration=0.3, dt=1e-3)
    ft, fn = 0.2 * math.cos(math.radians(angle)), 0.2 * math.sin(math.radians(angle))
    for rec in recs:
        P = rec.poses
        v = (P[-1, 0] - P[-101, 0]) / (100 * rec.dt)
        assert v == pytest.approx(max(0.0, ft - mu * fn) / B, rel=1e-9)
        assert np.all(np.abs(P[10:, 1] - R) < 1e-5)
        assert rec.contact[10:].all() and not rec.at_rest


def test_sticks_inside_the_friction_cone():
    world = wall_world(0.5, 70)          # tan 70 > 1 / 0.5: inside the friction cone
    rec = run(world, [nominal_sample(world, "push")], duration=0.5, dt=1e-3)[0]
    assert rec.at_rest
    vx = world.actions["push"][0] / B
    assert abs(rec.poses[-1, 0] - rec.poses[0, 0]) <= 1.0001 * abs(vx) * 1e-3
    assert np.all(np.abs(np.diff(rec.poses[5:, 0])) < 1e-15)


def test_rollouts_in_one_space_never_touch_each_other():
    """The same start, each block lowered by its own offset: each disk rests on
    its own block's top (y = r - offset), the higher blocks never stop the others."""
    world = wall_world(0.5, 90)
    drops = np.linspace(0.0, 0.02, BATCH_WIDTH)
    samples = [RolloutSample(np.array([0.0, 0.03]), np.array([[0.0, -d, 0.0]]),
                             np.asarray(world.actions["push"], float)) for d in drops]
    recs = run(world, samples, duration=10.0, dt=1e-3)
    for rec, d in zip(recs, drops):
        assert rec.at_rest
        assert rec.poses[-1, 1] == pytest.approx(R - d, abs=1e-5)     # within a step


def test_a_rollout_commanded_away_escapes_untouched():
    world = wall_world(0.5, -90)         # straight up, away from the block
    rec = run(world, [nominal_sample(world, "push")], duration=60.0)[0]
    assert rec.escaped[-1] and not rec.contact.any() and not rec.at_rest
    assert rec.poses[-1, 1] > rec.poses[0, 1]


@pytest.mark.parametrize("name,action", [("point-hole", "down"), ("gearshift-maze", "a7"),
                                         ("peg-in-hole", "insert"),
                                         ("triangle-block", "down-twist")])
def test_the_same_motion_as_the_one_body_engine(name, action):
    """40 sampled rollouts (more than a space holds: slots are refilled) end where
    the one-body engine's do at the same step, and as they do: at rest or not,
    within a few steps of the same length."""
    world = fg.load_world(name)
    samples = [sample_rollout(world, action, s) for s in range(40)]
    dt = batch_step(world, world.actions[action])
    duration = rollout_duration(world, action)
    recs = BatchedDamper(world, samples, dt).run(duration, 0.05, 1e-3, 3)
    close = same_contacts = steps = 0
    for sample, rec in zip(samples, recs):
        sim = DamperSimulation(world, sample, dt=dt)
        contact = [False]
        for k, _, pose, _, at_rest in trajectory(sim, duration, 0.05, 1e-3, 3):
            if k:
                contact.append(sim.in_contact())
                if not contact[-1] and sim.escaped():
                    break
        assert at_rest == rec.at_rest
        gap = float(np.linalg.norm(rec.poses[-1][:2] - pose[:2]))
        close += gap < 1e-6 * world.scale and abs(len(rec.poses) - 1 - k) <= 3
        # a contact is one with force, as the one-body space's each_arbiter says
        # (not a separated pair's arbiter the space keeps a few steps)
        n = min(len(contact), len(rec.contact))
        same_contacts += int(np.sum(np.asarray(contact[:n]) == rec.contact[:n]))
        steps += n
    assert close >= 38, close
    assert same_contacts >= 0.995 * steps, (same_contacts, steps)


def test_a_batch_depends_only_on_its_samples():
    world = fg.load_world("peg-in-hole")
    samples = [sample_rollout(world, "insert", s) for s in range(6)]
    dt = batch_step(world, world.actions["insert"])
    a = BatchedDamper(world, samples, dt).run(2.0, 0.05, 1e-3, 3)
    b = BatchedDamper(world, samples, dt).run(2.0, 0.05, 1e-3, 3)
    for x, y in zip(a, b):
        assert np.array_equal(x.poses, y.poses) and np.array_equal(x.contact, y.contact)


def test_compiled_graph_is_the_same_whatever_the_workers(tmp_path):
    from featuregraph.compiler.cli import main
    outs = []
    for workers in (1, 2):
        out = tmp_path / f"g{workers}.json"
        assert main(["compile", "point-hole", "--rollouts", "70", "--workers", str(workers),
                     "--calibration-trials", "0", "--quiet", "-o", str(out)]) == 0
        outs.append(out.read_bytes())
    assert outs[0] == outs[1]


@pytest.mark.slow
def test_the_same_edge_statistics_as_the_one_body_engine():
    """1 000 rollouts of the peg-in-hole's insert-right (a peg sliding and
    catching in its hole: the most sensitive of the bundled actions) through the
    batched engine and the one-body engine: the transitions out of the three
    busiest states agree, edge by edge, within 4 standard errors of a
    two-sample test.  (Obstacles placed as static bodies by their pose broke
    this: the sliding peg stopped in 45 % of its departures, not 36.5 %.)"""
    from featuregraph.projection.engines import make_labeller
    from featuregraph.projection.forward import Tally, _run_items, run_rollout
    world = fg.load_world("peg-in-hole")
    cs = fg.compute_cspace(world)
    action, n = "insert-right", 1000
    seeds = np.random.SeedSequence([77, 1]).spawn(n)
    duration = rollout_duration(world, action)
    lab = make_labeller(world, cs.manifolds, world.tol.label)
    dims = {m.id: m.dimension for m in cs.manifolds}
    one, batched = Tally(dims, set()), Tally(dims, set())
    for seed in seeds:
        one.add(run_rollout(world, cs.manifolds, action, seed, duration, 3, world.tol.label,
                            lab))
    for lo in range(0, n, 64):
        for res in _run_items(world, cs.manifolds, action, seeds[lo:lo + 64], duration, 3,
                              world.tol.label, lab):
            batched.add(res)
    busiest = sorted(one.departures, key=lambda s: -one.departures[s])[:3]
    for source in busiest:
        na, nb = one.departures[source], batched.departures.get(source, 0)
        assert 0.85 < nb / na < 1.15, (source, na, nb)          # as often visited
        for target in {t for s, t in one.edges if s == source}:
            ka, kb = one.edges[(source, target)], batched.edges.get((source, target), 0)
            p = (ka + kb) / (na + nb)
            z = (kb / nb - ka / na) / math.sqrt(p * (1 - p) * (1 / na + 1 / nb))
            assert abs(z) < 4.0, (source, target, ka, na, kb, nb)


def test_a_refilled_slot_keeps_its_segments_and_its_physics():
    """40 rollouts of one nominal world (no pose errors: a refilled slot keeps
    the last rollout's segments) all slide the same way as the first 32, which
    had theirs made afresh."""
    world = wall_world(0.5, 30)
    recs = run(world, [nominal_sample(world, "push")] * 40, duration=0.2, dt=1e-3)
    first = recs[0]
    for rec in recs[1:]:
        assert len(rec.poses) == len(first.poses)
        assert np.allclose(rec.poses, first.poses, rtol=0, atol=1e-12)
        assert np.array_equal(rec.contact, first.contact)
