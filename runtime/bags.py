"""ROS bags in and out, with the ``rosbags`` package (pure Python, no ROS).

:func:`read_bag` reads a wrench topic, a pose topic and optionally an action
topic from a ROS 1 ``.bag``, a ROS 2 bag folder (``metadata.yaml`` with
``.db3`` or ``.mcap`` storage) or one ``.mcap``/``.db3`` file, into
:class:`BagStreams`: header stamps as the time base (the receive time where a
message has no stamp or a zero one, with a note), in the bag's order
(:func:`~.alignment.align_streams` sorts them and merges duplicate stamps).
:func:`write_bag` writes a trace as a robot would have recorded it, for tests
and for users' pipelines.  Message types:

- wrench: ``geometry_msgs/WrenchStamped`` or ``geometry_msgs/Wrench``;
- pose: ``geometry_msgs/PoseStamped``, ``geometry_msgs/TransformStamped`` or
  ``tf2_msgs/TFMessage`` (the pose topic given as ``/tf:CHILD_FRAME``: that
  frame's transforms from their parent, which is taken as the world's frame;
  chains of transforms are not composed);
- action: ``std_msgs/String`` (the action in force from each message on).

Everything is SI as ROS has it (REP 103); :mod:`~featuregraph.runtime.alignment`
converts to the world's units.
"""

from __future__ import annotations

import contextlib
import shutil
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from featuregraph.geometry.errors import FormatError, ParameterValueError, Problem

__all__ = ["BagStreams", "read_bag", "write_bag", "is_bag", "BAG_FORMATS", "WRENCH_TYPES",
           "POSE_TYPES", "ACTION_TYPES", "MAX_BAG_MESSAGES", "TF_STATIC", "FRAMES"]

WRENCH_TYPES = ("geometry_msgs/msg/WrenchStamped", "geometry_msgs/msg/Wrench")
POSE_TYPES = ("geometry_msgs/msg/PoseStamped", "geometry_msgs/msg/TransformStamped",
              "tf2_msgs/msg/TFMessage")
ACTION_TYPES = ("std_msgs/msg/String",)
TF_TYPE = "tf2_msgs/msg/TFMessage"
#: The topic of static transforms: a sensor's mount, where a bag has it.
TF_STATIC = "/tf_static"
#: The frames :func:`write_bag` names: the world, the moving body, the sensor.
FRAMES = ("world", "body", "sensor")
#: ``simulate --format`` values that write bags.
BAG_FORMATS = ("rosbag1", "rosbag2", "mcap")
#: Most wrench and pose messages one bag may hand to the observer (about 200
#: bytes each in memory while it is aligned: 4 GB).
MAX_BAG_MESSAGES = 20_000_000
BYTES_PER_MESSAGE = 200


def is_bag(path) -> bool:
    """Whether ``path`` names a bag (a ``.bag``, ``.mcap`` or ``.db3`` file, or a
    folder with ``metadata.yaml``) rather than a trace CSV.

    Examples
    --------
    >>> is_bag("run.bag"), is_bag("run.mcap"), is_bag("trace.csv")
    (True, True, False)
    """
    p = Path(path)
    return p.suffix in (".bag", ".mcap", ".db3") or (p / "metadata.yaml").is_file()


@dataclass
class BagStreams:
    """The streams read from a bag (stamps in nanoseconds, SI values).

    Attributes
    ----------
    wrench_ns : numpy.ndarray
        int64 stamps, shape (n,).
    force, torque : numpy.ndarray
        The wrench in the sensor's frame, (n, 3), N and N m.
    pose_ns : numpy.ndarray
    position : numpy.ndarray
        (m, 3), metres.
    quat : numpy.ndarray
        (m, 4), ``(x, y, z, w)``.
    action_ns : numpy.ndarray
        The action messages' receive times (``std_msgs/String`` has no stamp).
    action : list of str
    notes : list of str
        What was done to the stamps (receive times used).
    wrench_received_ns : numpy.ndarray or None
        The wrench messages' receive times: the clock the action messages are
        placed on (None: the stamps).
    wrench_frame : str or None
        The wrench's ``header.frame_id`` (its first message's).
    static : dict
        The bag's static transforms (``/tf_static``): child frame ->
        ``{"parent", "xyz" (m), "quat" (x, y, z, w)}``.

    Examples
    --------
    >>> t = np.arange(3, dtype=np.int64) * 1_000_000
    >>> s = BagStreams(t, np.zeros((3, 3)), np.zeros((3, 3)), t, np.zeros((3, 3)),
    ...                np.tile([0.0, 0.0, 0.0, 1.0], (3, 1)))
    >>> len(s.wrench_ns), s.action
    (3, [])
    """

    wrench_ns: np.ndarray
    force: np.ndarray
    torque: np.ndarray
    pose_ns: np.ndarray
    position: np.ndarray
    quat: np.ndarray
    action_ns: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    action: list = field(default_factory=list)
    notes: list = field(default_factory=list)
    wrench_received_ns: np.ndarray | None = None
    wrench_frame: str | None = None
    static: dict = field(default_factory=dict)


def _stamp_ns(msg, received):
    header = getattr(msg, "header", None)
    if header is None:
        return received, False
    ns = int(header.stamp.sec) * 1_000_000_000 + int(header.stamp.nanosec)
    return (ns, True) if ns != 0 else (received, False)


def _wrench_row(msg):
    w = getattr(msg, "wrench", msg)
    return (w.force.x, w.force.y, w.force.z, w.torque.x, w.torque.y, w.torque.z)


def _pose_rows(msg, child):
    """(stamp source message, translation, rotation) of each pose in ``msg``."""
    if hasattr(msg, "transforms"):                      # TFMessage
        return [(tf, tf.transform.translation, tf.transform.rotation)
                for tf in msg.transforms if tf.child_frame_id.lstrip("/") == child]
    if hasattr(msg, "transform"):                       # TransformStamped
        return [(msg, msg.transform.translation, msg.transform.rotation)]
    return [(msg, msg.pose.position, msg.pose.orientation)]   # PoseStamped


def _info_type(topics, name):
    """The message type of topic ``name`` (None when the bag has no such topic)."""
    info = topics.get(name)
    return None if info is None else info.msgtype


def _count(n):
    return f"{n} message{'s' if n != 1 else ''}"


class _Topic:
    """One topic of the bag, checked: its connections and message type."""

    def __init__(self, reader, spec, allowed, flag, file, notes=None):
        topics = reader.topics
        listing = "; ".join(f"{t} ({i.msgtype.replace('/msg/', '/')}, {_count(i.msgcount)})"
                            for t, i in sorted(topics.items())) or "none"
        if spec is None:
            # the bag's only topic of such messages needs no flag (a tf2 topic does:
            # it names its frames)
            only = [t for t, i in sorted(topics.items())
                    if i.msgtype in allowed and i.msgtype != TF_TYPE]
            if len(only) != 1:
                kinds = " or ".join(t.replace("/msg/", "/") for t in allowed)
                raise FormatError([Problem(file, flag, f"needed for a bag: the topic of "
                                           f"{kinds} messages; the bag's topics: {listing}")])
            spec = only[0]
            if notes is not None:
                notes.append(f"{flag} not given: the bag's one "
                             f"{topics[spec].msgtype.replace('/msg/', '/')} topic {spec!r} "
                             "is used")
        name, _, child = spec.partition(":")      # ROS names have no ':'
        if child and _info_type(topics, name) not in (None, "tf2_msgs/msg/TFMessage"):
            raise FormatError([Problem(file, flag, f"{spec!r}: ':CHILD_FRAME' names a frame "
                                       f"of a tf2_msgs/TFMessage topic; {name!r} has "
                                       f"{_info_type(topics, name)} messages")])
        self.name, self.child, self.flag = name, child.lstrip("/"), flag
        if name not in topics:
            raise FormatError([Problem(file, flag, f"no topic {name!r} in the bag; its "
                                       f"topics: {listing}")])
        info = topics[name]
        if info.msgtype not in allowed:
            raise FormatError([Problem(file, flag, f"topic {name!r} has messages of type "
                                       f"{info.msgtype}; {flag} takes "
                                       f"{', '.join(t.replace('/msg/', '/') for t in allowed)}")])
        if info.msgtype == "tf2_msgs/msg/TFMessage" and not self.child:
            raise FormatError([Problem(file, flag, f"topic {name!r} carries tf2 transforms: "
                                       f"name the body's frame as {name}:CHILD_FRAME")])
        self.msgtype = info.msgtype
        self.connections = [c for c in reader.connections if c.topic == name]
        self.count = info.msgcount


def _open_reader(path, file):
    from rosbags.highlevel import AnyReader, AnyReaderError
    from rosbags.typesys import Stores, get_typestore
    store = Stores.ROS1_NOETIC if Path(path).suffix == ".bag" else Stores.ROS2_HUMBLE
    try:
        reader = AnyReader([Path(path)], default_typestore=get_typestore(store))
        reader.open()
    except (AnyReaderError, OSError, ValueError, KeyError) as exc:
        raise FormatError([Problem(file, "(file)", f"not a readable ROS bag: {exc}")]) from None
    return reader


def _read_topic(reader, topic, row_of, file, notes, progress=None):
    """(stamps, rows, receive times) of one topic; ``row_of(msg)`` gives a list
    of (stamp source, row); ``progress()`` after every 4096 messages."""
    stamps, rows, received_ns, unstamped = [], [], [], 0
    for n, (conn, received, raw) in enumerate(reader.messages(connections=topic.connections)):
        if progress is not None and n % 4096 == 4095:
            progress(4096)
        try:
            msg = reader.deserialize(raw, conn.msgtype)
        except Exception as exc:  # rosbags raises its own errors for broken data
            raise FormatError([Problem(file, topic.flag, f"topic {topic.name!r}: a message "
                                       f"that cannot be read ({exc})")]) from None
        for src, row in row_of(msg):
            ns, stamped = _stamp_ns(src, received)
            unstamped += not stamped
            stamps.append(ns)
            rows.append(row)
            received_ns.append(received)
    if unstamped:
        notes.append(f"{topic.name}: {unstamped} message{'s' if unstamped > 1 else ''} "
                     "without a header stamp (or a zero one): their receive time is used")
    return stamps, rows, received_ns


def _check_size(topics, file):
    n = sum(t.count for t in topics)
    if n > MAX_BAG_MESSAGES:
        raise FormatError([Problem(file, "(file)", f"{n} wrench and pose messages would take "
                                   f"about {n * BYTES_PER_MESSAGE / 2 ** 30:.1f} GiB to align; "
                                   f"at most {MAX_BAG_MESSAGES} are read (split the bag, "
                                   "e.g. with rosbags' tools)")])


def read_bag(path, wrench_topic, pose_topic, action_topic=None, *,
             display_name=None, progress=None) -> BagStreams:
    """Read the wrench, pose and action streams of a bag.

    Parameters
    ----------
    path : str or os.PathLike
        A ``.bag``, ``.mcap`` or ``.db3`` file or a ROS 2 bag folder.
    wrench_topic, pose_topic : str or None
        Topic names; a tf2 pose topic as ``/tf:CHILD_FRAME``.  None: the
        bag's only topic of such messages (a note says which).
    action_topic : str, optional
    display_name : str, optional
        The bag's name in messages.
    progress : callable, optional
        ``progress(messages read, messages to read)`` as the topics are read.

    Returns
    -------
    BagStreams

    Raises
    ------
    FormatError
        Not a bag; a topic missing (the bag's topics and types listed), of the
        wrong type, or without messages (a pose topic needs two).

    Examples
    --------
    >>> import os, tempfile
    >>> import featuregraph as fg
    >>> tr = fg.simulate("point-hole", ["down"], seed=1, duration=0.05)
    >>> bag = os.path.join(tempfile.mkdtemp(), "run.bag")
    >>> write_bag(tr, bag, "rosbag1", world=fg.load_world("point-hole"))
    >>> s = read_bag(bag, "/wrench", "/pose", "/action")
    >>> s.force.shape, s.position.shape, s.action[:1]
    ((50, 3), (50, 3), ['down'])
    """
    file = display_name or str(path)
    if not Path(path).exists():
        raise FormatError([Problem(file, "(file)", "no such file or folder")])
    reader = _open_reader(path, file)
    try:
        return _read_streams(reader, wrench_topic, pose_topic, action_topic, file, progress)
    finally:
        with contextlib.suppress(Exception):
            reader.close()


def _read_streams(reader, wrench_topic, pose_topic, action_topic, file, progress=None):
    if reader.message_count == 0:
        raise FormatError([Problem(file, "(file)", "the bag has no messages")])
    notes = []
    wt = _Topic(reader, wrench_topic, WRENCH_TYPES, "--wrench-topic", file, notes)
    pt = _Topic(reader, pose_topic, POSE_TYPES, "--pose-topic", file, notes)
    at = None if action_topic is None else \
        _Topic(reader, action_topic, ACTION_TYPES, "--action-topic", file)
    _check_size([wt, pt], file)
    total, done = wt.count + pt.count, [0]

    def tick(n):
        done[0] = min(done[0] + n, total)
        progress(done[0], total)
    step = None if progress is None else tick
    frames = []                     # the wrench's frame, from its first message as it is read

    def wrench_rows(m):
        if not frames:
            header = getattr(m, "header", None)
            frames.append(None if header is None else str(header.frame_id).lstrip("/") or None)
        return [(m, _wrench_row(m))]
    w_ns, w_rows, w_received = _read_topic(reader, wt, wrench_rows, file,
                                           notes, step)
    p_ns, p_rows, _ = _read_topic(reader, pt, lambda m: [
        (src, (tr.x, tr.y, tr.z, q.x, q.y, q.z, q.w)) for src, tr, q in _pose_rows(m, pt.child)],
        file, notes, step)
    if progress is not None:
        progress(total, total)
    _need(len(w_ns), 1, wt, file)
    _need(len(p_ns), 2, pt, file)
    w_ns, w = np.asarray(w_ns, np.int64), np.asarray(w_rows, float)
    p_ns, p = np.asarray(p_ns, np.int64), np.asarray(p_rows, float)
    if len(np.unique(p_ns)) < 2:
        raise FormatError([Problem(file, "--pose-topic", f"topic {pt.name!r}: its "
                                   f"{_count(len(p_ns))} share one stamp: at least 2 "
                                   "distinct stamps needed (a pose is interpolated between "
                                   "two)")])
    _finite(w, wt, file)
    _finite(p, pt, file)
    quat = p[:, 3:]
    norm = np.linalg.norm(quat, axis=1)
    if (norm < 0.5).any():
        raise FormatError([Problem(file, "--pose-topic", f"topic {pt.name!r}: an orientation "
                                   "that is not a unit quaternion (norm "
                                   f"{float(norm.min()):.3g})")])
    streams = BagStreams(w_ns, w[:, :3], w[:, 3:], p_ns, p[:, :3], quat / norm[:, None],
                         notes=notes, wrench_received_ns=np.asarray(w_received, np.int64),
                         wrench_frame=frames[0] if frames else None,
                         static=_static(reader, notes))
    if at is not None:
        a_ns, texts = [], []
        for conn, received, raw in reader.messages(connections=at.connections):
            a_ns.append(received)
            texts.append(str(reader.deserialize(raw, conn.msgtype).data).strip())
        order = np.argsort(np.asarray(a_ns, np.int64), kind="stable")
        streams.action_ns = np.asarray(a_ns, np.int64)[order]
        streams.action = [texts[i] for i in order]
    return streams


def _static(reader, notes):
    """The bag's ``/tf_static`` transforms by child frame (the last of each)."""
    conns = [c for c in reader.connections if c.topic == TF_STATIC and c.msgtype == TF_TYPE]
    out = {}
    for conn, _, raw in reader.messages(connections=conns) if conns else ():
        try:
            msg = reader.deserialize(raw, conn.msgtype)
        except Exception as exc:  # rosbags raises its own errors for broken data
            notes.append(f"{TF_STATIC}: a message that cannot be read was skipped ({exc})")
            continue
        for tf in msg.transforms:
            tr, q = tf.transform.translation, tf.transform.rotation
            out[str(tf.child_frame_id).lstrip("/")] = {
                "parent": str(tf.header.frame_id).lstrip("/"),
                "xyz": [float(tr.x), float(tr.y), float(tr.z)],
                "quat": [float(q.x), float(q.y), float(q.z), float(q.w)]}
    return out


def _need(n, least, topic, file):
    if n < least:
        what = "no messages" if n == 0 else f"{n} message{'s' if n > 1 else ''}"
        extra = f" for frame {topic.child!r}" if topic.child else ""
        raise FormatError([Problem(file, topic.flag, f"topic {topic.name!r} has {what}{extra}: "
                                   f"at least {least} needed"
                                   + (" (a pose is interpolated between two)" if least == 2
                                      else ""))])


def _finite(values, topic, file):
    bad = ~np.isfinite(values).all(axis=1)
    if bad.any():
        raise FormatError([Problem(file, topic.flag, f"topic {topic.name!r}: {int(bad.sum())} "
                                   "messages with values that are not finite")])


# ---------------------------------------------------------------- writing
def _typestore(fmt):
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore
    store = get_typestore(Stores.ROS1_NOETIC if fmt == "rosbag1" else Stores.ROS2_HUMBLE)
    if TF_TYPE not in store.types:          # ROS 1's base types have no tf2_msgs
        store.register(get_types_from_msg("geometry_msgs/TransformStamped[] transforms",
                                          TF_TYPE))
    return store


class _BagWriter:
    """A rosbags writer for one of :data:`BAG_FORMATS` into a new ``path``."""

    def __init__(self, path, fmt):
        from rosbags.rosbag1 import Writer as Writer1
        from rosbags.rosbag2 import StoragePlugin, Writer as Writer2
        self.fmt, self.store = fmt, _typestore(fmt)
        if fmt == "rosbag1":
            self.writer = Writer1(Path(path))
        else:
            plugin = StoragePlugin.MCAP if fmt == "mcap" else StoragePlugin.SQLITE3
            self.writer = Writer2(Path(path), version=9, storage_plugin=plugin)
        self.writer.open()
        self.conns = {}

    def add(self, topic, msgtype):
        self.conns[topic] = (self.writer.add_connection(topic, msgtype, typestore=self.store),
                             msgtype)

    def write(self, topic, ns, msg):
        conn, msgtype = self.conns[topic]
        data = (self.store.serialize_ros1(msg, msgtype) if self.fmt == "rosbag1"
                else self.store.serialize_cdr(msg, msgtype))
        self.writer.write(conn, int(ns), data)

    def close(self):
        self.writer.close()


def _messages(store):
    t = store.types
    return {k: t[f"{k.split('/')[0]}/msg/{k.split('/')[1]}"] for k in (
        "builtin_interfaces/Time", "std_msgs/Header", "geometry_msgs/Vector3",
        "geometry_msgs/Wrench", "geometry_msgs/WrenchStamped", "geometry_msgs/Point",
        "geometry_msgs/Quaternion", "geometry_msgs/Pose", "geometry_msgs/PoseStamped",
        "geometry_msgs/Transform", "geometry_msgs/TransformStamped", "tf2_msgs/TFMessage",
        "std_msgs/String")}


def _header(m, store_is_ros1, ns, frame):
    stamp = m["builtin_interfaces/Time"](sec=int(ns // 1_000_000_000),
                                         nanosec=int(ns % 1_000_000_000))
    if store_is_ros1:
        return m["std_msgs/Header"](seq=0, stamp=stamp, frame_id=frame)
    return m["std_msgs/Header"](stamp=stamp, frame_id=frame)


def write_bag(trace, path, fmt, *, world, mount=None, bias=None, pose_every=1,
              stamp_jitter_s=0.0, seed=0, start_ns=1_700_000_000_000_000_000,
              topics=("/wrench", "/pose", "/action")) -> None:
    """Write a trace as a bag: the wrench in the sensor's frame, the pose, the action.

    Parameters
    ----------
    trace : Trace
        A simulated trace (the world's units, forces in the world frame).
    path : str or os.PathLike
        A new ``.bag`` file (``rosbag1``), a new folder (``rosbag2``: sqlite3) or
        a new ``.mcap`` file (``mcap``).
    fmt : {"rosbag1", "rosbag2", "mcap"}
    world : World
        The trace's world (units, kind, the sensor's mount by default).
    mount : dict, optional
        ``{"xyz", "rpy"}``: the sensor frame in the body's frame (default: the
        world's ``sensor.mount``, else the body frame).
    bias : sequence of 6 floats, optional
        Added to every wrench, in the sensor frame (N, N m).
    pose_every : int
        Write every k-th pose (the pose at 1/k of the wrench's rate).
    stamp_jitter_s : float
        Standard deviation of Gaussian jitter added to every header stamp.
    seed : int
        Seeds the jitter.
    start_ns : int
        The first sample's stamp.
    topics : (str, str, str)
        The wrench, pose and action topics.

    Raises
    ------
    ParameterValueError
        An unknown format, an existing ``path``, a bias that is not 6 numbers.

    Examples
    --------
    >>> import os, tempfile
    >>> import featuregraph as fg
    >>> world = fg.load_world("point-hole")
    >>> tr = fg.simulate(world, ["down"], seed=1, duration=0.02, hold=0.01)
    >>> path = os.path.join(tempfile.mkdtemp(), "run.mcap")
    >>> write_bag(tr, path, "mcap", world=world, bias=[0.1, 0, 0, 0, 0, 0], pose_every=2)
    >>> s = read_bag(path, "/wrench", "/pose")
    >>> len(s.wrench_ns), len(s.pose_ns), round(float(s.force[0, 0] - tr.force[0, 0]), 12)
    (30, 15, 0.1)
    """
    from .alignment import generalized_scale, mount_si, units_of
    from .frames import SensorFrame
    if fmt not in BAG_FORMATS:
        raise ParameterValueError(f"write_bag: fmt is one of {', '.join(BAG_FORMATS)}, "
                                  f"got {fmt!r}")
    if Path(path).exists():
        raise ParameterValueError(f"write_bag: {str(path)!r} exists; rosbags writes new bags "
                                  "only")
    bias = np.zeros(6) if bias is None else np.asarray(bias, float)
    if bias.shape != (6,) or not np.isfinite(bias).all():
        raise ParameterValueError("write_bag: bias needs 6 finite numbers (fx, fy, fz, tx, "
                                  "ty, tz)")
    units, kind = units_of(world), world.kind
    position, quat = kind.frame_from_pose(trace.position)
    position = position / units.length
    frame = SensorFrame(kind, mount_si(world.document, units, mount))
    g_si = trace.force / generalized_scale(kind, units, trace.force.shape[1])
    force_s, torque_s = frame.to_sensor(quat, g_si)
    rng = np.random.default_rng(np.random.SeedSequence(int(seed)))
    ns = start_ns + np.round(np.asarray(trace.t) * 1e9).astype(np.int64)
    jitter = np.round(rng.standard_normal((2, len(ns))) * stamp_jitter_s * 1e9).astype(np.int64)
    _write_all(path, fmt, topics, ns, jitter, force_s + bias[:3], torque_s + bias[3:],
               position, quat, trace.action, int(pose_every),
               mount_si(world.document, units, mount))


def _mount_message(m, ros1, ns, mount):
    """The sensor's mount as a static transform: the sensor frame in the body's."""
    from .frames import mount_rotation
    q = mount_rotation(mount["rpy"]).as_quat()
    tf = m["geometry_msgs/TransformStamped"](
        header=_header(m, ros1, ns, FRAMES[1]), child_frame_id=FRAMES[2],
        transform=m["geometry_msgs/Transform"](
            translation=m["geometry_msgs/Vector3"](*[float(v) for v in mount["xyz"]]),
            rotation=m["geometry_msgs/Quaternion"](*[float(v) for v in q])))
    return m["tf2_msgs/TFMessage"](transforms=[tf])


def _write_all(path, fmt, topics, ns, jitter, force, torque, position, quat, actions,
               pose_every, mount=None):
    final = Path(path)
    with tempfile.TemporaryDirectory(dir=final.parent, prefix=".fg-bag-") as tmp:
        target = Path(tmp) / (final.name if fmt != "mcap" else final.stem)
        w = _BagWriter(target, fmt)
        m = _messages(w.store)
        ros1 = fmt == "rosbag1"
        w.add(topics[0], "geometry_msgs/msg/WrenchStamped")
        w.add(topics[1], "geometry_msgs/msg/PoseStamped")
        if actions is not None:
            w.add(topics[2], "std_msgs/msg/String")
        if mount is not None:                   # where the sensor is, as a robot records it
            w.add(TF_STATIC, TF_TYPE)
            w.write(TF_STATIC, ns[0], _mount_message(m, ros1, ns[0], mount))
        last_action = None
        for i in range(len(ns)):
            if actions is not None and actions[i] != last_action:
                last_action = actions[i]
                w.write(topics[2], ns[i], m["std_msgs/String"](data=last_action))
            stamp = ns[i] + jitter[0, i]
            wrench = m["geometry_msgs/Wrench"](force=m["geometry_msgs/Vector3"](*force[i]),
                                              torque=m["geometry_msgs/Vector3"](*torque[i]))
            w.write(topics[0], ns[i], m["geometry_msgs/WrenchStamped"](
                header=_header(m, ros1, stamp, FRAMES[2]), wrench=wrench))
            if i % pose_every == 0:
                pstamp = ns[i] + jitter[1, i]
                pose = m["geometry_msgs/Pose"](position=m["geometry_msgs/Point"](*position[i]),
                                               orientation=m["geometry_msgs/Quaternion"](
                                                   *quat[i]))
                w.write(topics[1], ns[i], m["geometry_msgs/PoseStamped"](
                    header=_header(m, ros1, pstamp, FRAMES[0]), pose=pose))
        w.close()
        if fmt == "mcap":
            target = target / f"{final.stem}.mcap"
        shutil.move(str(target), str(final))
