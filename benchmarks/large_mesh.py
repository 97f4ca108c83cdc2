"""A real part's size: a plate of chamfered bores against a 100-vertex peg; prints JSON.

Usage: python benchmarks/large_mesh.py [--quick] [--limit-s S]

The obstacle is a 30 mm plate with k x k round bores (radius 10.5 mm, 20 mm
deep, chamfered 2 mm at 45 degrees, 40 mm apart), tessellated by manifold3d at
``segments`` per circle; the body a 50-segment peg (radius 10 mm, 30 mm long:
100 vertices, 196 triangles), starting over a bore.  Sizes, smallest first:
(64 segments, 2 x 2 bores: 1 548 triangles), (128, 2 x 2: 3 084), and (192,
3 x 3: 10 380 triangles, issue 27's "10 000-triangle mesh obstacle with a
100-vertex body", goal <= 120 s and <= 2 GB); --quick stops after the first.

Each size is its own process (the work timed inside it, not start-up), with
``load_s`` (reading and checking the world, which makes the C-obstacle's convex
pieces), ``cspace_s`` (compute_cspace), ``peak_rss_mb``, the C-obstacle's
``pieces`` and the C-space's ``manifolds``.  A size that runs over
``--limit-s`` (default 900) is reported as stopped and the larger are skipped.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path

from child import timed_child

__all__ = ["main", "plate_world"]

SIZES = ((64, 2), (128, 2), (192, 3))
GOAL = {"10380 triangles": "load_s + cspace_s <= 120, peak_rss_mb <= 2048"}

CHILD = r"""
import json, resource, sys, time
t0 = time.perf_counter()
import featuregraph as fg
world = fg.load_world(sys.argv[1])
t1 = time.perf_counter()
cs = fg.compute_cspace(world)
t2 = time.perf_counter()
print(json.dumps({"load_s": round(t1 - t0, 2), "cspace_s": round(t2 - t1, 2),
                  "triangles": len(world.obstacles[0].faces),
                  "body_vertices": len(world.moving.vertices),
                  "pieces": len(world.kind.c_obstacles(world)),
                  "manifolds": len(cs.manifolds),
                  "peak_rss_mb": round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
                                       / 1024, 1)}))
"""


def _arrays(m):
    m = m.to_mesh64()
    return m.vert_properties[:, :3].tolist(), m.tri_verts.tolist()


def plate_world(segments, k, body_segments=50):
    """The world document: ``k`` x ``k`` chamfered bores at ``segments``."""
    import manifold3d as mf
    plate = mf.Manifold.cube([0.04 * k, 0.04 * k, 0.03], center=True).translate([0, 0, -0.015])
    for i in range(k):
        for j in range(k):
            at = [(i - (k - 1) / 2) * 0.04, (j - (k - 1) / 2) * 0.04, 0.0]
            plate = plate - mf.Manifold.cylinder(0.04, 0.0105, 0.0105, segments,
                                                 True).translate(at)
            plate = plate - mf.Manifold.cylinder(0.004, 0.0085, 0.0125, segments,
                                                 True).translate([at[0], at[1], -0.002])
    V, F = _arrays(plate)
    PV, PF = _arrays(mf.Manifold.cylinder(0.03, 0.01, 0.01, body_segments, True))
    over = [0.001, 0.0, 0.025] if k % 2 else [0.021, 0.02, 0.025]
    return {"format": "featuregraph.world", "version": 1, "name": f"plate-{segments}-{k}",
            "dimension": 3, "moving": {"shape": "polyhedron", "vertices": PV, "faces": PF},
            "obstacles": [{"name": "plate", "vertices": V, "faces": F}],
            "start": {"pose": over, "sigma": [0.001] * 3}, "friction": 0.2,
            "controller": {"type": "generalized-damper", "damping": [20.0] * 3,
                           "cone_half_angle_deg": 3.0},
            "actions": [{"name": "insert", "force": [0.0, 0.0, -0.2]}],
            "sensor": {"rate_hz": 1000, "force_sigma": 0.005, "position_sigma": 2e-5}}


def _run(segments, k, folder, limit):
    return timed_child(CHILD, plate_world(segments, k),
                       Path(folder) / f"plate-{segments}-{k}.json", limit)


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--limit-s", type=float, default=900.0)
    args = ap.parse_args(argv)
    out = {"sizes": {}, "goal": GOAL}
    with tempfile.TemporaryDirectory() as folder:
        for segments, k in SIZES[:1] if args.quick else SIZES:
            res = _run(segments, k, folder, args.limit_s)
            key = f"{segments} segments, {k}x{k} bores"
            out["sizes"][key] = res
            print(f"{key}: {json.dumps(res)}", file=sys.stderr)
            if "stopped_after_s" in res:
                break
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
