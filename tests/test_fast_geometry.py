"""The C-space's sub-quadratic paths against the all-pairs computations they
replaced: the sweep that proposes overlapping candidate boxes, and the R-tree
distance to a union's boundary (shapely's distance to the whole boundary is the
reference), plus an n-gon's C-space against its analytic counts."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import shapely

from featuregraph.geometry.arrangement import _overlapping_pairs
from featuregraph.geometry.cspace import compute_cspace
from featuregraph.geometry.planar import boundary_distance
from featuregraph.geometry.world import world_from_dict
from featuregraph.worlds import bundled_world_paths


def _all_pairs(lo, hi, keep, tol):
    """The quadratic loop the arrangement ran before (pairs i < j)."""
    out = []
    for i in range(len(lo)):
        if not keep[i]:
            continue
        ok = np.all(lo[i + 1:] <= hi[i] + tol, axis=1) & \
            np.all(hi[i + 1:] >= lo[i] - tol, axis=1)
        out += [(i, int(j)) for j in np.nonzero(ok)[0] + i + 1 if keep[j]]
    return out


@pytest.mark.parametrize("seed", range(6))
def test_sweep_finds_exactly_the_overlapping_pairs(seed):
    rng = np.random.default_rng(seed)
    n = 400
    # boxes on a coarse grid, many touching exactly at tol or sharing edges
    lo = np.round(rng.uniform(0, 1, (n, 2)), 2)
    hi = lo + np.round(rng.uniform(0, 0.1, (n, 2)), 2) * (rng.random((n, 1)) > 0.2)
    keep = rng.random(n) > 0.1
    for tol in (0.0, 0.01, 1e-9):
        got = [tuple(p) for p in _overlapping_pairs(lo, hi, keep, tol).tolist()]
        assert got == _all_pairs(lo, hi, keep, tol)


def test_boundary_distance_equals_shapelys_distance_to_the_whole_boundary():
    rng = np.random.default_rng(7)
    boxes = [shapely.box(*np.sort(rng.uniform(-1, 1, 2)), *np.sort(rng.uniform(-1, 1, 2)))
             for _ in range(12)]
    region = shapely.union_all([b for b in boxes] + [shapely.Point(0.3, 0.2).buffer(0.4)])
    pts = rng.uniform(-1.5, 1.5, (3000, 2))
    want = shapely.distance(region.boundary, shapely.points(pts))
    assert np.array_equal(boundary_distance(region)(pts), want)
    assert np.all(np.isinf(boundary_distance(shapely.Polygon())(pts[:3])))


@pytest.mark.parametrize("n", [3, 7, 64, 1000])
def test_a_point_among_an_ngon_has_n_edges_and_n_vertices(n):
    doc = json.loads(bundled_world_paths()["point-hole"].read_text())
    a = 2 * math.pi * np.arange(n) / n
    doc["obstacles"] = [{"name": "ngon", "vertices": [[0.05 * math.cos(x),
                                                      0.05 * math.sin(x) - 0.05]
                                                     for x in a]}]
    doc["start"]["pose"] = [0.0, 0.02]
    cs = compute_cspace(world_from_dict(doc))
    dims = sorted(m.dimension for m in cs.manifolds)
    assert dims.count(1) == n and dims.count(0) == n and dims.count(2) == 1
