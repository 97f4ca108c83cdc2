"""Round parts as a CAD export gives them: a round peg and a block with a round,
chamfered bore, tessellated by manifold3d at a chosen number of segments per
circle (issue 27's worlds), for the tests and the benchmarks.

The block is 60 x 60 x 30 mm with its top at z = 0; the bore has radius
10.5 mm and is 20 mm deep, its rim chamfered 2 mm at 45 degrees (cube less
cylinder less cone).  The peg has radius 10 mm and is 30 mm long, centred on
its body frame's origin.
"""

from __future__ import annotations

import numpy as np

__all__ = ["R_BORE", "R_PEG", "bore_mesh", "peg_mesh", "round_peg_world"]

R_BORE, R_PEG = 0.0105, 0.01


def _arrays(m):
    m = m.to_mesh64()
    return np.asarray(m.vert_properties[:, :3], float), np.asarray(m.tri_verts, int)


def bore_mesh(segments, chamfer=True):
    """``(vertices, faces)`` of the block with its bore."""
    import manifold3d as mf
    block = mf.Manifold.cube([0.06, 0.06, 0.03], center=True).translate([0, 0, -0.015])
    part = block - mf.Manifold.cylinder(0.04, R_BORE, R_BORE, segments, True)
    if chamfer:
        part = part - mf.Manifold.cylinder(0.004, R_BORE - 0.002, R_BORE + 0.002, segments,
                                           True).translate([0, 0, -0.002])
    return _arrays(part)


def peg_mesh(segments):
    """``(vertices, faces)`` of the peg, its axis on z."""
    import manifold3d as mf
    return _arrays(mf.Manifold.cylinder(0.03, R_PEG, R_PEG, segments, True))


def round_peg_world(segments, chamfer=True, start=(0.001, 0.0, 0.025)):
    """The world document: the peg 10 mm above the block, 1 mm off the axis
    (sigma 1 mm), the controller and sensor of the bundled ``square-peg``:
    ``insert`` (0.2 N down), ``insert-pressed`` (and 0.05 N along +x) and ``stop``."""
    V, F = peg_mesh(segments)
    B, G = bore_mesh(segments, chamfer)
    return {"format": "featuregraph.world", "version": 1, "name": f"round-peg-{segments}",
            "dimension": 3,
            "moving": {"shape": "polyhedron", "vertices": V.tolist(), "faces": F.tolist()},
            "obstacles": [{"name": "block", "vertices": B.tolist(), "faces": G.tolist()}],
            "start": {"pose": [float(v) for v in start], "sigma": [0.001] * 3},
            "friction": 0.2,
            "controller": {"type": "generalized-damper", "damping": [20.0] * 3,
                           "cone_half_angle_deg": 3.0},
            "actions": [{"name": "insert", "force": [0.0, 0.0, -0.2]},
                        {"name": "insert-pressed", "force": [0.05, 0.0, -0.2]},
                        {"name": "stop", "force": [0.0, 0.0, 0.0]}],
            "sensor": {"rate_hz": 1000, "force_sigma": 0.005, "position_sigma": 2e-5}}
