"""C-space of unions of overlapping, touching and nested obstacles.

Every expected multi-contact corner and every manifold sample is computed
independently of the C-space code (trimesh's boolean union on manifold3d,
exact point-box distances, shapely), see ``union_checks``.
"""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from geometry_checks import check_complete, check_cspace, world_doc
from union_checks import (MODES, box_sd, box_frames, expected_corner_points, manifold_samples,
                          missing_corners, planar_concave_vertices, random_box_union,
                          random_polygon_union, spatial_doc, touching_errors, union_mesh)

from featuregraph.geometry.cspace import compute_cspace
from featuregraph.geometry.world import world_from_dict

FAST_SEEDS = [0, 1, 2, 3, 4]
SLOW_SEEDS = list(range(5, 25))


def _check_box_union(seed, radius):
    obs = random_box_union(seed)
    world = world_from_dict(spatial_doc(obs, radius))
    cs = compute_cspace(world)
    tol = 1e-6 * world.scale
    expected = expected_corner_points(obs, radius)
    assert missing_corners(cs, expected, tol) == []
    worst = touching_errors(obs, radius, cs)
    for kind in ("patch", "interior", "point"):
        assert worst.get(kind, (0.0,))[0] < tol, (kind, worst[kind])
    # a curve's end is exact where it meets a corner; where it leaves a patch's
    # domain it is good to two grid cells (r / 4) for a sphere, and for a point to
    # the probe offset at which faces are sectioned (1e-6 of the scale), stretched
    # where two faces meet at a shallow angle
    end_tol = 1e-5 * world.scale if radius == 0 else radius / 4
    assert worst.get("end", (0.0,))[0] < end_tol, worst["end"]
    return len(expected)


@pytest.mark.parametrize("radius", [0.0, 0.003])
@pytest.mark.parametrize("seed", FAST_SEEDS)
def test_random_box_unions(seed, radius):
    _check_box_union(seed, radius)


@pytest.mark.slow
@pytest.mark.parametrize("radius", [0.0, 0.002, 0.006])
@pytest.mark.parametrize("seed", SLOW_SEEDS)
def test_random_box_unions_many(seed, radius):
    _check_box_union(seed, radius)


def test_generator_makes_concave_corners_in_every_mode():
    """The generator is not vacuous: across the fast seeds it makes corners for
    a point and a sphere, and it covers every mode."""
    counts = [len(expected_corner_points(random_box_union(s), r))
              for s in FAST_SEEDS for r in (0.0, 0.003)]
    assert sum(counts[0::2]) >= 10 and sum(counts[1::2]) >= 5
    assert {MODES[s % len(MODES)] for s in FAST_SEEDS} == set(MODES)


def test_crossing_walls_corner_off_the_grid():
    """Two walls whose ends cross, placed off any grid line (the case a CAD user
    builds): all four floor corners of the crossing and no penetration."""
    obs = [{"name": "floor", "box": {"center": [0.0, 0.0, -0.01], "size": [0.24, 0.24, 0.02]}},
           {"name": "wall-x", "box": {"center": [0.00123, -0.0917, 0.015],
                                      "size": [0.2, 0.02, 0.05]}},
           {"name": "wall-y", "box": {"center": [0.0781, 0.00337, 0.01],
                                      "size": [0.0213, 0.231, 0.04]}}]
    for radius in (0.0, 0.005):
        world = world_from_dict(spatial_doc(obs, radius))
        cs = compute_cspace(world)
        expected = expected_corner_points(obs, radius)
        floor_corners = [X for X in expected if abs(X[2] - radius) < 1e-9]
        assert len(floor_corners) == 4
        assert missing_corners(cs, expected, 1e-6 * world.scale) == []


def _mesh_obstacle(mesh, name):
    return {"name": name, "vertices": np.round(mesh.vertices, 12).tolist(),
            "faces": mesh.faces.tolist()}


@pytest.mark.parametrize("radius", [0.0, pytest.param(0.004, marks=pytest.mark.slow)])
def test_union_given_as_one_nonconvex_mesh(radius):
    """The same walls as one non-convex polyhedron (the boolean union itself, its
    facets split into many triangles) give the same corners as the boxes."""
    obs = random_box_union(2)
    walls = union_mesh(obs[1:])
    world = world_from_dict(spatial_doc([obs[0], _mesh_obstacle(walls, "walls")], radius))
    cs = compute_cspace(world)
    tol = 1e-6 * world.scale
    expected = expected_corner_points(obs, radius)
    assert len(expected) >= 3
    assert missing_corners(cs, expected, tol) == []
    frames = box_frames(obs)
    for m in cs.manifolds:
        P, kinds = manifold_samples(m)
        if m.contacts and len(P):
            sd = box_sd(frames, P).min(1) - radius
            inner = np.array([k not in ("end",) for k in kinds])
            assert np.all(np.abs(sd[inner]) < tol), (m.id, sd)


@pytest.mark.slow
def test_subdivided_box_meshes_match_boxes():
    """Boxes given as finely triangulated closed meshes (facets of many triangles)
    give the same corner points as the box obstacles."""
    obs = random_box_union(4)
    meshes = []
    for k, (c, R, h) in enumerate(box_frames(obs)):
        m = trimesh.creation.box(extents=2 * h)
        T = np.eye(4)
        T[:3, :3], T[:3, 3] = R, c
        m.apply_transform(T)
        if k > 0:
            m = m.subdivide()
        meshes.append(_mesh_obstacle(m, f"m{k}"))
    for radius in (0.0, 0.003):
        world = world_from_dict(spatial_doc(meshes, radius))
        cs = compute_cspace(world)
        expected = expected_corner_points(obs, radius)
        assert missing_corners(cs, expected, 1e-6 * world.scale) == []


@pytest.mark.parametrize("seed", range(10))
def test_random_planar_unions(seed):
    obs = random_polygon_union(seed)
    r = 0.0 if seed % 2 == 0 else 0.05 + 0.05 * seed / 10
    moving = {"shape": "point"} if r == 0 else {"shape": "disk", "radius": r}
    world = world_from_dict(world_doc(moving, obs, [20.0, 20.0]))
    cs = compute_cspace(world)
    check_cspace(world, cs, n_samples=5)
    check_complete(world, cs)
    if r == 0:
        corners = [np.array(m.geometry["point"]) for m in cs.manifolds
                   if m.dimension == 0 and len(m.contacts) == 2]
        for p in planar_concave_vertices(obs):
            assert any(np.linalg.norm(c - p) < 1e-6 for c in corners), p
