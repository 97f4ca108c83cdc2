"""The feature observer: change-detected beam Viterbi search over a compiled graph
(thesis §6.4, exactly as listed there; §9.1, §9.3).

A *path* is a sequence of feature instances (a node and its start time, §6.1);
its log-likelihood is the sum of its estimators' log-likelihood increments
(eq. 6.1-6.10).  The observer

1. starts paths on the nodes of the start distribution (the graph's
   per-action start, else pi(0)), most probable first, until their mass
   reaches ``p_prune``, each with log-likelihood ``log pi``;
2. updates every path's estimators with each conditioned sample and runs a
   Page-Hinkley test (covariance change ``q``, threshold ``T^2``) on its
   normalised innovations;
3. when a path's test alarms - or, for a moving node, a Page-Hinkley test on
   the log-likelihood ratio of the fixed to the moving velocity model (the
   uniform moving model has no innovations to tell that the body stopped) -
   spawns a path for every successor the current
   action's edges allow (and a self-restart with new parameters), starting at
   the estimated change time with the spawning path's log-likelihood there,
   keeps the best path per (node, start time) and replays the buffered
   samples from the change time; resets the spawning test;
4. prunes to probability mass ``p_prune``, drops paths more than ``gap``
   (the thesis: 20) below the best, caps their number at ``max_paths``, and
   shortens the buffers to the earliest time a change could still be placed
   (a new path's replay stops early once its estimators' log-likelihood
   bound, :attr:`~.estimators.NodeEstimator.ll_bound`, shows the prune would
   drop it: the beam is the same);
5. reports node probabilities as the sum of path probabilities per node.

Also: a *global reset* (§9.3) re-seeds every node when all paths have been
mismatching the data for ``reset_samples`` samples (each new path starts where
the mismatch began and is scored on those samples before the beam is pruned);
the trace's ``action``
column switches the edges mid-stream; ``transition_prior`` adds the compiled
transition probabilities as a log prior on branching (not in the thesis, off
by default).

A force sensor's bias drifts (temperature).  While the most probable node is in
free space - where the true force is zero - the observer re-tares: its bias
estimate follows the low-passed force with the time constant ``bias_time_s``
(an exponential average; 0 turns it off), and every estimator sees the force
less that bias.  A contact's onset is a step the average cannot follow, so it
is still seen; a drift of a few sigma a minute is followed within a fraction
of a sigma, and free space is not split into many segments.
"""

from __future__ import annotations

import dataclasses
import math
from bisect import bisect_left, insort
from collections import deque
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from featuregraph.geometry.errors import FormatError, InputError, Problem
from featuregraph.geometry.tolerances import BOUND_ROUNDING
from featuregraph.geometry.world import trace_columns

from .calibrated import Calibration
from .changedetect import PageHinkley, VarianceChangeDetector
from .estimators import NodeEstimator, SensorNoise
from .models import ConstraintModel
from .regions import EntryRegion
from .signals import Conditioner
from .graphio import require_graph

__all__ = ["Observer", "ObservedRow", "Path", "BIAS_TIME_S", "FIT_SAMPLES", "FIT_LEVEL",
           "RESET_SIGMAS"]

#: Time constant of the free-space re-tare of the force bias (s): a drift of
#: r sigma a minute is followed within r / 12 sigma.
BIAS_TIME_S = 5.0
#: The fit statistic's window (conditioned samples: 0.2 s at 250 Hz).
FIT_SAMPLES = 50
#: The fit statistic above which no node explains the samples.
FIT_LEVEL = 4.0
#: A global reset re-seeds the nodes whose contacts hold, within this many
#: standard deviations, at the last sample of the mismatch window.
RESET_SIGMAS = 5.0


def _check_options(graph, action, models, **numbers):
    """Every problem of the Observer's options, raised together (InputError)."""
    where = "Observer()"
    problems = []
    if action is not None and action not in graph.actions:
        problems.append(Problem(where, "action", f"no action named {action!r} (the graph has "
                                f"{', '.join(graph.actions)})"))
    kinds = set(models) if not isinstance(models, str) else {models}
    if not kinds or not kinds <= {"constraint", "velocity", "hf"}:
        problems.append(Problem(where, "models", "must be a non-empty subset of constraint, "
                                f"velocity, hf, got {models!r}"))
    rules = {"p_prune": (0.0, 1.0, "a probability in (0, 1]"),
             "gap": (0.0, math.inf, "a number > 0 (log-likelihood)"),
             "threshold": (0.0, math.inf, "a number > 0"), "q": (0.0, math.inf, "a number > 0"),
             "reset_level": (0.0, math.inf, "a number > 0"),
             "fit_level": (0.0, math.inf, "a number > 0"),
             "bias_time_s": (None, math.inf, "a number of seconds >= 0")}
    for name, (low, high, what) in rules.items():
        v = numbers[name]
        ok = isinstance(v, (int, float)) and not isinstance(v, bool) and not math.isnan(v) \
            and (v > low if low is not None else v >= 0) and v <= high and \
            (name == "gap" or math.isfinite(v))
        if not ok:
            problems.append(Problem(where, name, f"must be {what}, got {v!r}"))
    for name in ("max_paths", "reset_samples", "fit_samples"):
        v = numbers[name]
        if isinstance(v, bool) or not isinstance(v, int) or v < 1:
            problems.append(Problem(where, name, f"must be a whole number >= 1, got {v!r}"))
    if problems:
        raise InputError(problems)


class ObservedRow(NamedTuple):
    """One conditioned sample's result: its time, the node probabilities (most
    probable first), the observer's fit statistic and whether no node
    explains the sample (:attr:`Observer.fit`, :attr:`Observer.unexplained`).

    Examples
    --------
    >>> ObservedRow(0.003, {"a": 1.0}, 0.9, False).probabilities
    {'a': 1.0}
    """

    t: float
    probabilities: dict
    fit: float
    unexplained: bool


@dataclass
class Path:
    """One tracked path: its last feature instance and its log-likelihood.

    Attributes
    ----------
    node : str
    start : int
        Sample index at which the instance began.
    ll : float
        Path log-likelihood up to the last sample.
    history : collections.deque
        ``(sample index, ll after it)`` since the earliest possible change time.
    trail : tuple or None
        The path's earlier instances, newest first, as a linked list
        ``(node, start, trail)`` (None before the first): the Viterbi
        back-pointers, so :meth:`Observer.decoded` can read the best path whole.

    Examples
    --------
    >>> import featuregraph as fg
    >>> graph = fg.compile_graph("point-hole", rollouts=0, seed=1)
    >>> obs = Observer(graph)
    >>> path = obs.paths[0]
    >>> path.node, path.start
    ('free#0|f', 0)
    """

    node: str
    start: int
    ll: float
    estimator: NodeEstimator
    detector: VarianceChangeDetector
    det_base: int
    ll_start: float
    history: deque = field(default_factory=deque)
    mismatch: int = 0
    stopper: PageHinkley = None
    stop_base: int = 0
    trail: tuple = None
    fit_window: deque = None
    #: the window's values in increasing order (its median is the fit)
    fit_sorted: list = None

    def add_fit(self, k, misfit, m):
        """Keep sample ``k``'s squared normalised misfit per degree of freedom."""
        window, values = self.fit_window, self.fit_sorted
        if len(window) == window.maxlen:            # the oldest leaves the window
            del values[bisect_left(values, window[0][1])]
        value = misfit / max(m, 1)
        if value != value:                          # NaN: no model scored it
            value = math.inf
        window.append((k, value))
        insort(values, value)

    def inherit_fit(self, parent, before, window):
        """Start the window with ``parent``'s samples before ``before``: the
        fit is the path's, across its instances."""
        if parent is None:
            self.fit_window, self.fit_sorted = deque(maxlen=window), []
            return
        self.fit_window = kept = deque(parent.fit_window, maxlen=window)
        self.fit_sorted = values = list(parent.fit_sorted)
        while kept and kept[-1][0] >= before:          # (the window is in time order)
            del values[bisect_left(values, kept.pop()[1])]

    @property
    def fit(self) -> float:
        """The median, over the window, of the samples' squared normalised
        misfit per degree of freedom (about 1 where the path's models explain
        them; a transient shorter than half the window does not move it)."""
        values = self.fit_sorted
        return values[len(values) // 2] if values else 0.0

    def ll_before(self, k):
        """The path's log-likelihood before sample ``k`` (k >= start)."""
        if k <= self.start:
            return self.ll_start
        for idx, val in reversed(self.history):
            if idx == k - 1:
                return val
            if idx < k - 1:
                break
        return self.ll_start


def _noise_key(noise) -> tuple:
    """``noise``'s values, exactly, as a dict key."""
    return tuple(np.asarray(v, float).tobytes() for v in dataclasses.astuple(noise))


def _sensor_noise(graph, nz) -> SensorNoise:
    """The estimators' noise and bounds: the conditioned sensor noise ``nz`` with
    the graph's ``observer_limits`` (what the compiler derived from the world:
    speeds, the largest command, friction, theta-interval uncertainty) widened
    by that noise."""
    limits = graph.document.get("observer_limits")
    if limits is None:
        raise FormatError([Problem(str(graph.path or "(graph)"), "observer_limits",
                                   "missing: the graph was compiled by a featuregraph "
                                   "before 0.2, whose observer derived its bounds from the "
                                   "world; recompile it")])
    ntr = int(limits["translation_dims"])
    vmax = np.asarray(limits["speed_max"], float) + 5.0 * nz["velocity"]
    force_max = float(limits["command_force_max"]) + 5.0 * float(np.max(nz["force"][:ntr]))
    theta_var = limits.get("theta_interval_var")
    theta_sigma = 0.0
    if theta_var is not None:
        ps = np.broadcast_to(np.asarray(nz["position"], float), (len(vmax),))
        var = float(theta_var) + float(ps[ntr]) ** 2
        theta_sigma = math.sqrt(var) if var > 0 else 1e-9
    return SensorNoise(nz["position"], nz["force"], nz["velocity"], vmax,
                       friction_speed=3.0 * float(np.sqrt(np.mean(nz["velocity"][:ntr] ** 2))),
                       force_max=force_max, friction=float(limits["friction"]),
                       theta_sigma=theta_sigma, angle_index=ntr)


class Observer:
    """Track which node of a compiled graph the robot is in.

    Parameters
    ----------
    graph : FeatureGraph
    action : str, optional
        The action in force (default: the graph's first).
    p_prune : float
        Probability mass of the paths kept.
    gap : float
        Paths this far below the best log-likelihood are dropped.
    threshold : float
        Page-Hinkley threshold ``T^2``.
    q : float
        Page-Hinkley covariance-change size.
    max_paths : int
    transition_prior : bool
        Add log transition probabilities of the compiled action edges on branching.
    reset_samples : int
        Consecutive samples with every path mismatching (normalised innovation
        energy above ``reset_level`` per degree of freedom) before a global reset.
    reset_level : float
    context_free : bool
        The context-free baseline of §7.3.2: every node may follow every node and
        the start is uniform over all of them (the graph's edges unused).
    models : collection of str
        The model kinds scored (``constraint``, ``velocity``, ``hf``; default
        all): an ablation, e.g. high-frequency-only recognition as in §7.3.
    bias_time_s : float
        Time constant (s) of the free-space re-tare of the force bias (0: off).
    calibrated : bool
        Report the probabilities through the graph's ``calibration`` block
        (:meth:`node_probabilities`); False: the beam's own.
    exhaustive : bool
        Branch every path at every sample instead of on detected changes, and
        never prune: the exact Viterbi search over the lattice of feature
        instances (§6.1, Fig 6.2) that change detection approximates (for checks
        on small cases; the number of paths grows with nodes x samples).
    fit_samples : int
        Conditioned samples of the fit statistic's window (:attr:`fit`).
    fit_level : float
        :attr:`fit` above this: the samples are :attr:`unexplained`.

    Attributes
    ----------
    fit : float
        After each sample, the best fit of any tracked path: its models'
        squared normalised innovations (constraint positions, forces against
        Coulomb's law and the push range, velocity, high frequency, and the
        velocity beyond the moving model's box) per degree of freedom, their
        median over the path's last ``fit_samples`` samples (across its
        instances); each sample's misfit also counts the contact geometry's
        estimate beyond :data:`~.estimators.DEVIATION_SIGMAS` prior sigmas
        from where the graph puts it (:attr:`~.estimators.NodeEstimator.misfit`).
        About 1
        where a node's models explain the measurements; far above where none
        does (another world's trace, wrong units, a wrong sensor mount, an
        unremoved bias, a contact the world does not have).
    unexplained : bool
        ``fit > fit_level``: no node of the graph explains the last samples.

    Examples
    --------
    >>> import featuregraph as fg
    >>> graph = fg.compile_graph("point-hole", rollouts=0, seed=1)
    >>> trace = fg.simulate(fg.load_world("point-hole"), ["down"], seed=3)
    >>> obs = Observer(graph)
    >>> p = obs.update(trace.t, trace.position, trace.force)     # a block, or one sample
    >>> sorted(p)                            # the two halves of the block's top: one line
    ['E0.0.2|f', 'E0.0.6|f']
    """

    def __init__(self, graph, action=None, p_prune=0.999, gap=20.0, threshold=8.0, q=2.0,
                 max_paths=40, transition_prior=False, reset_samples=50, reset_level=6.0,
                 exhaustive=False, context_free=False,
                 models=("constraint", "velocity", "hf"), bias_time_s=BIAS_TIME_S,
                 fit_samples=FIT_SAMPLES, fit_level=FIT_LEVEL, calibrated=True):
        doc = require_graph(graph, "Observer").document
        if action is None:
            action = graph.actions[0] if graph.actions else None
        _check_options(graph, action, models, p_prune=p_prune, gap=gap, threshold=threshold,
                       q=q, max_paths=max_paths, reset_samples=reset_samples,
                       reset_level=reset_level, bias_time_s=bias_time_s,
                       fit_samples=fit_samples, fit_level=fit_level)
        self.model_kinds = frozenset(models)
        self.exhaustive = bool(exhaustive)
        self.context_free = bool(context_free)
        if self.exhaustive:
            p_prune, gap, max_paths = 1.0, math.inf, 10 ** 9
        self.graph = graph
        self.world = doc["world"]
        self.p_prune, self.gap = float(p_prune), float(gap)
        self.threshold, self.q = float(threshold), float(q)
        self.max_paths = int(max_paths)
        self.transition_prior = bool(transition_prior)
        self.reset_samples, self.reset_level = int(reset_samples), float(reset_level)
        self.fit_samples, self.fit_level = int(fit_samples), float(fit_level)
        self.fit, self.unexplained = 0.0, False
        block = doc.get("calibration")
        self.calibration = Calibration(block) if calibrated and block else None
        self._named, self._since = None, 0       # the raw answer and its samples so far
        sensor = self.world["sensor"]
        self.pos_cols = trace_columns(self.world)[0]
        self.dims = len(self.pos_cols)
        d = self.dims
        # the sensor's noise per coordinate (a rotating polygon's angle and torque
        # have their own); the high-frequency signal uses their root mean square
        fsig = np.broadcast_to(np.asarray(sensor["force_sigma"], float), (d,)).copy()
        psig = np.broadcast_to(np.asarray(sensor["position_sigma"], float), (d,)).copy()
        self.conditioner = Conditioner(sensor["rate_hz"], d, float(np.sqrt(np.mean(fsig ** 2))))
        nz = self.conditioner.noise(psig, fsig)
        self.noise = _sensor_noise(graph, nz)
        self.nodes = {n["id"]: n for n in doc["nodes"]}
        self.models = graph.models
        self._succ = {}
        for e in graph.edges:
            key = e.action if e.kind == "action" else None
            self._succ.setdefault(key, {}).setdefault(e.source, {})[e.target] = e.probability
        self._stuck = doc.get("stuck", {})
        self.k = 0                                  # decimated samples seen
        self.buffer = deque()                       # (k, x, f, v, hf)
        # the last reset_samples samples, whatever the buffer keeps (a global
        # reset scores every node on them)
        self.recent = deque(maxlen=max(1, int(reset_samples)))
        self.paths = []
        self.ever = {}                              # node -> first index with probability
        self._probs = None                          # the last step's node probabilities
        self.resets = 0                             # global resets so far
        self.action = action
        bias_time_s = float(bias_time_s)
        self._bias_gain = 1.0 / (bias_time_s * self.conditioner.output_rate_hz) \
            if bias_time_s > 0 else 0.0
        #: the force bias re-tared in free space (generalized force units)
        self.force_bias = np.zeros(d)
        ntr = int(doc["observer_limits"]["translation_dims"])
        # built from the graph alone and never changed: shared by its observers
        # of the same noise and model kinds
        shared = graph.shared(("observer", self.model_kinds, self.dims,
                               _noise_key(self.noise)))
        self._regions = shared.setdefault("regions", {})
        #: constraint model id -> its nominal model
        self._contacts = shared.setdefault("contacts", {})
        #: the reset screen's models not yet built: built a share a sample
        #: while every path mismatches, so that the reset does not wait for them
        self._screen_pending = list(dict.fromkeys(
            nd["models"]["constraint"] for nd in self.nodes.values() if nd["kind"] != "impact")) \
            if "constraint" in self.model_kinds and not self.exhaustive else []
        self._prototypes = shared.setdefault("prototypes", {})   # node -> prior state
        self._parts = shared.setdefault("parts", {})    # the models the prototypes share
        self._region_sigma = float(np.max(np.broadcast_to(
            np.asarray(self.noise.position, float), (d,))[:ntr]))
        self._free_nodes = frozenset(
            nid for nid, nd in self.nodes.items()
            if self.models[nd["models"]["constraint"]].get("type") == "null")
        self._init_paths(self._start_distribution(action), 0, 0.0)

    # ----------------------------------------------------------- structure
    def _start_distribution(self, action):
        if self.context_free:
            cands = [n for n, nd in self.nodes.items() if nd["kind"] != "impact"
                     and self._allowed(n, action)]
            return {n: 1.0 / len(cands) for n in cands}
        per = self.graph.document.get("start_per_action", {})
        dist = per.get(action) if action is not None else None
        return dict(dist) if dist else dict(self.graph.initial_distribution())

    def successors(self, node, action=None):
        """Nodes a change may lead to from ``node`` under the action: its action
        edges (none where the action's rollouts came to rest for good), the path
        edges where they never went, and the successors of pass-through nodes
        (impacts, which can be missed, and corners the rollouts never rested in,
        which a sliding body may cross within one sample), two levels deep."""
        action = self.action if action is None else action
        if self.context_free:
            return {n: 1.0 for n in self.nodes if n != node and self._allowed(n, action)}
        out = self._succ.get(action, {}).get(node)
        if not out:
            # a node the action's rollouts came to rest in stays; one they never
            # visited falls back on the path edges
            visited = node in self._stuck.get(action, {})
            out = {} if visited else self._succ.get(None, {}).get(node, {})
        out = dict(out)
        # an impact can be missed, and a corner the action's rollouts only passed
        # through (a 0-dimensional node they never rested in) may last no sample:
        # the successors of such pass-through nodes are one change away too
        stuck = self._stuck.get(action, {})
        frontier = list(out.items())
        for _depth in range(2):
            nxt_frontier = []
            for t, p in frontier:
                nd = self.nodes[t]
                if nd["kind"] != "impact" and not (nd.get("dimension") == 0 and
                                                   t not in stuck):
                    continue
                nxt = self._succ.get(action, {}).get(t) or self._succ.get(None, {}).get(t, {})
                for u, q in nxt.items():
                    if u not in out:
                        out[u] = p * q
                        nxt_frontier.append((u, p * q))
            frontier = nxt_frontier
        return {t: p for t, p in out.items() if self._allowed(t, action) and t != node}

    def _allowed(self, node, action):
        a = self.nodes[node].get("action")
        return a is None or a == action

    def _entry_region(self, node):
        """The partition region of a free-space node (None for other nodes)."""
        if node not in self._regions:
            part = self.nodes[node].get("partition") or {}
            self._regions[node] = EntryRegion(part["region"], self._region_sigma) \
                if part.get("region") else None
        return self._regions[node]

    def _new_path(self, node, start, ll, parent=None):
        proto = self._prototypes.get(node)         # never updated: the prior state
        if proto is None:
            proto = self._prototypes[node] = NodeEstimator(
                self.nodes[node], self.models, self.noise, self.dims, self.model_kinds,
                parts=self._parts)
        est = proto.copy()
        if "constraint" in self.model_kinds:
            est.entry = self._entry_region(node)
        det = VarianceChangeDetector(self.threshold, self.q)
        stop = None if est.at_rest else PageHinkley(self.threshold)
        path = Path(node, start, ll, est, det, start, ll, stopper=stop, stop_base=start)
        path.inherit_fit(parent, start, self.fit_samples)
        return path

    def _init_paths(self, dist, start, base_ll):
        items = sorted(dist.items(), key=lambda kv: (-kv[1], kv[0]))
        mass, chosen = 0.0, []
        for nid, p in items:
            if p <= 0 or nid not in self.nodes:
                continue
            chosen.append((nid, p))
            mass += p
            if not self.context_free and (mass >= self.p_prune or
                                          len(chosen) >= self.max_paths):
                break
        self.paths = [self._new_path(n, start, base_ll + math.log(p)) for n, p in chosen]

    # ----------------------------------------------------------- streaming
    def set_action(self, action):
        """Switch the action in force (its edges govern the next branchings)."""
        if action not in self.graph.actions:
            raise InputError([Problem("Observer.set_action()", "action",
                                      f"no action named {action!r} (the graph has "
                                      f"{', '.join(self.graph.actions)})")])
        self.action = action

    def update(self, t, position, force):
        """Feed raw sensor samples: one, or a block.

        Parameters
        ----------
        t : float or array_like, shape (n,)
            Seconds, increasing across calls.
        position, force : array_like, shape (d,) or (n, d)
            Raw positions and generalized forces in the trace's column order
            (the observer filters and decimates them itself, §7.1).

        Returns
        -------
        dict
            Node id -> probability after the samples, most probable first
            (unchanged until a block of :data:`~.signals.DECIMATION` raw samples
            completes a conditioned one).

        Examples
        --------
        >>> import numpy as np
        >>> import featuregraph as fg
        >>> g = fg.compile_graph("point-hole", rollouts=0, backprojection_cells=0)
        >>> obs = fg.Observer(g, action="down")
        >>> t = np.arange(40) / 1000.0
        >>> x = np.tile([-0.02, 0.02], (40, 1))
        >>> probs = obs.update(t, x, np.zeros((40, 2)))
        >>> abs(sum(probs.values()) - 1.0) < 1e-9
        True
        """
        one = self._one_sample(t, position, force)
        if one is not None:                 # a stream's sample: floats, not a block
            out = self.conditioner.process_one(*one)
            if out is not None:
                self.step(*out)
        else:
            t, position, force = self._samples("Observer.update()", t, position, force)
            cs = self.conditioner.process(t, position, force)
            for i in range(len(cs)):
                self.step(cs.position[i], cs.force[i], cs.velocity[i], cs.hf[i])
        # (what the last conditioned sample left: unchanged until the next)
        return self.node_probabilities() if self._probs is None else dict(self._probs)

    def feed(self, t, position, force, actions=None):
        """Feed raw samples; yields ``(t, node probabilities)`` for each conditioned
        sample they complete (a generator: the caller need keep no rows).

        Parameters
        ----------
        t : array_like, shape (n,)
        position, force : array_like, shape (n, d)
        actions : sequence of str, optional
            The action in force at each of these raw samples (switches the edges).

        Examples
        --------
        >>> import numpy as np
        >>> import featuregraph as fg
        >>> g = fg.compile_graph("point-hole", rollouts=0, backprojection_cells=0)
        >>> obs = fg.Observer(g, action="down")
        >>> t = np.arange(8) / 1000.0
        >>> rows = list(obs.feed(t, np.tile([-0.02, 0.02], (8, 1)), np.zeros((8, 2))))
        >>> [round(r[0], 3) for r in rows]                    # every fourth raw sample
        [0.003, 0.007]
        """
        t, position, force = self._samples("Observer.feed()", t, position, force)
        start = self.conditioner.samples_seen
        cs = self.conditioner.process(t, position, force)
        for k in range(len(cs)):
            if actions is not None:
                a = actions[int(cs.index[k]) - start]
                if a != self.action:
                    self.set_action(a)
            yield float(cs.t[k]), self.step(cs.position[k], cs.force[k], cs.velocity[k],
                                            cs.hf[k])

    def run(self, t, position, force, actions=None, progress=None, chunk=1 << 14):
        """Feed a whole trace; returns ``[(t, node probabilities)]`` per conditioned
        sample.

        Parameters
        ----------
        actions : sequence of str, optional
            The action in force at each raw sample (switches the edges).
        progress : callable, optional
            ``progress(done, total)`` in raw samples.
        chunk : int
            Raw samples conditioned at a time (the result does not depend on it).
        """
        t = np.asarray(t, float)
        position = np.asarray(position, float)
        force = np.asarray(force, float)
        n = len(t)
        out = []
        for i in range(0, n, chunk):
            j = min(n, i + chunk)
            out.extend(self.feed(t[i:j], position[i:j], force[i:j],
                                 None if actions is None else actions[i:j]))
            if progress is not None:
                progress(j, n)
        if progress is not None and n == 0:
            progress(n, n)
        return out

    def _one_sample(self, t, position, force):
        """One valid raw sample - a number ``t`` after the last, ``dims``
        finite positions and forces - as ``(t, positions, forces)`` floats and
        lists; None for anything else (a block, or what :meth:`_samples` will
        name as wrong)."""
        if not isinstance(t, (float, int, np.floating, np.integer)) or isinstance(t, bool):
            return None
        t = float(t)
        last = self.conditioner.last_t
        if not (math.isfinite(t) and (last is None or t > last)):
            return None
        try:
            x = np.asarray(position, float)
            f = np.asarray(force, float)
        except (TypeError, ValueError):
            return None
        if x.shape != (self.dims,) or f.shape != (self.dims,):
            return None
        x, f = x.tolist(), f.tolist()
        if not (all(map(math.isfinite, x)) and all(map(math.isfinite, f))):
            return None
        return t, x, f

    def _samples(self, where, t, position, force):
        """``(t, position, force)`` as float arrays of shapes (n,), (n, d), (n, d),
        checked: finite, ``d`` columns, ``t`` increasing (and after the last
        sample seen)."""
        problems = []
        try:
            t = np.atleast_1d(np.asarray(t, float))
            position = np.asarray(position, float).reshape(len(t), -1)
            force = np.asarray(force, float).reshape(len(t), -1)
        except (TypeError, ValueError) as exc:
            raise InputError([Problem(where, "t, position, force", "must be numbers of "
                                      f"shapes (n,), (n, {self.dims}), (n, {self.dims}): "
                                      f"{exc}")]) from None
        for name, a in (("position", position), ("force", force)):
            if a.shape[1] != self.dims:
                problems.append(Problem(where, name, f"needs {self.dims} columns "
                                        f"({', '.join(self.pos_cols)}), got {a.shape[1]}"))
        for name, a in (("t", t), ("position", position), ("force", force)):
            if not np.all(np.isfinite(a)):
                k = int(np.flatnonzero(~np.isfinite(a).reshape(len(t), -1).all(axis=1))[0])
                problems.append(Problem(where, name, f"sample {k} is not finite"))
        last = self.conditioner.last_t
        seq = t if last is None else np.concatenate([[last], t])
        if np.all(np.isfinite(seq)) and np.any(np.diff(seq) <= 0):
            k = int(np.flatnonzero(np.diff(seq) <= 0)[0])
            problems.append(Problem(where, "t", "must increase: sample "
                                    f"{k - (last is not None) + 1} at {float(seq[k + 1])!r} s "
                                    f"comes after {float(seq[k])!r} s"))
        if problems:
            raise InputError(problems)
        return t, position, force

    def observe(self, t, position, force, actions=None, progress=None, chunk=1 << 14):
        """Feed a whole trace; returns an :class:`ObservedRow` per conditioned
        sample (what :meth:`run` gives, with the fit statistic).

        Examples
        --------
        >>> import featuregraph as fg
        >>> graph = fg.compile_graph("point-hole", rollouts=0, seed=1)
        >>> trace = fg.simulate(fg.load_world("point-hole"), ["down"], seed=3)
        >>> rows = Observer(graph, action="down").observe(trace.t, trace.position, trace.force)
        >>> len(rows), any(r.unexplained for r in rows)      # its own world: every sample fits
        (125, False)
        """
        n = len(t)
        out = []
        for i in range(0, max(n, 1), chunk):
            j = min(n, i + chunk)
            out += [ObservedRow(tk, probs, self.fit, self.unexplained) for tk, probs in
                    self.feed(t[i:j], position[i:j], force[i:j],
                              None if actions is None else actions[i:j])]
            if progress is not None:
                progress(j, n)
        return out

    def step(self, x, f, v, hf):
        """One conditioned sample: update, branch on changes, prune."""
        k = self.k
        if self._bias_gain:
            f = f - self.force_bias
        self.buffer.append((k, x, f, v, hf))
        self.recent.append((k, x, f, v, hf))
        if self.exhaustive and k > 0:
            self._branch_all(k)
        spawned = []
        least = self.reset_samples if self.paths else 0     # the fewest mismatches in a row
        for p in self.paths:
            ll, z, m = p.estimator.update(x, f, v, hf)
            p.ll += ll
            p.history.append((k, p.ll))
            p.add_fit(k, p.estimator.misfit, m)
            p.mismatch = p.mismatch + 1 if m and z / m > self.reset_level else 0
            least = min(least, p.mismatch)
            stopped = p.stopper is not None and p.stopper.update(p.estimator.stop_llr)
            if p.detector.update(z, m) and m and not self.exhaustive:
                r = p.det_base + p.detector.change_index
                r = max(r, p.start + 1)
                spawned.append((p, min(r, k)))
            elif stopped and not self.exhaustive:
                # the fixed model explains the velocity better: the body may have
                # stopped (a CUSUM on the two velocity models' likelihood ratio)
                r = max(p.stop_base + p.stopper.change_index, p.start + 1)
                p.stopper.reset_statistic()
                spawned.append((p, min(r, k)))
        if least and self._screen_pending:
            self._prepare_screen(self.reset_samples - least)
        reset = bool(self.paths) and least >= self.reset_samples and not self.exhaustive
        if spawned:
            # (a reset reads every path's past: none is dropped before it)
            self._branch(spawned, k, cut=not reset)
        if reset:
            self._global_reset(k)
        self.k += 1
        self._prune()
        self._trim()
        if self._bias_gain and self.paths and self.paths[0].node in self._free_nodes:
            self.force_bias = self.force_bias + self._bias_gain * f      # re-tare (f: net)
        self.fit = self.paths[0].fit if self.paths else 0.0
        if self.fit > self.fit_level:               # the best path misfits: does any fit?
            self.fit = min(p.fit for p in self.paths)
        self.unexplained = self.fit > self.fit_level
        raw = self.raw_probabilities()
        named = next(iter(raw), None)
        self._since = self._since + 1 if named == self._named else 0
        self._named = named
        probs = self._calibrated(raw)
        for n in probs:
            self.ever.setdefault(n, k)
        self._probs = dict(probs)           # (update's answer until the next step)
        return probs

    def _branch(self, spawned, k, cut=True):
        """Spawn the successors of the alarmed paths ``spawned`` (``(path,
        change time)``) and replay them to ``k``; with ``cut``, a new path is
        dropped as soon as its :attr:`~.estimators.NodeEstimator.ll_bound`
        cannot bring it within ``gap`` of the best (the prune would drop it:
        the same beam, without the rest of its replay)."""
        index = {(p.node, p.start): p for p in self.paths}
        best = max(p.ll for p in self.paths) if cut else None
        dropped = {}                            # (node, start) -> the dropped path's start ll
        for p, r in spawned:
            base = p.ll_before(r)
            succ = dict(self.successors(p.node))
            succ.setdefault(p.node, 1.0)                  # self-restart: new parameters
            for nid, prob in sorted(succ.items()):
                init = base + (math.log(max(prob, 1e-12)) if self.transition_prior
                               and nid != p.node else 0.0)
                key = (nid, r)
                old = index.get(key)
                if old is not None:
                    if old.ll_start >= init:
                        continue
                    # a better way into the same instance: replace it
                    self.paths.remove(old)
                    del index[key]
                    if best is not None and old.ll >= best:
                        best = max((q.ll for q in self.paths), default=-math.inf)
                elif dropped.get(key, -math.inf) >= init:
                    continue                    # no better than one already dropped
                new = self._new_path(nid, r, init, parent=p)
                new.trail = (p.node, p.start, p.trail)
                # a restart that fits no better keeps counting towards a global reset
                new.mismatch = max(0, p.mismatch - (k - r + 1))
                if not self._replay(new, self.buffer, None if best is None else
                                    (best - self.gap, k)):
                    dropped[key] = init
                    continue
                if best is not None:
                    best = max(best, new.ll)
                self.paths.append(new)
                index[key] = new
            p.detector.reset_statistic()

    def _branch_all(self, k):
        """Exhaustive branching: every path may change node, or restart, at ``k``."""
        best = {}
        for p in self.paths:
            succ = dict(self.successors(p.node))
            succ.setdefault(p.node, 1.0)
            for nid, prob in succ.items():
                init = p.ll + (math.log(max(prob, 1e-12)) if self.transition_prior
                               and nid != p.node else 0.0)
                if (nid, k) not in best or best[(nid, k)][0] < init:
                    best[(nid, k)] = (init, (p.node, p.start, p.trail), p)
        for (nid, start), (init, trail, parent) in sorted(best.items(), key=lambda kv: kv[0]):
            new = self._new_path(nid, start, init, parent=parent)
            new.trail = trail
            self.paths.append(new)

    def _replay(self, path, samples, floor=None):
        """Feed a new path the buffered samples from its start on (no branching
        inside a replay: its tests are reset on an alarm).

        ``floor``, ``(level, k)``: stop, returning False, once the path's
        log-likelihood plus :attr:`~.estimators.NodeEstimator.ll_bound` for
        each sample still to come up to ``k`` lies below ``level`` (with a
        rounding margin); True when every sample was fed."""
        bound = path.estimator.ll_bound
        for kk, x, f, v, hf in samples:
            if kk < path.start:
                continue
            ll, z, m = path.estimator.update(x, f, v, hf)
            path.ll += ll
            path.history.append((kk, path.ll))
            path.add_fit(kk, path.estimator.misfit, m)
            path.mismatch = path.mismatch + 1 if m and z / m > self.reset_level else 0
            if path.detector.update(z, m):
                path.detector.reset_statistic()
            if path.stopper is not None and path.stopper.update(path.estimator.stop_llr):
                path.stopper.reset_statistic()
            if floor is not None:
                level, k = floor
                reach = path.ll + (k - kk) * bound
                if reach + BOUND_ROUNDING * (1.0 + abs(reach)) < level:
                    return False
        return True

    def _global_reset(self, k):
        """Every path mismatches: start again from every node of the action (§9.3)
        whose contacts hold at the last sample (:data:`RESET_SIGMAS`; every node
        where none does, or where the observer scores no constraints).

        The new paths start where the mismatch began (the last ``reset_samples``
        samples, which no old path explains) and are scored on them before any
        is pruned - started after them, all would tie and the beam would keep an
        arbitrary few.  Each starts with the prior ``1 / (nodes of the action)``,
        the contacts that do not hold having no probability.  The screen spares
        the replay of the nodes whose positions alone rule them out: 478 of
        peg-in-hole's nodes replayed on 50 samples took 1.9 s; the 26 whose
        contacts hold, 0.07 s.  (Nodes that held only where the window began
        would have to branch before they could name where the body is now.)"""
        self.resets += 1
        recent = list(self.recent)
        r = recent[0][0] if recent else k + 1
        before = max(self.paths, key=lambda p: (p.ll_before(r), -p.start))
        best = before.ll_before(r)
        trail = (before.node, before.start, before.trail) if before.start < r else before.trail
        nodes = [n for n, nd in self.nodes.items() if nd["kind"] != "impact"
                 and self._allowed(n, self.action)]
        # the screen reads positions: an ablation that scores no constraints skips it
        now = recent[-1][1] if recent and "constraint" in self.model_kinds else None
        held = {}                                   # constraint model id -> it holds now
        cands = [n for n in nodes if now is None or self._holds(n, now, held)] or nodes
        u = 1.0 / len(nodes)
        self.paths = []
        fresh = []
        for n in cands:
            new = self._new_path(n, r, best + math.log(u), parent=before)
            new.trail = trail
            self._replay(new, recent[:1])
            fresh.append(new)
        # the rest of the window, the best after its first sample first: the
        # best replayed so far is the floor the others are cut against
        top = -math.inf
        for new in sorted(fresh, key=lambda p: -p.ll):
            if not self._replay(new, recent[1:], (top - self.gap, k)):
                continue
            top = max(top, new.ll)
            new.mismatch = 0            # the next reset needs a new mismatch window
            self.paths.append(new)
        # the replayed samples must stay available to branch the new paths
        have = {kk for kk, *_ in self.buffer}
        self.buffer.extendleft(reversed([s for s in recent if s[0] not in have]))

    def _prepare_screen(self, samples_left):
        """Build the reset screen's nominal constraint models, an equal share
        on each of the ``samples_left`` samples before a reset can come (all
        of them on its eve): peg-in-hole's 257 take some 25 ms."""
        pending = self._screen_pending
        n = -(-len(pending) // (max(samples_left, 0) + 1))
        for mid in pending[:n]:
            if mid not in self._contacts:
                self._contacts[mid] = ConstraintModel(self.models[mid], self.noise,
                                                      self.dims, False)
        del pending[:n]

    def _holds(self, node, x, held):
        """The node's contacts hold at pose ``x`` (:data:`RESET_SIGMAS`, the
        graph's nominal geometry; free space: always), decided once per
        constraint model (``held``: model id -> the answer at ``x``)."""
        mid = self.nodes[node]["models"]["constraint"]
        if mid not in held:
            model = self._contacts.get(mid)
            if model is None:
                model = self._contacts[mid] = ConstraintModel(self.models[mid], self.noise,
                                                              self.dims, False)
            held[mid] = model.holds(x, RESET_SIGMAS)
        return held[mid]

    def _prune(self):
        if len(self.paths) < 2:                     # none, or one: kept as it is
            return
        self.paths.sort(key=lambda p: (-p.ll, p.node, p.start))
        if self.exhaustive:
            return
        best = self.paths[0].ll
        w = np.exp(np.array([p.ll - best for p in self.paths]))
        w /= w.sum()
        keep, mass = [], 0.0
        for p, wi in zip(self.paths, w):
            if p.ll < best - self.gap or len(keep) >= self.max_paths:
                break
            keep.append(p)
            mass += wi
            if mass >= self.p_prune:
                break
        self.paths = keep

    def _trim(self):
        """Drop samples no change could still be placed before."""
        if not self.paths:
            self.buffer.clear()
            return
        earliest = min(max(p.start, p.det_base + p.detector.earliest_change())
                       for p in self.paths)
        while self.buffer and self.buffer[0][0] < earliest:
            self.buffer.popleft()
        for p in self.paths:
            lo = max(p.start, p.det_base + p.detector.earliest_change()) - 1
            while len(p.history) > 1 and p.history[0][0] < lo:
                p.history.popleft()

    # ----------------------------------------------------------- results
    def path_probabilities(self):
        if len(self.paths) < 2:
            return [(p, 1.0) for p in self.paths]
        best = max(p.ll for p in self.paths)
        w = np.exp(np.array([p.ll - best for p in self.paths]))
        w /= w.sum()
        return list(zip(self.paths, w.tolist()))

    def raw_probabilities(self):
        """Node id -> the beam's probability (sum over its paths), most probable
        first: the search's own, before the graph's calibration."""
        out = {}
        for p, w in self.path_probabilities():
            out[p.node] = out.get(p.node, 0.0) + w
        return dict(sorted(out.items(), key=lambda kv: (-kv[1], kv[0])))

    def node_probabilities(self):
        """Node id -> probability, most probable first: the beam's
        (:meth:`raw_probabilities`) through the graph's calibration where it has
        one (:mod:`.calibrated`: the nodes its compile-time trials confused
        share the probability as they were confused)."""
        return self._calibrated(self.raw_probabilities())

    def _calibrated(self, raw):
        if self.calibration is None:
            return raw
        return self.calibration.apply(raw, self._since < self.calibration.fresh_samples)

    def decoded(self):
        """The best path whole (Viterbi decoding, §6.4): its instances as
        ``[(start sample index, node)]`` in time order.  Unlike the running
        node probabilities it uses every sample seen - a free-space partition
        that only the later contact tells apart is named from its start.

        Examples
        --------
        >>> import featuregraph as fg
        >>> graph = fg.compile_graph("point-hole", rollouts=0, seed=1)
        >>> trace = fg.simulate(fg.load_world("point-hole"), ["down"], seed=3)
        >>> obs = Observer(graph, action="down")
        >>> _ = obs.update(trace.t, trace.position, trace.force)
        >>> [node for _, node in obs.decoded()]
        ['free#0|f', 'free#0|m', 'E0.0.2|m', 'E0.0.2|f']
        >>> len(obs.decoded_nodes()) == obs.k
        True
        """
        if not self.paths:
            return []
        best = self.paths[0]
        out = [(best.start, best.node)]
        link = best.trail
        while link is not None:
            node, start, link = link
            if start >= out[-1][0]:
                continue
            if node == out[-1][1]:
                out[-1] = (start, node)           # a self-restart: one visit
            else:
                out.append((start, node))
        return out[::-1]

    def decoded_nodes(self):
        """:meth:`decoded` per conditioned sample seen: a node id each."""
        segs = self.decoded()
        if not segs:
            return []
        out = [segs[0][1]] * segs[0][0]
        for j, (start, node) in enumerate(segs):
            end = segs[j + 1][0] if j + 1 < len(segs) else self.k
            out.extend([node] * (end - start))
        return out

    def best(self):
        """The most probable node, or None."""
        probs = self.node_probabilities()
        return next(iter(probs), None)

    def estimates(self):
        """Contact-geometry estimates of the best path (the contacted object's pose)."""
        if not self.paths:
            return []
        return self.paths[0].estimator.parameters()
