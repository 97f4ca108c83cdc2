"""C-space contact manifolds of a world and their path-connectivity graph.

:func:`compute_cspace` dispatches on the world:

* planar point, disk, or polygon without rotation: one exact (x, y) slice
  (:mod:`.planar`, :mod:`.arrangement`);
* planar polygon with rotation: :mod:`.rotating` ((x, y, theta) ruled
  surfaces with their theta-intervals);
* spatial point or sphere among polyhedra: :mod:`.spatial`.

The result, :class:`CSpace`, holds labelled :class:`Manifold` records and the
adjacency of Def. 5.1 / Fig 4.4 (closures meet: k-contact manifolds adjacent to
their (k-1)-contact faces, free components adjacent to the boundary pieces that
bound them), as a list and as a :class:`networkx.Graph`.  :meth:`CSpace.to_json`
writes the contract's ``cspace`` document.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import networkx as nx
import numpy as np

from .formats import validate_document

__all__ = ["Manifold", "CSpace", "compute_cspace", "manifolds_from_arrangement",
           "assign_ids"]


def _f(v):
    v = float(v)
    return 0.0 if v == 0 else v


@dataclass
class Manifold:
    """One C-space contact manifold (or free-space component).

    Attributes
    ----------
    id : str
        Stable identifier built from the contact keys (``free#0`` for free
        components; ``#k`` suffixes separate disjoint pieces of one contact set).
    dimension : int
        The manifold's own dimension.
    contacts : tuple of Contact
        Sorted by key; empty for free space.
    geometry : dict
        Where the manifold is (segment, arc, point, region, surface, ...).
    theta_intervals : list of [lo, hi] or None
        Rotating polygons only: where the manifold is non-empty (radians).
    """

    id: str
    dimension: int
    contacts: tuple
    geometry: dict
    theta_intervals: list | None = None

    @property
    def is_free(self) -> bool:
        return not self.contacts

    @property
    def contact_keys(self) -> tuple:
        return tuple(c.key for c in self.contacts)

    def to_json(self) -> dict:
        out = {"id": self.id, "dimension": self.dimension,
               "contacts": [c.to_json() for c in self.contacts]}
        if self.theta_intervals is not None:
            out["theta_intervals"] = [[_f(a), _f(b)] for a, b in self.theta_intervals]
        out["geometry"] = self.geometry
        return out


@dataclass
class CSpace:
    """Manifolds of a world and their adjacency.

    Attributes
    ----------
    world : World
    manifolds : list of Manifold
    adjacency : list of (str, str)
        Sorted pairs of manifold ids, each pair sorted.
    stats : dict
        Counts and timings (not part of the contract).
    """

    world: object
    manifolds: list
    adjacency: list
    stats: dict = field(default_factory=dict)

    def by_id(self) -> dict:
        return {m.id: m for m in self.manifolds}

    def graph(self) -> nx.Graph:
        """The path-connectivity graph (Def. 5.1) as a networkx graph.

        Nodes are manifold ids with attributes ``dimension``, ``contacts``
        (tuple of keys) and ``manifold`` (the :class:`Manifold`).
        """
        g = nx.Graph()
        for m in self.manifolds:
            g.add_node(m.id, dimension=m.dimension, contacts=m.contact_keys, manifold=m)
        g.add_edges_from(self.adjacency)
        return g

    def counts(self) -> dict:
        """Manifold counts by dimension and number of contacts."""
        out = {"manifolds": len(self.manifolds), "adjacency": len(self.adjacency),
               "free": sum(m.is_free for m in self.manifolds)}
        by = {}
        for m in self.manifolds:
            if m.contacts:
                key = f"{len(m.contacts)}-contact"
                by[key] = by.get(key, 0) + 1
        out.update(dict(sorted(by.items())))
        return out

    def to_json(self) -> dict:
        """The contract's ``cspace`` document (validated against its schema)."""
        doc = {"format": "featuregraph.cspace", "version": 1, "world": self.world.document,
               "manifolds": [m.to_json() for m in self.manifolds],
               "adjacency": [list(p) for p in self.adjacency],
               "summary": self.counts()}
        validate_document(doc, "cspace", "(cspace output)")
        return doc


def assign_ids(records):
    """Give ``(contacts, dimension, sort_key, payload)`` records stable ids.

    Records with no contacts are free components, named ``free#k`` in order.
    Others are named by their sorted contact keys joined with ``+``; when one
    contact set has several disjoint pieces they get ``#0``, ``#1`` ... in
    ``sort_key`` order.

    Returns
    -------
    list of str
        Ids in the order of ``records``.
    """
    groups = {}
    for idx, (contacts, dim, skey, _) in enumerate(records):
        name = "+".join(sorted(c.key for c in contacts)) if contacts else "free"
        groups.setdefault(name, []).append((skey, idx))
    ids = [None] * len(records)
    for name, members in groups.items():
        members.sort()
        if len(members) == 1 and name != "free":
            ids[members[0][1]] = name
        else:
            for k, (_, idx) in enumerate(members):
                ids[idx] = f"{name}#{k}"
    return ids


def _curve_geometry(curve):
    if curve.kind == "segment":
        return {"type": "segment", "start": [_f(v) for v in curve.a],
                "end": [_f(v) for v in curve.b]}
    if curve.kind == "arc":
        return {"type": "arc", "center": [_f(v) for v in curve.a], "radius": _f(curve.radius),
                "start_angle": _f(curve.angle0), "end_angle": _f(curve.angle0 + curve.sweep)}
    return {"type": "point", "point": [_f(v) for v in curve.a]}


def manifolds_from_arrangement(arr):
    """Manifolds and adjacency of a translation-only planar slice.

    Parameters
    ----------
    arr : BoundaryArrangement

    Returns
    -------
    (list of Manifold, list of (str, str))
    """
    records = []   # (contacts, dim, sort key, geometry)
    face_rec, piece_rec, corner_rec = {}, {}, {}
    for fi, face in enumerate(arr.faces):
        geo = {"type": "region", "bounded": face.bounded,
               "representative_point": [_f(v) for v in face.representative]}
        if face.bounded:
            geo["area"] = _f(face.area)
            poly = face.polygon
            geo["polygon"] = [[[_f(v) for v in p] for p in np.asarray(r.coords)[:-1]]
                              for r in (poly.exterior, *poly.interiors)]
        face_rec[fi] = len(records)
        records.append(((), 2, (0 if not face.bounded else 1, fi), geo))
    for k, p in enumerate(arr.pieces):
        piece_rec[k] = len(records)
        mid = tuple(np.round(p.curve.at(0.5), 12))
        records.append((tuple(sorted(p.contacts)), p.dimension, mid,
                        _curve_geometry(p.curve)))
    for j, junc in enumerate(arr.junctions):
        if junc.kind != "corner":
            continue
        corner_rec[j] = len(records)
        records.append((tuple(sorted(junc.contacts)), 0, tuple(np.round(junc.point, 12)),
                        {"type": "point", "point": [_f(v) for v in junc.point]}))
    ids = assign_ids(records)
    manifolds = [Manifold(ids[i], dim, contacts, geo)
                 for i, (contacts, dim, _, geo) in enumerate(records)]
    table = {"face": face_rec, "piece": piece_rec, "corner": corner_rec}
    adj = set()
    for ka, a, kb, b in arr.links:
        ia, ib = ids[table[ka][a]], ids[table[kb][b]]
        if ia != ib:
            adj.add(tuple(sorted((ia, ib))))
    manifolds.sort(key=lambda m: (bool(m.contacts), -m.dimension, m.id))
    return manifolds, sorted(adj)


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
    """
    import time
    t0 = time.perf_counter()
    if world.dimension == 2 and not world.rotating:
        from .planar import slice_arrangement
        arr = slice_arrangement(world, progress=progress)
        manifolds, adjacency = manifolds_from_arrangement(arr)
    elif world.dimension == 2:
        from .rotating import rotating_cspace
        manifolds, adjacency = rotating_cspace(world, progress=progress, **options)
    else:
        from .spatial import spatial_cspace
        manifolds, adjacency = spatial_cspace(world, progress=progress, **options)
    cs = CSpace(world, manifolds, adjacency)
    cs.stats["seconds"] = time.perf_counter() - t0
    return cs
