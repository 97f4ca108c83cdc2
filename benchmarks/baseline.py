"""Side-by-side compile timing of this code and an older commit of it.

The older commit is exported from this repository's git history
(``git archive``) and installed into its own virtual environment, once, under
``$FEATUREGRAPH_BENCH_CACHE`` (default ``~/.cache/featuregraph-bench``); both
versions then compile the same bundled world with the same arguments, each in
its own process, alternating, timed inside the process around the CLI's
``main`` (so neither start-up nor imports are counted).

Usage: python benchmarks/baseline.py [--commit 8f34057] [--world gearshift-maze]
       [--repeat 1]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tarfile
import tempfile
from pathlib import Path

__all__ = ["baseline_python", "run_cli", "quasistatic_rate", "time_compile", "compare",
           "evaluate_seconds"]

REPO = Path(__file__).resolve().parents[1]

_DRIVER = """
import json, resource, sys, time
from featuregraph.compiler.cli import main
t0 = time.perf_counter()
rc = main(sys.argv[1:])
seconds = time.perf_counter() - t0
# the peak of this program's own memory: VmHWM starts afresh at exec, while
# ru_maxrss keeps the forking parent's peak across it
try:
    with open("/proc/self/status") as fh:
        peak = next(int(ln.split()[1]) for ln in fh if ln.startswith("VmHWM:")) / 1024.0
except (OSError, StopIteration):
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
# busy time: this process's own CPU seconds and its worker processes' (children)
me, kids = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
print(json.dumps({"rc": rc, "seconds": seconds, "peak_mb": peak,
                  "cpu_self": me.ru_utime + me.ru_stime,
                  "cpu_workers": kids.ru_utime + kids.ru_stime}))
"""


def baseline_python(commit: str) -> Path:
    """The Python of a virtual environment with ``commit`` installed (made once)."""
    cache = Path(os.environ.get("FEATUREGRAPH_BENCH_CACHE",
                                Path.home() / ".cache" / "featuregraph-bench"))
    full = subprocess.run(["git", "-C", str(REPO), "rev-parse", commit], check=True,
                          capture_output=True, text=True).stdout.strip()
    home = cache / full[:12]
    python = home / "venv" / "bin" / "python"
    if (home / "ready").exists():
        return python
    home.mkdir(parents=True, exist_ok=True)
    src = home / "src"
    with tempfile.TemporaryFile() as fh:
        subprocess.run(["git", "-C", str(REPO), "archive", full], check=True, stdout=fh)
        fh.seek(0)
        with tarfile.open(fileobj=fh) as tar:
            tar.extractall(src, filter="data")
    subprocess.run([sys.executable, "-m", "venv", str(home / "venv")], check=True)
    subprocess.run([str(python), "-m", "pip", "install", "--quiet", f"{src}[mujoco]"],
                   check=True)
    (home / "ready").write_text(full + "\n")
    return python


def run_cli(python, argv) -> dict:
    """``featuregraph ARGV`` in a new process of ``python``, timed inside it around
    the CLI's ``main``: ``{"rc", "seconds", "peak_mb", "cpu_self", "cpu_workers"}``
    (the process's peak resident memory, ``VmHWM``; its own CPU seconds and its
    worker processes', which show how busy the workers were)."""
    env = dict(os.environ, PYTHONPATH="")
    r = subprocess.run([str(python), "-c", _DRIVER, *map(str, argv)], capture_output=True,
                       text=True, env=env, cwd=tempfile.gettempdir(), check=True)
    return json.loads(r.stdout.strip().splitlines()[-1])


_QUASISTATIC = """
import json, sys, time
import numpy as np
from featuregraph.geometry.spatial import spatial_features
from featuregraph.geometry.world import load_world
from featuregraph.projection.damper import sample_rollout
from featuregraph.projection.quasistatic import QuasiStaticSimulation
from featuregraph.worlds import bundled_world_paths
world = load_world(bundled_world_paths()["guarded-corner"])
feats = spatial_features(world)
warm = QuasiStaticSimulation(world, sample_rollout(world, "combined", 0), features=feats)
for _ in range(200):            # the compiled kernels load at the first contact
    warm.step()
best = 0.0
for _ in range(int(sys.argv[2])):
    steps, t0 = 0, time.perf_counter()
    for s in np.random.SeedSequence(3).spawn(int(sys.argv[1])):
        sim = QuasiStaticSimulation(world, sample_rollout(world, "combined", s),
                                    features=feats)
        for _ in range(200):
            sim.step()
            steps += 1
    best = max(best, steps / (time.perf_counter() - t0))
print(json.dumps({"steps_per_s": best}))
"""


def quasistatic_rate(python, rollouts=20, repeat=3) -> float:
    """Best-of-``repeat`` steps per second of the spatial damper (guarded corner,
    the combined command, the world's features shared as the projection shares
    them) by the featuregraph that ``python`` imports."""
    env = dict(os.environ, PYTHONPATH="")
    r = subprocess.run([str(python), "-c", _QUASISTATIC, str(rollouts), str(repeat)],
                       capture_output=True, text=True, env=env, cwd=tempfile.gettempdir(),
                       check=True)
    return json.loads(r.stdout.strip().splitlines()[-1])["steps_per_s"]


_EVALUATE = """
import json, sys, time
import featuregraph as fg
world = fg.load_world(sys.argv[1])
graph = fg.compile_graph(world, rollouts=20, seed=0)
actions, trials = graph.actions[:int(sys.argv[3])], int(sys.argv[4])
fg.evaluate(graph, 1, actions=actions[:1], engine=sys.argv[2], duration=0.2)   # warm
t0 = time.perf_counter()
r = fg.evaluate(graph, trials, actions=actions, engine=sys.argv[2])
print(json.dumps({"seconds_per_trial": (time.perf_counter() - t0) / (trials * len(actions)),
                  "samples": r["samples"], "accuracy": r["accuracy"]}))
"""


def evaluate_seconds(python, world="gearshift-maze", engine="mujoco", actions=4,
                     trials=2) -> dict:
    """Seconds per trial of ``evaluate`` (the world compiled at 20 rollouts, its
    first ``actions`` actions, ``trials`` each) by the featuregraph that
    ``python`` imports, timed inside its process after a warm-up trial."""
    env = dict(os.environ, PYTHONPATH="")
    r = subprocess.run([str(python), "-c", _EVALUATE, world, engine, str(actions),
                        str(trials)], capture_output=True, text=True, env=env,
                       cwd=tempfile.gettempdir(), check=True)
    return json.loads(r.stdout.strip().splitlines()[-1])


def time_compile(python, world: str, extra=()) -> dict:
    """One compile of ``world`` on one worker by the featuregraph that ``python``
    imports."""
    with tempfile.TemporaryDirectory() as folder:
        out = os.path.join(folder, "g.json")
        r = run_cli(python, ["compile", world, "--workers", "1", "--quiet", "-o", out,
                             *extra])
        r["bytes"] = os.path.getsize(out) if r["rc"] == 0 else None
    return r


def compare(commit="8f34057", world="gearshift-maze", repeat=1, extra=(), new_extra=()) -> dict:
    """Best-of-``repeat`` compile seconds of ``commit`` and of this code, run
    alternately, and their ratio (old / new: the speed-up); ``new_extra``
    flags go to this code only (``--calibration-trials 0``: the work the older
    commit did, for a like-for-like ratio)."""
    old_py = baseline_python(commit)
    old, new = [], []
    for _ in range(int(repeat)):
        first = time_compile(old_py, world, extra)
        if first["rc"] != 0:            # a world (or a flag) the older commit lacks
            return {"world": world, "baseline": commit, "baseline_seconds": None,
                    "seconds": time_compile(sys.executable, world,
                                            (*extra, *new_extra))["seconds"],
                    "speedup": None, "why": f"{commit} exits {first['rc']} on it"}
        old.append(first["seconds"])
        new.append(time_compile(sys.executable, world, (*extra, *new_extra))["seconds"])
    return {"world": world, "baseline": commit, "baseline_seconds": min(old),
            "seconds": min(new), "speedup": min(old) / min(new)}


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--commit", default="8f34057")
    ap.add_argument("--world", default="gearshift-maze")
    ap.add_argument("--repeat", type=int, default=1)
    args = ap.parse_args(argv)
    print(json.dumps(compare(args.commit, args.world, args.repeat), indent=1))


if __name__ == "__main__":
    main()
