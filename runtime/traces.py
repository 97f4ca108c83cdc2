"""Sensor trace files (CSV, one header row; see the contract) and the observer's output.

A trace has ``t`` (seconds, strictly increasing), the position columns of the
graph's world (``x,y``, ``x,y,theta`` or ``x,y,z``), the force columns
(``fx,fy``, ``fx,fy,tau`` or ``fx,fy,fz``) at the sensor rate, raw, and
optionally ``action`` (the action in force) and ``label`` (the true node or
contact set).  :func:`read_trace` reports every problem with its line and
column (:class:`~.tracefile.TraceFile` does the reading, in blocks);
:func:`observe_trace` runs an :class:`~featuregraph.runtime.observer.Observer`
over it and returns the rows of the output CSV (``t``, ``map``, ``fit``,
``unexplained`` and one probability column per node that ever had
probability), which :func:`format_output` writes.  A trace too long to hold goes through
:func:`~.observed.observe_file` instead.
"""

from __future__ import annotations

import io

from .observer import Observer
from .observed import ProbabilityWriter
from .tracefile import Trace, TraceFile

__all__ = ["Trace", "read_trace", "observe_trace", "format_output"]


def read_trace(path, like=None, *, display_name=None) -> Trace:
    """Read and check a trace CSV whole (the parameters and checks of
    :class:`~.tracefile.TraceFile`, which reads it in blocks).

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
    return TraceFile(path, like, display_name=display_name).read()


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
    list of ObservedRow
        Per conditioned sample: its time, the node probabilities, the fit
        statistic and whether no node explains it.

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
    return obs.observe(trace.t, trace.position, trace.force, actions=trace.action,
                       progress=progress)


def format_output(results) -> str:
    """The observer's CSV (:class:`ObservedRow` per sample): ``t``, ``map``,
    ``fit``, ``unexplained`` and a probability column per node that ever had
    probability (in order of first appearance).

    Examples
    --------
    >>> import featuregraph as fg
    >>> graph = fg.compile_graph("point-hole", rollouts=0, seed=1)
    >>> trace = fg.simulate(fg.load_world("point-hole"), ["down"], seed=3)
    >>> format_output(observe_trace(graph, trace)).splitlines()[0]
    't,map,fit,unexplained,free#0|f,free#0|m,E0.0.2|m,E0.0.6|m,E0.0.2|f,E0.0.6|f'
    """
    writer = ProbabilityWriter(io.StringIO())
    for t, probs, fit, unexplained in results:
        writer.add(t, probs, fit=fit, unexplained=unexplained)
    out = io.StringIO()
    writer.finish(out)
    return out.getvalue()
