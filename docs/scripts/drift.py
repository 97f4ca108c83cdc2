"""A drifting force bias in free space, with and without the observer's re-tare.

A real F/T sensor's bias drifts with temperature.  Each trial holds the body at
rest in free space for ``HOLD_S`` seconds while the bias ramps at ``DRIFT`` force
sigmas a minute along a seeded direction
(:class:`featuregraph.projection.sensing.SensorModel`'s ``bias_drift``), then
runs the world's first action.  The observer runs twice on each trace: as it
ships (re-tare in free space, ``bias_time_s`` 5 s) and with the re-tare off.
Reported per world and setting: samples labelled with the true node, over the
hold and over the whole trial, the MAP node changes during the hold (free space
split into segments), global resets, and whether the final node is right.
"""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
from _common import parse_args, write_result

import featuregraph as fg
from featuregraph.compiler.evaluate import score_trial
from featuregraph.projection.sensing import SensorModel, simulate_trace

WORLDS = ("point-hole", "guarded-corner")
HOLD_S = 120.0
DRIFT = 5.0
SETTINGS = {"re-tare": {}, "no re-tare": {"bias_time_s": 0.0}}


def trial(world, cs, graph, seed, hold, options):
    act = graph.actions[0]
    tr = simulate_trace(world, cs, [(act, 0.0)], seed=seed, graph_doc=graph.document,
                        hold=hold, sensor=SensorModel(bias_drift=DRIFT))
    obs = fg.Observer(graph, action=act, **options)
    res = obs.run(tr["t"], tr["position"], tr["force"], actions=tr["action"])
    sc = score_trial(graph.document, tr, res)
    rate = float(world.sensor["rate_hz"])
    maps = [next(iter(p), "") for _, p in res]
    held = [i for i, (t, _) in enumerate(res) if t < hold]
    truth = [tr["label"][min(int(round(res[i][0] * rate)), len(tr["label"]) - 1)]
             for i in held]
    return {"accuracy": sc["correct"] / sc["samples"],
            "held_accuracy": float(np.mean([maps[i] == t for i, t in zip(held, truth)])),
            "held_map_changes": int(sum(maps[i] != maps[i - 1] for i in held[1:])),
            "global_resets": int(obs.resets), "final_node_correct": bool(sc["final"])}


def main(argv=None):
    args = parse_args(__doc__.splitlines()[0], argv)
    hold = 10.0 if args.quick else HOLD_S
    seeds = (1,) if args.quick else (1, 2, 3)
    out = {}
    for name in WORLDS[:1] if args.quick else WORLDS:
        world = fg.load_world(name)
        cs = fg.compute_cspace(world)
        graph = fg.compile_graph(world, seed=1, rollouts=0 if args.quick else 20)
        out[name] = {label: [trial(world, cs, graph, s, hold, opts) for s in seeds]
                     for label, opts in SETTINGS.items()}
    fig, ax = plt.subplots(figsize=(7.0, 3.2))
    x = np.arange(len(out))
    for k, label in enumerate(SETTINGS):
        ax.bar(x + (k - 0.5) * 0.4, [np.mean([r["held_accuracy"] for r in out[w][label]])
                                     for w in out], 0.4, label=label)
    ax.set_xticks(x, list(out))
    ax.set_ylim(0, 1.15)
    ax.set_ylabel("held samples labelled right")
    ax.set_title(f"{DRIFT:g} force sigmas a minute of bias drift over a {hold:g}-s hold",
                 fontsize=10)
    ax.legend(fontsize=8, loc="upper center", ncol=2, frameon=False)
    fig.tight_layout()
    write_result(args, "drift", {"worlds": out, "hold_s": hold, "drift_sigmas_per_min": DRIFT,
                                 "seeds": list(seeds)}, fig)


if __name__ == "__main__":
    main()
