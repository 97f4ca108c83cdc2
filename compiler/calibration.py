"""How far the observer's answers can be trusted, measured at compile time.

The observer's path probabilities are a beam's: the alternatives it pruned
have probability 0, and its likelihoods treat correlated samples and
approximate models as exact, so it says p = 1.000 also where it is wrong - a
wall touched without push read as free space, a body creeping read as at
rest.  The compiler therefore runs ``trials`` simulated trials of every action
(the graph's own world, seeds of their own) through the raw observer and
counts, for each node the observer names, which node was true: the
confusion ``P(true node | named node)``, separately for the first
:data:`FRESH_SAMPLES` samples after the observer changed its answer (where
its answer is often late) and afterwards.  The graph keeps the counts
(``calibration`` block); the runtime observer reports, for the raw
probabilities ``p``, ``q(n) = sum_m p(m) P(n | m)`` with the counts shrunk
towards "the named node is right" by :data:`PRIOR_SAMPLES` samples
(:class:`~featuregraph.runtime.calibrated.Calibration`).  Nodes the trials
confused share the probability in the proportion the trials confused them.
"""

from __future__ import annotations

import numpy as np

from featuregraph.projection.sensing import simulate_trace
from featuregraph.runtime.calibrated import FRESH_SAMPLES, PRIOR_SAMPLES
from featuregraph.runtime.observer import Observer

__all__ = ["calibration_block"]


def _trial_counts(job):
    """One calibration trial: ``(confusion counts, samples)`` of the raw
    observer on a native trace of ``action`` (a job of its own, so that the
    trials can run on worker processes)."""
    graph, world, cs, action, trial_seed = job
    tr = simulate_trace(world, cs, [(action, 0.0)], seed=trial_seed,
                        graph_doc=graph.document, rest_time=0.5)
    obs = Observer(graph, action=action, calibrated=False)
    step = tr["t"][1] - tr["t"][0]
    confusion = {"fresh": {}, "settled": {}}
    last, since, samples = None, 0, 0
    for t, probs in obs.feed(tr["t"], tr["position"], tr["force"], tr["action"]):
        named = next(iter(probs), None)
        since = since + 1 if named == last else 0
        last = named
        truth = tr["label"][min(int(round(t / step)), len(tr["label"]) - 1)]
        if named is not None:
            row = confusion["fresh" if since < FRESH_SAMPLES else "settled"] \
                .setdefault(named, {})
            row[truth] = row.get(truth, 0) + 1
            samples += 1
    return confusion, samples


def calibration_block(graph, world, cs, trials, seed=0, progress=None,
                      executor=None) -> dict:
    """The graph's ``calibration`` block: the confusion counts of ``trials``
    native trials per action (seeds from ``seed``, a spawn key of their own),
    on ``executor``'s workers where one is given (the same counts).

    Examples
    --------
    >>> import featuregraph as fg
    >>> world = fg.load_world("point-hole")
    >>> graph = fg.compile_graph(world, rollouts=10, seed=1, calibration_trials=0)
    >>> block = calibration_block(graph, world, fg.compute_cspace(world), 1, seed=1)
    >>> block["trials_per_action"], block["samples"] > 0, sorted(block["confusion"])
    (1, True, ['fresh', 'settled'])
    """
    jobs = []
    for a in graph.actions:
        kids = np.random.SeedSequence([int(seed), 7, sorted(world.actions).index(a)]) \
            .spawn(int(trials))
        jobs += [(graph, world, cs, a, int(kid.generate_state(1)[0])) for kid in kids]
    results = map(_trial_counts, jobs) if executor is None else executor.map(_trial_counts, jobs)
    confusion = {"fresh": {}, "settled": {}}
    samples = 0
    for done, (counts, n) in enumerate(results, 1):
        for part, rows in counts.items():
            for named, row in rows.items():
                into = confusion[part].setdefault(named, {})
                for truth, k in row.items():
                    into[truth] = into.get(truth, 0) + k
        samples += n
        if progress is not None:
            progress(done, len(jobs))
    confusion = {part: {named: dict(sorted(row.items())) for named, row in sorted(rows.items())}
                 for part, rows in confusion.items()}
    return {"trials_per_action": int(trials), "seed": int(seed), "samples": samples,
            "fresh_samples": FRESH_SAMPLES, "prior_samples": PRIOR_SAMPLES,
            "confusion": confusion}
