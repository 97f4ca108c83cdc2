"""The engine layer: every engine and its simulations have the one interface,
the physics a user picks come from one registry, and no engine's name is
compared outside it."""

import ast
from pathlib import Path

import numpy as np
import pytest

import featuregraph as fg
from featuregraph.projection.damper import nominal_sample
from featuregraph.projection.engines import (ENGINES, PHYSICS, Engine, Simulation, engine_for,
                                             physics_engine)

ROOT = Path(fg.__file__).resolve().parent
ENGINE_NAMES = set(ENGINES) | set(PHYSICS)


@pytest.mark.parametrize("name", ["point-hole", "triangle-block", "guarded-corner",
                                  "box-corner"])
def test_each_world_kind_has_an_engine_with_the_interface(name):
    world = fg.load_world(name)
    engine = physics_engine("native", world)
    assert engine is engine_for(world) and isinstance(engine, Engine)
    cs = fg.compute_cspace(world)
    lab = engine.labeller(world, cs.manifolds, world.tol.label)
    sim = engine.simulation(world, nominal_sample(world, next(iter(world.actions))), lab)
    assert isinstance(sim, Simulation)
    x0 = sim.pose()
    seconds = sum(sim.step() for _ in range(5))
    assert seconds > 0 and np.all(np.isfinite(sim.pose())) and sim.pose().shape == x0.shape


def test_mujoco_simulations_have_the_interface():
    pytest.importorskip("mujoco")
    world = fg.load_world("point-hole")
    engine = physics_engine("mujoco", world)
    assert isinstance(engine, Engine) and engine.name == "mujoco"
    cs = fg.compute_cspace(world)
    lab = engine.labeller(world, cs.manifolds, world.tol.label)
    sim = engine.simulation(world, nominal_sample(world, "down"), lab)
    assert isinstance(sim, Simulation) and sim.step() > 0


def test_a_simulation_refuses_a_world_its_engine_does_not_run():
    from featuregraph.geometry.errors import GeometryError
    from featuregraph.projection.quasistatic import QuasiStaticSimulation
    world = fg.load_world("box-corner")
    with pytest.raises(GeometryError, match="box-corner is a spatial-polyhedron world"):
        QuasiStaticSimulation(world, nominal_sample(world, "down"))
    QuasiStaticSimulation(world.kind.point_world(world), nominal_sample(world, "down"))


def test_the_choices_and_the_api_read_the_registry():
    from featuregraph.compiler.api import ENGINES as API_ENGINES
    from featuregraph.compiler.cli import build_parser
    assert API_ENGINES == tuple(PHYSICS)
    parser = build_parser()
    evaluate = parser._subparsers._group_actions[0].choices["evaluate"]
    choices = next(a.choices for a in evaluate._actions if "--engine" in a.option_strings)
    assert list(choices) == list(PHYSICS)
    with pytest.raises(fg.InputError, match="this release has native, mujoco"):
        fg.evaluate(fg.compile_graph("point-hole", rollouts=0), 1, engine="bullet")


def _engine_name_comparisons(source):
    """``(line, text)`` of every comparison with an engine's name."""
    out = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Compare):
            sides = [node.left, *node.comparators]
            consts = [s for s in sides if isinstance(s, ast.Constant)] + \
                [e for s in sides if isinstance(s, (ast.Tuple, ast.List, ast.Set))
                 for e in s.elts if isinstance(e, ast.Constant)]
            if any(c.value in ENGINE_NAMES for c in consts):
                out.append((node.lineno, ast.unparse(node)))
    return out


def test_no_engine_name_is_compared_outside_the_registry():
    found = []
    for pkg in ("compiler", "projection", "runtime", "geometry"):
        for path in sorted((ROOT / pkg).rglob("*.py")):
            if path.name == "engines.py" and pkg == "projection":
                continue
            found += [(str(path.relative_to(ROOT)), *hit)
                      for hit in _engine_name_comparisons(path.read_text())]
    assert not found, found


def test_the_name_check_sees_each_form():
    assert len(_engine_name_comparisons(
        "a == 'mujoco'\nb in ('planar', 'x')\nc != 'spatial'\nd == 'other'\n")) == 3
