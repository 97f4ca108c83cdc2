"""Action-dependent edges by Monte-Carlo forward projection (thesis §5.3.2-5.3.5, §9.2).

For every action, rollouts of :class:`~featuregraph.projection.damper.DamperSimulation`
are labelled step by step with the feature node they are in:

* the *contact set* at a pose is found from the rollout's own (perturbed)
  obstacles: an edge touches when the body is within ``tol`` of it with the foot
  inside the edge, a corner when it is within ``tol`` inside its normal cone
  (a moving vertex on an obstacle edge, or an obstacle corner on a moving edge,
  for polygons); the manifold is the nominal one with exactly that contact set
  (the nearest piece when a set has several), else the nearest contact manifold;
* the velocity model is *fixed* when the body moves slower than a thousandth of
  the commanded speed, *moving* otherwise;
* a new node must persist ``persist`` steps to count (contact chatter);
* a change of manifold into more constraint passes through the graph's impact
  node when there is one.

Edge ``count`` is the number of rollouts that made the transition and
``probability`` = count / departures from the source under the action, with a
95 % Wilson interval.  A rollout that comes to rest is *stuck* in its last node.
Rollouts run in seeded batches (``numpy.random.SeedSequence`` spawning, so the
result never depends on how they are scheduled) until a batch adds no new edge
and the widest interval is below ``interval_tol``, or the ``rollouts`` cap.
"""

from __future__ import annotations

import math

import numpy as np
import shapely

from .damper import DamperSimulation, RolloutSample, sample_rollout, trajectory
from .pool import worker_pool

__all__ = ["project_action", "wilson_interval", "Labeller", "SpatialLabeller", "run_rollout",
           "make_labeller", "make_simulation", "project_chained", "Tally",
           "ForwardProjection"]


def wilson_interval(k, n, z=1.959963984540054):
    """95 % Wilson score interval of a binomial proportion k / n."""
    if n == 0:
        return (0.0, 1.0)
    p = k / n
    den = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / den
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / den
    return (max(0.0, centre - half), min(1.0, centre + half))


class Labeller:
    """Map a pose of a rollout to a manifold id of the nominal C-space."""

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
                                 float(osig[2]) * world.scale) + 1e-3 * world.scale
        self.contact = [m for m in manifolds if m.contacts]
        # a polygon body's vertex order (rotation keeps it): the sign that turns
        # (dy, -dx) of its edges into outward normals
        self._body_sign = 1.0
        if world.moving.shape == "polygon":
            b = np.asarray(world.moving.vertices, float)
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
        """Contact keys at ``pose`` against the rollout's obstacle rings (vectorised)."""
        w = self.world
        tol = self.tol
        tab = self._tables(rings)
        keys = set()
        if w.moving.shape in ("point", "disk"):
            x = np.asarray(pose[:2], float)
            r = w.moving.radius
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
                    hit = du < max(tol, self.vertex_tol or 0.0)
                for j in np.nonzero(hit)[0]:
                    keys.add(tab["vkeys"][j])
                    if r == 0:
                        keys -= set(tab["vedges"][j])
            return keys
        # polygons: type B (moving vertex on an obstacle edge), type A (obstacle
        # corner on a moving edge), interiors of the features only
        th = pose[2] if w.rotating else 0.0
        c, s = math.cos(th), math.sin(th)
        body = np.asarray(w.moving.vertices) @ np.array([[c, s], [-s, c]]) + pose[:2]
        A, D = tab["A"], tab["D"]
        rel = body[None, :, :] - A[:, None, :]                       # (E, nb, 2)
        dd = np.einsum("ij,ij->i", D, D)[:, None]
        t = np.einsum("ijk,ik->ij", rel, D) / dd
        gtol = tol if self.gap_tol is None else min(self.gap_tol, tol)
        # signed gaps: positive outside the obstacle (along its edge's outward
        # normal) / outside the body (along the moving edge's outward normal)
        gap = np.einsum("ijk,ik->ij", rel, tab["N"])
        for e, p in zip(*np.nonzero((t > 0) & (t < 1) & (gap < gtol) & (gap > -tol))):
            keys.add("B" + tab["ekeys"][e][1:] + f"/v{p}")
        E0 = body
        DE = np.roll(body, -1, axis=0) - body
        relq = A[:, None, :] - E0[None, :, :]                        # (V, nb, 2)
        tq = np.einsum("ijk,jk->ij", relq, DE) / np.einsum("jk,jk->j", DE, DE)[None, :]
        nb_out = (self._body_sign * np.stack([DE[:, 1], -DE[:, 0]], 1) /
                  np.linalg.norm(DE, axis=1)[:, None])
        gapq = np.einsum("ijk,jk->ij", relq, nb_out)
        for q, e in zip(*np.nonzero((tq > 0) & (tq < 1) & (gapq < gtol) & (gapq > -tol))):
            keys.add("A" + tab["ekeys"][q][1:] + f"/e{e}")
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
        return min(pool, key=lambda m: (_distance(m.geometry, x), m.id)).id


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
    """

    def __init__(self, world, manifolds, tol, features=None):
        from featuregraph.geometry.spatial import spatial_features
        self.world, self.tol = world, tol
        self.feats = features if features is not None else spatial_features(world)
        self.by_set = {}
        for m in manifolds:
            self.by_set.setdefault(frozenset(m.contact_keys), []).append(m)
        self.free_default = next(m.id for m in manifolds if m.is_free)
        self.contact = [m for m in manifolds if m.contacts]
        self.r = float(world.moving.radius)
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
        self._cache = (f.tri_A + off, f.tri_B + off, f.tri_C + off)
        return self._cache

    def touching(self, offsets, pose):
        """Contact keys at ``pose`` against the rollout's translated obstacles."""
        from featuregraph.geometry.mesh3d import closest_on_triangles
        from featuregraph.geometry.spatial import feature_contact
        A, B, C = self._tables(offsets)
        d, region = closest_on_triangles(np.asarray(pose, float)[None, :3], A, B, C)
        keys = {feature_contact(self.feats, int(t), int(region[0, t])).key
                for t in np.nonzero(d[0] - self.r < self.tol)[0]}
        return {k for k in keys if not (self.owners.get(k, set()) & keys)}

    def label(self, offsets, pose, touching=True):
        """The manifold id at ``pose`` (see :meth:`Labeller.label`)."""
        keys = self.touching(offsets, pose) if touching else ()
        return self.manifold_of(keys, pose)

    def manifold_of(self, keys, pose):
        """The manifold id of a contact set found at ``pose``."""
        keys = frozenset(keys)
        if not keys:
            return self.free_default
        x = np.asarray(pose, float)[:3]
        cands = self.by_set.get(keys)
        if not cands:
            best = max(len(keys & frozenset(m.contact_keys)) for m in self.contact)
            cands = [m for m in self.contact if len(keys & frozenset(m.contact_keys)) == best]
        return min(cands, key=lambda m: (_distance3(m.geometry, x), m.id)).id


def _distance3(geo, x):
    pts = [geo["point"]] if "point" in geo else []
    for k in ("points", "samples", "boundary"):
        pts += list(geo.get(k, []))
    if not pts:
        return math.inf
    return float(np.min(np.linalg.norm(np.asarray(pts, float)[:, :3] - x, axis=1)))


def make_labeller(world, manifolds, tol):
    """The labeller for a world's kind: :class:`Labeller` (planar) or
    :class:`SpatialLabeller`."""
    if world.dimension == 3:
        return SpatialLabeller(world, manifolds, tol)
    return Labeller(world, manifolds, tol)


def make_simulation(world, sample, labeller=None):
    """The simulation for a world's kind: pymunk's damper (planar) or the
    quasi-static integrator (spatial, sharing the labeller's features)."""
    if world.dimension == 3:
        from .quasistatic import QuasiStaticSimulation
        return QuasiStaticSimulation(world, sample,
                                     features=getattr(labeller, "feats", None))
    return DamperSimulation(world, sample)


def run_rollout(world, manifolds, action, seed, duration, persist, tol, labeller=None,
                sample=None):
    """One rollout: the persistent (manifold, velocity) states it went through.

    Parameters
    ----------
    world : World
    manifolds : list of Manifold
    action : str
    seed : int or numpy.random.SeedSequence
        The rollout's own seed (ignored when ``sample`` is given).
    duration : float
        Seconds at most.
    persist : int
        Steps a new state must last to count (contact chatter).
    tol : float
        Contact tolerance of the labels (at least the simulation's own).
    labeller : Labeller or SpatialLabeller, optional
        Shared between rollouts.
    sample : RolloutSample, optional
        The draws to use instead of sampling them from ``seed``.

    Returns
    -------
    states : list of (str, str)
        (manifold id, "f" or "m") in order.
    stuck : bool
        Whether the rollout came to rest.
    entries : list of numpy.ndarray
        The pose at which each state began.
    final : numpy.ndarray
        The last pose.
    """
    sample = sample if sample is not None else sample_rollout(world, action, seed)
    lab = labeller if labeller is not None else make_labeller(world, manifolds, tol)
    sim = make_simulation(world, sample, lab)
    if world.dimension == 3:
        lab.tol = tol
    else:
        # a damper body pressed into a contact sits about half a step of commanded
        # motion deep (each step starts at the commanded velocity): label within a step
        lab.tol = max(tol, float(np.linalg.norm(sim.v_d[:2])) * sim.dt)
        lab.gap_tol = tol
        lab.vertex_tol = 1.05 * sim.rho if sim.rho > 0 else None
    vref = 1e-3 * float(np.linalg.norm(sim.v_d[:3 if world.dimension == 3 else 2]) or 1.0)
    states, entries = [], []
    current, candidate, run, cand_pose = None, None, 0, None
    free_label = None
    stuck = False
    for k, _, pose, speed, at_rest in trajectory(
            sim, duration, rest_time=0.05, speed_tol=1e-3,
            min_rest_steps=max(persist, int(math.ceil(0.05 / sim.dt)))):
        if k and not sim.in_contact():
            # no contact force: free space, whatever the label tolerance says (a
            # body leaving a corner at a grazing angle stays within it a while);
            # and free space cannot change component without a contact
            mid = free_label or lab.label(sim.label_obstacles, pose, touching=False)
        else:
            mid = lab.label(sim.label_obstacles, pose)
        free_label = mid if mid.startswith("free") else None
        state = (mid, "f" if speed < vref else "m")
        if state == candidate:
            run += 1
        else:
            candidate, run, cand_pose = state, 1, pose
        if (run >= persist or k == 0) and state != current:
            states.append(state)
            entries.append(cand_pose)
            current = state
        if at_rest:
            stuck = True
            break
        if k and free_label is not None and sim.escaped():
            break
    if candidate is not None and candidate != current:
        states.append(candidate)     # the last state counts however short
        entries.append(cand_pose)
    return states, stuck, entries, pose


def _batch(args):
    world, manifolds, action, items, duration, persist, tol = args
    lab = make_labeller(world, manifolds, tol)
    out = []
    for item in items:
        if isinstance(item, tuple):
            # a chained rollout: the start and obstacles of an earlier rollout's rest
            seed, start, offsets = item
            s = sample_rollout(world, action, seed)
            sample = RolloutSample(np.asarray(start, float), np.asarray(offsets, float),
                                   s.force)
            out.append(run_rollout(world, manifolds, action, seed, duration, persist, tol,
                                   lab, sample=sample))
        else:
            out.append(run_rollout(world, manifolds, action, item, duration, persist, tol,
                                   lab))
    return out


def _run_jobs(world, manifolds, action, items, duration, persist, tol, workers, executor):
    """Run rollouts (seeds or chained tuples) on the executor, in their given order."""
    nw = max(1, workers)
    chunks = [items[i::nw] for i in range(nw)]
    jobs = [(world, manifolds, action, ch, duration, persist, tol) for ch in chunks if len(ch)]
    if executor is None:
        parts = [_batch(j) for j in jobs]
    else:
        parts = list(executor.map(_batch, jobs))
    results = [None] * len(items)
    for ci, part in enumerate(parts):       # restore the order whatever the chunking
        for k, res in enumerate(part):
            results[ci + k * nw] = res
    return results


class Tally:
    """Counts of the transitions of labelled rollouts.

    Parameters
    ----------
    dims : dict
        Manifold id -> dimension.
    graph_nodes : set of str
        Node ids of the graph (impact nodes are used when they exist).
    node_of : callable, optional
        ``node_of(manifold, velocity, entry_pose) -> node id``; default: the
        manifold's fixed or moving twin.
    """

    def __init__(self, dims, graph_nodes, node_of=None):
        self.dims, self.graph_nodes = dims, graph_nodes
        self.node_of = node_of or (lambda m, v, pose: _node(m, v, graph_nodes))
        self.edges, self.departures, self.stuck, self.visits, self.start = {}, {}, {}, {}, {}

    def add(self, result, count_start=True):
        states, was_stuck, entries, _final = result
        raw = [self.node_of(m, v, p) for (m, v), p in zip(states, entries)]
        # states that map to one node (a corner has no moving twin) are one visit
        keep = [i for i in range(len(raw)) if i == 0 or raw[i] != raw[i - 1]]
        nodes = [raw[i] for i in keep]
        states = [states[i] for i in keep]
        if count_start:
            self.start[nodes[0]] = self.start.get(nodes[0], 0) + 1
        for a, b, (ma, _), (mb, _) in zip(nodes, nodes[1:], states, states[1:]):
            path = [a, b]
            imp = f"{ma}>{mb}|i"
            if ma != mb and self.dims[mb] < self.dims[ma] and imp in self.graph_nodes:
                path = [a, imp, b]
            for s_, t in zip(path, path[1:]):
                self.edges[(s_, t)] = self.edges.get((s_, t), 0) + 1
                self.departures[s_] = self.departures.get(s_, 0) + 1
        for n in nodes:
            self.visits[n] = self.visits.get(n, 0) + 1
        if was_stuck:
            self.stuck[nodes[-1]] = self.stuck.get(nodes[-1], 0) + 1

    def widest(self):
        return max((np.subtract(*wilson_interval(c, self.departures[s_])[::-1])
                    for (s_, _), c in self.edges.items()), default=0.0)

    def result(self):
        return {"edges": self.edges, "departures": self.departures, "stuck": self.stuck,
                "visits": self.visits, "start": self.start}


def _duration(world, action):
    speed = float(np.linalg.norm((world.actions[action] / world.damping)
                                 [:3 if world.dimension == 3 else 2])) or 1e-300
    return 3.0 * world.scale / speed


def project_action(world, cs, graph_nodes, action, seed=0, rollouts=200, batch=50,
                   interval_tol=0.2, persist=3, workers=1, executor=None, progress=None,
                   node_of=None):
    """Forward-project one action from the world's start: rollouts, transitions
    and stopping rule.

    Parameters
    ----------
    world : World
    cs : CSpace
    graph_nodes : set of str
        Node ids of the graph (impact nodes are used when they exist).
    action : str
    seed : int
        Root seed; the action's rollouts use ``SeedSequence([seed, action]).spawn``
        children.
    rollouts : int
        The cap on rollouts.
    batch : int
        Rollouts per batch of the stopping rule.
    interval_tol : float
        Stop once a batch adds no edge and the widest 95 % interval is narrower.
    persist : int
        Steps a new state must last to count.
    workers : int
        Processes (ignored when ``executor`` is given).
    executor : concurrent.futures.Executor, optional
    progress : callable, optional
        ``progress(done, cap, edges, widest)``.
    node_of : callable, optional
        See :class:`Tally`.

    Returns
    -------
    dict
        ``edges`` {(source, target): count}, ``departures`` {source: n},
        ``stuck`` {node: n}, ``visits`` {node: n}, ``start`` {node: n},
        ``rollouts`` used, the stopping ``rule`` outcome, and ``rests``: the
        (seed, final pose) of every rollout that came to rest, in seed order.
    """
    manifolds = cs.manifolds
    tally = Tally({m.id: m.dimension for m in manifolds}, graph_nodes, node_of)
    duration = _duration(world, action)
    tol = 1e-4 * world.scale
    root = np.random.SeedSequence([int(seed), sorted(world.actions).index(action)])
    children = root.spawn(int(rollouts))
    done, rule, rests = 0, "cap", []
    with worker_pool(workers if executor is None else 1) as own_pool:
        executor = executor or own_pool
        while done < rollouts:
            seeds = children[done:done + batch]
            results = _run_jobs(world, manifolds, action, seeds, duration, persist, tol,
                                workers, executor)
            before = set(tally.edges)
            for sd, res in zip(seeds, results):
                tally.add(res)
                if res[1]:
                    rests.append((sd, res[3]))
            done += len(seeds)
            widest = tally.widest()
            if progress is not None:
                progress(done, rollouts, len(tally.edges), widest)
            if set(tally.edges) == before and widest < interval_tol and done >= batch:
                rule = "converged"
                break
    out = tally.result()
    out.update(rollouts=done, rule=rule, rests=rests)
    return out


def project_chained(world, cs, graph_nodes, action, rests, seed=0, persist=3, workers=1,
                    executor=None, node_of=None):
    """Forward-project ``action`` from where other actions' rollouts came to rest.

    A sequence of guarded moves (Fig 9.5) commands an action where the previous
    one stopped: each chained rollout keeps the earlier rollout's sampled world
    (its obstacle poses) and starts at its final pose, with a fresh command
    direction from ``SeedSequence([seed, action, 1 + previous action])``.

    Parameters
    ----------
    rests : dict
        Previous action name -> list of (seed, final pose) (see :func:`project_action`).

    Returns
    -------
    dict
        The :class:`Tally` counts (no ``start``), and ``chained`` {previous: n}.
    """
    manifolds = cs.manifolds
    tally = Tally({m.id: m.dimension for m in manifolds}, graph_nodes, node_of)
    duration = _duration(world, action)
    tol = 1e-4 * world.scale
    names = sorted(world.actions)
    items, chained = [], {}
    for prev in sorted(rests, key=list(world.actions).index):
        if prev == action or not rests[prev]:
            continue
        kids = np.random.SeedSequence([int(seed), names.index(action),
                                       1 + names.index(prev)]).spawn(len(rests[prev]))
        for kid, (psd, pose) in zip(kids, rests[prev]):
            offsets = sample_rollout(world, prev, psd).obstacle_offsets
            items.append((kid, np.asarray(pose, float), offsets))
        chained[prev] = len(rests[prev])
    with worker_pool(workers if executor is None and items else 1) as own_pool:
        results = _run_jobs(world, manifolds, action, items, duration, persist, tol,
                            workers, executor or own_pool) if items else []
    for res in results:
        tally.add(res, count_start=False)
    out = tally.result()
    out["chained"] = chained
    return out


def _node(manifold, velocity, graph_nodes):
    nid = f"{manifold}|{velocity}"
    if nid not in graph_nodes:      # a corner has no moving twin
        nid = f"{manifold}|f"
    return nid


class ForwardProjection:
    """The forward projection of every action of a world, for the compiler.

    Every action is projected from the world's start (:func:`project_action`,
    with its stopping rule), then, unless ``chain`` is 0, from where up to
    ``chain`` rollouts of each other action came to rest
    (:func:`project_chained`): the transitions a sequence of commands makes.

    Parameters
    ----------
    world : World
    cs : CSpace
    seed : int
    rollouts : int
        Cap on the rollouts from the start, per action.
    chain : int
        Chained rollouts per (action, previous action) at most.
    workers : int
    executor : concurrent.futures.Executor, optional
    progress_factory : callable, optional
        ``progress_factory(label)`` returns a context manager yielding
        ``progress(done, total, edges, widest)`` or None.
    actions : list of str, optional
        The actions to project (default: all the world's); chains run among them.
    backprojection_cells : int, keyword
        Grid cells of the back-projection partitions of free space
        (:mod:`.backproject`; planar translating worlds; 0: one free node).
    **options
        Passed to :func:`project_action` (``batch``, ``interval_tol``, ``persist``).

    Notes
    -----
    Call it as ``projection(action, node_ids)``; the first call projects every
    action (chaining needs them all) and later calls return the stored results.
    """

    def __init__(self, world, cs, seed=0, rollouts=100, chain=20, workers=1, executor=None,
                 progress_factory=None, actions=None, **options):
        self.world, self.cs, self.seed, self.rollouts = world, cs, int(seed), int(rollouts)
        self.actions = list(world.actions) if actions is None else list(actions)
        self.chain, self.workers, self.executor = int(chain), workers, executor
        self.progress_factory = progress_factory
        self.backprojection_cells = int(options.pop("backprojection_cells", 64))
        self.options = options
        self.partitions = {}
        self.results = None

    def _progress(self, label):
        if self.progress_factory is None:
            import contextlib
            return contextlib.nullcontext(None)
        return self.progress_factory(label)

    def run(self, node_ids):
        """Project the actions and chain them; returns {action: result}."""
        names = self.actions
        with worker_pool(self.workers if self.executor is None else 1) as own_pool:
            executor = self.executor or own_pool
            from .backproject import supports_backprojection
            parts = {a: {} for a in names}
            if self.backprojection_cells > 0 and supports_backprojection(self.world):
                jobs = [(self.world, self.cs, a, self.backprojection_cells) for a in names]
                with self._progress("back-projection") as prog:
                    results = executor.map(_backproject_job, jobs) if executor is not None \
                        else map(_backproject_job, jobs)
                    for i, (a, res) in enumerate(zip(names, results)):
                        parts[a] = res
                        if prog is not None:
                            prog(i + 1, len(names), sum(len(fp.sets) for fp in res.values()),
                                 0.0)
            self.partitions = parts
            out = {}
            node_of = {a: self._node_of(a, parts[a], node_ids) for a in names}
            for a in names:
                with self._progress(f"rollouts {a}") as prog:
                    out[a] = project_action(self.world, self.cs, node_ids, a, seed=self.seed,
                                            rollouts=self.rollouts, workers=self.workers,
                                            executor=executor, progress=prog,
                                            node_of=node_of[a], **self.options)
                out[a]["free_nodes"] = _free_nodes(a, parts[a])
            if self.chain > 0 and len(names) > 1:
                rests = {a: out[a]["rests"][:self.chain] for a in names}
                for a in names:
                    with self._progress(f"chained {a}") as prog:
                        ch = project_chained(self.world, self.cs, node_ids, a, rests,
                                             seed=self.seed,
                                             persist=self.options.get("persist", 3),
                                             workers=self.workers, executor=executor,
                                             node_of=node_of[a])
                        if prog is not None:
                            n = sum(ch["chained"].values())
                            prog(n, n, len(ch["edges"]), 0.0)
                    _merge(out[a], ch)
        self.results = out
        return out

    @staticmethod
    def _node_of(action, parts, node_ids):
        """Free states become the back-projection partition F_I holding the
        pose where they began (Def. 5.4); other states their manifold's twin."""
        def node_of(manifold, velocity, pose):
            fp = parts.get(manifold)
            if fp is not None:
                k = fp.locate(pose)
                if k is not None:
                    return f"{manifold}/{action}/{k}|{velocity}"
            return _node(manifold, velocity, node_ids)
        return node_of

    def __call__(self, action, node_ids):
        if self.results is None or action not in self.results:
            self.run(node_ids)
        return self.results[action]


def _merge(into, extra):
    for key in ("edges", "departures", "stuck", "visits"):
        for k, v in extra[key].items():
            into[key][k] = into[key].get(k, 0) + v
    into["chained"] = extra["chained"]


def _backproject_job(args):
    from .backproject import backproject_action
    world, cs, action, cells = args
    return backproject_action(world, cs, action, cells=cells)


def _free_nodes(action, parts):
    """Graph nodes of the back-projection partitions of one action."""
    out = []
    for mid in sorted(parts):
        fp = parts[mid]
        for k, members in enumerate(fp.sets):
            region = fp.region(k)
            cell = min(c for _, c, _ in fp.tiles)
            region = region.simplify(0.25 * cell)
            polys = []
            for poly in shapely.get_parts(region):
                polys.append([[[round(float(x), 9), round(float(y), 9)]
                               for x, y in ring.coords[:-1]]
                              for ring in (poly.exterior, *poly.interiors)])
            out.append({"id": f"{mid}/{action}/{k}", "manifold": mid, "action": action,
                        "reach": sorted(members), "cells": fp.cells(k),
                        "area": float(fp.area(k)), "region": polys})
    return out
