"""Square-root Kalman filters for the temporal models (thesis Appendix A.2.2-A.2.3).

A linear predictive measurement model ``y(n) = psi(n) theta + nu(n)`` (eq. A.4)
with a Gaussian prior on the parameters is filtered in square-root form
(eq. A.32-A.39): the pre-array

    A = [[psi S,  V^1/2],
         [S,      0    ]]

is reduced by an orthogonal (Householder) transform to ``[[F, 0], [K, D]]``,
which gives the innovation's standard deviation ``F``, the gain ``K`` and the
new square root ``D`` of the parameter covariance; the normalised innovation is
``alpha = nu / F`` and the estimate moves by ``K alpha``.  For the scalar
measurements used here the reduction has a closed form (Potter's square-root
update), computed directly.  The covariance never loses symmetry or
definiteness, unlike the textbook update.

:class:`ARFilter` is the AR(p)-with-mean model of §7.1 on the high-frequency
signal, ``y(n) = mu + sum_i a_i y(n-i) + nu(n)``.  :class:`TrendFilter` is the
impact trailing-edge
model ``y(n) = mu + a n + nu(n)`` on the log-energy.
"""

from __future__ import annotations

import math

import numpy as np

from featuregraph.geometry.errors import ParameterValueError

from .slots import copy_slots

__all__ = ["SqrtKalman", "ARFilter", "TrendFilter", "LOG_2PI"]

LOG_2PI = math.log(2.0 * math.pi)


class SqrtKalman:
    """Square-root Kalman filter for static parameters seen through a scalar
    linear measurement (eq. A.18-A.39).

    Parameters
    ----------
    theta : array_like
        Prior mean of the parameters.
    sqrt_cov : array_like
        A square root ``S`` of the prior covariance (``S S^T``), e.g. its
        Cholesky factor.
    noise_var : float
        Variance of the measurement noise ``nu``.
    adapt_noise : bool
        Re-estimate the noise variance from the innovations (eq. A.38) instead of
        keeping the prior's.

    Examples
    --------
    >>> import numpy as np
    >>> kf = SqrtKalman([0.0, 0.0], np.eye(2), 0.01)       # y = a + b s, exactly
    >>> for i in range(50):
    ...     _ = kf.update(np.array([1.0, i / 50]), 2.0 + 0.5 * i / 50)
    >>> np.round(kf.theta, 2).tolist()
    [2.0, 0.5]
    """

    __slots__ = ("_p", "_floats", "_theta", "_S", "noise_var", "adapt_noise", "n", "_v_sum")

    def __init__(self, theta, sqrt_cov, noise_var, adapt_noise=False):
        theta = np.array(theta, dtype=float)
        self._p = len(theta)
        self._put(theta, np.array(sqrt_cov, dtype=float).reshape(self._p, self._p))
        noise_var = float(noise_var)
        if not noise_var > 0:
            raise ParameterValueError("SqrtKalman: noise_var must be positive")
        self.noise_var = noise_var
        self.adapt_noise = bool(adapt_noise)
        self.n = 0
        self._v_sum = 0.0

    # One and two parameters (a plane's offset, an AR(1) level) live in
    # floats, ``_floats = (*theta, *S.ravel())``: their updates run on every
    # sample of every path, five times faster than numpy on such small
    # arrays.  ``theta`` and ``S`` are made from them where read.
    def _put(self, theta, S):
        self._theta, self._S = theta, S
        self._floats = (*theta.tolist(), *S.ravel().tolist()) if self._p <= 2 else None

    @property
    def theta(self) -> np.ndarray:
        """The parameter estimate (never changed in place: replaced)."""
        if self._theta is None:
            self._theta = np.array(self._floats[:self._p])
        return self._theta

    @theta.setter
    def theta(self, value):
        self._put(np.array(value, dtype=float).reshape(self._p), self.S)

    @property
    def S(self) -> np.ndarray:
        """The square root of the parameter covariance (``S S^T``)."""
        if self._S is None:
            self._S = np.array(self._floats[self._p:]).reshape(self._p, self._p)
        return self._S

    @S.setter
    def S(self, value):
        self._put(self.theta, np.array(value, dtype=float).reshape(self._p, self._p))

    def values(self) -> list:
        """``theta`` as a list of floats (without making the array).

        Examples
        --------
        >>> SqrtKalman([0.5], [[1.0]], 0.01).values()
        [0.5]
        """
        return list(self._floats[:self._p]) if self._floats is not None else \
            self._theta.tolist()

    @property
    def cov(self) -> np.ndarray:
        """The parameter covariance ``S S^T``."""
        return self.S @ self.S.T

    def copy(self) -> "SqrtKalman":
        """An independent filter in this one's state (its state is replaced,
        never changed in place, by :meth:`update`)."""
        return copy_slots(self)

    def update(self, psi, y):
        """One measurement: returns (innovation, innovation variance, log-likelihood).

        Parameters
        ----------
        psi : array_like
            The regressor row ``psi(n)``.
        y : float

        Notes
        -----
        One and two parameters (a plane's offset, an AR(1) level) are updated
        in Python floats, five times faster than numpy on such small arrays;
        one parameter gives the array form's bits, two differ in the last bits
        where BLAS fuses a product and a sum.
        """
        if self._p == 1:
            return self._update_scalar(float(psi[0]), float(y))
        if self._p == 2:
            return self._update_pair(float(psi[0]), float(psi[1]), float(y))
        if self._p == 3:
            return self._update_triple(*np.asarray(psi, float).tolist(), float(y))
        return self._update_array(psi, y)

    def _update_array(self, psi, y):
        """:meth:`update` in numpy, for any number of parameters."""
        psi = np.asarray(psi, dtype=float)
        S = self.S
        # the array algorithm of eq. A.32-A.33 for one scalar measurement, in
        # Potter's closed form: with phi = S^T psi^T, the reduced array gives
        # F^2 = phi.phi + V (the innovation variance), K = S phi / F and
        # D = S - g (S phi) phi^T with g = 1 / (F^2 + F sqrt(V)), so that
        # D D^T = P - P psi^T psi P / F^2 exactly
        phi = S.T @ psi
        var = float(phi @ phi) + self.noise_var
        F = math.sqrt(var)
        Sphi = S @ phi
        nu = float(y - psi @ self.theta)
        alpha = nu / F
        g = 1.0 / (var + F * math.sqrt(self.noise_var))
        self._put(self.theta + Sphi * (alpha / F),
                  S - g * (Sphi[:, None] * phi[None, :]))         # np.outer's products
        return self._scored(nu, var, alpha)

    def _update_scalar(self, p, y):
        """:meth:`update` for one parameter, in floats: each product and sum
        of the array form is one here, so the bits are the same."""
        t, s = self._floats
        nv = self.noise_var
        phi = s * p
        var = phi * phi + nv
        F = math.sqrt(var)
        sphi = s * phi
        nu = y - p * t
        alpha = nu / F
        g = 1.0 / (var + F * math.sqrt(nv))
        self._floats = (t + sphi * (alpha / F), s - g * (sphi * phi))
        self._theta = self._S = None
        return self._scored(nu, var, alpha)

    def _update_pair(self, p0, p1, y):
        """:meth:`update` for two parameters, in floats: the array form's
        products and sums in its order."""
        t0, t1, s00, s01, s10, s11 = self._floats
        nv = self.noise_var
        phi0, phi1 = s00 * p0 + s10 * p1, s01 * p0 + s11 * p1
        var = (phi0 * phi0 + phi1 * phi1) + nv
        F = math.sqrt(var)
        a0, a1 = s00 * phi0 + s01 * phi1, s10 * phi0 + s11 * phi1
        nu = y - (p0 * t0 + p1 * t1)
        alpha = nu / F
        c = alpha / F
        g = 1.0 / (var + F * math.sqrt(nv))
        self._floats = (t0 + a0 * c, t1 + a1 * c,
                        s00 - g * (a0 * phi0), s01 - g * (a0 * phi1),
                        s10 - g * (a1 * phi0), s11 - g * (a1 * phi1))
        self._theta = self._S = None
        return self._scored(nu, var, alpha)

    def _update_triple(self, p0, p1, p2, y):
        """:meth:`update` for three parameters (a round part's centre or axis
        point), in floats: the array form's products and sums in its order."""
        S = self.S.tolist()
        (s00, s01, s02), (s10, s11, s12), (s20, s21, s22) = S
        t0, t1, t2 = self.theta.tolist()
        nv = self.noise_var
        phi0 = s00 * p0 + s10 * p1 + s20 * p2
        phi1 = s01 * p0 + s11 * p1 + s21 * p2
        phi2 = s02 * p0 + s12 * p1 + s22 * p2
        var = (phi0 * phi0 + phi1 * phi1 + phi2 * phi2) + nv
        F = math.sqrt(var)
        a = (s00 * phi0 + s01 * phi1 + s02 * phi2, s10 * phi0 + s11 * phi1 + s12 * phi2,
             s20 * phi0 + s21 * phi1 + s22 * phi2)
        nu = y - (p0 * t0 + p1 * t1 + p2 * t2)
        alpha = nu / F
        c = alpha / F
        g = 1.0 / (var + F * math.sqrt(nv))
        phi = (phi0, phi1, phi2)
        self._put(np.array([t0 + a[0] * c, t1 + a[1] * c, t2 + a[2] * c]),
                  np.array([[S[i][j] - g * (a[i] * phi[j]) for j in range(3)]
                            for i in range(3)]))
        return self._scored(nu, var, alpha)

    def _scored(self, nu, var, alpha):
        """The update's log-likelihood (and the noise's re-estimate, eq. A.38)."""
        ll = -0.5 * (LOG_2PI + math.log(var) + alpha * alpha)
        self.n += 1
        if self.adapt_noise:
            self._v_sum += nu * nu
            self.noise_var = max(self._v_sum / self.n, 1e-300)
        return nu, var, ll


class ARFilter:
    """AR(p) with mean on a scalar signal, filtered with a parameter prior.

    Parameters
    ----------
    order : int
        ``p``.
    theta : array_like
        Prior mean of ``(mu, a_1, ..., a_p)``.
    sqrt_cov : array_like
        Square root of the prior covariance.
    noise_var : float
        Driving-noise variance.
    adapt_noise : bool
        See :class:`SqrtKalman`.

    initial : float, optional
        The lagged values assumed before the first sample (default: the prior's
        process mean ``mu / (1 - sum a)``), so that every sample is scored - a
        restarted filter must not get free samples while its regressor fills.
        With ``initial=None`` explicitly given as ``"fill"`` the first ``p``
        samples only fill the regressor (:meth:`update` returns None for them).

    Notes
    -----
    The thesis's orthogonal-regressor variant (eq. A.40-A.42) is not
    implemented: its priors came from training data this project does not have.

    Examples
    --------
    >>> import numpy as np
    >>> ar = ARFilter(1, [0.0, 0.0], np.diag([1.0, 0.3]), 0.1)
    >>> rng = np.random.default_rng(0)
    >>> for _ in range(200):
    ...     _ = ar.update(-3.0 + 0.3 * rng.standard_normal())
    >>> c, a = ar.kf.theta
    >>> round(float(c / (1 - a)), 1)              # the level's mean
    -3.0
    """

    __slots__ = ("order", "kf", "past")

    def __init__(self, order, theta, sqrt_cov, noise_var, adapt_noise=False, initial=None):
        if int(order) < 0:
            raise ParameterValueError("ARFilter: order must be >= 0")
        self.order = int(order)
        if len(np.atleast_1d(theta)) != self.order + 1:
            raise ParameterValueError(f"ARFilter: theta needs {self.order + 1} values "
                                      "(mean and AR coefficients)")
        self.kf = SqrtKalman(theta, sqrt_cov, noise_var, adapt_noise)
        if isinstance(initial, str) and initial == "fill":
            self.past = []
        else:
            th = np.atleast_1d(np.asarray(theta, float))
            denom = 1.0 - float(np.sum(th[1:]))
            mean = float(th[0]) / denom if abs(denom) > 1e-9 else float(th[0])
            init = mean if initial is None else float(initial)
            self.past = [init] * self.order

    def copy(self) -> "ARFilter":
        """An independent filter in this one's state."""
        new = copy_slots(self)
        new.kf, new.past = self.kf.copy(), list(self.past)
        return new

    def update(self, y):
        """One sample; (innovation, variance, log-likelihood) or None while filling."""
        y = float(y)
        if len(self.past) < self.order:
            self.past.append(y)
            return None
        if self.order == 1:                 # the level's AR(1): the pair's own update
            out = self.kf._update_pair(1.0, float(self.past[-1]), y)
        elif self.order == 0:
            out = self.kf._update_scalar(1.0, y)
        else:
            psi = np.array([1.0] + [self.past[-i] for i in range(1, self.order + 1)])
            out = self.kf.update(psi, y)
        if self.order:
            self.past.append(y)
            self.past.pop(0)
        return out


class TrendFilter:
    """The impact trailing edge ``y(n) = mu + a n + nu(n)`` on the log-energy (§7.1).

    Examples
    --------
    >>> import numpy as np
    >>> tf = TrendFilter([0.0, 0.0], np.diag([1.0, 1.0]), 0.01)
    >>> for n in range(30):
    ...     _ = tf.update(3.0 - 0.1 * n)              # an impact's decaying edge
    >>> np.round(tf.kf.theta, 2).tolist()
    [3.0, -0.1]
    """

    __slots__ = ("kf", "n")

    def __init__(self, theta, sqrt_cov, noise_var):
        self.kf = SqrtKalman(theta, sqrt_cov, noise_var)
        self.n = 0

    def copy(self) -> "TrendFilter":
        """An independent filter in this one's state."""
        new = copy_slots(self)
        new.kf = self.kf.copy()
        return new

    def update(self, y):
        out = self.kf._update_pair(1.0, float(self.n), float(y))
        self.n += 1
        return out
