"""The C-space of a round peg in a chamfered bore as the tessellation grows; prints JSON.

Usage: python benchmarks/round_peg_growth.py [--quick] [--limit-s S]

For n = 8, 16, 32, 64, 128 segments per circle (--quick: to 32) the peg and
block of ``tests/round_parts.py`` are written as a world file and each run is
its own process (``featuregraph cspace``'s work, timed inside the child, so
start-up is not counted), reporting:

  cspace_s          compute_cspace wall seconds
  peak_rss_mb       the child's peak resident memory
  manifolds         polyhedral manifolds (faces, creases, corners, free)
  strata            manifolds grouped by the smooth surfaces they touch
                    (geometry.surface_strata): the contact states, which should
                    not depend on n once the surfaces are recognised
  surfaces          the recognised surfaces of the block and of the peg
  strata_s          the grouping's own seconds

and ``doubling_ratio``: t(2n) / t(n) for each doubling.  A run longer than
``--limit-s`` (default 600) is stopped and reported as such; the larger n are
then skipped (each doubling at least doubles the time).  Goals (issue 27):
64 segments <= 30 s, 128 <= 60 s, each doubling <= 2.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

__all__ = ["main"]

TESTS = Path(__file__).resolve().parents[1] / "tests"

CHILD = r"""
import json, resource, sys, time
import featuregraph as fg
from featuregraph.geometry.surface_strata import surface_strata, SurfaceMap
world = fg.load_world(sys.argv[1])
t0 = time.perf_counter()
cs = fg.compute_cspace(world)
t1 = time.perf_counter()
strata = surface_strata(world, cs.manifolds, cs.adjacency)
t2 = time.perf_counter()
tol = world.tol.slack
kinds = lambda m: sorted(s.kind for s in SurfaceMap.of(m.vertices, m.faces, tol).surfaces
                         if s.kind != "plane")
print(json.dumps({"cspace_s": round(t1 - t0, 2), "strata_s": round(t2 - t1, 2),
                  "manifolds": len(cs.manifolds), "strata": len(strata),
                  "surfaces": {"block": kinds(world.obstacles[0]), "peg": kinds(world.moving)},
                  "peak_rss_mb": round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
                                       / 1024, 1)}))
"""

GOALS = {"64": "cspace_s <= 30", "128": "cspace_s <= 60", "doubling_ratio": "<= 2 each"}


def _run(n, folder, limit):
    sys.path.insert(0, str(TESTS))
    from round_parts import round_peg_world
    path = Path(folder) / f"round-peg-{n}.json"
    path.write_text(json.dumps(round_peg_world(n)))
    t0 = time.perf_counter()
    try:
        out = subprocess.run([sys.executable, "-c", CHILD, str(path)], capture_output=True,
                             text=True, timeout=limit, check=True)
    except subprocess.TimeoutExpired:
        return {"stopped_after_s": limit}
    res = json.loads(out.stdout)
    res["process_s"] = round(time.perf_counter() - t0, 2)
    return res


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--limit-s", type=float, default=600.0)
    args = ap.parse_args(argv)
    sizes = (8, 16, 32) if args.quick else (8, 16, 32, 64, 128)
    out = {"segments": {}}
    with tempfile.TemporaryDirectory() as folder:
        for n in sizes:
            res = _run(n, folder, args.limit_s)
            out["segments"][str(n)] = res
            print(f"{n} segments: {res}", file=sys.stderr)
            if "stopped_after_s" in res:
                break
    times = [(int(n), r["cspace_s"]) for n, r in out["segments"].items() if "cspace_s" in r]
    out["doubling_ratio"] = {f"{b}/{a}": round(tb / ta, 2)
                             for (a, ta), (b, tb) in zip(times, times[1:])}
    out["goals"] = GOALS
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
