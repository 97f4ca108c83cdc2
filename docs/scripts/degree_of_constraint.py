"""Degree-of-constraint confusion with blocks of 25 samples (thesis §8.2).

For each number of constraints 0-3, blocks of 25 samples (0.1 s at 250 Hz) of a
point moved by hand (:func:`featuregraph.projection.sensing.constraint_block`)
are classified by the largest reciprocal maximum-likelihood score ``l_k``
(:func:`featuregraph.runtime.constraint_mle.degree_of_constraint`).  Three
velocities feed the friction filter: the motion's own (what a good velocity
sensor gives), positions differenced over 8 samples (32 ms, the observer's), and
the RTS smoother of :mod:`featuregraph.runtime.velocity`.  The error budget of
one constraint: each velocity's direction error on one-constraint blocks, and
the diagonal when the motion's own velocity gets white noise of a known angle
(how good a velocity the test needs).  The thesis (400 blocks per class from
its hand-guided data): diagonal 1.00 / 0.97 / 0.97 / 1.00.
"""

from __future__ import annotations

import math

import matplotlib.pyplot as plt
import numpy as np
from _common import parse_args, write_result
from constraint_tables import MIN_SPEED, SPAN, SW, SX, TREMOR_RHO, span_velocity

from featuregraph.projection.sensing import constraint_block
from featuregraph.runtime.constraint_mle import degree_of_constraint
from featuregraph.runtime.velocity import smoothed_velocity

THESIS = [[1.00, 0.00, 0.00, 0.00], [0.00, 0.97, 0.03, 0.00], [0.00, 0.00, 0.97, 0.03],
          [0.00, 0.00, 0.00, 1.00]]


#: The hand's tremor: its velocity's white innovation per sample
#: (``constraint_block``'s ``tremor_step`` through the AR(1) of TREMOR_RHO).
TREMOR_STEP = 1.5e-5
HAND_ACCELERATION = TREMOR_STEP * math.sqrt(1.0 - TREMOR_RHO ** 2)
#: Direction noise added to the motion's own velocity (degrees, rms per sample).
NOISE_DEG = (0.0, 1.0, 2.0, 4.0, 8.0)


def smoothed(X):
    """The RTS velocity and its friction gate (3 of its own sigma)."""
    V, v_sigma = smoothed_velocity(X, SX, HAND_ACCELERATION)
    return V, 3.0 * float(np.median(v_sigma))


def direction_error_deg(V_est, V, normals):
    """Per-sample angle between two velocities in the tangent space."""
    T = np.linalg.svd(normals)[0][:, normals.shape[1]:]
    a, b = V_est @ T, V @ T
    c = np.einsum("ij,ij->i", a, b) / np.linalg.norm(a, axis=1) / np.linalg.norm(b, axis=1)
    return np.degrees(np.arccos(np.clip(c, -1.0, 1.0)))


def noisy(rng, V, deg):
    """``V`` turned by white noise of ``deg`` rms per tangent direction."""
    s = np.linalg.norm(V, axis=1, keepdims=True) * math.radians(deg) / math.sqrt(2.0)
    return V + s * rng.standard_normal(V.shape)


def classify(b, V, gate):
    return degree_of_constraint(b["position"], b["force"], SX, SW, velocity=V,
                                min_speed=gate)[0]


def error_budget(rng, blocks):
    """One constraint: direction errors of each velocity, and the diagonal against
    a known direction noise."""
    errs = {"differenced": [], "smoothed": []}
    right = {deg: 0 for deg in NOISE_DEG}
    for _ in range(blocks):
        b = constraint_block(rng, 1, n=25, position_sigma=SX, force_sigma=SW,
                             tremor_correlation=TREMOR_RHO)
        errs["differenced"].append(direction_error_deg(span_velocity(b["position"]),
                                                       b["velocity"], b["normals"]))
        errs["smoothed"].append(direction_error_deg(smoothed(b["position"])[0],
                                                    b["velocity"], b["normals"]))
        for deg in NOISE_DEG:
            right[deg] += classify(b, noisy(rng, b["velocity"], deg), 0.0) == 1
    out = {}
    for name, e in errs.items():
        e = np.concatenate(e)
        out[f"{name}_direction_error_deg"] = {
            "median": round(float(np.median(e)), 2), "rms": round(float(np.sqrt(np.mean(e * e))), 2)}
    out["one_constraint_vs_direction_noise"] = [
        {"noise_deg": deg, "diagonal": right[deg] / blocks} for deg in NOISE_DEG]
    return out


def main(argv=None):
    args = parse_args(__doc__.splitlines()[0], argv)
    rng = np.random.default_rng(args.seed)
    blocks = 20 if args.quick else 400
    conf = {"true_velocity": np.zeros((4, 4)), "differenced_velocity": np.zeros((4, 4)),
            "smoothed_velocity": np.zeros((4, 4)),
            "differenced_velocity_50": np.zeros((4, 4)),
            "differenced_velocity_100": np.zeros((4, 4))}
    for k in range(4):
        for _ in range(blocks):
            b = constraint_block(rng, k, n=25, position_sigma=SX, force_sigma=SW,
                                 tremor_correlation=TREMOR_RHO)
            X, W = b["position"], b["force"]
            for name, (V, gate) in (("true_velocity", (b["velocity"], 0.0)),
                                    ("differenced_velocity", (span_velocity(X), MIN_SPEED)),
                                    ("smoothed_velocity", smoothed(X))):
                conf[name][k, classify(b, V, gate)] += 1
            for n in (50, 100):
                b = constraint_block(rng, k, n=n, position_sigma=SX, force_sigma=SW,
                                     tremor_correlation=TREMOR_RHO)
                conf[f"differenced_velocity_{n}"][k, degree_of_constraint(
                    b["position"], b["force"], SX, SW, velocity=span_velocity(b["position"]),
                    min_speed=MIN_SPEED)[0]] += 1
    out = {}
    budget = error_budget(rng, blocks)
    fig, ax = plt.subplots(1, 5, figsize=(20, 4.8))
    for a_, (name, C) in zip(ax, conf.items()):
        C = C / blocks
        out[name] = {"confusion": C.round(4).tolist(), "diagonal": np.diag(C).round(4).tolist(),
                     "accuracy": float(np.trace(C) / 4)}
        a_.imshow(C, vmin=0, vmax=1, cmap="Blues")
        for i in range(4):
            for j in range(4):
                a_.text(j, i, f"{C[i, j]:.2f}", ha="center", va="center",
                        color="w" if C[i, j] > 0.5 else "k")
        a_.set_xticks(range(4))
        a_.set_yticks(range(4))
        a_.set_xlabel("chosen number of constraints")
        a_.set_ylabel("true number of constraints")
        a_.set_title(name.replace("_", " ") + ("" if name[-1].isdigit() else " 25") +
                     " samples", fontsize=9)
    fig.tight_layout(pad=1.2)
    write_result(args, "degree_of_constraint", {"blocks_per_class": blocks, "block_samples": 25,
                                                "velocity_span": SPAN, "thesis": THESIS,
                                                "hand_acceleration": HAND_ACCELERATION,
                                                "error_budget": budget, **out}, fig)


if __name__ == "__main__":
    main()
