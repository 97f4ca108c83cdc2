"""featuregraph: contact feature graphs from world geometry, and their observer.

After B. Eberman, *Contact Sensing: A Sequential Decision Approach to Sensing
Manipulation Contact Features* (MIT, 1995).  The top-level names are the
library's API (``../shared/CONTRACT.md`` § Python API); the ``featuregraph``
command line is a thin shell over them.

====================  ======================================================
``load_world``        a validated world from a file or a bundled world's name
``compute_cspace``    its C-space contact manifolds and their adjacency
``compile_graph``     the feature graph (a validated :class:`FeatureGraph`)
``load_graph``        a graph file read back (byte-identical round trip)
``simulate``          a simulated, labelled sensor :class:`Trace`
``read_trace``        a trace CSV read back
``Observer``          the streaming observer (``.update(t, position, force)``)
``read_bag``          a ROS bag's wrench, pose and action streams
``align_streams``     those onto the observer's grid, units and frame
``RobotFrame``        one robot sample (pose, wrench) into the observer's terms
``evaluate``          simulated trials through the observer: the report dict
``InputError``        every bad input (a ``ValueError``)
====================  ======================================================

The names are imported on first use, so ``import featuregraph`` is cheap and
the runtime (graphs, traces, the observer) never loads the compiler's physics
engine.

Examples
--------
>>> import featuregraph as fg
>>> world = fg.load_world("point-hole")
>>> world.name
'point-hole'
>>> issubclass(fg.InputError, ValueError)
True
"""

from __future__ import annotations

import importlib

#: Top-level name -> the module that defines it.
_API = {
    "load_world": "featuregraph.worlds",
    "compute_cspace": "featuregraph.geometry.cspace",
    "CSpace": "featuregraph.geometry.cspace",
    "World": "featuregraph.geometry.world",
    "compile_graph": "featuregraph.compiler.api",
    "simulate": "featuregraph.compiler.api",
    "evaluate": "featuregraph.compiler.api",
    "FeatureGraph": "featuregraph.runtime.graphio",
    "load_graph": "featuregraph.runtime.graphio",
    "Trace": "featuregraph.runtime.traces",
    "read_trace": "featuregraph.runtime.traces",
    "Observer": "featuregraph.runtime.observer",
    "read_bag": "featuregraph.runtime.bags",
    "align_streams": "featuregraph.runtime.alignment",
    "RobotFrame": "featuregraph.runtime.alignment",
    "FeatureGraphError": "featuregraph.geometry.errors",
    "InputError": "featuregraph.geometry.errors",
}

__all__ = ["__version__", *_API]


def _version() -> str:
    """The installed distribution's version (importlib.metadata takes 25 ms:
    read on first use)."""
    from importlib.metadata import PackageNotFoundError, version
    try:
        return version("featuregraph")
    except PackageNotFoundError:  # a source tree that was never installed
        return "0+unknown"


def __getattr__(name):
    if name == "__version__":
        globals()[name] = value = _version()
        return value
    module = _API.get(name)
    if module is None:
        raise AttributeError(f"module 'featuregraph' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(_API) | {"__version__"})
