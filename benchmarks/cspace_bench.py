"""Time `compute_cspace` on every bundled world it supports; print JSON.

Usage: python benchmarks/cspace_bench.py [--repeat N]

Reports, per world, the best and median wall time of N runs and the manifold
counts, plus the ratio of each world's time to the gear-shift maze's time in
the same run (machines here are noisy: compare ratios, not seconds).
"""

from __future__ import annotations

import argparse
import json
import statistics
import time

from featuregraph.geometry.cspace import compute_cspace
from featuregraph.geometry.errors import GeometryError
from featuregraph.geometry.world import load_world
from featuregraph.worlds import bundled_world_paths

__all__ = ["main"]


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args(argv)
    out = {}
    for name, path in bundled_world_paths().items():
        world = load_world(path)
        times = []
        try:
            for _ in range(args.repeat):
                t0 = time.perf_counter()
                cs = compute_cspace(world)
                times.append(time.perf_counter() - t0)
        except GeometryError as exc:
            out[name] = {"supported": False, "reason": str(exc)}
            continue
        out[name] = {"supported": True, "best_s": min(times),
                     "median_s": statistics.median(times), **cs.counts()}
    ref = out.get("gearshift-maze", {}).get("median_s")
    for rec in out.values():
        if rec.get("supported") and ref:
            rec["ratio_to_maze"] = rec["median_s"] / ref
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
