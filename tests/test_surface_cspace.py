"""Smooth strata as one manifold each (issue 27): a round peg's C-space has one
manifold for its side in the bore, with one curved contact, and the curved
constraint components mean what they say.

Checked against what the code under test does not compute: the exact
polyhedral pieces (every one in exactly one manifold, adjacency preserved),
the analytic C-surfaces of a peg of radius r in a bore of radius R (the
C-cylinder R - r about the bore's axis, r about an outer edge), finite
differences of each component's constraint, and the distance to a cone found
by brute force over points of its surface.
"""

from __future__ import annotations

import json
import math

import networkx as nx
import numpy as np
import pytest

import featuregraph as fg
from featuregraph.compiler.models import ConstraintBuilder
from featuregraph.geometry.component_specs import nominal
from featuregraph.runtime.components import make_component

from round_parts import R_BORE, R_PEG, round_peg_world

__all__: list = []

CURVED = [
    {"type": "cylinder", "axis_point": [0.001, -0.002, 0.0], "axis_direction": [0.0, 0.0, 1.0],
     "radius": 0.0005, "side": "inside"},
    {"type": "cylinder", "axis_point": [0.03, 0.03, 0.0], "axis_direction": [0.6, 0.0, 0.8],
     "radius": 0.01},
    {"type": "cone", "apex": [0.0, 0.0, -0.0125], "axis_direction": [0.0, 0.0, 1.0],
     "half_angle": math.pi / 4, "side": "inside"},
    {"type": "cone", "apex": [0.01, 0.0, 0.0], "axis_direction": [0.0, 0.6, 0.8],
     "half_angle": 0.3, "side": "inside"},
    {"type": "sphere", "center": [0.0, 0.0, 0.0], "radius": 0.004, "side": "inside"},
    {"type": "sphere", "center": [0.0, 0.0, 0.0], "radius": 0.004},
]


def _near(comp, rng):
    """Points near a component's surface (within a tenth of its size)."""
    if comp["type"] == "cone":
        u = np.asarray(comp["axis_direction"], float)
        a = np.cross(u, [1.0, 0.0, 0.0])
        a /= np.linalg.norm(a)
        b = np.cross(u, a)
        h = rng.uniform(0.005, 0.01, 20)
        phi = rng.uniform(0, 2 * np.pi, 20)
        rho = h * np.tan(comp["half_angle"]) * rng.uniform(0.9, 1.1, 20)
        return (np.asarray(comp["apex"]) + np.outer(h, u) +
                np.outer(rho * np.cos(phi), a) + np.outer(rho * np.sin(phi), b))
    centre = np.asarray(comp.get("axis_point", comp.get("center")), float)
    d = rng.normal(size=(20, 3))
    d /= np.linalg.norm(d, axis=1)[:, None]
    return centre + d * comp["radius"] * rng.uniform(0.8, 1.2, (20, 1))


@pytest.mark.parametrize("k", range(len(CURVED)))
def test_curved_components_are_what_they_say(k):
    """The runtime estimator at the nominal parameters is the spec's constraint;
    its gradient is the constraint's finite difference; it is positive where
    free space is (inside a bore, outside a post)."""
    comp = dict(CURVED[k], prior_cov=np.eye(3).tolist())
    est = make_component(comp, 1e-12)
    rng = np.random.default_rng(k)
    for X in _near(comp, rng):
        c, grad = nominal(comp, X)
        c_rt, _, grad_rt = est.residual(X)
        assert c_rt == pytest.approx(c, abs=1e-15)
        np.testing.assert_allclose(grad_rt, grad, atol=1e-12)
        h = 1e-7
        fd = [(nominal(comp, X + h * e)[0] - nominal(comp, X - h * e)[0]) / (2 * h)
              for e in np.eye(3)]
        np.testing.assert_allclose(grad, fd, atol=1e-6)
    centre = np.asarray(comp.get("axis_point", comp.get("center", comp.get("apex"))), float)
    if comp["type"] == "cone":
        centre = centre + 0.01 * np.asarray(comp["axis_direction"])
    inside = nominal(comp, centre)[0] > 0
    assert inside == (comp.get("side") == "inside")


@pytest.mark.parametrize("k", [2, 3])
def test_the_cone_constraint_is_the_distance_to_the_cone(k):
    """Near its surface, a cone component's value is the distance to the cone
    (found by brute force over a fine grid of its surface), positive inside."""
    comp = CURVED[k]
    u = np.asarray(comp["axis_direction"], float)
    a = np.cross(u, [1.0, 0.0, 0.0])
    a /= np.linalg.norm(a)
    b = np.cross(u, a)
    h, phi = np.meshgrid(np.linspace(0.0, 0.03, 1500), np.linspace(0, 2 * np.pi, 720))
    rho = h * np.tan(comp["half_angle"])
    S = (np.asarray(comp["apex"]) + h.reshape(-1, 1) * u +
         (rho * np.cos(phi)).reshape(-1, 1) * a + (rho * np.sin(phi)).reshape(-1, 1) * b)
    for X in _near(comp, np.random.default_rng(10 + k))[:5]:
        d = float(np.min(np.linalg.norm(S - X, axis=1)))
        c = nominal(comp, X)[0]
        assert abs(abs(c) - d) < 3e-5, (c, d)


@pytest.fixture(scope="module")
def plain24():
    """The round peg over a plain bore, 24 segments: the flat C-space and the merged one."""
    pytest.importorskip("manifold3d")
    world = fg.load_world(round_peg_world(24, chamfer=False, start=(0.0005, 0.0, 0.025)))
    return world, world.kind.flat_cspace(world), fg.compute_cspace(world)


def test_every_piece_is_in_one_manifold_and_adjacency_is_kept(plain24):
    world, (flat, flat_adj), cs = plain24
    owner = {}
    for m in cs.manifolds:
        for p in m.pieces:
            assert p.id not in owner
            owner[p.id] = m.id
    assert set(owner) == {m.id for m in flat}
    want = {tuple(sorted((owner[a], owner[b]))) for a, b in flat_adj if owner[a] != owner[b]}
    assert set(map(tuple, cs.adjacency)) == want
    assert len(cs.manifolds) < len(flat) / 5
    # each manifold's pieces are connected through the flat C-space's own adjacency
    flat_graph = nx.Graph(list(map(tuple, flat_adj)))
    flat_graph.add_nodes_from(m.id for m in flat)
    for m in cs.manifolds:
        assert nx.is_connected(flat_graph.subgraph(p.id for p in m.pieces)), m.id
    cs.to_dict()                                    # validated against its schema


def test_the_labeller_names_the_surface_manifolds(plain24):
    """Poses placed by hand (the 24-gon's C-polygon: its apothem is (R - r)
    cos(pi / 24)): above the block, against the bore's wall mid-strip, on the
    bottom, on the bottom against the wall, on the top face - each labelled
    with the surface manifold of those surfaces, found through its pieces."""
    from featuregraph.projection.labels import PolyhedralLabeller
    world, _, cs = plain24
    lab = PolyhedralLabeller(world, cs.manifolds, world.tol.label)
    offsets = np.zeros((len(lab.piece_obstacles), 3))
    a = math.pi / 24
    wall = (R_BORE - R_PEG) * math.cos(a) * np.array([math.cos(a), math.sin(a)])
    by_id = cs.by_id()

    def kinds(pose):
        m = by_id[lab.label(offsets, np.asarray(pose, float))]
        return m.dimension, sorted(c.to_json()["c_surface"]["type"] for c in m.contacts)

    assert lab.label(offsets, np.array([0.0, 0.0, 0.03])).startswith("free")
    assert kinds([*wall, 0.0]) == (2, ["cylinder"])
    assert kinds([0.0, 0.0, -0.005]) == (2, ["plane"])                  # the bore's bottom
    assert kinds([*wall, -0.005]) == (1, ["cylinder", "plane"])
    assert kinds([0.02, 0.0, 0.015]) == (2, ["plane"])                  # the top face


def _side_in_bore(cs):
    found = [m for m in cs.manifolds if m.dimension == 2 and len(m.contacts) == 1 and
             m.contacts[0].type == "cylinder"]
    assert len(found) == 1
    return found[0]


def test_the_peg_side_in_the_bore_is_one_manifold_on_the_c_cylinder(plain24):
    """One manifold, one cylinder contact: the bore's wall (R, free inside)
    against the peg's side (r); its C-surface the cylinder R - r about the
    bore's axis, on which every sample of every piece lies (within the chord)."""
    world, _, cs = plain24
    m = _side_in_bore(cs)
    j = m.contacts[0].to_json()
    assert j["radius"] == pytest.approx(R_BORE, abs=1e-9) and j["side"] == "inside"
    assert j["moving"]["type"] == "cylinder"
    assert j["moving"]["radius"] == pytest.approx(R_PEG, abs=1e-9)
    assert len(j["facets"]["obstacle"]) == 2 * 24 and len(j["facets"]["moving"]) == 2 * 24
    comp = ConstraintBuilder(world).build(m)["components"]
    assert [c["type"] for c in comp] == ["cylinder"]
    c = comp[0]
    assert c["radius"] == pytest.approx(R_BORE - R_PEG, abs=1e-9) and c["side"] == "inside"
    np.testing.assert_allclose(np.abs(c["axis_direction"]), [0, 0, 1], atol=1e-9)
    np.testing.assert_allclose(c["axis_point"][:2], [0, 0], atol=1e-9)
    chord = (R_BORE - R_PEG) * (1 - np.cos(np.pi / 24))
    for p in m.pieces:
        for X in p.geometry.get("samples", []):
            rho = math.hypot(X[0], X[1])
            assert abs(rho - (R_BORE - R_PEG)) <= chord + 1e-9
            assert abs(nominal(c, np.asarray(X))[0]) <= chord + 1e-9


def test_the_peg_beside_an_outer_edge_is_a_cylinder_about_the_edge(plain24):
    """The peg's side against one of the block's vertical edges: a cylinder of
    radius r about the edge, free outside."""
    world, _, cs = plain24
    edges = [m for m in cs.manifolds if m.dimension == 2 and
             [c.type for c in m.contacts] == ["line"]]
    assert len(edges) == 4
    for m in edges:
        comp = ConstraintBuilder(world).build(m)["components"][0]
        assert comp["type"] == "cylinder" and "side" not in comp
        assert comp["radius"] == pytest.approx(R_PEG, abs=1e-9)
        corner = np.abs(comp["axis_point"][:2])
        np.testing.assert_allclose(corner, [0.03, 0.03], atol=1e-9)


@pytest.mark.slow
def test_the_same_manifolds_at_two_tessellations():
    """The plain bore at 24 and 32 segments: the same surface manifolds (ids,
    dimensions, contact types), though the flat pieces differ."""
    pytest.importorskip("manifold3d")
    found = []
    for n in (24, 32):
        world = fg.load_world(round_peg_world(n, chamfer=False))
        cs = fg.compute_cspace(world)
        found.append({m.id: (m.dimension, tuple(c.type for c in m.contacts))
                      for m in cs.manifolds})
        found[-1]["pieces"] = sum(len(m.pieces) for m in cs.manifolds)
    assert found[0].pop("pieces") < found[1].pop("pieces")
    assert found[0] == found[1]


def test_a_binary_stl_gives_the_same_states_as_the_exact_mesh(tmp_path):
    """The chamfered bore and the peg at 24 segments written as binary STL
    (single precision, as CAD exports them: the vertices 1e-9 m off, ten times
    the exact coincidence length) give the same manifolds, dimensions and
    contact types as the double-precision meshes; with the coincidence length
    not widened for the rounding they came out in 88 pieces, not 57."""
    pytest.importorskip("manifold3d")
    import trimesh
    doc = round_peg_world(24)
    exact = fg.load_world(doc)
    for key, mesh in (("peg", doc["moving"]), ("block", doc["obstacles"][0])):
        tm = trimesh.Trimesh(mesh["vertices"], mesh["faces"], process=False)
        (tmp_path / f"{key}.stl").write_bytes(tm.export(file_type="stl"))
    doc["moving"] = {"shape": "polyhedron", "mesh": "peg.stl"}
    doc["obstacles"] = [{"name": "block", "mesh": "block.stl"}]
    (tmp_path / "w.json").write_text(json.dumps(doc))
    rounded = fg.load_world(tmp_path / "w.json")
    assert exact.input_rounding == 0.0
    assert 1e-9 < rounded.input_rounding < 2e-9          # half a float32 step at 30 mm
    found = [{m.id: (m.dimension, sorted(c.type for c in m.contacts))
              for m in fg.compute_cspace(w).manifolds} for w in (exact, rounded)]
    assert found[0] == found[1]
    assert len(found[1]) == 57


def test_a_crossing_facet_ends_a_line_where_it_crosses_it():
    """A polytope's interval on a line: a facet parallel to the line holds it
    within the slack, but a facet crossing it at a grazing angle ends the
    interval where it crosses, not ``tau / sin a`` further (the slack there
    put a 6 um crease piece of the corner's contacts past each outer corner of
    the binary-STL round peg's block)."""
    from featuregraph.geometry.polyunion import _Polytope
    a, tau = 0.05, 1e-7
    normals = np.array([[0, 0, -1], [0, -1, 0], [0, 1, 0], [-1, 0, 0],
                        [math.sin(a), 0, math.cos(a)]], float)
    offsets = np.array([0, 0, 1, 0, 0.5 * math.sin(a)])
    empty = np.zeros((0, 3))
    P = _Polytope(empty, empty.astype(int), normals, offsets, [[]] * 5, [()] * 5,
                  empty.astype(int), frozenset(), empty, empty)
    t = np.array([1.0, 0, 0])
    lo, hi = P.line_interval(np.zeros(3), t, tau)
    assert lo == pytest.approx(0.0, abs=1e-15) and hi == pytest.approx(0.5, abs=1e-12)
    assert P.line_interval(np.array([0, 0, -0.5 * tau]), t, tau) is not None  # on the face
    assert P.line_interval(np.array([0, 0, -2 * tau]), t, tau) is None        # below it


@pytest.mark.slow
def test_the_bundled_binary_stl_round_peg_has_the_exact_meshes_states():
    """The bundled round peg (binary STL, 64 segments) and the same parts in
    double precision give the same manifolds with the same dimensions and
    contact types, and the same adjacency (the block's 16 outer-corner
    states were 1-D from single precision before crossings lost their
    slack)."""
    found = []
    for world in (fg.load_world("round-peg"), fg.load_world(round_peg_world(64))):
        cs = fg.compute_cspace(world)
        found.append(({m.id: (m.dimension, sorted(c.type for c in m.contacts))
                       for m in cs.manifolds}, sorted(cs.adjacency)))
    assert found[0] == found[1]
    dims = [d for d, _ in found[0][0].values()]
    assert (len(dims), dims.count(0), dims.count(1), dims.count(2)) == (57, 16, 27, 13)


def test_a_body_mesh_file_is_checked_like_an_obstacle_mesh(tmp_path):
    """``moving.mesh``: a missing file, a path out of the folder, a file that is
    not a mesh, a non-convex mesh (an L), a mesh given with vertices as well and
    a polyhedron with neither are refused, each with its field path and why."""
    import trimesh
    L = trimesh.boolean.union([trimesh.creation.box(bounds=[[0, 0, 0], [0.06, 0.02, 0.02]]),
                               trimesh.creation.box(bounds=[[0, 0, 0], [0.02, 0.06, 0.02]])],
                              engine="manifold")
    (tmp_path / "L.stl").write_bytes(L.export(file_type="stl"))
    (tmp_path / "junk.stl").write_text("solid junk\nfacet nonsense\n")
    doc = round_peg_world(8)
    path = tmp_path / "w.json"
    for moving, says in (
            ({"mesh": "nowhere.stl"}, "moving.mesh: mesh file 'nowhere.stl' does not exist"),
            ({"mesh": "../up.stl"}, "moving.mesh: mesh path '../up.stl' leaves the world"),
            ({"mesh": "junk.stl"}, "moving.mesh: mesh 'junk.stl' has no faces"),
            ({"mesh": "L.stl"}, "must be convex"),
            ({"mesh": "L.stl", "vertices": [[0.0, 0.0, 0.0]] * 4},
             "moving.vertices: a body read from a mesh file has no 'vertices'"),
            ({}, "moving: a polyhedron body needs 'vertices' and 'faces', or a 'mesh' file")):
        doc["moving"] = {"shape": "polyhedron", **moving}
        path.write_text(json.dumps(doc))
        with pytest.raises(fg.InputError) as err:
            fg.load_world(path)
        assert says in str(err.value), str(err.value)
        if moving.get("mesh") == "L.stl" and len(moving) == 1:
            assert "moving.mesh:" in str(err.value)          # the file, not 'faces'


@pytest.mark.slow
def test_a_tilted_peg_keeps_its_flat_pieces_where_no_closed_form_holds():
    """The peg turned 0.2 rad about x (its axis no longer the bore's): its side
    against the wall has no closed-form C-surface and keeps its exact pieces;
    the contacts that have one (its rim on the top face: planes) hold at
    every sample of their pieces; the document validates."""
    pytest.importorskip("manifold3d")
    doc = round_peg_world(24, chamfer=False, start=(0.0, 0.0, 0.03))
    c, s = math.cos(0.2), math.sin(0.2)
    V = np.asarray(doc["moving"]["vertices"], float) @ np.array([[1, 0, 0], [0, c, s],
                                                                  [0, -s, c]])
    doc["moving"]["vertices"] = V.tolist()
    world = fg.load_world(doc)
    cs = fg.compute_cspace(world)
    types = {c.type for m in cs.manifolds for c in m.contacts}
    assert {"edge-edge", "vertex-face", "face-vertex"} <= types       # flat pieces kept
    assert "cylinder" not in types
    checked = 0
    for m in cs.manifolds:
        if len(m.contacts) != 1 or m.contacts[0].surface is None:
            continue
        surface = m.contacts[0].surface["c_surface"]
        for p in m.pieces:
            for X in p.geometry.get("samples", []):
                assert abs(nominal(surface, np.asarray(X))[0]) <= 1e-9
                checked += 1
    assert checked > 0
    cs.to_dict()


def test_a_graph_file_with_a_bad_side_is_refused_with_its_field_path(corner_graph):
    """A component's ``side`` is one of the spec's values: anything else is a
    clear error naming the field; ``inside`` loads and flips the constraint."""
    import copy
    from featuregraph.geometry.errors import FormatError
    from featuregraph.runtime.graphio import graph_from_document
    _, _, doc = corner_graph
    doc = copy.deepcopy(doc)
    where = next((i, k) for i, m in enumerate(doc["models"])
                 for k, c in enumerate(m.get("components", [])) if c["type"] == "cylinder")
    comp = doc["models"][where[0]]["components"][where[1]]
    comp["side"] = "sideways"
    with pytest.raises(FormatError) as err:
        graph_from_document(doc)
    assert f"models[{where[0]}].components[{where[1]}].side" in str(err.value)
    assert "'outside', 'inside'" in str(err.value)
    comp["side"] = "inside"
    graph_from_document(doc)
    X = np.asarray(comp["axis_point"], float)                         # on the axis
    inside = make_component(comp, 1e-12).residual(X)[0]
    outside = make_component(dict(comp, side="outside"), 1e-12).residual(X)[0]
    assert inside == pytest.approx(-outside) and inside > 0           # free inside
