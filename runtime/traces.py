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
from dataclasses import dataclass, field

import numpy as np

from featuregraph.geometry.errors import FormatError, Problem
from featuregraph.geometry.formats import read_text_file
from featuregraph.geometry.tolerances import MAX_MAGNITUDE

from featuregraph.geometry.world import trace_columns

from .observer import Observer
from .signals import DECIMATION

__all__ = ["Trace", "read_trace", "observe_trace", "format_output"]


@dataclass
class Trace:
    """A parsed trace: arrays and the optional text columns."""

    t: np.ndarray
    position: np.ndarray
    force: np.ndarray
    action: list | None
    label: list | None
    notes: list = field(default_factory=list)
    """Warnings about the trace (rate off the graph's, gaps), one line each."""


def read_trace(path, world_doc, actions, display_name=None) -> Trace:
    """Read and check a trace CSV for a graph's world.

    Raises
    ------
    FormatError
        Missing columns, non-numeric or non-finite cells, non-increasing ``t``,
        unknown action names - every problem, with line and column.
    """
    file = display_name or str(path)
    text = read_text_file(path, file, FormatError)
    if "\x00" in text:
        raise FormatError([Problem(file, "(file)", "contains NUL bytes: not a CSV text file")])
    reader = csv.reader(io.StringIO(text))
    rows = []
    try:
        for row in reader:
            if row and any(c.strip() for c in row):
                rows.append((reader.line_num, row))   # blank lines carry no sample
    except csv.Error as exc:
        raise FormatError([Problem(file, f"line {reader.line_num}", f"not readable as CSV: "
                                   f"{exc}")]) from None
    if not rows:
        raise FormatError([Problem(file, "line 1", "empty file: a header row is needed")])
    line_of = [ln for ln, _ in rows]
    rows = [r for _, r in rows]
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
    for i, row in enumerate(rows[1:], start=2):
        r = line_of[i - 1]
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
            if abs(v) > MAX_MAGNITUDE:
                problems.append(Problem(file, f"line {r}, column {name}",
                                        f"{v:.6g} is beyond +-{MAX_MAGNITUDE:.6g}, the "
                                        "largest magnitude featuregraph computes with"))
                continue
            data[i - 2, j] = v
        tv = data[i - 2, 0]
        if math.isfinite(tv) and tv <= last_t:
            problems.append(Problem(file, f"line {r}, column t", f"t = {float(tv)!r} does not "
                                    f"increase (the previous row has {float(last_t)!r})"))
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
    elif n < DECIMATION and not problems:
        problems.append(Problem(file, "(file)", f"{n} sample{'s' if n > 1 else ''}: the "
                                f"observer needs at least {DECIMATION} (one conditioned "
                                "sample)"))
    if problems:
        raise FormatError(problems)
    d = len(pos)
    notes = _timing_notes(file, data[:, 0], float(world_doc["sensor"]["rate_hz"]))
    return Trace(data[:, 0], data[:, 1:1 + d], data[:, 1 + d:1 + 2 * d], acts, labels, notes)


#: A trace whose median rate is below the graph's by more than this factor is refused.
MAX_RATE_SHORTFALL = 2.0
#: A median rate off the graph's by more than this fraction gets a warning.
RATE_WARNING_FRACTION = 0.1
#: A time step longer than this many median steps is reported as a gap.
GAP_STEPS = 10


def _timing_notes(file, t, rate_hz):
    """Check the trace's timing against the graph's sensor rate.

    Raises :class:`FormatError` when the median rate is more than
    :data:`MAX_RATE_SHORTFALL` times below the graph's (the conditioner's
    filters and velocity spans are set for that rate); returns warnings for a
    rate off by more than 10 % and for gaps."""
    notes = []
    if len(t) < 2:
        return notes
    dt = np.diff(t)
    med = float(np.median(dt))
    got = 1.0 / med
    if got * MAX_RATE_SHORTFALL < rate_hz:
        raise FormatError([Problem(file, "column t", f"samples come at {got:.4g} Hz (median "
                                   f"step); the graph's sensor runs at {rate_hz:.4g} Hz. "
                                   "Resample the trace to that rate, or compile the world "
                                   "with its sensor.rate_hz")])
    if abs(got - rate_hz) > RATE_WARNING_FRACTION * rate_hz:
        notes.append(f"samples come at {got:.4g} Hz, the graph's sensor at {rate_hz:.4g} Hz: "
                     "the observer assumes the graph's rate")
    gaps = np.nonzero(dt > GAP_STEPS * med)[0]
    if len(gaps):
        k = int(gaps[np.argmax(dt[gaps])])
        notes.append(f"{len(gaps)} gap{'s' if len(gaps) > 1 else ''} in t, the longest "
                     f"{dt[k]:.4g} s after t = {t[k]:.6g}; the observer runs across "
                     "them (the velocity over a gap spans it)")
    return notes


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
