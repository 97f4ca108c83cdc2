"""The spatial quasi-static generalized damper (thesis eq. 4.33-4.36, 4.46) against
analytic Coulomb sliding and sticking on a plane and along an edge, python-fcl
distances, the sticking probability of a cone of commands, and the guarded
moves of the corner task (Figs 9.4, 9.5)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from featuregraph.compiler.graph import build_graph_document
from featuregraph.geometry.cspace import compute_cspace
from featuregraph.geometry.formats import validate_document
from featuregraph.geometry.world import load_world, world_from_dict
from featuregraph.projection.damper import (RolloutSample, nominal_sample, run_simulation,
                                            sample_rollout)
from featuregraph.projection.forward import ForwardProjection
from featuregraph.projection.labels import SpatialLabeller
from featuregraph.projection.quasistatic import REST_GAP, QuasiStaticSimulation
from featuregraph.worlds import bundled_world_paths

B = 20.0
R = 0.005


def table_world(mu, force, cone=0.0, wall=False, start_z=R + 0.002):
    """A sphere above a 2 m table (top z = 0); optionally a wall whose face is y = -0.1."""
    obstacles = [{"name": "table", "box": {"center": [0, 0, -0.05], "size": [2, 2, 0.1]}}]
    if wall:
        obstacles.append({"name": "wall", "box": {"center": [0, -0.15, 0.05],
                                                   "size": [2, 0.1, 0.1]}})
    doc = {"format": "featuregraph.world", "version": 1, "name": "t", "dimension": 3,
           "moving": {"shape": "sphere", "radius": R}, "obstacles": obstacles,
           "start": {"pose": [0.0, -0.1 + R + 1e-3 if wall else 0.0, start_z],
                     "sigma": [0.0, 0.0, 0.0]},
           "friction": mu,
           "controller": {"type": "generalized-damper", "damping": [B, B, B],
                          "cone_half_angle_deg": cone},
           "actions": [{"name": "push", "force": list(map(float, force))}],
           "sensor": {"rate_hz": 1000, "force_sigma": 0.01, "position_sigma": 1e-5}}
    return world_from_dict(doc)


@pytest.mark.parametrize("mu,angle", [(0.5, 20), (0.2, 45), (0.3, 10), (0.8, 30)])
def test_sliding_on_a_plane_matches_coulomb_damper(mu, angle):
    a = math.radians(angle)
    F = 0.2
    world = table_world(mu, [F * math.cos(a), 0.0, -F * math.sin(a)])
    sim = QuasiStaticSimulation(world, nominal_sample(world, "push"))
    out = run_simulation(sim, 3.0)
    ft, fn = F * math.cos(a), F * math.sin(a)
    assert sim.velocity()[0] == pytest.approx(max(0.0, ft - mu * fn) / B, rel=1e-9)
    assert abs(sim.velocity()[1]) < 1e-15 and abs(sim.velocity()[2]) < 1e-12
    # it stays on the C-space plane z = r, resting one rest gap above it
    late = out["poses"][-5:]
    assert np.all(np.abs(late[:, 2] - R - REST_GAP * world.scale) < 1e-12)
    f = sim.contact_force()
    assert f[2] == pytest.approx(fn, rel=1e-9)
    assert f[0] == pytest.approx(-mu * fn, rel=1e-9)
    assert not out["stuck"]


def test_sticks_inside_the_friction_cone():
    a = math.radians(70)                    # tan 70 > 1 / 0.5
    world = table_world(0.5, [0.2 * math.cos(a), 0.0, -0.2 * math.sin(a)])
    sim = QuasiStaticSimulation(world, nominal_sample(world, "push"))
    out = run_simulation(sim, 5.0)
    assert out["stuck"]
    assert np.linalg.norm(sim.velocity()) < 1e-15
    # at rest the contact force balances the command exactly
    np.testing.assert_allclose(sim.contact_force(), -np.asarray(world.actions["push"]),
                               atol=1e-12)


@pytest.mark.parametrize("f", [(0.1, -0.05, -0.2), (0.2, -0.1, -0.1), (0.03, -0.1, -0.2)])
def test_sliding_along_an_edge_of_two_contacts(f):
    mu = 0.2
    world = table_world(mu, f, wall=True)
    sim = QuasiStaticSimulation(world, nominal_sample(world, "push"))
    run_simulation(sim, 4.0)
    expect = max(0.0, f[0] - mu * (abs(f[1]) + abs(f[2]))) / B
    v = sim.velocity()
    assert v[0] == pytest.approx(expect, rel=1e-9, abs=1e-15)
    assert abs(v[1]) < 1e-12 and abs(v[2]) < 1e-12
    gap = REST_GAP * world.scale
    x = sim.pose()
    assert x[2] == pytest.approx(R + gap, abs=1e-12)
    assert x[1] == pytest.approx(-0.1 + R + gap, abs=1e-12)


def test_rest_in_the_corner_against_fcl_distances():
    fcl = pytest.importorskip("fcl")
    world = load_world(bundled_world_paths()["guarded-corner"])
    sim = QuasiStaticSimulation(world, nominal_sample(world, "combined"))
    out = run_simulation(sim, 60.0)
    assert out["stuck"]
    x = sim.pose()
    sphere = fcl.CollisionObject(fcl.Sphere(world.moving.radius),
                                 fcl.Transform(np.eye(3), x))
    gap = REST_GAP * world.scale
    dists = []
    for ob in world.obstacles:
        c = (ob.vertices.max(0) + ob.vertices.min(0)) / 2
        box = fcl.CollisionObject(fcl.Box(*(ob.vertices.max(0) - ob.vertices.min(0))),
                                  fcl.Transform(np.eye(3), c))
        res = fcl.CollisionResult()
        assert fcl.collide(sphere, box, fcl.CollisionRequest(), res) == 0
        dists.append(fcl.distance(sphere, box, fcl.DistanceRequest(), fcl.DistanceResult()))
    # all three surfaces touch, each one rest gap away
    np.testing.assert_allclose(dists, gap, atol=1e-9)


def _stick_fraction(beta, alpha, mu, n=2000):
    """Fraction of a cone of commands (uniform on the cap, half-angle alpha, axis
    beta from the inward normal) inside the friction cone, by quadrature."""
    # points of the cap: polar angle t from the axis (cos t uniform), azimuth p
    c = np.linspace(math.cos(alpha), 1.0, n + 1)
    c = 0.5 * (c[1:] + c[:-1])
    p = (np.arange(n) + 0.5) * 2 * math.pi / n
    C, P = np.meshgrid(c, p, indexing="ij")
    S = np.sqrt(1 - C * C)
    # axis tilted by beta about y from -z: the angle of each direction from -z
    d = np.stack([S * np.cos(P), S * np.sin(P), C], -1)          # about the axis
    cb, sb = math.cos(beta), math.sin(beta)
    along = d[..., 2] * cb - d[..., 0] * sb                        # component along -z
    return float(np.mean(np.arccos(np.clip(along, -1, 1)) < math.atan(mu)))


def test_cone_of_commands_sticks_at_the_predicted_rate():
    mu, beta, alpha = 0.3, math.radians(15), math.radians(10)
    F = 0.2
    world = table_world(mu, [F * math.sin(beta), 0.0, -F * math.cos(beta)],
                        cone=math.degrees(alpha), start_z=R + REST_GAP * 2.0)
    n = 400
    root = np.random.SeedSequence(7).spawn(n)
    stuck = 0
    for s in root:
        sim = QuasiStaticSimulation(world, sample_rollout(world, "push", s))
        for _ in range(3):
            sim.step()
        stuck += np.linalg.norm(sim.velocity()) < 1e-12
    p = _stick_fraction(beta, alpha, mu)
    assert 0.2 < p < 0.8                    # the test means something
    assert abs(stuck / n - p) < 4 * math.sqrt(p * (1 - p) / n)


def test_cone_direction_3d_is_uniform_on_the_cap():
    from featuregraph.projection.damper import cone_direction_3d
    rng = np.random.default_rng(3)
    axis = np.array([0.3, -0.2, -1.0])
    half = 12.0
    ang = []
    for _ in range(4000):
        f = cone_direction_3d(axis, half, rng.random(), rng.random())
        assert np.linalg.norm(f) == pytest.approx(np.linalg.norm(axis), rel=1e-12)
        ang.append(math.acos(np.clip(f @ axis / (axis @ axis), -1, 1)))
    ang = np.array(ang)
    assert ang.max() <= math.radians(half) + 1e-12
    # cos of the polar angle is uniform on [cos a, 1]: its mean is the midpoint
    mid = (1 + math.cos(math.radians(half))) / 2
    sd = (1 - math.cos(math.radians(half))) / math.sqrt(12) / math.sqrt(len(ang))
    assert abs(np.cos(ang).mean() - mid) < 4 * sd


@pytest.fixture(scope="module")
def corner(corner_graph):
    return corner_graph


def _manifold(cs, normals):
    """The manifold whose contacts are the faces with these outward normals."""
    want = sorted(tuple(n) for n in normals)
    for m in cs.manifolds:
        got = sorted(tuple(round(float(v), 9) for v in c.normal) for c in m.contacts
                     if c.type == "face")
        if len(got) == len(m.contacts) == len(want) and got == want:
            return m.id
    raise AssertionError(f"no manifold with faces {want}")


def _reach(doc, action, source):
    """Nodes reachable from ``source`` along the action's edges, and where it rests."""
    out = {}
    for e in doc["edges"]:
        if e["kind"] == "action" and e["action"] == action:
            out.setdefault(e["source"], set()).add(e["target"])
    seen, stack = {source}, [source]
    while stack:
        for t in out.get(stack.pop(), ()):
            if t not in seen:
                seen.add(t)
                stack.append(t)
    return seen


def test_three_guarded_moves_reach_the_corner(corner):
    world, cs, doc = corner
    validate_document(doc, "graph", "(test)")
    table = _manifold(cs, [(0, 0, 1)])
    yz = [m.id for m in cs.manifolds if sorted(c.key for c in m.contacts) ==
          sorted(["F0.10", "F1.6"])]
    corner_id = _manifold(cs, [(0, 0, 1), (0, 1, 0), (-1, 0, 0)])
    stuck = doc["stuck"]
    # 1: down from the start comes to rest on the table, always
    assert doc["start_per_action"]["down"] == {"free#0|f": 1.0}
    assert f"{table}|f" in _reach(doc, "down", "free#0|f")
    assert stuck["down"][f"{table}|f"] == 1.0
    # 2: to the wall from the table (chained from down's rests) rests at the wall
    reach2 = _reach(doc, "to-wall", f"{table}|f")
    at_wall = [f"{m}|f" for m in yz if f"{m}|f" in reach2]
    assert at_wall and all(stuck["to-wall"].get(n) == 1.0 for n in at_wall)
    # 3: to the corner from the wall reaches the three-contact corner and stays
    reach3 = set().union(*(_reach(doc, "to-corner", n) for n in at_wall))
    assert f"{corner_id}|f" in reach3
    assert stuck["to-corner"][f"{corner_id}|f"] == 1.0
    # the same command straight from the start stops at the other wall instead
    direct = _reach(doc, "to-corner", "free#0|f")
    assert f"{corner_id}|f" not in direct


def test_three_guarded_moves_in_one_simulated_world():
    world = load_world(bundled_world_paths()["guarded-corner"])
    cs = compute_cspace(world)
    lab = SpatialLabeller(world, cs.manifolds, 1e-4 * world.scale)
    sample = nominal_sample(world, "down")
    labels = []
    for action in ("down", "to-wall", "to-corner"):
        sample = RolloutSample(sample.start, sample.obstacle_offsets,
                               np.asarray(world.actions[action], float))
        sim = QuasiStaticSimulation(world, sample, features=lab.feats)
        assert run_simulation(sim, 60.0)["stuck"]
        labels.append(lab.label(sim.label_obstacles, sim.pose()))
        sample = RolloutSample(sim.pose(), sample.obstacle_offsets, sample.force)
    assert labels == ["F0.10", _manifold(cs, [(0, 0, 1), (0, 1, 0)]),
                      _manifold(cs, [(0, 0, 1), (0, 1, 0), (-1, 0, 0)])]


def test_spatial_labeller_finds_each_manifold_at_its_own_points():
    world = load_world(bundled_world_paths()["guarded-corner"])
    cs = compute_cspace(world)
    lab = SpatialLabeller(world, cs.manifolds, 1e-6 * world.scale)
    zero = np.zeros((len(world.obstacles), 3))
    checked = 0
    for m in cs.manifolds:
        if not m.contacts:
            continue
        g = m.geometry
        pts = [g["point"]] if "point" in g else \
            (g.get("points") or [g["representative_point"]])
        p = np.asarray(pts[len(pts) // 2], float)
        assert lab.label(zero, p) == m.id, m.id
        checked += 1
    assert checked == sum(1 for m in cs.manifolds if m.contacts)


def test_spatial_compile_is_deterministic_whatever_the_workers(tmp_path):
    from featuregraph.compiler.cli import main
    a, b = tmp_path / "a.json", tmp_path / "b.json"
    for out, w in ((a, "1"), (b, "2")):
        assert main(["compile", "wedge-ramp", "-o", str(out), "--quiet", "--workers", w,
                     "--rollouts", "6", "--seed", "3", "--chain", "2"]) == 0
    assert a.read_bytes() == b.read_bytes()
    assert any(e["kind"] == "action" for e in __import__("json").loads(a.read_text())["edges"])


def _damper_qp(v_d, b, N, c):
    """The velocity nearest ``v_d`` in the damper's metric with ``N v >= -c``,
    by trying every active set (a few contacts): the equality-constrained
    minimum of each set, kept where it is feasible with multipliers >= 0."""
    import itertools
    k = len(N)
    for size in range(k + 1):
        for S in itertools.combinations(range(k), size):
            S = list(S)
            if S:
                A = N[S]
                lam = np.linalg.solve(A @ (A / b).T, -c[S] - A @ v_d)
                v = v_d + (A.T @ lam) / b
            else:
                lam, v = np.zeros(0), v_d
            if np.all(lam >= -1e-12) and np.all(N @ v + c >= -1e-12):
                return v
    raise AssertionError("no active set")


@pytest.mark.parametrize("seed", range(6))
def test_frictionless_pgs_is_the_damper_qp_solution(seed):
    """Without friction a step's velocity minimises the damper's power
    ``(v - v_d)' B (v - v_d)`` over the velocities that approach no contact
    faster than allowed (``n_i . v >= -c_i``): the KKT point of that
    quadratic programme found by trying every active set, and the
    multipliers' conditions on the forces found."""
    from featuregraph.projection.pgs import pgs_velocity
    rng = np.random.default_rng(seed)
    k = int(rng.integers(1, 6))
    N = rng.normal(size=(k, 3))
    N[:, 2] = np.abs(N[:, 2]) + 0.5                       # all facing up: a feasible cone
    N /= np.linalg.norm(N, axis=1)[:, None]
    c = rng.uniform(0.0, 0.05, k)
    b = rng.uniform(5.0, 40.0, 3)
    v_d = rng.normal(size=3) / b + np.array([0, 0, -0.2])
    v, lam, ft = pgs_velocity(v_d, 1 / b, N, c, np.zeros(k), np.zeros((k, 3)), 0.0,
                              1e-15, 20000)
    assert np.allclose(v, _damper_qp(v_d, b, N, c), atol=1e-9)
    assert np.all(N @ v + c >= -1e-9) and np.all(lam >= 0)
    assert np.allclose(b * (v - v_d), N.T @ lam, atol=1e-9)          # eq. 4.36
    assert np.all(np.abs(lam * (N @ v + c)) < 1e-9) and not ft.any()


@pytest.mark.parametrize("seed,lateral", [(s, 1.0) for s in range(6)] +
                         [(s, 0.02) for s in range(6)])
def test_pgs_forces_obey_coulomb(seed, lateral):
    """With friction, the forces found satisfy what Coulomb's law asks of
    them (eq. 4.46): the body slides exactly when the push leaves its
    friction cone (a light sideways push sticks on three of the tilted
    faces); each friction force tangent to its contact and within
    ``mu`` of the normal force; a contact that slides has friction at the
    cone's edge, opposing its sliding velocity; no contact is approached too
    fast; and the velocity is the damper's under the push and the forces."""
    from featuregraph.projection.pgs import pgs_velocity
    rng = np.random.default_rng(100 + seed)
    mu = float(rng.uniform(0.1, 0.8))
    n = np.array([0.0, 0.0, 1.0]) + 0.3 * rng.normal(size=3)
    N = (n / np.linalg.norm(n))[None]
    b = np.full(3, rng.uniform(5.0, 40.0))      # isotropic (the sweep's friction
    F = np.array([*(lateral * rng.normal(size=2)), -1.0])  # is Coulomb's in that case)
    v_d = F / b
    v, lam, ft = pgs_velocity(v_d, 1 / b, N, np.zeros(1), np.zeros(1), np.zeros((1, 3)), mu,
                              1e-15, 20000)
    # sliding or sticking as the push's own cone says: tangential against mu normal
    push_n = -float(F @ N[0])
    push_t = float(np.linalg.norm(F + push_n * N[0]))
    assert (np.linalg.norm(v) > 1e-9) == (push_t > mu * push_n)
    assert lam[0] > 0 and abs(N[0] @ v) < 1e-12
    assert abs(ft[0] @ N[0]) < 1e-12 and np.linalg.norm(ft[0]) <= mu * lam[0] * (1 + 1e-9)
    assert np.allclose(b * (v - v_d), N[0] * lam[0] + ft[0], atol=1e-12)
    if np.linalg.norm(v) > 1e-9:                              # sliding
        assert np.linalg.norm(ft[0]) == pytest.approx(mu * lam[0], rel=1e-9)
        assert ft[0] @ v / (np.linalg.norm(ft[0]) * np.linalg.norm(v)) == pytest.approx(-1, abs=1e-6)


def test_near_triangles_agree_with_brute_force_distances():
    """The compiled search gives the gaps of dense samples of each triangle
    (brute force over barycentric points, to their spacing), numpy's regions
    (:func:`closest_on_triangles`), normals of unit length pointing from the
    closest point to the body, and only the triangles within the band."""
    from featuregraph.geometry.mesh3d import closest_on_triangles
    from featuregraph.projection.nearest import near_triangles
    rng = np.random.default_rng(7)
    A, B, C = (rng.uniform(-1, 1, (40, 3)) for _ in range(3))
    n = np.cross(B - A, C - A)
    n /= np.linalg.norm(n, axis=1)[:, None]
    u, v = np.meshgrid(np.linspace(0, 1, 201), np.linspace(0, 1, 201))
    keep = u + v <= 1
    u, v = u[keep], v[keep]
    for x in rng.uniform(-1.5, 1.5, (25, 3)):
        tris, region, gap, normal, gmin = near_triangles(x, A, B, C, n, np.arange(40), 0.1,
                                                         0.8, 1e-12)
        d, reg = closest_on_triangles(x[None], A, B, C)
        assert gmin == pytest.approx(d.min() - 0.1, abs=1e-14)
        assert tris.tolist() == np.flatnonzero(d[0] - 0.1 < 0.8).tolist()
        assert region.tolist() == reg[0, tris].tolist()
        for t, g, m in zip(tris, gap, normal):
            P = A[t] + u[:, None] * (B[t] - A[t]) + v[:, None] * (C[t] - A[t])
            dist = np.linalg.norm(P - x, axis=1)
            assert g + 0.1 == pytest.approx(dist.min(), abs=0.02)
            assert np.linalg.norm(m) == pytest.approx(1.0)
            q = x - (g + 0.1) * m                                # the closest point
            assert np.linalg.norm(P - q, axis=1).min() < 0.02


@pytest.mark.parametrize("name", ["guarded-corner", "square-peg", "wedge-ramp"])
def test_feature_table_names_what_feature_contact_names(name):
    """The numbered table of every triangle's region features gives the key
    :func:`feature_contact` gives, for every triangle and region (the point
    world of a polyhedron's C-obstacles for the square peg)."""
    from featuregraph.geometry.spatial import feature_contact, spatial_features
    world = load_world(bundled_world_paths()[name])
    feats = (world.kind.point_features(world) if hasattr(world.kind, "point_features")
             else spatial_features(world))
    ids, keys = feats.feature_table()
    assert keys == sorted(set(keys))
    assert [[keys[i] for i in row] for row in ids] == \
        [[feature_contact(feats, t, r).key for r in range(7)] for t in range(len(ids))]


def test_a_kernel_imported_under_another_name_leaves_the_cache_usable(tmp_path):
    """numba's disk cache records the module name a kernel was compiled under;
    ``pytest --doctest-modules`` from the source tree imports ``pgs.py`` as
    another module, whose cached entries then failed to load in the package
    (``ModuleNotFoundError: No module named 'main'``).  Such an import compiles
    without the cache, and the package's next process still runs."""
    import subprocess
    import sys
    import featuregraph.projection.pgs as pgs
    call = ("print(m.pgs_velocity(np.array([1.0, 0, -1]), np.ones(3), np.array([[0, 0, 1.0]]),"
            " np.zeros(1), np.zeros(1), np.zeros((1, 3)), 0.5, 1e-12, 200)[0][0])\n")
    folder = str(__import__("pathlib").Path(pgs.__file__).parent)
    alias = ("import sys, types, numpy as np\n"
             "pkg = types.ModuleType('elsewhere'); pkg.__path__ = [" + repr(folder) + "]\n"
             "sys.modules['elsewhere'] = pkg\n"
             "import elsewhere.pgs as m\n" + call)
    own = "import numpy as np\nimport featuregraph.projection.pgs as m\n" + call
    for code in (alias, own):
        out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                             cwd=tmp_path, timeout=300)
        assert out.returncode == 0, out.stderr[-2000:]
        assert float(out.stdout.split()[-1]) == pytest.approx(0.5)
