"""Translating polyhedral bodies (issue 17), checked by computations that share
nothing with the C-space code: C-obstacles against the Minkowski support
function, every facet's feature pairs against the raw meshes, every manifold
of the box corner against python-fcl, the cube-in-a-corner manifolds from an
exact grid decomposition of the union of boxes, and the guarded moves through
the command line."""

from __future__ import annotations

import json

import numpy as np
import pytest

import featuregraph as fg
from featuregraph.compiler.cli import main
from featuregraph.geometry.polytope import c_obstacle, hull_mesh

from polyhedral_checks import check_samples, contact_holds, fcl_hull
from union_checks import box_frames, random_box_union, spatial_doc

__all__: list = []

TOL = 1e-9


def _random_polytope(rng, n, scale, centre):
    return hull_mesh(rng.normal(size=(n, 3)) * scale + centre)


@pytest.mark.parametrize("seed", range(6))
def test_c_obstacle_is_the_minkowski_difference(seed):
    """Its support function is h_O(u) + h_M(-u) in every direction, and each
    facet's feature pairs touch there (checked on the raw meshes)."""
    rng = np.random.default_rng(seed)
    O, Of = _random_polytope(rng, int(rng.integers(4, 14)), 1.0, [0.0, 0.0, 0.0])
    M, Mf = _random_polytope(rng, int(rng.integers(4, 10)), 0.4, rng.normal(size=3) * 0.1)
    co = c_obstacle(0, O, Of, M, Mf, TOL)
    for u in rng.normal(size=(300, 3)):
        assert np.max(co.vertices @ u) == pytest.approx(np.max(O @ u) + np.max(-M @ u),
                                                        abs=1e-12)
    for facet, contacts in co.facets:
        assert np.max(co.vertices @ facet.normal) == pytest.approx(facet.offset, abs=1e-12)
        X = co.vertices[list(facet.vertices)].mean(axis=0)          # inside the facet
        assert contacts
        for c in contacts:
            assert c.obstacle == 0
            assert contact_holds(c, X, O, Of, M, Mf, 1e-9), c.key


def test_random_facets_are_the_three_generic_kinds():
    """Random polytopes meet only vertex-face, face-vertex and edge-edge (one
    contact a facet): parallel features are the exception."""
    rng = np.random.default_rng(7)
    kinds = set()
    for _ in range(5):
        O, Of = _random_polytope(rng, 12, 1.0, [0.0, 0.0, 0.0])
        M, Mf = _random_polytope(rng, 8, 0.3, [0.0, 0.0, 0.0])
        for _, contacts in c_obstacle(0, O, Of, M, Mf, TOL).facets:
            assert len(contacts) == 1
            kinds.add(contacts[0].type)
    assert kinds == {"vertex-face", "face-vertex", "edge-edge"}


def _fcl_box(fcl, size, centre):
    return fcl.CollisionObject(fcl.Box(*size), fcl.Transform(np.asarray(centre, float)))


def _fcl_convex(fcl, ob):
    faces = np.hstack([np.full((len(ob.faces), 1), 3), ob.faces]).ravel()
    return fcl.CollisionObject(fcl.Convex(np.asarray(ob.vertices, float), len(ob.faces), faces),
                               fcl.Transform())


@pytest.mark.parametrize("name", ["box-corner", "square-peg"])
def test_manifolds_against_fcl(name):
    """Every manifold's samples: the body (python-fcl box) touches exactly the
    obstacles of its contacts (boxes, or convex meshes) and penetrates none;
    each contact's feature pair touches (curve ends and corners may touch a
    third obstacle)."""
    fcl = pytest.importorskip("fcl")
    world = fg.load_world(name)
    cs = fg.compute_cspace(world)
    size = np.ptp(world.moving.vertices, axis=0)
    tol = 1e-7 * world.scale
    obstacles = [(_fcl_box(fcl, np.ptp(ob.vertices, axis=0), ob.vertices.mean(axis=0))
                  if ob.kind == "box" else _fcl_convex(fcl, ob), ob)
                 for ob in world.obstacles]
    def body(X, kind):
        # (collision tests of the cube shrunk and grown by tol: fcl's box-box
        # distance is unreliable exactly at contact, -1 or the box's size)
        return _fcl_box(fcl, size - 2 * tol, X), _fcl_box(fcl, size + 2 * tol, X), tol

    checked = check_samples(fcl, world, cs, [o for o, _ in obstacles], body)
    assert checked > 200


@pytest.mark.parametrize("seed", [0, 1, 2] + [pytest.param(k, marks=pytest.mark.slow)
                                         for k in range(3, 10)])
def test_random_worlds_against_fcl(seed):
    """Seeded random unions of boxes (overlapping, touching the floor, turned
    about z or every axis, nested) with a random convex body (a box, or the
    hull of random points): every manifold's samples put the body (python-fcl,
    shrunk and grown by a part in a million about its centroid) against
    exactly the obstacles of its contacts, penetrating none, and each
    contact's feature pair touches on the raw meshes."""
    fcl = pytest.importorskip("fcl")
    rng = np.random.default_rng(100 + seed)
    doc = spatial_doc(random_box_union(seed), 0.0)
    if seed % 2:
        doc["moving"] = {"shape": "box", "size": rng.uniform(0.006, 0.02, 3).round(4).tolist()}
    else:
        V, F = hull_mesh(rng.normal(size=(8, 3)) * 0.006)
        doc["moving"] = {"shape": "polyhedron", "vertices": V.round(6).tolist(),
                         "faces": F.tolist()}
    world = fg.load_world(doc)
    cs = fg.compute_cspace(world)
    M = world.moving.vertices
    centre = M.mean(axis=0)
    # the body shrunk and grown about its centroid by at least the tolerance at
    # every face: exact points to 1e-6 of the scale (python-fcl's GJK on a convex
    # mesh reports a collision at gaps of 1e-7 of it), a curve's end (where it
    # leaves a patch's domain) to 1e-5, the point robot's documented accuracy
    inradius = min(float(f.offset - f.normal @ centre) for f in world.kind.body_facets(world))
    boxes = [fcl.CollisionObject(fcl.Box(*(2 * h)), fcl.Transform(R, c))
             for c, R, h in box_frames(doc["obstacles"])]
    def body(X, kind):
        tol = (1e-5 if kind == "end" else 1e-6) * world.scale
        grow = tol / inradius
        return (fcl_hull(fcl, centre + (M - centre) * (1 - grow) + X),
                fcl_hull(fcl, centre + (M - centre) * (1 + grow) + X), tol)

    checked = check_samples(fcl, world, cs, boxes, body)
    assert checked > 20


def _grid_manifolds(boxes, owner=None):
    """The manifolds of a point among axis-aligned boxes, from the exact grid
    of their coordinates: each as (dimension, frozenset of (box, signed axis)).

    Boundary cell faces carry the box faces that hold them; 2-D manifolds are
    connected regions of one plane with one label.  A grid edge is a crease
    where the boundary faces round it lie on two axes (not a seam between two
    labels of one plane); 1-D manifolds are runs of creases along a line with
    one label, the box faces that hold the edge; 0-D ones the grid vertices
    where creases of two directions meet, labelled likewise.  ``owner`` maps
    each box to the obstacle it is part of (default: itself)."""
    owner = list(range(len(boxes))) if owner is None else owner
    lo = np.array([b[0] for b in boxes], float)
    hi = np.array([b[1] for b in boxes], float)
    axes = [np.unique(np.concatenate([lo[:, a], hi[:, a], [lo[:, a].min() - 1,
                                                         hi[:, a].max() + 1]]))
            for a in range(3)]
    mids = [0.5 * (g[1:] + g[:-1]) for g in axes]
    C = np.stack(np.meshgrid(*mids, indexing="ij"), axis=-1)
    inside = np.zeros(C.shape[:3], bool)
    for b in range(len(boxes)):
        inside |= np.all((C > lo[b]) & (C < hi[b]), axis=-1)

    def held(X):
        """The (box, signed axis) faces that hold the point X."""
        return frozenset((owner[b], s * (a + 1)) for b in range(len(boxes))
                         if np.all(X >= lo[b]) and np.all(X <= hi[b])
                         for a in range(3) for s in (1, -1)
                         if X[a] == (hi[b, a] if s > 0 else lo[b, a]))

    def point(v):
        return np.array([axes[k][v[k]] for k in range(3)])

    faces = {}                         # (axis, plane index, cell idx of others) -> label
    for a in range(3):
        o1, o2 = [k for k in range(3) if k != a]
        for p in range(1, inside.shape[a]):
            below = np.take(inside, p - 1, axis=a)
            above = np.take(inside, p, axis=a)
            for (i, j) in zip(*np.nonzero(below != above)):
                X = np.zeros(3)
                X[a], X[o1], X[o2] = axes[a][p], mids[o1][i], mids[o2][j]
                faces[(a, p, i, j)] = held(X)
    out = []
    seen = set()
    for key, label in faces.items():
        if key in seen:
            continue
        out.append((2, label))
        stack = [key]
        seen.add(key)
        while stack:
            a, p, i, j = stack.pop()
            for di, dj in ((1, 0), (-1, 0), (0, 1), (0, -1)):
                k2 = (a, p, i + di, j + dj)
                if k2 in faces and k2 not in seen and faces[k2] == label:
                    seen.add(k2)
                    stack.append(k2)
    # grid edges -> the axes of the boundary faces round them
    edge_axes = {}
    for (a, p, i, j) in faces:
        o1, o2 = [k for k in range(3) if k != a]
        for along, (di, dj) in ((o1, (0, 0)), (o1, (0, 1)), (o2, (0, 0)), (o2, (1, 0))):
            v = [0, 0, 0]
            v[a], v[o1], v[o2] = p, i + di, j + dj
            edge_axes.setdefault((along, tuple(v)), set()).add(a)
    creases = {}
    for (along, v), axs in edge_axes.items():
        if len(axs) > 1:
            w = list(v)
            w[along] += 1
            creases[(along, v)] = held(0.5 * (point(v) + point(w)))
    seen = set()
    for key in sorted(creases):               # runs along a line with one label
        if key in seen:
            continue
        label = creases[key]
        out.append((1, label))
        seen.add(key)
        along, v = key
        for step in (1, -1):
            w = list(v)
            while True:
                w[along] += step
                if creases.get((along, tuple(w))) != label:
                    break
                seen.add((along, tuple(w)))
    directions = {}
    for along, v in creases:
        w = list(v)
        w[along] += 1
        for u in (v, tuple(w)):
            directions.setdefault(u, set()).add(along)
    out += [(0, held(point(v))) for v, d in directions.items() if len(d) > 1]
    return out


def _c_planes(contacts):
    """A manifold's C-space planes as (obstacle, signed axis): from the raw
    contact fields (a face's normal, or minus the body face's)."""
    out = set()
    for c in contacts:
        j = c.to_json()
        n = np.array(j["normal"] if "normal" in j else [-v for v in j["moving_normal"]])
        a = int(np.argmax(np.abs(n)))
        out.add((j["obstacle"], int(np.sign(n[a])) * (a + 1)))
    return frozenset(out)


def test_cube_in_a_corner_matches_the_grid_decomposition():
    """A cube among boxes: its C-obstacles are the boxes grown by the half
    size, and the manifolds (by dimension and C-planes) are exactly those of
    the grid decomposition of their union."""
    world = fg.load_world("box-corner")
    half = np.ptp(world.moving.vertices, axis=0) / 2
    boxes = [(ob.vertices.min(0) - half, ob.vertices.max(0) + half) for ob in world.obstacles]
    want = sorted((d, sorted(lab)) for d, lab in _grid_manifolds(boxes))
    cs = fg.compute_cspace(world)
    got = sorted((m.dimension, sorted(_c_planes(m.contacts))) for m in cs.manifolds
                 if not m.is_free)
    assert got == want
    assert [len([w for w in want if w[0] == d]) for d in (2, 1, 0)] == [15, 36, 24]


def _flush_boxes(seed):
    """A floor and 2-6 axis-aligned boxes on a 10 mm grid, side by side, stacked
    and overlapping (the last against the first one's side, as tall), with a
    box body whose sides are whole cells: raw faces are flush, and so are
    C-obstacle faces where a gap equals the body's size."""
    rng = np.random.default_rng(500 + seed)
    g = 0.01
    obs = [{"name": "floor", "box": {"center": [0.0, 0.0, -0.01], "size": [0.2, 0.2, 0.02]}}]
    tops = [0.0]
    for k in range(int(rng.integers(2, 6))):
        lo = np.array([rng.integers(-4, 3) * g, rng.integers(-4, 3) * g,
                       tops[int(rng.integers(0, len(tops)))]])
        size = np.array([rng.integers(1, 4) * g, rng.integers(1, 4) * g,
                         rng.integers(1, 3) * g])
        if lo[2] + size[2] > 0.045:
            continue
        obs.append({"name": f"b{k}", "box": {"center": (lo + size / 2).round(6).tolist(),
                                              "size": size.round(6).tolist()}})
        tops.append(float(lo[2] + size[2]))
    twin = obs[1]["box"]                        # and one against the first box's side
    centre = np.array(twin["center"]) + [twin["size"][0], 0.0, 0.0]
    obs.append({"name": "twin", "box": {"center": centre.round(6).tolist(),
                                         "size": list(twin["size"])}})
    doc = spatial_doc(obs, 0.0)
    doc["moving"] = {"shape": "box",
                     "size": [float(rng.integers(1, 3) * g) for _ in range(2)] + [0.01]}
    return doc


@pytest.mark.parametrize("seed", [0, 1] + [pytest.param(k, marks=pytest.mark.slow)
                                       for k in range(2, 8)])
def test_flush_boxes_match_the_grid_and_fcl(seed):
    """Flush boxes (touching, stacked, overlapping on a grid) with a box body:
    the manifolds by dimension and C-planes are exactly the grid
    decomposition's, where faces of one plane are split by the obstacles that
    hold them; and every sample touches exactly its obstacles in python-fcl."""
    fcl = pytest.importorskip("fcl")
    world = fg.load_world(_flush_boxes(seed))
    half = np.ptp(world.moving.vertices, axis=0) / 2
    # (on the grid: flush coordinates that rounding left 1e-18 apart are one)
    boxes = [((ob.vertices.min(0) - half).round(12), (ob.vertices.max(0) + half).round(12))
             for ob in world.obstacles]
    want = sorted((d, sorted(lab)) for d, lab in _grid_manifolds(boxes))
    cs = fg.compute_cspace(world)
    got = sorted((m.dimension, sorted(_c_planes(m.contacts))) for m in cs.manifolds
                 if not m.is_free)
    assert got == want
    assert any(len({c.obstacle for c in m.contacts}) > 1 for m in cs.manifolds
               if m.dimension == 2)                     # a face held by two obstacles
    size = 2 * half
    tol = 1e-7 * world.scale
    obstacles = [_fcl_box(fcl, np.ptp(ob.vertices, axis=0), ob.vertices.mean(axis=0))
                 for ob in world.obstacles]

    def body(X, kind):
        return _fcl_box(fcl, size - 2 * tol, X), _fcl_box(fcl, size + 2 * tol, X), tol

    assert check_samples(fcl, world, cs, obstacles, body) > 50


def _box_union_obstacle(rng, g):
    """Two or three boxes on a grid of ``g`` joined into one non-convex mesh (an
    L, a T, a U or a step), and the boxes."""
    import trimesh
    base_lo = np.array([rng.integers(-3, 0), rng.integers(-3, 0), 0]) * g
    base_hi = base_lo + np.array([rng.integers(3, 6), rng.integers(1, 3), rng.integers(1, 3)]) * g
    boxes = [(base_lo, base_hi)]
    for _ in range(int(rng.integers(1, 3))):
        x0 = base_lo[0] + rng.integers(0, 3) * g
        lo = np.array([x0, base_hi[1], 0.0])
        hi = np.array([x0 + rng.integers(1, 3) * g, base_hi[1] + rng.integers(1, 3) * g,
                       rng.integers(1, 4) * g])
        boxes.append((lo, hi))
    parts = [trimesh.creation.box(bounds=np.array([lo, hi])) for lo, hi in boxes]
    mesh = trimesh.boolean.union(parts, engine="manifold")
    return mesh, boxes


@pytest.mark.parametrize("seed", [0] + [pytest.param(k, marks=pytest.mark.slow)
                                     for k in range(1, 5)])
def test_non_convex_obstacles_match_the_grid_and_fcl(seed):
    """A non-convex obstacle (boxes joined into one mesh: an L, a T, a U) on a
    floor, with a box body: its C-obstacle, cut into one convex piece per
    triangle, has exactly the grid decomposition's manifolds (the boxes as one
    obstacle), and every sample touches exactly its obstacles in python-fcl
    (the raw mesh as a BVH)."""
    fcl = pytest.importorskip("fcl")
    pytest.importorskip("manifold3d")
    rng = np.random.default_rng(900 + seed)
    g = 0.01
    mesh, parts = _box_union_obstacle(rng, g)
    doc = spatial_doc([{"name": "floor", "box": {"center": [0.0, 0.0, -0.01],
                                                  "size": [0.2, 0.2, 0.02]}},
                       {"name": "bracket", "vertices": mesh.vertices.round(9).tolist(),
                        "faces": mesh.faces.tolist()}], 0.0)
    doc["moving"] = {"shape": "box", "size": [float(rng.integers(1, 3) * g), 0.01, 0.01]}
    world = fg.load_world(doc)
    flat = len(mesh.facets) + len(mesh.faces) - sum(len(f) for f in mesh.facets)  # trimesh's
    assert flat <= world.kind.decomposed(world)["bracket"] < len(mesh.faces)   # convex patches
    half = np.ptp(world.moving.vertices, axis=0) / 2
    floor = world.obstacles[0]
    boxes = [((floor.vertices.min(0) - half).round(12), (floor.vertices.max(0) + half).round(12))]
    boxes += [((lo - half).round(12), (hi + half).round(12)) for lo, hi in parts]
    want = sorted((d, sorted(lab)) for d, lab in _grid_manifolds(boxes, [0] + [1] * len(parts)))
    cs = fg.compute_cspace(world)
    got = sorted((m.dimension, sorted(_c_planes(m.contacts))) for m in cs.manifolds
                 if not m.is_free)
    assert got == want
    tol = 1e-7 * world.scale
    bvh = fcl.BVHModel()
    bvh.beginModel(len(mesh.vertices), len(mesh.faces))
    bvh.addSubModel(np.asarray(mesh.vertices, float), np.asarray(mesh.faces, np.int32))
    bvh.endModel()
    obstacles = [_fcl_box(fcl, np.ptp(floor.vertices, axis=0), floor.vertices.mean(axis=0)),
                 fcl.CollisionObject(bvh, fcl.Transform())]

    def body(X, kind):
        return _fcl_box(fcl, 2 * half - 2 * tol, X), _fcl_box(fcl, 2 * half + 2 * tol, X), tol

    assert check_samples(fcl, world, cs, obstacles, body) > 50


def test_a_dented_obstacle_is_decomposed_and_says_so(tmp_path, capsys):
    """A cube with a dent, under a translating box: ``cspace`` names the
    obstacle it split and into how many convex pieces, in its line and in the
    document's summary."""
    dent = [[-0.01, -0.01, -0.01], [-0.01, -0.01, 0.01], [-0.01, 0.01, -0.01],
            [-0.01, 0.01, 0.01], [0.01, -0.01, -0.01], [0.01, -0.01, 0.01],
            [0.01, 0.01, -0.01], [0.0, 0.0, 0.004]]            # the top corner pushed in
    faces = [[0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5], [0, 4, 5], [0, 5, 1], [2, 3, 7],
             [2, 7, 6], [0, 2, 6], [0, 6, 4], [1, 5, 7], [1, 7, 3]]
    doc = spatial_doc([{"name": "dented", "vertices": dent, "faces": faces}], 0.0)
    doc["moving"] = {"shape": "box", "size": [0.006, 0.006, 0.006]}
    doc["start"]["pose"] = [0.0, 0.0, 0.03]
    path = tmp_path / "dented.json"
    path.write_text(json.dumps(doc))
    out = tmp_path / "cs.json"
    assert main(["cspace", str(path), "-o", str(out)]) == 0
    line = capsys.readouterr().err
    # three flat square sides one piece each, the six triangles round the dent one each
    assert "obstacle 'dented' is not convex: its C-obstacle is 9 convex pieces" in line
    assert json.loads(out.read_text())["summary"]["decomposed"] == {"dented": 9}


@pytest.mark.slow
def test_a_box_pushed_into_a_u_channel_end_to_end(tmp_path):
    """A non-convex obstacle through every verb: a box lowered into a U channel
    (one mesh) and pushed against its right wall; compile, simulate (native and
    MuJoCo evaluate) and observe run, and the observer ends on the true node,
    against the channel's wall and floor."""
    pytest.importorskip("manifold3d")
    import trimesh
    parts = [trimesh.creation.box(bounds=np.array(b)) for b in (
        [[-0.03, -0.03, 0.0], [0.03, 0.03, 0.01]], [[-0.03, -0.03, 0.0], [-0.015, 0.03, 0.03]],
        [[0.015, -0.03, 0.0], [0.03, 0.03, 0.03]])]
    U = trimesh.boolean.union(parts, engine="manifold")
    doc = spatial_doc([{"name": "table", "box": {"center": [0, 0, -0.01], "size": [0.2, 0.2, 0.02]}},
                       {"name": "channel", "vertices": U.vertices.round(9).tolist(),
                        "faces": U.faces.tolist()}], 0.0)
    doc["moving"] = {"shape": "box", "size": [0.02, 0.02, 0.01]}
    doc["start"] = {"pose": [0.002, 0.0, 0.03], "sigma": [0.002, 0.002, 0.001]}
    doc["actions"] = [{"name": "down", "force": [0.0, 0.0, -1.0]},
                      {"name": "right", "force": [0.5, 0.0, -1.0]}]
    w, g = tmp_path / "channel.json", tmp_path / "g.json"
    w.write_text(json.dumps(doc))
    assert main(["compile", str(w), "--rollouts", "10", "-o", str(g), "--quiet"]) == 0
    graph = json.loads(g.read_text())
    # one convex piece per convex patch of a flat face: no more than its
    # triangles, no fewer than its flat faces (trimesh's facets and lone triangles)
    flat_faces = len(U.facets) + len(U.faces) - sum(len(f) for f in U.facets)
    assert set(graph["compiler"]["decomposed"]) == {"channel"}
    assert flat_faces <= graph["compiler"]["decomposed"]["channel"] <= len(U.faces)
    trace, out = tmp_path / "t.csv", tmp_path / "o.csv"
    assert main(["simulate", str(w), "--action", "right", "--graph", str(g), "--seed", "1",
                 "-o", str(trace), "--quiet"]) == 0
    assert main(["observe", str(g), str(trace), "-o", str(out), "--quiet"]) == 0
    import csv
    truth = list(csv.DictReader(trace.open()))
    final = list(csv.DictReader(out.open()))[-1]["map"]
    assert final == truth[-1]["label"]
    nodes = {n["id"]: n for n in graph["nodes"]}
    touched = {(c["obstacle"], c["type"]) for c in nodes[final]["contacts"]}
    assert {o for o, _ in touched} == {1}                 # on the channel's floor, at its wall
    report = tmp_path / "e.json"
    assert main(["evaluate", str(g), "--trials", "1", "--engine", "mujoco", "-o", str(report),
                 "--quiet"]) == 0
    assert json.loads(report.read_text())["samples"] > 100


def test_free_space_field_is_exact_where_it_matters():
    """The flood fill's field: the exact distance to the union of the
    square peg's C-obstacles wherever it is at most ``reach`` (against every
    triangle, by brute force), above ``reach`` elsewhere, -1 inside."""
    from featuregraph.geometry.mesh3d import closest_on_triangles
    from featuregraph.geometry.polyunion import _field, _Polytope
    world = fg.load_world("square-peg")
    polys = [_Polytope.of(co) for co in world.kind.c_obstacles(world)]
    X = np.random.default_rng(3).uniform(-0.07, 0.07, (4000, 3))
    reach = 0.004
    got = _field(polys)(X, reach)
    tri = [np.vstack([P.vertices[P.triangles[:, k]] for P in polys]) for k in range(3)]
    d = closest_on_triangles(X, *tri)[0].min(axis=1)
    inside = np.any([np.all(X @ P.normals.T - P.offsets < 0, axis=1) for P in polys], axis=0)
    want = np.where(inside, -1.0, d)
    close = want <= reach
    assert np.allclose(got[close], want[close], atol=1e-15)
    assert np.all(got[~close] > reach)
    assert 100 < close.sum() < len(X) - 100 and inside.sum() > 100


def test_parallel_faces_hold_every_vertex_on_the_face():
    """Flat on the table: the manifold holds the cube's four bottom vertices on
    the table's top and the table's four top corners on the cube's bottom, one
    constraint plane z = 0.01 in the graph's model."""
    world = fg.load_world("box-corner")
    cs = fg.compute_cspace(world)
    flat = next(m for m in cs.manifolds if m.dimension == 2 and
                {c.obstacle for c in m.contacts} == {0} and
                all(c.to_json().get("normal", [0, 0, 0])[2] > 0.5 or
                    c.to_json().get("moving_normal", [0, 0, 0])[2] < -0.5 for c in m.contacts))
    kinds = sorted(c.type for c in flat.contacts)
    assert kinds == ["face-vertex"] * 4 + ["vertex-face"] * 4
    bottom = {c.moving for c in flat.contacts if c.type == "vertex-face"}
    assert {int(i) for i in np.flatnonzero(world.moving.vertices[:, 2] < 0)} == bottom
    from featuregraph.compiler.models import ConstraintBuilder
    model = ConstraintBuilder(world).build(flat)
    assert model["constraints"] == 1
    (comp,) = model["components"]
    assert comp["normal"] == [0.0, 0.0, 1.0] and comp["offset"] == pytest.approx(0.01)


@pytest.mark.slow
def test_box_corner_guarded_moves_end_to_end(tmp_path):
    """compile -> simulate -> observe on the cube's guarded move of Fig 9.5's
    single command (down onto the table, along it to the wall, along the wall
    into the corner): at least 95 % of the samples on the true node, ending in
    the corner against all three obstacles."""
    g = tmp_path / "g.json"
    assert main(["compile", "box-corner", "--rollouts", "10", "-o", str(g), "--quiet"]) == 0
    doc = json.loads(g.read_text())
    assert doc["world"]["moving"]["shape"] == "box"
    trace = tmp_path / "t.csv"
    assert main(["simulate", "box-corner", "--action", "combined", "--graph", str(g),
                 "--seed", "3", "-o", str(trace), "--quiet"]) == 0
    out = tmp_path / "o.csv"
    assert main(["observe", str(g), str(trace), "-o", str(out), "--quiet"]) == 0
    import csv
    rows_t = list(csv.DictReader(trace.open()))
    rows_o = list(csv.DictReader(out.open()))
    truth = {round(float(r["t"]), 6): r["label"] for r in rows_t}
    hits = [truth.get(round(float(r["t"]), 6)) == r["map"] for r in rows_o]
    assert np.mean(hits) >= 0.95
    final = rows_o[-1]["map"]
    assert final == truth[round(float(rows_o[-1]["t"]), 6)]
    nodes = {n["id"]: n for n in doc["nodes"]}
    assert {c["obstacle"] for c in nodes[final]["contacts"]} == {0, 1, 2}   # the corner
