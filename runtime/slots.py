"""Copies of the runtime's slotted estimator objects.

An observer spawns a path's estimators many times per node; building them
from the graph's dicts each time redoes the same eigen-decompositions.  It
keeps one never-updated estimator per node instead and copies it
(:meth:`~.estimators.NodeEstimator.copy`): each class copies its own mutable
state and shares the rest, through :func:`copy_slots`.
"""

from __future__ import annotations

from functools import lru_cache

__all__ = ["copy_slots"]


def copy_slots(obj):
    """A shallow copy of a ``__slots__`` object: a new instance of its class
    with every set slot bound to the same value.

    Examples
    --------
    >>> class P:
    ...     __slots__ = ("a", "b")
    >>> p = P(); p.a = [1]
    >>> q = copy_slots(p)
    >>> q.a is p.a, hasattr(q, "b")
    (True, False)
    """
    cls = type(obj)
    new = object.__new__(cls)
    for name in _slot_names(cls):
        try:
            setattr(new, name, getattr(obj, name))
        except AttributeError:
            pass                                    # a slot never set stays unset
    return new


@lru_cache(maxsize=None)
def _slot_names(cls):
    """Every slot of ``cls`` and its bases, once per class."""
    return tuple(name for c in cls.__mro__ for name in c.__dict__.get("__slots__", ()))
