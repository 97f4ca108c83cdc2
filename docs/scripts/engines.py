"""The observer on trials from two physics engines: the native ones and MuJoCo.

Each bundled world is compiled once (seed 1, the default 100 rollouts) and evaluated with
the same seeds on both engines (``featuregraph evaluate --engine native`` and
``--engine mujoco``): trials of every action, the fraction of samples labelled
with the true node, per action, and the share of trials that end on the right
node; and the misses by cause (:func:`featuregraph.compiler.evaluate.miss_causes`:
the error budget).  The native engines are the ones the compiler projected the graph with;
MuJoCo is independent of them in its motion and contact forces (the sensor
model and the labelling of the truth are shared: :mod:`featuregraph.projection.mujoco_engine`).
"""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
from _common import parse_args, write_result

import featuregraph as fg

WORLDS = ("point-hole", "planar-assembly", "gearshift-maze", "triangle-block", "peg-in-hole",
          "guarded-corner", "wedge-ramp", "box-corner", "square-peg")


def _nonzero(misses):
    """A budget's causes that cost any samples, rounded (fractions of all samples)."""
    return {c: round(v, 4) for c, v in misses.items() if v > 0}


def main(argv=None):
    args = parse_args(__doc__.splitlines()[0], argv)
    worlds = WORLDS[:1] if args.quick else WORLDS
    trials = 1 if args.quick else 2
    out = {}
    for name in worlds:
        graph = fg.compile_graph(name, seed=1, rollouts=0 if args.quick else 100)
        row = {}
        for engine in ("native", "mujoco"):
            r = fg.evaluate(graph, trials, seed=args.seed, engine=engine)
            row[engine] = {"accuracy": r["accuracy"], "decoded_accuracy": r["decoded_accuracy"],
                           "samples": r["samples"],
                           "trials": r["trials"], "final_node_correct": r["final_node_correct"],
                           "per_action": {a: v["accuracy"] for a, v in r["per_action"].items()},
                           "misses": _nonzero(r["misses"]),
                           "per_action_misses": {a: _nonzero(v["misses"])
                                                 for a, v in r["per_action"].items()}}
        out[name] = row
    fig, ax = plt.subplots(figsize=(7.5, 3.4))
    x = np.arange(len(out))
    for k, engine in enumerate(("native", "mujoco")):
        ax.bar(x + (k - 0.5) * 0.4, [out[w][engine]["accuracy"] for w in out], 0.4,
               label=engine)
    ax.set_xticks(x, list(out), rotation=15, ha="right", fontsize=8)
    ax.set_ylim(0, 1.18)
    ax.set_yticks([0, 0.2, 0.4, 0.6, 0.8, 1.0])
    ax.set_ylabel("samples labelled right")
    ax.legend(fontsize=8, loc="upper center", ncol=2, frameon=False)
    ax.set_title("observer accuracy on trials from each physics engine", fontsize=10)
    fig.tight_layout()
    write_result(args, "engines", {"worlds": out, "trials_per_action": trials}, fig)


if __name__ == "__main__":
    main()
