"""A seeded corpus of bad (and awkward but valid) inputs for every verb.

Each :class:`Case` is a command line, the files it needs (written into a
temporary folder first), the exit code it must give and, optionally, words its
stderr must contain.  The classes follow the robustness issue: internal errors
on bad values, malformed graphs, unbounded work, messages, output paths; plus
generic broken files fed to every verb and seeded random mutations of valid
worlds, graphs and traces (whose exit must be 0 or 2, never 1).

Fixtures (written once per folder by :func:`make_fixtures`): ``w2.json`` (the
bundled point-hole world), ``w3.json`` (the guarded corner), ``g.json`` (point-hole
compiled without rollouts), ``t.csv`` (a short simulated point-hole trace).
"""

from __future__ import annotations

import copy
import json
import random
from dataclasses import dataclass, field
from pathlib import Path

__all__ = ["Case", "make_fixtures", "corpus", "VERBS_WORLD", "VERBS_GRAPH"]

#: verbs that read a world (argv templates; {w} is the world, {o} the output)
VERBS_WORLD = [
    ["cspace", "{w}", "-o", "{o}.json", "--quiet"],
    ["compile", "{w}", "-o", "{o}.json", "--rollouts", "0", "--quiet"],
    ["simulate", "{w}", "--action", "{a}", "--duration", "0.05", "-o", "{o}.csv", "--quiet"],
    ["plot", "cspace", "{w}", "-o", "{o}.png"],
]
#: verbs that read a graph ({g})
VERBS_GRAPH = [
    ["inspect", "{g}", "--json"],
    ["observe", "{g}", "{t}", "-o", "{o}.csv", "--quiet"],
    ["evaluate", "{g}", "--trials", "1", "--duration", "0.05", "-o", "{o}.json", "--quiet"],
    ["export", "{g}", "--format", "dot", "-o", "{o}.dot"],
    ["plot", "graph", "{g}", "-o", "{o}.png"],
]


@dataclass
class Case:
    """One command line and what it must do."""

    name: str
    klass: str
    argv: list
    files: dict = field(default_factory=dict)   # name -> str or bytes
    exit: int | tuple = 2
    stderr_has: tuple = ()                      # words stderr must contain (lower case)
    stderr_lacks: tuple = ("np.float", "np.int", "traceback")
    output: str | None = None                   # a file that must not exist after exit 2


def make_fixtures(folder: Path):
    """Write the shared valid fixtures into ``folder`` (idempotent)."""
    from featuregraph.compiler.cli import main
    from featuregraph.worlds import bundled_world_paths
    folder = Path(folder)
    paths = bundled_world_paths()
    for name, target in (("point-hole", "w2.json"), ("guarded-corner", "w3.json")):
        if not (folder / target).exists():
            (folder / target).write_text(Path(paths[name]).read_text())
    if not (folder / "g.json").exists():
        assert main(["compile", str(folder / "w2.json"), "-o", str(folder / "g.json"),
                     "--rollouts", "0", "--quiet"]) == 0
    if not (folder / "t.csv").exists():
        assert main(["simulate", str(folder / "w2.json"), "--action", _first_action(folder),
                     "--duration", "0.2", "--seed", "1", "-o", str(folder / "t.csv"),
                     "--quiet"]) == 0


def _first_action(folder):
    return json.loads((Path(folder) / "w2.json").read_text())["actions"][0]["name"]


def _docs(folder):
    folder = Path(folder)
    return (json.loads((folder / "w2.json").read_text()),
            json.loads((folder / "w3.json").read_text()),
            json.loads((folder / "g.json").read_text()),
            (folder / "t.csv").read_text())


def _dump(doc):
    return json.dumps(doc, indent=1)


def _fill(argv, **kw):
    return [a.format(**kw) for a in argv]


def _world_cases(w2, w3, action):
    """Bad world values (each a mutated bundled world) run through ``cspace``."""
    out = []

    def add(name, doc, words=(), verb=None, exit=2, ext=".json"):
        fname = f"{name}{ext}"
        argv = verb or ["cspace", fname, "-o", "out.json", "--quiet"]
        out.append(Case(name, "world value", [a.replace("{f}", fname) for a in argv],
                        {fname: doc if isinstance(doc, (str, bytes)) else _dump(doc)},
                        exit=exit, stderr_has=words, output="out.json"))

    d = copy.deepcopy(w2)
    d["obstacles"][0]["vertices"][2] = d["obstacles"][0]["vertices"][2] + [0.0]
    add("vertex-3-coords", d, ("obstacles[0].vertices[2]",))
    d = copy.deepcopy(w2)
    d["obstacles"][0]["vertices"] = [[0, 0], [1, 1], [1, 0], [0, 1]]
    add("bow-tie", d, ("self-intersect",))
    d = copy.deepcopy(w2)
    d["obstacles"][0]["vertices"] = [[0, -1], [1, -1], [2, -1], [3, -1]]
    add("collinear-ring", d, ("collinear",))
    d = copy.deepcopy(w3)
    d["obstacles"][0]["box"]["size"] = [1e-300, 0.24, 0.02]
    add("box-1e-300", d, ("obstacles[0].box.size",))
    d = copy.deepcopy(w3)
    d["obstacles"][1]["box"]["size"] = [0.0, 0.2, 0.04]
    add("box-zero", d, ("obstacles[1].box.size",))
    for bad in (0.5, "loud", None):
        d = copy.deepcopy(w2)
        d["obstacles"][0]["texture"] = {"vibration_sigmas": bad}
        add(f"texture-{bad}", d, ("obstacles[0].texture.vibration_sigmas",))
    d = copy.deepcopy(w2)
    d["obstacles"][0]["texture"] = {"roughness": 3}
    add("texture-unknown-field", d, ("obstacles[0].texture",))
    out += _polyhedral_body_cases(w2, w3, add)
    d = copy.deepcopy(w2)
    d["controller"]["damping"] = [1e-300, 1e-300]
    add("damping-1e-300", d, ("controller.damping",))
    for key in ("position_sigma", "force_sigma"):
        d = copy.deepcopy(w2)
        d["sensor"][key] = 0
        add(f"{key}-0", d, (f"sensor.{key}",))
        d = copy.deepcopy(w2)
        d["sensor"][key] = [0.01, 0.0]
        add(f"{key}-list-0", d, (f"sensor.{key}",))
    d = copy.deepcopy(w2)
    d["sensor"]["rate_hz"] = 1e9
    add("rate-1e9", d, ("sensor.rate_hz",),
        verb=["simulate", "{f}", "--action", action, "-o", "out.csv", "--quiet"])
    d = copy.deepcopy(w2)
    d["start"]["pose"] = [1e300, 1e300]
    add("start-1e300", d, ("start.pose",))
    d = copy.deepcopy(w2)
    d["obstacles"][0]["vertices"][0] = [1e300, -1e300]
    add("vertex-1e300", d, ("obstacles[0].vertices",))
    d = copy.deepcopy(w2)
    d["actions"][0]["force"] = [1e300, 0.0]
    add("force-1e300", d, ("actions[0].force",))
    d = copy.deepcopy(w3)
    d["obstacles"][0]["box"]["center"] = [0.0, 0.0, 1e200]
    add("box-far", d, ("obstacles[0].box.center",))
    add("json-deep", "[" * 200000 + "]" * 200000, ("nest",))
    add("json-deep-dict", '{"a":' * 100000 + "1" + "}" * 100000, ("nest",))
    add("bigint", _dump(w2).replace('"friction": 0.1', '"friction": ' + "9" * 5000, 1)
        if '"friction": 0.1' in _dump(w2) else
        _dump(w2).replace('"friction":', '"friction": ' + "9" * 5000 + ", \"x\":", 1),
        ("digits",))
    add("bigint-plain", '{"format": ' + "7" * 5000 + "}", ("digits",))
    add("float-overflow", _dump(w2).replace('"rate_hz": 1000', '"rate_hz": 1e999', 1),
        ("sensor.rate_hz",))
    add("empty", "", ("empty",))
    add("binary", b"\x00\xff\xfe\x89PNG\r\n\x1a\n" * 20, ("utf-8",))
    add("latin1", _dump(w2).replace("point", "p\u00f6int", 1).encode("latin-1"), ("utf-8",))
    add("array", "[1, 2, 3]", ("object",))
    add("truncated", _dump(w2)[:200], ("json",))
    # valid but awkward: a UTF-8 byte-order mark, CRLF line ends
    add("bom", "\ufeff" + _dump(w2), exit=0)
    add("crlf", _dump(w2).replace("\n", "\r\n"), exit=0)
    return out


#: A unit cube's vertices and outward triangles (the polyhedral body cases).
_CUBE_V = [[x, y, z] for x in (-0.01, 0.01) for y in (-0.01, 0.01) for z in (-0.01, 0.01)]
_CUBE_F = [[0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5], [0, 4, 5], [0, 5, 1], [2, 3, 7],
           [2, 7, 6], [0, 2, 6], [0, 6, 4], [1, 5, 7], [1, 7, 3]]


def _polyhedral_body_cases(w2, w3, add):
    """A translating box or polyhedron that is not one: through ``add`` (the
    world-value cases' helper); returns nothing of its own."""
    def body(moving, base=w3):
        d = copy.deepcopy(base)
        d["moving"] = moving
        return d

    add("box-size-0", body({"shape": "box", "size": [0.02, 0.0, 0.02]}), ("moving.size",))
    add("box-no-size", body({"shape": "box"}), ("moving", "size"))
    add("box-with-vertices", body({"shape": "box", "size": [0.02] * 3, "vertices": _CUBE_V}),
        ("moving.vertices",))
    add("box-with-radius", body({"shape": "box", "size": [0.02] * 3, "radius": 0.01}),
        ("moving.radius",))
    add("box-in-the-plane", body({"shape": "box", "size": [0.02] * 3}, w2),
        ("moving.shape", "dimension 3"))
    add("sphere-with-faces", body({"shape": "sphere", "radius": 0.005, "faces": _CUBE_F}),
        ("moving.faces",))
    dent = copy.deepcopy(_CUBE_V)
    dent[7] = [0.002, 0.002, 0.002]
    add("polyhedron-not-convex", body({"shape": "polyhedron", "vertices": dent,
                                       "faces": _CUBE_F}), ("moving.faces", "not convex"))
    add("polyhedron-inward", body({"shape": "polyhedron", "vertices": _CUBE_V,
                                   "faces": [f[::-1] for f in _CUBE_F]}),
        ("moving", "inward"))
    add("polyhedron-open", body({"shape": "polyhedron", "vertices": _CUBE_V,
                                 "faces": _CUBE_F[:-1]}), ("moving", "not closed"))
    add("polyhedron-2d-vertices", body({"shape": "polyhedron",
                                        "vertices": [v[:2] for v in _CUBE_V],
                                        "faces": _CUBE_F}), ("moving.vertices",))
    add("polyhedron-index", body({"shape": "polyhedron", "vertices": _CUBE_V,
                                  "faces": _CUBE_F[:-1] + [[1, 7, 9]]}),
        ("moving.faces[11]", "out of range"))
    d = body({"shape": "box", "size": [0.02] * 3})
    d["start"]["pose"] = [0.0, 0.0, 0.005]                    # sunk into the table
    add("box-start-overlaps", d, ("start.pose", "overlaps", "table"))
    return []


def _optional_field_cases(w2, action):
    """Every optional field dropped: valid worlds, run end to end (compile fast)."""
    out = []
    variants = {
        "no-obstacle-sigma": lambda d: d.pop("obstacle_sigma", None),
        "no-units": lambda d: d.pop("units", None),
        "no-description": lambda d: d.pop("description", None),
        "no-action-descriptions": lambda d: [a.pop("description", None) for a in d["actions"]],
    }
    for name, drop in variants.items():
        d = copy.deepcopy(w2)
        drop(d)
        out.append(Case(name, "optional field", ["compile", f"{name}.json", "-o", "og.json",
                                                  "--rollouts", "0", "--quiet"],
                        {f"{name}.json": _dump(d)}, exit=0))
    # a translating box with every optional field dropped at once
    from featuregraph.worlds import bundled_world_path
    d = json.loads(Path(bundled_world_path("box-corner")).read_text())
    for drop in variants.values():
        drop(d)
    out.append(Case("box-no-optional-fields", "optional field",
                    ["compile", "box.json", "-o", "og.json", "--rollouts", "0", "--quiet"],
                    {"box.json": _dump(d)}, exit=0))
    return out


def _graph_cases(g):
    """Malformed graphs, each through ``observe`` and ``inspect``."""
    out = []

    def add(name, doc, words):
        for verb in (["observe", "{f}", "t.csv", "-o", "out.csv", "--quiet"],
                     ["inspect", "{f}", "--json"]):
            fname = f"{name}.graph.json"
            out.append(Case(f"{name}/{verb[0]}", "malformed graph",
                            [a.replace("{f}", fname) for a in verb], {fname: _dump(doc)},
                            stderr_has=words, output="out.csv"))

    con = [i for i, n in enumerate(g["nodes"]) if n["kind"] == "contact"][0]
    d = copy.deepcopy(g)
    d["nodes"][1]["id"] = d["nodes"][0]["id"]
    add("duplicate-node", d, ("nodes[1].id", "duplicate"))
    d = copy.deepcopy(g)
    d["models"][1]["id"] = d["models"][0]["id"]
    add("duplicate-model", d, ("models[1].id", "duplicate"))
    d = copy.deepcopy(g)
    d["nodes"][con]["models"]["constraint"] = d["nodes"][con]["models"]["velocity"]
    add("slot-kind", d, (f"nodes[{con}].models.constraint", "velocity"))
    d = copy.deepcopy(g)
    cid = d["nodes"][con]["models"]["constraint"]
    mi = next(i for i, m in enumerate(d["models"]) if m["id"] == cid)
    d["models"][mi].pop("components")
    add("no-components", d, (f"models[{mi}]", "components"))
    d = copy.deepcopy(g)
    d["models"][mi]["components"][0].pop("normal", None)
    d["models"][mi]["components"][0].pop("center", None)
    add("component-fields", d, (f"models[{mi}].components[0]",))
    d = copy.deepcopy(g)
    d["models"][mi]["components"][0]["prior_cov"] = None
    add("prior-cov-null", d, (f"models[{mi}].components[0].prior_cov",))
    d = copy.deepcopy(g)
    d["models"][mi]["components"][0]["prior_cov"] = [[1.0]]
    add("prior-cov-shape", d, (f"models[{mi}].components[0].prior_cov",))
    d = copy.deepcopy(g)
    d["initial"] = {}
    for n in d["nodes"]:
        n["initial_probability"] = 0.0
    d["start_per_action"] = {}
    add("no-start", d, ("start",))
    d = copy.deepcopy(g)
    d["start_per_action"] = {d["actions"][0]["name"]: {"nowhere": 1.0}}
    add("start-unknown-node", d, ("start_per_action", "nowhere"))
    d = copy.deepcopy(g)
    d["initial"] = {"nowhere": 1.0}
    add("initial-unknown-node", d, ("initial", "nowhere"))
    d = copy.deepcopy(g)
    d["world"].pop("moving")
    add("world-no-moving", d, ("world", "moving"))
    d = copy.deepcopy(g)
    d["world"]["friction"] = -1
    add("world-bad-friction", d, ("world.friction",))
    d = copy.deepcopy(g)
    d["world"]["sensor"]["force_sigma"] = 0
    add("world-sigma-0", d, ("world.sensor.force_sigma",))
    d = copy.deepcopy(g)
    vid = next(m for m in d["models"] if m["kind"] == "velocity" and m["type"] == "fixed")
    vid.pop("velocity_sigma")
    add("velocity-no-sigma", d, ("velocity_sigma",))
    d = copy.deepcopy(g)
    hm = next(i for i, m in enumerate(d["models"]) if m["kind"] == "hf")
    d["models"][hm]["noise_var"] = 0.0
    add("hf-noise-0", d, (f"models[{hm}].noise_var",))
    d = copy.deepcopy(g)
    d["edges"].append({"source": d["nodes"][0]["id"], "target": "nowhere", "kind": "path",
                       "action": None, "count": 1, "probability": 1.0})
    add("edge-unknown-node", d, ("edges", "nowhere"))
    return out


def _trace_cases(trace, g):
    out = []
    lines = trace.splitlines()
    header, rows = lines[0], lines[1:]
    cols = header.split(",")

    def add(name, text, words=(), exit=2):
        fname = f"{name}.csv"
        out.append(Case(name, "trace", ["observe", "g.json", fname, "-o", "out.csv", "--quiet"],
                        {fname: text}, exit=exit, stderr_has=words, output="out.csv"))

    fx = cols.index("fx")
    big = [r.split(",") for r in rows]
    big[5][fx] = "1e300"
    add("force-1e300", "\n".join([header] + [",".join(r) for r in big]) + "\n",
        ("line 7", "fx"))
    long_cell = [r.split(",") for r in rows]
    long_cell[3][fx] = "1" * 200000
    add("field-200000", "\n".join([header] + [",".join(r) for r in long_cell]) + "\n",
        ("line 5",))
    add("bom", "\ufeff" + trace, exit=0)
    add("trailing-blank-lines", trace + "\n\n\n", exit=0)
    add("crlf", trace.replace("\n", "\r\n"), exit=0)
    add("one-row", "\n".join([header, rows[0]]) + "\n", ("sample",))
    add("header-only", header + "\n", ("no samples",))
    # 10 Hz samples for a 1 kHz graph: every 100th row
    add("rate-10hz", "\n".join([header] + rows[::100]) + "\n", ("rate",))
    t = [r.split(",") for r in rows]
    ti = cols.index("t")
    gap = [list(r) for r in t]
    for r in gap[len(gap) // 2:]:
        r[ti] = repr(float(r[ti]) + 100.0)
    add("gap-100s", "\n".join([header] + [",".join(r) for r in gap]) + "\n", ("gap",), exit=0)
    add("not-csv", "\x00\x01\x02", ("",))
    keep = [k for k in range(len(cols)) if k != fx]
    add("missing-column", "\n".join([",".join(cols[k] for k in keep)] +
                                    [",".join(r.split(",")[k] for k in keep) for r in rows])
        + "\n", ("missing column 'fx'",))
    return out


def _output_cases(action):
    """Bad output paths for every verb that writes a file."""
    out = []
    writers = [
        ["cspace", "w2.json", "--quiet", "-o"],
        ["compile", "w2.json", "--rollouts", "0", "--quiet", "-o"],
        ["simulate", "w2.json", "--action", action, "--duration", "0.05", "--quiet", "-o"],
        ["observe", "g.json", "t.csv", "--quiet", "-o"],
        ["export", "g.json", "--format", "dot", "-o"],
        ["plot", "graph", "g.json", "-o"],
        ["evaluate", "g.json", "--trials", "1", "--duration", "0.05", "--quiet", "-o"],
    ]
    for argv in writers:
        for name, target, words in (("dir", "adir", ("folder",)), ("proc", "/proc/x", ("/proc",)),
                                    ("empty", "", ("empty",)),
                                    ("missing-folder", "nodir/x.out", ("folder",))):
            out.append(Case(f"{argv[0]}-o-{name}", "output path", argv + [target],
                            {"adir/.keep": ""}, stderr_has=words))
    out.append(Case("plot-xyz", "output path", ["plot", "graph", "g.json", "-o", "x.xyz"],
                    stderr_has=("xyz",), output="x.xyz"))
    out.append(Case("plot-cspace-xyz", "output path", ["plot", "cspace", "w2.json", "-o",
                                                       "x.xyz"], stderr_has=("xyz",)))
    out.append(Case("evaluate-o-png", "output path", ["evaluate", "g.json", "--trials", "1",
                                                      "--duration", "0.05", "-o", "out.png"],
                    stderr_has=(".json",), output="out.png"))
    out.append(Case("plot-theta-nonrotating", "flag", ["plot", "cspace", "w2.json", "-o",
                                                       "p.png", "--theta", "0.3"],
                    stderr_has=("--theta",), output="p.png"))
    out.append(Case("plot-theta-nan", "flag", ["plot", "cspace", "w2.json", "-o", "p.png",
                                               "--theta", "nan"], stderr_has=("--theta",),
                    output="p.png"))
    return out


def _flag_cases(action):
    out = []
    sim = ["simulate", "w2.json", "--action", action, "--quiet", "-o", "out.csv"]
    for flag, value, words in (("--duration", "inf", ("--duration",)),
                               ("--duration", "nan", ("--duration",)),
                               ("--duration", "1e5", ("--duration", "memory")),
                               ("--duration", "-1", ("--duration",)),
                               ("--seed", "-3", ("--seed",)),
                               ("--explore", "inf", ("--explore",))):
        out.append(Case(f"simulate{flag}={value}", "flag", sim + [flag, value],
                        stderr_has=words, output="out.csv"))
    out.append(Case("simulate--at-nan", "flag", ["simulate", "w2.json", "--action", action,
                                                 "--action", action, "--at", "nan", "-o",
                                                 "out.csv", "--quiet"],
                    stderr_has=("--at",), output="out.csv"))
    comp = ["compile", "w2.json", "--quiet", "-o", "out.json"]
    for flag, value, words in (("--scheduler", "not an address", ("--scheduler",)),
                               ("--scheduler", "tcp://", ("--scheduler",)),
                               ("--backprojection-cells", "100000", ("--backprojection-cells",)),
                               ("--rollouts", "-1", ("--rollouts",)),
                               ("--rollouts", "10000000000", ("--rollouts",)),
                               ("--chain", "-1", ("--chain",)),
                               ("--workers", "0", ("--workers",)),
                               ("--curved-pieces", "100000", ("--curved-pieces",)),
                               ("--action", "nosuch", ("nosuch",))):
        out.append(Case(f"compile{flag}={value}", "flag", comp + [flag, value],
                        stderr_has=words, output="out.json"))
    out.append(Case("compile-workers-1000", "unbounded", ["compile", "w2.json", "--rollouts", "2",
                                                          "--chain", "0", "--workers", "1000",
                                                          "-o", "wk.json"],
                    exit=0, stderr_has=("workers=1000",)))
    out.append(Case("evaluate-trials-0", "flag", ["evaluate", "g.json", "--trials", "0"],
                    stderr_has=("--trials",)))
    out.append(Case("evaluate-duration-inf", "flag", ["evaluate", "g.json", "--trials", "1",
                                                      "--duration", "inf"],
                    stderr_has=("--duration",)))
    out.append(Case("evaluate-trials-huge", "flag", ["evaluate", "g.json", "--trials",
                                                     "100000000"], stderr_has=("--trials",)))
    out.append(Case("observe-action-unknown", "flag", ["observe", "g.json", "t.csv",
                                                       "--action", "nosuch"],
                    stderr_has=("nosuch",)))
    out.append(Case("world-is-dir", "file", ["cspace", "adir"], {"adir/.keep": ""},
                    stderr_has=("folder",)))
    out.append(Case("graph-is-dir", "file", ["inspect", "adir"], {"adir/.keep": ""},
                    stderr_has=("folder",)))
    out.append(Case("trace-is-dir", "file", ["observe", "g.json", "adir"], {"adir/.keep": ""},
                    stderr_has=("folder",)))
    out.append(Case("world-missing", "file", ["cspace", "nosuch.json"],
                    stderr_has=("no such file",)))
    return out


_BROKEN = {
    "empty": "",
    "not-json": "this is not json",
    "array": "[]",
    "wrong-format": '{"format": "something.else", "version": 1}',
    "binary": b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR",
    "deep": "[" * 100000 + "]" * 100000,
    "null": "null",
}


def _broken_file_cases(action):
    """Generic broken files through every verb that reads a world or a graph."""
    out = []
    for name, content in _BROKEN.items():
        fname = f"broken-{name}.json"
        for tmpl in VERBS_WORLD:
            argv = _fill(tmpl, w=fname, o="bo", a=action)
            out.append(Case(f"{tmpl[0]}-{tmpl[1] if tmpl[0] == 'plot' else ''}-{name}",
                            "broken file", argv, {fname: content},
                            output=argv[argv.index("-o") + 1]))
        for tmpl in VERBS_GRAPH:
            argv = _fill(tmpl, g=fname, o="bo", t="t.csv")
            out.append(Case(f"{tmpl[0]}-graph-{name}", "broken file", argv, {fname: content},
                            output=argv[argv.index("-o") + 1] if "-o" in argv else None))
        out.append(Case(f"simulate-graph-{name}", "broken file",
                        ["simulate", "w2.json", "--action", action, "--graph", fname,
                         "--duration", "0.05", "-o", "sg.csv", "--quiet"], {fname: content},
                        output="sg.csv"))
    return out


def _mutate(doc, rng):
    """Replace one random leaf (or drop one random key) of a JSON document."""
    doc = copy.deepcopy(doc)
    paths = []

    def walk(node, path):
        if isinstance(node, dict):
            for k, v in node.items():
                paths.append(path + [k])
                walk(v, path + [k])
        elif isinstance(node, list):
            for i, v in enumerate(node[:6]):
                paths.append(path + [i])
                walk(v, path + [i])

    walk(doc, [])
    path = rng.choice(paths)
    parent = doc
    for p in path[:-1]:
        parent = parent[p]
    junk = rng.choice([None, -1, 0, 1e308, -1e-300, "x", "", [], {}, [1, 2, 3], True,
                       [[0, 0]], 10 ** 30, 0.5])
    if isinstance(parent, dict) and rng.random() < 0.3:
        parent.pop(path[-1])
    else:
        parent[path[-1]] = junk
    return doc, path


def _mutation_cases(w2, w3, g, trace, seed, count):
    rng = random.Random(seed)
    out = []
    for k in range(count):
        which = rng.choice(["w2", "w3", "g", "t"])
        if which in ("w2", "w3"):
            doc, path = _mutate(w2 if which == "w2" else w3, rng)
            fname = f"mut{k}.json"
            argv = ["cspace", fname, "-o", "mo.json", "--quiet"] if which == "w2" else \
                ["compile", fname, "--rollouts", "0", "-o", "mo.json", "--quiet"]
            if which == "w3":
                # validation only: a 3-D C-space is seconds; stop after the world check
                argv = ["simulate", fname, "--action", "nosuch-action", "-o", "mo.csv"]
            out.append(Case(f"mutate-{which}-{k}-{'.'.join(map(str, path))}", "mutation", argv,
                            {fname: _dump(doc)}, exit=(0, 2)))
        elif which == "g":
            doc, path = _mutate(g, rng)
            fname = f"mut{k}.graph.json"
            out.append(Case(f"mutate-g-{k}-{'.'.join(map(str, path))}", "mutation",
                            ["observe", fname, "t.csv", "-o", "mo.csv", "--quiet"],
                            {fname: _dump(doc)}, exit=(0, 2)))
        else:
            lines = trace.splitlines()
            i = rng.randrange(1, len(lines))
            cells = lines[i].split(",")
            j = rng.randrange(len(cells))
            cells[j] = rng.choice(["", "nan", "-inf", "x", "1e400", "0x10", " 1 ", "1,2",
                                   "1e-400", '"', "\x00"])
            lines[i] = ",".join(cells)
            fname = f"mut{k}.csv"
            out.append(Case(f"mutate-t-{k}-{i}-{j}", "mutation",
                            ["observe", "g.json", fname, "-o", "mo.csv", "--quiet"],
                            {fname: "\n".join(lines) + "\n"}, exit=(0, 2)))
    return out


def corpus(folder, seed=0, mutations=60):
    """Every case for the fixtures in ``folder`` (see :func:`make_fixtures`)."""
    w2, w3, g, trace = _docs(folder)
    action = w2["actions"][0]["name"]
    return (_world_cases(w2, w3, action) + _optional_field_cases(w2, action) +
            _graph_cases(g) + _trace_cases(trace, g) + _output_cases(action) +
            _flag_cases(action) + _broken_file_cases(action) +
            _mutation_cases(w2, w3, g, trace, seed, mutations))
