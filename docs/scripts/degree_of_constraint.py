"""Degree-of-constraint confusion with blocks of 25 samples (thesis §8.2).

For each number of constraints 0-3, blocks of 25 samples (0.1 s at 250 Hz) of a
point moved by hand (:func:`featuregraph.projection.sensing.constraint_block`)
are classified by the largest reciprocal maximum-likelihood score ``l_k``
(:func:`featuregraph.runtime.constraint_mle.degree_of_constraint`).  Two
velocities feed the friction filter: the motion's own (what a good velocity
sensor gives) and positions differenced over 8 samples (32 ms).  The thesis
(400 blocks per class from its hand-guided data): diagonal 1.00 / 0.97 / 0.97 / 1.00.
"""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
from _common import parse_args, write_result
from constraint_tables import MIN_SPEED, SPAN, SW, SX, TREMOR_RHO, span_velocity

from featuregraph.projection.sensing import constraint_block
from featuregraph.runtime.constraint_mle import degree_of_constraint

THESIS = [[1.00, 0.00, 0.00, 0.00], [0.00, 0.97, 0.03, 0.00], [0.00, 0.00, 0.97, 0.03],
          [0.00, 0.00, 0.00, 1.00]]


def main(argv=None):
    args = parse_args(__doc__.splitlines()[0], argv)
    rng = np.random.default_rng(args.seed)
    blocks = 20 if args.quick else 400
    conf = {"true_velocity": np.zeros((4, 4)), "differenced_velocity": np.zeros((4, 4)),
            "differenced_velocity_50": np.zeros((4, 4)),
            "differenced_velocity_100": np.zeros((4, 4))}
    for k in range(4):
        for _ in range(blocks):
            b = constraint_block(rng, k, n=25, position_sigma=SX, force_sigma=SW,
                                 tremor_correlation=TREMOR_RHO)
            X, W = b["position"], b["force"]
            for name, V, gate in (("true_velocity", b["velocity"], 0.0),
                                  ("differenced_velocity", span_velocity(X), MIN_SPEED)):
                conf[name][k, degree_of_constraint(X, W, SX, SW, velocity=V,
                                                   min_speed=gate)[0]] += 1
            for n in (50, 100):
                b = constraint_block(rng, k, n=n, position_sigma=SX, force_sigma=SW,
                                     tremor_correlation=TREMOR_RHO)
                conf[f"differenced_velocity_{n}"][k, degree_of_constraint(
                    b["position"], b["force"], SX, SW, velocity=span_velocity(b["position"]),
                    min_speed=MIN_SPEED)[0]] += 1
    out = {}
    fig, ax = plt.subplots(1, 4, figsize=(16, 4))
    for a_, (name, C) in zip(ax, conf.items()):
        C = C / blocks
        out[name] = {"confusion": C.round(4).tolist(), "diagonal": np.diag(C).round(4).tolist(),
                     "accuracy": float(np.trace(C) / 4)}
        a_.imshow(C, vmin=0, vmax=1, cmap="Blues")
        for i in range(4):
            for j in range(4):
                a_.text(j, i, f"{C[i, j]:.2f}", ha="center", va="center",
                        color="w" if C[i, j] > 0.5 else "k")
        a_.set_xlabel("chosen number of constraints")
        a_.set_ylabel("true number of constraints")
        a_.set_title(name.replace("_", " ") + ("" if name[-1].isdigit() else " 25") +
                     " samples", fontsize=9)
    fig.tight_layout()
    write_result(args, "degree_of_constraint", {"blocks_per_class": blocks, "block_samples": 25,
                                                "velocity_span": SPAN, "thesis": THESIS,
                                                **out}, fig)


if __name__ == "__main__":
    main()
