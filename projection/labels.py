"""Labelling a rollout's poses with the manifolds of the nominal C-space.

The *contact set* at a pose is found from the rollout's own (perturbed)
obstacles: an edge touches when the body is within ``tol`` of it with the foot
inside the edge, a corner when it is within ``tol`` inside its normal cone (a
moving vertex on an obstacle edge, or an obstacle corner on a moving edge, for
polygons); the manifold is the nominal one with exactly that contact set (the
nearest piece when a set has several), else the nearest contact manifold.
:class:`Labeller` does the plane, :class:`SpatialLabeller` space.
"""

from __future__ import annotations

import math

import numpy as np
import shapely


__all__ = ["PolyhedralLabeller", "Labeller", "SpatialLabeller", "labelled_steps"]


def labelled_steps(steps, sim, labeller, first=8, most=64):
    """The steps of a rollout with their contact data, labelled in blocks.

    ``steps`` is the rollout's :func:`~featuregraph.projection.damper.trajectory`
    (``(k, t, pose, speed, at_rest)`` tuples, stepping ``sim`` as it goes).
    Each is yielded with three more items: whether ``sim`` reported a contact
    after it, whether the body had escaped (out of every obstacle's reach, so
    never in contact), and the contact keys at its pose (``labeller.touching``;
    computed for the first step and every step in contact, else None).  The
    keys of a block of steps are computed at once (vectorised over the block,
    the same numbers as one pose at a time); blocks grow from ``first`` to
    ``most`` steps and end early at an escape, so a consumer that stops
    early has stepped the simulation at most one block ahead.

    Examples
    --------
    >>> import featuregraph as fg
    >>> from featuregraph.projection.damper import DamperSimulation, nominal_sample, trajectory
    >>> world = fg.load_world("point-hole")
    >>> lab = Labeller(world, fg.compute_cspace(world).manifolds, 1e-3)
    >>> sim = DamperSimulation(world, nominal_sample(world, "down"))
    >>> out = list(labelled_steps(trajectory(sim, 1.0), sim, lab))
    >>> k, t, pose, speed, at_rest, contact, escaped, keys = out[-1]
    >>> at_rest, contact, sorted(keys)                   # resting on the block's top
    (True, True, ['E0.0.6'])
    """
    size = int(first)
    block = []
    it = iter(steps)
    while True:
        block.clear()
        for item in it:
            contact = sim.in_contact()
            escaped = not contact and sim.escaped()
            block.append((item, contact, escaped))
            if len(block) >= size or escaped:
                break
        if not block:
            return
        want = [j for j, (item, contact, _) in enumerate(block) if contact or item[0] == 0]
        keys = [None] * len(block)
        if want:
            found = labeller.touching_many(sim.label_obstacles,
                                           [block[j][0][2] for j in want])
            for j, kset in zip(want, found):
                keys[j] = kset
        for (item, contact, escaped), kset in zip(block, keys):
            yield (*item, contact, escaped, kset)
        size = min(2 * size, int(most))


class Labeller:
    """Map a pose of a rollout to a manifold id of the nominal C-space.

    Examples
    --------
    >>> import numpy as np, featuregraph as fg
    >>> world = fg.load_world("point-hole")
    >>> cs = fg.compute_cspace(world)
    >>> lab = Labeller(world, cs.manifolds, world.tol.label)
    >>> rings = [ob.rings for ob in world.obstacles]
    >>> lab.label(rings, np.array([0.0, -0.01])), lab.label(rings, np.array([0.02, 0.0]))
    ('E0.0.4', 'E0.0.2')
    """

    def __init__(self, world, manifolds, tol):
        self.world = world
        self.tol = tol
        self.vertex_tol = None
        #: a polygon's largest *separation* still labelled a contact (``tol`` is
        #: then the largest penetration: a damper body pressed into a contact
        #: sinks about a step of commanded motion, but a gap that size is free
        #: space - in a 0.2 mm clearance it is the whole clearance); None: ``tol``
        self.gap_tol = None
        self.by_set = {}
        for m in manifolds:
            self.by_set.setdefault(frozenset(m.contact_keys), []).append(m)
        self.free_bounded = [(m.id, shapely.Polygon(m.geometry["polygon"][0],
                                                    m.geometry["polygon"][1:]))
                             for m in manifolds if m.is_free and m.geometry.get("bounded")
                             and "polygon" in m.geometry]
        self.free_default = next(m.id for m in manifolds if m.is_free)
        osig = np.zeros(3) if world.obstacle_sigma is None else np.asarray(world.obstacle_sigma)
        self.free_reach = 5.0 * (float(np.hypot(osig[0], osig[1])) +
                                 float(osig[2]) * world.scale) + world.tol.margin
        self.contact = [m for m in manifolds if m.contacts]
        self._boxes = {}
        # a polygon body's vertex order (rotation keeps it): the sign that turns
        # (dy, -dx) of its edges into outward normals
        self.outline = world.kind.outline(world)
        self._body_sign = 1.0
        if self.outline.vertices is not None:
            b = np.asarray(self.outline.vertices, float)
            area2 = float(np.sum(b[:, 0] * np.roll(b[:, 1], -1) - np.roll(b[:, 0], -1) * b[:, 1]))
            self._body_sign = 1.0 if area2 > 0 else -1.0

    def _tables(self, rings):
        """Per-rollout arrays of the obstacles' edges and convex corners."""
        # identity, holding the rings so their id cannot be reused by a later rollout
        if getattr(self, "_cache_rings", None) is rings:
            return self._cache
        A, D, N, ekeys, V, D0, D1, vkeys, vedges = [], [], [], [], [], [], [], [], []
        for i, orings in enumerate(rings):
            for k, ring in enumerate(orings):
                ring = np.asarray(ring, float)
                left = shapely.LinearRing(ring).is_ccw == (k == 0)
                sgn = 1.0 if left else -1.0
                d = np.roll(ring, -1, axis=0) - ring
                L = np.linalg.norm(d, axis=1)
                nrm = sgn * np.stack([d[:, 1], -d[:, 0]], 1) / L[:, None]
                dprev = np.roll(d, 1, axis=0)
                turn = sgn * (dprev[:, 0] * d[:, 1] - dprev[:, 1] * d[:, 0])
                A.append(ring)
                D.append(d)
                N.append(nrm)
                ekeys += [f"E{i}.{k}.{j}" for j in range(len(ring))]
                conv = turn > 0
                V.append(ring[conv])
                D0.append(dprev[conv])
                D1.append(d[conv])
                vkeys += [f"V{i}.{k}.{j}" for j in np.nonzero(conv)[0]]
                n = len(ring)
                vedges += [(f"E{i}.{k}.{(j - 1) % n}", f"E{i}.{k}.{j}")
                           for j in np.nonzero(conv)[0]]
                # the obstacle corners for type A contacts (all vertices)
        tab = {"A": np.vstack(A), "D": np.vstack(D), "N": np.vstack(N), "ekeys": ekeys,
               "V": np.vstack(V) if V else np.zeros((0, 2)),
               "D0": np.vstack(D0) if D0 else np.zeros((0, 2)),
               "D1": np.vstack(D1) if D1 else np.zeros((0, 2)), "vkeys": vkeys,
               "vedges": vedges,
               "rings": [(i, k, np.asarray(r, float)) for i, o in enumerate(rings)
                         for k, r in enumerate(o)]}
        self._cache_rings, self._cache = rings, tab
        return tab

    def touching(self, rings, pose):
        """Contact keys at ``pose`` against the rollout's obstacle rings."""
        return self.touching_many(rings, [pose])[0]

    def touching_many(self, rings, poses):
        """:meth:`touching` at each of ``poses``, vectorised over them (each
        pose's numbers are the ones it gets alone)."""
        tab = self._tables(rings)
        if self.outline.vertices is None:
            return self._round_keys_many(tab, np.asarray(poses, float))
        return self._polygon_keys_many(tab, np.asarray(poses, float))

    def _round_keys_many(self, tab, poses):
        """A point or disk at each of ``poses`` ``(S, dof)``: on an edge's
        interior (a point: the closed edge), on a convex corner's arc (a point:
        at the corner, that corner alone)."""
        tol = self.tol
        x = poses[:, None, :2]
        r = self.outline.radius
        D = tab["D"]
        dd = np.einsum("ij,ij->i", D, D)
        rel = x - tab["A"][None, :, :]                              # (S, E, 2)
        t = np.einsum("sij,ij->si", rel, D) / dd
        dist = np.einsum("sij,ij->si", rel, tab["N"])
        if r > 0:
            hit = (np.abs(dist - r) < tol) & (t > 0) & (t < 1)
        else:
            slack = tol / np.sqrt(dd)
            hit = (np.abs(dist) < tol) & (t > -slack) & (t < 1 + slack)
        keys = [set() for _ in range(len(poses))]
        ekeys = tab["ekeys"]
        for s_, j in zip(*np.nonzero(hit)):
            keys[s_].add(ekeys[j])
        if len(tab["V"]):
            u = x - tab["V"][None, :, :]
            du = np.linalg.norm(u, axis=2)
            if r > 0:
                vhit = (np.abs(du - r) < tol) & \
                    (np.einsum("sij,ij->si", u, tab["D0"]) > 0) & \
                    (np.einsum("sij,ij->si", u, tab["D1"]) < 0)
            else:
                vhit = du < max(tol, self.vertex_tol or 0.0)
            vkeys, vedges = tab["vkeys"], tab["vedges"]
            for s_, j in zip(*np.nonzero(vhit)):
                keys[s_].add(vkeys[j])
                if r == 0:
                    keys[s_] -= set(vedges[j])
        return keys

    def _polygon_keys_many(self, tab, poses):
        """A polygon at each of ``poses`` ``(S, dof)``: type B (a moving vertex
        on an obstacle edge), type A (an obstacle corner on a moving edge),
        interiors of the features only; signed gaps are positive outside the
        obstacle / the body.  The body is placed by one batched matrix product
        (the bits of ``@`` per pose)."""
        tol = self.tol
        angles = [self.world.kind.body_angle(p) for p in poses]
        R = np.array([[[math.cos(th), math.sin(th)], [-math.sin(th), math.cos(th)]]
                      for th in angles])
        body = np.matmul(self.outline.vertices, R) + poses[:, None, :2]     # (S, nb, 2)
        A, D = tab["A"], tab["D"]
        rel = body[:, None, :, :] - A[None, :, None, :]                   # (S, E, nb, 2)
        dd = np.einsum("ij,ij->i", D, D)[:, None]
        t = np.einsum("sijk,ik->sij", rel, D) / dd
        gtol = tol if self.gap_tol is None else min(self.gap_tol, tol)
        gap = np.einsum("sijk,ik->sij", rel, tab["N"])
        keys = [set() for _ in range(len(poses))]
        ekeys = tab["ekeys"]
        for s_, e, p in zip(*np.nonzero((t > 0) & (t < 1) & (gap < gtol) & (gap > -tol))):
            keys[s_].add("B" + ekeys[e][1:] + f"/v{p}")
        DE = np.roll(body, -1, axis=1) - body
        relq = A[None, :, None, :] - body[:, None, :, :]
        tq = np.einsum("sijk,sjk->sij", relq, DE) / \
            np.einsum("sjk,sjk->sj", DE, DE)[:, None, :]
        nb_out = (self._body_sign * np.stack([DE[..., 1], -DE[..., 0]], -1) /
                  np.linalg.norm(DE, axis=2)[..., None])
        gapq = np.einsum("sijk,sjk->sij", relq, nb_out)
        for s_, q, e in zip(*np.nonzero((tq > 0) & (tq < 1) & (gapq < gtol) & (gapq > -tol))):
            keys[s_].add("A" + ekeys[q][1:] + f"/e{e}")
        return keys

    def label(self, rings, pose, touching=True):
        """The manifold id at ``pose``; with ``touching`` false, the free
        component only (the simulation reports no contact)."""
        keys = self.touching(rings, pose) if touching else ()
        return self.manifold_of(keys, pose)

    def manifold_of(self, keys, pose):
        """The manifold id of a contact set found at ``pose`` (see :meth:`touching`)."""
        keys = frozenset(keys)
        x = np.asarray(pose[:2])
        if not keys:
            # the rollout's obstacles are perturbed: take the nearest bounded free
            # component of the nominal C-space when it is within reach
            pt = shapely.Point(*x)
            best, bestd = self.free_default, self.free_reach
            for mid, poly in self.free_bounded:
                d = poly.distance(pt)
                if d <= bestd:
                    best, bestd = mid, d
            return best
        cands = self.by_set.get(keys)
        if cands and len(cands) == 1:
            return cands[0].id
        pool = cands if cands else self.contact
        return self._nearest(pool, x)

    def _nearest(self, pool, x):
        """``min(pool, key=(distance to x, id))``, exactly, with the distances of
        manifolds whose bounding box is already farther than the best skipped."""
        if len(pool) <= 4:
            return min(pool, key=lambda m: (_distance(m.geometry, x), m.id)).id
        boxes = self._boxes.get(id(pool))
        if boxes is None or boxes[0] is not pool:
            boxes = (pool, *_bounding_boxes(pool))
            self._boxes[id(pool)] = boxes
        _, lo, hi = boxes
        gap = np.maximum(np.maximum(lo - x, x - hi), 0.0)
        lower = np.sqrt(np.einsum("ij,ij->i", gap, gap))          # inf without a box
        best = None
        for i in np.argsort(lower, kind="stable"):
            if best is not None and lower[i] > best[0] + self.world.tol.length:
                break
            cand = (_distance(pool[i].geometry, x), pool[i].id)
            if best is None or cand < best:
                best = cand
        return best[1]


def _bounding_boxes(pool):
    """Per manifold the ``(x, y)`` box of the geometry :func:`_distance` measures
    (an arc's whole circle; an infinite box where it measures nothing)."""
    lo = np.full((len(pool), 2), np.inf)
    hi = np.full((len(pool), 2), -np.inf)
    for i, m in enumerate(pool):
        geo = m.geometry
        t = geo.get("type")
        if t == "segment":
            pts = np.array([geo["start"][:2], geo["end"][:2]], float)
        elif t == "arc":
            c, r = np.asarray(geo["center"][:2], float), float(geo["radius"])
            pts = np.array([c - r, c + r])
        elif t == "point":
            pts = np.array([geo["point"][:2]], float)
        else:
            continue
        lo[i], hi[i] = pts.min(axis=0), pts.max(axis=0)
    return lo, hi


def _distance(geo, x):
    t = geo.get("type")
    if t == "segment":
        a, b = np.asarray(geo["start"]), np.asarray(geo["end"])
        d = b - a
        s = np.clip(np.dot(x - a, d) / max(d @ d, 1e-300), 0, 1)
        return float(np.linalg.norm(a + s * d - x))
    if t == "arc":
        c = np.asarray(geo["center"])
        ang = math.atan2(x[1] - c[1], x[0] - c[0])
        a0, a1 = geo["start_angle"], geo["end_angle"]
        rel = (ang - a0) % (2 * math.pi)
        if rel <= a1 - a0:
            return abs(float(np.linalg.norm(x - c)) - geo["radius"])
        ends = [c + geo["radius"] * np.array([math.cos(a), math.sin(a)]) for a in (a0, a1)]
        return min(float(np.linalg.norm(x - e)) for e in ends)
    if t == "point":
        return float(np.linalg.norm(x - np.asarray(geo["point"][:2])))
    return math.inf


class SpatialLabeller:
    """Map a position of a spatial rollout to a manifold id of the nominal C-space.

    The contacts are the obstacle features within ``tol`` of the sphere (the
    feature that holds each near triangle's closest point, from the rollout's
    translated obstacles); an edge is dropped when one of its own facets is
    touched, a corner when one of its facets or edges is (the sphere is on the
    face, merely near its border).  The manifold is the nominal one with exactly
    that contact set (the nearest of its pieces), else the nearest manifold that
    shares most contacts.

    Examples
    --------
    >>> import numpy as np, featuregraph as fg
    >>> world = fg.load_world("guarded-corner")
    >>> lab = SpatialLabeller(world, fg.compute_cspace(world).manifolds, world.tol.label)
    >>> lab.label(np.zeros((3, 3)), np.array([0.0, 0.0, 0.005]))          # on the table
    'F0.10'
    """

    def __init__(self, world, manifolds, tol, features=None):
        # (the spatial solver and the compiled kernels load only for a 3-D world)
        from featuregraph.geometry.spatial import spatial_features

        from .nearest import near_triangles
        self._near_triangles = near_triangles
        self.world, self.tol = world, tol
        self.feats = features if features is not None else spatial_features(world)
        # a smooth stratum is found by its exact pieces (``Manifold.pieces``)
        self.owner = {p.id: m.id for m in manifolds for p in m.pieces}
        self.by_set = {}
        for m in manifolds:
            for p in m.pieces:
                self.by_set.setdefault(frozenset(p.contact_keys), []).append(p)
        self.free_default = next(m.id for m in manifolds if m.is_free)
        self.contact = [p for m in manifolds if m.contacts for p in m.pieces]
        self._contact_sets = [frozenset(p.contact_keys) for p in self.contact]
        self.r = float(world.moving.radius)
        self._stacks = {}                    # id(candidate list) -> (it, points, starts, has)
        self._no_normals = np.zeros((len(self.feats.tri_A), 3))   # (not asked for)
        self._nearest_sets = {}              # contact set -> the pieces sharing most
        f = self.feats
        self.owners = {}
        for fe in f.edges:
            self.owners[fe.contact.key] = {f.facets[k].contact.key for k in fe.facets}
        for cn in f.corners:
            self.owners[cn.contact.key] = ({f.facets[k].contact.key for k in cn.facets} |
                                           {f.edges[g].contact.key for g in cn.edges})

    def _tables(self, offsets):
        if getattr(self, "_cache_offsets", None) is offsets:
            return self._cache
        f = self.feats
        off = np.asarray(offsets, float)[f.tri_obstacle]
        self._cache_offsets = offsets
        A, B, C = f.tri_A + off, f.tri_B + off, f.tri_C + off
        self._cache = (A, B, C, np.minimum(np.minimum(A, B), C), np.maximum(np.maximum(A, B), C))
        return self._cache

    def touching(self, offsets, pose):
        """Contact keys at ``pose`` against the rollout's translated obstacles."""
        return self.touching_many(offsets, [pose])[0]

    def touching_many(self, offsets, poses):
        """:meth:`touching` at each of ``poses``: the triangles near the block's
        box, searched pose by pose (:func:`~.nearest.near_triangles`)."""
        A, B, C, lo, hi = self._tables(offsets)
        P = np.asarray(poses, float).reshape(len(poses), -1)[:, :3]
        # only triangles whose boxes come within reach of the block's can touch
        reach = self.r + self.tol
        sel = np.nonzero(np.all((lo <= P.max(axis=0) + reach) &
                                (hi >= P.min(axis=0) - reach), axis=1))[0]
        ids, names = self.feats.feature_table()
        out = []
        for x in P:
            tris, region = self._near_triangles(x, A, B, C, self._no_normals, sel, self.r,
                                                self.tol, 0.0)[:2]
            keys = {names[i] for i in ids[tris, region].tolist()}
            out.append({k for k in keys if not (self.owners.get(k, set()) & keys)})
        return out

    def label(self, offsets, pose, touching=True):
        """The manifold id at ``pose`` (see :meth:`Labeller.label`)."""
        keys = self.touching(offsets, pose) if touching else ()
        return self.manifold_of(keys, pose)

    def manifold_of(self, keys, pose):
        """The manifold id of a contact set found at ``pose``."""
        keys = frozenset(keys)
        if not keys:
            return self.free_default
        cands = self.by_set.get(keys)
        if not cands:
            cands = self._sharing_most(keys)
        owners = {self.owner[m.id] for m in cands}
        if len(owners) == 1:                 # the pieces of one manifold: no need to look
            return owners.pop()
        return self.owner[self._nearest_piece(cands, np.asarray(pose, float)[:3])]

    def _sharing_most(self, keys):
        """The pieces that share most contacts with ``keys`` (an edge or corner
        with its faces) and, of those, lack fewest of their own (kept per set).  A body pressed into a crease of a
        finely tessellated surface touches three or four facets within the
        label tolerance, a set no piece has: the crease of the wall it is on
        shares all of them that it has and lacks none, where the ring at the
        wall's end shares as many but holds the rim's contacts besides."""
        cands = self._nearest_sets.get(keys)
        if cands is None:
            # an edge or corner touched stands for its faces too (an obstacle moved
            # off its nominal pose is met at the edge of the face it would be met on)
            wide = keys.union(*(self.owners.get(k, ()) for k in keys))
            shared = [len(wide & k) for k in self._contact_sets]
            best = max(shared)
            tied = [i for i, n in enumerate(shared) if n == best]
            lacking = {i: len(self._contact_sets[i] - wide) for i in tied}
            fewest = min(lacking.values())
            cands = self._nearest_sets[keys] = [self.contact[i] for i in tied
                                                if lacking[i] == fewest]
        return cands

    def _nearest_piece(self, cands, x):
        """The id of the candidate piece nearest ``x`` (by its nearest point; the
        smallest id of equals).  The candidates' points are stacked once per
        candidate list."""
        stack = self._stacks.get(id(cands))
        if stack is None:
            pts = [_points3(m.geometry) for m in cands]
            rows = [p for p in pts if p is not None]
            stack = self._stacks[id(cands)] = (
                cands, np.vstack(rows) if rows else np.zeros((0, 3)),
                np.cumsum([0] + [len(p) for p in rows])[:-1],
                np.array([p is not None for p in pts], bool))
        _, P, starts, has = stack
        dist = np.full(len(cands), math.inf)
        if len(P):
            dist[has] = np.minimum.reduceat(np.linalg.norm(P - x, axis=1), starts)
        return min(zip(dist.tolist(), (m.id for m in cands)))[1]


class PolyhedralLabeller(SpatialLabeller):
    """A translating polyhedron's labeller: the point among its C-obstacles
    (:meth:`~featuregraph.geometry.kinds.spatial_polyhedron.SpatialPolyhedron.point_world`)
    is labelled as a point robot, and each C-obstacle feature it touches is
    renamed by the feature-pair contacts that make it.

    Examples
    --------
    >>> import numpy as np, featuregraph as fg
    >>> world = fg.load_world("box-corner")
    >>> lab = PolyhedralLabeller(world, fg.compute_cspace(world).manifolds, world.tol.label)
    >>> sorted(lab.touching(np.zeros((3, 3)), np.array([0.0, 0.0, 0.01])))[:2]   # flat
    ['FV0.1/f8', 'FV0.3/f8']
    """

    def __init__(self, world, manifolds, tol, features=None):
        self.point_world = world.kind.point_world(world)
        if features is None:
            features = world.kind.point_features(world)
        super().__init__(self.point_world, manifolds, tol, features)
        self.rename = world.kind.feature_map(world, self.feats)
        known = world.derived.get("feature_key_map")       # made once per feature map
        if known is None or known[0] is not self.rename:
            known = world.derived["feature_key_map"] = (
                self.rename, {k: frozenset(c.key for c in cs) for k, cs in self.rename.items()})
        self._renamed = known[1]
        #: the world obstacle of each point-world obstacle (C-obstacle piece)
        self.piece_obstacles = [co.obstacle for co in world.kind.c_obstacles(world)]

    def touching_many(self, offsets, poses):
        return [set().union(*(self._renamed[k] for k in keys))
                for keys in super().touching_many(offsets, poses)]


def _points3(geo):
    """A piece's points (its point, points, samples and boundary) as an (N, 3)
    array, or None."""
    pts = [geo["point"]] if "point" in geo else []
    for k in ("points", "samples", "boundary"):
        pts += list(geo.get(k, []))
    if not pts:
        return None
    return np.asarray(pts, float)[:, :3]
