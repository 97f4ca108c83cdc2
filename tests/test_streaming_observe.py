"""``observe`` streams: the trace file is read in blocks and the output spooled,
with the same bytes as the in-memory path, the same problems reported, memory
flat in the trace's length, and nothing left behind when a run fails or is
interrupted."""

from __future__ import annotations

import csv
import io
import os
import tracemalloc

import numpy as np
import pytest

import featuregraph as fg
from featuregraph.compiler.cli import main
from featuregraph.geometry.errors import FormatError
from featuregraph.runtime.observed import ProbabilityWriter, observe_file
from featuregraph.runtime.observer import ObservedRow
from featuregraph.runtime.tracefile import BLOCK_ROWS, MAX_PROBLEMS, TraceFile
from featuregraph.runtime.traces import Trace, format_output, observe_trace, read_trace


#: Rows per block in these tests (the result does not depend on it).
BLOCK = 1000


@pytest.fixture(scope="module")
def graph():
    return fg.compile_graph("point-hole", rollouts=0, seed=1)


@pytest.fixture(scope="module")
def long_trace(graph, tmp_path_factory):
    """Simulated runs of different actions, one after the other (the body jumps
    back to the start between them: global resets), 5 600 rows: many blocks of
    :data:`BLOCK` rows, the action switching inside blocks."""
    world = fg.load_world("point-hole")
    parts, t0 = [], 0.0
    for seed, action in enumerate(["down", "right", "down-right", "left"] * 4):
        tr = fg.simulate(world, [action], seed=seed, graph=graph, duration=0.7)
        parts.append((tr.t + t0, tr))
        t0 += tr.t[-1] + 1e-3
    t = np.concatenate([p[0] for p in parts])
    trace = Trace(t, np.vstack([p[1].position for p in parts]),
                  np.vstack([p[1].force for p in parts]),
                  [a for p in parts for a in p[1].action], None)
    path = tmp_path_factory.mktemp("long") / "long.csv"
    trace.save(path)
    return path, trace


def _old_format(results):
    """The output CSV as the in-memory writer built it before streaming (the
    reference: column order of first appearance, csv quoting)."""
    order, seen = [], set()
    for r in results:
        for nid in r.probabilities:
            if nid not in seen:
                seen.add(nid)
                order.append(nid)
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["t", "map", "fit", "unexplained", *order])
    for t, probs, fit, unexplained in results:
        w.writerow([repr(t), next(iter(probs), ""), format(fit, ".4g"), int(unexplained),
                    *(format(probs.get(nid, 0.0), ".6g") for nid in order)])
    return buf.getvalue()


def test_streamed_output_is_byte_identical_to_the_in_memory_run(graph, long_trace, tmp_path):
    path, trace = long_trace
    assert len(trace) > 5 * BLOCK and len(set(trace.action)) == 4
    out = tmp_path / "out.csv"
    summary = observe_file(graph, path, out, block_rows=BLOCK)
    results = observe_trace(graph, read_trace(path, graph))
    text = out.read_text()
    assert text == _old_format(results) == format_output(results)
    maps = [r[1] for r in list(csv.reader(io.StringIO(text)))[1:]]
    assert summary.samples == len(results) == len(maps)
    assert summary.changes == sum(a != b for a, b in zip(maps, maps[1:])) > 0
    assert summary.last == results[-1][1]


def test_writer_quotes_awkward_node_ids_as_the_csv_module_does():
    rows = [ObservedRow(0.003, {'a,b': 0.5, 'say "hi"': 0.5}, 1.0, False),
            ObservedRow(0.007, {}, 0.5, False),
            ObservedRow(0.011, {"line\nbreak": 0.9, "a,b": 0.1}, 12.0, True),
            ObservedRow(0.015, {"": 1.0}, 0.25, False)]
    w = ProbabilityWriter(io.StringIO())
    for t, probs, fit, unexplained in rows:
        w.add(t, probs, fit=fit, unexplained=unexplained)
    out = io.StringIO()
    w.finish(out)
    assert out.getvalue() == _old_format(rows)
    back = list(csv.reader(io.StringIO(out.getvalue())))
    assert back[0][4:] == ["a,b", 'say "hi"', "line\nbreak", ""]
    assert [r[3] for r in back[1:]] == ["0", "0", "1", "0"]
    assert [r[1] for r in back[1:]] == ["a,b", "", "line\nbreak", ""]


def _peaks(path, graph):
    """Peak Python allocations of the checking pass and of the blocks pass."""
    tf = TraceFile(path, graph)
    tracemalloc.start()
    try:
        rows = tf.scan()
        _, scan_peak = tracemalloc.get_traced_memory()
        tracemalloc.reset_peak()
        for block in tf.blocks(BLOCK):
            assert len(block) <= BLOCK
        _, blocks_peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    return rows, scan_peak, blocks_peak


def test_reading_memory_is_flat_in_the_trace_length(graph, tmp_path):
    """The checking pass keeps 8 bytes a row (the times); the blocks pass one
    block at a time: doubling the file leaves both peaks nearly where they were."""
    peaks = {}
    for n in (4 * BLOCK_ROWS, 8 * BLOCK_ROWS):
        path = tmp_path / f"rest{n}.csv"
        _write_rows(path, _rows(n))
        rows, scan_peak, blocks_peak = _peaks(path, graph)
        assert rows == n
        peaks[n] = scan_peak, blocks_peak
    (s1, b1), (s2, b2) = peaks.values()
    assert s2 < 1.1 * s1 and b2 < 1.1 * b1
    assert s2 - s1 < 2 * 8 * 4 * BLOCK_ROWS         # the times of the extra rows
    assert b2 < 2e3 * BLOCK                         # about 1 kB per parsed row


def test_blocks_equal_the_whole_read(long_trace, graph):
    path, trace = long_trace
    got = list(TraceFile(path, graph).blocks(5000))
    assert [len(b) for b in got[:-1]] == [5000] * (len(got) - 1)
    assert np.array_equal(np.concatenate([b.t for b in got]), trace.t)
    assert np.array_equal(np.vstack([b.force for b in got]), trace.force)
    assert [a for b in got for a in b.action] == trace.action


def _write_rows(path, rows):
    path.write_text("t,x,y,fx,fy,action\n" + "".join(rows))


def _rows(n, start=0):
    return [f"{(start + i) / 1000.0!r},-0.02,0.02,0.0,0.0,down\n" for i in range(n)]


def test_a_problem_deep_in_the_file_is_found_before_any_output(graph, tmp_path):
    rows = _rows(3 * BLOCK_ROWS)
    k = 2 * BLOCK_ROWS + 17
    rows[k] = rows[k].replace("-0.02", "minus", 1)
    path = tmp_path / "deep.csv"
    _write_rows(path, rows)
    out = tmp_path / "o.csv"
    with pytest.raises(FormatError) as exc:
        observe_file(graph, path, out)
    assert f"line {k + 2}, column x: not a number: 'minus'" in str(exc.value)
    assert sorted(os.listdir(tmp_path)) == ["deep.csv"]


def test_problems_stop_after_the_limit(graph, tmp_path):
    rows = list(_rows(200))
    for k in range(0, 200, 2):
        rows[k] = rows[k].replace("-0.02", "minus", 1)
    path = tmp_path / "minus.csv"
    _write_rows(path, rows)
    with pytest.raises(FormatError) as exc:
        TraceFile(path, graph).scan()
    probs = exc.value.problems
    assert len(probs) == MAX_PROBLEMS + 2
    assert probs[-1].message == "too many problems; stopped here"
    assert all("not a number: 'minus'" in p.message for p in probs[:-1])


def test_an_unknown_action_is_one_problem_with_a_hint(graph, tmp_path):
    """A trace of another world's actions: one line per unknown name, where it
    first appears and how often, not one per row."""
    rows = [r.replace("down", "fly") for r in _rows(200)]
    rows[150] = rows[150].replace("fly", "hover")
    path = tmp_path / "fly.csv"
    _write_rows(path, rows)
    with pytest.raises(FormatError) as exc:
        TraceFile(path, graph).scan()
    assert [(p.path, p.message.split(" (")[0]) for p in exc.value.problems] == [
        ("line 2, column action", "unknown action 'fly' in 199 rows"),
        ("line 152, column action", "unknown action 'hover' in 1 row")]
    assert "another world" in exc.value.problems[0].message


def test_a_trace_of_another_dimension_is_refused(graph, tmp_path):
    """x, y, z, fx, fy, fz on a 2-D graph: z and fz were dropped silently."""
    path = tmp_path / "3d.csv"
    path.write_text("t,x,y,z,fx,fy,fz,action\n" + "".join(
        f"{k / 1000},-0.02,0.02,0.01,0,0,0,down\n" for k in range(20)))
    with pytest.raises(FormatError) as exc:
        TraceFile(path, graph).scan()
    (p,) = exc.value.problems
    assert p.path == "line 1" and "'z', 'fz' are not this graph's" in p.message
    assert "3-D" in p.message


def test_labels_of_another_world_are_noted(graph, tmp_path):
    """A label column naming states the graph does not have: a note, not a refusal
    (labels are only reported)."""
    path = tmp_path / "labels.csv"
    path.write_text("t,x,y,fx,fy,action,label\n" + "".join(
        f"{k / 1000},-0.02,0.02,0,0,down,{'free' if k < 10 else 'E0.3.9'}\n"
        for k in range(20)))
    tf = TraceFile(path, graph)
    tf.scan()
    assert len(tf.notes) == 1 and "'E0.3.9'" in tf.notes[0] and "another world" in tf.notes[0]
    path.write_text(path.read_text().replace("E0.3.9", "E0.0.6"))
    tf = TraceFile(path, graph)
    tf.scan()
    assert tf.notes == []


def test_rows_of_the_wrong_width_and_bad_cells_in_one_block(graph, tmp_path):
    rows = _rows(10)
    rows[3] = "0.003,-0.02,0.02,0.0\n"
    rows[5] = "0.005,-0.02,inf,0.0,0.0,down\n"
    rows[7] = "0.001,-0.02,0.02,0.0,0.0,down\n"
    path = tmp_path / "mixed.csv"
    _write_rows(path, rows)
    with pytest.raises(FormatError) as exc:
        read_trace(path, graph)
    where = [p.path for p in exc.value.problems]
    assert where == ["line 5", "line 7, column y", "line 9, column t"]


def test_interrupt_leaves_nothing(graph, long_trace, tmp_path):
    path, _ = long_trace
    out = tmp_path / "o.csv"
    calls = []

    def progress(done, total):
        calls.append(done)
        if len(calls) == 2:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        observe_file(graph, path, out, progress=progress, block_rows=BLOCK)
    assert os.listdir(tmp_path) == []


def test_cli_streams_to_standard_output(graph, long_trace, tmp_path, capsys):
    path, _ = long_trace
    gpath = tmp_path / "g.json"
    graph.save(gpath)
    assert main(["observe", str(gpath), str(path), "-o", "-"]) == 0
    cap = capsys.readouterr()
    results = observe_trace(graph, read_trace(path, graph))
    assert cap.out == format_output(results)
    assert f"{len(results)} conditioned samples" in cap.err.splitlines()[-1]


def test_small_blocks_filter_to_the_same_bits_as_scipy():
    """The Python recursion for short blocks against scipy's sosfilt, on signals
    spanning nine decades, fed 1 to 33 rows at a time."""
    from scipy import signal

    from featuregraph.runtime.signals import SMALL_BLOCK, sosfilt_rows
    rng = np.random.default_rng(4)
    for order in (2, 3, 6):
        sos = signal.butter(order, 0.125, output="sos")
        X = rng.standard_normal((3000, 3)) * 10.0 ** rng.uniform(-6, 3, (3000, 3))
        zi = signal.sosfilt_zi(sos)[:, :, None] * X[0][None, None, :]
        want, want_z = signal.sosfilt(sos, X, axis=0, zi=zi)
        got, z, i = [], zi, 0
        while i < len(X):
            k = int(rng.integers(1, SMALL_BLOCK + 2))
            y, z = sosfilt_rows(sos, X[i:i + k], z)
            got.append(y)
            i += k
        assert np.array_equal(np.vstack(got), want) and np.array_equal(z, want_z)


def test_a_short_files_block_conditions_as_scipy_would(monkeypatch):
    """A block under SCIPY_BLOCK rows goes through the Python loop (no
    scipy.signal import for a short file); scipy's loop gives the same bits."""
    from featuregraph.runtime import signals
    rng = np.random.default_rng(6)
    t = np.arange(5000) / 1000.0
    P = 1e-3 * rng.standard_normal((5000, 3)).cumsum(axis=0)
    F = rng.standard_normal((5000, 3))
    monkeypatch.delitem(signals.sys.modules, "scipy.signal", raising=False)  # the loop
    mine = signals.Conditioner(1000.0, 3, 0.02).process(t, P, F)
    monkeypatch.setattr(signals, "SCIPY_BLOCK", signals.SMALL_BLOCK + 1)      # scipy's
    theirs = signals.Conditioner(1000.0, 3, 0.02).process(t, P, F)
    for a, b in ((mine.position, theirs.position), (mine.force, theirs.force),
                 (mine.velocity, theirs.velocity), (mine.hf, theirs.hf)):
        assert np.array_equal(a, b, equal_nan=True)


def test_one_sample_a_call_conditions_as_one_block():
    from featuregraph.runtime.signals import Conditioner
    rng = np.random.default_rng(5)
    t = np.arange(4000) / 1000.0
    P = 1e-3 * rng.standard_normal((4000, 3)).cumsum(axis=0)
    F = rng.standard_normal((4000, 3))
    whole = Conditioner(1000.0, 3, 0.02).process(t, P, F)
    one = Conditioner(1000.0, 3, 0.02)
    parts = [one.process(t[i], P[i], F[i]) for i in range(len(t))]
    for name in ("t", "position", "force", "velocity", "hf", "index"):
        got = np.concatenate([getattr(p, name) for p in parts if len(p)])
        assert np.array_equal(got, getattr(whole, name), equal_nan=True), name


@pytest.mark.parametrize("blocks", [3, 200])        # the Python floats' path, the arrays'
def test_high_frequency_blocks_average_as_nanmean(blocks):
    """The high-frequency signal's block means are numpy.nanmean's bits, with
    NaN and infinite values, short blocks at the start and empty ones."""
    import warnings

    from featuregraph.runtime.signals import HF_BLOCK, _block_means
    rng = np.random.default_rng(blocks)
    for _ in range(300):
        n, d = int(rng.integers(blocks, blocks + 40)), int(rng.integers(2, 4))
        logs = rng.normal(-5.0, 2.0, (n, d))
        logs[rng.random((n, d)) < 0.1] = np.nan
        logs[rng.random((n, d)) < 0.02] = -np.inf
        if rng.random() < 0.1:
            logs[: HF_BLOCK + 2] = np.nan
        ends = np.sort(rng.choice(np.arange(1, n + 1), size=blocks, replace=False))
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)        # nanmean's empty slices
            want = np.array([np.nanmean(logs[max(0, e - HF_BLOCK):e], axis=0)
                             if np.isfinite(logs[max(0, e - HF_BLOCK):e]).any()
                             else np.full(d, np.nan) for e in ends])
        assert np.array_equal(_block_means(logs, ends), want, equal_nan=True)


def test_checking_reports_progress_in_bytes_to_the_file_size(graph, long_trace):
    path, trace = long_trace
    calls = []
    tf = TraceFile(path, graph)
    assert tf.scan(lambda done, total: calls.append((done, total))) == len(trace)
    size = os.path.getsize(path)
    assert calls[-1] == (size, size) and all(t == size for _, t in calls)
    assert [d for d, _ in calls] == sorted(d for d, _ in calls)
    # a checked TraceFile is observed without a second check
    summary = observe_file(graph, tf, None, block_rows=BLOCK)
    assert summary.samples == len(trace) // 4


@pytest.mark.parametrize("call", ["Observer", "evaluate", "simulate"])
def test_a_world_where_a_graph_is_wanted_names_function_and_parameter(call):
    """``fg.Observer(world)`` raised a bare ``KeyError: 'world'``."""
    world = fg.load_world("point-hole")
    calls = {"Observer": lambda: fg.Observer(world), "evaluate": lambda: fg.evaluate(world, 1),
             "simulate": lambda: fg.simulate(world, ["down"], graph=world)}
    with pytest.raises(fg.InputError) as exc:
        calls[call]()
    (p,) = exc.value.problems
    assert (p.file, p.path) == (f"{call}()", "graph")
    assert "FeatureGraph" in p.message and "got World" in p.message


def test_an_unknown_action_lists_the_graphs(graph):
    for make in (lambda: fg.Observer(graph, action="up2"),
                 lambda: fg.Observer(graph).set_action("up2")):
        with pytest.raises(fg.InputError, match=r"no action named 'up2' \(the graph has down, "):
            make()


@pytest.mark.parametrize("rate_hz", [100.0, 333.3, 1000.0, 7000.0])
def test_the_written_out_filter_is_scipys(rate_hz):
    """The low-pass the observer uses without importing scipy.signal is the
    Butterworth scipy designs at every rate, and its noise gains the same."""
    from scipy import signal

    from featuregraph.runtime.signals import (CORNER_FRACTION, LOWPASS_SOS, LOWPASS_ZI,
                                              Conditioner)
    sos = signal.butter(2, CORNER_FRACTION * rate_hz, fs=rate_hz, output="sos")
    assert np.array_equal(sos, LOWPASS_SOS)
    assert np.array_equal(signal.sosfilt_zi(sos), LOWPASS_ZI)
    h = signal.sosfilt(sos, np.r_[1.0, np.zeros(4095)])
    gain = float(np.sqrt(np.sum(h * h)))
    noise = Conditioner(rate_hz, 2, 0.01).noise(0.001, 0.01)
    assert noise["force"] == 0.01 * gain


@pytest.mark.parametrize("name", ["gearshift-maze", "peg-in-hole", "square-peg"])
def test_a_sample_per_call_is_a_block(name):
    """A robot's loop feeds one sample per call (floats, conditioned without
    arrays: ``Conditioner.process_one``); mixed with blocks of any size, the
    observer gives every conditioned sample the probabilities, fit and decoded
    path of the whole trace fed at once, bit for bit (a planar point, a
    turning polygon, a polyhedron)."""
    world = fg.load_world(name)
    graph = fg.compile_graph(world, rollouts=5, seed=1, calibration_trials=0)
    tr = fg.simulate(world, [graph.actions[0]], seed=2, graph=graph, duration=0.6)
    whole = fg.Observer(graph, action=graph.actions[0])
    want = [(probs, whole.fit) for _, probs in whole.feed(tr.t, tr.position, tr.force)]
    obs = fg.Observer(graph, action=graph.actions[0])
    i, k, answered = 0, 0, {1: 0, "block": 0}
    sizes = [1, 1, 1, 7, 1, 3, 1, 1, 64, 1, 2, 1, 1, 1, 5]
    while i < len(tr.t):
        n = sizes[k % len(sizes)]
        k += 1
        before = obs.k
        if n == 1:                          # a scalar time and 1-D rows
            probs = obs.update(float(tr.t[i]), tr.position[i].tolist(), tr.force[i])
        else:
            probs = obs.update(tr.t[i:i + n], tr.position[i:i + n], tr.force[i:i + n])
        if obs.k > before:                  # the answer after its last conditioned sample
            assert (probs, obs.fit) == want[obs.k - 1]
            answered[1 if n == 1 else "block"] += 1
        i += n
    assert obs.k == len(want) and min(answered.values()) > 10
    assert obs.decoded() == whole.decoded()
