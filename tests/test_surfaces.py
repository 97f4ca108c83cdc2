"""Smooth surfaces recognised in tessellated meshes (issue 27), checked against
the parameters the meshes were made from: trimesh's and manifold3d's
cylinders, cones, spheres and capsules at several resolutions, a chamfered
bore, turned and moved at random, through STL's single precision; real
polyhedra (boxes, hexagonal and octagonal prisms, random convex hulls) keep
their planes."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from featuregraph.geometry.surfaces import smooth_surfaces
from featuregraph.geometry.world import rpy_matrix

from round_parts import bore_mesh

__all__: list = []

TOL = 1e-10


def _posed(mesh, rng):
    """The mesh turned by a random rotation and moved; ``(mesh, R, t)``."""
    R = rpy_matrix([float(v) for v in rng.uniform(-np.pi, np.pi, 3)])
    t = rng.uniform(-0.05, 0.05, 3)
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, t
    out = mesh.copy()
    out.apply_transform(T)
    return out, R, t


def _surfaces(mesh):
    S = smooth_surfaces(mesh.vertices, mesh.faces, TOL)
    tris = sorted(t for s in S for t in s.triangles)
    assert tris == list(range(len(mesh.faces)))            # every triangle once
    return S


def _kinds(S):
    out = {}
    for s in S:
        out[s.kind] = out.get(s.kind, 0) + 1
    return out


def _on_axis(s, point, direction, tol):
    """The surface's axis is the line through ``point`` along ``direction``."""
    assert abs(abs(float(s.axis @ direction)) - 1.0) < 1e-9
    d = s.point - point
    assert np.linalg.norm(d - (d @ direction) * direction) < tol


@pytest.mark.parametrize("sections", [24, 32, 64, 128, 256])
def test_a_turned_cylinder_is_one_cylinder(sections):
    rng = np.random.default_rng(sections)
    r, h = rng.uniform(0.003, 0.02), rng.uniform(0.005, 0.05)
    mesh, R, t = _posed(trimesh.creation.cylinder(radius=r, height=h, sections=sections), rng)
    S = _surfaces(mesh)
    assert _kinds(S) == {"cylinder": 1, "plane": 2}
    cyl = S[0]
    assert cyl.radius == pytest.approx(r, rel=1e-9) and cyl.convex
    _on_axis(cyl, t, R[:, 2], 1e-9)
    assert cyl.turn == pytest.approx(2 * np.pi / sections, rel=1e-6)


@pytest.mark.parametrize("sections", [32, 64, 128])
def test_a_turned_cone_is_one_cone(sections):
    rng = np.random.default_rng(100 + sections)
    r, h = rng.uniform(0.005, 0.02), rng.uniform(0.01, 0.04)
    mesh, R, t = _posed(trimesh.creation.cone(radius=r, height=h, sections=sections), rng)
    S = _surfaces(mesh)
    assert _kinds(S) == {"cone": 1, "plane": 1}
    cone = S[0]
    assert cone.half_angle == pytest.approx(np.arctan2(r, h), rel=1e-9) and cone.convex
    np.testing.assert_allclose(cone.point, t + h * R[:, 2], atol=1e-9)       # the apex
    assert float(cone.axis @ R[:, 2]) == pytest.approx(-1.0)                 # apex to base


@pytest.mark.parametrize("make", ["ico2", "ico3", "uv"])
def test_a_sphere_is_one_sphere(make):
    rng = np.random.default_rng(7)
    r = 0.0123
    base = (trimesh.creation.icosphere(subdivisions=int(make[-1]), radius=r) if
            make.startswith("ico") else trimesh.creation.uv_sphere(radius=r, count=[24, 24]))
    mesh, _, t = _posed(base, rng)
    S = _surfaces(mesh)
    assert _kinds(S) == {"sphere": 1}
    assert S[0].radius == pytest.approx(r, rel=1e-9) and S[0].convex
    np.testing.assert_allclose(S[0].point, t, atol=1e-9)


def test_a_capsule_is_two_spheres_and_a_cylinder():
    """Tangent-continuous patches (each hemisphere meets the side at no turn):
    one run that no primitive fits, split by facet size."""
    mesh, R, t = _posed(trimesh.creation.capsule(height=0.02, radius=0.005, count=[32, 32]),
                        np.random.default_rng(3))
    S = _surfaces(mesh)
    assert _kinds(S) == {"sphere": 2, "cylinder": 1}
    cyl = next(s for s in S if s.kind == "cylinder")
    assert cyl.radius == pytest.approx(0.005, rel=1e-9)
    _on_axis(cyl, t, R[:, 2], 1e-9)
    centres = sorted(float((s.point - t) @ R[:, 2]) for s in S if s.kind == "sphere")
    assert centres == pytest.approx([-0.01, 0.01], abs=1e-9)


def _bore(segments):
    return trimesh.Trimesh(*bore_mesh(segments), process=False)


@pytest.mark.parametrize("segments", [32, 64, 128])
@pytest.mark.parametrize("stl", [False, True])
def test_a_chamfered_bore_is_a_concave_cylinder_and_cone(segments, stl, tmp_path):
    """The round peg's block: a concave cylinder (r 10.5 mm), a concave 45-degree
    cone whose apex is on the axis 12.5 mm below the top, and seven planes (the
    block's six sides and the hole's bottom), also read back from STL."""
    pytest.importorskip("manifold3d")
    mesh = _bore(segments)
    if stl:
        mesh.export(str(tmp_path / "bore.stl"))
        mesh = trimesh.load(str(tmp_path / "bore.stl"), force="mesh", process=True)
    S = _surfaces(mesh)
    assert _kinds(S) == {"cylinder": 1, "cone": 1, "plane": 7}
    cyl = next(s for s in S if s.kind == "cylinder")
    cone = next(s for s in S if s.kind == "cone")
    assert not cyl.convex and not cone.convex
    assert cyl.radius == pytest.approx(0.0105, abs=1e-8)
    _on_axis(cyl, np.zeros(3), np.array([0.0, 0.0, 1.0]), 1e-8)
    assert cone.half_angle == pytest.approx(np.pi / 4, abs=1e-7)
    np.testing.assert_allclose(cone.point, [0.0, 0.0, -0.0125], atol=1e-8)


@pytest.mark.parametrize("seed", range(6))
def test_real_polyhedra_keep_their_planes(seed):
    """Boxes, hexagonal and octagonal prisms and random convex hulls: every
    flat face is a plane and nothing is curved."""
    rng = np.random.default_rng(seed)
    makers = [lambda: trimesh.creation.box(rng.uniform(0.01, 0.05, 3)),
              lambda: trimesh.creation.cylinder(radius=0.01, height=0.02, sections=6),
              lambda: trimesh.creation.cylinder(radius=0.01, height=0.02, sections=8),
              lambda: trimesh.convex.convex_hull(rng.normal(size=(int(rng.integers(8, 30)), 3)))]
    mesh, _, _ = _posed(makers[seed % 4](), rng)
    S = _surfaces(mesh)
    assert set(_kinds(S)) == {"plane"}
    assert len(S) == len(trimesh.graph.connected_components(
        mesh.face_adjacency[mesh.face_adjacency_angles < 1e-6], nodes=np.arange(len(mesh.faces))))
