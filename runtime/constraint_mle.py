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

from featuregraph.geometry.constraints import type_b_cotangent
from featuregraph.geometry.errors import ParameterValueError
from featuregraph.geometry.observability import PUSH_SIGMAS

from .components import complement as _complement

__all__ = ["friction_compensate", "scatter_matrix", "frame_log_likelihood",
           "block_log_likelihood", "estimate_frame", "frame_prior_rate", "alignment_deviation",
           "degree_of_constraint", "frame_angle_error", "type_b_cotangent",
           "bb_tangent", "estimate_type_b", "estimate_bb_tableau"]


def friction_compensate(force, velocity, min_speed=0.0):
    """Eq. 8.29: remove each force's component along its velocity.

    Examples
    --------
    >>> import numpy as np
    >>> friction_compensate(np.array([[1.0, 1.0, 0.0]]), np.array([[1.0, 0.0, 0.0]])).tolist()
    [[0.0, 1.0, 0.0]]
    """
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

    Examples
    --------
    >>> import numpy as np
    >>> from featuregraph.projection.sensing import constraint_block
    >>> b = constraint_block(np.random.default_rng(0), 1, n=200, friction=0.0,
    ...                      frame=np.eye(3))                     # on the plane x = 0
    >>> X, W = b["position"], b["force"]
    >>> scatter_matrix(X, W, 1e-5, 0.0026, friction=False).shape     # positions and forces
    (6, 6)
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


def block_log_likelihood(Xs, Ws, Vs, R, k, friction=True, min_speed=0.0):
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
    min_speed : float
        Samples whose tangential speed is at most this (in the units of ``Vs``)
        are not compensated: at rest static friction has no direction, and a
        measured velocity's noise would pick one at random (the observer's
        ``friction_speed`` gate).

    Examples
    --------
    >>> import numpy as np
    >>> from featuregraph.projection.sensing import constraint_block
    >>> b = constraint_block(np.random.default_rng(0), 1, n=200, friction=0.0,
    ...                      frame=np.eye(3))                     # on the plane x = 0
    >>> X, W = b["position"], b["force"]
    >>> Xs, Ws = (X - X.mean(0)) / 1e-5, W / 0.0026
    >>> up, side = np.eye(3), np.eye(3)[:, [1, 2, 0]]
    >>> bool(block_log_likelihood(Xs, Ws, None, up, 1, friction=False) >
    ...      block_log_likelihood(Xs, Ws, None, side, 1, friction=False))
    True
    """
    n, d = Xs.shape
    N, T = R[:, :k], R[:, k:]
    rx = Xs @ N
    wt = Ws @ T
    extra = np.zeros((d - k, d - k))
    if friction and d - k > 0 and Vs is not None:
        vt = Vs @ T
        s = np.linalg.norm(vt, axis=1)
        ok = s > max(float(min_speed), 0.0)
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
    """``l / n`` for the frame ``R = [N, T]`` (columns) with ``k`` normals.

    Examples
    --------
    >>> import numpy as np
    >>> from featuregraph.projection.sensing import constraint_block
    >>> b = constraint_block(np.random.default_rng(0), 1, n=200, friction=0.0,
    ...                      frame=np.eye(3))                     # on the plane x = 0
    >>> X, W = b["position"], b["force"]
    >>> I = scatter_matrix(X, W, 1e-5, 0.0026, friction=False)
    >>> up, side = np.eye(3), np.eye(3)[:, [1, 2, 0]]
    >>> bool(frame_log_likelihood(I, up, 1) > frame_log_likelihood(I, side, 1))
    True
    """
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
    error: ``a = 2/3 / (1 - cos(dtheta))``.

    Examples
    --------
    >>> round(frame_prior_rate(15.0), 3)
    19.565
    """
    return (2.0 / 3.0) / (1.0 - math.cos(math.radians(prior_angle_deg)))


def alignment_deviation(R, k, N_nominal):
    """Eq. 8.69: ``d - sum svd(P^T P_N)``, the misalignment of the frame ``R``
    (``k`` normals) from the nominal normals (0 when aligned, up to ``d``).

    Examples
    --------
    >>> import numpy as np
    >>> alignment_deviation(np.eye(3), 1, np.array([[1.0], [0.0], [0.0]]))     # aligned
    0.0
    """
    d = R.shape[0]
    Nn = np.asarray(N_nominal, float).reshape(d, k)
    Tn = _complement(Nn, d)
    P = np.zeros((2 * d, d))
    P[:d, :k], P[d:, k:] = R[:, :k], R[:, k:]
    PN = np.zeros((2 * d, d))
    PN[:d, :k], PN[d:, k:] = Nn, Tn
    return float(d - np.sum(np.linalg.svd(P.T @ PN, compute_uv=False)))


def estimate_frame(X, W, k, sigma_x, sigma_w, velocity=None, friction=True,
                   nominal=None, prior_angle_deg=15.0, centre=True, min_speed=0.0):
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
    centre : bool
        Subtract the block's mean motion (positions: the constraint's offset is
        unknown).  For velocity-based estimation (Table 8.5: ``X`` holds
        velocities, ``sigma_x`` their noise) pass ``False``: a calibrated velocity
        has zero mean along the normals (§8.1.1).
    min_speed : float
        Friction compensation only above this tangential speed
        (:func:`block_log_likelihood`).

    Returns
    -------
    normals : (d, k) array
    log_likelihood : float
        ``l_k`` of the block (eq. 8.22).

    Examples
    --------
    >>> import numpy as np
    >>> from featuregraph.projection.sensing import constraint_block
    >>> b = constraint_block(np.random.default_rng(0), 1, n=200, friction=0.0,
    ...                      frame=np.eye(3))                     # on the plane x = 0
    >>> X, W = b["position"], b["force"]
    >>> N, ll = estimate_frame(X, W, 1, 1e-5, 0.0026, friction=False)
    >>> np.round(np.abs(N.ravel()), 2).tolist()
    [1.0, 0.0, 0.0]
    """
    X = np.asarray(X, float)
    n, d = X.shape
    if not 0 <= k <= d:
        raise ParameterValueError(f"estimate_frame: k must be in 0..{d}")
    if velocity is None:
        velocity = np.gradient(X, axis=0) if n > 1 else np.zeros_like(X)
    Xs = ((X - X.mean(axis=0)) if centre else X) / sigma_x
    Ws = np.asarray(W, float) / sigma_w
    Vs = np.asarray(velocity, float) if friction else None

    a = frame_prior_rate(prior_angle_deg) if nominal is not None else None

    def score(R):
        val = block_log_likelihood(Xs, Ws, Vs, R, k, friction, min_speed)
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


def degree_of_constraint(X, W, sigma_x, sigma_w, velocity=None, friction=True,
                         min_speed=0.0, min_push=PUSH_SIGMAS):
    """§8.2: the number of constraints whose best frame explains the block best.

    A hypothesis with ``k >= 1`` constraints is admissible only if the block's
    mean force in its normal space is at least ``min_push`` force sigmas: a
    contact pushes (its normal force is positive).  Without the rule a smooth
    free-space path, planar within the noise over 25 samples, reads as an
    unloaded constraint (the k = 0 row of the §8.2 table: 0.93 -> 1.00).

    Returns
    -------
    k : int
    scores : list of float
        ``l_k`` for k = 0..d.

    Examples
    --------
    >>> import numpy as np
    >>> from featuregraph.projection.sensing import constraint_block
    >>> b = constraint_block(np.random.default_rng(0), 1, n=200, friction=0.0,
    ...                      frame=np.eye(3))                     # on the plane x = 0
    >>> X, W = b["position"], b["force"]
    >>> k, lls = degree_of_constraint(X, W, 1e-5, 0.0026, friction=False)
    >>> k, len(lls)
    (1, 4)
    """
    d = np.asarray(X).shape[1]
    mean_force = np.asarray(W, float).mean(axis=0) / sigma_w
    scores, admissible = [], []
    for k in range(d + 1):
        N, ll = estimate_frame(X, W, k, sigma_x, sigma_w, velocity, friction,
                               min_speed=min_speed)
        scores.append(ll)
        admissible.append(k == 0 or np.linalg.norm(mean_force @ N) >= min_push)
    best = max((k for k in range(d + 1) if admissible[k]), key=scores.__getitem__)
    return int(best), scores


def frame_angle_error(N_est, N_true):
    """Misalignment of two k-frames in degrees: from the smallest singular value
    of ``N_est^T N_true`` (the direction cosines, §8.1.1.2).

    Examples
    --------
    >>> import numpy as np
    >>> tilted = np.array([[np.sin(0.01)], [0.0], [np.cos(0.01)]])
    >>> round(frame_angle_error(tilted, np.array([[0.0], [0.0], [1.0]])), 4)     # 0.01 rad
    0.573
    """
    N_est = np.asarray(N_est, float)
    N_true = np.asarray(N_true, float)
    if N_est.shape[1] == 0:
        return 0.0
    s = np.linalg.svd(N_est.T @ N_true, compute_uv=False)
    return math.degrees(math.acos(min(1.0, float(s.min()))))


# ------------------------------------------------------------ planar polygons (§8.1.2-8.1.3)
_XM = np.array([[0.0, -1.0], [1.0, 0.0]])


def _rot(theta):
    c, s_ = math.cos(theta), math.sin(theta)
    return np.array([[c, -s_], [s_, c]])


def bb_tangent(contacts, theta):
    """Eq. 8.49-8.50: the tangent of two type B contacts ``[(phi, p), (phi2, q)]``,
    ``J(x) = Y_n(x) x Y_m(x)`` (depends on theta only).

    Examples
    --------
    >>> import numpy as np
    >>> J = bb_tangent([(0.3, np.array([0.01, 0.02])), (1.5, np.array([-0.01, 0.0]))], 0.1)
    >>> np.round(J, 4).tolist()
    [0.0147, 0.0082, 0.932]
    """
    (f1, p1), (f2, p2) = contacts
    return np.cross(type_b_cotangent(f1, p1, theta), type_b_cotangent(f2, p2, theta))


def estimate_type_b(theta, twist, wrench, sigma_twist, sigma_wrench):
    """One type B contact from poses, twists and wrenches: the trace criterion
    (eq. 8.25, 8.60) ``sum (Y.t)^2 / s_t^2 + sum ((J1.w)^2 + (J2.w)^2) / s_w^2`` with
    the tangents ``J1 = [Xn; 0]``, ``J2 = [R X^T p; 1]`` of eq. 8.40.

    For a fixed normal angle the criterion is quadratic in the vertex ``p`` (the
    linear step of §8.1.3.3); the angle is then found by a grid and a bounded
    scalar search on the concentrated criterion.  The normal's sign is the one
    the wrenches push along.

    Parameters
    ----------
    theta : (n,) array
        Orientations of the moving body.
    twist, wrench : (n, 3) arrays
        ``(vx, vy, omega)`` and ``(fx, fy, torque)`` in the fixed frame.
    sigma_twist, sigma_wrench : float
        Noise levels (weights of the two sums).

    Returns
    -------
    phi : float
    p : (2,) array
        The contact vertex in the body frame.

    Examples
    --------
    >>> import numpy as np
    >>> from featuregraph.projection.sensing import polygon_contact_block
    >>> b = polygon_contact_block(np.random.default_rng(0), [(0.3, np.array([0.01, 0.02]))],
    ...                           n=100, snr=100)
    >>> phi, p = estimate_type_b(b["theta"], b["twist"], b["wrench"], b["sigma_twist"],
    ...                          b["sigma_wrench"])
    >>> round(phi, 3), np.round(p, 3).tolist()
    (0.3, [0.01, 0.02])
    """
    th = np.asarray(theta, float)
    T = np.asarray(twist, float)
    W = np.asarray(wrench, float)
    Rs = np.stack([np.cos(th), -np.sin(th), np.sin(th), np.cos(th)], 1).reshape(-1, 2, 2)
    # (X R^T f): J2.w = p^T X R^T f + tau
    g = np.einsum("ab,ncb,nc->na", _XM, Rs, W[:, :2])

    def solve(phi):
        n = np.array([math.cos(phi), math.sin(phi)])
        # Y.t = n.v + omega (n^T X R) p
        h = T[:, 2:3] * np.einsum("a,ab,nbc->nc", n, _XM, Rs)
        A = np.vstack([h / sigma_twist, g / sigma_wrench])
        b = -np.concatenate([T[:, :2] @ n / sigma_twist, W[:, 2] / sigma_wrench])
        p, *_ = np.linalg.lstsq(A, b, rcond=None)
        r = A @ p - b
        j1 = W[:, :2] @ (_XM @ n) / sigma_wrench
        return float(r @ r + j1 @ j1), p

    grid = np.linspace(0.0, math.pi, 181, endpoint=False)
    costs = [solve(a)[0] for a in grid]
    i = int(np.argmin(costs))
    step = grid[1] - grid[0]
    res = optimize.minimize_scalar(lambda a: solve(a)[0], bounds=(grid[i] - step, grid[i] + step),
                                   method="bounded", options={"xatol": 1e-12})
    phi = float(res.x)
    n = np.array([math.cos(phi), math.sin(phi)])
    if float(np.sum(W[:, :2] @ n)) < 0:
        phi += math.pi
    phi = math.atan2(math.sin(phi), math.cos(phi))
    return phi, solve(phi)[1]


def estimate_bb_tableau(theta, twist, wrench, sigma_twist, sigma_wrench):
    """Two type B contacts: the tangent-space tableau ``J_T`` of eq. 8.50-8.51
    (``J(x) = J_T [cos theta, sin theta, 1]``, entries (1,1), (1,2), (2,1), (2,2),
    (3,3)), unique where the contact parameters are not (§8.1.3.1).

    The twist is parallel to ``J(x)`` (``t x J(x) = 0``) and the wrench reciprocal
    to it (``w . J(x) = 0``): both are linear in the five entries, so the
    trace criterion is a quadratic form in them; with the normalisation
    ``J_T(3,3) = 1`` its minimum is one linear solve (the unit-norm
    normalisation, the smallest eigenvector, weights the entries by their
    scale and was biased at moderate noise).

    Examples
    --------
    >>> import numpy as np
    >>> from featuregraph.projection.sensing import polygon_contact_block
    >>> contacts = [(0.3, np.array([0.01, 0.02])), (1.5, np.array([-0.01, 0.0]))]
    >>> b = polygon_contact_block(np.random.default_rng(0), contacts, n=100)
    >>> estimate_bb_tableau(b["theta"], b["twist"], b["wrench"], 1e-3, 1e-3).shape
    (3, 3)
    """
    th = np.asarray(theta, float)
    T = np.asarray(twist, float)
    W = np.asarray(wrench, float)
    c, s_ = np.cos(th), np.sin(th)
    z = np.zeros_like(c)
    # J(x) = B_i u with u = (J11, J12, J21, J22, J33)
    B = np.stack([np.stack([c, s_, z, z, z], 1), np.stack([z, z, c, s_, z], 1),
                  np.stack([z, z, z, z, np.ones_like(c)], 1)], 1)        # (n, 3, 5)
    cross = np.einsum("ijk,nj->nik", np.array(
        [[[0, 0, 0], [0, 0, 1], [0, -1, 0]], [[0, 0, -1], [0, 0, 0], [1, 0, 0]],
         [[0, 1, 0], [-1, 0, 0], [0, 0, 0]]], float), T)                  # t x (.)
    Av = np.einsum("nij,njk->nik", cross, B).reshape(-1, 5) / sigma_twist
    Aw = np.einsum("nj,njk->nk", W, B) / sigma_wrench
    M = Av.T @ Av + Aw.T @ Aw
    # the normalisation J_T(3,3) = 1 (the thesis's C constraint on the last
    # component) makes the criterion's minimum one linear solve
    u = np.append(np.linalg.solve(M[:4, :4], -M[:4, 4]), 1.0)
    J = np.zeros((3, 3))
    J[0, :2], J[1, :2], J[2, 2] = u[0:2], u[2:4], u[4]
    return J
