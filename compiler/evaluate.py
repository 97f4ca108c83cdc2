"""End-to-end evaluation: simulated trials through the observer (thesis §7.3, ch. 9).

For every action of a graph, ``trials`` seeded simulations of the world
(:func:`featuregraph.projection.sensing.simulate_trace`, labelled with the
graph's node ids) are run through the observer, and its most probable node at
each conditioned sample is compared with the truth.  The report has the
fraction of samples labelled correctly, a confusion matrix by node kind
(free / contact / impact), the detection delay of every true transition, the
final-node correctness, and optionally the same for a *context-free* observer
(every node may follow every node, uniform start: §7.3.2).
"""

from __future__ import annotations

import numpy as np

from featuregraph.projection.sensing import simulate_trace
from featuregraph.runtime.observer import Observer
from featuregraph.runtime.signals import Conditioner

__all__ = ["contact_state", "evaluate_graph", "miss_causes", "plot_trial", "score_trial",
           "segments"]

KINDS = ("free", "contact", "impact")
MODEL_KINDS = ("constraint", "velocity", "hf")


#: Segments shorter than this (s) are left out of the sequences compared.
MIN_SEGMENT_S = 0.04
#: A miss naming the true node of a sample this close in time (s) is a timing miss.
TIMING_WINDOW_S = 0.1
#: The reliability table's bins of the most probable node's probability.
CALIBRATION_BINS = (0.0, 0.2, 0.4, 0.6, 0.8, 0.9, 0.95, 0.99, 0.999, 1.0)
#: A probability at or above this is a confident answer.
CONFIDENT_P = 0.99
#: The causes a miss is put down to, in the order they are tried (:func:`miss_causes`).
MISS_CAUSES = ("impact", "timing", "equal_models", "motion", "partition", "component",
               "contact_set_moving", "contact_set_fixed")


def segments(labels, times, kinds, min_s=MIN_SEGMENT_S):
    """The sequence of non-impact nodes a label stream stays in for at least
    ``min_s`` seconds, repeats collapsed (the feature sequence of §9.1).

    Examples
    --------
    >>> import numpy as np
    >>> kinds = {"a": "free", "hit": "impact", "b": "contact"}
    >>> segments(["a", "a", "hit", "b", "b", "b"], np.arange(6) * 0.05, kinds)
    ['a', 'b']
    """
    out, start = [], 0
    for i in range(1, len(labels) + 1):
        if i == len(labels) or labels[i] != labels[start]:
            lab = labels[start]
            end = times[i - 1]
            if kinds.get(lab) != "impact" and end - times[start] >= min_s - 1e-12 and \
                    (not out or out[-1] != lab):
                out.append(lab)
            start = i
    return out


def miss_causes(graph_doc, maps, truth, times):
    """Each wrong sample's cause, counted (the error budget of a trial).

    A miss is put down to the first of :data:`MISS_CAUSES` that fits: an
    impact node on either side (the ringing of a transition); *timing*, the
    label is the true node of a sample within :data:`TIMING_WINDOW_S` (a
    change detected late or early); *equal_models*, both nodes have the same
    three models (the sensors cannot tell them apart); *motion*, the same
    manifold but fixed against moving; *partition*, the same manifold and
    motion but another back-projection partition; *component*, the same
    contacts on another connected piece of their manifold; else a different
    contact set, while the body truly moves or truly rests.

    Examples
    --------
    >>> doc = {"nodes": [
    ...     {"id": "free|m", "kind": "free", "manifold": "free", "contacts": [],
    ...      "velocity": "moving", "models": {"constraint": "C0", "velocity": "V1", "hf": "H1"}},
    ...     {"id": "E1|m", "kind": "contact", "manifold": "E1", "contacts": [{"key": "E1"}],
    ...      "velocity": "moving", "models": {"constraint": "C1", "velocity": "V1", "hf": "H2"}},
    ...     {"id": "E1|f", "kind": "contact", "manifold": "E1", "contacts": [{"key": "E1"}],
    ...      "velocity": "fixed", "models": {"constraint": "C1", "velocity": "V0", "hf": "H0"}}]}
    >>> miss_causes(doc, ["free|m", "free|m", "E1|m", "E1|m"],
    ...             ["free|m", "E1|m", "E1|m", "E1|f"], [0.0, 0.01, 0.5, 1.0])
    {'timing': 1, 'motion': 1}
    """
    nodes = {n["id"]: n for n in graph_doc["nodes"]}
    kinds, sig, _ = _node_tables(graph_doc)
    times = np.asarray(times, float)
    out = {}
    for i, (m, t) in enumerate(zip(maps, truth)):
        if m == t:
            continue
        near = np.flatnonzero(np.abs(times - times[i]) <= TIMING_WINDOW_S)
        cause = _cause(nodes.get(m), nodes.get(t), kinds, sig,
                       any(truth[j] == m for j in near))
        out[cause] = out.get(cause, 0) + 1
    return out


def _cause(mn, tn, kinds, sig, timing):
    """One miss's cause (see :func:`miss_causes`)."""
    if mn is None or tn is None or "impact" in (mn["kind"], tn["kind"]):
        return "impact"
    if timing:
        return "timing"
    if sig[mn["id"]] == sig[tn["id"]]:
        return "equal_models"
    if mn["manifold"] == tn["manifold"]:
        return "motion" if mn["velocity"] != tn["velocity"] else "partition"
    keys = [sorted(c.get("key", "") for c in n["contacts"]) for n in (mn, tn)]
    if keys[0] == keys[1]:
        return "component"
    return "contact_set_moving" if tn["velocity"] == "moving" else "contact_set_fixed"


_TABLES = [None, None, None]    # the last graph document scored, and its tables


def _node_tables(graph_doc):
    """Per node id: its kind, its model signature, its models - made once per graph
    document (the trials of one evaluation share it; the cache holds the document,
    so its identity cannot be reused by another)."""
    if _TABLES[0] is not graph_doc:
        nodes = graph_doc["nodes"]
        _TABLES[0] = graph_doc
        # the high-frequency models compare by class (stationary, moving-free,
        # moving-contact, impact: §7.3's four), the others by model
        hf_type = {m["id"]: m.get("type") for m in graph_doc.get("models", [])
                   if m.get("kind") == "hf"}
        _TABLES[1] = ({n["id"]: n["kind"] for n in nodes},
                      {n["id"]: tuple(sorted(n["models"].items())) for n in nodes},
                      {n["id"]: dict(n["models"], hf=hf_type.get(n["models"]["hf"],
                                                                 n["models"]["hf"]))
                       for n in nodes})
        _TABLES[2] = {n["id"]: contact_state(n) for n in nodes}
    return _TABLES[1]


def contact_state(node) -> tuple:
    """What a person means by where the body is: which contacts hold (their
    keys) and whether it is fixed, moving or in an impact - the same for the
    back-projection partitions of one free space and the theta-pieces of one
    contact set.

    Examples
    --------
    >>> contact_state({"kind": "free", "contacts": [], "velocity": "moving"})
    ('moving', ())
    >>> contact_state({"kind": "impact", "contacts": [{"key": "E0.0.2"}], "velocity": "moving"})
    ('impact', ('E0.0.2',))
    """
    motion = "impact" if node["kind"] == "impact" else node["velocity"]
    return motion, tuple(sorted(c.get("key", "") for c in node["contacts"]))


def _states(graph_doc):
    """Node id -> :func:`contact_state` (made with the other tables)."""
    _node_tables(graph_doc)
    return _TABLES[2]


def score_trial(graph_doc, tr, res, decoded=None):
    """Compare an observer run (``res``: its :class:`~featuregraph.runtime.
    observer.ObservedRow` per sample, or ``(t, probabilities)`` pairs) with a
    simulated trace's labels.

    Returns the samples, the correct ones (exact node, and up to nodes whose
    three models are the same - indistinguishable by the sensors), a confusion
    by node kind, the detection delay of each true change, whether the final
    node is right, and the true and observed feature sequences
    (:func:`segments`) with whether they agree; with ``decoded`` (the
    observer's :meth:`~featuregraph.runtime.observer.Observer.decoded_nodes`,
    one node per sample of ``res``), also the samples the whole decoded best
    path labels right.

    Examples
    --------
    >>> import featuregraph as fg
    >>> world = fg.load_world("point-hole")
    >>> cs = fg.compute_cspace(world)
    >>> from featuregraph.projection.sensing import simulate_trace
    >>> graph = fg.compile_graph(world, rollouts=0, seed=1)
    >>> tr = simulate_trace(world, cs, [("down", 0.0)], seed=3, duration=0.5,
    ...                     graph_doc=graph.document)
    >>> res = fg.Observer(graph, action="down").observe(tr["t"], tr["position"], tr["force"])
    >>> score = score_trial(graph.document, tr, res)
    >>> score["samples"], score["correct"], score["correct_models"]
    (125, 42, 109)
    >>> score["true_sequence"], score["observed_sequence"]   # two halves of one line
    (['free#0|m', 'E0.0.6|f'], ['free#0|m', 'E0.0.2|f'])
    """
    kinds, sig, mod = _node_tables(graph_doc)
    times = np.array([r[0] for r in res])
    idx = np.round(times / (tr["t"][1] - tr["t"][0])).astype(int)
    idx = np.clip(idx, 0, len(tr["label"]) - 1)
    truth = [tr["label"][i] for i in idx]
    maps = [next(iter(r[1]), "") for r in res]
    flagged = [len(r) > 3 and bool(r[3]) for r in res]
    correct = [m == t for m, t in zip(maps, truth)]
    states = _states(graph_doc)
    same_state = [m == t or (m in states and states.get(m) == states.get(t))
                  for m, t in zip(maps, truth)]
    same_models = [m == t or (m in sig and sig.get(m) == sig.get(t)) for m, t in zip(maps, truth)]
    by_kind = {k: int(sum(m in mod and t in mod and mod[m][k] == mod[t][k]
                          for m, t in zip(maps, truth))) for k in MODEL_KINDS}
    conf = {a: {b: 0 for b in KINDS} for a in KINDS}
    hf_conf = {}
    for m, t in zip(maps, truth):
        if t in kinds and m in kinds:
            conf[kinds[t]][kinds[m]] += 1
        if t in mod and m in mod:
            row = hf_conf.setdefault(mod[t]["hf"], {})
            row[mod[m]["hf"]] = row.get(mod[m]["hf"], 0) + 1
    # detection delays of the true changes (at the conditioned rate)
    delays, missed = [], 0
    changes = [i for i in range(1, len(truth)) if truth[i] != truth[i - 1]]
    for j, c in enumerate(changes):
        end = changes[j + 1] if j + 1 < len(changes) else len(truth)
        hit = next((i for i in range(c, end) if maps[i] == truth[c]), None)
        if hit is None:
            missed += 1
        else:
            delays.append(float(times[hit] - times[c]))
    seq_true = segments(truth, times, kinds)
    seq_map = segments(maps, times, kinds)
    dec_ok = None if decoded is None else \
        int(sum(d == t for d, t in zip(decoded, truth)))
    p_map = np.array([r[1].get(m, 0.0) if m else 0.0 for r, m in zip(res, maps)])
    change_t = times[[i for i in range(1, len(truth)) if truth[i] != truth[i - 1]]]
    away = np.ones(len(times), bool) if len(change_t) == 0 else \
        np.min(np.abs(times[:, None] - change_t[None, :]), axis=1) > TIMING_WINDOW_S
    return {"samples": len(maps), "correct": int(sum(correct)), "correct_decoded": dec_ok,
            "correct_state": int(sum(same_state)),
            "calibration": _calibration_counts(p_map, np.array(correct, bool), away),
            "unexplained": int(sum(flagged)),
            "wrong_unexplained": int(sum(f and not c for f, c in zip(flagged, correct))),
            "correct_models": int(sum(same_models)), "correct_by_model": by_kind,
            "confusion": conf, "hf_confusion": hf_conf,
            "misses": miss_causes(graph_doc, maps, truth, times),
            "delays": delays, "missed": missed, "final": bool(maps and maps[-1] == truth[-1]),
            "true_sequence": seq_true, "observed_sequence": seq_map,
            "sequence_correct": seq_true == seq_map}


def _calibration_counts(p, right, away) -> dict:
    """Per reliability bin (:data:`CALIBRATION_BINS`): samples, their summed
    probability and how many are right; and, away from true changes, the
    samples and those wrong at :data:`CONFIDENT_P` or above."""
    k = np.clip(np.searchsorted(CALIBRATION_BINS, p, side="right") - 1, 0,
                len(CALIBRATION_BINS) - 2)
    bins = [[int(np.sum(k == b)), float(np.sum(p[k == b])), int(np.sum(right[k == b]))]
            for b in range(len(CALIBRATION_BINS) - 1)]
    return {"bins": bins, "away": int(away.sum()),
            "wrong_confident_away": int(np.sum(away & ~right & (p >= CONFIDENT_P)))}


def _calibration(parts) -> dict:
    """The reliability table, the expected calibration error (the samples'
    weighted gap between each bin's mean probability and its fraction right)
    and the fraction of samples away from true changes that are wrong at
    :data:`CONFIDENT_P` or above."""
    cal = [p["calibration"] for p in parts]
    n_bins = len(CALIBRATION_BINS) - 1
    rows, ece, total = [], 0.0, sum(c["bins"][b][0] for c in cal for b in range(n_bins))
    for b in range(n_bins):
        n = sum(c["bins"][b][0] for c in cal)
        if n == 0:
            continue
        mean_p = sum(c["bins"][b][1] for c in cal) / n
        right = sum(c["bins"][b][2] for c in cal) / n
        ece += n / total * abs(mean_p - right)
        rows.append({"p_from": CALIBRATION_BINS[b], "p_to": CALIBRATION_BINS[b + 1],
                     "samples": n, "mean_p": mean_p, "fraction_right": right})
    away = sum(c["away"] for c in cal)
    return {"reliability": rows, "expected_calibration_error": ece,
            "wrong_confident_away": sum(c["wrong_confident_away"] for c in cal) / away
            if away else 0.0, "confident_p": CONFIDENT_P}


def _add_counts(tables):
    """The sum of ``{true: {chosen: count}}`` tables, sorted by key."""
    out = {}
    for tab in tables:
        for a, row in tab.items():
            for b, k in row.items():
                out.setdefault(a, {})[b] = out.get(a, {}).get(b, 0) + k
    return {a: dict(sorted(row.items())) for a, row in sorted(out.items())}


def _summarise(parts):
    n = sum(p["samples"] for p in parts)
    ok = sum(p["correct"] for p in parts)
    conf = {a: {b: sum(p["confusion"][a][b] for p in parts) for b in KINDS} for a in KINDS}
    frac = {a: {b: (conf[a][b] / max(1, sum(conf[a].values()))) for b in KINDS}
            for a in KINDS}
    delays = [d for p in parts for d in p["delays"]]
    okm = sum(p["correct_models"] for p in parts)
    dec = [p.get("correct_decoded") for p in parts]
    extra = {} if any(d is None for d in dec) or not parts else \
        {"decoded_accuracy": sum(dec) / n if n else 0.0}
    flagged = sum(p["unexplained"] for p in parts)
    wrong_flagged = sum(p["wrong_unexplained"] for p in parts)
    fit = {"unexplained": flagged / n if n else 0.0,
           "accuracy_explained": (ok - (flagged - wrong_flagged)) / (n - flagged)
           if n > flagged else 0.0,
           "misses_unexplained": wrong_flagged / (n - ok) if n > ok else 0.0}
    state_ok = sum(p["correct_state"] for p in parts)
    return {**extra, **fit, "calibration": _calibration(parts), "trials": len(parts),
            "samples": n,
            "contact_state_accuracy": state_ok / n if n else 0.0,
            "accuracy": ok / n if n else 0.0,
            "accuracy_up_to_equal_models": okm / n if n else 0.0,
            "accuracy_by_model": {k: (sum(p["correct_by_model"][k] for p in parts) / n
                                      if n else 0.0) for k in MODEL_KINDS},
            "sequences_correct": sum(p["sequence_correct"] for p in parts),
            "confusion_by_kind": frac, "confusion_counts": conf,
            "misses": {c: sum(p["misses"].get(c, 0) for p in parts) / n if n else 0.0
                       for c in MISS_CAUSES},
            "confusion_by_hf_class": _add_counts(p["hf_confusion"] for p in parts),
            "detection_delay_s": {"mean": float(np.mean(delays)) if delays else None,
                                  "median": float(np.median(delays)) if delays else None,
                                  "detected": len(delays),
                                  "missed": sum(p["missed"] for p in parts)},
            "final_node_correct": sum(p["final"] for p in parts) / max(1, len(parts))}


def evaluate_graph(graph, world, cs, trials, seed=0, actions=None, context_free=False,
                   duration=None, progress=None, observer_options=None, engine=None):
    """Run the trials; returns (report dict, the first trial's data for a picture).

    Examples
    --------
    >>> import featuregraph as fg
    >>> world = fg.load_world("point-hole")
    >>> cs = fg.compute_cspace(world)
    >>> graph = fg.compile_graph(world, rollouts=0, seed=1)
    >>> report, typical = evaluate_graph(graph, world, cs, 1, actions=["down"], duration=0.5)
    >>> report["trials"], 0.0 <= report["accuracy"] <= 1.0
    (1, True)
    """
    doc = graph.document
    names = list(actions) if actions else list(graph.actions)
    opts = dict(observer_options or {})
    parts, parts_cf, per_action = [], [], {}
    typical = None
    total = len(names) * trials
    done = 0
    for ai, a in enumerate(names):
        kids = np.random.SeedSequence([int(seed), sorted(world.actions).index(a)]).spawn(trials)
        mine, mine_cf = [], []
        for kid in kids:
            tr = simulate_trace(world, cs, [(a, 0.0)], seed=int(kid.generate_state(1)[0]),
                                duration=duration, graph_doc=doc, rest_time=0.5,
                                engine=engine)
            obs = Observer(graph, action=a, **opts)
            res = obs.observe(tr["t"], tr["position"], tr["force"], actions=tr["action"])
            sc = score_trial(doc, tr, res, decoded=obs.decoded_nodes())
            mine.append(sc)
            if typical is None:
                typical = (a, tr, res)
            if context_free:
                res_cf = Observer(graph, action=a, context_free=True, **opts).run(
                    tr["t"], tr["position"], tr["force"], actions=tr["action"])
                mine_cf.append(score_trial(doc, tr, res_cf))
            done += 1
            if progress is not None:
                progress(done, total)
        per_action[a] = _summarise(mine)
        if context_free:
            cf = _summarise(mine_cf)
            per_action[a]["context_free_accuracy"] = cf["accuracy"]
            per_action[a]["context_free_accuracy_up_to_equal_models"] = \
                cf["accuracy_up_to_equal_models"]
        parts += mine
        parts_cf += mine_cf
    report = _summarise(parts)
    report["per_action"] = per_action
    report["seed"] = int(seed)
    if context_free:
        report["context_free"] = _summarise(parts_cf)
    return report, typical


def plot_trial(typical, path, labels=None, columns=None):
    """A trial in the layout of thesis Fig 9.1: position, force, log-energy and node
    probabilities against time, the true node's changes marked.

    Examples
    --------
    >>> import featuregraph as fg
    >>> world = fg.load_world("point-hole")
    >>> cs = fg.compute_cspace(world)
    >>> import os, tempfile
    >>> graph = fg.compile_graph(world, rollouts=0, seed=1)
    >>> _, typical = evaluate_graph(graph, world, cs, 1, actions=["down"], duration=0.5)
    >>> path = os.path.join(tempfile.mkdtemp(), "trial.png")
    >>> plot_trial(typical, path)
    >>> os.path.getsize(path) > 10000
    True
    """
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    action, tr, res = typical
    t = tr["t"]
    fig, axes = plt.subplots(4, 1, figsize=(9, 9), dpi=110, sharex=True)
    pos_names, force_names = columns or ([f"q{j}" for j in range(tr["position"].shape[1])],
                                         [f"f{j}" for j in range(tr["force"].shape[1])])
    for j in range(tr["position"].shape[1]):
        axes[0].plot(t, tr["position"][:, j] - tr["position"][0, j], lw=0.8,
                     label=pos_names[j])
    axes[0].set_ylabel("position - start")
    axes[0].legend(fontsize=7, loc="upper right")
    for j in range(tr["force"].shape[1]):
        axes[1].plot(t, tr["force"][:, j], lw=0.5, label=force_names[j])
    axes[1].set_ylabel("force")
    axes[1].legend(fontsize=7, loc="upper right")
    dt = t[1] - t[0]
    cond = Conditioner(1.0 / dt, tr["force"].shape[1], 1e-3)
    cs = cond.process(t, tr["position"], tr["force"])
    axes[2].plot(cs.t, np.nanmean(cs.hf, axis=1), lw=0.7, color="k")
    axes[2].set_ylabel("log-energy")
    times = np.array([r[0] for r in res])
    top = {}
    for r in res:
        for nid, v in r[1].items():
            top[nid] = max(top.get(nid, 0.0), v)
    shown = [n for n, v in sorted(top.items(), key=lambda kv: -kv[1]) if v > 0.2][:10]
    names = labels or {}
    for nid in shown:
        axes[3].plot(times, [r[1].get(nid, 0.0) for r in res], lw=1.0,
                     label=names.get(nid, nid))
    flagged = np.array([len(r) > 3 and bool(r[3]) for r in res])
    if flagged.any():                           # where no node's models fit
        axes[3].fill_between(times, 0, 1, where=flagged, color="#d62728", alpha=0.15,
                             lw=0, label="unexplained")
    axes[3].set_ylabel("P(node)")
    axes[3].set_xlabel("t (s)")
    axes[3].legend(fontsize=6, loc="center right")
    prev = None
    for k, lab in enumerate(tr["label"]):
        if lab != prev:
            for ax in axes:
                ax.axvline(t[k], color="#bbbbbb", lw=0.5, zorder=0)
            prev = lab
    fig.suptitle(f"one trial of action {action}: signals and node probabilities "
                 "(grey: true changes)", fontsize=9)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
