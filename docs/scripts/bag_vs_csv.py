"""The observer on bag input against CSV input, on every bundled world.

Each trial is one simulated trace (0.3 s at rest, then the action) observed
twice: from the clean trace, as ``observe TRACE.csv`` reads it, and from the
same trace written as a robot would record it - an MCAP bag with the wrench in
the frame of a sensor mounted upside down, turned 90 degrees and 2 cm off the
body's origin, a bias of (0.4, -0.3, 1.2) N and (0.02, -0.01, 0.005) N m, the
pose at half the wrench's rate, every header stamp jittered by 50 us - read
back with ``--bias auto`` (the bias found from the initial stationary segment,
the pose interpolated and slerped, the wrench resampled onto the graph's
grid).  Reported per world: the fraction of samples labelled with the true
node from each input (:func:`featuregraph.compiler.evaluate.score_trial`), and
the largest error of the bias found.
"""

from __future__ import annotations

import math
import tempfile
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
from _common import parse_args, write_result

import featuregraph as fg
from featuregraph.compiler.evaluate import score_trial
from featuregraph.geometry.cspace import compute_cspace
from featuregraph.projection.sensing import simulate_trace
from featuregraph.runtime.alignment import align_streams
from featuregraph.runtime.bags import read_bag, write_bag
from featuregraph.runtime.tracefile import Trace
from featuregraph.worlds import bundled_world_paths

MOUNT = {"xyz": [0.0, 0.0, 0.02], "rpy": [math.pi, 0.0, math.pi / 2]}
BIAS = [0.4, -0.3, 1.2, 0.02, -0.01, 0.005]
HOLD_S = 0.3


def _bag_run(graph, world, doc, tr, folder, seed):
    trace = Trace(tr["t"], tr["position"], tr["force"], list(tr["action"]), None,
                  position_columns=world.kind.position_columns,
                  force_columns=world.kind.force_columns)
    path = Path(folder) / f"{world.name}-{seed}.mcap"
    write_bag(trace, path, "mcap", world=world, mount=MOUNT, bias=BIAS, pose_every=2,
              stamp_jitter_s=50e-6, seed=seed)
    aligned = align_streams(read_bag(path, "/wrench", "/pose", "/action"), doc, bias="auto")
    res = []
    for seg in aligned.segments:
        res += fg.Observer(graph, action=seg.action[0]).run(seg.t, seg.position, seg.force,
                                                             actions=seg.action)
    return res, aligned


def _world(name, args, folder):
    world = fg.load_world(name)
    graph = fg.compile_graph(world, seed=1, rollouts=0 if args.quick else 100)
    cs = compute_cspace(world)
    doc = graph.document["world"]      # no mount: the bag's /tf_static gives it, as on a robot
    trials = 1 if args.quick else 3
    actions = graph.actions[:1] if args.quick else graph.actions
    csv_ok = bag_ok = n = 0
    bias_err = 0.0
    for ai, action in enumerate(actions):
        for k, kid in enumerate(np.random.SeedSequence([args.seed, ai]).spawn(trials)):
            seed = int(kid.generate_state(1)[0])
            tr = simulate_trace(world, cs, [(action, 0.0)], seed=seed, graph_doc=graph.document,
                                rest_time=0.5, hold=HOLD_S)
            res = fg.Observer(graph, action=action).run(tr["t"], tr["position"], tr["force"],
                                                        actions=tr["action"])
            a = score_trial(graph.document, tr, res)
            bag_res, aligned = _bag_run(graph, world, doc, tr, folder, seed)
            b = score_trial(graph.document, tr, bag_res)
            csv_ok, bag_ok, n = csv_ok + a["correct"], bag_ok + b["correct"], n + a["samples"]
            bias_err = max(bias_err, float(np.max(np.abs(aligned.bias.wrench - BIAS))))
    return {"trials": trials * len(actions), "samples": n, "csv_accuracy": csv_ok / n,
            "bag_accuracy": bag_ok / n, "difference": (bag_ok - csv_ok) / n,
            "bias_max_error": bias_err}


def main(argv=None):
    args = parse_args(__doc__.splitlines()[0], argv)
    worlds = {}
    with tempfile.TemporaryDirectory() as folder:
        for name in sorted(bundled_world_paths()):
            worlds[name] = _world(name, args, folder)
    fig, ax = plt.subplots(figsize=(7.5, 3.4))
    x = np.arange(len(worlds))
    ax.bar(x - 0.2, [w["csv_accuracy"] for w in worlds.values()], 0.4, label="CSV (clean)")
    ax.bar(x + 0.2, [w["bag_accuracy"] for w in worlds.values()], 0.4,
           label="bag (mount, bias, half-rate pose, jitter)")
    ax.set_xticks(x, list(worlds), rotation=20, ha="right", fontsize=8)
    ax.set_ylabel("samples labelled right")
    ax.set_ylim(0, 1.18)
    ax.set_yticks([0, 0.2, 0.4, 0.6, 0.8, 1.0])
    ax.legend(fontsize=8, loc="upper center", ncol=2, frameon=False)
    ax.set_title("observer accuracy: bag input vs CSV input", fontsize=10)
    fig.tight_layout()
    write_result(args, "bag_vs_csv", {"worlds": worlds, "mount": MOUNT, "bias": BIAS,
                                      "hold_s": HOLD_S}, fig)


if __name__ == "__main__":
    main()
