"""Sensor trace files (CSV, one header row; see the contract) and the observer's output.

A trace has ``t`` (seconds, strictly increasing), the position columns of the
graph's world (``x,y``, ``x,y,theta`` or ``x,y,z``), the force columns
(``fx,fy``, ``fx,fy,tau`` or ``fx,fy,fz``) at the sensor rate, raw, and
optionally ``action`` (the action in force) and ``label`` (the true node or
contact set).  :func:`read_trace` reports every problem with its line and
column; :func:`observe_trace` runs an :class:`~featuregraph.runtime.observer.Observer`
over it and returns the rows of the output CSV (``t``, ``map`` and one
probability column per node that ever had probability).
"""

from __future__ import annotations

import csv
import io
import math
from dataclasses import dataclass

import numpy as np

from featuregraph.geometry.errors import FormatError, Problem

from featuregraph.geometry.world import trace_columns

from .observer import Observer

__all__ = ["Trace", "read_trace", "observe_trace", "format_output"]


@dataclass
class Trace:
    """A parsed trace: arrays and the optional text columns."""

    t: np.ndarray
    position: np.ndarray
    force: np.ndarray
    action: list | None
    label: list | None


def read_trace(path, world_doc, actions, display_name=None) -> Trace:
    """Read and check a trace CSV for a graph's world.

    Raises
    ------
    FormatError
        Missing columns, non-numeric or non-finite cells, non-increasing ``t``,
        unknown action names - every problem, with line and column.
    """
    file = display_name or str(path)
    try:
        with open(path, newline="", encoding="utf-8") as fh:
            text = fh.read()
    except (OSError, UnicodeDecodeError) as exc:
        raise FormatError([Problem(file, "(file)", f"cannot read: {exc}")]) from None
    rows = list(csv.reader(io.StringIO(text)))
    if not rows:
        raise FormatError([Problem(file, "line 1", "empty file: a header row is needed")])
    header = [h.strip() for h in rows[0]]
    pos, frc = trace_columns(world_doc)
    need = ["t", *pos, *frc]
    problems = [Problem(file, "line 1", f"missing column {c!r} (this graph's world needs "
                        f"{', '.join(need)})") for c in need if c not in header]
    dup = sorted({h for h in header if header.count(h) > 1})
    problems += [Problem(file, "line 1", f"duplicate column {h!r}") for h in dup]
    if problems:
        raise FormatError(problems)
    col = {h: i for i, h in enumerate(header)}
    n = len(rows) - 1
    data = np.empty((n, len(need)))
    acts = [] if "action" in col else None
    labels = [] if "label" in col else None
    last_t = -math.inf
    for r, row in enumerate(rows[1:], start=2):
        if len(row) != len(header):
            problems.append(Problem(file, f"line {r}", f"{len(row)} cells, the header has "
                                    f"{len(header)}"))
            continue
        for j, name in enumerate(need):
            cell = row[col[name]].strip()
            try:
                v = float(cell)
            except ValueError:
                problems.append(Problem(file, f"line {r}, column {name}",
                                        f"not a number: {cell!r}"))
                continue
            if not math.isfinite(v):
                problems.append(Problem(file, f"line {r}, column {name}",
                                        f"not finite: {cell!r}"))
                continue
            data[r - 2, j] = v
        tv = data[r - 2, 0]
        if math.isfinite(tv) and tv <= last_t:
            problems.append(Problem(file, f"line {r}, column t", f"t = {tv!r} does not "
                                    f"increase (the previous row has {last_t!r})"))
        last_t = tv
        if acts is not None:
            a = row[col["action"]].strip()
            if a not in actions:
                problems.append(Problem(file, f"line {r}, column action", f"unknown action "
                                        f"{a!r} (the graph has {', '.join(actions)})"))
            acts.append(a)
        if labels is not None:
            labels.append(row[col["label"]].strip())
        if len(problems) > 50:
            problems.append(Problem(file, f"line {r}", "too many problems; stopped here"))
            break
    if n == 0:
        problems.append(Problem(file, "line 2", "no samples"))
    if problems:
        raise FormatError(problems)
    d = len(pos)
    return Trace(data[:, 0], data[:, 1:1 + d], data[:, 1 + d:1 + 2 * d], acts, labels)


def observe_trace(graph, trace: Trace, action=None, progress=None, **options):
    """Run the observer over a trace.

    Parameters
    ----------
    graph : FeatureGraph
    trace : Trace
    action : str, optional
        The action in force where the trace has no ``action`` column (default:
        the graph's first action).
    progress : callable, optional
        ``progress(done, total)`` in raw samples.
    **options
        Passed to :class:`Observer`.

    Returns
    -------
    list of (float, dict)
        Per conditioned sample: its time and the node probabilities.
    """
    first = trace.action[0] if trace.action else action
    obs = Observer(graph, action=first, **options)
    return obs.run(trace.t, trace.position, trace.force, actions=trace.action,
                   progress=progress)


def format_output(results) -> str:
    """The observer's CSV: ``t``, ``map`` and a probability column per node that
    ever had probability (in order of first appearance)."""
    order = []
    seen = set()
    for _, probs in results:
        for nid in probs:
            if nid not in seen:
                seen.add(nid)
                order.append(nid)
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["t", "map", *order])
    for t, probs in results:
        best = next(iter(probs), "")
        w.writerow([repr(t), best, *(format(probs.get(nid, 0.0), ".6g") for nid in order)])
    return buf.getvalue()
