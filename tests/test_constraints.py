"""Constraint functions, cotangents and tangents (eq. 8.33-8.48) and the theta-intervals
of applicability of rotating type A/B contacts, checked against independent
computations: finite differences, the placed polygon's own geometry, brute force."""

from __future__ import annotations

import math

import numpy as np
import pytest
from shapely.geometry import Polygon

from featuregraph.geometry.constraints import constraint_for, stacked_constraints
from featuregraph.geometry.cspace import compute_cspace
from featuregraph.geometry.planar import (applicability_intervals, body_features,
                                          obstacle_features, polygon_candidates)
from featuregraph.geometry.world import load_world, world_from_dict
from featuregraph.worlds import bundled_world_paths


def _world(rotation, body=None):
    body = body or [[-0.3, -0.2], [0.4, -0.1], [0.1, 0.5]]
    return world_from_dict({
        "format": "featuregraph.world", "version": 1, "name": "t", "dimension": 2,
        "moving": {"shape": "polygon", "rotation": rotation, "vertices": body},
        "obstacles": [{"name": "q", "vertices": [[0, 0], [2, 0.2], [1.8, 1.5], [-0.2, 1.0]]}],
        "start": {"pose": [5.0, 5.0, 0.0] if rotation else [5.0, 5.0],
                  "sigma": [0.0] * (3 if rotation else 2)},
        "friction": 0.1,
        "controller": {"type": "generalized-damper", "damping": [1.0] * (3 if rotation else 2),
                       "cone_half_angle_deg": 5.0},
        "actions": [{"name": "a", "force": [0.0] * (3 if rotation else 2)}],
        "sensor": {"rate_hz": 1000, "force_sigma": 0.01, "position_sigma": 1e-5}})


def _gap(world, contact, x):
    """Independent signed gap of a contact: point-to-line distance of placed features."""
    th = x[2] if len(x) == 3 else 0.0
    c, s = math.cos(th), math.sin(th)
    body = np.asarray(world.moving.vertices) @ np.array([[c, s], [-s, c]]) + x[:2]
    if contact.type == "B":
        p = body[contact.moving]
        return float(np.dot(contact.normal, p) - contact.offset)
    k = contact.moving
    a, b = body[k], body[(k + 1) % len(body)]
    d = b - a
    out = np.array([d[1], -d[0]]) / np.hypot(*d)
    if Polygon(body).exterior.is_ccw is False:
        out = -out
    return float(np.dot(out, np.asarray(contact.point) - a))


@pytest.mark.parametrize("rotation", [False, True])
def test_constraint_value_gradient_and_tangents(rotation):
    world = _world(rotation)
    feats = obstacle_features(world)
    body = body_features(world.moving.vertices)
    rng = np.random.default_rng(1)
    cands = polygon_candidates(feats, body, 0.0)
    assert cands
    for cand in cands:
        (contact,) = cand.contacts
        con = constraint_for(world, contact)
        for _ in range(5):
            x = rng.normal(size=3 if rotation else 2)
            assert con.value(x) == pytest.approx(_gap(world, contact, x), abs=1e-12)
            # cotangent = numerical gradient of C
            h = 1e-6
            num = np.array([(con.value(x + h * e) - con.value(x - h * e)) / (2 * h)
                            for e in np.eye(len(x))])
            assert np.allclose(con.cotangent(x), num, atol=1e-8)
            # tangents reciprocal to the cotangent (zero reciprocal product, §4.2.3)
            J = con.tangent(x)
            assert J.shape == (len(x), len(x) - 1)
            assert np.allclose(con.cotangent(x) @ J, 0.0, atol=1e-12)
            assert np.linalg.matrix_rank(J) == len(x) - 1


def test_disk_constraints_vanish_on_manifolds():
    world = load_world(bundled_world_paths()["gearshift-maze"])
    cs = compute_cspace(world)
    for m in cs.manifolds:
        if m.is_free:
            continue
        geo = m.geometry
        if geo["type"] == "segment":
            x = 0.5 * (np.array(geo["start"]) + np.array(geo["end"]))
        elif geo["type"] == "arc":
            a = 0.5 * (geo["start_angle"] + geo["end_angle"])
            x = np.array(geo["center"]) + geo["radius"] * np.array([math.cos(a), math.sin(a)])
        else:
            x = np.array(geo["point"])
        values, cot, tangent = stacked_constraints(world, m.contacts, x)
        assert np.allclose(values, 0.0, atol=1e-12), m.id
        assert tangent.shape[1] == 2 - len(m.contacts)
        # the constraint normal points from the obstacle feature to the disk centre
        for c, y in zip(m.contacts, cot):
            if c.type == "vertex":
                assert np.allclose(y, (x - np.array(c.point)) / world.moving.radius)


def test_applicability_intervals_match_brute_force():
    world = load_world(bundled_world_paths()["triangle-block"])
    feats = obstacle_features(world)
    body = body_features(world.moving.vertices)
    intervals = applicability_intervals(world, feats)
    thetas = np.linspace(-math.pi, math.pi, 721)[:-1] + 1e-4
    for th in thetas:
        got = {next(iter(c.contacts)).key for c in polygon_candidates(feats, body, th)}
        want = {k for k, iv in intervals.items()
                if any(lo + 1e-6 < th < hi - 1e-6 for lo, hi in iv)}
        borderline = {k for k, iv in intervals.items()
                      if any(abs(th - e) < 1e-6 for lo, hi in iv for e in (lo, hi))}
        assert got - borderline == want - borderline, th
    # a triangle's vertex (interior angle alpha) rests on an edge for pi - alpha radians
    v = np.asarray(world.moving.vertices)
    for i in range(3):
        a, b = v[(i + 1) % 3] - v[i], v[i - 1] - v[i]
        alpha = math.acos(a @ b / np.linalg.norm(a) / np.linalg.norm(b))
        iv = intervals[f"B0.0.0/v{i}"]
        assert sum(hi - lo for lo, hi in iv) == pytest.approx(math.pi - alpha)


def test_spatial_constraints_vanish_on_manifolds_and_match_gradients():
    world = load_world(bundled_world_paths()["guarded-corner"])
    cs = compute_cspace(world)
    rng = np.random.default_rng(5)
    from featuregraph.geometry.constraints import constraint_for as cf
    for m in cs.manifolds:
        if m.is_free:
            continue
        geo = m.geometry
        X = np.asarray(geo["samples"][0] if m.dimension == 2 else
                       geo["points"][len(geo["points"]) // 2] if m.dimension == 1 else
                       geo["point"])
        values, cot, tangent = stacked_constraints(world, m.contacts, X)
        assert np.allclose(values, 0.0, atol=1e-9), m.id
        assert tangent.shape == (3, 3 - np.linalg.matrix_rank(cot))
        for c in m.contacts:
            con = cf(world, c)
            x = X + rng.normal(scale=0.002, size=3)
            h = 1e-7
            num = np.array([(con.value(x + h * e) - con.value(x - h * e)) / (2 * h)
                            for e in np.eye(3)])
            assert np.allclose(con.cotangent(x), num, atol=1e-6)
            assert np.allclose(con.cotangent(x) @ con.tangent(x), 0.0, atol=1e-12)
