"""A polyhedral C-space with its smooth strata made one manifold each.

:mod:`.polyunion` cuts a translating polyhedron's C-space exactly, one face per
facet pair: a round peg in a round bore has a face for every strip of the peg
against every strip of the bore.  :func:`.surface_strata.surface_strata`
groups them by the smooth surfaces they touch; here each group whose every
surface pair has a closed-form C-space surface (:func:`.surface_pairs.c_surface`)
becomes one :class:`~.manifolds.Manifold` whose contacts are *surface
contacts*, one per surface pair (the contract's "Curved contacts from
tessellated surfaces"): ``type`` the obstacle feature's (``plane``,
``cylinder``, ``cone``, ``sphere``, ``line``, ``circle``), its geometry in the
world frame, the body feature it meets (``moving``, body frame), the surfaces'
indices and their mesh triangles (``facets``), and the C-space surface they
make (``c_surface``).  The merged manifold keeps its exact pieces
(``members``: the labeller maps a simulated contact set to its piece, then to
the manifold) and lists them in its geometry.

What stays as it was: free space, and every group that has a surface pair
without a closed form (its pieces keep their exact flat contacts).  A world
whose meshes have no curved surface is returned unchanged (the bundled
polyhedral worlds, real polyhedra: their contacts stay feature pairs).
"""

from __future__ import annotations

import json

from .contacts import Contact
from .manifolds import Manifold, assign_ids
from .surface_pairs import c_surface
from .surface_strata import surface_maps, surface_strata

__all__ = ["surface_cspace"]


def surface_cspace(world, manifolds, adjacency):
    """``(manifolds, adjacency)`` with the smooth strata merged (see the module).

    Examples
    --------
    >>> import featuregraph as fg
    >>> w = fg.load_world("box-corner")
    >>> cs = fg.compute_cspace(w)
    >>> ms, adj = surface_cspace(w, cs.manifolds, cs.adjacency)
    >>> [m.id for m in ms] == [m.id for m in cs.manifolds]          # no curved surface
    True
    """
    maps, body = surface_maps(world)
    if not (body.curved or any(m.curved for m in maps)):
        return manifolds, adjacency
    by_id = {m.id: m for m in manifolds}
    kept, records = [], []
    for s in surface_strata(world, manifolds, adjacency, maps=(maps, body)):
        members = [by_id[i] for i in s.members]
        contacts = None if members[0].is_free else _contacts(world, s.features, maps, body)
        if contacts is None:
            kept += members
        else:
            records.append((contacts, s.dimension, (s.members[0],), members))
    ids = assign_ids(records)
    owner = {m.id: m.id for m in kept}
    merged = []
    for ident, (contacts, dim, _, members) in zip(ids, records):
        merged.append(Manifold(ident, dim, tuple(contacts), _geometry(members),
                               members=tuple(members)))
        owner.update((m.id, ident) for m in members)
    adj = {tuple(sorted((owner[a], owner[b]))) for a, b in adjacency if owner[a] != owner[b]}
    out = kept + merged
    out.sort(key=lambda m: (bool(m.contacts), -m.dimension, m.id))
    return out, sorted(adj)


def _contacts(world, features, maps, body):
    """One surface contact per surface pair, sorted by key; None when a pair
    has no closed-form C-space surface."""
    out = []
    tol = world.tol.probe
    for o, on_obstacle, on_body in features:
        feature = maps[o].feature(on_obstacle, tol)
        moving = body.feature(on_body, tol)
        surface = c_surface(feature, moving, world.moving.vertices)
        if surface is None:
            return None
        fields = {k: v for k, v in feature.items() if k != "type"}
        fields.update(moving=moving, surfaces=sorted(on_obstacle),
                      moving_surfaces=sorted(on_body),
                      facets={"obstacle": maps[o].triangles(on_obstacle),
                              "moving": body.triangles(on_body)},
                      c_surface=surface)
        key = (f"S{o}.{'-'.join(map(str, sorted(on_obstacle)))}"
               f"/s{'-'.join(map(str, sorted(on_body)))}")
        out.append(Contact(key, feature["type"], o,
                           extra=(("surface", json.dumps(fields, sort_keys=True)),)))
    return sorted(out, key=lambda c: c.key)


def _geometry(members) -> dict:
    """A merged manifold's geometry: its pieces' (ids and geometries)."""
    return {"type": "stratum", "members": [m.id for m in members],
            "pieces": [m.geometry for m in members]}
