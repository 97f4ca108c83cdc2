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

from featuregraph.geometry.errors import FormatError, ParameterTypeError, Problem
from featuregraph.geometry.formats import read_text_file, save_text
from featuregraph.geometry.tolerances import MAX_MAGNITUDE

from featuregraph.geometry.world import trace_columns

from .observer import Observer
from .signals import DECIMATION

__all__ = ["Trace", "read_trace", "observe_trace", "format_output"]


#: The column sets a trace may have (contract): position and force names.
COLUMN_SETS = (
    (("x", "y", "theta"), ("fx", "fy", "tau")),
    (("x", "y", "z"), ("fx", "fy", "fz")),
    (("x", "y"), ("fx", "fy")),
)


def _default_columns(d):
    for pos, frc in COLUMN_SETS[1:]:
        if len(pos) == d:
            return pos, frc
    raise ParameterTypeError(f"Trace: positions need 2 or 3 columns, got {d}")


@dataclass
class Trace:
    """A sensor trace: times, positions, forces and the optional text columns.

    ``trace["fx"]`` is a column as a numpy array (any name of the trace file's
    header: ``t``, the position and force columns, ``action``, ``label``).

    Attributes
    ----------
    t : numpy.ndarray
        Seconds, increasing, shape (n,).
    position, force : numpy.ndarray
        Shape (n, d): ``x,y`` / ``fx,fy``, ``x,y,theta`` / ``fx,fy,tau`` or
        ``x,y,z`` / ``fx,fy,fz``.
    action, label : list of str or None
        The action in force and the true node (or contact set) per sample.
    notes : list of str
        Warnings about the trace (rate off the graph's, gaps), one line each.
    position_columns, force_columns : tuple of str
        The column names (default: ``x,y(,z)`` and ``fx,fy(,fz)`` by the width).

    Examples
    --------
    >>> import numpy as np
    >>> tr = Trace(np.arange(3) / 1000.0, np.zeros((3, 2)), np.ones((3, 2)), None, None)
    >>> tr.columns
    ('t', 'x', 'y', 'fx', 'fy')
    >>> tr["fx"]
    array([1., 1., 1.])
    >>> print(tr.to_csv().splitlines()[1])
    0.0,0.0,0.0,1.0,1.0
    """

    t: np.ndarray
    position: np.ndarray
    force: np.ndarray
    action: list | None
    label: list | None
    notes: list = field(default_factory=list)
    position_columns: tuple | None = None
    force_columns: tuple | None = None

    def __post_init__(self):
        self.t = np.asarray(self.t, float)
        self.position = np.atleast_2d(np.asarray(self.position, float))
        self.force = np.atleast_2d(np.asarray(self.force, float))
        if self.position_columns is None or self.force_columns is None:
            pos, frc = _default_columns(self.position.shape[1])
            self.position_columns = self.position_columns or pos
            self.force_columns = self.force_columns or frc
        self.position_columns = tuple(self.position_columns)
        self.force_columns = tuple(self.force_columns)

    def __len__(self) -> int:
        return len(self.t)

    @property
    def columns(self) -> tuple:
        """The trace file's header, in order."""
        extra = tuple(c for c, v in (("action", self.action), ("label", self.label))
                      if v is not None)
        return ("t", *self.position_columns, *self.force_columns, *extra)

    def __getitem__(self, name: str) -> np.ndarray:
        if name == "t":
            return self.t
        if name in self.position_columns:
            return self.position[:, self.position_columns.index(name)]
        if name in self.force_columns:
            return self.force[:, self.force_columns.index(name)]
        if name in ("action", "label") and getattr(self, name) is not None:
            return np.asarray(getattr(self, name), dtype=str)
        raise KeyError(f"the trace has no column {name!r} (it has "
                       f"{', '.join(self.columns)})")

    def to_csv(self) -> str:
        """The trace file's text (``repr`` floats: a byte-identical round trip)."""
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(self.columns)
        texts = [v for v in (self.action, self.label) if v is not None]
        for i in range(len(self.t)):
            w.writerow([repr(float(self.t[i])), *(repr(float(v)) for v in self.position[i]),
                        *(repr(float(v)) for v in self.force[i]), *(c[i] for c in texts)])
        return buf.getvalue()

    def save(self, path) -> None:
        """Write the trace CSV atomically (``"-"``: standard output)."""
        save_text(path, self.to_csv())


def _expected(like):
    """(position columns, force columns, action names, sensor rate) from a graph,
    a world or a world document; ``None`` entries where ``like`` is None."""
    if like is None:
        return None, None, None, None
    doc = getattr(like, "document", like)
    if isinstance(doc, dict) and doc.get("format") == "featuregraph.graph":
        doc = doc["world"]
    if not isinstance(doc, dict) or "dimension" not in doc:
        raise ParameterTypeError("read_trace: like must be a FeatureGraph, a World or a "
                                 f"world document, got {type(like).__name__}")
    pos, frc = trace_columns(doc)
    return pos, frc, [a["name"] for a in doc["actions"]], float(doc["sensor"]["rate_hz"])


def _header_columns(header):
    """The first column set of :data:`COLUMN_SETS` the header has in full."""
    for pos, frc in COLUMN_SETS:
        if all(c in header for c in (*pos, *frc)):
            return list(pos), list(frc)
    return ["x", "y"], ["fx", "fy"]


def read_trace(path, like=None, *, display_name=None) -> Trace:
    """Read and check a trace CSV.

    Parameters
    ----------
    path : str or os.PathLike
        The trace file (contract: ``t``, position and force columns, optional
        ``action`` and ``label``).
    like : FeatureGraph or World or dict, optional
        The graph (or world) the trace is for: fixes the columns needed, the
        action names allowed and the sensor rate checked.  Without it the
        columns are taken from the header (``x,y,theta`` / ``x,y,z`` / ``x,y``).
    display_name : str, optional
        How to name the file in error messages.

    Returns
    -------
    Trace

    Raises
    ------
    FormatError
        Missing columns, non-numeric or non-finite cells, non-increasing ``t``,
        unknown action names, a rate below half the graph's - every problem,
        with line and column.

    Examples
    --------
    >>> import os, tempfile
    >>> import numpy as np
    >>> path = os.path.join(tempfile.mkdtemp(), "t.csv")
    >>> t = np.arange(8) / 1000.0
    >>> Trace(t, np.zeros((8, 3)), np.zeros((8, 3)), None, None).save(path)
    >>> read_trace(path).columns
    ('t', 'x', 'y', 'z', 'fx', 'fy', 'fz')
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
    pos, frc, actions, rate_hz = _expected(like)
    if pos is None:
        pos, frc = _header_columns(header)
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
            if actions is not None and a not in actions:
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
    notes = [] if rate_hz is None else _timing_notes(file, data[:, 0], rate_hz)
    return Trace(data[:, 0], data[:, 1:1 + d], data[:, 1 + d:1 + 2 * d], acts, labels, notes,
                 tuple(pos), tuple(frc))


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

    Examples
    --------
    >>> import featuregraph as fg
    >>> graph = fg.compile_graph("point-hole", rollouts=0, seed=1)
    >>> trace = fg.simulate(fg.load_world("point-hole"), ["down"], seed=3)
    >>> rows = observe_trace(graph, trace)
    >>> len(rows), len(trace.t) // 4                      # one row per conditioned sample
    (125, 125)
    """
    first = trace.action[0] if trace.action else action
    obs = Observer(graph, action=first, **options)
    return obs.run(trace.t, trace.position, trace.force, actions=trace.action,
                   progress=progress)


def format_output(results) -> str:
    """The observer's CSV: ``t``, ``map`` and a probability column per node that
    ever had probability (in order of first appearance).

    Examples
    --------
    >>> import featuregraph as fg
    >>> graph = fg.compile_graph("point-hole", rollouts=0, seed=1)
    >>> trace = fg.simulate(fg.load_world("point-hole"), ["down"], seed=3)
    >>> format_output(observe_trace(graph, trace)).splitlines()[0]
    't,map,free#0|f,free#0|m,E0.0.2|m,E0.0.6|m,E0.0.2|f,E0.0.6|f'
    """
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
