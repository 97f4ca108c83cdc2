"""Vectorised exact point-to-triangle distances and winding numbers for polyhedra.

Used by the spatial C-space code as its independent inside test: a sphere of
radius r centred at X penetrates the obstacles when X is inside a closed
polyhedron (winding number 1) or closer than r to one of its triangles.
"""

from __future__ import annotations

import numpy as np

__all__ = ["closest_on_triangles", "winding_numbers", "REGION_NAMES"]

#: Region codes returned by :func:`closest_on_triangles`.
REGION_NAMES = ("vertex0", "vertex1", "vertex2", "edge01", "edge02", "edge12", "face")


def closest_on_triangles(P, A, B, C):
    """Closest points of triangles ``ABC`` to points ``P`` (Ericson, Real-Time
    Collision Detection, §5.1.5), vectorised over points and triangles.

    Parameters
    ----------
    P : (N, 3) array
    A, B, C : (M, 3) arrays

    Returns
    -------
    dist : (N, M) array
        Euclidean distances.
    region : (N, M) int array
        Where the closest point lies, as an index into :data:`REGION_NAMES`.

    Examples
    --------
    >>> import numpy as np
    >>> A, B, C = np.array([[0., 0, 0]]), np.array([[1., 0, 0]]), np.array([[0., 1, 0]])
    >>> dist, region = closest_on_triangles(np.array([[0.2, 0.2, 0.5], [2., 0, 0]]), A, B, C)
    >>> np.round(dist[:, 0], 12).tolist(), [REGION_NAMES[r] for r in region[:, 0]]
    ([0.5, 1.0], ['face', 'vertex1'])
    """
    P = np.asarray(P, float)[:, None, :]
    A, B, C = (np.asarray(X, float)[None, :, :] for X in (A, B, C))
    ab, ac, ap = B - A, C - A, P - A
    d1 = np.einsum("...k,...k", ab, ap)
    d2 = np.einsum("...k,...k", ac, ap)
    bp = P - B
    d3 = np.einsum("...k,...k", ab, bp)
    d4 = np.einsum("...k,...k", ac, bp)
    cp = P - C
    d5 = np.einsum("...k,...k", ab, cp)
    d6 = np.einsum("...k,...k", ac, cp)
    va = d3 * d6 - d5 * d4
    vb = d5 * d2 - d1 * d6
    vc = d1 * d4 - d3 * d2
    shape = np.broadcast_shapes(d1.shape)
    region = np.full(shape, 6, dtype=np.int64)
    with np.errstate(divide="ignore", invalid="ignore"):
        denom = va + vb + vc
        v = vb / denom
        w = vc / denom
        closest = A + v[..., None] * ab + w[..., None] * ac
        # edge BC
        m = (va <= 0) & ((d4 - d3) >= 0) & ((d5 - d6) >= 0)
        t = (d4 - d3) / ((d4 - d3) + (d5 - d6))
        closest = np.where(m[..., None], B + t[..., None] * (C - B), closest)
        region[m] = 5
        # edge AC
        m = (vb <= 0) & (d2 >= 0) & (d6 <= 0)
        t = d2 / (d2 - d6)
        closest = np.where(m[..., None], A + t[..., None] * ac, closest)
        region[m] = 4
        # edge AB
        m = (vc <= 0) & (d1 >= 0) & (d3 <= 0)
        t = d1 / (d1 - d3)
        closest = np.where(m[..., None], A + t[..., None] * ab, closest)
        region[m] = 3
    # vertices last (they take precedence)
    m = (d6 >= 0) & (d5 <= d6)
    closest = np.where(m[..., None], np.broadcast_to(C, closest.shape), closest)
    region[m] = 2
    m = (d3 >= 0) & (d4 <= d3)
    closest = np.where(m[..., None], np.broadcast_to(B, closest.shape), closest)
    region[m] = 1
    m = (d1 <= 0) & (d2 <= 0)
    closest = np.where(m[..., None], np.broadcast_to(A, closest.shape), closest)
    region[m] = 0
    dist = np.linalg.norm(P - closest, axis=-1)
    return dist, region


def winding_numbers(P, vertices, faces):
    """Generalised winding number of a closed, outward-wound triangle mesh at ``P``.

    About 1 inside, 0 outside (Van Oosterom-Strackee solid angles).

    Examples
    --------
    >>> import numpy as np
    >>> V = np.array([[0., 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]])
    >>> F = np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]])
    >>> np.round(winding_numbers(np.array([[0.1, 0.1, 0.1], [2., 2, 2]]), V, F), 9).tolist()
    [1.0, 0.0]
    """
    P = np.asarray(P, float)
    tri = np.asarray(vertices, float)[np.asarray(faces)]
    a = tri[None, :, 0, :] - P[:, None, :]
    b = tri[None, :, 1, :] - P[:, None, :]
    c = tri[None, :, 2, :] - P[:, None, :]
    la, lb, lc = (np.linalg.norm(x, axis=-1) for x in (a, b, c))
    num = np.einsum("...k,...k", a, np.cross(b, c))
    den = (la * lb * lc + np.einsum("...k,...k", a, b) * lc
           + np.einsum("...k,...k", b, c) * la + np.einsum("...k,...k", c, a) * lb)
    omega = 2.0 * np.arctan2(num, den)
    return omega.sum(axis=1) / (4.0 * np.pi)
