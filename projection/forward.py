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

from .backproject import backproject_action, supports_backprojection
from .damper import RolloutSample, rest_steps, rollout_duration, sample_rollout, trajectory
from .engines import engine_for, make_labeller
from .labels import labelled_steps
from .pool import worker_pool

__all__ = ["projection_stages", "project_action", "wilson_interval", "run_rollout", "make_simulation",
           "project_chained", "Tally", "ForwardProjection"]


def wilson_interval(k, n, z=1.959963984540054):
    """95 % Wilson score interval of a binomial proportion k / n.

    Examples
    --------
    >>> [round(v, 4) for v in wilson_interval(5, 10)]
    [0.2366, 0.7634]
    """
    if n == 0:
        return (0.0, 1.0)
    p = k / n
    den = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / den
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / den
    return (max(0.0, centre - half), min(1.0, centre + half))


def make_simulation(world, sample, labeller=None):
    """The simulation for a world's kind (:func:`.engines.engine_for`).

    Examples
    --------
    >>> import numpy as np, featuregraph as fg
    >>> world = fg.load_world("point-hole")
    >>> cs = fg.compute_cspace(world)
    >>> from featuregraph.projection.damper import nominal_sample
    >>> type(make_simulation(world, nominal_sample(world, "down"))).__name__
    'DamperSimulation'
    """
    return engine_for(world).simulation(world, sample, labeller)


#: A rollout at rest this long (seconds) has come to rest for good.
REST_TIME = 0.05
#: Slower than this fraction of the commanded speed is still (the fixed model).
STILL_SPEED = 1e-3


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

    Examples
    --------
    >>> import numpy as np, featuregraph as fg
    >>> world = fg.load_world("point-hole")
    >>> cs = fg.compute_cspace(world)
    >>> states, rested, entries, final = run_rollout(world, cs.manifolds, "down", 3, 3.0, 3,
    ...                                              world.tol.label)
    >>> states[:3], rested
    ([('free#0', 'f'), ('free#0', 'm'), ('E0.0.6', 'f')], True)
    """
    sample = sample if sample is not None else sample_rollout(world, action, seed)
    lab = labeller if labeller is not None else make_labeller(world, manifolds, tol)
    sim = make_simulation(world, sample, lab)
    engine_for(world).label_within(lab, sim, tol, steps=1)
    steps = trajectory(sim, duration, rest_time=REST_TIME, speed_tol=STILL_SPEED,
                       min_rest_steps=rest_steps(persist, REST_TIME, sim.dt))
    return _states(world, lab, sim.v_d, persist, (
        (k, pose, speed, at_rest, escaped, keys)
        for k, _, pose, speed, at_rest, _, escaped, keys in labelled_steps(steps, sim, lab)))


def _states(world, lab, v_d, persist, steps):
    """The persistent states of a rollout's labelled ``steps`` (``(k, pose,
    speed, at_rest, escaped, contact keys or None)``): see :func:`run_rollout`."""
    vref = STILL_SPEED * float(np.linalg.norm(world.kind.translation(v_d)) or 1.0)
    states, entries = [], []
    current, candidate, run, cand_pose = None, None, 0, None
    free_label = None
    stuck = False
    for k, pose, speed, at_rest, escaped, keys in steps:
        if keys is None:
            # no contact force: free space, whatever the label tolerance says (a
            # body leaving a corner at a grazing angle stays within it a while);
            # and free space cannot change component without a contact
            mid = free_label or lab.manifold_of((), pose)
        else:
            mid = lab.manifold_of(keys, pose)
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
        if k and free_label is not None and escaped:
            break
    if candidate is not None and candidate != current:
        states.append(candidate)     # the last state counts however short
        entries.append(cand_pose)
    return states, stuck, entries, pose


def _recorded_states(world, lab, rec, persist, tol):
    """:func:`_states` of a batched rollout's :class:`~.batch.Recording` (its
    contact keys found at once, where it had a contact and at its start)."""
    engine_for(world).label_within(lab, rec, tol, steps=1)
    want = np.flatnonzero(rec.contact)
    if not len(want) or want[0] != 0:
        want = np.concatenate([[0], want])
    keys = [None] * len(rec.poses)
    for lo in range(0, len(want), LABEL_BLOCK):
        part = want[lo:lo + LABEL_BLOCK]
        for k, found in zip(part.tolist(), lab.touching_many(rec.label_obstacles,
                                                              rec.poses[part])):
            keys[k] = found
    last = len(rec.poses) - 1
    poses = list(rec.poses)
    return _states(world, lab, rec.v_d, persist, (
        (k, poses[k], speed, rec.at_rest and k == last, escaped, keys[k])
        for k, (speed, escaped) in enumerate(zip(rec.speeds.tolist(),
                                                 rec.escaped.tolist()))))


#: Poses of a batched rollout labelled at once.
LABEL_BLOCK = 1024
#: Rollouts one job runs (a batched engine's batch: fixed by their place in
#: the list, never by the number of workers, so that the bits never depend on it).
JOB_ROLLOUTS = 64


#: The progress bar's word for the widest 95 % interval of the edge probabilities.
WIDEST = "widest 95% interval"


def _sample(world, action, item):
    """The draws of one rollout item: a seed, or a chained ``(seed, start,
    offsets)`` (the start and obstacles of an earlier rollout's rest)."""
    if isinstance(item, tuple):
        seed, start, offsets = item
        return RolloutSample(np.asarray(start, float), np.asarray(offsets, float),
                             sample_rollout(world, action, seed).force)
    return sample_rollout(world, action, item)


def _run_items(world, manifolds, action, items, duration, persist, tol, lab, on_done=None):
    """Run one job's rollouts (seeds, or chained ``(seed, start, offsets)``
    tuples): together on an engine that batches them, else one by one."""
    samples = [_sample(world, action, item) for item in items]
    engine = engine_for(world)
    if engine.batch_width > 1 and samples:
        recs = engine.run_batch(world, action, samples, duration, rest_time=REST_TIME,
                                speed_tol=STILL_SPEED, persist=persist)
        out = [_recorded_states(world, lab, rec, persist, tol) for rec in recs]
        if on_done is not None:
            on_done(len(out))
        return out
    out = []
    for item, sample in zip(items, samples):
        out.append(run_rollout(world, manifolds, action, None, duration, persist, tol, lab,
                               sample=sample))
        if on_done is not None:
            on_done(1)
    return out


def _batch(args):
    world, manifolds, action, items, duration, persist, tol = args
    lab = make_labeller(world, manifolds, tol)
    return _run_items(world, manifolds, action, items, duration, persist, tol, lab)


def _run_many(world, manifolds, work, persist, tol, workers, executor, on_done=None):
    """Run the rollouts of several actions at once: ``work`` is a list of
    ``(action, items, duration)``; returns each one's results in its items'
    order, whatever the chunking.  On an executor every action's items are cut
    into jobs and all the jobs go out together (no action waits for another's
    stragglers); without one they run here in order.  ``on_done(n)`` as jobs
    finish."""
    jobs, where = [], []
    for w, (action, items, duration) in enumerate(work):
        for lo in range(0, len(items), JOB_ROLLOUTS):
            jobs.append((world, manifolds, action, items[lo:lo + JOB_ROLLOUTS], duration,
                         persist, tol))
            where.append(w)
    results = [[] for _ in work]
    if executor is None:
        lab = make_labeller(world, manifolds, tol)
        for w, job in zip(where, jobs):
            results[w] += _run_items(*job, lab, on_done)
        return results
    for w, part in zip(where, executor.map(_batch, jobs)):
        results[w] += part                  # the jobs' order is the items' order
        if on_done is not None:
            on_done(len(part))
    return results


def _run_jobs(world, manifolds, action, items, duration, persist, tol, workers, executor,
              on_done=None):
    """Run one action's rollouts (:func:`_run_many`)."""
    return _run_many(world, manifolds, [(action, items, duration)], persist, tol, workers,
                     executor, on_done)[0]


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

    Examples
    --------
    >>> import numpy as np, featuregraph as fg
    >>> world = fg.load_world("point-hole")
    >>> cs = fg.compute_cspace(world)
    >>> tally = Tally({m.id: m.dimension for m in cs.manifolds},
    ...               {"free#0|f", "free#0|m", "E0.0.2|f"})
    >>> tally.add(([("free#0", "m"), ("E0.0.2", "f")], True, [None, None], None))
    >>> dict(tally.edges)
    {('free#0|m', 'E0.0.2|f'): 1}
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


def _setup(world, cs, graph_nodes, action, node_of):
    """What the rollouts of one action share, from the start or chained: the
    manifolds, an empty tally, the rollouts' duration and label tolerance."""
    manifolds = cs.manifolds
    tally = Tally({m.id: m.dimension for m in manifolds}, graph_nodes, node_of)
    return manifolds, tally, rollout_duration(world, action), world.tol.label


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
        ``progress(done, cap, edges=..., **{WIDEST: ...})`` as rollouts finish:
        the edges found so far and the widest 95 % interval of their probabilities.
    node_of : callable, optional
        See :class:`Tally`.

    Returns
    -------
    dict
        ``edges`` {(source, target): count}, ``departures`` {source: n},
        ``stuck`` {node: n}, ``visits`` {node: n}, ``start`` {node: n},
        ``rollouts`` used, the stopping ``rule`` outcome, and ``rests``: the
        (seed, final pose) of every rollout that came to rest, in seed order.

    Examples
    --------
    >>> import numpy as np, featuregraph as fg
    >>> world = fg.load_world("point-hole")
    >>> cs = fg.compute_cspace(world)
    >>> out = project_action(world, cs, set(), "down", seed=0, rollouts=10, batch=10)
    >>> out["rollouts"], list(out["edges"].items())
    (10, [(('free#0|f', 'E0.0.6|f'), 10)])
    """
    run = _ActionRun(world, cs, graph_nodes, action, seed, rollouts, batch, interval_tol,
                     node_of)
    done = [0]

    def report(widest):
        if progress is not None:
            progress(done[0], rollouts, edges=len(run.tally.edges),
                     **{WIDEST: f"{widest:.3f}"})

    def finished(n):
        done[0] += n
        report(run.tally.widest())
    with worker_pool(workers if executor is None else 1) as own_pool:
        _rounds(world, [run], persist, workers, executor or own_pool, finished,
                lambda r, widest: report(widest))
    return run.result()


def _rounds(world, runs, persist, workers, executor, on_done, on_batch):
    """Run :class:`_ActionRun` s to their end in rounds: each round the next
    batch of every one still going, all at once (:func:`_run_many`);
    ``on_done(n)`` as jobs finish, ``on_batch(run, widest)`` after each batch
    is tallied."""
    while any(not r.finished for r in runs):
        going = [r for r in runs if not r.finished]
        seeds = [r.next_seeds() for r in going]
        results = _run_many(world, going[0].manifolds,
                            [(r.action, sd, r.duration) for r, sd in zip(going, seeds)],
                            persist, world.tol.label, workers, executor, on_done=on_done)
        for r, sd, res in zip(going, seeds, results):
            on_batch(r, r.take(sd, res))


class _ActionRun:
    """One action's rollouts from the start under the stopping rule, a batch
    at a time: :meth:`next_seeds` gives the next batch's seeds, :meth:`take`
    its results (in seed order), :attr:`finished` says whether the cap or the
    rule ended it (see :func:`project_action`)."""

    def __init__(self, world, cs, graph_nodes, action, seed, rollouts, batch, interval_tol,
                 node_of):
        self.manifolds, self.tally, self.duration, _ = _setup(
            world, cs, graph_nodes, action, node_of)
        root = np.random.SeedSequence([int(seed), sorted(world.actions).index(action)])
        self.children = root.spawn(int(rollouts))
        self.action, self.rollouts, self.batch = action, int(rollouts), int(batch)
        self.interval_tol = interval_tol
        self.done, self.rule, self.rests = 0, "cap", []
        self.finished = self.rollouts <= 0

    def next_seeds(self):
        return self.children[self.done:self.done + self.batch]

    def take(self, seeds, results) -> float:
        """Tally a batch; returns the widest 95 % interval after it."""
        before = set(self.tally.edges)
        for sd, res in zip(seeds, results):
            self.tally.add(res)
            if res[1]:
                self.rests.append((sd, res[3]))
        self.done += len(seeds)
        widest = self.tally.widest()
        if set(self.tally.edges) == before and widest < self.interval_tol and \
                self.done >= self.batch:
            self.rule, self.finished = "converged", True
        elif self.done >= self.rollouts:
            self.finished = True
        return widest

    def result(self) -> dict:
        out = self.tally.result()
        out.update(rollouts=self.done, rule=self.rule, rests=self.rests)
        return out


def project_chained(world, cs, graph_nodes, action, rests, seed=0, persist=3, workers=1,
                    executor=None, node_of=None, on_done=None):
    """Forward-project ``action`` from where other actions' rollouts came to rest.

    A sequence of guarded moves (Fig 9.5) commands an action where the previous
    one stopped: each chained rollout keeps the earlier rollout's sampled world
    (its obstacle poses) and starts at its final pose, with a fresh command
    direction from ``SeedSequence([seed, action, 1 + previous action])``.

    Parameters
    ----------
    rests : dict
        Previous action name -> list of (seed, final pose) (see :func:`project_action`).
    on_done : callable, optional
        ``on_done(n)`` as chained rollouts finish.

    Returns
    -------
    dict
        The :class:`Tally` counts (no ``start``), and ``chained`` {previous: n}.

    Examples
    --------
    >>> import numpy as np, featuregraph as fg
    >>> world = fg.load_world("point-hole")
    >>> cs = fg.compute_cspace(world)
    >>> down = project_action(world, cs, set(), "down", seed=0, rollouts=10, batch=10)
    >>> out = project_chained(world, cs, set(), "right", {"down": down["rests"]}, seed=0)
    >>> out["chained"], sorted(out["edges"])[:2]
    ({'down': 10}, [('E0.0.6|f', 'V0.0.6|f'), ('E0.0.6|f', 'free#0|f')])
    """
    items, chained = _chained_items(world, action, rests, seed)
    with worker_pool(workers if executor is None and items else 1) as own_pool:
        results = _run_jobs(world, cs.manifolds, action, items, rollout_duration(world, action),
                            persist, world.tol.label, workers, executor or own_pool,
                            on_done) if items else []
    return _chained_result(world, cs, graph_nodes, action, node_of, results, chained)


def _chained_items(world, action, rests, seed):
    """The chained rollouts of ``action``: ``(seed, start, obstacle offsets)``
    items from every other action's rests, and how many per other action."""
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
    return items, chained


def _chained_result(world, cs, graph_nodes, action, node_of, results, chained):
    """The tally of chained rollouts' results (no ``start``), and ``chained``."""
    _, tally, _, _ = _setup(world, cs, graph_nodes, action, node_of)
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
        ``progress(done, total, **status)`` or None; one per stage
        (back-projection, rollouts from the start, chained rollouts).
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

    Examples
    --------
    >>> import numpy as np, featuregraph as fg
    >>> world = fg.load_world("point-hole")
    >>> cs = fg.compute_cspace(world)
    >>> fp = ForwardProjection(world, cs, seed=1, rollouts=10, chain=0, actions=["down"])
    >>> out = fp.run(set())
    >>> out["down"]["rollouts"], sorted(fp.partitions["down"])      # back-projected components
    (10, ['free#0'])
    """

    def __init__(self, world, cs, seed=0, rollouts=100, chain=20, workers=1, executor=None,
                 progress_factory=None, actions=None, **options):
        self.world, self.cs, self.seed, self.rollouts = world, cs, int(seed), int(rollouts)
        self.actions = list(world.actions) if actions is None else list(actions)
        self.chain, self.workers, self.executor = int(chain), workers, executor
        self.progress_factory = progress_factory
        self.backprojection_cells = int(options.pop("backprojection_cells", 64))
        unknown = sorted(set(options) - {"persist", "batch", "interval_tol"})
        if unknown:
            raise TypeError(f"ForwardProjection: unknown options {unknown}")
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
            self.partitions = self._backproject(names, executor)
            node_of = {a: self._node_of(a, self.partitions[a], node_ids) for a in names}
            out = self._project(names, node_ids, node_of, executor)
            if _chains(self.chain, names):
                self._chain(names, node_ids, node_of, executor, out)
        self.results = out
        return out

    def _backproject(self, names, executor):
        """Back-projection partitions per action (empty where none apply)."""
        parts = {a: {} for a in names}
        self.free_nodes = {a: [] for a in names}
        if not _backprojects(self.world, self.backprojection_cells):
            return parts
        jobs = [(self.world, self.cs, a, self.backprojection_cells) for a in names]
        with self._progress("back-projection (actions)") as prog:
            results = executor.map(_backproject_job, jobs) if executor is not None \
                else map(_backproject_job, jobs)
            found = 0
            for i, (a, (res, nodes)) in enumerate(zip(names, results)):
                parts[a], self.free_nodes[a] = res, nodes
                found += sum(len(fp.sets) for fp in res.values())
                if prog is not None:
                    prog(i + 1, len(names), action=a, partitions=found)
        return parts

    def _project(self, names, node_ids, node_of, executor):
        """Rollouts of every action from the start, in rounds: each round runs
        the next batch of every action still going, all at once on the workers
        (:func:`_run_many`), so no action waits for another's stragglers; each
        action's batches and stopping rule are those of :func:`project_action`,
        so the results are too.  One bar over all of them, whose total shrinks
        as actions stop early."""
        opts = self.options
        runs = {a: _ActionRun(self.world, self.cs, node_ids, a, self.seed, self.rollouts,
                              opts.get("batch", 50), opts.get("interval_tol", 0.2), node_of[a])
                for a in names}
        with self._progress("rollouts from the start") as prog:
            def total():
                return sum(r.done if r.finished else r.rollouts for r in runs.values())
            done = [0]

            def finished(n):
                done[0] += n
                if prog is not None:
                    prog(done[0], total())

            def tallied(r, widest):
                if prog is not None:
                    prog(done[0], total(), action=r.action, edges=len(r.tally.edges),
                         **({"rule": r.rule} if r.finished else {WIDEST: f"{widest:.3f}"}))
            _rounds(self.world, list(runs.values()), opts.get("persist", 3), self.workers,
                    executor, finished, tallied)
        out = {}
        for a in names:
            out[a] = runs[a].result()
            out[a]["free_nodes"] = self.free_nodes[a]
        return out

    def _chain(self, names, node_ids, node_of, executor, out):
        """Each action from where the others' rollouts came to rest: every
        action's chained rollouts at once on the workers, one bar."""
        rests = {a: out[a]["rests"][:self.chain] for a in names}
        work = {a: _chained_items(self.world, a, rests, self.seed) for a in names}
        total = sum(len(items) for items, _ in work.values())
        persist = self.options.get("persist", 3)
        with self._progress("chained rollouts") as prog:
            done = [0]

            def finished(n):
                done[0] += n
                if prog is not None:
                    prog(done[0], total)
            going = [a for a in names if work[a][0]]
            results = _run_many(self.world, self.cs.manifolds,
                                [(a, work[a][0], rollout_duration(self.world, a))
                                 for a in going], persist, self.world.tol.label,
                                self.workers, executor, on_done=finished)
            by_action = dict(zip(going, results))
        for a in names:
            _merge(out[a], _chained_result(self.world, self.cs, node_ids, a, node_of[a],
                                           by_action.get(a, []), work[a][1]))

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


def _backprojects(world, cells) -> bool:
    """Whether :meth:`ForwardProjection.run` computes back-projection partitions."""
    return cells > 0 and supports_backprojection(world)


def _chains(chain, actions) -> bool:
    """Whether :meth:`ForwardProjection.run` chains the actions' rollouts."""
    return chain > 0 and len(actions) > 1


def projection_stages(world, actions, chain, backprojection_cells) -> list:
    """The labels of the stages :meth:`ForwardProjection.run` shows progress
    for, in order (what a caller numbers "stage k/N").

    Examples
    --------
    >>> import featuregraph as fg
    >>> projection_stages(fg.load_world("point-hole"), ["down", "up"], 20, 64)
    ['back-projection (actions)', 'rollouts from the start', 'chained rollouts']
    >>> projection_stages(fg.load_world("guarded-corner"), ["down"], 20, 64)
    ['rollouts from the start']
    """
    return ((["back-projection (actions)"] if _backprojects(world, backprojection_cells)
             else []) + ["rollouts from the start"] +
            (["chained rollouts"] if _chains(chain, actions) else []))


def _merge(into, extra):
    for key in ("edges", "departures", "stuck", "visits"):
        for k, v in extra[key].items():
            into[key][k] = into[key].get(k, 0) + v
    into["chained"] = extra["chained"]


def _backproject_job(args):
    """One action's back-projection partitions and their graph nodes (the
    regions' unions too run on the worker)."""
    world, cs, action, cells = args
    parts = backproject_action(world, cs, action, cells=cells)
    return parts, _free_nodes(action, parts)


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
