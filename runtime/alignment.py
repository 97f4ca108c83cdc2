"""A robot's recorded streams onto the observer's grid: units, frames, clocks, bias.

A bag's wrench and pose come on their own clocks and rates, in SI units and
the sensor's frame.  :func:`align_streams` turns them into the traces the
observer reads (the world's units, the world frame, the graph's sensor rate):

1. the time base is the wrench's header stamps (sorted; equal stamps merged
   into their mean); output times are seconds from the first wrench sample;
2. only the span both streams cover is kept; the run is split where either
   stream has a gap longer than :data:`~.tracefile.GAP_STEPS` of its median
   step (the observer is reset at each split);
3. each run is put on the graph's rate - the wrench's own samples when they
   come at it (their stamps may jitter), else a uniform grid by linear
   interpolation - and the pose is interpolated onto those times (linear in
   position, slerp in orientation);
4. the bias is removed in the sensor's frame (``auto``: the mean over the
   initial stationary segment, :func:`stationary_bias`), each wrench rotated
   into the world frame with the body's pose at that instant and its torque
   moved to the body's reference point (:class:`~.frames.SensorFrame`);
5. SI values are scaled to the world's ``units``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from featuregraph.geometry.errors import FormatError, InputError, ParameterValueError, Problem
from featuregraph.geometry.kinds import kind_of

from .frames import SensorFrame
from .tracefile import GAP_STEPS, MAX_RATE_SHORTFALL, RATE_WARNING_FRACTION, Trace

__all__ = ["Units", "units_of", "Bias", "stationary_bias", "align_streams", "Aligned",
           "mount_si", "generalized_scale", "RobotFrame", "sorted_merged", "MIN_BIAS_S",
           "RATE_MATCH", "STEP_RANGE"]

#: The shortest stationary segment ``--bias auto`` averages over (seconds).
MIN_BIAS_S = 0.1
#: A wrench whose median rate is within this fraction of the graph's, and
#: whose every step is within :data:`STEP_RANGE` periods, is used sample by
#: sample at its own stamps: a sensor samples on a steady clock and only its
#: stamps jitter.  Interpolating such samples would average their noise, which
#: the high-frequency models read (measured: -6 points of accuracy on
#: point-hole for 50 us of stamp jitter).  Anything else is resampled.
RATE_MATCH = 0.01
STEP_RANGE = (0.5, 1.5)
#: A pose within this many position sigmas of its first value is at rest.
REST_SIGMAS = 6.0
#: Seconds dropped from the end of the stationary segment (the motion's onset).
ONSET_S = 0.01
#: A bag's ``/tf_static`` mount and the world's are one when they differ by
#: less than this turn (rad) and shift (m): a mount typed to 7 digits.
MOUNT_TURN_TOL = 1e-6
MOUNT_SHIFT_TOL = 1e-6

_LENGTH = {"m": 1.0, "cm": 100.0, "mm": 1000.0}
_FORCE = {"N": 1.0, "mN": 1000.0}


@dataclass(frozen=True)
class Units:
    """The world's units, as scales from SI (a world value = SI value x scale).

    Examples
    --------
    >>> u = Units.of({"length": "mm", "force": "mN"})
    >>> u.length, u.force, u.torque
    (1000.0, 1000.0, 1000000.0)
    >>> u.label
    'mm, mN'
    """

    length: float = 1.0
    force: float = 1.0
    length_name: str = "m"
    force_name: str = "N"

    @classmethod
    def of(cls, units: dict) -> "Units":
        ln, fn = units.get("length", "m"), units.get("force", "N")
        return cls(_LENGTH[ln], _FORCE[fn], ln, fn)

    @property
    def torque(self) -> float:
        return self.length * self.force

    @property
    def label(self) -> str:
        return f"{self.length_name}, {self.force_name}"


def units_of(world_doc) -> Units:
    """The :class:`Units` of a world document (or a World).

    Examples
    --------
    >>> units_of({"units": {"length": "mm"}}).label
    'mm, N'
    """
    doc = getattr(world_doc, "document", world_doc)
    return Units.of(doc.get("units", {}))


@dataclass
class Bias:
    """The wrench bias removed, in the sensor's frame (N, N m), and where it
    was measured (seconds from the first wrench sample; None when given).

    Examples
    --------
    >>> print(Bias(np.array([0.5, 0, 0, 0, 0, 0.01]), 0.0, 0.25, 251))
    fx 0.5, fy 0, fz 0, tx 0, ty 0, tz 0.01 (sensor frame, N and N m): the mean over t = 0-0.25 s (251 samples at rest)
    """

    wrench: np.ndarray
    start_s: float | None = None
    end_s: float | None = None
    samples: int = 0
    names: tuple = ("fx", "fy", "fz", "tx", "ty", "tz")
    frame: str = "sensor frame, N and N m"

    def __str__(self):
        parts = ", ".join(f"{n} {v:.6g}" for n, v in zip(self.names, self.wrench))
        where = "" if self.start_s is None else (
            f": the mean over t = {self.start_s:.6g}-{self.end_s:.6g} s ({self.samples} "
            "samples at rest)")
        return f"{parts} ({self.frame}){where}"


def stationary_bias(t_s, wrench, pose_t_s, position, position_sigma_si, file):
    """The mean wrench over the initial stationary segment.

    The body is at rest while every pose sample stays within
    :data:`REST_SIGMAS` position sigmas of the first few samples' mean; the
    segment ends :data:`ONSET_S` before the first pose sample that leaves, and
    must last :data:`MIN_BIAS_S` (a recording starts with the robot at rest in
    free space, where the sensor reads only its offset and noise).

    Raises
    ------
    FormatError
        No such segment (naming how long the body was at rest).

    Examples
    --------
    >>> t = np.arange(500) / 1000.0
    >>> pos = np.zeros((500, 3)); pos[300:, 0] = (t[300:] - 0.3) * 0.1   # moves at 0.3 s
    >>> w = np.tile([0.2, 0.0, 0.0, 0.0, 0.0, 0.0], (500, 1))
    >>> b = stationary_bias(t, w, t, pos, 2e-5, "run.bag")
    >>> round(b.end_s, 3), round(float(b.wrench[0]), 9)
    (0.292, 0.2)
    """
    ref = position[:min(10, len(position))].mean(axis=0)
    away = np.linalg.norm(position - ref, axis=1) > REST_SIGMAS * position_sigma_si
    leave = pose_t_s[int(np.argmax(away))] if away.any() else pose_t_s[-1] + ONSET_S
    end = leave - ONSET_S
    use = (t_s >= t_s[0]) & (t_s <= end)
    if end - t_s[0] < MIN_BIAS_S or use.sum() < 2:
        raise FormatError([Problem(file, "--bias", f"auto: the body is at rest for only "
                                   f"{max(leave - t_s[0], 0.0):.3g} s at the start; the bias "
                                   f"needs an initial stationary segment of at least "
                                   f"{MIN_BIAS_S} s in free space (give it as --bias "
                                   "V1,...,V6, or none)")])
    return Bias(wrench[use].mean(axis=0), float(t_s[0]), float(t_s[use][-1]), int(use.sum()))


def _bias_problem(bias):
    """What is wrong with a wrench bias (None: six finite numbers)."""
    try:
        b = np.asarray(bias, float).reshape(-1)
    except (TypeError, ValueError):
        return f"must be six numbers (fx, fy, fz, tx, ty, tz), got {bias!r}"
    if len(b) != 6 or not np.all(np.isfinite(b)):
        return f"must be six finite numbers (fx, fy, fz, tx, ty, tz), got {bias!r}"
    return None


class RobotFrame:
    """One robot sample at a time into the observer's units and frame: the path
    a control loop or a ROS node takes (:meth:`Observer.update` per sample).

    Parameters
    ----------
    world_doc : dict
        The graph's world (``graph.document["world"]``): kind, units, mount.
    bias : sequence of 6 floats, optional
        The sensor's offset (sensor frame, N and N m), removed from every wrench.

    Examples
    --------
    A ``geometry_msgs`` pose and wrench (anything with their fields: rospy,
    rclpy and rosbags messages all do) into ``(pose, generalized force)``:

    >>> from types import SimpleNamespace as NS
    >>> import featuregraph as fg
    >>> frame = RobotFrame(fg.load_world("point-hole").document)
    >>> pose = NS(position=NS(x=-0.02, y=0.02, z=0.0),
    ...           orientation=NS(x=0.0, y=0.0, z=0.0, w=1.0))
    >>> wrench = NS(force=NS(x=0.0, y=0.5, z=0.0), torque=NS(x=0.0, y=0.0, z=0.0))
    >>> p, f = frame.sample(pose, wrench)
    >>> p.tolist(), f.tolist()
    ([-0.02, 0.02], [0.0, 0.5])
    """

    def __init__(self, world_doc, bias=None):
        if not (isinstance(world_doc, dict) and "dimension" in world_doc):
            raise InputError([Problem("RobotFrame()", "world_doc", "must be a world document "
                                      "(a graph's graph.document['world'], or the world "
                                      f"file's JSON), got {type(world_doc).__name__}")])
        problem = None if bias is None else _bias_problem(bias)
        if problem:
            raise InputError([Problem("RobotFrame()", "bias", problem)])
        self.kind = kind_of(world_doc)
        self.units = units_of(world_doc)
        self.frame = SensorFrame(self.kind, mount_si(world_doc, self.units))
        self.bias = np.zeros(6) if bias is None else np.asarray(bias, float).reshape(6)
        self._bias = self.bias.tolist()
        self.scale = generalized_scale(self.kind, self.units, self.kind.dof)

    def convert(self, position, quat, force, torque):
        """Arrays: positions (n, 3) m, quaternions (n, 4), wrenches (n, 3) N and
        N m in the sensor frame -> ``(poses (n, dof), generalized forces (n, dof))``
        in the world's units."""
        w = np.column_stack([np.atleast_2d(force), np.atleast_2d(torque)]) - self.bias
        g = self.frame.to_world(quat, w[:, :3], w[:, 3:]) * self.scale
        pose = self.kind.pose_from_frame(np.atleast_2d(position) * self.units.length,
                                         np.atleast_2d(quat))
        return pose, g

    def sample(self, pose, wrench):
        """One ``geometry_msgs`` Pose (or Transform: ``translation``/``rotation``)
        and Wrench -> ``(pose (dof,), generalized force (dof,))`` (a turning
        body's angle in (-pi, pi]: one sample cannot be unwrapped)."""
        p = getattr(pose, "position", None) or pose.translation
        q = getattr(pose, "orientation", None) or pose.rotation
        fo, to, b = wrench.force, wrench.torque, self._bias
        f, tau = self.frame.wrench_one((q.x, q.y, q.z, q.w), (fo.x - b[0], fo.y - b[1],
                                                            fo.z - b[2]),
                                       (to.x - b[3], to.y - b[4], to.z - b[5]))
        g = self.kind.generalized_from_wrench(np.array([f]), np.array([tau]))[0] * self.scale
        length = self.units.length
        pose_w = self.kind.pose_from_frame(np.array([[p.x * length, p.y * length,
                                                      p.z * length]]),
                                           np.array([[q.x, q.y, q.z, q.w]]))[0]
        return pose_w, g


@dataclass
class Aligned:
    """The observer's input from a robot's streams.

    Attributes
    ----------
    segments : list of Trace
        One per run between gaps, on the graph's grid, in the world's units
        and frame; ``t`` in seconds from the first wrench sample.
    notes : list of str
        What was done (rates, resampling, trimming, splits), one line each.
    bias : Bias or None

    Examples
    --------
    >>> Aligned([]).rows
    0
    """

    segments: list
    notes: list = field(default_factory=list)
    bias: Bias | None = None

    @property
    def rows(self) -> int:
        return sum(len(s) for s in self.segments)


def sorted_merged(ns, values, what, notes):
    """Stamps sorted (stable) and equal stamps merged into their mean; what was
    done is appended to ``notes``.

    Examples
    --------
    >>> notes = []
    >>> ns, v = sorted_merged([3, 1, 2, 2], np.array([[3.0], [1.0], [2.0], [4.0]]), "/w", notes)
    >>> ns.tolist(), v[:, 0].tolist(), len(notes)
    ([1, 2, 3], [1.0, 3.0, 3.0], 2)
    """
    ns = np.asarray(ns, np.int64)
    order = np.argsort(ns, kind="stable")
    if (np.diff(ns) < 0).any():
        notes.append(f"{what}: {int((np.diff(ns) < 0).sum())} stamps out of order; sorted")
    ns, values = ns[order], values[order]
    uniq, first, counts = np.unique(ns, return_index=True, return_counts=True)
    if len(uniq) < len(ns):
        notes.append(f"{what}: {len(ns) - len(uniq)} duplicate stamps merged (mean)")
        sums = np.add.reduceat(values, first, axis=0)
        values = sums / counts[:, None]
    return uniq, values


def _runs(t, pose_t, notes, what_w, what_p):
    """Index ranges of the wrench times between gaps of either stream."""
    def gaps(ts):
        d = np.diff(ts)
        return np.nonzero(d > GAP_STEPS * np.median(d))[0] if len(d) else np.zeros(0, int)
    cuts = set((gaps(t) + 1).tolist())
    for k in gaps(pose_t):
        lo, hi = pose_t[k], pose_t[k + 1]
        inside = np.nonzero((t > lo) & (t < hi))[0]
        if len(inside):
            cuts.add(int(inside[0]))
            cuts.add(int(inside[-1]) + 1)
    edges = [0, *sorted(c for c in cuts if 0 < c < len(t)), len(t)]
    runs = [(a, b) for a, b in zip(edges[:-1], edges[1:]) if b - a >= 2]
    for (a, b), (c, _) in zip(runs[:-1], runs[1:]):
        notes.append(f"gap between t = {t[b - 1]:.6g} and {t[c]:.6g} s ({what_w} or "
                     f"{what_p}): the observer is reset there (output column segment)")
    return runs


def _grid(t, rate_hz):
    """The run's own samples when they come at ``rate_hz`` (median step within
    :data:`RATE_MATCH`, no step outside :data:`STEP_RANGE` periods: stamps that
    jitter around a sensor's steady clock), else a uniform grid at ``rate_hz``
    over the run's span; and whether they are the run's own."""
    period = 1.0 / rate_hz
    d = np.diff(t)
    if abs(float(np.median(d)) * rate_hz - 1.0) <= RATE_MATCH and \
            STEP_RANGE[0] * period < d.min() and d.max() < STEP_RANGE[1] * period:
        return t, True
    n = int(np.floor((t[-1] - t[0]) * rate_hz + 1e-9)) + 1
    return t[0] + np.arange(n) / rate_hz, False


def _check_rate(t, rate_hz, file, notes):
    got = 1.0 / float(np.median(np.diff(t)))
    if got * MAX_RATE_SHORTFALL < rate_hz:
        raise FormatError([Problem(file, "--wrench-topic", f"the wrench comes at {got:.4g} Hz "
                                   f"(median step); the graph's sensor runs at {rate_hz:.4g} "
                                   f"Hz, more than {MAX_RATE_SHORTFALL:g} times faster: "
                                   "resampling would invent the samples between")])
    if abs(got - rate_hz) > RATE_WARNING_FRACTION * rate_hz:
        notes.append(f"the wrench comes at {got:.4g} Hz, the graph's sensor at {rate_hz:.4g} "
                     "Hz: resampled onto the graph's rate")


def _interp(grid, t, values):
    return np.column_stack([np.interp(grid, t, values[:, j]) for j in range(values.shape[1])])


def _overlap(w_s, p_s, file):
    lo, hi = max(w_s[0], p_s[0]), min(w_s[-1], p_s[-1])
    keep = (w_s >= lo) & (w_s <= hi)
    if keep.sum() < 2:
        raise FormatError([Problem(file, "--pose-topic", f"no time overlap between the wrench "
                                   f"(t = {w_s[0]:.6g}-{w_s[-1]:.6g} s) and the pose "
                                   f"(t = {p_s[0]:.6g}-{p_s[-1]:.6g} s), seconds from the "
                                   "first wrench sample")])
    return keep, lo, hi


def align_streams(streams, world_doc, *, bias="none", action=None, file="(bag)",
                  topics=("wrench", "pose")) -> Aligned:
    """The observer's traces from a bag's streams (the module's steps 1-5).

    Parameters
    ----------
    streams : BagStreams
    world_doc : dict
        The graph's world (kind, units, ``sensor.rate_hz``, ``sensor.mount``).
    bias : "none" or "auto" or sequence of 6 floats
        The sensor-frame wrench bias (N, N m) to remove.
    action : str, optional
        The action in force before the first action message (default: the
        world's first action).
    file : str
        The bag's name in messages.
    topics : (str, str)
        The wrench and pose topics' names, for messages.

    Returns
    -------
    Aligned

    Examples
    --------
    >>> import featuregraph as fg
    >>> from featuregraph.runtime.bags import BagStreams
    >>> doc = fg.load_world("point-hole").document
    >>> t = np.arange(0, 200_000_000, 1_000_000)               # 200 samples at 1 kHz
    >>> f = np.tile([0.0, 0.3, 0.0], (200, 1))
    >>> s = BagStreams(t, f, np.zeros((200, 3)), t[::2], np.zeros((100, 3)),
    ...                np.tile([0.0, 0.0, 0.0, 1.0], (100, 1)))
    >>> a = align_streams(s, doc)
    >>> len(a.segments), a.segments[0].force[0]
    (1, array([0. , 0.3]))
    """
    rate = float(world_doc["sensor"]["rate_hz"])
    kind = kind_of(world_doc)
    units = units_of(world_doc)
    notes = list(streams.notes)
    received = streams.wrench_received_ns
    rec0 = int(received.min()) if received is not None else 0
    rec = (streams.wrench_ns if received is None else received) - rec0
    w_ns, wrench = sorted_merged(streams.wrench_ns,
                                 np.column_stack([streams.force, streams.torque,
                                                  rec.astype(float)]), topics[0], notes)
    wrench, rec = wrench[:, :6], wrench[:, 6]
    p_ns, pose7 = sorted_merged(streams.pose_ns,
                                np.column_stack([streams.position, streams.quat]),
                                topics[1], notes)
    position, quat = pose7[:, :3], pose7[:, 3:] / np.linalg.norm(pose7[:, 3:], axis=1)[:, None]
    t0 = w_ns[0]
    w_s = (w_ns - t0) / 1e9
    p_s = (p_ns - t0) / 1e9
    keep, lo, hi = _overlap(w_s, p_s, file)
    if not keep.all():
        notes.append(f"{int((~keep).sum())} wrench samples outside the pose's span "
                     f"(t = {lo:.6g}-{hi:.6g} s) dropped")
    w_s, wrench, rec = w_s[keep], wrench[keep], rec[keep]
    _check_rate(w_s, rate, file, notes)
    found = _bias(bias, w_s, wrench, p_s, position, world_doc, units, file)
    robot = RobotFrame(_with_bag_mount(world_doc, streams, units, notes), bias=found.wrench)
    segments, resampled = [], 0
    for a, b in _runs(w_s, p_s, notes, topics[0], topics[1]):
        grid, own = _grid(w_s[a:b], rate)
        resampled += not own
        seg_w = wrench[a:b] if own else _interp(grid, w_s[a:b], wrench[a:b])
        seg_rec = rec[a:b] if own else np.interp(grid, w_s[a:b], rec[a:b])
        pos, q = _pose_at(grid, p_s, position, quat)
        pose, g = robot.convert(pos, q, seg_w[:, :3], seg_w[:, 3:])
        pose = _near_start_angle(kind, pose, world_doc)
        segments.append(Trace(grid, pose, g,
                              _actions_at(seg_rec + rec0, streams, action, world_doc, file,
                                          notes), None,
                              position_columns=kind.position_columns,
                              force_columns=kind.force_columns))
    if resampled:
        notes.append(f"{resampled} of {len(segments)} run{'s' if len(segments) > 1 else ''} "
                     f"resampled onto a uniform {rate:g} Hz grid (linear interpolation)")
    given = not (isinstance(bias, str) and bias == "none")
    return Aligned(segments, notes, found if given else None)


def _with_bag_mount(world_doc, streams, units, notes):
    """The world, with the sensor's mount from the bag's static transforms
    where the world has none: the transform whose child is the wrench's
    frame (a robot's ``/tf_static`` holds it).  Where both have one and they
    differ, the world's is kept and a note says so."""
    tf = streams.static.get(streams.wrench_frame or "")
    if tf is None:
        return world_doc
    rpy = [float(v) for v in Rotation.from_quat(tf["quat"]).as_euler("xyz")]
    given = world_doc["sensor"].get("mount")
    where = f"{tf['parent'] or '?'} -> {streams.wrench_frame}"
    text = (f"xyz {' '.join(f'{v:.6g}' for v in tf['xyz'])} m, "
            f"rpy {' '.join(f'{v:.6g}' for v in rpy)} rad")
    if given is None:
        notes.append(f"the sensor's mount taken from the bag's /tf_static ({where}): {text}")
        mount = {"xyz": [v * units.length for v in tf["xyz"]], "rpy": rpy}
        return {**world_doc, "sensor": {**world_doc["sensor"], "mount": mount}}
    ours = mount_si(world_doc, units)
    turn = (Rotation.from_euler("xyz", ours["rpy"]).inv() *
            Rotation.from_quat(tf["quat"])).magnitude()
    if turn > MOUNT_TURN_TOL or np.linalg.norm(np.subtract(ours["xyz"], tf["xyz"])) > \
            MOUNT_SHIFT_TOL:
        notes.append(f"the bag's /tf_static mount ({where}: {text}) differs from the graph's "
                     f"world's (xyz {' '.join(f'{v:.6g}' for v in ours['xyz'])} m, rpy "
                     f"{' '.join(f'{v:.6g}' for v in ours['rpy'])} rad); the world's is used")
    return world_doc


def _bias(bias, w_s, wrench, p_s, position, world_doc, units, file):
    if isinstance(bias, str) and bias == "none":
        return Bias(np.zeros(6))
    if isinstance(bias, str) and bias == "auto":
        sigma = float(np.min(np.asarray(world_doc["sensor"]["position_sigma"], float)))
        return stationary_bias(w_s, wrench, p_s, position, sigma / units.length, file)
    vals = np.asarray(bias, float)
    if vals.shape != (6,) or not np.isfinite(vals).all():
        raise ParameterValueError("align_streams: bias is 'none', 'auto' or 6 finite numbers "
                                  "(fx, fy, fz, tx, ty, tz in the sensor frame)")
    return Bias(vals)


def mount_si(world_doc, units, mount=None):
    """A mount (default: the world's ``sensor.mount``) with its origin in metres.

    Examples
    --------
    >>> doc = {"sensor": {"mount": {"xyz": [0, 0, 20], "rpy": [0, 0, 0]}}}
    >>> mount_si(doc, Units.of({"length": "mm"}))["xyz"]
    [0.0, 0.0, 0.02]
    """
    mount = world_doc["sensor"].get("mount") if mount is None else mount
    if mount is None:
        return None
    return {"xyz": [v / units.length for v in mount["xyz"]], "rpy": mount["rpy"]}


def _pose_at(grid, p_s, position, quat):
    pos = _interp(grid, p_s, position)
    slerp = Slerp(p_s, Rotation.from_quat(quat))
    return pos, slerp(np.clip(grid, p_s[0], p_s[-1])).as_quat()


def _near_start_angle(kind, pose, world_doc):
    """A turning kind's angles shifted by whole turns to start nearest the
    world's start angle."""
    start = np.asarray(world_doc["start"]["pose"], float)
    if pose.shape[1] <= kind.translation_dims:
        return pose
    j = kind.translation_dims
    turns = np.round((start[j] - pose[0, j]) / (2 * np.pi))
    pose[:, j] += 2 * np.pi * turns
    return pose


def generalized_scale(kind, units, dof):
    """Per coordinate, world units of generalized force per SI unit.

    Examples
    --------
    >>> import featuregraph as fg
    >>> kind = fg.load_world("peg-in-hole").kind
    >>> generalized_scale(kind, Units.of({"length": "mm", "force": "N"}), 3)
    array([   1.,    1., 1000.])
    """
    scale = np.full(dof, units.force)
    scale[kind.translation_dims:] = units.torque
    return scale


def _actions_at(received_ns, streams, default, world_doc, file, notes):
    """The action in force at each sample: the last action message received at
    or before the sample's wrench was (both on the receive clock); before the
    first, ``default`` (else the world's first action)."""
    names = [a["name"] for a in world_doc["actions"]]
    first = default if default is not None else names[0]
    if not len(streams.action_ns):
        return None if default is None else [first] * len(received_ns)
    for a in streams.action:
        if a not in names:
            raise FormatError([Problem(file, "--action-topic", f"unknown action {a!r} (the "
                                       f"graph has {', '.join(names)})")])
    k = np.searchsorted(streams.action_ns, np.round(received_ns).astype(np.int64),
                        side="right") - 1
    before = int((k < 0).sum())
    if before:
        notes.append(f"{before} samples before the first action message take the action "
                     f"{first!r}" + ("" if default is not None else " (the graph's first; "
                                      "--action sets it)"))
    return [streams.action[i] if i >= 0 else first for i in k]
