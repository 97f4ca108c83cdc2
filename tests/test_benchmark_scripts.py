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
