"""The observer's probabilities made honest with the graph's calibration block.

A compiled graph carries, from simulated trials, how often each node the raw
observer named was the true one and what was true when it was not
(:mod:`featuregraph.compiler.calibration`).  :class:`Calibration` turns the
raw node probabilities ``p`` into ``q(n) = sum_m p(m) P(n | m)``, with
``P(n | m)`` the counts for node ``m`` shrunk towards ``m`` itself by
:data:`PRIOR_SAMPLES` samples: a node the trials rarely named keeps its raw
probability, one they named wrongly a quarter of the time gives a quarter of
its probability to the nodes that were true instead.
"""

from __future__ import annotations

__all__ = ["Calibration", "FRESH_SAMPLES", "PRIOR_SAMPLES", "CALIBRATION_TRIALS"]

#: The conditioned samples after the observer changes its answer that are
#: counted apart (its answer is often late there): 0.1 s at 250 Hz.
FRESH_SAMPLES = 25
#: The weight, in samples, of "the named node is right" in each row.
PRIOR_SAMPLES = 20
#: Trials per action the compiler runs for the calibration by default.
CALIBRATION_TRIALS = 2


class Calibration:
    """``P(true node | named node)`` from a graph's ``calibration`` block.

    Parameters
    ----------
    block : dict
        The graph document's ``calibration`` (``confusion`` counts, fresh and
        settled).

    Examples
    --------
    >>> block = {"prior_samples": 20, "fresh_samples": 25, "confusion": {
    ...     "fresh": {}, "settled": {"a": {"a": 60, "b": 20}}}}
    >>> cal = Calibration(block)
    >>> {k: round(v, 3) for k, v in cal.apply({"a": 1.0}, fresh=False).items()}
    {'a': 0.8, 'b': 0.2}
    >>> cal.apply({"c": 1.0}, fresh=False)                  # never named: as it was
    {'c': 1.0}
    """

    def __init__(self, block):
        prior = float(block.get("prior_samples", PRIOR_SAMPLES))
        self.fresh_samples = int(block.get("fresh_samples", FRESH_SAMPLES))
        self.rows = {}
        for part, table in block["confusion"].items():
            rows = {}
            for named, counts in table.items():
                total = sum(counts.values()) + prior
                row = {t: c / total for t, c in counts.items()}
                row[named] = row.get(named, 0.0) + prior / total
                rows[named] = row
            self.rows[part] = rows

    def apply(self, probs, fresh) -> dict:
        """The calibrated probabilities, most probable first."""
        rows = self.rows["fresh" if fresh else "settled"]
        out = {}
        for named, p in probs.items():
            row = rows.get(named)
            if row is None:
                out[named] = out.get(named, 0.0) + p
                continue
            for n, share in row.items():
                out[n] = out.get(n, 0.0) + p * share
        return dict(sorted(out.items(), key=lambda kv: (-kv[1], kv[0])))
