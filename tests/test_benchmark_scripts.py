"""The benchmark scripts stay runnable: every name they import (from the package
and from each other, including the imports inside functions that only the full,
slow run reaches) exists.  The quick benchmark skips the side-by-side parts, so
a name lost there would otherwise show only in a full run."""

from __future__ import annotations

import ast
import importlib
from pathlib import Path

import pytest

BENCH = Path(__file__).resolve().parents[1] / "benchmarks"


def _imports(path):
    """(module, name, line) of every ``from module import name`` in the file."""
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            for alias in node.names:
                yield node.module, alias.name, node.lineno


@pytest.mark.parametrize("script", sorted(p.name for p in BENCH.glob("*.py")))
def test_every_imported_name_exists(script, monkeypatch):
    monkeypatch.syspath_prepend(str(BENCH))
    missing = []
    for module, name, line in _imports(BENCH / script):
        if module == "__future__":
            continue
        try:
            mod = importlib.import_module(module)
        except ImportError:
            if module.split(".")[0] in ("river",):   # optional peers
                continue
            raise
        if not hasattr(mod, name):
            missing.append(f"{script}:{line}: {module}.{name}")
    assert not missing, missing


def test_the_acceptance_flags_an_edge_outside_the_old_interval(monkeypatch):
    """benchmarks/acceptance.py's graph check: a graph against itself passes;
    moving one edge's rollouts to another target is caught, with both counts."""
    import copy

    import featuregraph as fg
    monkeypatch.syspath_prepend(str(BENCH))
    from acceptance import compare_graphs, wilson
    lo, hi = wilson(50, 100)
    assert lo < 0.5 < hi and wilson(0, 100)[0] == 0.0 and 0.0 < wilson(0, 100)[1] < 0.07
    doc = fg.compile_graph("point-hole", rollouts=50, backprojection_cells=0).document
    same = compare_graphs(doc, doc)
    assert same["edges_tested"] > 0 and not same["outside"] and not same["nodes_only_new"]
    assert same["same_counts"] and same["two_sample_separated"] == 0
    moved = copy.deepcopy(doc)
    edges = [e for e in moved["edges"] if e["kind"] == "action"]
    pair = next((a, b) for a in edges for b in edges if a is not b and a["action"] ==
                b["action"] and a["source"] == b["source"] and a["count"] >= 20)
    pair[1]["count"] += pair[0]["count"]
    pair[0]["count"] = 0
    result = compare_graphs(doc, moved)
    out = result["outside"]
    assert {o["target"] for o in out} >= {pair[0]["target"]}
    assert all(o["old"][1] == o["new"][1] for o in out)
    assert not result["same_counts"] and result["two_sample_separated"] >= 2


def test_the_two_sample_test_holds_its_level(monkeypatch):
    """Two independent binomial samples of one proportion (seeded): the test at
    99 % separates about 1 % of them, while the old interval misses the new
    proportion far more often (the reason the acceptance reports both)."""
    import numpy as np
    monkeypatch.syspath_prepend(str(BENCH))
    from acceptance import Z99, two_sample_z, wilson
    rng = np.random.default_rng(29)
    n, p, pairs = 400, 0.3, 4000
    ka, kb = rng.binomial(n, p, pairs), rng.binomial(n, p, pairs)
    separated = np.mean([abs(two_sample_z(a, n, b, n)) > Z99 for a, b in zip(ka, kb)])
    outside = np.mean([not wilson(a, n)[0] <= b / n <= wilson(a, n)[1]
                       for a, b in zip(ka, kb)])
    assert 0.004 < separated < 0.02, separated
    assert 0.04 < outside < 0.11, outside
    assert two_sample_z(0, 50, 0, 80) == 0.0 and two_sample_z(50, 50, 80, 80) == 0.0
