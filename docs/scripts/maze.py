"""The gear-shift maze (thesis §9.2, Figs 9.6-9.8) and recognition with and without
context (§7.3.2-7.3.3).

The bundled ``gearshift-maze`` world is compiled to its feature graph (C-space
contact manifolds, back-projection partitions of free space, Monte-Carlo edges);
then 20 seeded simulated trials of action ``a8`` - the thesis's action 1, which
takes the fingertip from the start region through the maze to its tail's end
corner - run through the observer with the graph's context, and the same traces
through the context-free observer (every node may follow every node, uniform
start).  Reported: samples labelled with the exact node, samples labelled up to
nodes whose models are identical (the free-space partitions of one action share
their models: only context tells them apart), final node, feature sequences,
detection delays (:func:`featuregraph.compiler.evaluate.evaluate_graph`).
The same trials also run with the high-frequency models alone (the observer's
``models=("hf",)`` ablation), scored by the high-frequency class of the chosen
node - the setting of §7.3's experiment.  The thesis: every trial tracked to
the end; context raised the labelling of its high-frequency experiment from
66 % to 95 %.
"""

from __future__ import annotations


import matplotlib.pyplot as plt
from _common import parse_args, world_graph, write_result

from featuregraph.compiler.evaluate import evaluate_graph, plot_trial
from featuregraph.geometry.cspace import compute_cspace

ACTION = "a8"


def main(argv=None):
    args = parse_args(__doc__.splitlines()[0], argv, graph=True)
    world, graph = world_graph(args, "gearshift-maze",
                               {"actions": [ACTION],
                                **({"rollouts": 20, "chain": 5} if args.quick else {})})
    cs = compute_cspace(world)
    trials = 2 if args.quick else 20
    report, typical = evaluate_graph(graph, world, cs, trials, seed=args.seed,
                                     actions=[ACTION], context_free=True)
    # §7.3's experiment: recognition from the high-frequency models alone, scored
    # as the thesis did by the high-frequency class (stationary, moving in free
    # space, moving in contact, impact) of the chosen node
    hf_only, _ = evaluate_graph(graph, world, cs, trials, seed=args.seed, actions=[ACTION],
                                context_free=True, observer_options={"models": ("hf",)})
    plot_trial(typical, str(args.out_dir / "maze_trial.png"))
    fig, ax = plt.subplots(figsize=(7.5, 3.4))
    cf = report["context_free"]
    labels = ["exact node", "up to equal\nmodels", "final node", "HF-only:\nHF class"]
    ctx = [report["accuracy"], report["accuracy_up_to_equal_models"],
           report["final_node_correct"], hf_only["accuracy_by_model"]["hf"]]
    free = [cf["accuracy"], cf["accuracy_up_to_equal_models"], cf["final_node_correct"],
            hf_only["context_free"]["accuracy_by_model"]["hf"]]
    x = range(len(labels))
    ax.bar([i - 0.2 for i in x], ctx, width=0.4, label="with context (graph)")
    ax.bar([i + 0.2 for i in x], free, width=0.4, label="context-free")
    ax.set_xticks(list(x))
    ax.set_xticklabels(labels)
    ax.set_ylim(0, 1.05)
    ax.set_ylabel("fraction right")
    ax.set_title(f"gear-shift maze, {trials} trials of {ACTION} (§9.2, §7.3)")
    ax.legend(fontsize=7, loc="lower right")
    fig.tight_layout()
    nodes = graph.document["nodes"]
    write_result(args, "maze", {"action": ACTION, "graph_nodes": len(nodes),
                                "graph_free_partitions": sum(n["kind"] == "free" for n in nodes),
                                "report": report, "hf_only": hf_only,
                                "trial_picture": "maze_trial.png"}, fig)


if __name__ == "__main__":
    main()
