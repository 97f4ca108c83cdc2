"""Generalized-damper rollouts in pymunk against the analytic damper with Coulomb
friction (thesis eq. 4.36): free motion, sliding speed on a wall, sticking inside
the friction cone, and the sticking probability of a cone of commands."""

from __future__ import annotations

import math

import numpy as np
import pytest

from geometry_checks import wall_world

from featuregraph.geometry.world import world_from_dict
from featuregraph.projection.damper import DamperSimulation, nominal_sample, sample_rollout

B = 20.0
R = 0.005


@pytest.mark.parametrize("mu,angle", [(0.5, 20), (0.5, 45), (0.3, 10), (0.8, 30)])
def test_sliding_speed_matches_coulomb_damper(mu, angle):
    world = wall_world(mu, angle)
    sim = DamperSimulation(world, nominal_sample(world, "push"), dt=1e-3)
    out = sim.run(0.3)
    P = out["poses"]
    v = (P[-1, 0] - P[-101, 0]) / (100 * sim.dt)
    F = 0.2
    ft, fn = F * math.cos(math.radians(angle)), F * math.sin(math.radians(angle))
    assert v == pytest.approx(max(0.0, ft - mu * fn) / B, rel=1e-9)
    # it stays on the surface (the C-space line y = r), up to pymunk's slop
    assert np.all(np.abs(P[10:, 1] - R) < 1e-5)
    # the contact force holds the normal push and resists with mu times it
    f = out["forces"][-1]
    assert f[1] == pytest.approx(fn, rel=1e-6)
    assert f[0] == pytest.approx(-mu * fn, rel=1e-6)
    assert not out["stuck"]


def test_sticks_inside_the_friction_cone():
    world = wall_world(0.5, 70)          # tan 70 > 1 / 0.5: inside the friction cone
    out = DamperSimulation(world, nominal_sample(world, "push"), dt=1e-3).run(0.5)
    assert out["stuck"]
    # (pymunk moves positions with the previous step's velocity, so the contact is
    # found one step late: at most one step of free motion, then nothing)
    P = out["poses"]
    vx = world.actions["push"][0] / B
    assert abs(P[-1, 0] - P[0, 0]) <= 1.0001 * abs(vx) * 1e-3
    assert np.all(np.abs(np.diff(P[5:, 0])) < 1e-15)
    assert np.allclose(out["forces"][-1], -np.asarray(world.actions["push"]), rtol=1e-9)


def test_free_motion_is_the_commanded_velocity():
    world = wall_world(0.5, -30)         # pushed up and away from the block
    sim = DamperSimulation(world, nominal_sample(world, "push"), dt=1e-3)
    sim.step(100)
    assert sim.velocity() == pytest.approx(np.asarray(world.actions["push"]) / B, rel=1e-12)


def test_sticking_probability_of_a_cone_of_commands():
    """Commands at 55 degrees into a mu = 0.5 wall, spread uniformly over +-15
    degrees: they stick when the angle exceeds atan(1/mu) = 63.43 degrees, so the
    stuck fraction is (70 - 63.43) / 30 = 0.219."""
    mu, centre, cone = 0.5, 55.0, 15.0
    world = wall_world(mu, centre, cone=cone)
    doc = dict(world.document)
    doc["start"] = {"pose": [0.0, R], "sigma": [0.0, 0.0]}
    world = world_from_dict(doc)
    n = 240
    root = np.random.SeedSequence(7)
    stuck = 0
    for child in root.spawn(n):
        sim = DamperSimulation(world, sample_rollout(world, "push", child), dt=1e-3)
        stuck += sim.run(0.15, rest_time=0.03)["stuck"]
    p = (centre + cone - math.degrees(math.atan(1 / mu))) / (2 * cone)
    sd = math.sqrt(p * (1 - p) / n)
    assert abs(stuck / n - p) < 3.5 * sd, (stuck / n, p)


def test_rollouts_are_deterministic_and_sample_the_world():
    world = wall_world(0.3, 30, cone=10.0)
    doc = dict(world.document)
    doc["obstacle_sigma"] = [0.001, 0.001, 0.01]
    doc["start"] = {"pose": [0.0, 0.02], "sigma": [0.001, 0.001]}
    world = world_from_dict(doc)
    s1 = sample_rollout(world, "push", np.random.SeedSequence(3))
    s2 = sample_rollout(world, "push", np.random.SeedSequence(3))
    assert np.array_equal(s1.start, s2.start) and np.array_equal(s1.force, s2.force)
    a = DamperSimulation(world, s1).run(0.2)["poses"]
    b = DamperSimulation(world, s2).run(0.2)["poses"]
    assert np.array_equal(a, b)
    s3 = sample_rollout(world, "push", np.random.SeedSequence(4))
    assert not np.array_equal(s1.obstacle_offsets, s3.obstacle_offsets)
    # the command stays in the cone and keeps its magnitude
    ang = math.degrees(math.atan2(-s1.force[1], s1.force[0]))
    assert abs(ang - 30) <= 10 + 1e-9
    assert np.linalg.norm(s1.force) == pytest.approx(0.2)


@pytest.mark.parametrize("mu,angle", [(0.5, 20), (0.3, 45), (0.8, 30), (0.5, 70)])
def test_compiler_sliding_speed_is_the_simulated_one(mu, angle):
    """The compiler's quasi-static sliding speed ratio (the moving-contact HF level's
    input) against the pymunk damper sliding on the same wall (0 inside the cone)."""
    from featuregraph.compiler.models import ConstraintBuilder, sliding_speed_ratio
    from featuregraph.geometry.cspace import compute_cspace
    world = wall_world(mu, angle)
    cs = compute_cspace(world)
    top = next(m for m in cs.manifolds if len(m.contacts) == 1 and m.contacts[0].type == "edge"
               and np.allclose(m.contacts[0].normal, [0.0, 1.0]))
    model = ConstraintBuilder(world).build(top)
    ratio = sliding_speed_ratio(world, model, world.actions["push"])
    sim = DamperSimulation(world, nominal_sample(world, "push"), dt=1e-3)
    out = sim.run(0.3)
    P = out["poses"]
    v = 0.0 if out["stuck"] else (P[-1, 0] - P[-101, 0]) / (100 * sim.dt)
    assert out["stuck"] == (angle == 70)
    assert ratio == pytest.approx(abs(v) / (0.2 / B), abs=1e-9)
    # pulled off the wall, the contact is not held: no ratio
    away = wall_world(mu, -30)
    held = ConstraintBuilder(away).build(top)
    assert sliding_speed_ratio(away, held, away.actions["push"]) is None


def test_sliding_speed_along_an_edge_of_two_planes():
    """3-D, isotropic damping, a fingertip on the line where a table (z) meets a wall
    (x): pushes -fx and -fz hold it, friction mu (-fx - fz) opposes the drive fy."""
    from types import SimpleNamespace
    from featuregraph.compiler.models import sliding_speed_ratio
    from featuregraph.geometry.kinds import SpatialPointSphere
    world = SimpleNamespace(dimension=3, rotating=False, damping=np.array([4.0, 4.0, 4.0]),
                            friction=0.2, kind=SpatialPointSphere())
    cm = {"components": [{"type": "plane", "normal": [0.0, 0.0, 1.0]},
                         {"type": "plane", "normal": [1.0, 0.0, 0.0]}]}
    F = np.array([-0.1, 0.5, -0.2])
    expect = (0.5 - 0.2 * (0.1 + 0.2)) / np.linalg.norm(F)
    assert sliding_speed_ratio(world, cm, F) == pytest.approx(expect, rel=1e-12)
    # curved contacts keep the default level
    cm_curved = {"components": [{"type": "sphere", "center": [0, 0, 0], "radius": 0.01}]}
    assert sliding_speed_ratio(world, cm_curved, F) is None


def test_sliding_speed_with_dependent_normals():
    """One plane twice (a peg's rim, two vertices, on one chamfer facet) slides
    as the plane once; two walls facing each other do not crash: the command
    presses only one of them, so there is no sliding ratio."""
    from types import SimpleNamespace
    from featuregraph.compiler.models import sliding_speed_ratio
    from featuregraph.geometry.kinds import SpatialPointSphere
    world = SimpleNamespace(dimension=3, rotating=False, damping=np.array([4.0, 4.0, 4.0]),
                            friction=0.2, kind=SpatialPointSphere())
    plane = {"type": "plane", "normal": [0.0, 0.0, 1.0]}
    F = np.array([0.0, 0.5, -0.2])
    once = sliding_speed_ratio(world, {"components": [plane]}, F)
    twice = sliding_speed_ratio(world, {"components": [plane, dict(plane)]}, F)
    assert once == pytest.approx((0.5 - 0.2 * 0.2) / np.linalg.norm(F), rel=1e-12)
    assert twice == pytest.approx(once, rel=1e-12)
    facing = {"components": [plane, {"type": "plane", "normal": [0.0, 0.0, -1.0]}]}
    assert sliding_speed_ratio(world, facing, F) is None
