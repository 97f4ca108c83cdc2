"""Cartesian constraint estimation accuracy with 0-3 constraints (thesis §8.1.1.2,
Tables 8.1-8.5, Figs 8.1-8.2).

The thesis's experiment, in simulation: for each number of constraints, four
hand-guided runs of 400 samples at 250 Hz on the same constraint frame
(:func:`featuregraph.projection.sensing.constraint_block`: 10 mm/s drift plus
tremor, 0.2 N normal push, Coulomb friction 0.3, the low-passed sensor noise
1e-5 m / 2.6e-3 N) are lumped into a block of 1600; examples of ``n`` samples are
drawn from it at random, ten per sample size, and the estimated projection
``P_hat`` is compared with the true ``P`` by the smallest singular value of
``P_hat^T P``: the deviation ``1 - sigma_min`` is summarised as a log-normal
(mean ``mu`` and standard deviation of its log) and as the equivalent mean
angular error ``acos(1 - exp(mu))``.

Estimators:

* *stiffness*: ``P_hat`` = the eigenvectors of the joint scatter matrix (eq.
  8.19) with the ``d`` smallest eigenvalues (eq. 8.18-8.20, no reciprocity),
  with and without the friction filter (eq. 8.29) - Tables 8.1, 8.2;
* *constraint*: the reciprocal maximum-likelihood frame for the known number of
  constraints (eq. 8.22-8.24, :func:`featuregraph.runtime.constraint_mle.estimate_frame`)
  from positions and forces with and without friction compensation, and from
  velocities and forces with it - Tables 8.3, 8.4, 8.5.

The velocities (for friction compensation and velocity-based estimation) are
differences of the noisy positions over 8 samples (32 ms, the observer's
velocity span), as a real system has them; friction is compensated only above
three times their noise (at rest static friction has no direction).  The hand's
tremor is smooth (AR(1) steps, coefficient 0.9).  Two conditions: *flat* (every run on
the exact frame) and *tilted* (each of the four runs on the frame turned by a
random rotation of ``TILT_DEG`` standard deviation: the 1-2 degrees of kinematic
error and surface slope the thesis found in its data).
"""

from __future__ import annotations

import math

import matplotlib.pyplot as plt
import numpy as np
from _common import parse_args, write_result
from scipy.spatial.transform import Rotation

from featuregraph.projection.sensing import constraint_block, random_frame
from featuregraph.runtime.constraint_mle import estimate_frame, scatter_matrix
from featuregraph.runtime.components import complement as _complement

SX, SW = 1e-5, 0.0026
D = 3
SPAN = 8
TILT_DEG = 1.0
#: AR(1) coefficient of the hand's tremor steps (smooth at 250 Hz).
TREMOR_RHO = 0.9
#: Noise of a velocity differenced over SPAN samples, and the friction gate (3 sigma).
V_SIGMA = SX * math.sqrt(2.0) / SPAN
MIN_SPEED = 3.0 * V_SIGMA
METHODS = {
    "stiffness_friction": "Table 8.1: stiffness, position + force, friction compensated",
    "stiffness_raw": "Table 8.2: stiffness, position + force, no compensation",
    "constraint_friction": "Table 8.3: constraint, position + force, friction compensated",
    "constraint_raw": "Table 8.4: constraint, position + force, no compensation",
    "constraint_velocity": "Table 8.5: constraint, velocity + force, friction compensated",
}
THESIS_DEG = {
    "stiffness_friction": [0.34, 6.34, 11.0, 0.53],
    "stiffness_raw": [0.40, 78.2, 33.7, 0.55],
    "constraint_friction": [0.0, 1.2, 0.5, 0.0],
    "constraint_raw": [0.0, 1.34, 0.5, 0.0],
    "constraint_velocity": [0.0, 0.43, 0.59, 0.0],
}


def projection(N, T):
    """``blockdiag(N, T)``: the 2d x d projection of eq. 8.21."""
    P = np.zeros((2 * D, D))
    k = N.shape[1]
    P[:D, :k] = N
    P[D:, k:] = T
    return P


def deviation(P_hat, P):
    """``1 - sigma_min(P_hat^T P)`` (0 for identical subspaces)."""
    s = np.linalg.svd(P_hat.T @ P, compute_uv=False)
    return max(1.0 - float(s.min()), 1e-16)


def span_velocity(X, span=SPAN):
    """Per-sample velocity from positions ``span`` samples apart (one-sided at the ends)."""
    n = len(X)
    i = np.arange(n)
    lo = np.clip(i - span // 2, 0, n - 1)
    hi = np.clip(lo + span, 0, n - 1)
    lo = np.clip(hi - span, 0, n - 1)
    return (X[hi] - X[lo]) / (hi - lo)[:, None]


def lumped_block(rng, k, frame, tilt_deg):
    """Four runs of 400 samples on one frame (each turned by a random ``tilt_deg``
    rotation); positions, forces, velocities."""
    Xs, Ws, Vs = [], [], []
    for _ in range(4):
        turn = Rotation.from_rotvec(np.radians(tilt_deg) * rng.standard_normal(3)).as_matrix()
        b = constraint_block(rng, k, n=400, d=D, position_sigma=SX, force_sigma=SW,
                             frame=turn @ frame, tremor_correlation=TREMOR_RHO)
        Xs.append(b["position"])
        Ws.append(b["force"])
        Vs.append(span_velocity(b["position"]))
    return np.vstack(Xs), np.vstack(Ws), np.vstack(Vs)


def estimate(method, k, X, W, V):
    if method.startswith("stiffness"):
        I = scatter_matrix(X, W, SX, SW, velocity=V, friction=method.endswith("friction"))
        w, E = np.linalg.eigh(I)
        return E[:, :D]
    if k in (0, D):
        return None                       # the frame is fixed: nothing to estimate
    if method == "constraint_velocity":
        N, _ = estimate_frame(V, W, k, V_SIGMA, SW, velocity=V, centre=False,
                              min_speed=MIN_SPEED)
    else:
        N, _ = estimate_frame(X, W, k, SX, SW, velocity=V,
                              friction=method == "constraint_friction", min_speed=MIN_SPEED)
    return projection(N, _complement(N, D))


def run_condition(rng, sizes, frames, examples, tilt_deg):
    logdev = {m: {k: {n: [] for n in sizes} for k in range(D + 1)} for m in METHODS}
    for k in range(D + 1):
        for _ in range(frames):
            R = random_frame(rng, D)
            P = projection(R[:, :k], R[:, k:])
            X, W, V = lumped_block(rng, k, R, tilt_deg)
            for n in sizes:
                for _ in range(examples):
                    idx = np.sort(rng.choice(len(X), size=n, replace=False))
                    for m in METHODS:
                        Ph = estimate(m, k, X[idx], W[idx], V[idx])
                        if Ph is not None:
                            logdev[m][k][n].append(math.log(deviation(Ph, P)))
    tables = {}
    for m in METHODS:
        rows = []
        for k in range(D + 1):
            allv = [v for n in sizes for v in logdev[m][k][n]]
            if not allv:
                rows.append({"constraints": k, "mu": None, "sigma": None,
                             "mean_angle_deg": 0.0, "per_size_deg": None,
                             "thesis_deg": THESIS_DEG[m][k]})
                continue
            mu = float(np.mean(allv))
            per = {str(n): _angle(float(np.mean(logdev[m][k][n]))) for n in sizes}
            rows.append({"constraints": k, "mu": mu, "sigma": float(np.std(allv)),
                         "mean_angle_deg": _angle(mu), "per_size_deg": per,
                         "thesis_deg": THESIS_DEG[m][k]})
        tables[m] = {"title": METHODS[m], "rows": rows}
    return tables


def _angle(mu):
    """The equivalent mean angular error of a log-normal deviation with log-mean ``mu``."""
    return math.degrees(math.acos(max(-1.0, 1.0 - math.exp(mu))))


def main(argv=None):
    args = parse_args(__doc__.splitlines()[0], argv)
    rng = np.random.default_rng(args.seed)
    sizes = (25, 100, 400) if args.quick else (10, 25, 50, 100, 200, 400, 800, 1600)
    frames = 1 if args.quick else 5
    examples = 4 if args.quick else 10
    conditions = {"flat": run_condition(rng, sizes, frames, examples, 0.0),
                  "tilted": run_condition(rng, sizes, frames, examples, TILT_DEG)}
    fig, ax = plt.subplots(2, 2, figsize=(11, 8))
    for row, cond in zip(ax, conditions):
        for a_, k in zip(row, (1, 2)):
            for m in METHODS:
                per = conditions[cond][m]["rows"][k]["per_size_deg"]
                a_.loglog(sizes, [per[str(n)] for n in sizes], "o-", ms=3, label=m)
            a_.set_xlabel("samples per example")
            a_.set_ylabel("equivalent mean angular error (deg)")
            a_.set_title(f"{cond}: {k} constraint{'s' if k > 1 else ''} (Figs 8.1, 8.2)")
            a_.grid(True, which="both", lw=0.3)
    ax[0, 0].legend(fontsize=7)
    fig.tight_layout()
    write_result(args, "constraint_tables", {"conditions": conditions, "sizes": list(sizes),
                                             "frames": frames, "examples": examples,
                                             "tilt_deg": TILT_DEG, "velocity_span": SPAN}, fig)


if __name__ == "__main__":
    main()
