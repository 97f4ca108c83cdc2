"""Frame discrimination error against the angle between two candidate frames
(thesis §8.3, Fig 8.6).

A block of 25 samples on the true frame is scored against two nominal frames -
the true one and one turned by ``delta`` about an axis perpendicular to the first
normal - each with the nominal-frame prior of eq. 8.69-8.70 (15 degrees standard
deviation) and its own maximum-likelihood frame
(:func:`featuregraph.runtime.constraint_mle.estimate_frame` with ``nominal``);
the larger score is the decision.  One and two constraints; velocities
differenced over 8 samples.  The thesis: over 90 % correct at 5 degrees and over
98 % at 20 degrees, more errors with two contacts.
"""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
from _common import parse_args, write_result
from constraint_tables import MIN_SPEED, SW, SX, TREMOR_RHO, span_velocity
from scipy.spatial.transform import Rotation

from featuregraph.projection.sensing import constraint_block, random_frame
from featuregraph.runtime.constraint_mle import estimate_frame

#: Columns: the first normal (z), the axis the alternative turns about (x), then y.
BASE = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]])


def main(argv=None):
    args = parse_args(__doc__.splitlines()[0], argv)
    rng = np.random.default_rng(args.seed)
    angles = (2.0, 5.0, 20.0) if args.quick else (1.0, 2.0, 5.0, 10.0, 15.0, 20.0, 30.0)
    trials = 20 if args.quick else 200
    result = {}
    for k in (1, 2):
        rows = []
        for delta in angles:
            ok = 0
            for _ in range(trials):
                Q = random_frame(rng, 3)
                R = Q @ BASE
                alt = Q @ Rotation.from_euler("x", delta, degrees=True).as_matrix() @ BASE
                b = constraint_block(rng, k, n=25, position_sigma=SX, force_sigma=SW, frame=R,
                                     tremor_correlation=TREMOR_RHO)
                X, W = b["position"], b["force"]
                V = span_velocity(X)
                _, l_true = estimate_frame(X, W, k, SX, SW, velocity=V, nominal=R[:, :k],
                                           min_speed=MIN_SPEED)
                _, l_alt = estimate_frame(X, W, k, SX, SW, velocity=V, nominal=alt[:, :k],
                                          min_speed=MIN_SPEED)
                ok += l_true > l_alt
            rows.append({"angle_deg": delta, "correct": ok / trials,
                         "error": 1.0 - ok / trials})
        result[str(k)] = rows
    fig, ax = plt.subplots(figsize=(6, 4))
    for k, rows in result.items():
        ax.plot([r["angle_deg"] for r in rows], [r["error"] for r in rows], "o-",
                label=f"{k} constraint{'s' if k == '2' else ''}")
    ax.set_xlabel("angle between the candidate frames (deg)")
    ax.set_ylabel("probability of error")
    ax.set_title("Frame discrimination, 25 samples, 15 deg prior (Fig 8.6)")
    ax.axhline(0.10, ls=":", color="0.5")
    ax.axhline(0.02, ls=":", color="0.5")
    ax.legend()
    fig.tight_layout()
    write_result(args, "frame_discrimination", {"trials": trials, "block_samples": 25,
                                                "prior_deg": 15.0, "by_constraints": result,
                                                "thesis": {"5": ">0.90 correct",
                                                           "20": ">0.98 correct"}}, fig)


if __name__ == "__main__":
    main()
