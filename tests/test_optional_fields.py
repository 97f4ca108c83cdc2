"""A valid world without its optional fields runs end to end, and Ctrl-C is clean.

Every bundled world, stripped of ``obstacle_sigma``, ``units``, its
description and every action's description, goes through compile -> simulate
-> observe -> evaluate with exit 0 (each field alone: the slow variant).  An
absent ``obstacle_sigma`` means exact obstacles: zero prior covariances,
stated in the graph's compiler block.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from world_params import bundled_world_params

from featuregraph.compiler.cli import main
from featuregraph.geometry.formats import validate_document
from featuregraph.worlds import bundled_world_paths

OPTIONAL = {
    "obstacle_sigma": lambda d: d.pop("obstacle_sigma", None),
    "units": lambda d: d.pop("units", None),
    "description": lambda d: d.pop("description", None),
    "action descriptions": lambda d: [a.pop("description", None) for a in d["actions"]],
}


def _pipeline(doc, folder: Path):
    """compile -> simulate -> observe -> evaluate on a world document; returns the
    graph document."""
    w = folder / "w.json"
    w.write_text(json.dumps(doc))
    meshes = Path(bundled_world_paths()["wedge-ramp"]).parent / "meshes"
    if not (folder / "meshes").exists():
        shutil.copytree(meshes, folder / "meshes")
    action = doc["actions"][0]["name"]
    g, t, o, e = (str(folder / n) for n in ("g.json", "t.csv", "o.csv", "e.json"))
    assert main(["compile", str(w), "-o", g, "--rollouts", "2", "--chain", "0",
                 "--backprojection-cells", "8", "--quiet"]) == 0
    assert main(["simulate", str(w), "--action", action, "--duration", "0.3", "--graph", g,
                 "-o", t, "--quiet"]) == 0
    assert main(["observe", g, t, "-o", o, "--quiet"]) == 0
    assert main(["evaluate", g, "--trials", "1", "--action", action, "--duration", "0.3",
                 "-o", e, "--quiet"]) == 0
    report = json.loads(Path(e).read_text())
    validate_document(report, "evaluation", e)
    rows = Path(o).read_text().splitlines()
    assert rows[0].startswith("t,map") and len(rows) > 10
    return json.loads(Path(g).read_text())


# the two longest (41 s and 32 s) in the slow tier; the other planar and 3-D worlds
# keep the check in the fast one
@pytest.mark.parametrize("name", bundled_world_params(slow={"guarded-corner", "peg-in-hole"}))
def test_bundled_world_without_optional_fields(name, tmp_path):
    doc = json.loads(Path(bundled_world_paths()[name]).read_text())
    for drop in OPTIONAL.values():
        drop(doc)
    graph = _pipeline(doc, tmp_path)
    comp = graph["compiler"]
    assert comp["obstacle_sigma"] == [0.0, 0.0, 0.0]
    assert "absent" in comp["obstacle_sigma_source"]
    covs = [c["prior_cov"] for m in graph["models"] for c in m.get("components", [])]
    assert covs and all(all(v == 0.0 for row in cov for v in row) for cov in covs)


@pytest.mark.slow
@pytest.mark.parametrize("field", sorted(OPTIONAL))
@pytest.mark.parametrize("name", bundled_world_params())
def test_bundled_world_each_optional_field(name, field, tmp_path):
    doc = json.loads(Path(bundled_world_paths()[name]).read_text())
    OPTIONAL[field](doc)
    _pipeline(doc, tmp_path)


def test_obstacle_sigma_present_is_propagated(tmp_path):
    """With obstacle_sigma the priors are not zero and the source says 'world'."""
    doc = json.loads(Path(bundled_world_paths()["point-hole"]).read_text())
    w = tmp_path / "w.json"
    w.write_text(json.dumps(doc))
    assert main(["compile", str(w), "-o", str(tmp_path / "g.json"), "--rollouts", "0",
                 "--quiet"]) == 0
    graph = json.loads((tmp_path / "g.json").read_text())
    assert graph["compiler"]["obstacle_sigma_source"] == "world"
    assert graph["compiler"]["obstacle_sigma"] == [float(v) for v in doc["obstacle_sigma"]]
    covs = [c["prior_cov"] for m in graph["models"] for c in m.get("components", [])]
    assert any(v > 0 for cov in covs for row in cov for v in row)


def _children(pid):
    """Process ids whose parent is ``pid`` (from /proc, no ps needed)."""
    out = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == pid:
            out.append(int(stat.parent.name))
    return out


def _running(pid):
    """Whether ``pid`` is a live process (not gone, not a zombie)."""
    stat = Path(f"/proc/{pid}/stat")
    try:
        return stat.read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


def test_interrupt_is_one_line_exit_130_no_output_no_workers(tmp_path):
    """SIGINT during a two-worker compile: one line, exit 130, no output file and
    no temp file, and no worker process left."""
    out = tmp_path / "g.json"
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    proc = subprocess.Popen([sys.executable, "-m", "featuregraph.compiler.cli", "compile",
                             "gearshift-maze", "-o", str(out), "--workers", "2", "--quiet"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            cwd=tmp_path, env=env, start_new_session=True,
                            # a suite run in the background inherits SIGINT ignored
                            # (POSIX shells do that to background jobs): undo it
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    deadline = time.time() + 60
    workers = []
    while time.time() < deadline and len(workers) < 2:
        time.sleep(0.2)
        workers = _children(proc.pid)
    assert workers, "the compile never started its worker pool"
    time.sleep(0.5)
    os.killpg(proc.pid, signal.SIGINT)      # like Ctrl-C: the whole process group
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert err.strip().splitlines() == ["featuregraph: interrupted"], err
    assert not out.exists()
    assert not [p for p in tmp_path.iterdir() if p.name.endswith(".tmp")]
    time.sleep(0.5)
    alive = [pid for pid in workers if _running(pid)]
    assert not alive, alive


@pytest.mark.parametrize("radius", [0.0, pytest.param(0.004, marks=pytest.mark.slow)])
def test_spatial_union_world_end_to_end(radius, tmp_path):
    """A 3-D point (its edge contacts are radius-0 cylinders) or sphere among a
    random union of boxes, a world nobody here drew, through the whole pipeline."""
    from union_checks import random_box_union, spatial_doc
    _pipeline(spatial_doc(random_box_union(0)[:3], radius), tmp_path)
