"""The fast paths of rollout labelling give exactly what the slow ones give:
a restarted pymunk space rolls out as a new one, block labels equal pose-by-pose
labels, and the pruned nearest-manifold search equals the full minimum (each
checked against the straightforward computation, bit for bit)."""

from __future__ import annotations

import numpy as np
import pytest

from featuregraph.geometry.cspace import compute_cspace
from featuregraph.geometry.world import load_world
from featuregraph.projection.damper import (DamperSimulation, RolloutSample, sample_rollout,
                                            trajectory)
from featuregraph.projection.labels import Labeller, SpatialLabeller, _distance, labelled_steps
from featuregraph.worlds import bundled_world_paths

__all__: list = []

PLANAR = ["gearshift-maze", "point-hole", "planar-assembly", "peg-in-hole", "triangle-block"]


def _world(name):
    w = load_world(bundled_world_paths()[name])
    return w, compute_cspace(w)


@pytest.mark.parametrize("name", PLANAR)
def test_a_restarted_space_rolls_out_as_a_new_one(name):
    w, _ = _world(name)
    acts = list(w.actions)
    zero = np.zeros((len(w.obstacles), 3))
    reused = None
    for k in range(4):
        s = sample_rollout(w, acts[k % len(acts)], 100 + k)
        s = RolloutSample(s.start, zero, s.force)
        fresh = DamperSimulation(w, s)
        if reused is None:
            reused = DamperSimulation(w, s)
        else:
            reused.restart(s)
        for _ in range(600):
            fresh.step()
            reused.step()
        assert fresh.pose().tolist() == reused.pose().tolist()
        assert fresh.velocity().tolist() == reused.velocity().tolist()


def test_restart_refuses_other_obstacle_offsets():
    w, _ = _world("point-hole")
    sim = DamperSimulation(w, sample_rollout(w, "down", 1))
    with pytest.raises(ValueError, match="obstacle offsets"):
        sim.restart(sample_rollout(w, "down", 2))


@pytest.mark.parametrize("name", PLANAR)
def test_block_labels_equal_pose_by_pose_labels(name):
    w, cs = _world(name)
    lab = Labeller(w, cs.manifolds, w.tol.label)
    touched = 0
    for k in range(6):
        sim = DamperSimulation(w, sample_rollout(w, list(w.actions)[k % len(w.actions)], k))
        lab.tol = max(w.tol.label, float(np.linalg.norm(sim.v_d[:2])) * sim.dt)
        lab.gap_tol = w.tol.label
        lab.vertex_tol = 1.05 * sim.rho if sim.rho > 0 else None
        poses = [p for _, _, p, _, _ in trajectory(sim, 1.0)]
        rings = sim.label_obstacles
        for i in range(0, len(poses), 64):
            block = poses[i:i + 64]
            for p, keys in zip(block, lab.touching_many(rings, block)):
                assert keys == lab.touching(rings, p)
                touched += bool(keys)
    assert touched > 0                    # the rollouts did touch something


@pytest.mark.parametrize("name", ["guarded-corner", "wedge-ramp"])
def test_spatial_block_labels_equal_point_by_point(name):
    w, cs = _world(name)
    lab = SpatialLabeller(w, cs.manifolds, 5 * w.tol.label)
    rng = np.random.default_rng(0)
    f = lab.feats
    lo, hi = f.tri_A.min(0) - 0.01, f.tri_A.max(0) + 0.01
    offsets = np.zeros((len(w.obstacles), 3))
    poses = rng.uniform(lo, hi, (300, 3))
    # and points just above the triangles' vertices, where contacts are
    poses = np.vstack([poses, f.tri_A[:40] + [0.0, 0.0, w.moving.radius]])
    found = lab.touching_many(offsets, poses)
    assert [sorted(k) for k in found] == [sorted(lab.touching(offsets, p)) for p in poses]
    assert any(found)


def test_labelled_steps_match_the_plain_loop():
    """The blocked walk reports, per step, what the plain loop would ask the
    simulation and labeller at that step."""
    w, cs = _world("gearshift-maze")
    lab = Labeller(w, cs.manifolds, w.tol.label)
    s = sample_rollout(w, "a7", 3)
    plain, sim = [], DamperSimulation(w, s)
    for k, _, pose, _, _ in trajectory(sim, 2.0):
        contact = sim.in_contact()
        plain.append((k, contact, lab.touching(sim.label_obstacles, pose)
                      if contact or k == 0 else None))
    sim = DamperSimulation(w, s)
    blocked = [(k, c, keys) for k, _, _, _, _, c, _, keys in
               labelled_steps(trajectory(sim, 2.0), sim, lab)]
    assert blocked == plain


@pytest.mark.parametrize("name", ["peg-in-hole", "gearshift-maze"])
def test_pruned_nearest_manifold_is_the_full_minimum(name):
    w, cs = _world(name)
    lab = Labeller(w, cs.manifolds, w.tol.label)
    rng = np.random.default_rng(1)
    lo = np.min([ob.polygon.bounds[:2] for ob in w.obstacles], 0)
    hi = np.max([ob.polygon.bounds[2:] for ob in w.obstacles], 0)
    for x in rng.uniform(lo, hi, (400, 2)):
        full = min(lab.contact, key=lambda m: (_distance(m.geometry, x), m.id)).id
        assert lab._nearest(lab.contact, x) == full
