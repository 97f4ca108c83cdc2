"""Trace CSV files read in blocks of rows, so that no trace has to fit in memory.

:class:`TraceFile` checks a trace file (every problem with its line and
column, as :func:`~featuregraph.runtime.traces.read_trace` reports them) and
hands out its rows as :class:`~featuregraph.runtime.traces.Trace` blocks.
:meth:`TraceFile.scan` is the checking pass: it keeps only the times (for the
rate and gap checks), 8 bytes a row; :meth:`TraceFile.blocks` reads the
checked file again block by block.  ``read_trace`` is one pass that keeps
the blocks.
"""

from __future__ import annotations

import contextlib
import csv
import io
import math
from dataclasses import dataclass, field

import numpy as np

from featuregraph.geometry.errors import FormatError, ParameterTypeError, Problem
from featuregraph.geometry.formats import check_input_file, save_text
from featuregraph.geometry.tolerances import MAX_MAGNITUDE
from featuregraph.geometry.world import trace_columns

from .signals import DECIMATION

__all__ = ["Trace", "TraceFile", "COLUMN_SETS", "BLOCK_ROWS", "MAX_PROBLEMS", "timing_notes"]

#: The column sets a trace may have (contract): position and force names.
COLUMN_SETS = (
    (("x", "y", "theta"), ("fx", "fy", "tau")),
    (("x", "y", "z"), ("fx", "fy", "fz")),
    (("x", "y"), ("fx", "fy")),
)
#: Rows parsed at a time (the observer's own chunk, so block boundaries fall
#: where :meth:`~featuregraph.runtime.observer.Observer.run` puts its own).
BLOCK_ROWS = 1 << 14
#: Problems reported before a file's checking stops.
MAX_PROBLEMS = 50
#: A trace whose median rate is below the graph's by more than this factor is refused.
MAX_RATE_SHORTFALL = 2.0
#: A median rate off the graph's by more than this fraction gets a warning.
RATE_WARNING_FRACTION = 0.1
#: A time step longer than this many median steps is reported as a gap.
GAP_STEPS = 10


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


def _dimension_of(header):
    """What world a header's columns are of, in words."""
    if "z" in header or "fz" in header:
        return "3-D"
    return "rotating 2-D" if "theta" in header or "tau" in header else "2-D"


def _known_labels(like):
    """The ``label`` values a trace of a graph's world may carry (its nodes'
    manifolds, with and without the ``#k`` of a free partition, and ``free``);
    None unless ``like`` is a graph."""
    doc = getattr(like, "document", like)
    if not isinstance(doc, dict) or doc.get("format") != "featuregraph.graph":
        return None
    names = {n["manifold"] for n in doc["nodes"] if n.get("manifold")}
    return names | {m.split("#")[0] for m in names} | {"free"}


#: Every kind's coordinate and force column names: one that a graph's world
#: does not take, in its trace, is another world's.
ALL_COLUMNS = tuple(dict.fromkeys(c for pos, frc in COLUMN_SETS for c in (*pos, *frc)))


def _header_columns(header):
    """The first column set of :data:`COLUMN_SETS` the header has in full."""
    for pos, frc in COLUMN_SETS:
        if all(c in header for c in (*pos, *frc)):
            return list(pos), list(frc)
    return ["x", "y"], ["fx", "fy"]


def timing_notes(file, t, rate_hz):
    """Check a trace's times against the graph's sensor rate.

    Raises :class:`FormatError` when the median rate is more than
    :data:`MAX_RATE_SHORTFALL` times below the graph's (the conditioner's
    filters and velocity spans are set for that rate); returns warnings for a
    rate off by more than 10 % and for gaps.

    Examples
    --------
    >>> import numpy as np
    >>> timing_notes("t.csv", np.arange(100) / 1000.0, 1000.0)
    []
    >>> print(timing_notes("t.csv", np.arange(100) / 900.0, 1000.0)[0])
    samples come at 900 Hz, the graph's sensor at 1000 Hz: the observer assumes the graph's rate
    """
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


class _TooMany(Exception):
    """Raised inside a pass when :data:`MAX_PROBLEMS` is passed."""


class TraceFile:
    """A trace CSV, checked and read in blocks.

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
    columns : ColumnMap, optional
        The file's own column names and units for the contract's
        (:func:`~.columns.parse_columns`).
    force_bias : array_like, optional
        Subtracted from every row's forces (after the unit conversion).

    Attributes
    ----------
    rows : int or None
        Samples in the file, once a pass has read it whole.
    notes : list of str
        Timing warnings, after :meth:`scan`.

    Examples
    --------
    >>> import os, tempfile
    >>> import numpy as np
    >>> from featuregraph.runtime.traces import Trace
    >>> path = os.path.join(tempfile.mkdtemp(), "t.csv")
    >>> Trace(np.arange(40) / 1000.0, np.zeros((40, 2)), np.ones((40, 2)), None, None).save(path)
    >>> tf = TraceFile(path)
    >>> tf.scan()
    40
    >>> [len(b) for b in tf.blocks(16)]
    [16, 16, 8]
    """

    def __init__(self, path, like=None, *, display_name=None, columns=None, force_bias=None):
        self.file = display_name or str(path)
        self.columns = columns
        self.force_bias = None if force_bias is None else np.asarray(force_bias, float)
        self.path = check_input_file(path, self.file)
        self.pos, self.frc, self.actions, self.rate_hz = _expected(like)
        self.known_labels = _known_labels(like)
        self._unknown = {}
        self.rows = None
        self.notes = []
        self.chars_read = 0
        self.size = self.path.stat().st_size

    # ------------------------------------------------------------ reading
    def _lines(self, fh):
        self.chars_read = 0
        for line in fh:
            self.chars_read += len(line)
            if "\x00" in line:
                raise FormatError([Problem(self.file, "(file)", "contains NUL bytes: not a "
                                           "CSV text file")])
            yield line

    def _records(self):
        """(line number, row) of every non-blank row (blank lines carry no sample)."""
        try:
            with open(self.path, encoding="utf-8-sig", newline="") as fh:
                reader = csv.reader(self._lines(fh))
                try:
                    for row in reader:
                        if row and any(c.strip() for c in row):
                            yield reader.line_num, row
                except csv.Error as exc:
                    raise FormatError([Problem(self.file, f"line {reader.line_num}",
                                               f"not readable as CSV: {exc}")]) from None
        except UnicodeDecodeError as exc:
            raise FormatError([Problem(self.file, "(file)", f"not UTF-8 text (byte "
                                       f"0x{exc.object[exc.start]:02x} in the line after "
                                       "the last one read)")]) from None
        except OSError as exc:
            raise FormatError([Problem(self.file, "(file)",
                                       f"cannot read: {exc.strerror or exc}")]) from None

    def _header(self, row):
        header = [h.strip() for h in row]
        cm = self.columns
        if cm:       # the file's names -> the contract's; a remapped name's own column unused
            rev = {cm.column(n): n for n in cm.mapping}
            header = [rev[h] if h in rev else ("\x00" + h if h in cm.mapping else h)
                      for h in header]
        pos, frc = (self.pos, self.frc) if self.pos is not None else _header_columns(header)
        need = ["t", *pos, *frc]
        missing = [c for c in need if c not in header]
        problems = [Problem(self.file, "line 1", f"missing column {self._shown(c)} (this "
                            f"graph's world needs {', '.join(need)})") for c in missing]
        if missing and not cm:
            problems.append(Problem(self.file, "line 1", "the file's own names can be mapped "
                                    f"with --columns, e.g. --columns {missing[0]}=COLUMN"
                                    f"[UNIT] (its columns: {', '.join(header)})"))
        if self.pos is not None:
            foreign = [c for c in ALL_COLUMNS if c in header and c not in need]
            if foreign:
                names = ", ".join(self._shown(c) for c in foreign)
                problems.append(Problem(
                    self.file, "line 1", f"column{'s' if len(foreign) > 1 else ''} {names} "
                    f"{'are' if len(foreign) > 1 else 'is'} not this graph's: its world takes "
                    f"{', '.join(need)}; the trace may be of another world (a "
                    f"{_dimension_of(header)} one?), else drop or rename "
                    f"{'them' if len(foreign) > 1 else 'it'}"))
        dup = sorted({h for h in header if header.count(h) > 1})
        problems += [Problem(self.file, "line 1", f"duplicate column {self._shown(h)}")
                     for h in dup]
        if problems:
            raise FormatError(problems)
        self._width = len(header)
        self._col = {h: i for i, h in enumerate(header)}
        self._need = need
        self._d = len(pos)
        self.position_columns, self.force_columns = tuple(pos), tuple(frc)

    def _shown(self, name):
        """A contract column's name in the file, quoted (and the map that gave it)."""
        col = self.columns.column(name) if self.columns else name
        if col != name:
            return f"{col!r} (--columns {name}={col})"
        return repr(name.lstrip("\x00"))

    def _pass(self, block_rows, problems):
        """Yield ``(t, numbers, actions, labels)`` per block of rows; problems are
        appended to ``problems`` (the block's numbers are unusable then)."""
        records = self._records()
        first = next(records, None)
        if first is None:
            raise FormatError([Problem(self.file, "line 1", "empty file: a header row is "
                                       "needed")])
        self._header(first[1])
        state = {"last_t": -math.inf}
        block = []
        n = 0
        for rec in records:
            block.append(rec)
            if len(block) == block_rows:
                yield self._parse(block, state, problems)
                n += len(block)
                block = []
        if block:
            yield self._parse(block, state, problems)
            n += len(block)
        self.rows = n
        if n == 0:
            problems.append(Problem(self.file, "line 2", "no samples"))
        elif n < DECIMATION and not problems:
            problems.append(Problem(self.file, "(file)", f"{n} sample{'s' if n > 1 else ''}: "
                                    f"the observer needs at least {DECIMATION} (one "
                                    "conditioned sample)"))

    def _texts(self, block):
        """The block's action and label cells ("" in a row of the wrong width)."""
        def column(name):
            if name not in self._col:
                return None
            j = self._col[name]
            return [r[j].strip() if len(r) == self._width else "" for _, r in block]
        return column("action"), column("label")

    def _parse(self, block, state, problems):
        """One block: the fast path (every row well formed) or the row-by-row
        check that names each problem."""
        idx = [self._col[c] for c in self._need]
        acts, labels = self._texts(block)
        data = None
        if all(len(r) == self._width for _, r in block):
            try:
                data = np.array([[float(r[j]) for j in idx] for _, r in block], float)
            except ValueError:
                data = None
        if data is not None:
            t = data[:, 0]
            ok = (np.isfinite(data).all() and not (np.abs(data) > MAX_MAGNITUDE).any()
                  and t[0] > state["last_t"] and (len(t) < 2 or (np.diff(t) > 0).all())
                  and (self.actions is None or acts is None
                       or set(acts) <= set(self.actions)))
            if ok:
                state["last_t"] = float(t[-1])
                return data, acts, labels
        return self._check_rows(block, idx, acts, state, problems), acts, labels

    def _check_rows(self, block, idx, acts, state, problems):
        data = np.full((len(block), len(idx)), np.nan)
        for i, (r, row) in enumerate(block):
            if len(row) != self._width:
                self._problem(problems, f"line {r}", f"{len(row)} cells, the header has "
                              f"{self._width}")
                continue
            for j, name in enumerate(self._need):
                data[i, j] = self._cell(problems, r, name, row[idx[j]].strip())
            tv = data[i, 0]
            if math.isfinite(tv) and tv <= state["last_t"]:
                self._problem(problems, f"line {r}, column t", f"t = {float(tv)!r} does not "
                              f"increase (the previous row has {float(state['last_t'])!r})")
            if math.isfinite(tv):
                state["last_t"] = tv
            if acts is not None and self.actions is not None and \
                    acts[i] not in self.actions:
                self._unknown.setdefault(acts[i], [r, 0])[1] += 1
        return data

    def _unknown_actions(self, problems):
        """One problem per unknown action name (where it first appears, how often)."""
        for name, (first, count) in sorted(self._unknown.items(), key=lambda kv: kv[1][0]):
            problems.append(Problem(self.file, f"line {first}, column action",
                                    f"unknown action {name!r} in {count} row"
                                    f"{'s' if count > 1 else ''} (the graph has "
                                    f"{', '.join(self.actions)}): is the trace of another "
                                    "world?"))
        self._unknown = {}

    def _cell(self, problems, r, name, cell):
        try:
            v = float(cell)
        except ValueError:
            return self._problem(problems, f"line {r}, column {name}", f"not a number: {cell!r}")
        if not math.isfinite(v):
            return self._problem(problems, f"line {r}, column {name}", f"not finite: {cell!r}")
        if abs(v) > MAX_MAGNITUDE:
            return self._problem(problems, f"line {r}, column {name}", f"{v:.6g} is beyond "
                                 f"+-{MAX_MAGNITUDE:.6g}, the largest magnitude featuregraph "
                                 "computes with")
        return v

    def _problem(self, problems, where, what):
        problems.append(Problem(self.file, where, what))
        if len(problems) > MAX_PROBLEMS:
            problems.append(Problem(self.file, where.split(",")[0], "too many problems; "
                                    "stopped here"))
            raise _TooMany
        return math.nan

    def _run(self, block_rows, keep, progress=None):
        """One checking pass; ``keep`` gets each block's numbers and texts;
        ``progress(bytes read, file size)`` after each block."""
        problems = []
        self._unknown = {}
        with contextlib.suppress(_TooMany):      # the cap ends the pass; report what it found
            for data, acts, labels in self._pass(block_rows, problems):
                keep(data, acts, labels)
                if progress is not None:
                    progress(min(self.chars_read, self.size), self.size)
        self._unknown_actions(problems)
        if problems:
            raise FormatError(problems)
        if progress is not None:
            progress(self.size, self.size)

    # ------------------------------------------------------------ public
    def scan(self, progress=None) -> int:
        """Check the whole file (every problem, the rate and gaps) keeping only its
        times; returns the number of samples.

        Parameters
        ----------
        progress : callable, optional
            ``progress(bytes read, file size)`` as the check goes (characters
            for bytes: exact for ASCII).

        Raises
        ------
        FormatError
            Missing columns, non-numeric or non-finite cells, non-increasing
            ``t``, unknown action names, a rate below half the graph's.
        """
        times, seen = [], set()
        t_scale = self.columns.scale("t") if self.columns else 1.0

        def keep(data, acts, labels):
            times.append(data[:, 0] * t_scale)
            seen.update(labels or ())
        self._run(BLOCK_ROWS, keep, progress)
        t = np.concatenate(times) if times else np.zeros(0)
        self.notes = [] if self.rate_hz is None else timing_notes(self.file, t, self.rate_hz)
        self.notes += self._label_notes(seen)
        return self.rows

    def _label_notes(self, seen):
        """A note when the ``label`` column names states the graph does not have."""
        if self.known_labels is None:
            return []
        foreign = sorted(set(seen) - self.known_labels - {""})
        if not foreign:
            return []
        shown = ", ".join(repr(x) for x in foreign[:3]) + (", ..." if len(foreign) > 3 else "")
        return [f"column label: {len(foreign)} label"
                f"{'s' if len(foreign) > 1 else ''} ({shown}) "
                f"{'name' if len(foreign) > 1 else 'names'} no contact state of this "
                "graph: the trace may be of another world (labels are only reported)"]

    def read(self):
        """The whole trace in one pass (checked as :meth:`scan` does).

        Returns
        -------
        Trace
        """
        parts = []
        self._run(BLOCK_ROWS, lambda *part: parts.append(part))
        data = np.concatenate([p[0] for p in parts])
        texts = [None if parts[0][k] is None else [s for p in parts for s in p[k]]
                 for k in (1, 2)]
        trace = self._trace(data, *texts, [])
        self.notes = ([] if self.rate_hz is None else
                      timing_notes(self.file, trace.t, self.rate_hz))
        self.notes += self._label_notes(texts[1] or ())
        trace.notes = self.notes
        return trace

    def blocks(self, block_rows=BLOCK_ROWS):
        """The checked file's rows as :class:`~featuregraph.runtime.traces.Trace`
        blocks of ``block_rows`` (the last one shorter).

        Raises
        ------
        FormatError
            If the file has changed since it was checked and has a problem now.
        """
        problems = []
        self._unknown = {}
        with contextlib.suppress(_TooMany):      # the cap ends the pass; report what it found
            for data, acts, labels in self._pass(int(block_rows), problems):
                if problems or self._unknown:
                    break
                yield self._trace(data, acts, labels, [])
        self._unknown_actions(problems)
        if problems:
            raise FormatError(problems)

    def _trace(self, data, acts, labels, notes):
        d = self._d
        if self.columns and self.columns.scales:
            data = data * np.array([self.columns.scale(c) for c in self._need])
        force = data[:, 1 + d:1 + 2 * d]
        if self.force_bias is not None:
            force = force - self.force_bias
        return Trace(data[:, 0], data[:, 1:1 + d], force, acts, labels,
                     notes, self.position_columns, self.force_columns)
