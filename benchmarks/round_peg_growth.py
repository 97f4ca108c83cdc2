"""The C-space of a round peg in a chamfered bore as the tessellation grows; prints JSON.

Usage: python benchmarks/round_peg_growth.py [--quick] [--limit-s S]

For n = 8, 16, 32, 64, 128 segments per circle (--quick: to 32) the peg and
block of ``tests/round_parts.py`` are written as a world file and each run is
its own process (``featuregraph cspace``'s work, timed inside the child, so
start-up is not counted), reporting:

  cspace_s          compute_cspace wall seconds
  peak_rss_mb       the child's peak resident memory
  manifolds         the C-space's manifolds: with the surfaces recognised,
                    one per contact state (geometry.surface_cspace), which
                    should not depend on n
  flat_pieces       the exact polyhedral pieces they are made of (faces,
                    creases, corners, free), one per facet pair
  contacts_by_type  the manifolds' contacts by type (cylinder, cone, ...)
  surfaces          the recognised curved surfaces of the block and of the peg

``doubling_ratio``: t(2n) / t(n) for each doubling, and ``same_states``: for
each doubling, the manifold ids found at only one of the two resolutions
(empty: the same contact states).  A run longer than
``--limit-s`` (default 600) is stopped and reported as such; the larger n are
then skipped (each doubling at least doubles the time).  Goals (issue 27):
64 segments <= 30 s, 128 <= 60 s, each doubling <= 2.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path

from child import timed_child

__all__ = ["main"]

TESTS = Path(__file__).resolve().parents[1] / "tests"

CHILD = r"""
import json, resource, sys, time
from collections import Counter
import featuregraph as fg
from featuregraph.geometry.surface_strata import SurfaceMap
world = fg.load_world(sys.argv[1])
t0 = time.perf_counter()
cs = fg.compute_cspace(world)
t1 = time.perf_counter()
tol = world.tol.slack
kinds = lambda m: sorted(s.kind for s in SurfaceMap.of(m.vertices, m.faces, tol).surfaces
                         if s.kind != "plane")
print(json.dumps({"cspace_s": round(t1 - t0, 2), "manifolds": len(cs.manifolds),
                  "flat_pieces": sum(len(m.pieces) for m in cs.manifolds),
                  "contacts_by_type": dict(sorted(Counter(c.type for m in cs.manifolds
                                                          for c in m.contacts).items())),
                  "ids": sorted(m.id for m in cs.manifolds),
                  "surfaces": {"block": kinds(world.obstacles[0]), "peg": kinds(world.moving)},
                  "peak_rss_mb": round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
                                       / 1024, 1)}))
"""

GOALS = {"64": "cspace_s <= 30", "128": "cspace_s <= 60", "doubling_ratio": "<= 2 each"}


def _run(n, folder, limit):
    sys.path.insert(0, str(TESTS))
    from round_parts import round_peg_world
    return timed_child(CHILD, round_peg_world(n), Path(folder) / f"round-peg-{n}.json", limit)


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
            print(f"{n} segments: " + json.dumps({k: v for k, v in res.items() if k != "ids"}),
                  file=sys.stderr)
            if "stopped_after_s" in res:
                break
    times = [(int(n), r["cspace_s"]) for n, r in out["segments"].items() if "cspace_s" in r]
    out["doubling_ratio"] = {f"{b}/{a}": round(tb / ta, 2)
                             for (a, ta), (b, tb) in zip(times, times[1:])}
    ids = {int(n): set(r.pop("ids")) for n, r in out["segments"].items() if "ids" in r}
    out["same_states"] = {f"{b}/{a}": {f"only_{a}": sorted(ids[a] - ids[b]),
                                       f"only_{b}": sorted(ids[b] - ids[a])}
                          for a, b in zip(sorted(ids), sorted(ids)[1:])}
    out["goals"] = GOALS
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
