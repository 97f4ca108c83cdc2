"""Velocity from noisy positions: a Rauch-Tung-Striebel smoother (thesis App. A.2).

The degree-of-constraint test (§8.2) takes friction out along the velocity
(eq. 8.29), so a block's velocity has to be known in direction to a degree or
two.  Positions differenced over a span are either noisy (short spans) or lag the
hand's tremor (long ones).  The smoother here is the optimal linear estimate for
the constant-velocity model with white acceleration,

    p(t+1) = p(t) + v(t) dt + a dt^2 / 2,   v(t+1) = v(t) + a dt,
    a ~ N(0, acceleration_sigma^2),   y(t) = p(t) + N(0, position_sigma^2),

run forward (Kalman filter, eq. A.18-A.25) and back (the RTS pass).  Every axis
shares the model, so one 2x2 covariance recursion serves all columns.  The
smoother's own velocity variance is returned as well: it is the floor any
estimator under this model reaches, and what the §8.2 error budget quotes.
"""

from __future__ import annotations

import numpy as np

from featuregraph.geometry.errors import ParameterValueError

__all__ = ["smoothed_velocity"]


def _model(dt, acceleration_sigma):
    F = np.array([[1.0, dt], [0.0, 1.0]])
    g = np.array([0.5 * dt * dt, dt])
    return F, acceleration_sigma ** 2 * np.outer(g, g)


def _forward(F, Q, r, P0, n):
    """Predicted and filtered covariances, and the gains, of the 2x2 recursion."""
    P_pred, P_filt, gains = np.empty((n, 2, 2)), np.empty((n, 2, 2)), np.empty((n, 2))
    P = P0
    for t in range(n):
        if t:
            P = F @ P @ F.T + Q
        P_pred[t] = P
        K = P[:, 0] / (P[0, 0] + r)
        gains[t] = K
        P = P - np.outer(K, P[0])
        P_filt[t] = 0.5 * (P + P.T)
    return P_pred, P_filt, gains


def smoothed_velocity(positions, position_sigma, acceleration_sigma, dt=1.0):
    """Smoothed velocities of a block of positions (RTS smoother, App. A.2).

    Parameters
    ----------
    positions : (n, d) array
        Positions, one row per sample.
    position_sigma : float
        Standard deviation of the position noise (the positions' units).
    acceleration_sigma : float
        Standard deviation of the white acceleration (units per ``dt`` squared):
        how fast the motion may turn or speed up.
    dt : float
        Sample period (1: velocities per sample).

    Returns
    -------
    velocity : (n, d) array
    velocity_sigma : (n,) array
        The smoother's standard deviation of each velocity component.

    Examples
    --------
    >>> import numpy as np
    >>> t = np.arange(50.0)[:, None]
    >>> X = np.hstack([0.5 * t, -0.2 * t])             # constant velocity (0.5, -0.2)
    >>> X += 0.01 * np.random.default_rng(0).standard_normal(X.shape)
    >>> V, v_sigma = smoothed_velocity(X, 0.01, 1e-4)
    >>> np.round(V[25], 3).tolist(), bool(v_sigma[25] < 1e-3)
    ([0.5, -0.2], True)
    """
    X = np.asarray(positions, float)
    if X.ndim != 2 or len(X) < 2:
        raise ParameterValueError("smoothed_velocity: positions must be (n, d) with n >= 2")
    if not (position_sigma > 0 and acceleration_sigma > 0 and dt > 0):
        raise ParameterValueError("smoothed_velocity: sigmas and dt must be positive")
    n = len(X)
    F, Q = _model(float(dt), float(acceleration_sigma))
    r = float(position_sigma) ** 2
    span = float(np.ptp(X, axis=0).max()) + float(position_sigma)
    P0 = np.diag([span ** 2, (span / dt) ** 2])      # diffuse: the data decide
    P_pred, P_filt, gains = _forward(F, Q, r, P0, n)
    m = np.empty((n, 2, X.shape[1]))
    state = np.vstack([X[0], np.zeros(X.shape[1])])
    for t in range(n):
        if t:
            state = F @ state
        state = state + np.outer(gains[t], X[t] - state[0])
        m[t] = state
    smooth, P = m[-1], P_filt[-1]
    V, var = np.empty_like(X), np.empty(n)
    V[-1], var[-1] = smooth[1], P[1, 1]
    for t in range(n - 2, -1, -1):
        C = P_filt[t] @ F.T @ np.linalg.inv(P_pred[t + 1])
        smooth = m[t] + C @ (smooth - F @ m[t])
        P = P_filt[t] + C @ (P - P_pred[t + 1]) @ C.T
        V[t], var[t] = smooth[1], P[1, 1]
    return V, np.sqrt(np.maximum(var, 0.0))
