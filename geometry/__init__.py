"""C-space contact geometry: world files, contacts, manifolds and their graph.

This subpackage imports no other featuregraph subpackage.  Its names are
imported on first use, so that a runtime reading a graph's errors, formats and
tolerances loads no C-space solver.
"""

import importlib

from .errors import FeatureGraphError, FormatError, GeometryError, InputError, WorldError

__all__ = ["FeatureGraphError", "InputError", "WorldError", "FormatError", "GeometryError",
           "World", "load_world"]

_LAZY = {"World": ".world", "load_world": ".world"}


def __getattr__(name):
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'featuregraph.geometry' has no attribute {name!r}")
    value = getattr(importlib.import_module(module, __name__), name)
    globals()[name] = value
    return value
