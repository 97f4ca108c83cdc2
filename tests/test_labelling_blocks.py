"""The fast paths of rollout labelling give exactly what the slow ones give:
a restarted pymunk space rolls out as a new one, block labels equal the
pose-by-pose labeller they replaced (kept here as the reference), and the pruned
nearest-manifold search equals the full minimum (each checked against the
straightforward computation, bit for bit)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from geometry_checks import world_doc

from featuregraph.geometry.cspace import compute_cspace
from featuregraph.geometry.world import load_world, world_from_dict
from featuregraph.projection.damper import (DamperSimulation, RolloutSample, sample_rollout,
                                            trajectory)
from featuregraph.projection.labels import Labeller, SpatialLabeller, _distance, labelled_steps
from featuregraph.worlds import bundled_world_paths

__all__: list = []

PLANAR = ["gearshift-maze", "point-hole", "planar-assembly", "peg-in-hole", "triangle-block",
          "translating-polygon"]

# a kind no bundled world has: a polygon that translates, among two touching blocks
_SLIDER = world_doc({"shape": "polygon", "rotation": False,
                     "vertices": [[0, 0], [0.02, 0], [0.01, 0.015]]},
                    [{"name": "floor", "vertices": [[-0.2, -0.1], [0.2, -0.1], [0.2, 0.0],
                                                    [-0.2, 0.0]]},
                     {"name": "step", "vertices": [[0.05, 0.0], [0.2, 0.0], [0.2, 0.03],
                                                   [0.05, 0.03]]}],
                    [-0.05, 0.02])
_SLIDER["actions"] = [{"name": "down-right", "force": [0.6, -1.0]},
                      {"name": "right", "force": [1.0, -0.2]}]


def _world(name):
    w = world_from_dict(_SLIDER) if name == "translating-polygon" else \
        load_world(bundled_world_paths()[name])
    return w, compute_cspace(w)


def _reference_round(lab, tab, pose):
    """A point or disk: on an edge's interior (a point: the closed edge), on
    a convex corner's arc (a point: at the corner, that corner alone)."""
    tol = lab.tol
    keys = set()
    x = np.asarray(pose[:2], float)
    r = lab.outline.radius
    rel = x - tab["A"]
    t = np.einsum("ij,ij->i", rel, tab["D"]) / np.einsum("ij,ij->i", tab["D"], tab["D"])
    dist = np.einsum("ij,ij->i", rel, tab["N"])
    if r > 0:
        hit = (np.abs(dist - r) < tol) & (t > 0) & (t < 1)
    else:
        # a point robot sits exactly on the ends of the edges at a corner:
        # the edges are closed (within the tolerance)
        slack = tol / np.sqrt(np.einsum("ij,ij->i", tab["D"], tab["D"]))
        hit = (np.abs(dist) < tol) & (t > -slack) & (t < 1 + slack)
    keys.update(tab["ekeys"][j] for j in np.nonzero(hit)[0])
    if len(tab["V"]):
        u = x - tab["V"]
        du = np.linalg.norm(u, axis=1)
        if r > 0:
            hit = (np.abs(du - r) < tol) & \
                (np.einsum("ij,ij->i", u, tab["D0"]) > 0) & \
                (np.einsum("ij,ij->i", u, tab["D1"]) < 0)
        else:
            # a point on a convex corner is in the corner's manifold alone
            # (within ``vertex_tol``: a simulated point is a small disk that
            # rolls round the corner)
            hit = du < max(tol, lab.vertex_tol or 0.0)
        for j in np.nonzero(hit)[0]:
            keys.add(tab["vkeys"][j])
            if r == 0:
                keys -= set(tab["vedges"][j])
    return keys

def _reference_polygon(lab, tab, pose):
    """A polygon: type B (moving vertex on an obstacle edge), type A (obstacle
    corner on a moving edge), interiors of the features only."""
    tol = lab.tol
    keys = set()
    th = lab.world.kind.body_angle(pose)
    c, s = math.cos(th), math.sin(th)
    body = lab.outline.vertices @ np.array([[c, s], [-s, c]]) + pose[:2]
    A, D = tab["A"], tab["D"]
    rel = body[None, :, :] - A[:, None, :]                       # (E, nb, 2)
    dd = np.einsum("ij,ij->i", D, D)[:, None]
    t = np.einsum("ijk,ik->ij", rel, D) / dd
    gtol = tol if lab.gap_tol is None else min(lab.gap_tol, tol)
    # signed gaps: positive outside the obstacle (along its edge's outward
    # normal) / outside the body (along the moving edge's outward normal)
    gap = np.einsum("ijk,ik->ij", rel, tab["N"])
    for e, p in zip(*np.nonzero((t > 0) & (t < 1) & (gap < gtol) & (gap > -tol))):
        keys.add("B" + tab["ekeys"][e][1:] + f"/v{p}")
    E0 = body
    DE = np.roll(body, -1, axis=0) - body
    relq = A[:, None, :] - E0[None, :, :]                        # (V, nb, 2)
    tq = np.einsum("ijk,jk->ij", relq, DE) / np.einsum("jk,jk->j", DE, DE)[None, :]
    nb_out = (lab._body_sign * np.stack([DE[:, 1], -DE[:, 0]], 1) /
              np.linalg.norm(DE, axis=1)[:, None])
    gapq = np.einsum("ijk,jk->ij", relq, nb_out)
    for q, e in zip(*np.nonzero((tq > 0) & (tq < 1) & (gapq < gtol) & (gapq > -tol))):
        keys.add("A" + tab["ekeys"][q][1:] + f"/e{e}")
    return keys



def _reference(lab, rings, pose):
    """What the labeller gave one pose at a time before blocks."""
    tab = lab._tables(rings)
    if lab.outline.vertices is None:
        return _reference_round(lab, tab, pose)
    return _reference_polygon(lab, tab, pose)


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
def test_block_labels_equal_the_pose_by_pose_labeller(name):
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
                assert keys == _reference(lab, rings, p) == lab.touching(rings, p)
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


def test_a_body_in_a_crease_of_a_tessellated_wall_is_on_the_wall():
    """Pressed into a crease of a 64-gon bore, the peg is within the label
    tolerance of three wall facets: no piece has that contact set.  The crease
    of the wall it is on shares as many contacts as the rings at the wall's
    ends and lacks none of its own, so the label is the wall; the rings were
    chosen before, by the nearer of their points, and a rollout sliding down
    the bore was the top ring, then the bottom one."""
    from round_parts import round_peg_world
    from featuregraph.projection.engines import make_labeller
    world = world_from_dict(round_peg_world(24))
    cs = compute_cspace(world)
    lab = make_labeller(world, cs.manifolds, world.tol.label)
    wall = next(m for m in cs.manifolds if m.id == "S0.0/s0")
    creases = [p for p in wall.pieces if p.dimension == 1]
    cells = [p for p in wall.pieces if p.dimension == 2]
    crease = creases[0]
    K = frozenset(crease.contact_keys)
    third = next(c for c in cells if not set(c.contact_keys) <= K)     # a facet beyond it
    keys = K | frozenset(third.contact_keys)
    assert all(frozenset(p.contact_keys) != keys for m in cs.manifolds for p in m.pieces)
    g = crease.geometry
    for s in (0.1, 0.5, 0.9):                      # high, half way and low in the bore
        pose = (1 - s) * np.asarray(g["start"]) + s * np.asarray(g["end"])
        assert lab.manifold_of(keys, pose) == "S0.0/s0"


def test_an_edge_met_off_the_nominal_pose_counts_for_its_face():
    """A wedge lifted off the table by its pose error: the sphere rolling on
    the table meets the wedge's toe edge, not its ramp, a contact set no piece
    has; it is on the table against the ramp (the edge stands for its faces),
    not on the table alone."""
    world = load_world(bundled_world_paths()["wedge-ramp"])
    cs = compute_cspace(world)
    lab = SpatialLabeller(world, cs.manifolds, world.tol.label)
    pose = np.array([-0.00184293, -0.00079787, 0.00405514])
    assert lab.manifold_of({"F0.10", "L1.0-5"}, pose) == "F0.10+F1.4"
    assert lab.manifold_of({"F0.10"}, pose) == "F0.10"
