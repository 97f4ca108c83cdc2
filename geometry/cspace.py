"""C-space contact manifolds of a world and their path-connectivity graph.

:func:`compute_cspace` runs the solver of the world's kind (:mod:`.kinds`):

* planar point, disk, or polygon without rotation: one exact (x, y) slice
  (:mod:`.planar`, :mod:`.arrangement`);
* planar polygon with rotation: :mod:`.rotating` ((x, y, theta) ruled
  surfaces with their theta-intervals);
* spatial point or sphere among polyhedra: :mod:`.spatial`;
* a translating convex polyhedron among convex polyhedra: :mod:`.polyunion`
  (the exact strata of the union of its C-obstacles).

The result, :class:`CSpace`, holds labelled :class:`Manifold` records and the
adjacency of Def. 5.1 / Fig 4.4 (closures meet: k-contact manifolds adjacent to
their (k-1)-contact faces, free components adjacent to the boundary pieces that
bound them), as a list and as a :class:`networkx.Graph`.  :meth:`CSpace.to_json`
writes the contract's ``cspace`` document.
"""

from __future__ import annotations

import time

from .errors import InputError, Problem
from .manifolds import CSpace, Manifold
from .world import World

__all__ = ["Manifold", "CSpace", "compute_cspace"]


def compute_cspace(world, progress=None, **options) -> CSpace:
    """Compute the C-space contact manifolds of ``world``.

    Parameters
    ----------
    world : World
    progress : callable, optional
        ``progress(done, total)`` for long computations (planar slices: the
        candidates split; rotating polygons: theta slices; 3-D worlds: patches).
    **options
        Passed to the solver: ``base_step``, ``min_gap`` (rotating polygons) or
        ``cells`` (3-D).

    Returns
    -------
    CSpace
        ``.manifolds``, ``.adjacency``, ``.to_dict()`` (the ``cspace`` file),
        ``.graph()`` (networkx).

    Examples
    --------
    >>> import featuregraph as fg
    >>> cs = fg.compute_cspace(fg.load_world("point-hole"))
    >>> cs.counts()["free"], len(cs.graph()) == len(cs.manifolds)
    (1, True)
    >>> cs.to_dict()["format"]
    'featuregraph.cspace'
    """
    if not isinstance(world, World):
        raise InputError([Problem("compute_cspace()", "world", "must be a World "
                                  "(fg.load_world(path or name)), got "
                                  f"{type(world).__name__}")])
    t0 = time.perf_counter()
    manifolds, adjacency = world.kind.cspace(world, progress=progress, **options)
    cs = CSpace(world, manifolds, adjacency)
    cs.stats["seconds"] = time.perf_counter() - t0
    cs.stats["decomposed"] = world.kind.decomposed(world)
    return cs
