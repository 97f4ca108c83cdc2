"""The triangles near a quasi-static body, with their gaps and contact normals, compiled.

Each step of :class:`~.quasistatic.QuasiStaticSimulation` asks which obstacle
triangles lie within a band of the body and, for each, where its closest
point is (vertex, edge or face: Ericson, *Real-Time Collision Detection*,
§5.1.5, with :func:`featuregraph.geometry.mesh3d.closest_on_triangles`'
precedence of regions), the gap and the contact normal there.  A round peg's
C-obstacles put a few hundred triangles within reach; numpy's fixed cost per
call was most of a step.
"""

from __future__ import annotations

import math

import numpy as np

from .jit import compiled

__all__ = ["near_triangles", "near_features"]


@compiled
def _closest(px, py, pz, a, b, c):
    """Closest point of triangle ``abc`` to ``p`` and its region (0-2 vertex,
    3 edge ab, 4 edge ac, 5 edge bc, 6 face)."""
    abx, aby, abz = b[0] - a[0], b[1] - a[1], b[2] - a[2]
    acx, acy, acz = c[0] - a[0], c[1] - a[1], c[2] - a[2]
    apx, apy, apz = px - a[0], py - a[1], pz - a[2]
    d1 = abx * apx + aby * apy + abz * apz
    d2 = acx * apx + acy * apy + acz * apz
    if d1 <= 0 and d2 <= 0:
        return a[0], a[1], a[2], 0
    bpx, bpy, bpz = px - b[0], py - b[1], pz - b[2]
    d3 = abx * bpx + aby * bpy + abz * bpz
    d4 = acx * bpx + acy * bpy + acz * bpz
    if d3 >= 0 and d4 <= d3:
        return b[0], b[1], b[2], 1
    cpx, cpy, cpz = px - c[0], py - c[1], pz - c[2]
    d5 = abx * cpx + aby * cpy + abz * cpz
    d6 = acx * cpx + acy * cpy + acz * cpz
    if d6 >= 0 and d5 <= d6:
        return c[0], c[1], c[2], 2
    vc = d1 * d4 - d3 * d2
    if vc <= 0 and d1 >= 0 and d3 <= 0:
        t = d1 / (d1 - d3)
        return a[0] + t * abx, a[1] + t * aby, a[2] + t * abz, 3
    vb = d5 * d2 - d1 * d6
    if vb <= 0 and d2 >= 0 and d6 <= 0:
        t = d2 / (d2 - d6)
        return a[0] + t * acx, a[1] + t * acy, a[2] + t * acz, 4
    va = d3 * d6 - d5 * d4
    if va <= 0 and (d4 - d3) >= 0 and (d5 - d6) >= 0:
        t = (d4 - d3) / ((d4 - d3) + (d5 - d6))
        return (b[0] + t * (c[0] - b[0]), b[1] + t * (c[1] - b[1]),
                b[2] + t * (c[2] - b[2]), 5)
    denom = va + vb + vc
    v, w = vb / denom, vc / denom
    return (a[0] + v * abx + w * acx, a[1] + v * aby + w * acy,
            a[2] + v * abz + w * acz, 6)


@compiled
def _near(x, A, B, C, tri_normal, sel, r, band, touch):
    m = sel.shape[0]
    keep = np.empty(m, np.int64)
    region = np.empty(m, np.int64)
    gap = np.empty(m)
    normal = np.empty((m, 3))
    gmin = math.inf
    k = 0
    for j in range(m):
        t = sel[j]
        qx, qy, qz, reg = _closest(x[0], x[1], x[2], A[t], B[t], C[t])
        ex, ey, ez = x[0] - qx, x[1] - qy, x[2] - qz
        d = math.sqrt(ex * ex + ey * ey + ez * ez)
        g = d - r
        gmin = min(gmin, g)
        if g >= band:
            continue
        keep[k], region[k], gap[k] = t, reg, g
        if d <= touch:                          # on the triangle: its own normal
            normal[k, 0], normal[k, 1], normal[k, 2] = (tri_normal[t, 0], tri_normal[t, 1],
                                                        tri_normal[t, 2])
        elif reg == 6:                          # the face's normal, on the body's side
            s = 1.0 if (ex * tri_normal[t, 0] + ey * tri_normal[t, 1] +
                        ez * tri_normal[t, 2]) >= 0 else -1.0
            normal[k, 0], normal[k, 1], normal[k, 2] = (s * tri_normal[t, 0],
                                                        s * tri_normal[t, 1],
                                                        s * tri_normal[t, 2])
        else:                                   # from the closest point
            normal[k, 0], normal[k, 1], normal[k, 2] = ex / d, ey / d, ez / d
        k += 1
    return keep[:k], region[:k], gap[:k], normal[:k], gmin


def near_triangles(x, A, B, C, tri_normal, sel, r, band, touch):
    """The triangles among ``sel`` whose gap to a sphere at ``x`` is under ``band``.

    Parameters
    ----------
    x : (3,) array
        The sphere's centre.
    A, B, C : (M, 3) arrays
        Every triangle's corners.
    tri_normal : (M, 3) array
        Their unit normals.
    sel : (m,) int array
        The triangles to look at.
    r : float
        The sphere's radius (0 for a point).
    band : float
        Gaps at least this are left out.
    touch : float
        Closer than this the body is on the triangle and the normal is the
        triangle's own (the direction to the closest point is noise there).

    Returns
    -------
    triangles : (k,) int array
        The near triangles, in ``sel``'s order.
    region : (k,) int array
        Where each one's closest point is
        (:data:`featuregraph.geometry.mesh3d.REGION_NAMES`).
    gap : (k,) array
        Distance less ``r``.
    normal : (k, 3) array
        The unit contact normal, pointing to the body.
    gap_min : float
        The smallest gap over all of ``sel`` (``inf`` when it is empty).

    Examples
    --------
    A point 1 above the middle of a triangle and 0.5 beside its far vertex:

    >>> A, B, C = np.array([[0., 0, 0]]), np.array([[1., 0, 0]]), np.array([[0., 1, 0]])
    >>> n = np.array([[0., 0, 1]])
    >>> near_triangles(np.array([0.2, 0.2, 1.0]), A, B, C, n, np.array([0]), 0.0, 2.0, 1e-12)
    (array([0]), array([6]), array([1.]), array([[0., 0., 1.]]), 1.0)
    >>> near_triangles(np.array([1.5, 0.0, 0.0]), A, B, C, n, np.array([0]), 0.0, 2.0, 1e-12)[1:4]
    (array([1]), array([0.5]), array([[1., 0., 0.]]))
    """
    return _near(np.ascontiguousarray(x, float), A, B, C, tri_normal,
                 np.ascontiguousarray(sel, np.int64), float(r), float(band), float(touch))


@compiled
def _nearest_per_feature(tris, region, gap, normal, feature_ids):
    fid = np.empty(tris.shape[0], np.int64)
    for j in range(tris.shape[0]):
        fid[j] = feature_ids[tris[j], region[j]]
    order = np.argsort(fid, kind="mergesort")      # stable: ties keep the triangles' order
    out_f = np.empty(tris.shape[0], np.int64)
    out_j = np.empty(tris.shape[0], np.int64)
    k = -1
    for j in order:
        if k < 0 or out_f[k] != fid[j]:
            k += 1
            out_f[k], out_j[k] = fid[j], j
        elif gap[j] < gap[out_j[k]]:
            out_j[k] = j
    out_f, out_j = out_f[:k + 1], out_j[:k + 1]
    return out_f, gap[out_j], normal[out_j]


def near_features(x, A, B, C, tri_normal, sel, r, band, touch, feature_ids):
    """The features near a sphere: :func:`near_triangles`, one per feature.

    Parameters
    ----------
    x, A, B, C, tri_normal, sel, r, band, touch
        As for :func:`near_triangles`.
    feature_ids : (M, 7) int array
        The feature of each triangle's regions, numbered in the order of the
        features' keys (:meth:`~featuregraph.geometry.spatial.SpatialFeatures.feature_table`).

    Returns
    -------
    features : (k,) int array
        The near features, ascending.
    gap : (k,) array
        Each one's smallest gap (its first triangle of that gap).
    normal : (k, 3) array
        The contact normal at that triangle.
    gap_min : float
        The smallest gap over all of ``sel``.

    Examples
    --------
    Two triangles of one face (feature 0) under a point: one feature.

    >>> A = np.array([[0., 0, 0], [1., 1, 0]]); B = np.array([[1., 0, 0], [0., 1, 0]])
    >>> C = np.array([[0., 1, 0], [1., 0, 0]]); n = np.array([[0., 0, 1], [0., 0, 1]])
    >>> ids = np.zeros((2, 7), np.int64)
    >>> near_features(np.array([0.5, 0.5, 1.0]), A, B, C, n, np.array([0, 1]), 0.0, 2.0,
    ...               1e-12, ids)
    (array([0]), array([1.]), array([[0., 0., 1.]]), 1.0)
    """
    tris, region, gap, normal, gap_min = near_triangles(x, A, B, C, tri_normal, sel, r, band,
                                                        touch)
    f, g, n = _nearest_per_feature(tris, region, gap, normal, feature_ids)
    return f, g, n, gap_min
