"""The records of a C-space: :class:`Manifold`, :class:`CSpace` and stable ids.

Every solver (:mod:`.planar`, :mod:`.rotating`, :mod:`.spatial`) returns
:class:`Manifold` records named by :func:`assign_ids`; :func:`.cspace.compute_cspace`
wraps them in a :class:`CSpace`, which writes the contract's ``cspace``
document (:meth:`CSpace.to_dict`) and the path-connectivity graph of Def. 5.1
(:meth:`CSpace.graph`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

from .formats import validate_document

__all__ = ["Manifold", "CSpace", "assign_ids", "clean_float"]


def clean_float(v) -> float:
    """``float(v)`` with negative zero made positive (stable JSON).

    Examples
    --------
    >>> import math
    >>> math.copysign(1.0, clean_float(-0.0)), clean_float(2)
    (1.0, 2.0)
    """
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
    members : tuple of Manifold
        A smooth stratum's exact polyhedral pieces (:mod:`.surface_cspace`);
        empty for every other manifold.

    Examples
    --------
    >>> import featuregraph as fg
    >>> m = fg.compute_cspace(fg.load_world("point-hole")).manifolds[0]
    >>> m.is_free, m.dimension
    (True, 2)
    """

    id: str
    dimension: int
    contacts: tuple
    geometry: dict
    theta_intervals: list | None = None
    members: tuple = ()

    @property
    def is_free(self) -> bool:
        return not self.contacts

    @property
    def contact_keys(self) -> tuple:
        return tuple(c.key for c in self.contacts)

    @property
    def pieces(self) -> tuple:
        """The exact pieces it is made of: its ``members``, or itself."""
        return self.members or (self,)

    def to_json(self) -> dict:
        out = {"id": self.id, "dimension": self.dimension,
               "contacts": [c.to_json() for c in self.contacts]}
        if self.theta_intervals is not None:
            out["theta_intervals"] = [[clean_float(a), clean_float(b)]
                                      for a, b in self.theta_intervals]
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

    Examples
    --------
    >>> import featuregraph as fg
    >>> cs = fg.compute_cspace(fg.load_world("point-hole"))
    >>> cs.by_id()[cs.manifolds[0].id] is cs.manifolds[0]
    True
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
        import networkx as nx                   # (only for this view: 0.1 s to import)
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

    def to_dict(self) -> dict:
        """The contract's ``cspace`` document (validated against its schema): what
        ``featuregraph cspace`` writes."""
        return self.to_json()

    def to_json(self) -> dict:
        """The contract's ``cspace`` document (validated against its schema)."""
        doc = {"format": "featuregraph.cspace", "version": 1, "world": self.world.document,
               "manifolds": [m.to_json() for m in self.manifolds],
               "adjacency": [list(p) for p in self.adjacency],
               "summary": self.counts()}
        if self.stats.get("decomposed"):
            doc["summary"]["decomposed"] = dict(self.stats["decomposed"])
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

    Examples
    --------
    >>> from types import SimpleNamespace as C
    >>> e, v = C(key="E0.0.1"), C(key="V0.0.2")
    >>> assign_ids([((), 2, 0, None), ((e,), 1, 1, None), ((e,), 1, 0, None),
    ...             ((v, e), 0, 0, None)])
    ['free#0', 'E0.0.1#1', 'E0.0.1#0', 'E0.0.1+V0.0.2']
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
