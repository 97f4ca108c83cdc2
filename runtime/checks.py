"""Small predicates for checking graph files' values (used by :mod:`.graphio`
and the model classes of :mod:`.models`)."""

from __future__ import annotations

import math

__all__ = ["is_number", "vector_problem"]


def is_number(v) -> bool:
    """A finite int or float (not a bool).

    Examples
    --------
    >>> is_number(1.5), is_number(True), is_number(float("nan"))
    (True, False, False)
    """
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def vector_problem(v, n):
    """What is wrong with ``v`` as a list of ``n`` finite numbers (``n`` an int
    or a tuple of allowed lengths), or None.

    Examples
    --------
    >>> vector_problem([1.0, 2.0], (2, 3)) is None
    True
    >>> vector_problem([1.0], 2)
    'must be 2 numbers'
    """
    ok = isinstance(v, list) and all(is_number(x) for x in v)
    lengths = n if isinstance(n, tuple) else (n,)
    if not ok or len(v) not in lengths:
        return f"must be {' or '.join(map(str, lengths))} numbers"
    return None
