"""The path search made exhaustive (a branch at every sample, no pruning) equals the
exact Viterbi maximum over the lattice of feature instances (§6.1, Fig 6.2),
computed here by brute force over every segmentation of short sequences; and the
change-detected search finds the same best path on a clear change."""

from __future__ import annotations

import copy
import itertools
import math

import numpy as np
import pytest

from featuregraph.runtime.estimators import NodeEstimator
from featuregraph.runtime.graphio import graph_from_document
from featuregraph.runtime.observer import Observer

KEEP = ["free#0|f", "free#0|m", "F0.10|f", "F0.10|m"]


@pytest.fixture(scope="module")
def small(corner_graph):
    """Four nodes of the guarded-corner graph and the action edges among them."""
    _, _, doc = corner_graph
    d = copy.deepcopy(doc)
    d["nodes"] = [n for n in d["nodes"] if n["id"] in KEEP]
    for n in d["nodes"]:
        n["initial_probability"] = {"free#0|f": 0.7, "free#0|m": 0.3}.get(n["id"], 0.0)
    edges = [("free#0|f", "free#0|m"), ("free#0|m", "F0.10|f"), ("free#0|m", "F0.10|m"),
             ("F0.10|m", "F0.10|f"), ("F0.10|f", "F0.10|m")]
    d["edges"] = [{"source": a, "target": b, "kind": "action", "action": "down", "count": 1,
                   "probability": 1.0} for a, b in edges]
    d["start_per_action"] = {}
    d["stuck"] = {}
    return graph_from_document(d)


def _samples(rng, n):
    """Conditioned samples: at rest in the air, then moving down, then on the table."""
    out = []
    for k in range(n):
        phase = 0 if k < n // 3 else (1 if k < 2 * n // 3 else 2)
        x = np.array([0.0, 0.0, 0.03 - 0.0004 * k if phase < 2 else 0.005])
        x = x + 1e-5 * rng.standard_normal(3)
        v = np.array([0.0, 0.0, -0.01 if phase == 1 else 0.0]) + 4e-4 * rng.standard_normal(3)
        f = np.array([0.0, 0.0, 0.2 if phase == 2 else 0.0]) + 2.5e-3 * rng.standard_normal(3)
        hf = -4.2 + 0.4 * rng.standard_normal(3)
        out.append((x, f, v, hf))
    return out


def _brute_force(graph, obs, samples):
    """max over every (node, start) sequence allowed by the edges, each segment
    scored by fresh estimators: the exact Viterbi value, and its last node."""
    pi = graph.initial_distribution()
    n = len(samples)
    best = (-math.inf, None)
    for cuts in itertools.product([0, 1], repeat=n - 1):
        starts = [0] + [k + 1 for k, c in enumerate(cuts) if c]
        ends = starts[1:] + [n]

        def rec(i, node, ll):
            nonlocal best
            est = NodeEstimator(obs.nodes[node], obs.models, obs.noise, obs.dims)
            seg = sum(est.update(*samples[k])[0] for k in range(starts[i], ends[i]))
            total = ll + seg
            if i == len(starts) - 1:
                if total > best[0]:
                    best = (total, node)
                return
            for nxt in sorted(set(obs.successors(node)) | {node}):
                rec(i + 1, nxt, total)

        for node, p in pi.items():
            rec(0, node, math.log(p))
    return best


@pytest.mark.parametrize("seed", [0] + [pytest.param(s, marks=pytest.mark.slow) for s in (1, 2)])
def test_exhaustive_search_equals_brute_force_viterbi(small, seed):
    rng = np.random.default_rng(seed)
    samples = _samples(rng, 9)
    obs = Observer(small, action="down", exhaustive=True, bias_time_s=0.0)   # no re-tare: the bare lattice
    for s in samples:
        obs.step(*s)
    top = obs.paths[0]
    value, node = _brute_force(small, obs, samples)
    assert top.ll == pytest.approx(value, rel=1e-12, abs=1e-9)
    assert top.node == node
    # every instance's best path is kept: nodes x start times at most
    assert len({(p.node, p.start) for p in obs.paths}) == len(obs.paths)


def test_change_detection_finds_the_exhaustive_best_path(small):
    """On a clear change the detector-driven search ends in the node the exact
    search prefers, with a log-likelihood close to the exact optimum."""
    rng = np.random.default_rng(5)
    samples = _samples(rng, 150)
    exact = Observer(small, action="down", exhaustive=True)
    fast = Observer(small, action="down")
    for s in samples:
        exact.step(*s)
        fast.step(*s)
    assert fast.best() == exact.paths[0].node == "F0.10|f"
    assert fast.paths[0].ll <= exact.paths[0].ll + 1e-9
    assert fast.paths[0].ll > exact.paths[0].ll - 30.0
    assert len(fast.paths) < len(exact.paths) / 20
