"""Shared plumbing of the reproduction scripts in ``docs/scripts`` (not part of
the package): the command line (``--quick``, ``--out-dir``, ``--seed``), the
JSON result file and the matplotlib figure path."""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

__all__ = ["parse_args", "write_result", "world_graph", "DOCS"]

DOCS = Path(__file__).resolve().parents[1]


def parse_args(description, argv=None, graph=False, workers=False):
    """``--quick`` (a small run for the test suite), ``--out-dir`` (default
    ``docs/results``), ``--seed``; with ``graph``, ``--graph FILE`` (a compiled
    graph of the script's world to use instead of compiling one); with
    ``workers``, ``--workers N`` (trials in N processes; the same numbers)."""
    ap = argparse.ArgumentParser(description=description)
    if graph:
        ap.add_argument("--graph", default=None, help="a compiled graph of the world")
    if workers:
        ap.add_argument("--workers", type=int, default=1, help="worker processes")
    ap.add_argument("--quick", action="store_true", help="a small run (for tests)")
    ap.add_argument("--out-dir", default=str(DOCS / "results"))
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    args.out_dir = Path(args.out_dir)
    args.out_dir.mkdir(parents=True, exist_ok=True)
    return args


def write_result(args, name, result, fig=None):
    """Write ``NAME.json`` (and ``NAME.png`` from ``fig``) and print the JSON."""
    result = dict(result)
    result["quick"] = bool(args.quick)
    result["seed"] = int(args.seed)
    if fig is not None:
        png = args.out_dir / f"{name}.png"
        fig.savefig(png, dpi=110)
        result["picture"] = png.name
    text = json.dumps(result, indent=1, sort_keys=True) + "\n"
    (args.out_dir / f"{name}.json").write_text(text)
    sys.stdout.write(text)
    return result


def world_graph(args, name, compile_options=None):
    """The bundled world ``name`` and its graph: ``--graph`` if given, else compiled
    with seed 1 and ``compile_options`` (keywords of :func:`featuregraph.compile_graph`)."""
    import featuregraph as fg
    world = fg.load_world(name)
    if args.graph:
        return world, fg.load_graph(args.graph)
    return world, fg.compile_graph(world, seed=1, **dict(compile_options or {}))
