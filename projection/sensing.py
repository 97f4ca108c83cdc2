"""Simulated sensing: a virtual fingertip producing labelled sensor traces.

The body moves as in forward projection - pymunk's generalized damper in the
plane, the quasi-static integrator in space - stepped at the sensor rate, in one
sampled world (start, obstacle poses, command directions in the cone) drawn from
the seed.  The force/torque sensor is a stiff spring-damper between robot and
fingertip (§4.3.1, eq. 4.6): the measured force is the contact force through the
second-order response ``f'' + 2 zeta w f' + w^2 f = w^2 f_contact``, so a
contact gained rings and decays (an impact, §4.3.2, Fig 7.3) and a contact lost
releases the stored energy.  Sliding adds texture and stick-slip vibration whose
variance grows with the square of the speed (eq. 4.40); moving in free space
adds a smaller vibration; both are high-frequency (differenced white noise:
what the high-frequency signal hears, little of it below the low-pass the
constraint models see); the sensor block's white noise is added last.

Labels: with a compiled graph, the true node id per sample - the manifold's
fixed or moving node, the impact node while an impact rings, the back-projection
partition in free space; without one, the contact set (``free`` or the contact
keys joined by ``+``).  Both are what the sensor can see
(:class:`~.observable.ObservableTruth`): a contact that touches without pushing
a few force sigmas is not in the set, a body creeping below a few velocity
sigmas is at rest.
"""

from __future__ import annotations

import itertools
import math
from collections import OrderedDict
from dataclasses import dataclass

import numpy as np
import shapely

from featuregraph.geometry.constraints import type_b_cotangent
from featuregraph.geometry.errors import ParameterValueError, Problem, ResourceError
from featuregraph.runtime.regions import region_geometry

from .damper import sample_rollout
from .engines import engine_for
from .observable import ObservableTruth

__all__ = ["SensorModel", "simulate_trace", "constraint_block", "random_frame",
           "polygon_contact_block"]


@dataclass(frozen=True)
class SensorModel:
    """The virtual fingertip's sensor.

    Attributes
    ----------
    natural_hz : float
        Natural frequency of the sensor's spring-damper (with the fingertip mass).
    damping_ratio : float
        ``zeta``; the ringing decays with time constant ``1 / (zeta w)`` (20 ms by
        default, the impact model's duration).
    contact_vibration : float
        Vibration while sliding at the commanded speed, in force sigmas: the
        default 4 matches the compiler's moving-contact model (+log 4).  An
        obstacle's ``texture.vibration_sigmas`` overrides it on that obstacle
        (the loudest of the obstacles in contact).
    free_vibration : float
        The same in free motion (the default 2 matches +log 2).
    bias_drift : float
        A slow drift of the sensor's bias (temperature), in force sigmas per
        minute: a linear ramp from zero along a unit direction in the noise-scaled
        force space drawn from the trace's seed (0: none).

    Examples
    --------
    >>> s = SensorModel()
    >>> s.natural_hz, s.contact_vibration > s.free_vibration
    (80.0, True)
    """

    natural_hz: float = 80.0
    damping_ratio: float = 0.0995
    contact_vibration: float = 4.0
    free_vibration: float = 2.0
    bias_drift: float = 0.0


def _second_order(natural_hz, zeta, dt):
    """Exact zero-order-hold discretisation of ``f'' + 2 z w f' + w^2 f = w^2 u``."""
    from scipy.linalg import expm
    w = 2 * math.pi * natural_hz
    A = np.array([[0.0, 1.0], [-w * w, -2 * zeta * w]])
    B = np.array([[0.0], [w * w]])
    M = np.zeros((3, 3))
    M[:2, :2] = A * dt
    M[:2, 2:] = B * dt
    E = expm(M)
    return E[:2, :2], E[:2, 2]


class _GraphLabels:
    """Node ids of a compiled graph for simulated states."""

    def __init__(self, graph_doc):
        self.nodes = {n["id"]: n for n in graph_doc["nodes"]}
        self.parts = {}
        for n in graph_doc["nodes"]:
            part = n.get("partition")
            if part and n["id"].endswith("|m"):
                self.parts.setdefault(n["action"], []).append(
                    (n["id"][:-2], n["manifold"], region_geometry(part["region"])))
        self.impact_s = 0.02
        for m in graph_doc["models"]:
            if m.get("kind") == "hf" and m.get("type") == "impact":
                self.impact_s = float(m.get("duration_s", 0.02))

    def node(self, manifold, moving, action, entry_pose):
        if manifold.startswith("free") and action in self.parts and entry_pose is not None:
            pt = shapely.Point(*entry_pose[:2])
            best, bestd = None, math.inf
            for base, mid, region in self.parts[action]:
                if mid != manifold:
                    continue
                d = region.distance(pt)
                if d < bestd:
                    best, bestd = base, d
            if best is not None:
                return f"{best}|{'m' if moving else 'f'}"
        nid = f"{manifold}|{'m' if moving else 'f'}"
        return nid if nid in self.nodes else f"{manifold}|f"


#: The last few graphs' labels (graph document id -> (document, labels)): an
#: evaluation's or a calibration's trials share one graph, whose partition
#: regions (shapely unions, 67 ms for the maze's 248) are built once.
_LABELS = OrderedDict()


def _graph_labels(graph_doc) -> _GraphLabels:
    """:class:`_GraphLabels` of ``graph_doc``, built once per document object
    (the cache holds the document, so its id is not reused while cached)."""
    hit = _LABELS.get(id(graph_doc))
    if hit is not None and hit[0] is graph_doc:
        _LABELS.move_to_end(id(graph_doc))
        return hit[1]
    labels = _GraphLabels(graph_doc)
    _LABELS[id(graph_doc)] = (graph_doc, labels)
    while len(_LABELS) > 4:
        _LABELS.popitem(last=False)
    return labels


#: Scale of the differenced vibration: Var(e_n - 2 e_(n-1) + e_(n-2)) = 6 against
#: the 2 of white noise's differences, so 1/sqrt(3) keeps the high-frequency level.
VIBRATION_SCALE = 1.0 / math.sqrt(3.0)

#: Frequency ratios of the exploratory sinusoid per translational axis (distinct,
#: so the motion explores every direction rather than a line).
EXPLORE_RATIOS = (1.0, 1.31, 1.73)


#: Most samples one simulated trace may hold (about 2.3 GiB of rows in memory).
MAX_TRACE_SAMPLES = 5_000_000
#: Memory one simulated sample takes while the trace is built (bytes).
TRACE_BYTES_PER_SAMPLE = 500


def _trace_samples(world, duration, rate, auto):
    """Samples of a trace of ``duration`` s at ``rate`` Hz, refused with the
    estimate when more than :data:`MAX_TRACE_SAMPLES`."""
    n = duration * rate
    if not n <= MAX_TRACE_SAMPLES:
        gib = n * TRACE_BYTES_PER_SAMPLE / 2 ** 30
        where = Problem(world.source, "sensor.rate_hz", "") if auto else \
            Problem("simulate()", "duration", "")
        why = (f"the body would take {duration:.3g} s to come to rest at its commanded "
               "speed" if auto else f"{duration:.3g} s")
        raise ResourceError([Problem(where.file, where.path,
                                     f"{why} at {rate:g} Hz is {n:.3g} samples, about "
                                     f"{gib:.3g} GiB of memory; at most {MAX_TRACE_SAMPLES} samples "
                                     "are simulated at once (give a shorter duration)")])
    return int(math.ceil(n))


def _drift_per_sample(sensor, seed_seq, fsig, dt):
    """The bias drift's step per sample: ``bias_drift`` force sigmas a minute
    along a seeded unit direction (its own child seed: the noise is unchanged)."""
    rate = float(sensor.bias_drift)
    if not (rate >= 0 and math.isfinite(rate)):
        raise ParameterValueError("SensorModel: bias_drift is a finite number >= 0")
    if rate == 0:
        return np.zeros(len(fsig))
    u = np.random.default_rng(seed_seq.spawn(1)[0]).standard_normal(len(fsig))
    return fsig * u / np.linalg.norm(u) * rate * dt / 60.0


#: Samples a simulated trace's sensing pass handles at once (its arrays' rows).
SENSE_BLOCK = 4096


class _Motion:
    """The first pass of :func:`simulate_trace`: the body stepped at the sensor
    rate under the scheduled actions, its pose, velocity, contact force and
    contact flag recorded per sample (arrays, no labels or noise yet)."""

    def __init__(self, world, sim, labeller, actions, forces, speeds, vmax_ref, rate,
                 hold_samples, explore):
        self.world, self.sim, self.actions, self.forces = world, sim, actions, forces
        self.labeller = labeller
        self.speeds, self.vmax_ref, self.rate, self.nh = speeds, vmax_ref, rate, hold_samples
        self.dt = 1.0 / rate
        self.explore = None
        if explore is not None:
            amp, hz = (float(v) for v in explore)
            ntr = world.kind.translation_dims
            w_exp = 2.0 * math.pi * hz * np.asarray(EXPLORE_RATIOS[:ntr])
            self.explore = (ntr, w_exp, np.asarray(world.damping, float)[:ntr] * amp * w_exp)

    def run(self, most, rest_time=None):
        """Step up to ``most`` samples; with ``rest_time``, stop once the body
        has rested that long under the last action (that sample included)."""
        dims = len(self.world.start_pose)
        self.pose, self.velocity, self.force = (np.zeros((most, dims)) for _ in range(3))
        self.contact = np.zeros(most, bool)
        self.action, self.speed, self.sliding = [], [], []
        # a labeller that reads the simulation's state beside the pose (MuJoCo's
        # obstacles in force) has it recorded with each sample it labels
        state = getattr(self.labeller, "state", None)
        self.states = {} if state is not None else None
        sim, world, actions, dt, nh = self.sim, self.world, self.actions, self.dt, self.nh
        ai, rest, last = 0, 0, len(actions) - 1
        k = -1
        for k in range(most):
            j = max(k - nh, 0)              # the motion's own step (0 while held)
            tm = j * dt
            while ai < last and tm >= actions[ai + 1][1]:
                ai += 1
                sim.set_force(self.forces[ai])
            if self.explore is not None:
                ntr, w_exp, b_exp = self.explore
                f = np.array(self.forces[ai], float)
                f[:ntr] += b_exp * np.cos(w_exp * tm)
                sim.set_force(f)
            if j:
                sim.step()
            self.pose[k] = sim.pose()
            if j:
                self.velocity[k] = v = sim.velocity()
                self.force[k] = sim.contact_force()
                self.contact[k] = sim.in_contact()
                speed = world.kind.body_speed(world, v)        # turning counts as motion
            else:
                speed = 0.0
            if state is not None and (self.contact[k] or k <= nh):
                self.states[k] = state()
            ref = self.speeds[ai] if self.speeds[ai] > 0 else self.vmax_ref
            sliding = speed > 1e-3 * ref                   # physically: vibration, rest
            self.action.append(ai)
            self.speed.append(speed / ref)
            self.sliding.append(sliding)
            if rest_time is not None and ai == last:
                rest = rest + 1 if (j and not sliding) else 0
                if rest * dt >= rest_time:
                    break
        self.samples = k + 1


class _Sensing:
    """The second pass of :func:`simulate_trace`, a block of samples at a time:
    the contact sets in force, the sensor's response, vibration and noise (the
    random draws in the order a sample-by-sample pass makes them) and the
    labels."""

    def __init__(self, world, cs, lab, sim, motion, graph_doc, sensor, rng, fsig, psig, drift):
        self.world, self.lab, self.sim, self.motion, self.sensor = world, lab, sim, motion, sensor
        self.rng, self.fsig, self.psig, self.drift = rng, fsig, psig, drift
        dims = len(world.start_pose)
        self.Ad, self.Bd = _second_order(sensor.natural_hz, sensor.damping_ratio, motion.dt)
        self.labels_g = _graph_labels(graph_doc) if graph_doc else None
        self.seen = ObservableTruth(world, cs.manifolds)
        self.mdim = {m.id: m.dimension for m in cs.manifolds}
        # a smooth stratum is labelled by its surface contacts, not its flat pieces'
        self.stratum_label = {m.id: "+".join(m.contact_keys) for m in cs.manifolds if m.members}
        self.state = np.zeros((2, dims))                 # sensor spring state per channel
        self.last_shake = np.zeros(dims)
        self.prev_manifold, self.impact_until, self.impact_from = None, -1.0, None
        self.entry, self.entry_pose = 0, None
        self._nodes, self._loudness = {}, {}

    def _contact_sets(self, lo, hi):
        """The contact keys in force per sample (touched, with contact force or
        at the motion's start, and pushing)."""
        m, nh = self.motion, self.motion.nh
        want = [k for k in range(lo, hi) if m.contact[k] or k <= nh]
        if not want:
            found = []
        elif m.states is None:
            found = self.lab.touching_many(self.sim.label_obstacles, m.pose[want])
        else:
            found = self.lab.touching_many(self.sim.label_obstacles, m.pose[want],
                                           [m.states[k] for k in want])
        touched = dict(zip(want, found))
        return [self.seen.in_force(touched.get(k, ()), m.pose[k], m.force[k])
                for k in range(lo, hi)]

    def _response(self, lo, hi):
        """The sensor's spring-damper response to the contact force (eq. 4.6)."""
        Ad, Bd, state = self.Ad, self.Bd[:, None], self.state
        out = np.empty((hi - lo, state.shape[1]))
        for i, fc in enumerate(self.motion.force[lo:hi]):
            state = Ad @ state + Bd * fc[None, :]
            out[i] = state[0]
        self.state = state
        return out

    def _vibration(self, keys, mid):
        """The vibration level in force sigmas at the commanded speed."""
        if mid.startswith("free"):
            return self.sensor.free_vibration
        key = frozenset(keys)
        level = self._loudness.get(key)
        if level is None:
            level = self._loudness[key] = self.seen.vibration_sigmas(
                keys, self.sensor.contact_vibration)
        return level

    def _label(self, k, mid, moving, ai):
        """The sample's label (the graph's node id, or the contact set)."""
        m, t = self.motion, k / self.motion.rate
        pose = m.pose[k]
        if mid != self.prev_manifold:
            prev = self.prev_manifold
            if prev is not None and mid.startswith("free"):
                self.entry, self.entry_pose = k, pose
            elif not mid.startswith("free"):
                self.entry, self.entry_pose = None, None
            if prev is not None and self.mdim.get(mid, 99) < self.mdim.get(prev, 99):
                self.impact_until = t + (self.labels_g.impact_s if self.labels_g else 0.02)
                self.impact_from = prev
            self.prev_manifold = mid
        if k == 0:
            self.entry, self.entry_pose = 0, pose
        key = (mid, moving, ai, self.entry)
        label = self._nodes.get(key)
        if label is None:
            label = self._nodes[key] = self.labels_g.node(mid, moving, m.actions[ai][0],
                                                          self.entry_pose)
        if t < self.impact_until:
            imp = f"{self.impact_from}>{mid}|i"
            if imp in self.labels_g.nodes:
                label = imp
        return label

    def block(self, lo, hi):
        """Samples ``lo`` to ``hi``: the trace's columns for them."""
        m, seen, lab, dims = self.motion, self.seen, self.lab, len(self.fsig)
        keys = self._contact_sets(lo, hi)
        mids = [lab.manifold_of(ks, m.pose[k]) for k, ks in zip(range(lo, hi), keys)]
        sliding = m.sliding[lo:hi]
        # the draws of each sample: its vibration's (when sliding), its position's, its force's
        counts = [dims * (3 if s else 2) for s in sliding]
        draws = self.rng.standard_normal(sum(counts))
        ends = np.cumsum(counts)
        starts = ends - np.asarray(counts)
        fm = self._response(lo, hi)
        for i, k in enumerate(range(lo, hi)):
            if sliding[i]:
                # vibration: variance grows with the speed squared (eq. 4.40)
                g = self._vibration(keys[i], mids[i])
                amp = math.sqrt(max(g * g - 1.0, 0.0)) * min(m.speed[k], 3.0)
                # texture vibration is high-frequency: the first difference of white
                # noise, scaled so that the raw force differences (the high-frequency
                # signal) carry g^2 times the noise's energy; below the observer's
                # low-pass corner it keeps a tenth of a white vibration's power
                shake = draws[starts[i]:starts[i] + dims]
                fm[i] = fm[i] + self.fsig * amp * VIBRATION_SCALE * (shake - self.last_shake)
                self.last_shake = shake
            else:
                self.last_shake = np.zeros(dims)
        ends = ends[:, None] + np.arange(-2 * dims, 0)[None, :]
        pos_noise, force_noise = draws[ends[:, :dims]], draws[ends[:, dims:]]
        index = np.arange(lo, hi)
        if self.labels_g is None:
            labels = [(self.stratum_label.get(mid) or "+".join(sorted(ks)))
                      if (m.contact[k] and ks) else "free"
                      for k, mid, ks in zip(range(lo, hi), mids, keys)]
        else:
            # the truth's motion: what the sensor sees
            labels = [self._label(k, mid, seen.moving(m.velocity[k]), m.action[k])
                      for k, mid in zip(range(lo, hi), mids)]
        names = [m.actions[ai][0] for ai in m.action[lo:hi]]
        return {"t": index / m.rate, "position": m.pose[lo:hi] + self.psig * pos_noise,
                "force": fm + self.fsig * force_noise + index[:, None] * self.drift,
                "true_force": m.force[lo:hi].copy(), "action": names, "label": labels}


def simulate_trace(world, cs, actions, seed=0, duration=None, graph_doc=None,
                   sensor: SensorModel = SensorModel(), rest_time=0.3, explore=None,
                   hold=0.0, engine=None):
    """Simulate a labelled sensor trace.

    Parameters
    ----------
    world : World
    cs : CSpace
        The world's C-space (labels).
    actions : list of (str, float)
        Action names and the times (s) they start; the first starts at 0.
    seed : int
    duration : float, optional
        Seconds; default: until the body has rested ``rest_time`` after the last
        action began (at most 3 scale lengths at the commanded speed; when
        exploring - the body never rests - as long as the same trace without
        exploration).
    graph_doc : dict, optional
        A compiled graph of the world: labels are its node ids.
    sensor : SensorModel
    explore : (float, float), optional
        ``(amplitude, frequency_hz)`` of a small sinusoidal exploratory motion
        added to every command (§9.1.1: 2 mm in all three directions): the
        damper is commanded the extra force ``B A w_i cos(w_i t)`` on each
        translational axis, ``w_i = 2 pi f r_i`` with the ratios
        :data:`EXPLORE_RATIOS`, so in free space the body's displacement
        oscillates with amplitude ``A`` per axis.
    hold : float
        Seconds the body is held at rest at its start pose before the first
        action begins (a recording's stationary lead-in; the sensor reads only
        its noise).  ``duration`` and the action times count from its end.
    engine : object, optional
        The physics engine (default: the world's native one,
        :func:`~.engines.engine_for`; :class:`~.mujoco_engine.MujocoEngine`).

    Returns
    -------
    dict
        ``t``, ``position`` (n, d), ``force`` (n, d), ``action`` and ``label``
        lists, ``true_force`` (the contact force before the sensor).

    Examples
    --------
    >>> import featuregraph as fg
    >>> world = fg.load_world("point-hole")
    >>> trace = simulate_trace(world, fg.compute_cspace(world), [("down", 0.0)], seed=3,
    ...                        duration=0.5)
    >>> trace["position"].shape, trace["label"][0], trace["label"][-1]     # lands on the top
    ((500, 2), 'free', 'E0.0.6')
    """
    if not actions or actions[0][1] != 0.0:
        raise ParameterValueError("simulate_trace: the first action starts at 0")
    if not (hold >= 0 and math.isfinite(hold)):
        raise ParameterValueError("simulate_trace: hold is a finite number of seconds >= 0")
    if explore is not None:
        amp, hz = (float(v) for v in explore)
        if not (amp > 0 and hz > 0 and math.isfinite(amp) and math.isfinite(hz)):
            raise ParameterValueError("simulate_trace: explore needs a positive amplitude "
                                      "and frequency")
        if duration is None:
            plain = simulate_trace(world, cs, actions, seed, None, graph_doc, sensor, rest_time,
                                   engine=engine)
            duration = len(plain["t"]) / float(world.sensor["rate_hz"])
    for name, _ in actions:
        if name not in world.actions:
            raise ParameterValueError(f"simulate_trace: unknown action {name!r}")
    ss = np.random.SeedSequence(int(seed))
    kid_world, kid_noise, *kid_actions = ss.spawn(2 + len(actions))
    first = sample_rollout(world, actions[0][0], kid_world)
    forces = [sample_rollout(world, a, k).force for (a, _), k in zip(actions, kid_actions)]
    forces[0] = first.force
    rate = float(world.sensor["rate_hz"])
    dt = 1.0 / rate
    tol = world.tol.label
    engine = engine_for(world) if engine is None else engine
    lab = engine.labeller(world, cs.manifolds, tol)
    sim = engine.simulation(world, first, lab, dt=dt, fixed_step=True)
    engine.label_within(lab, sim, tol, steps=2)
    dims = len(world.start_pose)
    speeds = [float(np.linalg.norm(world.kind.translation(f / world.damping)))
              for f in forces]
    vmax_ref = max(speeds)
    if vmax_ref <= 0:      # no action translates the body (a stop, a pure turn)
        vmax_ref = max(world.kind.body_speed(world, f / world.damping) for f in forces)
    if duration is None:
        # the body crosses the world 3 times at most; one never commanded to move
        # rests from the start
        duration = actions[-1][1] + (3.0 * world.scale / vmax_ref if vmax_ref > 0
                                     else 2.0 * rest_time)
        auto = True
    else:
        auto = False
    vmax_ref = max(vmax_ref, 1e-300)
    nh = int(round(hold * rate))
    n = _trace_samples(world, duration + nh * dt, rate, auto) - nh
    rng = np.random.default_rng(kid_noise)
    # per coordinate (a rotating polygon's torque and angle have their own)
    fsig = np.broadcast_to(np.asarray(world.sensor["force_sigma"], float), (dims,)).copy()
    psig = np.broadcast_to(np.asarray(world.sensor["position_sigma"], float), (dims,)).copy()
    drift = _drift_per_sample(sensor, kid_noise, fsig, dt)
    motion = _Motion(world, sim, lab, actions, forces, speeds, vmax_ref, rate, nh, explore)
    motion.run(n + nh, rest_time if auto else None)
    sensing = _Sensing(world, cs, lab, sim, motion, graph_doc, sensor, rng, fsig, psig, drift)
    blocks = [sensing.block(lo, min(lo + SENSE_BLOCK, motion.samples))
              for lo in range(0, motion.samples, SENSE_BLOCK)]
    return {key: (list(itertools.chain.from_iterable(b[key] for b in blocks))
                  if key in ("action", "label") else np.concatenate([b[key] for b in blocks]))
            for key in ("t", "position", "force", "true_force", "action", "label")}



def random_frame(rng, d=3):
    """A uniformly random rotation of R^d (d = 2 or 3) from a numpy Generator.

    Examples
    --------
    >>> import numpy as np
    >>> R = random_frame(np.random.default_rng(0), 3)
    >>> bool(np.allclose(R.T @ R, np.eye(3))), round(float(np.linalg.det(R)), 12)
    (True, 1.0)
    """
    if d == 2:
        a = rng.uniform(0.0, 2.0 * math.pi)
        return np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]])
    from scipy.spatial.transform import Rotation
    return Rotation.random(random_state=int(rng.integers(1 << 30))).as_matrix()


def constraint_block(rng, k, n=25, d=3, position_sigma=1e-5, force_sigma=0.0026,
                     friction=0.3, frame=None, drift_step=4e-5, tremor_step=1.5e-5,
                     normal_force=(0.2, 0.03), tremor_correlation=0.0):
    """A block of a point moved by hand against ``k`` rigid flat constraints: the
    synthetic counterpart of the thesis's hand-guided PHANToM runs (§8.1.1.2).

    The motion is a drift of ``drift_step`` per sample (10 mm/s at 250 Hz by
    default) along a random tangent direction plus a random-walk tremor of
    ``tremor_step`` in every free direction, so the block explores the whole
    tangent space (``tremor_correlation``: the AR(1) coefficient of the tremor's
    steps, 0 for white steps; a hand's tremor is smooth at 250 Hz, ~0.9, so that
    friction's direction turns slowly); the normal forces are ``N(normal_force)`` per constraint,
    Coulomb friction ``friction * sum(lambda)`` opposes the true velocity, and white
    noise of ``position_sigma`` / ``force_sigma`` is added to every sample.

    Parameters
    ----------
    rng : numpy.random.Generator
    k : int
        Constraints, 0..d (``k = d``: a fixed contact, no motion).
    frame : (d, d) array, optional
        Rotation whose first ``k`` columns are the normals (default random).

    Returns
    -------
    dict
        ``position``, ``force`` (measured, (n, d)), ``velocity`` (the true motion
        per sample), ``normals`` ((d, k)).

    Examples
    --------
    >>> import numpy as np
    >>> block = constraint_block(np.random.default_rng(0), 1, n=25)      # one flat contact
    >>> block["position"].shape, block["normals"].shape
    ((25, 3), (3, 1))
    """
    if not 0 <= k <= d:
        raise ParameterValueError(f"constraint_block: k must be in 0..{d}")
    R = random_frame(rng, d) if frame is None else np.asarray(frame, float)
    N, T = R[:, :k], R[:, k:]
    if k < d:
        u = rng.standard_normal(d - k)
        u /= np.linalg.norm(u)
        e = tremor_step * rng.standard_normal((n, d - k))
        rho = float(tremor_correlation)
        if rho:
            from scipy.signal import lfilter
            e = lfilter([math.sqrt(1.0 - rho * rho)], [1.0, -rho], e, axis=0)
        steps = drift_step * u[None, :] + e
        X = np.cumsum(steps, axis=0) @ T.T
    else:
        X = np.zeros((n, d))
    V = np.gradient(X, axis=0) if n > 1 else np.zeros_like(X)
    lam = normal_force[0] + normal_force[1] * rng.standard_normal((n, k))
    W = lam @ N.T
    if 0 < k < d and friction:
        speed = np.linalg.norm(V, axis=1, keepdims=True)
        W = W - friction * lam.sum(1, keepdims=True) * V / np.maximum(speed, 1e-300)
    return {"position": X + position_sigma * rng.standard_normal((n, d)),
            "force": W + force_sigma * rng.standard_normal((n, d)),
            "velocity": V, "normals": N}


def polygon_contact_block(rng, contacts, n=100, rotation_limit=0.3, step=1.0,
                          snr=None, push=(1.0, 0.3), rotational_stiffness=1.0):
    """Twists and wrenches of a planar body held in type B contacts (§8.1.3.5).

    A desired motion - per sample a translational step of length ``step`` in a
    random direction and a rotation step of ``2 rotation_limit / sqrt(n)``
    standard deviation, reflected to stay within ``+-rotation_limit`` radians
    (so the walk spans the range) - is turned into the
    motion that minimises the energy ``(t - t_d)^T K (t - t_d)``, ``K = diag(1, 1,
    rotational_stiffness)``, subject to the contacts (its K-orthogonal projection
    on their tangent space), and the contact wrench is a positive
    push ``N(push)`` along every cotangent (eq. 8.36).  With ``snr``, white noise is
    added as in the thesis: to the translational twist along each contact's
    normal and to the force along each contact's edge, with standard deviation
    ``rms / snr`` of the translational velocity and force (none on the rotation
    and torque).

    Parameters
    ----------
    contacts : list of (phi, p)
        One or two type B contacts: the fixed edge's normal angle and the moving
        vertex in the body frame.

    Returns
    -------
    dict
        ``theta`` (n,), ``twist``, ``wrench`` ((n, 3), measured), ``sigma_twist``,
        ``sigma_wrench`` (the noise levels, 0 without ``snr``).

    Examples
    --------
    >>> import numpy as np
    >>> block = polygon_contact_block(np.random.default_rng(0), [(0.0, np.array([0.01, 0.0]))],
    ...                               n=50)
    >>> block["wrench"].shape, block["sigma_wrench"]
    ((50, 3), 0.0)
    """
    theta = 0.0
    th, tw, wr, Ys = [], [], [], []
    Kinv = np.array([1.0, 1.0, 1.0 / rotational_stiffness])
    rot_step = 2.0 * rotation_limit / math.sqrt(n)      # a walk that spans the range
    for _ in range(n):
        Y = np.array([type_b_cotangent(f, p, theta) for f, p in contacts])     # (k, 3)
        a = rng.uniform(0.0, 2.0 * math.pi)
        td = np.array([step * math.cos(a), step * math.sin(a),
                       rot_step * rng.standard_normal()])
        for _flip in range(2):
            # energy-minimising motion on the contacts: min (t-td)^T K (t-td), Y t = 0
            A = (Y * Kinv[None, :]) @ Y.T
            t = td - Kinv * (Y.T @ np.linalg.solve(A, Y @ td))
            if abs(theta + t[2]) <= rotation_limit:
                break
            td[2] = -td[2]                               # reflect at the range's ends
        else:
            # the translation alone turns it out of range: shorten the step (a
            # scaled tangent motion is still a tangent motion)
            t = t * max(0.0, (math.copysign(rotation_limit, t[2]) - theta) / t[2])
        lam = push[0] + push[1] * np.abs(rng.standard_normal(len(contacts)))
        th.append(theta)
        tw.append(t)
        wr.append(lam @ Y)
        Ys.append(Y)
        theta += t[2]
    th, tw, wr = np.array(th), np.array(tw), np.array(wr)
    s_t = s_w = 0.0
    if snr is not None:
        # as §8.1.3.5: translational noise only (no torque error at a point
        # contact), along each contact's normal in the twist and along its edge
        # in the wrench, scaled by the rms of the translational signals
        s_t = float(np.sqrt(np.mean(np.sum(tw[:, :2] ** 2, 1)))) / snr
        s_w = float(np.sqrt(np.mean(np.sum(wr[:, :2] ** 2, 1)))) / snr
        for phi, _ in contacts:
            nc = np.array([math.cos(phi), math.sin(phi)])
            tw[:, :2] += s_t * rng.standard_normal((n, 1)) * nc[None, :]
            wr[:, :2] += s_w * rng.standard_normal((n, 1)) * np.array([-nc[1], nc[0]])[None, :]
    return {"theta": th, "twist": tw, "wrench": wr, "sigma_twist": s_t, "sigma_wrench": s_w}
