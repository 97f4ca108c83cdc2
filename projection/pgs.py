"""Projected Gauss-Seidel on a quasi-static step's contact forces, compiled.

One step of the spatial generalized damper (thesis eq. 4.36, with the contact
and Coulomb conditions of eq. 4.46) solves for the contact forces of every
active contact; :class:`~.quasistatic.QuasiStaticSimulation` hands the
contacts here as arrays.  The sweep is sequential (each row sees the velocity
the rows before it left), so it stays a loop, compiled with numba: a round peg
in its bore has some 60 contacts of its C-obstacles' faces within reach, and
the sweeps cost 8 ms a step in Python, 0.1 ms compiled.
"""

from __future__ import annotations

import math

import numpy as np

from .jit import compiled

__all__ = ["pgs_velocity", "tangent_basis"]


@compiled
def _basis(nx, ny, nz):
    """Two unit tangents orthogonal to the unit normal ``(nx, ny, nz)``, as the
    rows ``(t1, t2)`` (t1 = n x e1, or n x e2 when n is near e1)."""
    if abs(nx) < 0.9:
        t1x, t1y, t1z = 0.0, nz, -ny
    else:
        t1x, t1y, t1z = -nz, 0.0, nx
    s = math.sqrt(t1x * t1x + t1y * t1y + t1z * t1z)
    a, b, c = t1x / s, t1y / s, t1z / s
    return a, b, c, ny * c - nz * b, nz * a - nx * c, nx * b - ny * a


def tangent_basis(n):
    """Two unit tangents orthogonal to the unit normal ``n``, as columns (3, 2).

    Examples
    --------
    >>> T = tangent_basis(np.array([0.0, 0.0, 1.0]))
    >>> T.T @ T, T.T @ [0.0, 0.0, 1.0]
    (array([[1., 0.],
           [0., 1.]]), array([0., 0.]))
    """
    a, b, c, d, e, f = _basis(float(n[0]), float(n[1]), float(n[2]))
    return np.array([[a, d], [b, e], [c, f]])


@compiled
def _pgs(v_d, w, normals, approach, warm_n, warm_t, mu, stop, iterations):
    k = normals.shape[0]
    T = np.empty((k, 2, 3))
    Minv = np.empty((k, 2, 2))
    wn = np.empty(k)
    ln = warm_n.copy()
    lt = np.empty((k, 2))
    v = v_d.copy()
    for i in range(k):
        nx, ny, nz = normals[i, 0], normals[i, 1], normals[i, 2]
        a, b, c, d, e, f = _basis(nx, ny, nz)
        T[i, 0, 0], T[i, 0, 1], T[i, 0, 2] = a, b, c
        T[i, 1, 0], T[i, 1, 1], T[i, 1, 2] = d, e, f
        lt[i, 0] = a * warm_t[i, 0] + b * warm_t[i, 1] + c * warm_t[i, 2]
        lt[i, 1] = d * warm_t[i, 0] + e * warm_t[i, 1] + f * warm_t[i, 2]
        wn[i] = nx * w[0] * nx + ny * w[1] * ny + nz * w[2] * nz
        m00 = a * w[0] * a + b * w[1] * b + c * w[2] * c
        m01 = a * w[0] * d + b * w[1] * e + c * w[2] * f
        m11 = d * w[0] * d + e * w[1] * e + f * w[2] * f
        det = m00 * m11 - m01 * m01
        Minv[i, 0, 0], Minv[i, 0, 1] = m11 / det, -m01 / det
        Minv[i, 1, 0], Minv[i, 1, 1] = -m01 / det, m00 / det
        for j in range(3):
            v[j] += w[j] * (normals[i, j] * ln[i] + T[i, 0, j] * lt[i, 0] + T[i, 1, j] * lt[i, 1])
    for _ in range(iterations):
        change = 0.0
        for i in range(k):
            vn = normals[i, 0] * v[0] + normals[i, 1] * v[1] + normals[i, 2] * v[2]
            new = max(0.0, ln[i] - (vn + approach[i]) / wn[i])
            if new != ln[i]:
                for j in range(3):
                    v[j] += w[j] * normals[i, j] * (new - ln[i])
                change = max(change, abs(new - ln[i]))
                ln[i] = new
            if mu > 0:
                s0 = T[i, 0, 0] * v[0] + T[i, 0, 1] * v[1] + T[i, 0, 2] * v[2]
                s1 = T[i, 1, 0] * v[0] + T[i, 1, 1] * v[1] + T[i, 1, 2] * v[2]
                u0 = lt[i, 0] - (Minv[i, 0, 0] * s0 + Minv[i, 0, 1] * s1)
                u1 = lt[i, 1] - (Minv[i, 1, 0] * s0 + Minv[i, 1, 1] * s1)
                lim = mu * ln[i]
                mag = math.sqrt(u0 * u0 + u1 * u1)
                if mag > lim:
                    f = lim / mag if mag > 0 else 0.0
                    u0, u1 = u0 * f, u1 * f
                d0, d1 = u0 - lt[i, 0], u1 - lt[i, 1]
                if d0 != 0.0 or d1 != 0.0:
                    for j in range(3):
                        v[j] += w[j] * (T[i, 0, j] * d0 + T[i, 1, j] * d1)
                    change = max(change, max(abs(d0), abs(d1)))
                    lt[i, 0], lt[i, 1] = u0, u1
        if change <= stop:
            break
    out_t = np.empty((k, 3))
    for i in range(k):
        for j in range(3):
            out_t[i, j] = T[i, 0, j] * lt[i, 0] + T[i, 1, j] * lt[i, 1]
    return v, ln, out_t


def pgs_velocity(v_d, w, normals, approach, warm_n, warm_t, mu, stop, iterations):
    """The step's velocity and contact forces by projected Gauss-Seidel.

    Each contact ``i`` has a unit normal ``n_i`` and may be approached at most
    ``approach_i`` (``n_i . v >= -approach_i``); its normal force is
    ``lambda_i >= 0`` and its friction ``t_i`` (tangent to ``n_i``) has
    ``|t_i| <= mu lambda_i`` (eq. 4.46).  The velocity is
    ``v = v_d + w (sum_i n_i lambda_i + t_i)`` (eq. 4.36 with ``w = 1 / B``).

    Parameters
    ----------
    v_d : (3,) array
        The free velocity ``F / B``.
    w : (3,) array
        The damper's inverse (``1 / B`` per axis).
    normals : (k, 3) array
    approach : (k,) array
        ``(gap_i - rest_gap) / dt``.
    warm_n, warm_t : (k,) and (k, 3) arrays
        The previous step's forces (warm start; ``warm_t`` in world axes).
    mu : float
    stop : float
        The largest change of a sweep at which the sweeps stop.
    iterations : int
        The most sweeps.

    Returns
    -------
    v : (3,) array
    lambda_n : (k,) array
    friction : (k, 3) array
        Each contact's friction force, in world axes.

    Examples
    --------
    A body pushed down and sideways onto a floor, friction 0.5: the floor
    takes the push (``lambda = 1``) and friction takes 0.5 N of the 1 N side
    push, so the body slides at 0.5 m/s.

    >>> v, ln, ft = pgs_velocity(np.array([1.0, 0.0, -1.0]), np.ones(3),
    ...                          np.array([[0.0, 0.0, 1.0]]), np.zeros(1), np.zeros(1),
    ...                          np.zeros((1, 3)), 0.5, 1e-12, 200)
    >>> v.round(12) + 0.0, ln.round(12), ft.round(12) + 0.0
    (array([0.5, 0. , 0. ]), array([1.]), array([[-0.5,  0. ,  0. ]]))
    """
    return _pgs(np.ascontiguousarray(v_d, float), np.ascontiguousarray(w, float),
                np.ascontiguousarray(normals, float).reshape(-1, 3),
                np.ascontiguousarray(approach, float), np.ascontiguousarray(warm_n, float),
                np.ascontiguousarray(warm_t, float).reshape(-1, 3), float(mu), float(stop),
                int(iterations))
