"""Page-Hinkley change detection (thesis §6.3.1, eq. 6.11-6.18).

The test accumulates the log-likelihood ratio ``Xi(t)`` of a change at some time
``r`` and resets at zero (eq. 6.18):

    DF(n) = max(0, DF(n-1) + Xi(n)),   alarm when DF(n) > T^2      (eq. 6.16)

which equals ``S_0^n - min_j S_0^j`` (eq. 6.17), the maximum over change times
of the log-likelihood ratio (eq. 6.15).  The change time is estimated as the
step after the last time the statistic was zero.

The observer's alternative is a change of the innovations' covariance by a
factor ``q`` (eq. 6.14): with ``z = nu^T V^-1 nu`` (chi-square with ``m``
degrees of freedom under the null, eq. 6.11),

    Xi(t) = 1/2 (-m log q + (1 - 1/q) z).

An increase (``q > 1``) and a decrease (``q < 1``) are tested side by side.  A
change of mean (Fig 6.4's example) uses ``Xi = (d/s^2)(y - mu_0 - d/2)``.

Also here: the Markov-chain average run length of a one-sided CUSUM (Brook and
Evans 1972), the independent check of the detector's false-alarm behaviour.
"""

from __future__ import annotations

import math

import numpy as np

from featuregraph.geometry.errors import ParameterValueError

__all__ = ["PageHinkley", "VarianceChangeDetector", "variance_increment",
           "mean_increment", "cusum_arl", "wald_delay", "wald_false_alarm_time"]


class PageHinkley:
    """One-sided Page-Hinkley cumulative sum on log-likelihood-ratio increments.

    Parameters
    ----------
    threshold : float
        ``T^2``: an alarm when the statistic exceeds it.

    Attributes
    ----------
    statistic : float
        ``DF(n)``.
    n : int
        Samples seen since the last restart.
    last_zero : int
        Sample index (0-based since the restart) of the last time the statistic
        was zero, -1 before any sample.

    Examples
    --------
    >>> ph = PageHinkley(3.0)
    >>> [ph.update(x) for x in (0.5, -1.0, 1.0, 1.5, 1.0)]     # alarms once the sum passes 3
    [False, False, False, False, True]
    """

    __slots__ = ("threshold", "statistic", "n", "last_zero")

    def __init__(self, threshold):
        threshold = float(threshold)
        if not threshold > 0:
            raise ParameterValueError("PageHinkley: threshold must be positive")
        self.threshold = threshold
        self.restart()

    def restart(self):
        """Forget everything (a new estimator after a change)."""
        self.statistic = 0.0
        self.n = 0
        self.last_zero = -1

    def update(self, xi) -> bool:
        """Add one increment; returns whether the statistic crossed the threshold."""
        s = self.statistic + float(xi)
        if s <= 0.0:
            s = 0.0
            self.last_zero = self.n
        self.statistic = s
        self.n += 1
        return s > self.threshold

    @property
    def change_index(self) -> int:
        """Estimated index of the first changed sample: one after the last zero."""
        return self.last_zero + 1

    def reset_statistic(self):
        """Reset after an alarm (the spawning model keeps running, eq. 6.18)."""
        self.statistic = 0.0
        self.last_zero = self.n - 1


def variance_increment(z, m, q):
    """Xi of eq. 6.14 for a covariance change by ``q``: ``z = nu^T V^-1 nu``.

    Examples
    --------
    >>> round(variance_increment(1.0, 1, 2.0), 6)     # a unit innovation favours no change
    -0.096574
    """
    return 0.5 * (-m * math.log(q) + (1.0 - 1.0 / q) * z)


def mean_increment(y, mu0, delta, sigma):
    """Xi for a change of mean ``mu0 -> mu0 + delta`` of a Gaussian of std ``sigma``.

    Examples
    --------
    >>> mean_increment(1.0, 0.0, 1.0, 1.0)            # halfway between the two means: 0.5
    0.5
    """
    return (delta / (sigma * sigma)) * (y - mu0 - 0.5 * delta)


class VarianceChangeDetector:
    """Two Page-Hinkley tests on the normalised innovations: the covariance grew
    by ``q`` or shrank by ``1/q`` (both directions, as the thesis's segmenter).

    Parameters
    ----------
    threshold : float
        ``T^2``.
    q : float
        Size of the covariance change (> 1).

    Examples
    --------
    >>> det = VarianceChangeDetector(8.0, 2.0)
    >>> any(det.update(1.0, 1) for _ in range(200))           # innovations as expected
    False
    >>> any(det.update(25.0, 1) for _ in range(5))            # five 5-sigma innovations
    True
    """

    __slots__ = ("up", "down", "q", "log_q")

    def __init__(self, threshold, q):
        q = float(q)
        if not q > 1.0:
            raise ParameterValueError("VarianceChangeDetector: q must exceed 1")
        self.q = q
        self.log_q = math.log(q)
        self.up = PageHinkley(threshold)
        self.down = PageHinkley(threshold)

    def restart(self):
        self.up.restart()
        self.down.restart()

    def update(self, z, m) -> bool:
        """``z = nu^T V^-1 nu`` with ``m`` degrees of freedom; True on an alarm."""
        a = self.up.update(0.5 * (-m * self.log_q + (1.0 - 1.0 / self.q) * z))
        b = self.down.update(0.5 * (m * self.log_q + (1.0 - self.q) * z))
        return a or b

    @property
    def change_index(self) -> int:
        """Change estimate of whichever test is higher (the one that alarms)."""
        t = self.up if self.up.statistic >= self.down.statistic else self.down
        return t.change_index

    @property
    def n(self) -> int:
        return self.up.n

    def earliest_change(self) -> int:
        """The earliest index either test could yet place a change at."""
        return min(self.up.change_index, self.down.change_index)

    def reset_statistic(self):
        self.up.reset_statistic()
        self.down.reset_statistic()


def cusum_arl(pdf_increment, threshold, cells=600, support=None):
    """Average run length of a one-sided CUSUM ``S = max(0, S + X)`` to ``S > h``
    by the Markov-chain method (Brook and Evans 1972).

    Parameters
    ----------
    pdf_increment : callable
        ``cdf(x)``: the cumulative distribution of the increment X.
    threshold : float
        ``h``.
    cells : int
        States of the discretised statistic on ``[0, h]``.

    Returns
    -------
    float
        The expected number of samples until the first alarm, from S = 0.

    Examples
    --------
    >>> from scipy.stats import norm
    >>> short = cusum_arl(lambda x: norm.cdf(x, 0.5, 1.0), 4.0)     # after a change
    >>> long_ = cusum_arl(lambda x: norm.cdf(x, -0.5, 1.0), 4.0)    # before it
    >>> round(short, 1), round(long_)
    (8.4, 334)
    """
    h = float(threshold)
    w = h / cells
    # state 0 is the atom at zero; states 1..cells-1 have midpoints (i) w
    mids = np.arange(cells) * w
    cdf = pdf_increment
    upper = mids[None, 1:] + 0.5 * w
    lower = mids[None, 1:] - 0.5 * w
    S = mids[:, None]
    R = np.empty((cells, cells))
    R[:, 0] = cdf(-S[:, 0] + 0.5 * w)
    R[:, 1:] = cdf(upper - S) - cdf(lower - S)
    arl = np.linalg.solve(np.eye(cells) - R, np.ones(cells))
    return float(arl[0])


def wald_delay(threshold, beta1):
    """Wald's approximation of the mean delay (§6.3.1): ``(e^-T2 + T2 - 1) / beta1``.

    Examples
    --------
    >>> round(wald_delay(8.0, 0.5), 3)
    14.001
    """
    return (math.exp(-threshold) + threshold - 1.0) / beta1


def wald_false_alarm_time(threshold, beta0):
    """Wald's approximation of the mean time to a false alarm: ``|e^T2 - T2 - 1| / beta0``.

    Examples
    --------
    >>> round(wald_false_alarm_time(8.0, 0.5))
    5944
    """
    return abs(math.exp(threshold) - threshold - 1.0) / beta0
