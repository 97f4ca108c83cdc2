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
from concurrent.futures import ProcessPoolExecutor

import numpy as np
import shapely

from .damper import DamperSimulation, sample_rollout

__all__ = ["project_action", "wilson_interval", "Labeller", "run_rollout"]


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

    def _tables(self, rings):
        """Per-rollout arrays of the obstacles' edges and convex corners."""
        # identity, holding the rings so their id cannot be reused by a later rollout
        if getattr(self, "_cache_rings", None) is rings:
            return self._cache
        A, D, N, ekeys, V, D0, D1, vkeys = [], [], [], [], [], [], [], []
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
                # the obstacle corners for type A contacts (all vertices)
        tab = {"A": np.vstack(A), "D": np.vstack(D), "N": np.vstack(N), "ekeys": ekeys,
               "V": np.vstack(V) if V else np.zeros((0, 2)),
               "D0": np.vstack(D0) if D0 else np.zeros((0, 2)),
               "D1": np.vstack(D1) if D1 else np.zeros((0, 2)), "vkeys": vkeys,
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
            hit = (np.abs(dist - r) < tol) & (t > 0) & (t < 1)
            keys.update(tab["ekeys"][j] for j in np.nonzero(hit)[0])
            if len(tab["V"]):
                u = x - tab["V"]
                du = np.linalg.norm(u, axis=1)
                hit = (np.abs(du - r) < tol) & (np.einsum("ij,ij->i", u, tab["D0"]) > 0) & \
                    (np.einsum("ij,ij->i", u, tab["D1"]) < 0)
                keys.update(tab["vkeys"][j] for j in np.nonzero(hit)[0])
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
        foot = A[:, None, :] + t[..., None] * D[:, None, :]
        gap = np.linalg.norm(body[None, :, :] - foot, axis=2)
        for e, p in zip(*np.nonzero((t > 0) & (t < 1) & (gap < tol))):
            keys.add("B" + tab["ekeys"][e][1:] + f"/v{p}")
        E0 = body
        DE = np.roll(body, -1, axis=0) - body
        relq = A[:, None, :] - E0[None, :, :]                        # (V, nb, 2)
        tq = np.einsum("ijk,jk->ij", relq, DE) / np.einsum("jk,jk->j", DE, DE)[None, :]
        footq = E0[None, :, :] + tq[..., None] * DE[None, :, :]
        gapq = np.linalg.norm(A[:, None, :] - footq, axis=2)
        for q, e in zip(*np.nonzero((tq > 0) & (tq < 1) & (gapq < tol))):
            keys.add("A" + tab["ekeys"][q][1:] + f"/e{e}")
        return keys

    def label(self, rings, pose):
        keys = frozenset(self.touching(rings, pose))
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


def run_rollout(world, manifolds, action, seed, duration, persist, tol, labeller=None):
    """One rollout: the sequence of persistent (manifold, velocity) states and
    whether it ended at rest.  ``labeller`` may be shared between rollouts."""
    sample = sample_rollout(world, action, seed)
    sim = DamperSimulation(world, sample)
    # a damper body pressed into a contact sits about half a step of commanded
    # motion deep (each step starts at the commanded velocity): label within a step
    step = float(np.linalg.norm(sim.v_d[:2])) * sim.dt
    lab = labeller if labeller is not None else Labeller(world, manifolds, tol)
    lab.tol = max(tol, step)
    steps = int(math.ceil(duration / sim.dt))
    vref = 1e-3 * float(np.linalg.norm(sim.v_d[:2]) or 1.0)
    states = []
    current, candidate, run = None, None, 0
    rest = 0
    rest_steps = max(persist, int(math.ceil(0.05 / sim.dt)))
    free_label = None
    for k in range(steps + 1):
        if k:
            sim.step()
        pose = sim.pose()
        speed = float(np.linalg.norm(sim.velocity()[:2])) if k else 0.0
        if k and free_label is not None and not sim.in_contact():
            mid = free_label     # free space cannot change component without a contact
        else:
            mid = lab.label(sim.obstacle_rings, pose)
        free_label = mid if mid.startswith("free") else None
        state = (mid, "f" if speed < vref else "m")
        if state == candidate:
            run += 1
        else:
            candidate, run = state, 1
        if (run >= persist or k == 0) and state != current:
            states.append(state)
            current = state
        rest = rest + 1 if speed < vref and k else 0
        if rest >= rest_steps and k > rest_steps:
            return states, True
        if k and free_label is not None and sim.escaped():
            break
    if candidate is not None and candidate != current:
        states.append(candidate)     # the last state counts however short
    return states, False


def _batch(args):
    world, manifolds, action, seeds, duration, persist, tol = args
    lab = Labeller(world, manifolds, tol)
    return [run_rollout(world, manifolds, action, s, duration, persist, tol, lab)
            for s in seeds]


def project_action(world, cs, graph_nodes, action, seed=0, rollouts=200, batch=50,
                   interval_tol=0.2, persist=3, workers=1, executor=None, progress=None):
    """Forward-project one action: rollouts, transitions and stopping rule.

    Parameters
    ----------
    world : World
    cs : CSpace
    graph_nodes : set of str
        Node ids of the graph (impact nodes are used when they exist).
    action : str
    seed : int
        Root seed; the action's rollouts use ``SeedSequence(seed).spawn`` children.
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

    Returns
    -------
    dict
        ``edges`` {(source, target): count}, ``departures`` {source: n},
        ``stuck`` {node: n}, ``visits`` {node: n}, ``start`` {node: n},
        ``rollouts`` used and the stopping ``rule`` outcome.
    """
    manifolds = cs.manifolds
    dims = {m.id: m.dimension for m in manifolds}
    speed = float(np.linalg.norm((world.actions[action] / world.damping)[:2])) or 1e-300
    duration = 3.0 * world.scale / speed
    tol = 1e-4 * world.scale
    root = np.random.SeedSequence([int(seed), sorted(world.actions).index(action)])
    children = root.spawn(int(rollouts))
    edges, departures, stuck, visits, start = {}, {}, {}, {}, {}
    done, rule = 0, "cap"
    own_pool = None
    if executor is None and workers > 1:
        own_pool = executor = ProcessPoolExecutor(max_workers=workers)
    try:
        while done < rollouts:
            seeds = children[done:done + batch]
            chunks = [seeds[i::max(1, workers)] for i in range(max(1, workers))]
            jobs = [(world, manifolds, action, ch, duration, persist, tol) for ch in chunks
                    if len(ch)]
            if executor is None:
                parts = [_batch(j) for j in jobs]
            else:
                parts = list(executor.map(_batch, jobs))
            # restore the seed order whatever the chunking
            results = [None] * len(seeds)
            for ci, part in enumerate(parts):
                for k, res in enumerate(part):
                    results[ci + k * max(1, workers)] = res
            before = set(edges)
            for states, was_stuck in results:
                nodes = [_node(m, v, graph_nodes) for m, v in states]
                start[nodes[0]] = start.get(nodes[0], 0) + 1
                for a, b, (ma, _), (mb, _) in zip(nodes, nodes[1:], states, states[1:]):
                    path = [a, b]
                    imp = f"{ma}>{mb}|i"
                    if ma != mb and dims[mb] < dims[ma] and imp in graph_nodes:
                        path = [a, imp, b]
                    for s_, t in zip(path, path[1:]):
                        edges[(s_, t)] = edges.get((s_, t), 0) + 1
                        departures[s_] = departures.get(s_, 0) + 1
                for n in nodes:
                    visits[n] = visits.get(n, 0) + 1
                if was_stuck:
                    stuck[nodes[-1]] = stuck.get(nodes[-1], 0) + 1
            done += len(seeds)
            widest = max((np.subtract(*wilson_interval(c, departures[s_])[::-1])
                          for (s_, _), c in edges.items()), default=0.0)
            if progress is not None:
                progress(done, rollouts, len(edges), widest)
            if set(edges) == before and widest < interval_tol and done >= batch:
                rule = "converged"
                break
    finally:
        if own_pool is not None:
            own_pool.shutdown()
    return {"edges": edges, "departures": departures, "stuck": stuck, "visits": visits,
            "start": start, "rollouts": done, "rule": rule}


def _node(manifold, velocity, graph_nodes):
    nid = f"{manifold}|{velocity}"
    if nid not in graph_nodes:      # a corner has no moving twin
        nid = f"{manifold}|f"
    return nid
