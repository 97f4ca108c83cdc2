"""Hand-made sensor traces with true labels (the simulator arrives with issue 6)."""

from __future__ import annotations

import math

import numpy as np

__all__ = ["guarded_corner_trace", "write_trace"]


def guarded_corner_trace(seed=0, rate=1000.0, position_sigma=2e-5, force_sigma=0.005,
                         mu=0.2):
    """The three guarded moves of Fig 9.5 on the bundled guarded-corner world.

    Free space -> table (Z) -> the wall-x front face (YZ) -> the corner (3), with
    the commanded actions down, to-wall, to-corner; contact forces are the
    quasi-static ones (normal push, Coulomb friction opposing the sliding); the
    force noise grows with motion (energy x2 free, x4 in sliding contact) and an
    impact rings for 20 ms on every contact gained (+3 in log-energy, decaying).

    Returns
    -------
    dict
        ``t``, ``position`` (n, 3), ``force`` (n, 3), ``action`` and ``label``
        lists, and ``changes`` (the raw indices of the true transitions).
    """
    rng = np.random.default_rng(seed)
    r = 0.005
    z0, yw, xw = r, -0.08 + r, 0.07 - r
    phases = []        # (duration, start, end, force, label, action, noise, impact)

    def add(dur, a, b, f, label, action, noise=1.0, impact=False):
        phases.append((dur, np.array(a, float), np.array(b, float), np.array(f, float),
                       label, action, noise, impact))

    p0 = [0.04, -0.05, 0.03]
    add(0.2, p0, p0, [0, 0, 0], "free#0|f", "down")
    add(2.5, p0, [0.04, -0.05, z0], [0, 0, 0], "free#0|m", "down", math.sqrt(2))
    add(0.4, [0.04, -0.05, z0], [0.04, -0.05, z0], [0, 0, 0.2], "F0.10|f", "down",
        impact="free#0>F0.10|i")
    add(2.5, [0.04, -0.05, z0], [0.04, yw, z0], [0, mu * 0.2, 0.2], "F0.10|m", "to-wall", 2.0)
    add(0.4, [0.04, yw, z0], [0.04, yw, z0], [0, 0.1, 0.2], "F0.10+F1.6#0|f", "to-wall",
        impact="F0.10>F0.10+F1.6#0|i")
    add(2.5, [0.04, yw, z0], [xw, yw, z0], [-mu * 0.25, 0.05, 0.2], "F0.10+F1.6#0|m",
        "to-corner", 2.0)
    add(0.5, [xw, yw, z0], [xw, yw, z0], [-0.1, 0.05, 0.2], "F0.10+F1.6+F2.0|f", "to-corner",
        impact="F0.10+F1.6#0>F0.10+F1.6+F2.0|i")
    ts, P, F, acts, labels, changes = [], [], [], [], [], []
    k = 0
    for dur, a, b, f, label, action, noise, impact in phases:
        n = int(round(dur * rate))
        changes.append(k)
        for i in range(n):
            s = i / n
            ts.append(k / rate)
            P.append(a + s * (b - a) + position_sigma * rng.standard_normal(3))
            amp = noise
            lab = label
            if impact and i < 0.02 * rate:
                amp = math.exp(3.0 * (1.0 - i / (0.02 * rate)))
                lab = impact
            F.append(f + force_sigma * amp * rng.standard_normal(3))
            acts.append(action)
            labels.append(lab)
            k += 1
    return {"t": np.array(ts), "position": np.array(P), "force": np.array(F),
            "action": acts, "label": labels, "changes": changes[1:]}


def write_trace(path, tr, with_action=True, with_label=True):
    cols = ["t", "x", "y", "z", "fx", "fy", "fz"]
    if with_action:
        cols.append("action")
    if with_label:
        cols.append("label")
    with open(path, "w") as fh:
        fh.write(",".join(cols) + "\n")
        for i in range(len(tr["t"])):
            row = [repr(float(tr["t"][i]))] + [repr(float(v)) for v in tr["position"][i]] + \
                [repr(float(v)) for v in tr["force"][i]]
            if with_action:
                row.append(tr["action"][i])
            if with_label:
                row.append(tr["label"][i])
            fh.write(",".join(row) + "\n")
