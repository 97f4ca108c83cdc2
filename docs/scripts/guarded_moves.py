"""Tracking guarded moves (thesis §9.1, Figs 9.1-9.5) on the bundled guarded corner.

The world (``worlds/guarded-corner.json``) is compiled to its feature graph, then
seeded simulated trials (:func:`featuregraph.projection.sensing.simulate_trace`)
run through the observer with the actions as context:

1. *move until contact* (§9.1.1): at rest, then ``down`` onto the table; with
   the 2 mm exploratory sinusoid of §9.1.1 (0.3 Hz base: faster would lift the
   damper-controlled fingertip off the table) and without.  The thesis's
   sequence 0 -> 1 -> 2 -> 1 -> 3 is here (free, fixed) -> (free, moving) ->
   impact -> (table, fixed); the thesis's first impact came from the position
   controller's start-up acceleration, which a generalized damper does not have.
2. *the single command* (§9.1.2): ``combined`` (100, -100, -200) mN takes the
   fingertip from free space to the table, along it to the wall and into the
   corner.
3. *three actions* (§9.1.3, Fig 9.5): ``down``, then ``to-wall`` at 3 s, then
   ``to-corner`` at 30 s; the thesis: no error in 20 trials.

Every trace of the first three scenarios also runs through the context-free
observer (every node may follow every node, uniform start; §7.3.2; left out of
the three-action one: its minute-long traces take that observer minutes each).  A trial's *sequence* is right when the observer's most probable node passes
through the same non-impact nodes, each for at least 40 ms, as the truth
(:func:`featuregraph.compiler.evaluate.segments`).
"""

from __future__ import annotations

import math

import matplotlib.pyplot as plt
import numpy as np
from _common import parse_args, world_graph, write_result

from featuregraph.compiler.evaluate import plot_trial, score_trial
from featuregraph.geometry.cspace import compute_cspace
from featuregraph.runtime.observer import Observer
from featuregraph.projection.sensing import simulate_trace

SCENARIOS = {
    "move_until_contact": ([("stop", 0.0), ("down", 0.3)], None),
    "move_until_contact_exploring": ([("stop", 0.0), ("down", 0.3)], (0.002, 0.3)),
    "single_command": ([("combined", 0.0)], None),
    "three_actions": ([("down", 0.0), ("to-wall", 3.0), ("to-corner", 30.0)], None),
}
TRIALS = {"move_until_contact": 10, "move_until_contact_exploring": 10, "single_command": 10,
          "three_actions": 20}


_STATE = {}


def _init_worker(doc, world_path):
    """A worker's graph, world and C-space (made once per process)."""
    from featuregraph.geometry.world import load_world
    from featuregraph.runtime.graphio import graph_from_document
    world = load_world(world_path)
    _STATE.update(graph=graph_from_document(doc), world=world, cs=compute_cspace(world))


def _trial(job):
    """One seeded trial: the simulated trace through the observer (and the
    context-free one); the trace and the result too for the first of a scenario."""
    name, moves, explore, seed, context_free, keep = job
    graph, world, cs = _STATE["graph"], _STATE["world"], _STATE["cs"]
    doc = graph.document
    tr = simulate_trace(world, cs, moves, seed=seed, graph_doc=doc, rest_time=0.5,
                        explore=explore)
    obs = Observer(graph, action=moves[0][0])
    res = obs.run(tr["t"], tr["position"], tr["force"], actions=tr["action"])
    sc = score_trial(doc, tr, res)
    row = {"accuracy": sc["correct"] / sc["samples"],
           "context_free_accuracy": None, "context_free_final_node_correct": None,
           "final_node_correct": sc["final"], "sequence_correct": sc["sequence_correct"],
           "true_sequence": sc["true_sequence"], "observed_sequence": sc["observed_sequence"],
           "samples": sc["samples"], "delays_s": sc["delays"], "missed_changes": sc["missed"],
           "global_resets": obs.resets}
    if context_free:
        cf = Observer(graph, action=moves[0][0], context_free=True).run(
            tr["t"], tr["position"], tr["force"], actions=tr["action"])
        sc_cf = score_trial(doc, tr, cf)
        row["context_free_accuracy"] = sc_cf["correct"] / sc_cf["samples"]
        row["context_free_final_node_correct"] = sc_cf["final"]
    return row, ((moves[-1][0], tr, res) if keep else None)


def run_scenarios(graph, world_path, scenarios, trials, seed, context_free=True, workers=1):
    """Every scenario's trials (seeded per scenario and trial: the same rows
    whatever the number of worker processes)."""
    jobs = []
    for si, (name, (moves, explore)) in enumerate(scenarios.items()):
        kids = np.random.SeedSequence([seed, si]).spawn(trials[name])
        for j, kid in enumerate(kids):
            jobs.append((name, moves, explore, int(kid.generate_state(1)[0]),
                         context_free and name != "three_actions", j == 0))
    if workers > 1:
        from concurrent.futures import ProcessPoolExecutor
        with ProcessPoolExecutor(workers, initializer=_init_worker,
                                 initargs=(graph.document, world_path)) as ex:
            done = list(ex.map(_trial, jobs))
    else:
        _init_worker(graph.document, world_path)
        done = [_trial(j) for j in jobs]
    out, pictures = {}, {}
    for name, (moves, explore) in scenarios.items():
        rows = [r for (r, _), job in zip(done, jobs) if job[0] == name]
        typical = next(p for (_, p), job in zip(done, jobs) if job[0] == name and job[5])
        pictures[name] = typical
        n = sum(r["samples"] for r in rows)
        cf = rows[0]["context_free_accuracy"] is not None
        out[name] = {"actions": [list(m) for m in moves],
                     "explore": list(explore) if explore else None,
                     "trials": len(rows),
                     "sequences_correct": sum(r["sequence_correct"] for r in rows),
                     "final_node_correct": sum(r["final_node_correct"] for r in rows),
                     "accuracy": sum(r["accuracy"] * r["samples"] for r in rows) / n,
                     "context_free_accuracy": sum(r["context_free_accuracy"] * r["samples"]
                                                  for r in rows) / n if cf else None,
                     "context_free_final_node_correct": sum(
                         r["context_free_final_node_correct"] for r in rows) if cf else None,
                     "global_resets": sum(r["global_resets"] for r in rows),
                     "per_trial": rows}
    return out, pictures


def main(argv=None):
    args = parse_args(__doc__.splitlines()[0], argv, graph=True, workers=True)
    world, graph = world_graph(args, "guarded-corner",
                               {"rollouts": 20, "chain": 10} if args.quick else {})
    trials = {k: (2 if args.quick else v) for k, v in TRIALS.items()}
    scen = SCENARIOS if not args.quick else {k: SCENARIOS[k] for k in
                                             ("move_until_contact", "three_actions")}
    # (--quick leaves the slow context-free runs out)
    from featuregraph.worlds import bundled_world_paths
    out, pictures = run_scenarios(graph, bundled_world_paths()["guarded-corner"], scen, trials,
                                  args.seed, context_free=not args.quick,
                                  workers=args.workers)
    for name, typical in pictures.items():
        plot_trial(typical, str(args.out_dir / f"guarded_moves_{name}.png"))
    fig, ax = plt.subplots(figsize=(7, 3.2))
    names = list(out)
    ax.bar(range(len(names)), [out[n]["sequences_correct"] / out[n]["trials"] for n in names],
           label="sequence right")
    ax.plot(range(len(names)), [out[n]["accuracy"] for n in names], "ko", label="samples right")
    cf_names = [i for i, n in enumerate(names) if out[n]["context_free_accuracy"] is not None]
    if cf_names:
        ax.plot(cf_names, [out[names[i]]["context_free_accuracy"] for i in cf_names], "rx",
                label="samples right, context-free")
    ax.set_xticks(range(len(names)))
    ax.set_xticklabels([n.replace("_", "\n") for n in names], fontsize=7)
    ax.set_ylim(0, 1.05)
    ax.legend(fontsize=7, loc="lower left")
    ax.set_title("guarded moves on the guarded corner (§9.1)")
    fig.tight_layout()
    write_result(args, "guarded_moves", {"graph_nodes": len(graph.document["nodes"]),
                                         "scenarios": out,
                                         "trial_pictures": {n: f"guarded_moves_{n}.png"
                                                            for n in pictures}}, fig)


if __name__ == "__main__":
    main()
