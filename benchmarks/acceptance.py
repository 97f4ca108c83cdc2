"""Issue 29's acceptance: the same physics, not the same bits.

For each bundled world, commit 570e692 (installed into its own virtual
environment by ``benchmarks/baseline.py``) and this code compile the world at
``--rollouts`` (default 1 000; the stopping rule may stop an action earlier,
the same rule in both), each in its own process.  Then:

* every action edge of the new graph (an edge the old one lacks counts as
  probability 0 there, and the reverse) is tested against the old graph's
  99 % Wilson interval of its source's rollouts under that action, and by a
  two-sample test at 99 %;
* where the rollouts differ at all (the counts are not the same), the old
  commit also compiles the world at seed 1 and is tested against itself the
  same way: the number outside when only the random draws differ (an
  independent sample of the same size falls outside the other's 99 % interval
  about 7 % of the time, not 1 %);
* the node sets and the (source, action) pairs with rollouts are compared;
* ``evaluate`` (native, and MuJoCo where installed) runs on each graph with
  its own code, the same trials and seeds: accuracy and its standard error.

Usage: python benchmarks/acceptance.py [--rollouts 1000] [--trials 4]
       [--world NAME ...] [-o docs/results/engine_acceptance.json]
"""

from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys
import tempfile
import time
from collections import defaultdict
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "benchmarks"))

#: The commit the issue measures against.
BASELINE = "570e692"
#: z of a two-sided 99 % interval.
Z99 = 2.5758293035489004

_COMPILE = """
import sys, time
from featuregraph.compiler.cli import main
t0 = time.perf_counter()
rc = main(sys.argv[1:])
print(time.perf_counter() - t0)
sys.exit(rc)
"""

_EVALUATE = """
import json, sys
import featuregraph as fg
graph = fg.load_graph(sys.argv[1])
out = {}
for engine in sys.argv[3:]:
    try:
        r = fg.evaluate(graph, int(sys.argv[2]), seed=7, engine=engine)
    except ValueError as exc:                   # e.g. a world MuJoCo cannot model
        out[engine] = {"error": str(exc)[:300]}
        continue
    out[engine] = {"accuracy": r["accuracy"], "samples": r["samples"],
                   "decoded_accuracy": r.get("decoded_accuracy")}
print(json.dumps(out))
"""


def wilson(k, n, z=Z99):
    """The Wilson score interval of ``k`` successes in ``n`` trials."""
    if n <= 0:
        return 0.0, 1.0
    p = k / n
    den = 1.0 + z * z / n
    mid = (p + z * z / (2 * n)) / den
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / den
    return max(0.0, mid - half), min(1.0, mid + half)


def action_counts(doc):
    """(action, source) -> {target: count} of a graph document's action edges."""
    out = defaultdict(dict)
    for e in doc["edges"]:
        if e["kind"] == "action":
            out[(e["action"], e["source"])][e["target"]] = int(e["count"])
    return out


def two_sample_z(ka, na, kb, nb):
    """The pooled two-proportion z statistic of ``ka / na`` against ``kb / nb``
    (0 where both are 0 or 1)."""
    p = (ka + kb) / (na + nb)
    se = math.sqrt(p * (1.0 - p) * (1.0 / na + 1.0 / nb))
    return 0.0 if se == 0 else (kb / nb - ka / na) / se


def compare_graphs(old, new):
    """The acceptance's graph half: edges outside the old 99 % intervals (and
    those a two-sample test at 99 % separates: the old interval holds an
    independent sample of the same size only about 93 % of the time), and the
    node and (action, source) differences."""
    a, b = action_counts(old), action_counts(new)
    tested, outside, separated = 0, [], 0
    for key in sorted(set(a) & set(b)):
        na, nb = sum(a[key].values()), sum(b[key].values())
        for target in sorted(set(a[key]) | set(b[key])):
            ka, kb = a[key].get(target, 0), b[key].get(target, 0)
            lo, hi = wilson(ka, na)
            tested += 1
            separated += abs(two_sample_z(ka, na, kb, nb)) > Z99
            if not lo - 1e-12 <= kb / nb <= hi + 1e-12:
                outside.append({"action": key[0], "source": key[1], "target": target,
                                "old": [ka, na], "new": [kb, nb],
                                "old_interval": [round(lo, 4), round(hi, 4)]})
    nodes_a = {n["id"] for n in old["nodes"]}
    nodes_b = {n["id"] for n in new["nodes"]}
    return {"edges_tested": tested, "outside": outside, "two_sample_separated": separated,
            "same_counts": a == b, "nodes": [len(nodes_a), len(nodes_b)],
            "nodes_only_old": sorted(nodes_a - nodes_b),
            "nodes_only_new": sorted(nodes_b - nodes_a),
            "sources_only_old": sorted(map(list, set(a) - set(b))),
            "sources_only_new": sorted(map(list, set(b) - set(a)))}


def _run(python, code, args):
    r = subprocess.run([str(python), "-c", code, *map(str, args)], capture_output=True,
                       text=True, cwd=tempfile.gettempdir())
    if r.returncode != 0:
        raise RuntimeError(r.stderr[-2000:])
    return r.stdout.strip().splitlines()[-1]


def world_row(name, rollouts, trials, engines, old_python, folder):
    row = {}
    files = {}
    for tag, python, extra in (("old", old_python, []),
                               ("new", Path(sys.executable), ["--calibration-trials", "0"])):
        files[tag] = folder / f"{name}.{tag}.graph.json"
        try:
            seconds = float(_run(python, _COMPILE, ["compile", name, "--rollouts", rollouts,
                                                    "--quiet", "-o", files[tag], *extra]))
        except RuntimeError as exc:             # a world the old commit does not bundle
            return {"skipped": f"{tag}: {str(exc).strip().splitlines()[-1][:300]}"}
        row[f"{tag}_compile_seconds"] = round(seconds, 1)
    docs = {t: json.loads(f.read_text()) for t, f in files.items()}
    row.update(compare_graphs(docs["old"], docs["new"]))
    if not row["same_counts"]:
        # the rollouts differ: how many edges fall outside when only the draws do
        # (the old commit against itself at another seed)
        again = folder / f"{name}.old-seed1.graph.json"
        _run(old_python, _COMPILE, ["compile", name, "--rollouts", rollouts, "--seed", 1,
                                    "--quiet", "-o", again])
        null = compare_graphs(docs["old"], json.loads(again.read_text()))
        row["null_seed1"] = {"edges_tested": null["edges_tested"],
                             "outside": len(null["outside"]),
                             "two_sample_separated": null["two_sample_separated"]}
    if trials:
        for tag, python in (("old", old_python), ("new", Path(sys.executable))):
            row[f"{tag}_evaluate"] = json.loads(_run(python, _EVALUATE,
                                                     [files[tag], trials, *engines]))
    return row


def main(argv=None):
    from baseline import baseline_python
    from featuregraph.worlds import bundled_world_paths
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rollouts", type=int, default=1000)
    ap.add_argument("--trials", type=int, default=4)
    ap.add_argument("--world", action="append")
    ap.add_argument("--engine", action="append", help="evaluate engines (default: native, "
                    "and mujoco where installed)")
    ap.add_argument("-o", "--output", type=Path,
                    default=REPO / "docs" / "results" / "engine_acceptance.json")
    args = ap.parse_args(argv)
    engines = args.engine
    if engines is None:
        from featuregraph.projection.mujoco_engine import available
        engines = ["native"] + (["mujoco"] if available() else [])
    old_python = baseline_python(BASELINE)
    out = {"baseline": BASELINE, "rollouts": args.rollouts, "trials": args.trials,
           "engines": engines, "worlds": {}}
    with tempfile.TemporaryDirectory() as tmp:
        for name in args.world or list(bundled_world_paths()):
            t0 = time.perf_counter()
            out["worlds"][name] = world_row(name, args.rollouts, args.trials, engines,
                                            old_python, Path(tmp))
            w = out["worlds"][name]
            null = w.get("null_seed1")
            print(f"{name}: " + (w["skipped"] if "skipped" in w else
                                 f"{len(w['outside'])} of {w['edges_tested']} edges outside, "
                                 f"{w['two_sample_separated']} separated, nodes {w['nodes']}"
                                 + (f"; old at seed 1: {null['outside']} of "
                                    f"{null['edges_tested']} outside, "
                                    f"{null['two_sample_separated']} separated"
                                    if null else "")) +
                  f", {time.perf_counter() - t0:.0f} s", file=sys.stderr, flush=True)
            args.output.parent.mkdir(parents=True, exist_ok=True)
            args.output.write_text(json.dumps(out, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
