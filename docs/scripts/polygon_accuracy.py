"""Polygon type B and BB estimator accuracy against contact length x SNR (thesis
§8.1.3.5, Figs 8.4 and 8.5).

As the thesis's experiment: a desired random motion (unit translational steps,
a rotation walk spanning +-0.3 rad) is turned into the energy-minimising motion
on the contacts (rotational stiffness ``L^2``: turning costs what moving the
contact vertex does, so the rotation spans the range at every length), the contact wrench pushes along the cotangents, and noise is added to
the twist along the cotangents and to the wrench along the tangents
(:func:`featuregraph.projection.sensing.polygon_contact_block`, 100 samples).
The thesis set the noise to the signal's variance times a factor (0.707 ... 1e-4);
here ``SNR`` is the signal's rms over the noise's standard deviation (1.41 ...
1e4, the same grid).  The contact vector - the vertex's distance from the body
frame - has lengths 1, 2, 8, 16, 32, 64.

* Type B: :func:`featuregraph.runtime.constraint_mle.estimate_type_b`; errors:
  the normal's angle and ``|p_hat - p| / |p|``.
* Type BB (two perpendicular walls, vertices at the same distance): the
  tangent-space tableau (eq. 8.50,
  :func:`~featuregraph.runtime.constraint_mle.estimate_bb_tableau`), compared row
  by row as the thesis did: the first two entries of rows 1 and 2 as vectors,
  the larger relative error and the larger angle between them.
"""

from __future__ import annotations

import math

import matplotlib.pyplot as plt
import numpy as np
from _common import parse_args, write_result

from featuregraph.projection.sensing import polygon_contact_block
from featuregraph.runtime.constraint_mle import bb_tangent, estimate_bb_tableau, estimate_type_b

LENGTHS = (1.0, 2.0, 8.0, 16.0, 32.0, 64.0)
NOISE_FACTORS = (0.707, 0.1, 0.01, 0.001, 0.0001)


def true_tableau(contacts):
    th = np.linspace(-0.3, 0.3, 9)
    F = np.stack([np.cos(th), np.sin(th), np.ones_like(th)], 1)
    J = np.array([bb_tangent(contacts, t) for t in th])
    JT = np.linalg.lstsq(F, J, rcond=None)[0].T
    return JT / JT[2, 2]


def _angle(u, v):
    c = float(u @ v) / (np.linalg.norm(u) * np.linalg.norm(v))
    return math.degrees(math.acos(max(-1.0, min(1.0, c))))


def main(argv=None):
    args = parse_args(__doc__.splitlines()[0], argv)
    rng = np.random.default_rng(args.seed)
    trials = 3 if args.quick else 20
    lengths = (1.0, 16.0, 64.0) if args.quick else LENGTHS
    factors = (0.1, 0.001) if args.quick else NOISE_FACTORS
    rows = {"B": [], "BB": []}
    for L in lengths:
        for fac in factors:
            snr = 1.0 / fac
            eb = {"angle": [], "position": []}
            ebb = {"angle": [], "position": []}
            for _ in range(trials):
                phi = rng.uniform(-math.pi, math.pi)
                a = rng.uniform(0, 2 * math.pi)
                p = L * np.array([math.cos(a), math.sin(a)])
                b = polygon_contact_block(rng, [(phi, p)], n=100, snr=snr,
                                          rotational_stiffness=L * L)
                ph, pe = estimate_type_b(b["theta"], b["twist"], b["wrench"],
                                         b["sigma_twist"], b["sigma_wrench"])
                d = math.atan2(math.sin(ph - phi), math.cos(ph - phi))
                eb["angle"].append(abs(math.degrees(d)))
                eb["position"].append(float(np.linalg.norm(pe - p) / L))
                a2 = rng.uniform(0, 2 * math.pi)
                q = L * np.array([math.cos(a2), math.sin(a2)])
                cont = [(phi, p), (phi + math.pi / 2, q)]
                b = polygon_contact_block(rng, cont, n=100, snr=snr,
                                          rotational_stiffness=L * L)
                J = estimate_bb_tableau(b["theta"], b["twist"], b["wrench"],
                                        b["sigma_twist"], b["sigma_wrench"])
                JT = true_tableau(cont)
                ebb["angle"].append(max(_angle(J[i, :2], JT[i, :2]) for i in (0, 1)))
                ebb["position"].append(max(float(np.linalg.norm(J[i, :2] - JT[i, :2]) /
                                                 np.linalg.norm(JT[i, :2])) for i in (0, 1)))
            for key, e in (("B", eb), ("BB", ebb)):
                rows[key].append({"length": L, "snr": snr, "length_x_snr": L * snr,
                                  "mean_angle_deg": float(np.mean(e["angle"])),
                                  "median_angle_deg": float(np.median(e["angle"])),
                                  "mean_relative_position": float(np.mean(e["position"])),
                                  "median_relative_position": float(np.median(e["position"]))})
    fig, ax = plt.subplots(2, 2, figsize=(11, 8))
    for r, key in enumerate(("B", "BB")):
        for L in lengths:
            sel = [row for row in rows[key] if row["length"] == L]
            x = [row["length_x_snr"] for row in sel]
            ax[r, 0].loglog(x, [row["median_angle_deg"] for row in sel], "o-", ms=4,
                            label=f"length {L:g}")
            ax[r, 1].loglog(x, [row["median_relative_position"] for row in sel], "o-", ms=4,
                            label=f"length {L:g}")
        ax[r, 0].legend(fontsize=6)
        ax[r, 0].set_ylabel("angular error (deg, median)")
        ax[r, 1].set_ylabel("relative position error (median)")
        for a_ in ax[r]:
            a_.set_xlabel("contact length x SNR")
            a_.grid(True, which="both", lw=0.3)
            a_.set_title(f"type {key} (Fig {'8.4' if key == 'B' else '8.5'})")
    fig.tight_layout()
    write_result(args, "polygon_accuracy", {"trials": trials, "samples": 100, **rows}, fig)


if __name__ == "__main__":
    main()
