"""The observer's output CSV, written while the observer runs.

The output has ``t``, ``map``, ``fit`` and ``unexplained`` (the observer's
fit statistic and whether no node explains the sample:
:attr:`~.observer.Observer.fit`) and one probability column per node that
ever had probability, in order of first appearance: the header is known only
at the end.  :class:`ProbabilityWriter` therefore spools the rows (numbers only: the
``map`` node as its column's index, and only the columns known at that row;
the later ones are 0 there) and writes the header and the rows, padded, when
the run is over.  :func:`observe_file` streams a trace file through the
observer into it: memory stays flat whatever the trace's length.
"""

from __future__ import annotations

import csv
import io
import sys
import tempfile
from dataclasses import dataclass

from featuregraph.geometry.formats import atomic_output, check_output_path

from .alignment import Aligned
from .observer import Observer
from .tracefile import BLOCK_ROWS, Trace, TraceFile

__all__ = ["ProbabilityWriter", "ObserveSummary", "observe_file",
           "unexplained_note"]


def _quoted(text: str) -> str:
    """``text`` as the csv module writes it inside a row."""
    buf = io.StringIO()
    csv.writer(buf, lineterminator="\n").writerow(["", text])
    return buf.getvalue()[1:-1]


def unexplained_note(unexplained, samples) -> str:
    """The summary's words for the samples no node explains.

    Examples
    --------
    >>> unexplained_note(0, 125)
    'every sample fits a node'
    >>> unexplained_note(48, 125)
    '38.4 % of samples fit no node of this graph: check the world, units, sensor mount and bias'
    """
    if not unexplained:
        return "every sample fits a node"
    return (f"{100.0 * unexplained / max(samples, 1):.1f} % of samples fit no node of this "
            "graph: check the world, units, sensor mount and bias")


@dataclass
class ObserveSummary:
    """What a streamed observation found.

    Attributes
    ----------
    samples : int
        Conditioned samples (output rows).
    changes : int
        Changes of the most probable node.
    last : dict
        The node probabilities after the last sample (empty without samples).
    notes : list of str
        The trace's timing warnings.
    unexplained : int
        Samples that no node explains (:attr:`~.observer.Observer.unexplained`).

    Examples
    --------
    >>> ObserveSummary(125, 3, {"E0.0.2|f": 1.0}, []).changes
    3
    """

    samples: int
    changes: int
    last: dict
    notes: list
    unexplained: int = 0


class ProbabilityWriter:
    """Collects the observer's rows and writes its CSV (the format of
    :func:`~featuregraph.runtime.traces.format_output`).

    Parameters
    ----------
    spool : file object, optional
        A text file opened for reading and writing that holds the rows until
        :meth:`finish` (default: an anonymous temporary file, gone when closed).
    segments : bool
        Write a ``segment`` column after ``t``: the run of the input each row
        belongs to (a bag split at gaps; the observer restarts in each).

    Examples
    --------
    >>> import io
    >>> w = ProbabilityWriter(io.StringIO())
    >>> w.add(0.003, {"a": 1.0}, fit=0.93)
    >>> w.add(0.007, {"b": 0.75, "a": 0.25}, fit=7.5, unexplained=True)
    >>> out = io.StringIO()
    >>> w.finish(out)
    >>> print(out.getvalue(), end="")
    t,map,fit,unexplained,a,b
    0.003,a,0.93,0,1,0
    0.007,b,7.5,1,0.25,0.75
    """

    def __init__(self, spool=None, segments=False):
        self._spool = spool if spool is not None else tempfile.TemporaryFile(
            "w+", encoding="utf-8", newline="")
        self.segments = bool(segments)
        self.order = []
        self._column = {}
        self.samples = 0
        self.changes = 0
        self.unexplained = 0
        self.last = {}

    def add(self, t: float, probs: dict, segment: int = 0, fit: float = 0.0,
            unexplained: bool = False) -> None:
        """One conditioned sample: its time, node probabilities (most probable
        first), the input's run it belongs to, the fit statistic and whether
        no node explains it."""
        for nid in probs:
            if nid not in self._column:
                self._column[nid] = len(self.order)
                self.order.append(nid)
        best = next(iter(probs), None)
        if self.samples and best != next(iter(self.last), None):
            self.changes += 1
        self.samples += 1
        self.unexplained += bool(unexplained)
        self.last = probs
        cells = [repr(t), str(self._column[best] if best is not None else -1),
                 format(float(fit), ".4g"), "1" if unexplained else "0"]
        if self.segments:
            cells.insert(1, str(int(segment)))
        cells += [format(probs.get(nid, 0.0), ".6g") for nid in self.order]
        self._spool.write(",".join(cells) + "\n")

    def finish(self, out) -> None:
        """Write the CSV to the text file ``out`` and close the spool."""
        csv.writer(out, lineterminator="\n").writerow(
            ["t", *(["segment"] if self.segments else []), "map", "fit", "unexplained",
             *self.order])
        names = [_quoted(n) for n in self.order]
        width = len(self.order)
        pad = {}
        spool = self._spool
        spool.seek(0)
        lead = 2 if self.segments else 1
        for line in spool:
            cells = line[:-1].split(",")
            best, values = cells[lead], cells[lead + 1:]
            k = len(values) - 2                              # fit, unexplained
            if k not in pad:
                pad[k] = ",0" * (width - k)
            out.write(",".join([*cells[:lead], names[int(best)] if best != "-1" else "",
                                *values]) + pad[k] + "\n")
        self.close()

    def close(self) -> None:
        """Drop the spooled rows (after :meth:`finish`, or instead of it)."""
        self._spool.close()


def _aligned_blocks(aligned, block_rows):
    """``(segment, Trace block)`` of an :class:`~.alignment.Aligned` input."""
    for k, seg in enumerate(aligned.segments):
        for a in range(0, len(seg), block_rows):
            b = a + block_rows
            yield k, Trace(seg.t[a:b], seg.position[a:b], seg.force[a:b],
                           None if seg.action is None else seg.action[a:b], None, [],
                           seg.position_columns, seg.force_columns)


def observe_file(graph, trace_path, output, *, action=None, display_name=None,
                 progress=None, warn=None, block_rows=BLOCK_ROWS, **options) -> ObserveSummary:
    """Run the observer over a trace file, reading and writing block by block.

    The trace is checked whole first (every problem, the rate), keeping only its
    times; then read again in blocks of :data:`~.tracefile.BLOCK_ROWS` rows and
    fed to the observer.  The output (``"-"`` or None: standard output) is
    written atomically when the run is over.

    Parameters
    ----------
    graph : FeatureGraph
    trace_path : str or os.PathLike or TraceFile or Aligned
        The trace, or a :class:`~.tracefile.TraceFile` of it (already checked
        with :meth:`~.tracefile.TraceFile.scan` or not), or a robot's streams
        aligned by :func:`~.alignment.align_streams`: the observer restarts at
        each of its segments and the output has a ``segment`` column.
    output : str or os.PathLike or None
    action : str, optional
        The action in force where the trace has no ``action`` column.
    display_name : str, optional
        The trace's name in messages.
    progress : callable, optional
        ``progress(done, total)`` in raw samples.
    warn : callable, optional
        Called with each timing warning, before the run.
    block_rows : int
        Rows read and conditioned at a time (the result does not depend on it).
    **options
        Passed to :class:`~featuregraph.runtime.observer.Observer`.

    Returns
    -------
    ObserveSummary

    Examples
    --------
    >>> import os, tempfile
    >>> import featuregraph as fg
    >>> folder = tempfile.mkdtemp()
    >>> graph = fg.compile_graph("point-hole", rollouts=0, seed=1)
    >>> fg.simulate(fg.load_world("point-hole"), ["down"], seed=3).save(
    ...     os.path.join(folder, "trace.csv"))
    >>> s = observe_file(graph, os.path.join(folder, "trace.csv"),
    ...                  os.path.join(folder, "out.csv"))
    >>> s.samples, next(iter(s.last))
    (125, 'E0.0.2|f')
    """
    check_output_path(output)
    if isinstance(trace_path, Aligned):
        total, notes = trace_path.rows, trace_path.notes
        blocks = _aligned_blocks(trace_path, int(block_rows))
    else:
        tf = trace_path if isinstance(trace_path, TraceFile) else \
            TraceFile(trace_path, graph, display_name=display_name)
        total = tf.rows if tf.rows is not None else tf.scan()
        notes = tf.notes
        blocks = ((0, b) for b in tf.blocks(block_rows))
    for note in notes:
        if warn is not None:
            warn(note)
    writer = ProbabilityWriter(segments=isinstance(trace_path, Aligned))
    obs, current = None, None
    done = 0
    try:
        for k, block in blocks:
            if k != current:
                obs, current = Observer(graph, action=block.action[0] if block.action
                                        else action, **options), k
            for t, probs in obs.feed(block.t, block.position, block.force, block.action):
                writer.add(t, probs, k, obs.fit, obs.unexplained)
            done += len(block)
            if progress is not None:
                progress(done, total)
        if output is None or str(output) == "-":
            writer.finish(sys.stdout)
        else:
            with atomic_output(output) as fh:
                writer.finish(fh)
    finally:
        writer.close()
    return ObserveSummary(writer.samples, writer.changes, writer.last, notes, writer.unexplained)
