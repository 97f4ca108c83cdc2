"""The package's shape: no import cycles between modules (function-level
imports included), subpackages depending one way, and the world kind decided
in one place.

The import graph is read from the source with :mod:`ast`, so an import hidden
inside a function counts as much as one at the top of a module.
"""

import ast
from pathlib import Path

import networkx as nx
import pytest

__all__: list = []

REPO = Path(__file__).resolve().parents[1]
SUBPACKAGES = ("geometry", "compiler", "projection", "runtime", "worlds")


def _module_files(root=REPO, subpackages=SUBPACKAGES):
    """featuregraph module name -> source file."""
    out = {"featuregraph": root / "__init__.py"}
    for pkg in subpackages:
        for f in sorted((root / pkg).rglob("*.py")):
            parts = f.relative_to(root).with_suffix("").parts
            if parts[-1] == "__init__":
                parts = parts[:-1]
            out[".".join(("featuregraph",) + parts)] = f
    return out


def _resolve(name, modules):
    """The featuregraph module an imported dotted name lands in (or None)."""
    while name and name not in modules:
        name = name.rpartition(".")[0]
    return name or None


def import_graph(root=REPO, subpackages=SUBPACKAGES):
    """Directed graph module -> module it imports (anywhere in its source)."""
    modules = _module_files(root, subpackages)
    g = nx.DiGraph()
    g.add_nodes_from(modules)
    for mod, path in modules.items():
        package = mod if path.name == "__init__.py" else mod.rpartition(".")[0]
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            targets = []
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                base = node.module or ""
                if node.level:
                    up = package.split(".")
                    up = up[:len(up) - (node.level - 1)]
                    base = ".".join(up + ([base] if base else []))
                # "from pkg import name": the submodule pkg.name if there is one
                targets = [f"{base}.{a.name}" if f"{base}.{a.name}" in modules else base
                           for a in node.names]
            for t in targets:
                hit = _resolve(t, modules) if t.startswith("featuregraph") else None
                if hit is not None and hit != mod:
                    g.add_edge(mod, hit, line=node.lineno)
    return g


def _cycles(g):
    return [sorted(c) for c in nx.strongly_connected_components(g) if len(c) > 1]


def test_no_import_cycles():
    g = import_graph()
    cycles = _cycles(g)
    described = []
    for comp in cycles:
        cyc = nx.find_cycle(g.subgraph(comp))
        described.append(" -> ".join(f"{a} (line {g.edges[a, b]['line']})"
                                     for a, b in cyc) + f" -> {cyc[0][0]}")
    assert not cycles, "import cycles:\n" + "\n".join(described)


@pytest.mark.parametrize("pkg,forbidden", [
    ("geometry", ("compiler", "projection", "runtime", "worlds")),
    ("runtime", ("compiler", "projection")),
    ("projection", ("compiler",)),
])
def test_subpackages_depend_one_way(pkg, forbidden):
    g = import_graph()
    bad = [(a, b) for a, b in g.edges
           if a.split(".")[1:2] == [pkg] and b.split(".")[1:2] and
           b.split(".")[1] in forbidden]
    assert not bad, bad


def test_the_cycle_check_sees_function_level_and_relative_imports(tmp_path):
    """The checker itself, on a made-up package: a cycle closed only by a
    relative import inside a function is found, and without it none is."""
    (tmp_path / "__init__.py").write_text("")
    (tmp_path / "geometry").mkdir()
    (tmp_path / "geometry" / "__init__.py").write_text("")
    (tmp_path / "geometry" / "a.py").write_text("from featuregraph.geometry.b import f\n")
    (tmp_path / "geometry" / "b.py").write_text("def f():\n    from . import a\n")
    assert _cycles(import_graph(tmp_path, ("geometry",))) == [
        ["featuregraph.geometry.a", "featuregraph.geometry.b"]]
    (tmp_path / "geometry" / "b.py").write_text("def f():\n    import math\n")
    assert _cycles(import_graph(tmp_path, ("geometry",))) == []


#: What an observer in a robot's process must not import: the physics engines,
#: the geometry libraries, the plotting, graph and schema libraries, scipy
#: (0.35 s for scipy.signal alone) and every C-space solver.
RUNTIME_FORBIDDEN = ("pymunk", "shapely", "scipy", "networkx", "jsonschema", "trimesh", "fcl",
                     "manifold3d", "matplotlib", "numba", "mujoco", "rtree", "contourpy",
                     "featuregraph.compiler", "featuregraph.projection")
#: The geometry modules the runtime may use: errors, file formats, tolerances,
#: the contact types' formulas and the world kinds' descriptions.
RUNTIME_GEOMETRY = {"featuregraph.geometry", "featuregraph.geometry.errors",
                    "featuregraph.geometry.formats", "featuregraph.geometry.tolerances",
                    "featuregraph.geometry.component_specs", "featuregraph.geometry.world",
                    "featuregraph.geometry.bodies", "featuregraph.geometry.cones",
                    "featuregraph.geometry.kinds", "featuregraph.geometry.kinds.base",
                    *(f"featuregraph.geometry.kinds.{k}" for k in (
                        "planar_point", "planar_polygon", "rotating_polygon", "spatial_point",
                        "spatial_polyhedron"))}


@pytest.mark.parametrize("name", ["point-hole", "triangle-block", "guarded-corner",
                                  "box-corner"])
def test_the_runtime_imports_no_solver_engine_or_heavy_library(tmp_path, name):
    """An observer ships alone: with every heavy library made unimportable,
    the top-level runtime names load a graph and observe it sample by sample
    (how a control loop calls it) and as a short file's block, and only the
    light geometry modules load."""
    import subprocess
    import sys
    code = (
        "import sys\n"
        f"for m in {RUNTIME_FORBIDDEN!r}:\n"
        "    sys.modules[m] = None\n"              # importing one now raises ImportError
        "import numpy as np, featuregraph as fg\n"
        f"g = fg.load_graph({str(tmp_path / 'g.json')!r})\n"
        "obs = fg.Observer(g)\n"
        "d = len(obs.pos_cols)\n"
        "x0 = np.asarray(g.document['world']['start']['pose'], float)\n"
        "for k in range(60):\n"
        "    p = obs.update(k / 1000.0, x0, np.zeros(d))\n"
        "assert abs(sum(p.values()) - 1) < 1e-9\n"
        "n = 3000\n"                              # a short file's block: no scipy.signal either
        "p = fg.Observer(g).update(np.arange(n) / 1000.0, np.tile(x0, (n, 1)), np.zeros((n, d)))\n"
        "assert abs(sum(p.values()) - 1) < 1e-9\n"
        "print(' '.join(m for m in sys.modules if m.startswith('featuregraph.geometry')))\n")
    import featuregraph as fg
    fg.compile_graph(name, rollouts=0, backprojection_cells=0).save(tmp_path / "g.json")
    r = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True,
                       text=True)
    assert r.returncode == 0, r.stderr
    assert set(r.stdout.split()) <= RUNTIME_GEOMETRY, set(r.stdout.split()) - RUNTIME_GEOMETRY


def test_compiling_and_simulating_import_no_plotting(tmp_path):
    """matplotlib (0.3 s to import) loads only for a picture: a compile, a
    simulated trace and an evaluation without one never import it; in the
    plane neither do the spatial solver and numba's kernels (0.5 s more)."""
    import subprocess
    import sys
    code = ("import sys, featuregraph as fg\n"
            "g = fg.compile_graph('point-hole', rollouts=0, backprojection_cells=0)\n"
            "fg.simulate('point-hole', ['down'], seed=1, duration=0.1)\n"
            "fg.evaluate(g, 1, actions=['down'], duration=0.2)\n"
            "print(sorted(m for m in sys.modules if m.split('.')[0] in ('matplotlib', 'numba')\n"
            "             or m == 'featuregraph.geometry.spatial'))\n")
    r = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True,
                       text=True)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == "[]", r.stdout


def _kind_tests(source):
    """``(line, text)`` of every comparison that tests a world's dimension or its
    moving body's shape (``world.dimension == 3``, ``w.moving.shape in (...)``,
    ``doc["dimension"] != 2``)."""
    out = []
    for node in ast.walk(ast.parse(source)):
        if not isinstance(node, ast.Compare):
            continue
        for side in [node.left, *node.comparators]:
            text = ast.unparse(side)
            if isinstance(side, ast.Attribute) and (
                    (side.attr == "shape" and text.endswith("moving.shape")) or
                    (side.attr == "dimension" and
                     ast.unparse(side.value).split(".")[-1] in ("world", "w"))):
                out.append((node.lineno, ast.unparse(node)))
            elif isinstance(side, ast.Subscript) and \
                    ast.unparse(side.slice) in ("'dimension'", '"dimension"'):
                out.append((node.lineno, ast.unparse(node)))
    return out


def test_only_the_kind_modules_test_a_worlds_dimension_or_shape():
    """A world kind is one object in one module: code elsewhere asks
    ``world.kind`` instead of comparing the dimension or the body's shape."""
    found = []
    for mod, path in _module_files().items():
        if mod.startswith("featuregraph.geometry.kinds"):
            continue
        found += [f"{mod}:{line}: {text}"
                  for line, text in _kind_tests(path.read_text(encoding="utf-8"))]
    assert not found, "kind tests outside geometry/kinds:\n" + "\n".join(found)


def test_the_kind_test_check_sees_each_form():
    src = ("if world.dimension == 3: pass\n"
           "x = 1 if self.world.moving.shape in ('point', 'disk') else 2\n"
           "ok = doc['dimension'] != 2\n"
           "fine = m.dimension == 0 and world.kind.rotates\n")
    assert sorted(line for line, _ in _kind_tests(src)) == [1, 2, 3]
