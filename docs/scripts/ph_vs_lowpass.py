"""Page-Hinkley test vs low-pass filter and threshold (thesis §6.2, Figs 6.3-6.6).

A unit-variance Gaussian signal whose mean steps by ``s`` (the signal-to-noise
ratio).  Two detectors:

* Page-Hinkley (eq. 6.14-6.18) on the log-likelihood-ratio increments
  ``s (y - s/2)``, threshold ``h``: :class:`featuregraph.runtime.changedetect.PageHinkley`;
* a first-order lag ``x(n+1) = a x(n) + (1 - a) y(n+1)`` with the one-sided
  threshold ``s/2`` (the thesis's "optimal threshold" ``Delta mu / 2``).

Both run lengths - to a false alarm before the change (``t_f``) and to the alarm
after it (``t_d``, from the detector's rest state) - are computed exactly up to
discretisation by Markov chains (Brook-Evans for the CUSUM:
:func:`~featuregraph.runtime.changedetect.cusum_arl`; a banded chain on the lag
filter's state here) and checked by Monte Carlo.  The thesis used Wald's
approximation for the PH curve and Hall's asymptotic bound for the filter.

Output: ``ph_vs_lowpass.json`` / ``.png`` (ROC curves as Figs 6.3 and 6.5, the
delays at equal false-alarm rate, and the Fig 6.4 / 6.6 signals).
"""

from __future__ import annotations

import math

import matplotlib.pyplot as plt
import numpy as np
from _common import parse_args, write_result
from scipy import optimize, sparse, stats
from scipy.sparse.linalg import spsolve

from featuregraph.runtime.changedetect import (PageHinkley, cusum_arl, mean_increment,
                                               wald_delay, wald_false_alarm_time)

SNRS = (0.5, 1.0, 1.5, 2.0)
#: The false-alarm time of the thesis's comparison (Fig 6.4: one every 6e6 samples).
TARGET_TF = 6.0e6
#: Run lengths above 10^12 are past the double-precision chains' resolution.
MAX_LOG10_TF = 12.0


def ph_arl(s, h, changed):
    """Run length of the PH test from ``S = 0`` (increments ``s (y - s/2)``)."""
    mean = (0.5 if changed else -0.5) * s * s
    return cusum_arl(lambda x: stats.norm.cdf(x, loc=mean, scale=s), h, cells=800)


def lowpass_arl(a, s, changed, width_per_sd=6.0, band_sd=9.0):
    """Run length of the lag filter from ``x = 0`` to ``x > s/2``: the state is
    discretised on cells of ``(1 - a) / width_per_sd`` (the transition's standard
    deviation over six) down to seven stationary deviations below the signal
    mean; the banded chain ``(I - P) L = 1`` is solved sparsely."""
    mu = s if changed else 0.0
    thr = 0.5 * s
    tsd = 1.0 - a                                 # std of (1 - a) y
    S = math.sqrt((1.0 - a) / (1.0 + a))          # stationary std of x
    lo = min(mu, 0.0) - 7.0 * S
    w = tsd / width_per_sd
    n = int(math.ceil((thr - lo) / w))
    edges = thr - w * np.arange(n, -1, -1)        # n cells ending exactly at thr
    mids = 0.5 * (edges[1:] + edges[:-1])
    band = int(math.ceil(band_sd * width_per_sd)) + 1
    rows, cols, vals = [], [], []
    for off in range(-band, band + 1):
        i = np.arange(max(0, -off), min(n, n - off))
        j = i + off
        m = a * mids[i] + (1.0 - a) * mu
        hi = stats.norm.cdf((edges[j + 1] - m) / tsd)
        # everything below the bottom cell stays in it
        lo_ = np.where(j == 0, 0.0, stats.norm.cdf((edges[j] - m) / tsd))
        rows.append(i)
        cols.append(j)
        vals.append(hi - lo_)
    P = sparse.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                          shape=(n, n))
    L = spsolve((sparse.identity(n, format="csr") - P).tocsc(), np.ones(n))
    start = int(np.searchsorted(edges, 0.0) - 1)
    return float(L[min(max(start, 0), n - 1)])


def simulate_delays(s, h, a, runs, rng):
    """Monte Carlo of the delays as the chains define them: both detectors at
    rest (``S = 0``, ``x = 0``) when the changed signal starts."""
    ph_d, lp_d = [], []
    for _ in range(runs):
        y = rng.standard_normal(4000) + s
        p = PageHinkley(h)
        ph_d.append(next(i for i, v in enumerate(y)
                         if p.update(mean_increment(v, 0.0, s, 1.0))) + 1)
        x = 0.0
        for i, v in enumerate(y):
            x = a * x + (1.0 - a) * v
            if x > 0.5 * s:
                break
        lp_d.append(i + 1)
    return ph_d, lp_d


def match(fun, grid, target):
    """The parameter on ``grid``'s bracket where the false-alarm time is ``target``."""
    vals = [fun(p) for p in grid]
    i = next(i for i, v in enumerate(vals) if v > target)
    return optimize.brentq(lambda p: math.log(fun(p)) - math.log(target), grid[i - 1],
                           grid[i], xtol=1e-10)


def main(argv=None):
    args = parse_args(__doc__.splitlines()[0], argv)
    rng = np.random.default_rng(args.seed)
    npts = 6 if args.quick else 14
    roc = {}
    for s in SNRS:
        hs = np.linspace(1.0, 12.0 if s < 1 else 22.0, npts)
        ph = [{"h": float(h), "t_d": ph_arl(s, h, True), "log10_t_f": math.log10(ph_arl(s, h, False))}
              for h in hs]
        As = 1.0 - np.geomspace(0.5, 0.004 if s < 1 else 0.01, npts)
        lp = [{"a": float(a), "t_d": lowpass_arl(a, s, True),
               "log10_t_f": math.log10(lowpass_arl(a, s, False)),
               "rise_time": math.log(0.5) / math.log(a)} for a in As]
        # beyond ~1e12 samples the chain's solve has no digits left
        lp = [p for p in lp if p["log10_t_f"] < MAX_LOG10_TF]
        ph = [p for p in ph if p["log10_t_f"] < MAX_LOG10_TF]
        roc[str(s)] = {"page_hinkley": ph, "lowpass": lp}

    # equal false-alarm time: the thesis's 6e6 samples
    equal = {}
    for s in SNRS:
        h = match(lambda h: ph_arl(s, h, False), np.arange(2.0, 26.0, 2.0), TARGET_TF)
        a = match(lambda a: lowpass_arl(a, s, False), 1.0 - np.geomspace(0.7, 0.002, 14),
                  TARGET_TF)
        equal[str(s)] = {"ph_threshold": h, "ph_delay": ph_arl(s, h, True),
                         "ph_delay_wald": wald_delay(h, 0.5 * s * s),
                         "lowpass_a": a, "lowpass_delay": lowpass_arl(a, s, True),
                         "lowpass_rise_time": math.log(0.5) / math.log(a)}

    # the thesis's own parameters: PH h = 15 on s = 1; the lag a = 0.98
    thesis = {"ph_h15_t_f_markov": ph_arl(1.0, 15.0, False),
              "ph_h15_t_f_wald": wald_false_alarm_time(15.0, 0.5),
              "ph_h15_t_d_markov": ph_arl(1.0, 15.0, True),
              "ph_h15_t_d_wald": wald_delay(15.0, 0.5),
              "lowpass_a098_t_f_markov": lowpass_arl(0.98, 1.0, False),
              "lowpass_a098_t_d_markov": lowpass_arl(0.98, 1.0, True),
              "lowpass_a098_rise_time": math.log(0.5) / math.log(0.98)}

    runs = 300 if args.quick else 3000
    ph_d, lp_d = simulate_delays(1.0, 15.0, 0.98, runs, rng)
    mc = {"runs": runs, "ph_h15_mean_delay": float(np.mean(ph_d)),
          "ph_h15_delay_se": float(np.std(ph_d) / math.sqrt(len(ph_d))),
          "lowpass_a098_mean_delay": float(np.mean(lp_d)),
          "lowpass_a098_delay_se": float(np.std(lp_d) / math.sqrt(len(lp_d)))}
    # Monte Carlo of both false-alarm chains where runs are short enough to simulate
    fa_ph, fa_lp = [], []
    for _ in range(200 if args.quick else 1000):
        p, n = PageHinkley(4.0), 0
        while not p.update(mean_increment(rng.standard_normal(), 0.0, 1.0, 1.0)):
            n += 1
        fa_ph.append(n + 1)
        x, n = 0.0, 0
        while True:
            x = 0.8 * x + 0.2 * rng.standard_normal()
            n += 1
            if x > 0.5:
                break
        fa_lp.append(n)
    mc["ph_h4_t_f"] = {"simulated": float(np.mean(fa_ph)),
                       "se": float(np.std(fa_ph) / math.sqrt(len(fa_ph))),
                       "markov": ph_arl(1.0, 4.0, False)}
    mc["lowpass_a08_t_f"] = {"simulated": float(np.mean(fa_lp)),
                             "se": float(np.std(fa_lp) / math.sqrt(len(fa_lp))),
                             "markov": lowpass_arl(0.8, 1.0, False)}

    fig, ax = plt.subplots(2, 2, figsize=(11, 8))
    for s in SNRS:
        r = roc[str(s)]
        ax[0, 0].plot([p["t_d"] for p in r["page_hinkley"]],
                      [p["log10_t_f"] for p in r["page_hinkley"]], "o-", ms=3, label=f"s={s}")
        ax[0, 1].plot([p["t_d"] for p in r["lowpass"]],
                      [p["log10_t_f"] for p in r["lowpass"]], "o-", ms=3, label=f"s={s}")
    for a_ in ax[0]:
        a_.set_xlabel("mean time to detection t_d (samples)")
        a_.set_ylabel("log10 mean time to false alarm t_f")
        a_.set_xlim(0, 80)
        a_.legend()
    ax[0, 0].set_title("Page-Hinkley ROC (Fig 6.3)")
    ax[0, 1].set_title("low-pass + threshold ROC (Fig 6.5)")
    y = np.random.default_rng(args.seed + 1).standard_normal(250)
    y[126:] += 1.0
    p, S, alarm = PageHinkley(15.0), [], None
    for i, v in enumerate(y):
        if p.update(mean_increment(v, 0.0, 1.0, 1.0)) and alarm is None:
            alarm = i
        S.append(p.statistic)
    x, X = 0.0, []
    for v in y:
        x = 0.98 * x + 0.02 * v
        X.append(x)
    ax[1, 0].plot(y, lw=0.6, color="0.6", label="signal")
    ax[1, 0].plot(S, label="PH statistic")
    ax[1, 0].axhline(15.0, ls="--", color="k")
    ax[1, 0].axvline(126, color="r", lw=0.8)
    ax[1, 0].set_title(f"Fig 6.4: change at 126, PH alarm at {alarm}")
    ax[1, 0].legend()
    lp_alarm = next((i for i, v in enumerate(X) if v > 0.5), None)
    ax[1, 1].plot(X, label="lag a=0.98")
    ax[1, 1].axhline(0.5, ls="--", color="k")
    ax[1, 1].axvline(126, color="r", lw=0.8)
    ax[1, 1].set_title(f"Fig 6.6: same signal, low-pass alarm at {lp_alarm}")
    ax[1, 1].legend()
    fig.tight_layout()
    write_result(args, "ph_vs_lowpass", {"roc": roc, "equal_false_alarm": equal,
                                         "target_t_f": TARGET_TF, "thesis_parameters": thesis,
                                         "monte_carlo": mc}, fig)


if __name__ == "__main__":
    main()
