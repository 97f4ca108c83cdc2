"""Speed measurements; prints one JSON object (never timed assertions in tests).

Usage: python benchmarks/run.py [--quick]

Keys:
  projection_overhead_ratio  wall time of labelled rollouts / a bare pymunk stepping
                             loop of the same world and number of steps (goal <= 1.5)
  worker_scaling_2v1         rollout throughput with 2 worker processes / 1 (goal >= 1.8
                             on a 2-core machine)
  compile                    per world (the full compile: back-projection partitions,
                             rollouts from the start with the stopping rule, chained
                             rollouts): rollouts used and the rule's outcome per action,
                             action edges, free-space partitions, wall time
  cspace                     per world: manifolds and wall time
  quasistatic_steps_per_s    steps per second of the spatial quasi-static damper
                             (guarded-corner, the combined command)
Ratios are measured within one run; compare them, not seconds.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from featuregraph.compiler.graph import build_graph_document
from featuregraph.geometry.cspace import compute_cspace
from featuregraph.geometry.world import load_world
from featuregraph.projection.damper import DamperSimulation, sample_rollout
from featuregraph.projection.forward import ForwardProjection, project_action, run_rollout
from featuregraph.worlds import bundled_world_paths

__all__ = ["main"]


def _overhead(world, cs, action, n):
    speed = float(np.linalg.norm((world.actions[action] / world.damping)[:2]))
    duration = 3.0 * world.scale / speed
    seeds = np.random.SeedSequence(1).spawn(n)
    t0 = time.perf_counter()
    for s in seeds:
        run_rollout(world, cs.manifolds, action, s, duration, 3, 1e-4 * world.scale)
    labelled = time.perf_counter() - t0
    # the bare loop: the same rollouts, stepped for as long as they ran, no labels
    counts = []
    for s in seeds:
        c = 0
        sim2 = DamperSimulation(world, sample_rollout(world, action, s))
        while c < int(duration / sim2.dt) and not (c > 3 and sim2.escaped()):
            sim2.step()
            c += 1
            if c > 3 and np.linalg.norm(sim2.velocity()[:2]) < 1e-3 * speed * 1e-3:
                break
        counts.append(c)
    t0 = time.perf_counter()
    for s, c in zip(seeds, counts):
        sim = DamperSimulation(world, sample_rollout(world, action, s))
        sim.step(c)
    bare = time.perf_counter() - t0
    return labelled / bare


def _projector(world, cs, n, chain, cells):
    return ForwardProjection(world, cs, seed=0, rollouts=n, chain=chain,
                             backprojection_cells=cells)


def _quasistatic_rate(n):
    from featuregraph.projection.quasistatic import QuasiStaticSimulation
    world = load_world(bundled_world_paths()["guarded-corner"])
    steps, t0 = 0, time.perf_counter()
    for s in np.random.SeedSequence(3).spawn(n):
        sim = QuasiStaticSimulation(world, sample_rollout(world, "combined", s))
        for _ in range(200):
            sim.step()
            steps += 1
    return steps / (time.perf_counter() - t0)


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args(argv)
    n = 20 if args.quick else 60
    paths = bundled_world_paths()
    out = {"quick": args.quick}
    maze = load_world(paths["gearshift-maze"])
    cs = compute_cspace(maze)
    out["projection_overhead_ratio"] = _overhead(maze, cs, "a7", n)
    ids = {nd["id"] for nd in build_graph_document(maze, cs)["nodes"]}
    times = {}
    for w in (1, 2):
        t0 = time.perf_counter()
        project_action(maze, cs, ids, "a7", seed=2, rollouts=2 * n, batch=2 * n, workers=w)
        times[w] = time.perf_counter() - t0
    out["worker_scaling_2v1"] = times[1] / times[2]
    out["quasistatic_steps_per_s"] = _quasistatic_rate(5 if args.quick else 20)
    out["compile"] = {}
    out["cspace"] = {}
    chain, cells = (5, 32) if args.quick else (20, 64)
    for name in (["gearshift-maze", "guarded-corner"] if args.quick else
                 ["gearshift-maze", "guarded-corner", "point-hole", "planar-assembly"]):
        world = load_world(paths[name])
        t0 = time.perf_counter()
        c = compute_cspace(world)
        t1 = time.perf_counter()
        doc = build_graph_document(world, c, rollouts=n,
                                   projection=_projector(world, c, n, chain, cells))
        t2 = time.perf_counter()
        out["cspace"][name] = {"manifolds": len(c.manifolds), "seconds": t1 - t0}
        out["compile"][name] = {
            "rollouts": {a: v["rollouts"] for a, v in doc["compiler"]["stopping"].items()},
            "rule": {a: v["rule"] for a, v in doc["compiler"]["stopping"].items()},
            "chained": sum(sum(v["chained"].values())
                           for v in doc["compiler"]["stopping"].values()),
            "action_edges": sum(e["kind"] == "action" for e in doc["edges"]),
            "free_partitions": sum(1 for nd in doc["nodes"] if nd.get("action")) // 2,
            "seconds": t2 - t0}
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
