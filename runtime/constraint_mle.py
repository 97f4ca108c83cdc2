"""Maximum-likelihood constraint frames from blocks of position and force samples
(thesis §8.1.1, eq. 8.13-8.24) and the degree-of-constraint test (§8.2).

In scaled units (each measurement divided by its noise level) a rigid
Cartesian constraint with ``k`` normals ``N`` (and the tangent complement ``T``,
``[N, T]`` a rotation: the reciprocity constraint, eq. 8.24) makes the
positions' spread along ``N`` and the forces' spread along ``T`` pure noise.
With the block's scatter matrix ``I`` (eq. 8.19; positions centred) and the projection
``P = blockdiag(N, T)`` (eq. 8.21), the residual covariance is
``V = P^T I P`` (eq. 8.23) and the log-likelihood at its optimum is

    l_k = -n/2 (log det V + d)                                   (eq. 8.18, 8.22)

maximised over rotations.  Every hypothesis has ``d`` residual directions, so
``l_k`` compares numbers of constraints directly: the degree of constraint is
the ``k`` with the largest ``l_k`` (§8.2).  Friction is removed as eq. 8.29
does, but in the frame being scored (:func:`block_log_likelihood`): with a
noisy velocity the raw filter strips part of the normal push too.

The optimum over rotations is found as the thesis did: an initial rotation from
the eigenvectors of the position scatter (the ``k`` least-spread directions are
the normals), then a derivative-free search (Powell) over a rotation vector
applied to it (eq. 8.28); in the plane a one-angle search.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import optimize
from scipy.spatial.transform import Rotation

from featuregraph.geometry.errors import ParameterValueError

from .estimators import _complement

__all__ = ["friction_compensate", "scatter_matrix", "frame_log_likelihood",
           "block_log_likelihood", "estimate_frame", "frame_prior_rate", "alignment_deviation",
           "degree_of_constraint", "frame_angle_error"]


def friction_compensate(force, velocity, min_speed=0.0):
    """Eq. 8.29: remove each force's component along its velocity."""
    F = np.asarray(force, float).copy()
    V = np.asarray(velocity, float)
    s = np.linalg.norm(V, axis=1)
    ok = s > min_speed
    u = V[ok] / s[ok, None]
    F[ok] -= np.einsum("ij,ij->i", F[ok], u)[:, None] * u
    return F


def _scatter(X, W, sigma_x, sigma_w):
    """Eq. 8.19 with ``p0``: the positions' mean (the constraint's offset is
    unknown); a calibrated, zeroed force sensor needs none (§8.1.1), and keeping
    the forces' mean keeps the normal push, the strongest evidence of the frame."""
    X = np.asarray(X, float)
    Y = np.hstack([(X - X.mean(axis=0)) / sigma_x, np.asarray(W, float) / sigma_w])
    return Y.T @ Y / len(Y)


def scatter_matrix(X, W, sigma_x, sigma_w, velocity=None, friction=True):
    """The block's scaled scatter matrix (eq. 8.19) after friction compensation.

    The compensated component is no measurement any more: it is given the noise
    level (unit variance in scaled units) instead of an exact zero, which would
    reward every frame with a force residual along the motion.
    """
    X = np.asarray(X, float)
    W = np.asarray(W, float)
    n, d = X.shape
    if friction:
        if velocity is None:
            velocity = np.gradient(X, axis=0) if n > 1 else np.zeros_like(X)
        W = friction_compensate(W, velocity, min_speed=1e-300)
    I = _scatter(X, W, sigma_x, sigma_w)
    if friction:
        V = np.asarray(velocity, float)
        s = np.linalg.norm(V, axis=1)
        ok = s > 0
        if ok.any():
            U = V[ok] / s[ok, None]
            I[d:, d:] += U.T @ U / n
    return I


def block_log_likelihood(Xs, Ws, Vs, R, k, friction=True):
    """``l / n`` of a scaled block for the frame ``R = [N, T]`` with ``k`` normals.

    With ``friction``, Coulomb friction is taken out in the frame being scored:
    it lies in the tangent space and opposes the *tangential* velocity, so each
    force's tangent coordinates lose their component along ``T^T v`` (eq. 8.29
    applied in the hypothesised frame - the raw filter would also strip part
    of the normal push along the noise in ``v``); the removed direction counts at
    the noise level (unit variance).

    Parameters
    ----------
    Xs, Ws : (n, d) arrays
        Centred scaled positions and scaled forces.
    Vs : (n, d) array or None
        Velocities (any scale).
    """
    n, d = Xs.shape
    N, T = R[:, :k], R[:, k:]
    rx = Xs @ N
    wt = Ws @ T
    extra = np.zeros((d - k, d - k))
    if friction and d - k > 0 and Vs is not None:
        vt = Vs @ T
        s = np.linalg.norm(vt, axis=1)
        ok = s > 0
        U = np.zeros_like(vt)
        U[ok] = vt[ok] / s[ok, None]
        wt = wt - np.einsum("ij,ij->i", wt, U)[:, None] * U
        extra = U.T @ U / n
    Z = np.hstack([rx, wt])
    Vmat = Z.T @ Z / n
    Vmat[k:, k:] += extra
    sign, logdet = np.linalg.slogdet(Vmat)
    if sign <= 0:
        return -math.inf
    return -0.5 * (logdet + d)


def frame_log_likelihood(I, R, k):
    """``l / n`` for the frame ``R = [N, T]`` (columns) with ``k`` normals."""
    d = R.shape[0]
    N, T = R[:, :k], R[:, k:]
    P = np.zeros((2 * d, d))
    P[:d, :k] = N
    P[d:, k:] = T
    V = P.T @ I @ P
    sign, logdet = np.linalg.slogdet(V)
    if sign <= 0:
        return -math.inf
    return -0.5 * (logdet + d)


def frame_prior_rate(prior_angle_deg):
    """``a`` of eq. 8.70 from the prior standard deviation of the frame's alignment
    error: ``a = 2/3 / (1 - cos(dtheta))``."""
    return (2.0 / 3.0) / (1.0 - math.cos(math.radians(prior_angle_deg)))


def alignment_deviation(R, k, N_nominal):
    """Eq. 8.69: ``d - sum svd(P^T P_N)``, the misalignment of the frame ``R``
    (``k`` normals) from the nominal normals (0 when aligned, up to ``d``)."""
    d = R.shape[0]
    Nn = np.asarray(N_nominal, float).reshape(d, k)
    Tn = _complement(Nn, d)
    P = np.zeros((2 * d, d))
    P[:d, :k], P[d:, k:] = R[:, :k], R[:, k:]
    PN = np.zeros((2 * d, d))
    PN[:d, :k], PN[d:, k:] = Nn, Tn
    return float(d - np.sum(np.linalg.svd(P.T @ PN, compute_uv=False)))


def estimate_frame(X, W, k, sigma_x, sigma_w, velocity=None, friction=True,
                   nominal=None, prior_angle_deg=15.0):
    """The maximum-likelihood frame of a block with ``k`` constraints.

    Parameters
    ----------
    X, W : (n, d) arrays
        Positions and forces.
    k : int
        Number of constraints, 0..d.
    sigma_x, sigma_w : float
        Noise levels (the scale of eq. 8.10-8.11).
    velocity : (n, d) array, optional
        For friction compensation (eq. 8.29); default: central differences of ``X``.
    friction : bool
        Apply the compensation.
    nominal : (d, k) array, optional
        The nominal normals: adds the frame prior of eq. 8.70, ``log a - a alpha``
        with the alignment deviation ``alpha`` of eq. 8.69.
    prior_angle_deg : float
        The prior's standard deviation of the alignment error (the thesis: 15).

    Returns
    -------
    normals : (d, k) array
    log_likelihood : float
        ``l_k`` of the block (eq. 8.22).
    """
    X = np.asarray(X, float)
    n, d = X.shape
    if not 0 <= k <= d:
        raise ParameterValueError(f"estimate_frame: k must be in 0..{d}")
    if velocity is None:
        velocity = np.gradient(X, axis=0) if n > 1 else np.zeros_like(X)
    Xs = (X - X.mean(axis=0)) / sigma_x
    Ws = np.asarray(W, float) / sigma_w
    Vs = np.asarray(velocity, float) if friction else None

    a = frame_prior_rate(prior_angle_deg) if nominal is not None else None

    def score(R):
        val = block_log_likelihood(Xs, Ws, Vs, R, k, friction)
        if a is not None:
            val += (math.log(a) - a * alignment_deviation(R, k, nominal)) / n
        return val

    if k in (0, d):
        R = np.eye(d)
        return R[:, :k], n * score(R)
    if nominal is not None:
        # start from the nominal frame (and the data's own guess below)
        Nn = np.asarray(nominal, float).reshape(d, k)
        R0n = np.column_stack([Nn, _complement(Nn, d)])
        if np.linalg.det(R0n) < 0:
            R0n[:, -1] *= -1
    # initial guess: normals = least-spread position directions (eq. 8.28's R_initial)
    w, E = np.linalg.eigh(Xs.T @ Xs)
    R0 = E                       # ascending: the first k columns are the normals
    if np.linalg.det(R0) < 0:
        R0 = R0.copy()
        R0[:, -1] *= -1
    if d == 2:
        def cost(a):
            c, s = math.cos(a), math.sin(a)
            return -score(R0 @ np.array([[c, -s], [s, c]]))
        grid = np.linspace(-math.pi / 2, math.pi / 2, 73)
        a0 = grid[int(np.argmin([cost(a) for a in grid]))]
        res = optimize.minimize_scalar(cost, bounds=(a0 - 0.05, a0 + 0.05), method="bounded",
                                       options={"xatol": 1e-10})
        c, s = math.cos(res.x), math.sin(res.x)
        R = R0 @ np.array([[c, -s], [s, c]])
        return R[:, :k], -n * res.fun

    best, bestR0 = None, None
    for base in ([R0] if nominal is None else [R0, R0n]):
        def cost3(r, base=base):
            return -score(base @ Rotation.from_rotvec(r).as_matrix())
        res = optimize.minimize(cost3, np.zeros(3), method="Powell",
                                options={"xtol": 1e-8, "ftol": 1e-12, "maxiter": 4000})
        if best is None or res.fun < best.fun:
            best, bestR0 = res, base
    R = bestR0 @ Rotation.from_rotvec(best.x).as_matrix()
    return R[:, :k], -n * best.fun


def degree_of_constraint(X, W, sigma_x, sigma_w, velocity=None, friction=True):
    """§8.2: the number of constraints whose best frame explains the block best.

    Returns
    -------
    k : int
    scores : list of float
        ``l_k`` for k = 0..d.
    """
    d = np.asarray(X).shape[1]
    scores = [estimate_frame(X, W, k, sigma_x, sigma_w, velocity, friction)[1]
              for k in range(d + 1)]
    return int(np.argmax(scores)), scores


def frame_angle_error(N_est, N_true):
    """Misalignment of two k-frames in degrees: from the smallest singular value
    of ``N_est^T N_true`` (the direction cosines, §8.1.1.2)."""
    N_est = np.asarray(N_est, float)
    N_true = np.asarray(N_true, float)
    if N_est.shape[1] == 0:
        return 0.0
    s = np.linalg.svd(N_est.T @ N_true, compute_uv=False)
    return math.degrees(math.acos(min(1.0, float(s.min()))))
