"""Speed measurements; prints one JSON object (never timed assertions in tests).

Usage: python benchmarks/run.py [--quick]

Keys:
  projection_overhead_ratio  wall time of labelled rollouts (the compile's path: batched
                             in shared pymunk spaces) / a bare one-body pymunk stepping
                             loop of the same world and number of steps
  planar_labelled_steps_per_s  body-steps per second of those labelled rollouts
                             (the maze's a7, one core)
  worker_scaling_2v1         the full gear-shift maze compile (defaults) on 1 worker / on
                             2, each timed inside its own process, best of 2 alternating
                             (goal >= 1.8 on a 2-core machine; --quick: 20 rollouts)
  compile                    per world (the full compile: back-projection partitions,
                             rollouts from the start with the stopping rule, chained
                             rollouts): rollouts used and the rule's outcome per action,
                             action edges, free-space partitions, wall time
  cspace                     per world: manifolds and wall time
  quasistatic_steps_per_s    steps per second of the spatial quasi-static damper
                             (guarded-corner, the combined command), the world's
                             features shared by the rollouts as the projection does;
                             ..._with_setup: each rollout builds them (8f34057's way);
                             quasistatic_vs_8f34057: the same loop in both versions,
                             alternating, side by side (not --quick)
  observer_realtime_factor   trace duration / wall time of the observer on the compiled
                             gear-shift maze graph, 1 kHz raw, one core; the
                             trace is a pymunk damper rollout of action a8 with the
                             world's sensor noise added
  observer_rss_growth_mb     peak RSS growth while streaming a long trace (1e6 raw
                             samples; 2e5 with --quick) through the observer, from
                             10 % of the way to the end (flat: near 0)
  ph_vs_river_throughput     samples/s of featuregraph's Page-Hinkley / river's
                             drift.PageHinkley on the same stream (river optional)
  simulate_realtime_factor   simulated trace seconds / wall time of ``simulate`` (the
                             virtual fingertip with graph labels) per world: the maze's
                             a8 (pymunk) and the guarded corner's combined (quasi-static)
  compile_speedup_vs_570e692 every bundled world compiled at the defaults on one worker
                             by commit 570e692 (installed from git into its own venv,
                             see benchmarks/baseline.py) / by this code, side by side
                             (skipped with --quick)
  observer_p99_update_ms     per-sample latency of the streaming ``update`` on the
                             largest bundled graph, one sample per call: mean, p99,
                             worst (ms)
  runtime_import_seconds     a new process importing featuregraph, loading the largest
                             bundled graph and making its observer (best of 3), and
                             the heavy modules it imported (none)
  observe_peak_memory_mb     peak resident memory of ``featuregraph observe`` (its own
                             process) on a 1e6-row maze trace CSV (2e5 with --quick),
                             this code and (not --quick) commit 8f34057 side by side
                             (goal <= 200 MB)
  cspace_ngon                ``featuregraph cspace`` seconds for a point among a regular
                             n-gon, n = 100 ... 102 400 doubling (--quick: to 3 200), and
                             commit 8f34057's up to 12 800 (not --quick)
  cspace_ngon_doubling_ratio t(2n) / t(n) from n = 400 on, their geometric mean (the
                             largest single one is in cspace_ngon; goal <= 2)
  observer_realtime_by_world trace seconds / observer wall seconds (best of 3) per
                             bundled world's graph (defaults; --quick: 10 rollouts) on a
                             simulated trace of its first action, and their minimum: a
                             graph no observer has used (realtime_factor) and a second
                             observer of the same graph (warm_realtime_factor)
  observer_reset_worst_ms    the worst update of an observer started while the body
                             rests in contact (so it resets), largest graph
  evaluate_mujoco_seconds_per_trial  seconds per ``evaluate --engine mujoco`` trial (maze,
                             4 actions x 2 trials, timed in its own process after a warm-up),
                             the native engine's beside it, and (not --quick) 570e692's
                             and the speed-up
  goals                      each key's goal (issue 29)
  total_seconds              wall time of the whole run (--quick: goal < 120)
Ratios are measured within one run; compare them, not seconds.
"""

from __future__ import annotations

import argparse
import json
import math
import time

import numpy as np

from featuregraph.compiler.graph import build_graph_document
from featuregraph.geometry.cspace import compute_cspace
from featuregraph.geometry.world import load_world
from featuregraph.projection.damper import DamperSimulation, sample_rollout
from featuregraph.projection.forward import ForwardProjection, _run_many
from featuregraph.worlds import bundled_world_paths

__all__ = ["main"]


def _overhead(world, cs, action, n):
    speed = float(np.linalg.norm((world.actions[action] / world.damping)[:2]))
    duration = 3.0 * world.scale / speed
    seeds = np.random.SeedSequence(1).spawn(n)
    t0 = time.perf_counter()
    # the compile's own path: the world's engine, batched where it batches
    _run_many(world, cs.manifolds, [(action, seeds, duration)], 3, 1e-4 * world.scale, 1,
              None)
    labelled = time.perf_counter() - t0
    # the bare loop: the same rollouts, stepped for as long as they ran, no labels
    counts = []
    for s in seeds:
        c = 0
        sim2 = DamperSimulation(world, sample_rollout(world, action, s))
        while c < int(duration / sim2.dt) and not (c > 3 and sim2.escaped()):
            sim2.step()
            c += 1
            if c > 3 and np.linalg.norm(sim2.velocity()[:2]) < 1e-3 * speed * 1e-3:
                break
        counts.append(c)
    t0 = time.perf_counter()
    for s, c in zip(seeds, counts):
        sim = DamperSimulation(world, sample_rollout(world, action, s))
        sim.step(c)
    bare = time.perf_counter() - t0
    return labelled / bare, sum(counts) / labelled


def _projector(world, cs, n, chain, cells):
    return ForwardProjection(world, cs, seed=0, rollouts=n, chain=chain,
                             backprojection_cells=cells)


def _worker_scaling(quick):
    """Full maze compile (the defaults; --quick: 20 rollouts) on 1 and on 2
    workers, each in its own process timed around the CLI's main, alternating,
    best of 2: (1-worker seconds / 2-worker seconds, the seconds and, for the
    2-worker run, how busy each worker was and the main process's own CPU
    seconds: what it does alone is what keeps the ratio under 2)."""
    import sys
    import tempfile

    from baseline import run_cli
    extra = ["--rollouts", "20"] if quick else []
    runs = {1: [], 2: []}
    with tempfile.TemporaryDirectory() as folder:
        for _ in range(2):
            for w in (1, 2):
                runs[w].append(run_cli(sys.executable, [
                    "compile", "gearshift-maze", "--workers", str(w), "--quiet", "-o",
                    f"{folder}/g{w}.json", *extra]))
    best = {w: min(v, key=lambda r: r["seconds"]) for w, v in runs.items()}
    two = best[2]
    return best[1]["seconds"] / two["seconds"], {
        "1": best[1]["seconds"], "2": two["seconds"],
        "2_worker_busy_fraction": two["cpu_workers"] / (2 * two["seconds"]),
        "2_main_cpu_seconds": two["cpu_self"]}


def _quasistatic_rate(n):
    """Steps per second of the spatial damper on the guarded corner's combined
    command: as the projection runs it (the world's features shared by every
    rollout) and with each rollout's set-up counted (how 8f34057 was measured);
    numba's one load per process is made before the clock starts."""
    from featuregraph.geometry.spatial import spatial_features
    from featuregraph.projection.quasistatic import QuasiStaticSimulation
    world = load_world(bundled_world_paths()["guarded-corner"])
    # the compiled kernels load once per process (the contact solve at the first
    # contact): a whole rollout before the clock starts, so that is not the work
    warm = QuasiStaticSimulation(world, sample_rollout(world, "combined", 0))
    for _ in range(200):
        warm.step()
    out = {}
    for key, shared in (("steps_per_s", True), ("steps_per_s_with_setup", False)):
        feats = spatial_features(world) if shared else None
        steps, t0 = 0, time.perf_counter()
        for s in np.random.SeedSequence(3).spawn(n):
            sim = QuasiStaticSimulation(world, sample_rollout(world, "combined", s),
                                        features=feats)
            for _ in range(200):
                sim.step()
                steps += 1
        out[key] = steps / (time.perf_counter() - t0)
    return out


def _maze_trace(world, seconds=None, seed=0):
    """A 1 kHz trace of the maze's action a8 from a pymunk damper rollout, with the
    sensor's noise; optionally extended at rest to ``seconds``."""
    from featuregraph.projection.damper import nominal_sample
    b = np.asarray(world.damping, float)
    sample = nominal_sample(world, "a8")
    sim = DamperSimulation(world, sample, dt=1e-3)
    P, F = [sim.pose()], [np.zeros(2)]
    still = 0
    while len(P) < 60000 and still < 300:
        sim.step()
        P.append(sim.pose())
        F.append(b[:2] * sim.velocity()[:2] - sample.force[:2])
        still = still + 1 if np.linalg.norm(sim.velocity()[:2]) < 1e-6 else 0
    P, F = np.array(P), np.array(F)
    if seconds is not None and len(P) < seconds * 1000:
        extra = int(seconds * 1000) - len(P)
        P = np.vstack([P, np.repeat(P[-1:], extra, axis=0)])
        F = np.vstack([F, np.repeat(F[-1:], extra, axis=0)])
    rng = np.random.default_rng(seed)
    sen = world.sensor
    P = P + sen["position_sigma"] * rng.standard_normal(P.shape)
    F = F + sen["force_sigma"] * rng.standard_normal(F.shape)
    return np.arange(len(P)) / 1000.0, P, F


def _observer_benchmarks(quick):
    import resource

    from featuregraph.geometry.formats import dumps_document
    from featuregraph.runtime.graphio import graph_from_document
    from featuregraph.runtime.observer import Observer
    from featuregraph.runtime.traces import Trace, observe_trace
    world = load_world(bundled_world_paths()["gearshift-maze"])
    cs = compute_cspace(world)
    proj = ForwardProjection(world, cs, seed=0, rollouts=20, chain=5, backprojection_cells=32,
                             actions=["a8"])
    doc = build_graph_document(world, cs, rollouts=20, actions=["a8"], projection=proj)
    import json
    graph = graph_from_document(json.loads(dumps_document(doc)))
    t, P, F = _maze_trace(world)
    trace = Trace(t, P, F, None, None)
    t0 = time.perf_counter()
    res = observe_trace(graph, trace, action="a8")
    wall = time.perf_counter() - t0
    out = {"observer_realtime_factor": float(t[-1] / wall),
           "observer_trace_seconds": float(t[-1]),
           "observer_final_node": next(iter(res[-1][1]))}
    # memory: stream a long trace, keep nothing
    n = 200_000 if quick else 1_000_000
    t, P, F = _maze_trace(world, seconds=n / 1000.0, seed=1)
    obs = Observer(graph, action="a8")

    def rss_mb():
        with open("/proc/self/status") as fh:
            for line in fh:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1]) / 1024.0
        return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0

    chunk = 4096
    marks = {}
    for i in range(0, n, chunk):
        obs.update(t[i:i + chunk], P[i:i + chunk], F[i:i + chunk])
        if i >= n // 10 and "start" not in marks:
            marks["start"] = rss_mb()
    marks["end"] = rss_mb()
    out["observer_rss_growth_mb"] = marks["end"] - marks["start"]
    out["observer_long_trace_samples"] = n
    out["observe_peak_memory_mb"] = _observe_memory(doc, quick)
    return out


def _ngon_world_file(folder, n):
    """A point among one regular n-gon (radius 50 mm): point-hole's world with
    the block replaced."""
    import math
    doc = json.loads(bundled_world_paths()["point-hole"].read_text())
    a = 2 * math.pi * np.arange(n) / n
    doc["obstacles"] = [{"name": "ngon", "vertices": [[0.05 * math.cos(x),
                                                      0.05 * math.sin(x) - 0.05]
                                                     for x in a]}]
    doc["start"]["pose"] = [0.0, 0.02]
    path = folder / f"ngon{n}.json"
    path.write_text(json.dumps(doc))
    return path


def _cspace_ngon(quick):
    """cspace seconds per n (this code; 8f34057 too unless quick) and the largest
    ratio per doubling from n = 400 on."""
    import sys
    import tempfile
    from pathlib import Path

    from baseline import baseline_python, run_cli
    sizes = [100 * 2 ** k for k in range(6 if quick else 11)]
    old_py = None if quick else baseline_python("8f34057")
    out = {"n": sizes, "seconds": [], "baseline_8f34057_seconds": []}
    with tempfile.TemporaryDirectory() as folder:
        folder = Path(folder)
        for n in sizes:
            path = _ngon_world_file(folder, n)
            res = folder / "cs.json"
            out["seconds"].append(run_cli(sys.executable, ["cspace", path, "-o", res,
                                                           "--quiet"])["seconds"])
            if old_py is not None and n <= 12800:
                out["baseline_8f34057_seconds"].append(
                    run_cli(old_py, ["cspace", path, "-o", res, "--quiet"])["seconds"])
    t = out["seconds"]
    ratios = [t[k + 1] / t[k] for k in range(len(t) - 1) if sizes[k] >= 400]
    out["largest_doubling_ratio"] = max(ratios)
    # the scaling itself: the geometric mean per doubling (single ratios are noisy)
    return out, float(np.prod(ratios) ** (1.0 / len(ratios)))


def _observe_memory(graph_doc, quick):
    """Peak RSS of ``featuregraph observe`` on a long maze trace, in its own process."""
    import sys
    import tempfile
    from pathlib import Path

    from baseline import baseline_python, run_cli
    from featuregraph.geometry.formats import dumps_document
    from featuregraph.runtime.traces import Trace
    rows = 200_000 if quick else 1_000_000
    world = load_world(bundled_world_paths()["gearshift-maze"])
    t, P, F = _maze_trace(world, seconds=rows / 1000.0, seed=1)
    out = {"rows": rows}
    with tempfile.TemporaryDirectory() as folder:
        folder = Path(folder)
        (folder / "g.json").write_text(dumps_document(graph_doc))
        Trace(t[:rows], P[:rows], F[:rows], None, None).save(folder / "t.csv")
        argv = ["observe", folder / "g.json", folder / "t.csv", "-o", folder / "o.csv",
                "--quiet", "--action", "a8"]
        r = run_cli(sys.executable, argv)
        out.update(peak_mb=r["peak_mb"], seconds=r["seconds"])
        if not quick:
            r = run_cli(baseline_python("8f34057"), argv)
            out.update(baseline_8f34057_peak_mb=r["peak_mb"],
                       baseline_8f34057_seconds=r["seconds"])
    return out


def _observer_realtime_by_world(quick):
    """Trace seconds / observer seconds on each bundled world's graph: an
    observer of a graph object no observer has used (``realtime_factor``, best
    of 3, each on a fresh copy), and a second observer of the same graph
    object (``warm_realtime_factor``: what it builds from the graph alone is
    built already, as for an evaluation's or calibration's next trial)."""
    import dataclasses

    import featuregraph as fg
    from featuregraph.runtime.traces import observe_trace
    out, graphs = {}, {}
    for name in bundled_world_paths():
        world = fg.load_world(name)
        graph = graphs[name] = fg.compile_graph(world, seed=0,
                                                **({"rollouts": 10} if quick else {}))
        trace = fg.simulate(world, [graph.actions[0]], seed=1, graph=graph)
        cold = warm = math.inf
        for _ in range(3):                  # best of 3: these machines are noisy
            fresh = dataclasses.replace(graph)          # nothing built for it yet
            t0 = time.perf_counter()
            observe_trace(fresh, trace)
            cold = min(cold, time.perf_counter() - t0)
            t0 = time.perf_counter()
            observe_trace(fresh, trace)
            warm = min(warm, time.perf_counter() - t0)
        out[name] = {"nodes": len(graph.nodes), "trace_seconds": float(trace.t[-1]),
                     "realtime_factor": float(trace.t[-1] / cold),
                     "warm_realtime_factor": float(trace.t[-1] / warm)}
    out["min"] = min(v["realtime_factor"] for v in out.values())
    return out, graphs


def _ph_vs_river(n=200_000):
    from featuregraph.runtime.changedetect import PageHinkley
    rng = np.random.default_rng(0)
    x = rng.standard_normal(n).tolist()
    ph = PageHinkley(15.0)
    t0 = time.perf_counter()
    for v in x:
        if ph.update(v - 0.5):
            ph.restart()
    ours = n / (time.perf_counter() - t0)
    try:
        from river import drift
    except ImportError:
        return {"ph_samples_per_s": ours, "ph_vs_river_throughput": None}
    rv = drift.PageHinkley(threshold=15.0)
    t0 = time.perf_counter()
    for v in x:
        rv.update(v)
    theirs = n / (time.perf_counter() - t0)
    return {"ph_samples_per_s": ours, "river_samples_per_s": theirs,
            "ph_vs_river_throughput": ours / theirs}


def _simulate_rates(quick):
    """Simulated seconds per wall second of labelled traces (graph labels)."""
    from featuregraph.projection.sensing import simulate_trace
    out = {}
    for name, action in (("gearshift-maze", "a8"), ("guarded-corner", "combined")):
        world = load_world(bundled_world_paths()[name])
        cs = compute_cspace(world)
        doc = build_graph_document(world, cs)
        t0 = time.perf_counter()
        tr = simulate_trace(world, cs, [(action, 0.0)], seed=0, graph_doc=doc,
                            duration=5.0 if quick else 20.0)
        out[name] = float(tr["t"][-1] / (time.perf_counter() - t0))
    return out


#: Each key's goal (issue 29; the observer's and the suite's too).
GOALS = {
    "compile_speedup_vs_570e692": ">= 4 on every bundled world, >= 8 on the maze "
                                  "(defaults, 1 worker; not --quick)",
    "planar_labelled_steps_per_s": ">= 500000 body-steps/s per core",
    "projection_overhead_ratio": "labelled / bare one-body pymunk loop (a batched engine: < 1)",
    "quasistatic_steps_per_s": ">= 50000",
    "worker_scaling_2v1": ">= 1.8 (full maze compile)",
    "observer_realtime_by_world": "min >= 50 (realtime_factor: a graph no observer has used)",
    "observer_p99_update_ms": "largest graph, one sample per call: p99 <= 0.15 ms, "
                              "worst <= 2 ms, mean <= 0.143 ms (a 7 kHz stream)",
    "observer_reset_worst_ms": "<= 2 (the update that resets, largest graph)",
    "runtime_import_seconds": "<= 0.5 (python -c 'fg.Observer(fg.load_graph(largest))')",
    "observe_peak_memory_mb": "<= 200 on a 1e6-row trace",
    "cspace_ngon_doubling_ratio": "<= 2 per doubling up to 1e5",
    "evaluate_mujoco_seconds_per_trial": "570e692 / this >= 3 (maze, 4 actions x 2 trials; "
                                         "not --quick)",
}


def _observer_latency(graph, quick):
    """Per-call latency of ``Observer.update`` with one raw sample per call, on
    ``graph`` (the largest bundled one) and a simulated trace of its first
    action."""
    import featuregraph as fg
    from featuregraph.compiler.api import graph_world
    world = graph_world(graph)
    trace = fg.simulate(world, [graph.actions[0]], seed=1, graph=graph)
    obs = fg.Observer(graph, action=graph.actions[0])
    n = min(len(trace.t), 2000 if quick else 20000)
    lat = np.empty(n)
    for i in range(n):
        t0 = time.perf_counter()
        obs.update(trace.t[i], trace.position[i], trace.force[i])
        lat[i] = time.perf_counter() - t0
    return {"graph": world.name, "nodes": len(graph.nodes), "samples": n,
            "mean": float(lat.mean() * 1e3), "p99": float(np.percentile(lat, 99) * 1e3),
            "worst": float(lat.max() * 1e3)}


def _observer_started_in_contact(graph):
    """An observer started while the body already rests in contact (its start
    distribution is free space, so every path mismatches and it resets, §9.3),
    one raw sample per call on ``graph`` (the largest bundled one): the worst
    update, the reset's, and whether it then names the resting node."""
    import featuregraph as fg
    from featuregraph.compiler.api import graph_world
    world = graph_world(graph)
    trace = fg.simulate(world, [graph.actions[0]], seed=1, graph=graph)
    final = trace.label[-1]
    i0 = min(trace.label.index(final) + 40, len(trace.t) - 300)
    obs = fg.Observer(graph, action=graph.actions[0])
    lat = []
    for i in range(i0, len(trace.t)):
        t0 = time.perf_counter()
        obs.update(trace.t[i], trace.position[i], trace.force[i])
        lat.append(time.perf_counter() - t0)
    return {"graph": world.name, "samples": len(lat), "resets": obs.resets,
            "worst_ms": max(lat) * 1e3, "names_the_resting_node": obs.best() == final}


def _runtime_import(graph) -> dict:
    """Wall seconds of a new process that imports featuregraph, loads ``graph``
    and makes its observer (best of 3), and whether a solver or a heavy
    library was imported on the way."""
    import subprocess
    import sys
    import tempfile
    heavy = ("shapely", "scipy", "pymunk", "networkx", "jsonschema", "numba",
             "featuregraph.compiler", "featuregraph.projection")
    with tempfile.TemporaryDirectory() as folder:
        path = f"{folder}/g.json"
        graph.save(path)
        code = ("import sys, featuregraph as fg\n"
                f"fg.Observer(fg.load_graph({path!r}))\n"
                f"print(sorted(m for m in sys.modules if m.startswith({heavy!r})))\n")
        best, loaded = float("inf"), None
        for _ in range(3):
            t0 = time.perf_counter()
            r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                               check=True)
            best = min(best, time.perf_counter() - t0)
            loaded = r.stdout.strip()
    return {"graph": graph.document["world"]["name"], "seconds": best, "heavy_modules": loaded}


def _compile_vs(commit, quick) -> dict:
    """Every bundled world compiled at the defaults on one worker by ``commit``
    and by this code, alternating, each in its own process timed around the
    CLI's main: seconds and the speed-up."""
    from baseline import compare
    out = {name: compare(commit, name) for name in bundled_world_paths()}
    out["min_speedup"] = min(v["speedup"] for v in out.values() if v["speedup"] is not None)
    # like for like: without the calibration trials, which the old commit never ran
    same_work = {name: compare(commit, name, new_extra=("--calibration-trials", "0"))
                 for name in bundled_world_paths()}
    out["without_calibration"] = same_work
    out["without_calibration_min_speedup"] = min(
        v["speedup"] for v in same_work.values() if v["speedup"] is not None)
    return out


def _evaluate_mujoco(quick):
    """Seconds per ``evaluate --engine mujoco`` trial on the maze, this code and
    (not --quick) 570e692 side by side, each in its own process (with the
    native engine's beside it), or why not."""
    import sys

    from baseline import baseline_python, evaluate_seconds
    from featuregraph.projection.mujoco_engine import available
    if not available():
        return {"skipped": "mujoco is not installed"}
    out = {"this": evaluate_seconds(sys.executable),
           "this_native": evaluate_seconds(sys.executable, engine="native")}
    if not quick:
        out["baseline_570e692"] = evaluate_seconds(baseline_python("570e692"))
        out["speedup"] = out["baseline_570e692"]["seconds_per_trial"] / \
            out["this"]["seconds_per_trial"]
    return out


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args(argv)
    start = time.perf_counter()
    n = 20 if args.quick else 60
    paths = bundled_world_paths()
    out = {"quick": args.quick}
    maze = load_world(paths["gearshift-maze"])
    cs = compute_cspace(maze)
    out["projection_overhead_ratio"], out["planar_labelled_steps_per_s"] = \
        _overhead(maze, cs, "a7", n)
    out["worker_scaling_2v1"], out["worker_scaling_seconds"] = _worker_scaling(args.quick)
    qs = _quasistatic_rate(5 if args.quick else 20)
    out["quasistatic_steps_per_s"] = qs["steps_per_s"]
    out["quasistatic_steps_per_s_with_setup"] = qs["steps_per_s_with_setup"]
    if not args.quick:
        import sys

        from baseline import baseline_python, quasistatic_rate
        rates = {"baseline_8f34057": [], "this": []}
        for _ in range(2):                      # alternating, each best of 3
            rates["baseline_8f34057"].append(quasistatic_rate(baseline_python("8f34057")))
            rates["this"].append(quasistatic_rate(sys.executable))
        old, new = max(rates["baseline_8f34057"]), max(rates["this"])
        out["quasistatic_vs_8f34057"] = {"baseline_steps_per_s": old, "steps_per_s": new,
                                         "speedup": new / old}
    if not args.quick:
        out["compile_speedup_vs_570e692"] = _compile_vs("570e692", args.quick)
    out["evaluate_mujoco_seconds_per_trial"] = _evaluate_mujoco(args.quick)
    out.update(_observer_benchmarks(args.quick))
    out["observer_realtime_by_world"], graphs = _observer_realtime_by_world(args.quick)
    largest = max(graphs.values(), key=lambda g: len(g.nodes))
    out["observer_p99_update_ms"] = _observer_latency(largest, args.quick)
    out["observer_reset_worst_ms"] = _observer_started_in_contact(largest)
    out["runtime_import_seconds"] = _runtime_import(largest)
    out["cspace_ngon"], out["cspace_ngon_doubling_ratio"] = _cspace_ngon(args.quick)
    out.update(_ph_vs_river())
    out["simulate_realtime_factor"] = _simulate_rates(args.quick)
    out["compile"] = {}
    out["cspace"] = {}
    chain, cells = (5, 32) if args.quick else (20, 64)
    for name in (["gearshift-maze", "guarded-corner"] if args.quick else
                 ["gearshift-maze", "guarded-corner", "point-hole", "planar-assembly"]):
        world = load_world(paths[name])
        t0 = time.perf_counter()
        c = compute_cspace(world)
        t1 = time.perf_counter()
        doc = build_graph_document(world, c, rollouts=n,
                                   projection=_projector(world, c, n, chain, cells))
        t2 = time.perf_counter()
        out["cspace"][name] = {"manifolds": len(c.manifolds), "seconds": t1 - t0}
        out["compile"][name] = {
            "rollouts": {a: v["rollouts"] for a, v in doc["compiler"]["stopping"].items()},
            "rule": {a: v["rule"] for a, v in doc["compiler"]["stopping"].items()},
            "chained": sum(sum(v["chained"].values())
                           for v in doc["compiler"]["stopping"].values()),
            "action_edges": sum(e["kind"] == "action" for e in doc["edges"]),
            "free_partitions": sum(1 for nd in doc["nodes"] if nd.get("action")) // 2,
            "seconds": t2 - t0}
    out["goals"] = GOALS
    out["total_seconds"] = time.perf_counter() - start
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
