"""Real robot data: bags written with rosbags' own writers through a known mount
and bias, read back by ``observe``; the sensor frame checked against rotations
worked out by hand; every broken bag refused with exit 2 naming the topic or
field."""

import csv
import json
import math

import numpy as np
import pytest

import featuregraph as fg
from featuregraph.compiler.cli import main
from featuregraph.runtime.alignment import align_streams, stationary_bias
from featuregraph.runtime.bags import BagStreams, read_bag, write_bag
from featuregraph.runtime.frames import SensorFrame

__all__: list = []

#: Upside down (roll pi) and turned 90 degrees (yaw), 2 cm out along the body's z.
MOUNT = {"xyz": [0.0, 0.0, 0.02], "rpy": [math.pi, 0.0, math.pi / 2]}
BIAS = [0.4, -0.3, 1.2, 0.02, -0.01, 0.005]


def _graph(tmp_path, world):
    path = tmp_path / f"{world}.json"
    if not path.exists():
        fg.compile_graph(world, rollouts=4, seed=1).save(path)
    return path


def _world_with_mount(tmp_path, name, mount=MOUNT):
    doc = json.loads(json.dumps(fg.load_world(name).document))
    doc["sensor"]["mount"] = mount
    path = tmp_path / f"{name}-mounted.json"
    path.write_text(json.dumps(doc))
    return path


def _rows(path):
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def _observe(graph, source, out, *flags):
    return main(["observe", str(graph), str(source), "-o", str(out), "--quiet", *flags])


BAG_FLAGS = ("--wrench-topic", "/wrench", "--pose-topic", "/pose", "--action-topic", "/action")


# ------------------------------------------------------------------ the frame
def test_mount_rotation_by_hand():
    """Roll pi then yaw pi/2 (fixed axes): sensor x -> world y, y -> world x,
    z -> world -z; a force at the sensor 2 cm above the reference point along
    the world's x gives the torque r x f about the reference."""
    kind = fg.load_world("guarded-corner").kind
    sf = SensorFrame(kind, MOUNT)
    q = np.array([[0.0, 0.0, 0.0, 1.0]])
    for f_s, f_w in (([1, 0, 0], [0, 1, 0]), ([0, 1, 0], [1, 0, 0]), ([0, 0, 1], [0, 0, -1])):
        np.testing.assert_allclose(sf.to_world(q, [f_s], [[0, 0, 0]]), [f_w], atol=1e-12)
    rot = fg.load_world("peg-in-hole").kind
    sr = SensorFrame(rot, {"xyz": [0.01, 0.0, 0.0], "rpy": [0.0, 0.0, 0.0]})
    # body turned 90 deg: the sensor sits at (0, 0.01) from the reference; a push
    # along world -x there turns the body +0.01 N m about z (r x f = 0.01 * 1)
    q90 = np.array([[0.0, 0.0, math.sin(math.pi / 4), math.cos(math.pi / 4)]])
    f_sensor = [[0.0, 1.0, 0.0]]         # the body's y is the world's -x at 90 deg
    np.testing.assert_allclose(sr.to_world(q90, f_sensor, [[0, 0, 0]]),
                               [[-1.0, 0.0, 0.01]], atol=1e-12)


@pytest.mark.parametrize("world", ["peg-in-hole", "guarded-corner", "point-hole"])
def test_to_sensor_inverts_to_world(world):
    kind = fg.load_world(world).kind
    rng = np.random.default_rng(4)
    sf = SensorFrame(kind, {"xyz": list(rng.normal(size=3) * 0.05),
                            "rpy": list(rng.uniform(-3, 3, 3))})
    q = rng.normal(size=(20, 4))
    q /= np.linalg.norm(q, axis=1)[:, None]
    g = rng.normal(size=(20, kind.dof))
    f, tau = sf.to_sensor(q, g)
    np.testing.assert_allclose(sf.to_world(q, f, tau), g, atol=1e-12)


# ------------------------------------------------------------------ round trips
@pytest.mark.parametrize("fmt,name", [("rosbag1", "run.bag"), ("rosbag2", "run"),
                                      ("mcap", "run.mcap")])
def test_bag_through_mount_and_bias_equals_clean_csv(tmp_path, fmt, name):
    """A rotating peg's trace written as the robot would record it (upside-down
    sensor turned 90 deg, a bias, the pose at half the wrench's rate, stamps
    jittered by 0.05 ms) observes as the clean CSV does, within the
    resampling's tolerance."""
    world_path = _world_with_mount(tmp_path, "triangle-block")
    graph = tmp_path / "g.json"
    assert main(["compile", str(world_path), "--rollouts", "4", "-o", str(graph),
                 "--quiet"]) == 0
    args = ["simulate", str(world_path), "--action", fg.load_world(world_path).document[
        "actions"][0]["name"], "--seed", "5", "--hold", "0.3", "--quiet"]
    assert main([*args, "-o", str(tmp_path / "clean.csv")]) == 0
    bag = tmp_path / name
    assert main([*args, "--format", fmt, "--bias", ",".join(map(str, BIAS)),
                 "--pose-every", "2", "--stamp-jitter", "0.00005", "-o", str(bag)]) == 0
    assert _observe(graph, tmp_path / "clean.csv", tmp_path / "a.csv") == 0
    assert _observe(graph, bag, tmp_path / "b.csv", *BAG_FLAGS, "--bias", "auto") == 0
    a, b = _rows(tmp_path / "a.csv"), _rows(tmp_path / "b.csv")
    assert abs(len(a) - len(b)) <= 1
    same = sum(x["map"] == y["map"] for x, y in zip(a, b)) / min(len(a), len(b))
    assert same >= 0.95
    assert {r["segment"] for r in b} == {"0"}
    assert all(abs(float(x["t"]) - float(y["t"])) < 2e-3 for x, y in zip(a, b))


def test_regular_bag_is_exact(tmp_path):
    """No jitter, the pose at the wrench's rate: the aligned trace is the CSV's
    to rounding (no resampling), and the observer's output the same bytes."""
    world = fg.load_world("peg-in-hole")
    tr = fg.simulate(world, [world.document["actions"][0]["name"]], seed=2, duration=0.4)
    bag = tmp_path / "run.bag"
    write_bag(tr, bag, "rosbag1", world=world, mount=MOUNT)
    doc = json.loads(json.dumps(world.document))
    doc["sensor"]["mount"] = MOUNT
    aligned = align_streams(read_bag(bag, "/wrench", "/pose", "/action"), doc)
    (seg,) = aligned.segments
    np.testing.assert_allclose(seg.position, tr.position, atol=1e-12)
    np.testing.assert_allclose(seg.force, tr.force, atol=1e-9)
    assert seg.action == tr.action
    assert not any("resampled" in n for n in aligned.notes)


def test_bias_found_is_the_bias_put_in(tmp_path):
    world = fg.load_world("guarded-corner")
    name = world.document["actions"][0]["name"]
    tr = fg.simulate(world, [name], seed=3, duration=0.3, hold=0.4)
    bag = tmp_path / "run.mcap"
    write_bag(tr, bag, "mcap", world=world, mount=MOUNT, bias=BIAS)
    doc = json.loads(json.dumps(world.document))
    doc["sensor"]["mount"] = MOUNT
    aligned = align_streams(read_bag(bag, "/wrench", "/pose"), doc, bias="auto")
    sigma = float(np.max(world.sensor["force_sigma"]))
    n = aligned.bias.samples
    assert n >= 300
    # force: within 5 standard errors of the sensor's noise; torque: only the
    # offset's moment arm times the noise
    np.testing.assert_allclose(aligned.bias.wrench[:3], BIAS[:3], atol=5 * sigma / math.sqrt(n))
    np.testing.assert_allclose(aligned.bias.wrench[3:], BIAS[3:],
                               atol=5 * sigma * 0.02 / math.sqrt(n) + 1e-12)


def test_no_stationary_start_is_refused(tmp_path, capsys):
    graph = _graph(tmp_path, "point-hole")
    bag = tmp_path / "run.bag"
    assert main(["simulate", "point-hole", "--action", "down", "--format", "rosbag1",
                 "-o", str(bag), "--quiet"]) == 0
    assert _observe(graph, bag, tmp_path / "o.csv", *BAG_FLAGS, "--bias", "auto") == 2
    err = capsys.readouterr().err
    assert "--bias" in err and "stationary" in err and "Traceback" not in err
    assert not (tmp_path / "o.csv").exists()


def test_tf_pose_topic_and_zero_stamps(tmp_path, capsys):
    """Poses as tf2 transforms of a named child frame among others; wrenches with
    zero header stamps take the receive time, with a note."""
    from rosbags.rosbag2 import Writer
    from rosbags.typesys import Stores, get_typestore
    ts = get_typestore(Stores.ROS2_HUMBLE)
    T = ts.types
    Time, Header = T["builtin_interfaces/msg/Time"], T["std_msgs/msg/Header"]
    V3, Q = T["geometry_msgs/msg/Vector3"], T["geometry_msgs/msg/Quaternion"]
    path = tmp_path / "tfbag"
    with Writer(path, version=9) as w:
        cw = w.add_connection("/ft", "geometry_msgs/msg/WrenchStamped", typestore=ts)
        ct = w.add_connection("/tf", "tf2_msgs/msg/TFMessage", typestore=ts)
        for i in range(300):
            ns = 10**9 + i * 10**6
            msg = T["geometry_msgs/msg/WrenchStamped"](
                header=Header(stamp=Time(sec=0, nanosec=0), frame_id="ft"),
                wrench=T["geometry_msgs/msg/Wrench"](force=V3(x=0.0, y=0.5, z=0.0),
                                                      torque=V3(x=0.0, y=0.0, z=0.0)))
            w.write(cw, ns, ts.serialize_cdr(msg, "geometry_msgs/msg/WrenchStamped"))
            if i % 4 == 0:
                tfs = [T["geometry_msgs/msg/TransformStamped"](
                    header=Header(stamp=Time(sec=1, nanosec=i * 10**6), frame_id="world"),
                    child_frame_id=child,
                    transform=T["geometry_msgs/msg/Transform"](
                        translation=V3(x=-0.02 + dx, y=0.02, z=0.0),
                        rotation=Q(x=0.0, y=0.0, z=0.0, w=1.0)))
                    for child, dx in (("base", 5.0), ("tool", i * 1e-5))]
                w.write(ct, ns, ts.serialize_cdr(T["tf2_msgs/msg/TFMessage"](transforms=tfs),
                                                 "tf2_msgs/msg/TFMessage"))
    s = read_bag(path, "/ft", "/tf:tool")
    assert len(s.pose_ns) == 75 and np.allclose(s.position[:, 0], -0.02 + np.arange(75) * 4e-5)
    assert any("receive time" in n for n in s.notes)
    graph = _graph(tmp_path, "point-hole")
    assert _observe(graph, path, tmp_path / "o.csv", "--wrench-topic", "/ft",
                    "--pose-topic", "/tf") == 2
    assert "CHILD_FRAME" in capsys.readouterr().err
    assert _observe(graph, path, tmp_path / "o.csv", "--wrench-topic", "/ft",
                    "--pose-topic", "/tf:tool") == 0


# ------------------------------------------------------------------ clocks
def _streams(w_ns, p_ns, fy=0.0):
    n, m = len(w_ns), len(p_ns)
    return BagStreams(np.asarray(w_ns, np.int64), np.tile([0.0, fy, 0.0], (n, 1)),
                      np.zeros((n, 3)), np.asarray(p_ns, np.int64),
                      np.tile([-0.02, 0.02, 0.0], (m, 1)), np.tile([0, 0, 0, 1.0], (m, 1)))


def test_gap_splits_the_run_and_the_output_says_so(tmp_path):
    doc = fg.load_world("point-hole").document
    ms = 1_000_000
    w = [k * ms for k in range(300)] + [800 * ms + k * ms for k in range(300)]
    aligned = align_streams(_streams(w, w[::2]), doc)
    # the pose ends 1 ms before each run's last wrench: that sample has no pose
    assert [len(s) for s in aligned.segments] == [299, 299]
    assert any("reset" in n for n in aligned.notes)
    graph = fg.compile_graph("point-hole", rollouts=0)
    from featuregraph.runtime.observed import observe_file
    observe_file(graph, aligned, tmp_path / "o.csv")
    rows = _rows(tmp_path / "o.csv")
    assert [r["segment"] for r in rows].count("0") == 299 // 4 and rows[-1]["segment"] == "1"
    # the second run starts afresh: its first row is the start distribution's
    first_of_second = next(r for r in rows if r["segment"] == "1")
    assert first_of_second["map"] == rows[0]["map"]


def test_rates(tmp_path):
    doc = fg.load_world("point-hole").document
    slow = [k * 2_500_000 for k in range(200)]           # 400 Hz for a 1 kHz graph
    with pytest.raises(fg.InputError, match="400 Hz.*1000 Hz"):
        align_streams(_streams(slow, slow), doc)
    near = [k * 1_250_000 for k in range(400)]           # 800 Hz: resampled, said so
    aligned = align_streams(_streams(near, near), doc)
    assert any("800 Hz" in n for n in aligned.notes)
    assert any("resampled" in n for n in aligned.notes)
    np.testing.assert_allclose(np.diff(aligned.segments[0].t), 1e-3)


def test_out_of_order_and_duplicates_sorted_and_merged(tmp_path):
    from featuregraph.runtime.alignment import sorted_merged
    notes = []
    ns, vals = sorted_merged([3, 1, 2, 2], np.array([[3.0], [1.0], [2.0], [4.0]]), "/w", notes)
    assert ns.tolist() == [1, 2, 3] and vals[:, 0].tolist() == [1.0, 3.0, 3.0]
    assert len(notes) == 2


def test_no_overlap_and_one_pose(tmp_path):
    doc = fg.load_world("point-hole").document
    w = [k * 1_000_000 for k in range(100)]
    with pytest.raises(fg.InputError, match="no time overlap"):
        align_streams(_streams(w, [500_000_000, 600_000_000]), doc)


# ------------------------------------------------------------------ broken bags
def _bag_with(tmp_path, topics, n=10):
    """A ROS 1 bag written by rosbags with ``{topic: msgtype}`` and ``n`` messages each."""
    from rosbags.rosbag1 import Writer
    from rosbags.typesys import Stores, get_typestore
    ts = get_typestore(Stores.ROS1_NOETIC)
    T = ts.types
    path = tmp_path / f"b{len(list(tmp_path.iterdir()))}.bag"
    with Writer(path) as w:
        for topic, msgtype in topics.items():
            c = w.add_connection(topic, msgtype, typestore=ts)
            for i in range(n):
                stamp = T["builtin_interfaces/msg/Time"](sec=1, nanosec=i * 1_000_000)
                hdr = T["std_msgs/msg/Header"](seq=i, stamp=stamp, frame_id="x")
                v = T["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=0.0)
                if msgtype.endswith("WrenchStamped"):
                    msg = T[msgtype](header=hdr, wrench=T["geometry_msgs/msg/Wrench"](
                        force=v, torque=v))
                elif msgtype.endswith("msg/Wrench"):
                    msg = T[msgtype](force=v, torque=v)
                elif msgtype.endswith("TransformStamped"):
                    msg = T[msgtype](header=hdr, child_frame_id="tool",
                                     transform=T["geometry_msgs/msg/Transform"](
                        translation=T["geometry_msgs/msg/Vector3"](x=-0.02, y=0.02, z=0.0),
                        rotation=T["geometry_msgs/msg/Quaternion"](x=0, y=0, z=0, w=1.0)))
                elif msgtype.endswith("PoseStamped"):
                    msg = T[msgtype](header=hdr, pose=T["geometry_msgs/msg/Pose"](
                        position=T["geometry_msgs/msg/Point"](x=-0.02, y=0.02, z=0.0),
                        orientation=T["geometry_msgs/msg/Quaternion"](x=0, y=0, z=0, w=1.0)))
                else:
                    msg = T[msgtype](data="down")
                w.write(c, 10**9 + i * 1_000_000, ts.serialize_ros1(msg, msgtype))
    return path


@pytest.mark.parametrize("case,flags,needle", [
    ("missing-topic", ("--wrench-topic", "/nope", "--pose-topic", "/pose"),
     ["--wrench-topic", "no topic '/nope'", "/pose (geometry_msgs/PoseStamped"]),
    ("wrong-type", ("--wrench-topic", "/pose", "--pose-topic", "/pose"),
     ["--wrench-topic", "type geometry_msgs/msg/PoseStamped"]),
    ("no-topic-flag", ("--pose-topic", "/pose"),
     ["--wrench-topic", "needed for a bag", "/wrench2 (geometry_msgs/WrenchStamped"]),
    ("one-pose", ("--wrench-topic", "/wrench", "--pose-topic", "/pose1"),
     ["--pose-topic", "'/pose1' has 1 message"]),
    ("action-type", ("--wrench-topic", "/wrench", "--pose-topic", "/pose",
                     "--action-topic", "/wrench"), ["--action-topic", "std_msgs/String"]),
    ("csv-flag", ("--columns", "t=time"), ["--columns", "a bag"]),
])
def test_broken_bag_inputs_exit_2(tmp_path, capsys, case, flags, needle):
    graph = _graph(tmp_path, "point-hole")
    bag = _bag_with(tmp_path, {"/wrench": "geometry_msgs/msg/WrenchStamped",
                               "/pose": "geometry_msgs/msg/PoseStamped"})
    if case == "one-pose":
        bag = _bag_with(tmp_path, {"/wrench": "geometry_msgs/msg/WrenchStamped",
                                   "/pose1": "geometry_msgs/msg/PoseStamped"}, n=1)
    if case == "no-topic-flag":          # two wrench topics: which one is not ours to guess
        bag = _bag_with(tmp_path, {"/wrench": "geometry_msgs/msg/WrenchStamped",
                                   "/wrench2": "geometry_msgs/msg/WrenchStamped",
                                   "/pose": "geometry_msgs/msg/PoseStamped"})
    out = tmp_path / "o.csv"
    assert _observe(graph, bag, out, *flags) == 2
    err = capsys.readouterr().err
    assert all(n in err for n in needle), err
    assert "Traceback" not in err and not out.exists()


def test_a_bags_only_wrench_and_pose_topics_need_no_flags(tmp_path, capsys):
    graph = _graph(tmp_path, "point-hole")
    bag = _bag_with(tmp_path, {"/ft": "geometry_msgs/msg/WrenchStamped",
                               "/tool": "geometry_msgs/msg/PoseStamped"})
    assert main(["observe", str(graph), str(bag), "-o", str(tmp_path / "o.csv")]) == 0
    err = capsys.readouterr().err
    assert "--wrench-topic not given: the bag's one geometry_msgs/WrenchStamped topic '/ft'" \
        in err and "--pose-topic not given" in err and "'/tool' is used" in err
    assert _rows(tmp_path / "o.csv")


def test_empty_and_garbage_bags_exit_2(tmp_path, capsys):
    from rosbags.rosbag1 import Writer
    graph = _graph(tmp_path, "point-hole")
    empty = tmp_path / "empty.bag"
    writer = Writer(empty)          # opened and closed with nothing in it
    writer.open()
    writer.close()
    garbage = tmp_path / "garbage.mcap"
    garbage.write_bytes(b"not a bag at all\n" * 10)
    for bag, needle in ((empty, "no messages"), (garbage, "not a readable ROS bag"),
                        (tmp_path / "missing.bag", "no such file")):
        assert _observe(graph, bag, tmp_path / "o.csv", *BAG_FLAGS) == 2
        err = capsys.readouterr().err
        assert needle in err and "Traceback" not in err, err


def test_mount_with_nan_exit_2(tmp_path, capsys):
    doc = json.loads(json.dumps(fg.load_world("point-hole").document))
    path = tmp_path / "w.json"
    text = json.dumps(doc).replace('"position_sigma": 2e-05',
                                   '"position_sigma": 2e-05, "mount": {"xyz": [0, NaN, 0], '
                                   '"rpy": [0, 0, 0]}')
    path.write_text(text)
    assert main(["compile", str(path), "-o", str(tmp_path / "g.json"), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "sensor.mount.xyz[1]" in err and "finite" in err


def test_simulate_bag_flags_checked(tmp_path, capsys):
    cases = [(["--format", "rosbag1", "-o", str(tmp_path / "x.csv")], "-o"),
             (["--format", "mcap"], "-o"),
             (["--mount", "1,2,3", "--format", "rosbag1", "-o", str(tmp_path / "a.bag")],
              "--mount"),
             (["--bias", "1,2", "-o", str(tmp_path / "a.csv")], "--bias"),
             (["--pose-every", "0", "--format", "mcap", "-o", str(tmp_path / "a.mcap")],
              "--pose-every")]
    for extra, flag in cases:
        assert main(["simulate", "point-hole", "--action", "down", "--quiet", *extra]) == 2
        err = capsys.readouterr().err
        assert flag in err and "Traceback" not in err, (extra, err)
    assert not any(tmp_path.iterdir())


# ------------------------------------------------------------------ CSV maps, bias
def test_csv_column_map_with_units_equals_the_contract_file(tmp_path):
    """A CSV in another tool's names and units (ms, mm, mN) observes as the
    contract's file does."""
    graph = _graph(tmp_path, "point-hole")
    tr = fg.simulate("point-hole", ["down"], seed=4)
    tr.save(tmp_path / "plain.csv")
    with open(tmp_path / "theirs.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["time_ms", "X", "Y", "Fx", "Fy", "x", "cmd"])
        for i in range(len(tr)):
            w.writerow([repr(float(tr.t[i] * 1e3)), repr(float(tr.position[i, 0] * 1e3)),
                        repr(float(tr.position[i, 1] * 1e3)), repr(float(tr.force[i, 0] * 1e3)),
                        repr(float(tr.force[i, 1] * 1e3)), "junk", tr.action[i]])
    cols = "t=time_ms[ms],x=X[mm],y=Y[mm],fx=Fx[mN],fy=Fy[mN],action=cmd"
    assert _observe(graph, tmp_path / "plain.csv", tmp_path / "a.csv") == 0
    assert _observe(graph, tmp_path / "theirs.csv", tmp_path / "b.csv", "--columns",
                    cols) == 0
    a, b = _rows(tmp_path / "a.csv"), _rows(tmp_path / "b.csv")
    assert len(a) == len(b)
    assert sum(x["map"] == y["map"] for x, y in zip(a, b)) / len(a) >= 0.98


@pytest.mark.parametrize("spec,needle", [("q=Q", "not a trace column"),
                                         ("x=X[kg]", "not a unit of length"),
                                         ("x", "NAME=COLUMN"), ("x=A,x=B", "given twice"),
                                         ("x=NOPE", "NOPE")])
def test_bad_column_maps_exit_2(tmp_path, capsys, spec, needle):
    graph = _graph(tmp_path, "point-hole")
    fg.simulate("point-hole", ["down"], seed=4, duration=0.1).save(tmp_path / "t.csv")
    assert _observe(graph, tmp_path / "t.csv", tmp_path / "o.csv", "--columns", spec) == 2
    err = capsys.readouterr().err
    assert needle in err and "Traceback" not in err, err


def test_csv_bias_auto_and_given(tmp_path, capsys):
    graph = _graph(tmp_path, "point-hole")
    tr = fg.simulate("point-hole", ["down"], seed=6, hold=0.3)
    tr.save(tmp_path / "clean.csv")
    tr.force = tr.force + np.array([0.3, -0.2])
    tr.save(tmp_path / "biased.csv")
    assert _observe(graph, tmp_path / "clean.csv", tmp_path / "a.csv") == 0
    assert _observe(graph, tmp_path / "biased.csv", tmp_path / "b.csv", "--bias", "auto") == 0
    err = capsys.readouterr().err
    assert "bias removed: fx 0.3" in err or "bias removed: fx 0.29" in err, err
    assert _observe(graph, tmp_path / "biased.csv", tmp_path / "c.csv", "--bias",
                    "0.3,-0.2") == 0
    a, b, c = (_rows(tmp_path / f"{k}.csv") for k in "abc")
    assert sum(x["map"] == y["map"] for x, y in zip(a, b)) / len(a) >= 0.97
    assert [r["map"] for r in a] == [r["map"] for r in c]


def test_stationary_bias_ignores_the_motion():
    t = np.arange(1000) / 1000.0
    pos = np.zeros((1000, 2))
    pos[400:, 1] = -(t[400:] - 0.4) * 0.1
    w = np.where(t[:, None] < 0.4, 0.25, 5.0) * np.ones((1000, 2))   # contact after moving
    b = stationary_bias(t, w, t, pos, 2e-5, "x.csv")
    assert b.end_s < 0.4 and np.allclose(b.wrench, 0.25)


def test_readme_bag_commands_run(tmp_path, monkeypatch):
    """The README's "Your robot's data" commands, as written."""
    import re
    import shlex
    from pathlib import Path
    text = (Path(__file__).resolve().parents[1] / "README.md").read_text(encoding="utf-8")
    section = text[text.index("## Your robot's data\n"):]
    block = re.search(r"```bash\n(.*?)```", section, re.S).group(1).replace("\\\n", " ")
    monkeypatch.chdir(tmp_path)
    commands = [shlex.split(line) for line in block.splitlines() if line.strip()]
    assert [c[1] for c in commands] == ["compile", "simulate", "observe"]
    for argv in commands:
        assert argv[0] == "featuregraph"
        assert main([*argv[1:], "--quiet"]) == 0, argv
    # the same run as a CSV (the same default seed), observed the same way: the
    # bag ends on the true node and agrees with the CSV sample by sample (the
    # sensor's mount comes from the bag's /tf_static: the graph's world has none)
    assert main(["simulate", "point-hole", "--action", "down", "--hold", "0.3",
                 "-o", "run.csv", "--quiet"]) == 0
    assert main(["observe", "point-hole.graph.json", "run.csv", "--bias", "auto",
                 "-o", "csv.probs.csv", "--quiet"]) == 0
    truth = _rows(tmp_path / "run.csv")[-1]["label"]
    bag, csv_rows = _rows(tmp_path / "run.probs.csv"), _rows(tmp_path / "csv.probs.csv")
    assert bag[-1]["map"].split("|")[0] == truth == "E0.0.6"       # the top face
    assert csv_rows[-1]["map"] == bag[-1]["map"]
    t_csv = np.array([float(r["t"]) for r in csv_rows])
    near = [int(np.argmin(np.abs(t_csv - float(r["t"])))) for r in bag]
    same = np.mean([r["map"] == csv_rows[i]["map"] for r, i in zip(bag, near)])
    assert same >= 0.95, same


@pytest.mark.parametrize("world", ["peg-in-hole", "guarded-corner", "point-hole"])
def test_one_sample_path_equals_the_array_path(world):
    """``RobotFrame.sample`` (Python floats, for a control loop) against
    ``convert`` (scipy rotations over arrays) on random poses, mounts and biases."""
    from types import SimpleNamespace as NS

    from featuregraph.runtime.alignment import RobotFrame
    rng = np.random.default_rng(7)
    doc = json.loads(json.dumps(fg.load_world(world).document))
    doc["sensor"]["mount"] = {"xyz": list(rng.normal(size=3) * 0.03),
                              "rpy": list(rng.uniform(-3, 3, 3))}
    frame = RobotFrame(doc, bias=rng.normal(size=6))
    for _ in range(50):
        p, f, tq = rng.normal(size=(3, 3))
        q = rng.normal(size=4)
        q /= np.linalg.norm(q)
        pose = NS(position=NS(x=p[0], y=p[1], z=p[2]),
                  orientation=NS(x=q[0], y=q[1], z=q[2], w=q[3]))
        wrench = NS(force=NS(x=f[0], y=f[1], z=f[2]), torque=NS(x=tq[0], y=tq[1], z=tq[2]))
        one = frame.sample(pose, wrench)
        many = frame.convert([p], [q], [f], [tq])
        np.testing.assert_allclose(one[0], many[0][0], atol=1e-12)
        np.testing.assert_allclose(one[1], many[1][0], atol=1e-12)


def test_unstamped_wrench_and_transform_pose(tmp_path):
    bag = _bag_with(tmp_path, {"/w": "geometry_msgs/msg/Wrench",
                               "/tf_tool": "geometry_msgs/msg/TransformStamped"}, n=40)
    s = read_bag(bag, "/w", "/tf_tool")
    assert len(s.wrench_ns) == 40 and len(s.pose_ns) == 40
    assert any("/w" in n and "receive time" in n for n in s.notes)
    np.testing.assert_allclose(s.position[:, :2], [[-0.02, 0.02]] * 40)


def test_random_clocks_give_a_uniform_grid():
    """Streams at random rates (0.6-1.6 of the graph's, a quarter of them at
    1 % of it), jittered, out of order and with duplicates: every run is on the
    graph's grid (or, at the graph's rate, the sensor's own samples), finite,
    and the force follows the wrench's (a linear ramp)."""
    doc = fg.load_world("point-hole").document
    rng = np.random.default_rng(11)
    for _ in range(25):
        rate = 1000.0 * (rng.uniform(0.6, 1.6) if rng.random() < 0.75 else
                         rng.uniform(0.995, 1.005))
        n = int(rng.integers(50, 600))
        t = np.arange(n) / rate + rng.normal(0, 0.05 / rate, n)
        ns = np.round(t * 1e9).astype(np.int64) + 10**9
        order = np.concatenate([rng.permutation(n) if rng.random() < 0.3 else np.arange(n),
                                rng.integers(0, n, 3)])          # and 3 duplicates
        every = int(rng.integers(1, 5))
        wrench_f = np.column_stack([np.zeros(n), 0.1 * t, np.zeros(n)])
        streams = BagStreams(ns[order], wrench_f[order], np.zeros((len(order), 3)), ns[::every],
                             np.column_stack([-0.02 + 0.0 * t[::every], 0.02 - 0.01 * t[::every],
                                              0.0 * t[::every]]),
                             np.tile([0, 0, 0, 1.0], (len(ns[::every]), 1)))
        aligned = align_streams(streams, doc)
        for seg in aligned.segments:
            assert np.isfinite(seg.position).all() and np.isfinite(seg.force).all()
            if any("resampled" in n for n in aligned.notes):
                np.testing.assert_allclose(np.diff(seg.t), 1e-3, rtol=1e-6)
            else:        # a steady clock with jittering stamps: its own samples
                assert abs(rate - 1000.0) <= 10.0
                assert (np.diff(seg.t) > 0.5e-3).all() and (np.diff(seg.t) < 1.5e-3).all()
            # the wrench's fy is 0.1 t on the bag's clock (t from the first sample)
            t_bag = seg.t + (np.sort(ns)[0] - 10**9) / 1e9
            np.testing.assert_allclose(seg.force[:, 1], 0.1 * t_bag, atol=0.1 * 0.2 / rate)


def test_actions_on_the_receive_clock(tmp_path):
    """The action messages have no stamps: a jittered first wrench stamp before
    the first action's receive time must not give the first samples (and the
    observer's start) the graph's first action."""
    world = fg.load_world("point-hole")
    tr = fg.simulate(world, ["right", ("up", 0.15)], seed=2, duration=0.3)
    for seed in range(4):
        bag = tmp_path / f"run{seed}.bag"
        write_bag(tr, bag, "rosbag1", world=world, stamp_jitter_s=1e-4, seed=seed)
        aligned = align_streams(read_bag(bag, "/wrench", "/pose", "/action"),
                                world.document)
        (seg,) = aligned.segments
        assert seg.action[0] == "right" and seg.action[-1] == "up"
        assert not any("before the first action" in n for n in aligned.notes)


def test_pose_messages_sharing_one_stamp_exit_2(tmp_path, capsys):
    """Several pose messages but one distinct stamp: nothing to interpolate between."""
    graph = _graph(tmp_path, "point-hole")
    w = fg.load_world("point-hole")
    tr = fg.simulate(w, ["down"], seed=1, duration=0.05)
    tr.t = np.zeros(len(tr))                     # every stamp the same
    bag = tmp_path / "flat.bag"
    write_bag(tr, bag, "rosbag1", world=w)
    assert _observe(graph, bag, tmp_path / "o.csv", *BAG_FLAGS) == 2
    err = capsys.readouterr().err
    assert "--pose-topic" in err and "share one stamp" in err, err


def test_bias_given_as_an_array():
    """A bias as numpy numbers (the library path) is removed and reported."""
    doc = fg.load_world("point-hole").document
    w = [k * 1_000_000 for k in range(200)]
    s = _streams(w, w, fy=0.7)
    aligned = align_streams(s, doc, bias=np.array([0.0, 0.5, 0.0, 0.0, 0.0, 0.0]))
    np.testing.assert_allclose(aligned.segments[0].force[:, 1], 0.2)
    assert aligned.bias is not None and aligned.bias.wrench[1] == 0.5


@pytest.mark.parametrize("fmt,name", [("rosbag1", "run.bag"), ("rosbag2", "run"),
                                      ("mcap", "run.mcap")])
def test_interrupted_bag_write_leaves_nothing(tmp_path, monkeypatch, capsys, fmt, name):
    from featuregraph.runtime import bags
    calls = {"n": 0}
    write = bags._BagWriter.write

    def interrupting(self, *args):
        calls["n"] += 1
        if calls["n"] == 20:
            raise KeyboardInterrupt
        return write(self, *args)
    monkeypatch.setattr(bags._BagWriter, "write", interrupting)
    out = tmp_path / "out"
    out.mkdir()
    assert main(["simulate", "point-hole", "--action", "down", "--duration", "0.1",
                 "--format", fmt, "-o", str(out / name), "--quiet"]) == 130
    assert capsys.readouterr().err.strip() == "featuregraph: interrupted"
    assert list(out.iterdir()) == []


def test_the_bags_mount_against_the_worlds(tmp_path):
    """The world's mount and the bag's /tf_static: the same gives no note; a
    different one keeps the world's, with a warning naming both; with no world
    mount the bag's is taken, and said."""
    from featuregraph.runtime.alignment import align_streams
    from featuregraph.runtime.bags import read_bag, write_bag
    world = fg.load_world(_world_with_mount(tmp_path, "point-hole"))
    tr = fg.simulate(world, ["down"], seed=2, duration=0.05)
    other = {"xyz": [0.0, 0.01, 0.02], "rpy": [0.0, 0.0, math.pi / 2]}
    notes = {}
    for name, mount in (("same", None), ("other", other)):
        path = tmp_path / f"{name}.mcap"
        write_bag(tr, path, "mcap", world=world, mount=mount)
        streams = read_bag(path, "/wrench", "/pose")
        assert streams.wrench_frame == "sensor" and set(streams.static) == {"sensor"}
        notes[name] = [n for n in align_streams(streams, world.document).notes if "mount" in n]
    assert notes["same"] == []
    (warning,) = notes["other"]
    assert "differs from the graph's world's" in warning and "the world's is used" in warning
    assert "xyz 0 0.01 0.02 m" in warning and "xyz 0 0 0.02 m" in warning
    bare = fg.load_world("point-hole").document
    taken = [n for n in align_streams(read_bag(tmp_path / "other.mcap", "/wrench", "/pose"),
                                      bare).notes if "mount" in n]
    assert taken == ["the sensor's mount taken from the bag's /tf_static (body -> sensor): "
                     "xyz 0 0.01 0.02 m, rpy 0 0 1.5708 rad"]
