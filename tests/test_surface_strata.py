"""The polyhedral C-space grouped by smooth surfaces (issue 27): a round peg in
a round bore, tessellated at several resolutions, has the same strata whatever
the tessellation (named by the surfaces' own geometry, not the meshes'
numbering), and the stratum of the peg's side against the bore's wall lies on
the C-space cylinder of radius R - r round the bore's axis (to within the
tessellation's chord), an analytic check that shares nothing with the code."""

from __future__ import annotations

import numpy as np
import pytest

import featuregraph as fg
from featuregraph.geometry.surface_strata import SurfaceMap, surface_strata

from round_parts import R_BORE, R_PEG, round_peg_world
from union_checks import manifold_samples

__all__: list = []

def _world(segments, chamfer):
    return fg.load_world(round_peg_world(segments, chamfer, start=(0.0005, 0.0, 0.035)))


def _name(surface):
    """A surface by its own geometry (rounded to 1 um), not its index."""
    if surface.kind == "plane":
        n = np.round(surface.axis, 6) + 0.0
        return ("plane", tuple(n), round(float(surface.axis @ surface.point), 6))
    if surface.kind == "cylinder":
        return ("cylinder", round(surface.radius, 6), surface.convex)
    if surface.kind == "cone":
        return ("cone", round(np.degrees(surface.half_angle), 3), surface.convex)
    return ("sphere", round(surface.radius, 6), surface.convex)


class _Flat:
    """The exact polyhedral C-space (one manifold per facet pair)."""

    def __init__(self, world):
        self.manifolds, self.adjacency = world.kind.flat_cspace(world)

    def by_id(self):
        return {m.id: m for m in self.manifolds}


def _strata(world):
    cs = _Flat(world)
    strata = surface_strata(world, cs.manifolds, cs.adjacency)
    tol = world.tol.slack
    ob = SurfaceMap.of(world.obstacles[0].vertices, world.obstacles[0].faces, tol)
    body = SurfaceMap.of(world.moving.vertices, world.moving.faces, tol)
    named = {}
    for s in strata:
        key = frozenset((frozenset(_name(ob.surfaces[k]) for k in o),
                         frozenset(_name(body.surfaces[k]) for k in b))
                        for _, o, b in s.features)
        named[key] = s
    assert len(named) == len(strata)                   # no two strata share a name
    return cs, named


def _side_in_bore(named):
    """The 2-D stratum whose every contact lies on the bore's wall and the
    peg's side (the strips' contacts also name the rims they end at)."""
    wall, side = ("cylinder", R_BORE, False), ("cylinder", R_PEG, True)
    found = [s for key, s in named.items() if s.dimension == 2 and
             all(wall in o and side in b for o, b in key)]
    assert len(found) == 1
    return found[0]


def test_the_peg_side_in_the_bore_is_one_stratum_on_the_c_cylinder():
    """24 segments (15-degree turns): the peg's side on the bore's wall is one
    stratum of 2-D faces and 1-D creases, one per strip, and every sample lies
    between the tessellation's bounds of the C-cylinder of radius R - r."""
    pytest.importorskip("manifold3d")
    n = 24
    world = _world(n, chamfer=False)
    cs, named = _strata(world)
    s = _side_in_bore(named)
    assert s.dimension == 2 and len(s.members) >= n
    by_id = cs.by_id()
    lo, hi = (R_BORE - R_PEG) * np.cos(np.pi / n), R_BORE - R_PEG
    for mid in s.members:
        P, _ = manifold_samples(by_id[mid])
        rho = np.linalg.norm(P[:, :2], axis=1)
        assert np.all(rho >= lo - 1e-9) and np.all(rho <= hi + 1e-9), mid


@pytest.mark.slow
@pytest.mark.parametrize("chamfer,resolutions", [(False, (24, 32)), (True, (32, 64)),
                                                 (True, (32, 128))])
def test_the_strata_do_not_depend_on_the_tessellation(chamfer, resolutions):
    """The same named strata, each once, at two resolutions (the polyhedral
    manifolds number 340 and 436 for the plain bore, 552 and 1064 for the
    chamfered one; at 128 segments the ring of the peg's bottom on the top
    face with its rim on the chamfer's edge came out as 8 strands)."""
    pytest.importorskip("manifold3d")
    found = [_strata(_world(n, chamfer))[1] for n in resolutions]
    assert set(found[0]) == set(found[1])     # and each once (_strata checks)
    cone = frozenset([("cone", 45.0, False)])
    rim = frozenset([("cylinder", R_PEG, True), ("plane", (0.0, 0.0, -1.0), 0.015)])
    if chamfer:                                          # the peg's rim on the chamfer
        assert frozenset([(cone, rim)]) in found[1]


def _gap(comp, X):
    """How far ``X`` is from a C-surface component, computed here."""
    if comp["type"] == "plane":
        return abs(X @ np.array(comp["normal"]) - comp["offset"])
    u = np.array(comp["axis_direction"])
    if comp["type"] == "cylinder":
        r = X - np.array(comp["axis_point"])
        return abs(np.linalg.norm(r - np.outer(r @ u, u), axis=1) - comp["radius"])
    w = X - np.array(comp["apex"])
    h = w @ u
    rho = np.linalg.norm(w - np.outer(h, u), axis=1)
    a = comp["half_angle"]
    return abs(rho * np.cos(a) - h * np.sin(a))


def _check_c_surfaces(world, n):
    """Every 2-D stratum's samples lie on its C-surface: planes exactly, round
    ones within the tessellation's chord; returns the component types seen."""
    from featuregraph.geometry.surface_strata import c_surface
    cs = _Flat(world)
    tol = world.tol.slack
    maps = [SurfaceMap.of(o.vertices, o.faces, tol) for o in world.obstacles]
    body = SurfaceMap.of(world.moving.vertices, world.moving.faces, tol)
    by_id = cs.by_id()
    chord = (R_BORE + R_PEG + 0.0125) * (1 - np.cos(np.pi / n))
    seen = {}
    for s in surface_strata(world, cs.manifolds, cs.adjacency):
        comp = c_surface(s, maps, body, world.moving.vertices, world.tol.probe)
        if s.dimension != 2 or comp is None:
            continue
        bound = 1e-9 if comp["type"] == "plane" else chord
        for mid in s.members:
            P, _ = manifold_samples(by_id[mid])
            assert np.all(_gap(comp, P) <= bound), (comp, mid)
        kind = comp["type"] + ("-" + comp["side"] if "side" in comp else "")
        seen[kind] = seen.get(kind, 0) + 1
    return seen


def test_strata_lie_on_their_c_surfaces():
    """The plain bore at 24 segments: the peg's side in the bore on the
    C-cylinder of radius R - r (its axis the bore's), its side against each of
    the block's four vertical edges on a cylinder of radius r about the edge
    (free outside), the faces on planes."""
    pytest.importorskip("manifold3d")
    seen = _check_c_surfaces(_world(24, chamfer=False), 24)
    assert seen.get("cylinder-inside") == 1 and seen.get("cylinder-outside") == 4
    assert seen.get("plane", 0) >= 5


@pytest.mark.slow
def test_the_rim_on_the_chamfer_lies_on_its_c_cone():
    """The chamfered bore at 32 segments: the peg's bottom rim on the chamfer
    is a cone of the chamfer's half-angle, its apex r / tan(alpha) up the axis."""
    pytest.importorskip("manifold3d")
    seen = _check_c_surfaces(_world(32, chamfer=True), 32)
    assert seen.get("cone-inside") == 1 and seen.get("cylinder-inside") == 1
