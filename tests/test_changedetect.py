"""Page-Hinkley change detection (thesis §6.3.1) against the thesis's own example
(Fig 6.4), Wald's approximations and a Markov-chain run-length computation."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats

from featuregraph.runtime.changedetect import (PageHinkley, VarianceChangeDetector,
                                               cusum_arl, mean_increment,
                                               variance_increment, wald_delay,
                                               wald_false_alarm_time)


def test_statistic_is_the_maximum_over_change_times():
    """Eq. 6.17: the recursive statistic equals S_0^n - min_j S_0^j (with S_0^-1 = 0)."""
    rng = np.random.default_rng(1)
    xi = rng.normal(-0.2, 1.0, 500)
    ph = PageHinkley(1e9)
    S = np.concatenate([[0.0], np.cumsum(xi)])
    for n, x in enumerate(xi):
        ph.update(x)
        assert ph.statistic == pytest.approx(S[n + 1] - S[:n + 2].min(), abs=1e-9)
        # the change estimate is where that minimum is reached (its last time)
        assert S[ph.change_index] == pytest.approx(S[:n + 2].min(), abs=1e-9)
        assert np.all(S[ph.change_index + 1:n + 2] > S[:n + 2].min() - 1e-12)


def test_thesis_example_fig_6_4_statistically():
    """Unit mean step at sample 126, sigma 1, threshold 15: the thesis saw the alarm
    at 149 and the change estimate at 128 in one run, and quotes a mean delay of 28
    samples (Wald); over 2000 seeded runs the mean delay is 28 +- 1.5 and the change
    estimate centres on the true time."""
    rng = np.random.default_rng(2024)
    delays, est = [], []
    for _ in range(2000):
        y = rng.standard_normal(400)
        y[126:] += 1.0
        ph = PageHinkley(15.0)
        for i, v in enumerate(y):
            if ph.update(mean_increment(v, 0.0, 1.0, 1.0)):
                break
        if i >= 126:                       # (a false alarm before 126 is 1e-5 likely)
            delays.append(i - 126)
            est.append(ph.change_index)
    assert len(delays) >= 1990
    assert wald_delay(15.0, 0.5) == pytest.approx(28.0, abs=1e-5)
    assert abs(np.mean(delays) - 28.0) < 1.5
    assert 124 <= np.median(est) <= 128
    # one false alarm every 6e6 samples, the thesis's figure
    assert wald_false_alarm_time(15.0, 0.5) == pytest.approx(6.5e6, rel=0.01)


def test_false_alarm_run_length_matches_the_markov_chain():
    """Under no change (increments N(-1/2, 1): a unit mean test on N(0, 1) data) the
    run length to a false alarm agrees with the Brook-Evans Markov chain, and both
    with Siegmund's overshoot-corrected Wald formula (h + 2 * 0.583)."""
    h = 4.0
    arl = cusum_arl(lambda x: stats.norm.cdf(x, loc=-0.5), h)
    rng = np.random.default_rng(7)
    runs = []
    for _ in range(3000):
        ph, n = PageHinkley(h), 0
        while not ph.update(rng.standard_normal() - 0.5):
            n += 1
        runs.append(n + 1)
    se = np.std(runs) / math.sqrt(len(runs))
    assert abs(np.mean(runs) - arl) < 3.5 * se
    corrected = wald_false_alarm_time(h + 2 * 0.583, 0.5)
    assert arl == pytest.approx(corrected, rel=0.05)
    # refining the chain changes nothing that matters
    assert cusum_arl(lambda x: stats.norm.cdf(x, loc=-0.5), h, cells=1200) == \
        pytest.approx(arl, rel=2e-3)


def test_variance_test_run_length_and_detection():
    """The covariance-change test of eq. 6.14 on chi-square(3) statistics: false-alarm
    run length against the chain built from the chi-square law of z, and a q = 4
    variance jump detected within a few tens of samples with its time estimated."""
    m, q, h = 3, 2.5, 6.0
    # Xi <= x  <=>  z <= (2x + m log q) / (1 - 1/q)
    cdf = lambda x: stats.chi2.cdf(np.maximum((2 * x + m * math.log(q)) / (1 - 1 / q), 0), m)
    arl = cusum_arl(cdf, h, cells=800)
    rng = np.random.default_rng(9)
    runs = []
    for _ in range(1500):
        ph, n = PageHinkley(h), 0
        while not ph.update(variance_increment(rng.chisquare(m), m, q)):
            n += 1
        runs.append(n + 1)
    se = np.std(runs) / math.sqrt(len(runs))
    assert abs(np.mean(runs) - arl) < 3.5 * se
    # detection: the covariance grows four times at sample 300 (a higher threshold,
    # two-sided, so that false alarms before it are rare)
    h = 10.0
    hits = []
    for _ in range(300):
        det = VarianceChangeDetector(h, q)
        for i in range(2000):
            z = float(np.sum(rng.standard_normal(m) ** 2)) * (4.0 if i >= 300 else 1.0)
            if det.update(z, m):
                break
        hits.append((i, det.change_index))
    late = [(i, c) for i, c in hits if i >= 300]
    assert len(late) > 0.9 * len(hits)
    assert np.mean([i - 300 for i, _ in late]) < 20
    assert abs(np.median([c for _, c in late]) - 300) <= 3
    # ... and a drop of the covariance by 4 is caught by the other side
    det = VarianceChangeDetector(h, q)
    for i in range(2000):
        z = float(np.sum(rng.standard_normal(m) ** 2)) * (0.25 if i >= 300 else 1.0)
        if det.update(z, m) and i >= 300:
            break
    assert det.down.statistic > h and 300 <= i < 400


def test_bad_parameters_are_value_errors_of_the_tree():
    from featuregraph.geometry.errors import FeatureGraphError
    for bad in (lambda: PageHinkley(0.0), lambda: VarianceChangeDetector(5.0, 0.5)):
        with pytest.raises(ValueError) as info:
            bad()
        assert isinstance(info.value, FeatureGraphError)
