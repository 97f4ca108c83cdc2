"""World validation (every bad input named with its field path), the bundled worlds,
the CLI's exit codes, and the package layout."""

from __future__ import annotations

import ast
import copy
import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from featuregraph.compiler.cli import main
from featuregraph.geometry.errors import InputError, WorldError
from featuregraph.geometry.formats import validate_document
from featuregraph.geometry.cspace import compute_cspace
from featuregraph.geometry.world import load_world
from featuregraph.worlds import bundled_world_paths

REPO = Path(__file__).resolve().parents[1]

BASE = {
    "format": "featuregraph.world", "version": 1, "name": "t", "dimension": 2,
    "moving": {"shape": "disk", "radius": 0.1},
    "obstacles": [{"name": "a", "vertices": [[0, 0], [1, 0], [1, 1], [0, 1]]}],
    "start": {"pose": [3.0, 3.0], "sigma": [0.1, 0.1]},
    "friction": 0.2,
    "controller": {"type": "generalized-damper", "damping": [1.0, 1.0],
                   "cone_half_angle_deg": 5.0},
    "actions": [{"name": "down", "force": [0.0, -1.0]}],
    "sensor": {"rate_hz": 1000, "force_sigma": 0.01, "position_sigma": 1e-5},
}


def write(tmp_path, doc, name="w.json"):
    p = tmp_path / name
    p.write_text(doc if isinstance(doc, str) else json.dumps(doc))
    return p


def problems_of(tmp_path, doc):
    with pytest.raises(WorldError) as exc:
        load_world(write(tmp_path, doc))
    return [(p.path, p.message) for p in exc.value.problems]


def mutate(fn):
    doc = copy.deepcopy(BASE)
    fn(doc)
    return doc


# ----------------------------------------------------------------------------- bundled

EXPECTED_BUNDLED = {"gearshift-maze": 2, "point-hole": 2, "planar-assembly": 2,
                    "triangle-block": 2, "peg-in-hole": 2, "guarded-corner": 3,
                    "wedge-ramp": 3, "box-corner": 3, "square-peg": 3, "round-peg": 3}


def test_bundled_worlds_load():
    paths = bundled_world_paths()
    assert set(EXPECTED_BUNDLED) <= set(paths)
    for name, dim in EXPECTED_BUNDLED.items():
        w = load_world(paths[name])
        assert w.dimension == dim and w.name == name
        assert len(w.description) > 80
    maze = load_world(paths["gearshift-maze"])
    # the disk cut from a 6.35 mm sphere at 3 mm depth, channel wider than the disk
    assert maze.moving.radius == pytest.approx(math.sqrt(6.35 ** 2 - 3.35 ** 2) / 1000,
                                               rel=1e-4)
    assert len(maze.actions) == 8
    assert len(maze.obstacles[0].rings) == 2
    wedge = load_world(paths["wedge-ramp"])
    assert wedge.obstacles[1].kind == "mesh"
    assert wedge.obstacles[1].trimesh().volume == pytest.approx(0.06 * 0.04 * 0.02 / 2)
    peg = load_world(paths["round-peg"])             # two binary STL files, 64 segments
    assert peg.moving.shape == "polyhedron" and peg.obstacles[0].kind == "mesh"
    assert (len(peg.moving.faces), len(peg.obstacles[0].faces)) == (252, 396)
    # a 20 mm peg, 30 mm long, and a 60 mm block 30 mm high less a 21 mm bore with a
    # 2 mm chamfer (within the 64-gon's sagitta, 1.2e-3 of the radius)
    import trimesh
    body = trimesh.Trimesh(peg.moving.vertices, peg.moving.faces, process=False)
    assert body.volume == pytest.approx(math.pi * 0.01 ** 2 * 0.03, rel=3e-3)
    assert peg.input_rounding > 0                    # single precision: the tolerance says so


def test_worlds_verb_lists_everything(capsys):
    assert main(["worlds"]) == 0
    out = capsys.readouterr().out.splitlines()
    names = {line.split()[0]: line.split()[1] for line in out}
    for name, dim in EXPECTED_BUNDLED.items():
        assert names[name] == f"{dim}-D"


# ----------------------------------------------------------------------------- bad input

BAD = [
    ("self-intersection", lambda d: d["obstacles"][0].update(
        vertices=[[0, 0], [2, 2], [2, 0], [0, 1]]), "obstacles[0].vertices", "Self-intersection"),
    ("too few vertices", lambda d: d["obstacles"][0].update(vertices=[[0, 0], [1, 0]]),
     "obstacles[0].vertices", "needs at least 3 vertices, has 2"),
    ("zero-length edge", lambda d: d["obstacles"][0].update(
        vertices=[[0, 0], [1, 0], [1, 0], [0, 1]]), "obstacles[0].vertices[2]",
     "zero-length edge 1"),
    ("closed ring repeats first", lambda d: d["obstacles"][0].update(
        vertices=[[0, 0], [1, 0], [0, 1], [0, 0]]), "obstacles[0].vertices[0]",
     "repeats the first"),
    ("hole outside", lambda d: d["obstacles"][0].update(
        holes=[[[5, 5], [6, 5], [6, 6]]]), "obstacles[0].holes[0]", "Hole lies outside shell"),
    ("negative radius", lambda d: d["moving"].update(radius=-1), "moving.radius",
     "less than or equal to the minimum"),
    ("zero damping", lambda d: d["controller"].update(damping=[0, 1]), "controller.damping[0]",
     "less than or equal to the minimum"),
    ("negative friction", lambda d: d.update(friction=-0.1), "friction", "less than the minimum"),
    ("cone angle 90", lambda d: d["controller"].update(cone_half_angle_deg=90),
     "controller.cone_half_angle_deg", "greater than or equal to the maximum"),
    ("unknown shape", lambda d: d["moving"].update(shape="blob"), "moving.shape", "blob"),
    ("wrong version", lambda d: d.update(version=2), "version", "1 was expected"),
    ("wrong format", lambda d: d.update(format="featuregraph.graph"), "format",
     "expected 'featuregraph.world'"),
    ("action dimension", lambda d: d["actions"][0].update(force=[1.0, 0.0, 0.0]),
     "actions[0].force", "needs 2 numbers"),
    ("start dimension", lambda d: d["start"].update(pose=[1.0, 2.0, 0.0]), "start.pose",
     "needs 2 numbers"),
    ("start in collision", lambda d: d["start"].update(pose=[0.5, 0.5]), "start.pose",
     "collision with obstacle 0"),
    ("start too close for the disk", lambda d: d["start"].update(pose=[1.05, 0.5]),
     "start.pose", "collision"),
    ("sphere in 2-D", lambda d: d["moving"].update(shape="sphere"), "moving.shape",
     "needs dimension 3"),
    ("duplicate action", lambda d: d["actions"].append({"name": "down", "force": [1, 0]}),
     "actions[1].name", "duplicate action name"),
    ("unknown field", lambda d: d.update(frictoin=0.2), "(root)", "frictoin"),
]


@pytest.mark.parametrize("label,fn,path,needle", BAD, ids=[b[0] for b in BAD])
def test_bad_world_reports_field_and_reason(tmp_path, label, fn, path, needle):
    probs = problems_of(tmp_path, mutate(fn))
    assert any(p == path and needle in m for p, m in probs), probs


def test_non_finite_and_duplicate_keys(tmp_path):
    text = json.dumps(BASE).replace('"friction": 0.2', '"friction": 0.1, "friction": 0.3')
    text = text.replace('"rate_hz": 1000', '"rate_hz": Infinity')
    probs = problems_of(tmp_path, text)
    assert ("sensor.rate_hz", "not a finite number (inf)") in probs
    assert any("duplicate key 'friction'" in m for _, m in probs)


def test_json_nesting_is_counted_outside_strings(tmp_path):
    """Brackets and escaped quotes inside strings do not nest; 65 real levels are
    refused before anything walks them; a number too long for a float is not
    finite however it is written."""
    name = 'a\\"' + "[" * 100 + '{"'
    doc = mutate(lambda d: d["obstacles"][0].update(name=name))
    assert load_world(write(tmp_path, doc)).obstacles[0].name == name
    deep = json.dumps(BASE)[:-1] + ', "x": ' + "[" * 65 + "]" * 65 + "}"
    assert problems_of(tmp_path, deep) == [
        ("(file)", "JSON nested deeper than 64 levels: not a featuregraph file")]
    long = json.dumps(BASE).replace('"rate_hz": 1000', '"rate_hz": 1' + "0" * 400 + ".0")
    assert ("sensor.rate_hz", "not a finite number (inf)") in problems_of(tmp_path, long)


def test_every_problem_is_reported(tmp_path):
    def many(d):
        d["friction"] = -1
        d["controller"]["damping"] = [0, 1]
        d["moving"]["radius"] = 0
    probs = problems_of(tmp_path, mutate(many))
    paths = {p for p, _ in probs}
    assert {"friction", "controller.damping[0]", "moving.radius"} <= paths


def test_semantic_problems_all_reported(tmp_path):
    def many(d):
        d["actions"][0]["force"] = [1.0]  * 3
        d["start"]["sigma"] = [1.0] * 3
        d["obstacles"].append({"name": "a", "vertices": [[0, 0], [2, 2], [2, 0], [0, 1]]})
    probs = problems_of(tmp_path, mutate(many))
    paths = [p for p, _ in probs]
    assert "actions[0].force" in paths and "start.sigma" in paths
    assert "obstacles[1].name" in paths and "obstacles[1].vertices" in paths


def test_polyhedra_checks(tmp_path):
    base3 = {**copy.deepcopy(BASE), "dimension": 3, "moving": {"shape": "sphere", "radius": 0.1},
             "start": {"pose": [3.0, 3.0, 3.0], "sigma": [0.1, 0.1, 0.1]},
             "controller": {"type": "generalized-damper", "damping": [1.0, 1.0, 1.0],
                            "cone_half_angle_deg": 5.0},
             "actions": [{"name": "down", "force": [0.0, 0.0, -1.0]}]}
    tet_v = [[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]]
    good = [[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]]
    cases = [
        ([[0, 2, 1], [0, 1, 3], [0, 3, 2]], "obstacles[0].faces", "is too short"),
        ([[0, 2, 1], [0, 1, 3], [0, 3, 2], [0, 1, 3]], "obstacles[0]", "not closed"),
        ([[0, 1, 2], [0, 3, 1], [0, 2, 3], [1, 3, 2]], "obstacles[0]", "wound inward"),
        ([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 3, 2]], "obstacles[0]", "not consistently"),
        ([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 9]], "obstacles[0].faces[3]", "out of range"),
    ]
    for faces, path, needle in cases:
        doc = copy.deepcopy(base3)
        doc["obstacles"] = [{"name": "t", "vertices": tet_v, "faces": faces}]
        probs = problems_of(tmp_path, doc)
        assert any(p == path and needle in m for p, m in probs), (faces, probs)
    doc = copy.deepcopy(base3)
    doc["obstacles"] = [{"name": "t", "vertices": tet_v, "faces": good}]
    assert load_world(write(tmp_path, doc)).obstacles[0].trimesh().is_watertight
    # start pose inside the tetrahedron's sphere-swept region
    doc["start"]["pose"] = [0.1, 0.1, 0.1]
    assert any(p == "start.pose" for p, _ in problems_of(tmp_path, doc))


def test_mesh_paths_stay_inside_the_folder(tmp_path):
    base3 = json.loads((REPO / "worlds" / "wedge-ramp.json").read_text())
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "wedge.stl").write_text((REPO / "worlds" / "meshes" /
                                                  "wedge.stl").read_text())
    outside = tmp_path.parent / "outside.stl"
    for rel, needle in [("../outside.stl", "leaves the world file's folder"),
                        (str(outside), "must be relative"),
                        ("sub/missing.stl", "does not exist")]:
        doc = copy.deepcopy(base3)
        doc["obstacles"][1]["mesh"] = rel
        probs = problems_of(tmp_path, doc)
        assert any(p == "obstacles[1].mesh" and needle in m for p, m in probs), probs
    doc = copy.deepcopy(base3)
    doc["obstacles"][1]["mesh"] = "sub/wedge.stl"
    assert load_world(write(tmp_path, doc)).obstacles[1].kind == "mesh"


# ----------------------------------------------------------------------------- CLI

def run_cli(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "featuregraph.compiler.cli", *args],
                          capture_output=True, text=True, cwd=cwd)


def test_cli_bad_world_exit_2_no_traceback_no_output(tmp_path):
    bad = write(tmp_path, mutate(lambda d: (d.update(friction=-1),
                                            d["controller"].update(damping=[0, 1]))))
    out = tmp_path / "out.json"
    r = run_cli("cspace", str(bad), "-o", str(out))
    assert r.returncode == 2
    assert "Traceback" not in r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 2
    assert all(line.startswith(f"featuregraph: {bad}: ") for line in lines)
    assert not out.exists() and list(tmp_path.iterdir()) == [bad]


def test_cli_unknown_world_and_bad_flag(tmp_path):
    r = run_cli("cspace", "no-such-world")
    assert r.returncode == 2 and "bundled world" in r.stderr and "Traceback" not in r.stderr
    r = run_cli("cspace", "point-hole", "--bogus")
    assert r.returncode == 2 and "Traceback" not in r.stderr
    r = run_cli("cspace", "point-hole", "-o", str(tmp_path / "nodir" / "x.json"))
    assert r.returncode == 2 and "output folder" in r.stderr


def test_cli_cspace_output_valid_and_deterministic(tmp_path):
    a, b = tmp_path / "a.json", tmp_path / "b.json"
    assert main(["cspace", "gearshift-maze", "-o", str(a), "--quiet"]) == 0
    assert main(["cspace", str(bundled_world_paths()["gearshift-maze"]), "-o", str(b),
                 "--quiet"]) == 0
    assert a.read_bytes() == b.read_bytes()
    doc = json.loads(a.read_text())
    validate_document(doc, "cspace")
    ids = [m["id"] for m in doc["manifolds"]]
    assert len(ids) == len(set(ids))
    assert all(x in ids and y in ids for x, y in doc["adjacency"])
    assert doc["world"] == json.loads(bundled_world_paths()["gearshift-maze"].read_text())


@pytest.mark.parametrize("name", ["gearshift-maze", "triangle-block", "wedge-ramp"])
def test_cli_plot_writes_png(tmp_path, name):
    out = tmp_path / f"{name}.png"
    assert main(["plot", "cspace", name, "-o", str(out)]) == 0
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_cli_plot_zooms_in_on_small_features(tmp_path):
    """A 3-D C-space whose corners round the start are small next to the
    obstacles (the square peg's 2 mm shaft in a 100 mm block) gets a second,
    zoomed view; the box corner, whose features are as large as the scene, one."""
    import struct
    widths = {}
    for name in ("square-peg", "box-corner"):
        out = tmp_path / f"{name}.png"
        assert main(["plot", "cspace", name, "-o", str(out)]) == 0
        widths[name] = struct.unpack(">I", out.read_bytes()[16:20])[0]
    assert widths["square-peg"] > 1.5 * widths["box-corner"]


def test_3d_cspace_picture_names_faces_as_the_graph_does():
    """The 3-D C-space picture labels its face patches with the words of the
    graph's node labels (the box corner: the face the box lies flat on)."""
    import matplotlib.pyplot as plt

    from featuregraph.compiler.names import contact_phrases
    from featuregraph.compiler.plots import _draw_cspace_3d
    world = load_world(bundled_world_paths()["box-corner"])
    cs = compute_cspace(world)
    ax = plt.figure().add_subplot(projection="3d")
    _draw_cspace_3d(ax, world, cs)
    texts = {t.get_text().replace("\n", " ") for t in ax.texts}
    plt.close("all")
    faces = {contact_phrases(world, [c.to_json() for c in m.contacts])[0]
             for m in cs.manifolds if m.dimension == 2}
    assert "table top" in texts and len(texts) >= 8
    assert {"body flat on " + t for t in texts} <= faces


def test_3d_cspace_labels_stay_inside_the_picture(tmp_path, monkeypatch):
    """A face patch that reaches out of the view is named where it can be
    seen: on a 12-segment round peg the label of a face whose middle lies
    beyond the view was cut at the picture's edge."""
    from featuregraph.compiler import plots
    sys.path.insert(0, str(Path(__file__).parent))
    from round_parts import round_peg_world
    figures = []
    monkeypatch.setattr(plots.plt, "close", figures.append)
    (tmp_path / "rp12.json").write_text(json.dumps(round_peg_world(12)))
    plots._plot_cspace_3d(load_world(tmp_path / "rp12.json"), tmp_path / "c.png")
    (fig,) = figures
    from matplotlib.path import Path as Outline
    from mpl_toolkits.mplot3d import proj3d
    from scipy.spatial import ConvexHull
    for ax in fig.axes:
        # the view's box as drawn: the hull of its eight corners on the screen
        corners = np.array([[x, y, z] for x in ax.get_xlim() for y in ax.get_ylim()
                            for z in ax.get_zlim()])
        flat = np.array([ax.transData.transform(proj3d.proj_transform(*c, ax.get_proj())[:2])
                         for c in corners])
        outline = Outline(flat[ConvexHull(flat).vertices])
        for t in ax.texts:                     # centred on their 3-D anchor
            x, y, _ = proj3d.proj_transform(*t.get_position_3d(), ax.get_proj())
            assert outline.contains_point(ax.transData.transform((x, y))), t.get_text()
    assert sum(len(ax.texts) for ax in fig.axes) >= 8
    fig.clf()


def test_cli_plot_zooms_in_on_a_round_bore(tmp_path):
    """Round parts meet in curves, not corners: the round peg's zoomed view
    frames the two-contact curves near the start (the chamfer's rings down to
    the bore's floor, 30 mm below the start) per axis, well inside the 60 mm
    block, beside the whole view."""
    pytest.importorskip("manifold3d")
    import struct

    from round_parts import round_peg_world

    from featuregraph.compiler.plots import _near_start
    path = tmp_path / "round.json"
    path.write_text(json.dumps(round_peg_world(24)))
    out = tmp_path / "round.png"
    assert main(["plot", "cspace", str(path), "-o", str(out)]) == 0
    width, height = struct.unpack(">II", out.read_bytes()[16:24])
    assert width > 2 * height                                   # two views side by side
    world = load_world(path)
    centre, half = _near_start(world, compute_cspace(world))
    assert np.all(np.abs(centre[:2]) < 0.002)                   # on the bore's axis
    assert half[2] >= 0.5 * 0.030 and np.all(half[:2] < 0.01)   # the floor to the start


# ----------------------------------------------------------------------------- layout

def test_import_geometry_fails_outside_the_repository(tmp_path):
    code = ("import importlib.util, sys\n"
            "assert importlib.util.find_spec('featuregraph.geometry') is not None\n"
            "for name in ('geometry', 'runtime', 'compiler', 'projection', 'worlds'):\n"
            "    assert importlib.util.find_spec(name) is None, name\n"
            "print('ok')\n")
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    r = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True,
                       text=True, env=env)
    assert r.returncode == 0 and r.stdout.strip() == "ok", r.stderr


def _imports(path):
    tree = ast.parse(path.read_text())
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.add(node.module)
    return names, tree


@pytest.mark.parametrize("pkg,forbidden", [
    ("geometry", ("featuregraph.compiler", "featuregraph.projection", "featuregraph.runtime",
                  "featuregraph.worlds")),
    ("runtime", ("featuregraph.compiler", "featuregraph.projection")),
])
def test_subpackage_dependencies_flow_one_way(pkg, forbidden):
    for f in (REPO / pkg).rglob("*.py"):
        names, _ = _imports(f)
        bad = [n for n in names if n.startswith(forbidden)]
        assert not bad, (f, bad)


def test_every_module_has_all_and_no_star_imports_or_bare_except():
    for pkg in ("geometry", "compiler", "projection", "runtime", "worlds"):
        for f in (REPO / pkg).rglob("*.py"):
            text = f.read_text()
            _, tree = _imports(f)
            assert any(isinstance(n, (ast.Assign, ast.AnnAssign)) and any(
                getattr(t, "id", None) == "__all__"
                for t in (n.targets if isinstance(n, ast.Assign) else [n.target]))
                for n in tree.body), f"{f} has no __all__"
            assert "import *" not in text, f
            for node in ast.walk(tree):
                if isinstance(node, ast.ExceptHandler):
                    assert node.type is not None, f"bare except in {f}"
                assert not isinstance(node, ast.Assert), f"assert in {f}"


def test_exceptions_subclass_builtins():
    from featuregraph.geometry import errors
    assert issubclass(errors.InputError, ValueError)
    assert issubclass(errors.GeometryError, ValueError)
    assert issubclass(errors.ParameterTypeError, TypeError)
    assert issubclass(errors.WorldError, errors.FeatureGraphError)
    assert issubclass(InputError, errors.FeatureGraphError)



def test_every_verb_that_writes_says_what_where_and_how_long(tmp_path, capsys):
    """One summary line per verb, ending in ``wrote PATH[ and PATH] in T s``
    (compile and a CSV simulate said nothing of it; evaluate never named its
    picture)."""
    g, tr = tmp_path / "g.json", tmp_path / "t.csv"
    runs = [
        (["cspace", "point-hole", "-o", str(tmp_path / "c.json")], [tmp_path / "c.json"]),
        (["compile", "point-hole", "--rollouts", "0", "--backprojection-cells", "0",
          "-o", str(g)], [g]),
        (["simulate", "point-hole", "--action", "down", "--duration", "0.2", "-o", str(tr)],
         [tr]),
        (["observe", str(g), str(tr), "-o", str(tmp_path / "p.csv")], [tmp_path / "p.csv"]),
        (["export", str(g), "--format", "dot", "-o", str(tmp_path / "g.dot")],
         [tmp_path / "g.dot"]),
        (["plot", "graph", str(g), "-o", str(tmp_path / "g.png")], [tmp_path / "g.png"]),
        (["evaluate", str(g), "--trials", "1", "--action", "down", "--duration", "0.2",
          "-o", str(tmp_path / "e.json")], [tmp_path / "e.json", tmp_path / "e.png"]),
    ]
    for argv, paths in runs:
        capsys.readouterr()
        assert main(argv) == 0, argv
        err = capsys.readouterr().err
        last = err.replace("\r", "\n").strip().splitlines()[-1]
        written = " and ".join(str(p) for p in paths)
        assert f"; wrote {written} in " in last and last.endswith(" s"), (argv[0], last)
        assert all(p.exists() for p in paths)
        # a tiny trace's check shows no bar (its rate, on a few kB, was noise)
        assert argv[0] != "observe" or "check trace" not in err, err


@pytest.mark.parametrize("where,field,typo,meant", [
    (("moving",), None, "raduis", "radius"),
    (("controller",), "cone_half_angle_deg", "cone_half_angle", "cone_half_angle_deg"),
    (("obstacles", 0, "box"), "center", "centre", "center"),
])
def test_a_misspelt_world_field_gets_did_you_mean(tmp_path, capsys, where, field, typo, meant):
    name = "box-corner" if "box" in where else "point-hole"
    doc = copy.deepcopy(load_world(bundled_world_paths()[name]).document)
    if where == ("moving",):
        doc["moving"] = {"shape": "disk", typo: 0.01}
    else:
        obj = doc
        for k in where:
            obj = obj[k]
        obj[typo] = obj.pop(field)
    path = tmp_path / "w.json"
    path.write_text(json.dumps(doc))
    assert main(["cspace", str(path), "-o", str(tmp_path / "c.json")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    place = ".".join(str(k) for k in where).replace(".0.", "[0].")
    assert err == [f"featuregraph: {path}: {place}: {typo!r} is not a field here: did you "
                   f"mean {meant!r}?"]


@pytest.mark.parametrize("argv,want", [
    (["compil", "point-hole"], "featuregraph: compil: not a verb: did you mean compile?"),
    (["compile", "point-hole", "--rolouts", "3"],
     "featuregraph: --rolouts: not a flag of compile: did you mean --rollouts?"),
    (["plot", "grph", "g.json"], "featuregraph: grph: not a kind of plot: did you mean graph?"),
    (["compile", "point-hole", "--rollouts", "x"],
     "featuregraph: --rollouts: invalid int value: 'x'"),
    (["simulate", "point-hole"], "featuregraph: --action: required"),
])
def test_argparse_errors_in_the_contract_form(capsys, argv, want):
    assert main(argv) == 2
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert line.startswith(want), line
