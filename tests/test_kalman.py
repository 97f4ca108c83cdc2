"""The square-root Kalman filter (thesis Appendix A.2.2) against filterpy's plain
Kalman filter on the same AR system."""

from __future__ import annotations

import math

import numpy as np
import pytest

from featuregraph.runtime.kalman import ARFilter, SqrtKalman, TrendFilter


def _ar_signal(rng, n, mu, a, sigma):
    y = np.zeros(n)
    for k in range(n):
        y[k] = mu + sum(a[i] * y[k - 1 - i] for i in range(len(a)) if k - 1 - i >= 0) + \
            sigma * rng.standard_normal()
    return y


@pytest.mark.parametrize("order", [1, 2, 4])
def test_equals_filterpy_on_an_ar_system(order):
    filterpy = pytest.importorskip("filterpy.kalman")
    rng = np.random.default_rng(order)
    a = [0.5, -0.2, 0.1, -0.05][:order]
    y = _ar_signal(rng, 600, 0.3, a, 0.7)
    theta0 = np.zeros(order + 1)
    P0 = np.diag(np.linspace(1.0, 0.2, order + 1))
    ar = ARFilter(order, theta0, np.linalg.cholesky(P0), 0.49, initial="fill")
    kf = filterpy.KalmanFilter(dim_x=order + 1, dim_z=1)
    kf.x = theta0.reshape(-1, 1).copy()
    kf.P = P0.copy()
    kf.F = np.eye(order + 1)
    kf.Q = np.zeros((order + 1, order + 1))
    kf.R = np.array([[0.49]])
    worst_x = worst_p = worst_ll = 0.0
    for k in range(len(y)):
        out = ar.update(y[k])
        if k < order:
            assert out is None
            continue
        H = np.array([[1.0] + [y[k - i] for i in range(1, order + 1)]])
        kf.predict()
        kf.update(np.array([[y[k]]]), H=H)
        nu, var, ll = out
        worst_x = max(worst_x, float(np.abs(ar.kf.theta - kf.x[:, 0]).max()))
        worst_p = max(worst_p, float(np.abs(ar.kf.cov - kf.P).max()))
        # filterpy's log-likelihood of the same innovation
        worst_ll = max(worst_ll, abs(ll - kf.log_likelihood))
        assert nu == pytest.approx(float(kf.y[0, 0]), abs=1e-10)
        assert var == pytest.approx(float(kf.S[0, 0]), rel=1e-10)
    assert worst_x < 1e-10
    assert worst_p < 1e-8
    assert worst_ll < 1e-8
    # and the estimate converges on the generating parameters
    np.testing.assert_allclose(ar.kf.theta, [0.3, *a], atol=0.12)


def test_covariance_stays_symmetric_positive_with_tiny_noise():
    """Where the plain update loses definiteness (near-noiseless data), the square
    root cannot: its covariance is S S^T by construction."""
    rng = np.random.default_rng(0)
    kf = SqrtKalman(np.zeros(3), np.eye(3) * 1e3, 1e-14)
    for _ in range(500):
        psi = rng.standard_normal(3)
        kf.update(psi, float(psi @ [1.0, -2.0, 0.5]))
    w = np.linalg.eigvalsh(kf.cov)
    assert np.all(w >= 0) and np.allclose(kf.cov, kf.cov.T)
    np.testing.assert_allclose(kf.theta, [1.0, -2.0, 0.5], atol=1e-6)


def test_log_likelihoods_sum_to_the_exact_marginal():
    """The innovations' log-likelihoods add up to log N(y; Psi m0, Psi P0 Psi^T + R I),
    the exact marginal likelihood of the linear-Gaussian model (prediction error
    decomposition)."""
    rng = np.random.default_rng(3)
    n = 40
    t = np.arange(n)
    y = 2.0 - 0.05 * t + 0.3 * rng.standard_normal(n)
    P0 = np.diag([4.0, 0.01])
    f = TrendFilter([0.0, 0.0], np.linalg.cholesky(P0), 0.09)
    total = sum(f.update(v)[2] for v in y)
    Psi = np.column_stack([np.ones(n), t])
    C = Psi @ P0 @ Psi.T + 0.09 * np.eye(n)
    sign, logdet = np.linalg.slogdet(C)
    exact = -0.5 * (n * math.log(2 * math.pi) + logdet + y @ np.linalg.solve(C, y))
    assert total == pytest.approx(exact, rel=1e-10)


def test_every_sample_is_scored_from_the_process_mean():
    """A (re)started AR filter scores its first samples against lags at the prior's
    process mean: no free samples while the regressor fills."""
    f = ARFilter(2, [1.0, 0.5, 0.25], np.eye(3) * 1e-6, 0.1)
    nu, var, ll = f.update(4.0)          # the process mean is 1 / (1 - 0.75) = 4
    assert nu == pytest.approx(0.0, abs=1e-9)
    assert var == pytest.approx(0.1, rel=1e-3)


def test_bad_parameters():
    from featuregraph.geometry.errors import FeatureGraphError
    with pytest.raises(ValueError) as info:
        ARFilter(2, [0.0, 0.0], np.eye(2), 1.0)
    assert isinstance(info.value, FeatureGraphError)
    with pytest.raises(ValueError):
        SqrtKalman([0.0], [[1.0]], 0.0)


@pytest.mark.parametrize("n", [1, 2])
def test_the_float_updates_agree_with_the_array_form(n):
    """One and two parameters are updated in Python floats: one parameter bit
    for bit as the array form, two within 1e-11 of each result's scale after
    40 updates (BLAS may fuse a product and a sum), over seeded random
    filters, noise adaptation included."""
    rng = np.random.default_rng(10 + n)
    worst = 0.0
    for trial in range(200):
        theta = rng.standard_normal(n)
        S = np.tril(rng.standard_normal((n, n))) + 2.0 * np.eye(n)
        nv = float(rng.uniform(0.01, 2.0))
        adapt = bool(trial % 2)
        fast, slow = SqrtKalman(theta, S, nv, adapt), SqrtKalman(theta, S, nv, adapt)
        for _ in range(40):
            psi = np.r_[1.0, 3.0 * rng.standard_normal(n - 1)]
            y = float(rng.standard_normal())
            a, b = fast.update(psi, y), slow._update_array(psi, y)
            if n == 1:
                assert a == b and fast.theta.tolist() == slow.theta.tolist()
                assert fast.S.tolist() == slow.S.tolist()
            for u, v in ((np.array(a), np.array(b)), (fast.theta, slow.theta),
                         (fast.S, slow.S)):
                worst = max(worst, float(np.max(np.abs(u - v)) / np.max(np.abs(v))))
    assert worst < 1e-11, worst
