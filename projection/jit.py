"""The one way the projection compiles a hot loop (numba).

:func:`compiled` is ``numba.njit`` with the options every kernel here shares:
numpy's floating-point model (``x / 0`` is ``inf`` or ``nan``, as in the numpy
code the kernels replace, not a ``ZeroDivisionError``) and, for the package's
own modules, numba's cache on disk (compiled once per installation, not per
process: 7 s saved at every start).  numba's cache is keyed by the source file
and records the module name it was compiled under; a file imported under another
name (``pytest --doctest-modules`` from the source tree names it ``main.projection.pgs``)
would leave entries that fail to load as ``featuregraph.projection.pgs``, so such
an import compiles without the cache.
"""

from __future__ import annotations

import os

import numba

__all__ = ["compiled"]


def compiled(fn):
    """Compile ``fn`` with numba (nopython; numpy's errors; cached when it is
    the package's own, from its file).

    Examples
    --------
    >>> @compiled
    ... def half(x):
    ...     return x / 0.0
    >>> half(1.0)
    inf
    """
    own = (fn.__module__ or "").startswith("featuregraph.") and \
        os.path.isfile(fn.__code__.co_filename)          # (not a doctest's or a shell's)
    return numba.njit(cache=own, error_model="numpy")(fn)
