"""Non-convex obstacle meshes against bodies at any orientation (issue 27, item 1).

Every world here is one the C-space code did not draw: an L, T or U prism
or a chamfered bore, each given as one mesh and turned about z at random,
under a body that is a random convex hull, a box or a tetrahedron turned by
random roll, pitch and yaw (so C-facet normals are not face normals and
edge-edge contacts run along the meshes' locally convex edges).  The C-space
is checked against manifold3d's Minkowski sum of the mesh and the reflected
body, in double precision (every plane of the union with its area, every
crease line with its length, every corner), and against python-fcl at every
manifold's samples, the mesh as a BVH.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
import shapely
import trimesh

import featuregraph as fg
from featuregraph.geometry.polytope import hull_mesh
from featuregraph.geometry.world import rpy_matrix

from polyhedral_checks import (check_samples, cspace_strata, fcl_hull, minkowski_union,
                               offset_bodies, strata_differences, union_strata)
from round_parts import bore_mesh, peg_mesh, round_peg_world

__all__: list = []

PROFILES = ("L", "T", "U")
BODIES = ("hull", "box", "tetrahedron")


def _profile(rng, kind):
    """An L, T or U outline (metres, 20-70 mm across, arms 8-25 mm thick)."""
    w, h = rng.uniform(0.04, 0.07, 2)
    a, b = rng.uniform(0.008, 0.025, 2)
    if kind == "L":
        pts = [(0, 0), (w, 0), (w, a), (b, a), (b, h), (0, h)]
    elif kind == "T":
        c = 0.5 * w
        pts = [(c - b / 2, 0), (c + b / 2, 0), (c + b / 2, h - a), (w, h - a), (w, h), (0, h),
               (0, h - a), (c - b / 2, h - a)]
    else:
        pts = [(0, 0), (w, 0), (w, h), (w - b, h), (w - b, a), (b, a), (b, h), (0, h)]
    return shapely.Polygon(pts)


def _prism(rng, kind):
    """The profile extruded 10-30 mm and turned about z, as one closed mesh."""
    poly = _profile(rng, kind)
    mesh = trimesh.creation.extrude_polygon(poly, float(rng.uniform(0.01, 0.03)))
    T = np.eye(4)
    T[:3, :3] = rpy_matrix([0.0, 0.0, float(rng.uniform(-np.pi, np.pi))])
    mesh.apply_transform(T)
    return np.asarray(mesh.vertices, float), np.asarray(mesh.faces, int)


def _body(rng, kind):
    """A convex body of 6-16 mm, turned by a random roll, pitch and yaw."""
    R = rpy_matrix([float(v) for v in rng.uniform(-np.pi, np.pi, 3)])
    if kind == "hull":
        return hull_mesh(rng.normal(size=(int(rng.integers(5, 10)), 3)) * 0.004)
    if kind == "box":
        s = rng.uniform(0.006, 0.016, 3) / 2
        V = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)]) * s
    else:
        V = rng.uniform(0.003, 0.008) * np.array([[1, 1, 1], [1, -1, -1], [-1, 1, -1],
                                                  [-1, -1, 1]], float)
    return hull_mesh(V @ R.T)


def _world(obV, obF, V, F):
    top = float(obV[:, 2].max())
    return {"format": "featuregraph.world", "version": 1, "name": "part", "dimension": 3,
            "moving": {"shape": "polyhedron", "vertices": V.tolist(), "faces": F.tolist()},
            "obstacles": [{"name": "part", "vertices": obV.tolist(), "faces": obF.tolist()}],
            "start": {"pose": [0.01, 0.01, top + 0.03], "sigma": [0.001] * 3},
            "friction": 0.2,
            "controller": {"type": "generalized-damper", "damping": [1.0] * 3,
                           "cone_half_angle_deg": 5.0},
            "actions": [{"name": "down", "force": [0.0, 0.0, -1.0]}],
            "sensor": {"rate_hz": 1000, "force_sigma": 0.01, "position_sigma": 1e-5}}


def _check(obV, obF, V, F, fcl_check=True):
    """The C-space of the body among the one mesh against manifold3d's union and fcl."""
    world = fg.load_world(_world(obV, obF, V, F))
    cs = fg.compute_cspace(world)
    M, Mf = world.moving.vertices, world.moving.faces
    tol = 1e-7 * world.scale
    want = union_strata(*minkowski_union([(obV, obF)], M, Mf), tol)
    got = cspace_strata(cs, tol)
    # a mesh in single precision (manifold3d's) widens the coincidence length
    # (Tolerances.length): faces are exact to ten of those of the scale
    area_rtol = max(1e-6, 10 * world.tol.length / world.scale)
    assert strata_differences(want, got, 10 * tol, area_rtol) == []
    if fcl_check:
        import fcl
        bvh = fcl.BVHModel()
        bvh.beginModel(len(obV), len(obF))
        bvh.addSubModel(obV, obF.astype(np.int32))
        bvh.endModel()
        # shrunk and grown by 1e-5 of the scale: python-fcl's mesh-against-convex
        # GJK stops at an absolute 1e-6 (its default), which misses a vertex
        # pushed 1e-7 m into an edge
        t = 1e-5 * world.scale
        inner, outer = offset_bodies(M, Mf, t)

        def body(X, kind):
            return fcl_hull(fcl, inner + X), fcl_hull(fcl, outer + X), t

        assert check_samples(fcl, world, cs, [fcl.CollisionObject(bvh, fcl.Transform())],
                             body) > 20
    return cs


def test_the_l_prism_under_a_turned_tetrahedron():
    """The issue's world: the L of [0, .06] x [0, .02] x [0, .02] and
    [0, .02] x [0, .06] x [0, .02] as one mesh, the tetrahedron 0.005 (+-1, +-1,
    +-1) (even signs) turned by rpy (0.3, 0.2, 0.1): 31 planes, 63 crease lines'
    worth of creases and 34 corners, as manifold3d's union has them (the old
    whole-face inner test lost 6 planes, 20 creases and 11 corners)."""
    pytest.importorskip("manifold3d")
    pytest.importorskip("fcl")
    L = trimesh.boolean.union([trimesh.creation.box(bounds=[[0, 0, 0], [0.06, 0.02, 0.02]]),
                               trimesh.creation.box(bounds=[[0, 0, 0], [0.02, 0.06, 0.02]])],
                              engine="manifold")
    T = 0.005 * np.array([[1, 1, 1], [1, -1, -1], [-1, 1, -1], [-1, -1, 1]], float)
    V, F = hull_mesh(T @ rpy_matrix([0.3, 0.2, 0.1]).T)
    cs = _check(np.asarray(L.vertices, float), np.asarray(L.faces, int), V, F)
    dims = [m.dimension for m in cs.manifolds if not m.is_free]
    assert [dims.count(d) for d in (2, 1, 0)] == [31, 63, 34]


@pytest.mark.parametrize("seed", list(range(6)) + [pytest.param(k, marks=pytest.mark.slow)
                                                   for k in range(6, 24)])
def test_random_prisms_under_turned_bodies(seed):
    """An L, T or U prism (one mesh, turned about z) under a random hull, box or
    tetrahedron at a random orientation: exact against manifold3d and fcl."""
    pytest.importorskip("manifold3d")
    pytest.importorskip("fcl")
    rng = np.random.default_rng(2700 + seed)
    obV, obF = _prism(rng, PROFILES[seed % 3])
    V, F = _body(rng, BODIES[(seed // 3) % 3])
    _check(obV, obF, V, F)


@pytest.mark.slow
@pytest.mark.parametrize("seed", range(3))
def test_a_chamfered_bore_under_turned_bodies(seed):
    """The round peg's block at 8 segments (cube less cylinder less cone) under
    a turned body: concave round walls, a conical chamfer, and a flat bottom."""
    pytest.importorskip("manifold3d")
    rng = np.random.default_rng(2750 + seed)
    obV, obF = bore_mesh(8)
    V, F = _body(rng, BODIES[seed % 3])
    _check(obV, obF, V, F, fcl_check=False)


def test_a_round_peg_read_from_stl_compiles_with_independent_constraints(tmp_path):
    """The issue's round peg (8 segments) and chamfered bore written to STL,
    in single precision, and read back: one chamfer facet under the peg's rim
    comes out as planes 1e-10 apart, which made the pushes' normal matrix
    singular.  The graph compiles, and every node's planes are independent."""
    pytest.importorskip("manifold3d")
    trimesh.Trimesh(*bore_mesh(8)).export(str(tmp_path / "block.stl"))
    trimesh.Trimesh(*peg_mesh(8)).export(str(tmp_path / "peg.stl"))
    body = trimesh.load(str(tmp_path / "peg.stl"), force="mesh", process=True)
    doc = round_peg_world(8)
    doc["moving"] = {"shape": "polyhedron", "vertices": body.vertices.tolist(),
                     "faces": body.faces.tolist()}
    doc["obstacles"] = [{"name": "block", "mesh": "block.stl"}]
    (tmp_path / "world.json").write_text(json.dumps(doc))
    graph = fg.compile_graph(fg.load_world(tmp_path / "world.json"), rollouts=0)
    models = graph.to_dict()["models"]
    checked = 0
    for m in models:
        normals = [c["normal"] for c in m.get("components", []) if c["type"] == "plane"]
        if len(normals) > 1:
            assert np.linalg.svd(np.array(normals), compute_uv=False)[-1] > 1e-3, m["id"]
            checked += 1
    assert checked > 20
