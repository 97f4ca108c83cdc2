"""Contacts: the shared node vocabulary of the ``cspace`` and graph files.

A :class:`Contact` names one feature pair and carries the geometry of the
obstacle's own line, plane or vertex in the world frame (never the C-space
surface, which a disk or sphere offsets by its radius), exactly as
``../shared/CONTRACT.md`` spells it.  Contacts are hashable and ordered by
their canonical ``key`` so manifolds can be compared and sorted.
"""

from __future__ import annotations

import json
from dataclasses import dataclass

__all__ = ["Contact"]


def _r(v):
    """Round-trip-safe float (drop -0.0)."""
    v = float(v)
    return 0.0 if v == 0 else v


@dataclass(frozen=True, order=True)
class Contact:
    """One contact between a moving feature and an obstacle feature.

    Attributes
    ----------
    key : str
        Canonical name, e.g. ``E0.1.3`` (edge 3 of ring 1 of obstacle 0),
        ``V0.0.2`` (vertex), ``B0.0.3/v1`` (moving vertex 1 on obstacle edge),
        ``A0.0.4/e2`` (moving edge 2 on obstacle vertex), ``F2.5`` (face),
        ``L2.3-7`` (3-D edge between vertices 3 and 7), ``P2.4`` (3-D vertex),
        ``VF0.10/v1`` (moving vertex 1 on obstacle face 10), ``FV0.3/f8``
        (obstacle vertex 3 on moving face 8), ``EE0.6-7/e0-1`` (obstacle edge
        6-7 against moving edge 0-1).
    type : str
        ``"edge"``, ``"vertex"``, ``"A"``, ``"B"``, ``"face"``, ``"vertex-face"``,
        ``"face-vertex"``, ``"edge-edge"``, or a surface contact's obstacle
        feature (``"plane"``, ``"cylinder"``, ``"cone"``, ``"sphere"``,
        ``"line"``, ``"circle"``: :mod:`.surface_cspace`, key ``S0.3/s1``).
    obstacle : int
    ring : int or None
        Planar obstacles only.
    feature : int or None
        Edge, vertex or face index (which one the ``type`` says).
    moving : int or None
        Moving vertex (type B, vertex-face), moving edge (type A) or moving
        face (face-vertex) index.
    normal : tuple or None
        Unit normal of the obstacle's line or plane, pointing into free space.
    offset : float or None
        ``normal . x = offset`` on that line or plane.
    point : tuple or None
        The obstacle vertex.
    extra : tuple
        Further ``(name, value)`` pairs written to JSON (e.g. a 3-D edge's
        end points).

    Examples
    --------
    >>> import featuregraph as fg
    >>> c = fg.compute_cspace(fg.load_world("point-hole")).by_id()["E0.0.2"].contacts[0]
    >>> c.key, c.type, c.obstacle, [float(v) for v in c.normal]
    ('E0.0.2', 'edge', 0, [0.0, 1.0])
    """

    key: str
    type: str
    obstacle: int
    ring: int | None = None
    feature: int | None = None
    moving: int | None = None
    normal: tuple | None = None
    offset: float | None = None
    point: tuple | None = None
    extra: tuple = ()

    @property
    def surface(self) -> dict | None:
        """A surface contact's fields (:mod:`.surface_cspace`), else None."""
        text = dict(self.extra).get("surface") if self.extra else None
        return None if text is None else json.loads(text)

    def to_json(self) -> dict:
        """The contract's contact object (plus ``key`` and any extras)."""
        if self.type in _POLYHEDRAL:
            return self._polyhedral_json()
        surface = self.surface
        if surface is not None:
            return {"type": self.type, "obstacle": self.obstacle, **surface, "key": self.key}
        out = {"type": self.type, "obstacle": self.obstacle}
        if self.ring is not None:
            out["ring"] = self.ring
        if self.type in ("edge", "B"):
            if self.extra and dict(self.extra).get("vertices") is not None:
                out["vertices"] = list(dict(self.extra)["vertices"])
            out["edge"] = self.feature
        elif self.type in ("vertex", "A"):
            out["vertex"] = self.feature
        elif self.type == "face":
            out["face"] = self.feature
        if self.type == "B":
            out["moving_vertex"] = self.moving
        elif self.type == "A":
            out["moving_edge"] = self.moving
        if self.normal is not None:
            out["normal"] = [_r(v) for v in self.normal]
            out["offset"] = _r(self.offset)
        if self.point is not None:
            out["point"] = [_r(v) for v in self.point]
        for name, value in self.extra:
            if name == "vertices":
                continue
            out[name] = [_r(v) for v in value] if isinstance(value, tuple) else value
        out["key"] = self.key
        return out

    def _polyhedral_json(self) -> dict:
        """A translating polyhedron's contact (the contract's "Polyhedral moving
        bodies"): ``vertex-face``, ``face-vertex`` or ``edge-edge``."""
        extra = dict(self.extra)
        out = {"type": self.type, "obstacle": self.obstacle}
        if self.type == "vertex-face":
            out.update(face=self.feature, moving_vertex=self.moving,
                       normal=[_r(v) for v in self.normal], offset=_r(self.offset))
        elif self.type == "face-vertex":
            out.update(vertex=self.feature, point=[_r(v) for v in self.point],
                       moving_face=self.moving,
                       moving_normal=[_r(v) for v in extra["moving_normal"]])
        else:
            out.update(edge=[int(v) for v in extra["edge"]],
                       moving_edge=[int(v) for v in extra["moving_edge"]],
                       normal=[_r(v) for v in self.normal])
        out["key"] = self.key
        return out


#: The contact types of a translating polyhedron.
_POLYHEDRAL = ("vertex-face", "face-vertex", "edge-edge")
