"""Every public function, called wrongly, says which function and parameter
and what is wrong, as an :class:`featuregraph.InputError` (a ``ValueError``),
every problem at once (issue 28 §4)."""

from __future__ import annotations

import numpy as np
import pytest

import featuregraph as fg

__all__: list = []


@pytest.fixture(scope="module")
def world():
    return fg.load_world("point-hole")


@pytest.fixture(scope="module")
def graph(world):
    return fg.compile_graph(world, rollouts=0, seed=1)


def _twice(obs, t1, t2):
    """Two single samples, the second at ``t2`` after the first at ``t1``."""
    obs.update(t1, [0.0, 0.0], [0.0, 0.0])
    return obs.update(t2, [0.0, 0.0], [0.0, 0.0])


CALLS = {
    "Observer(world)": (lambda w, g: fg.Observer(w), ["Observer(): graph: must be a FeatureGraph"]),
    "Observer(action)": (lambda w, g: fg.Observer(g, action="upp"),
                         ["Observer(): action: no action named 'upp' (the graph has down"]),
    "Observer(numbers)": (lambda w, g: fg.Observer(g, p_prune=2, threshold="x", max_paths=0,
                                                   gap=-1, fit_level=float("nan")),
                          ["p_prune: must be a probability in (0, 1], got 2",
                           "threshold: must be a number > 0, got 'x'",
                           "max_paths: must be a whole number >= 1, got 0",
                           "gap: must be a number > 0", "fit_level: must be a number > 0"]),
    "Observer(models)": (lambda w, g: fg.Observer(g, models=("force",)),
                         ["Observer(): models: must be a non-empty subset"]),
    "update(columns)": (lambda w, g: fg.Observer(g).update([0.0], [1.0, 2.0, 3.0], [0.0, 0.0]),
                        ["Observer.update(): position: needs 2 columns (x, y), got 3"]),
    "update(nan)": (lambda w, g: fg.Observer(g).update([0.0, 0.001], [[np.nan, 0.0]] * 2,
                                                       [[0.0, 0.0]] * 2),
                    ["Observer.update(): position: sample 0 is not finite"]),
    "update(time)": (lambda w, g: fg.Observer(g).update([0.001, 0.0], [[0.0, 0.0]] * 2,
                                                        [[0.0, 0.0]] * 2),
                     ["Observer.update(): t: must increase: sample 1 at 0.0 s comes after 0.001 s"]),
    # one sample a call (the floats path) refuses what the block path refuses
    "update(one, columns)": (lambda w, g: fg.Observer(g).update(0.0, [1.0, 2.0, 3.0],
                                                                [0.0, 0.0]),
                             ["Observer.update(): position: needs 2 columns (x, y), got 3"]),
    "update(one, nan)": (lambda w, g: fg.Observer(g).update(0.0, [0.0, 0.0],
                                                            [0.0, float("inf")]),
                         ["Observer.update(): force: sample 0 is not finite"]),
    "update(one, time)": (lambda w, g: _twice(fg.Observer(g), 0.002, 0.001),
                          ["Observer.update(): t: must increase: sample 0 at 0.001 s comes "
                           "after 0.002 s"]),
    "set_action": (lambda w, g: fg.Observer(g).set_action("fly"),
                   ["Observer.set_action(): action: no action named 'fly'"]),
    "evaluate(world)": (lambda w, g: fg.evaluate(w, 1), ["evaluate(): graph: must be a FeatureGraph"]),
    "evaluate(trials)": (lambda w, g: fg.evaluate(g, "x"), ["evaluate(): trials: must be an integer"]),
    "evaluate(engine)": (lambda w, g: fg.evaluate(g, 1, engine="bullet"),
                         ["evaluate(): engine: unknown engine 'bullet'"]),
    "simulate(graph)": (lambda w, g: fg.simulate(g, ["down"]),
                        ["simulate(): world: must be a World", "got FeatureGraph"]),
    "simulate(action)": (lambda w, g: fg.simulate(w, ["nope"]),
                         ["simulate(): actions: no action named 'nope'"]),
    "simulate(engine)": (lambda w, g: fg.simulate(w, ["down"], engine="bullet"),
                         ["simulate(): engine: unknown engine 'bullet' (this release has "
                          "native, mujoco)"]),
    "compile(graph)": (lambda w, g: fg.compile_graph(g), ["compile_graph(): world: must be a World"]),
    "compile(rollouts)": (lambda w, g: fg.compile_graph(w, rollouts="a"),
                          ["compile_graph(): rollouts: must be an integer"]),
    "cspace(graph)": (lambda w, g: fg.compute_cspace(g),
                      ["compute_cspace(): world: must be a World", "got FeatureGraph"]),
    "load_world(int)": (lambda w, g: fg.load_world(42),
                        ["load_world(): path_or_name: must be a world file", "got int"]),
    "load_graph(int)": (lambda w, g: fg.load_graph(42), ["load_graph(): path: must be a graph"]),
    "RobotFrame(None)": (lambda w, g: fg.RobotFrame(None),
                         ["RobotFrame(): world_doc: must be a world document"]),
    "RobotFrame(bias)": (lambda w, g: fg.RobotFrame(g.document["world"], bias=[1, 2]),
                         ["RobotFrame(): bias: must be six finite numbers"]),
}


@pytest.mark.parametrize("name", list(CALLS))
def test_a_wrong_call_names_the_function_and_parameter(world, graph, name):
    call, wanted = CALLS[name]
    with pytest.raises(fg.InputError) as info:
        call(world, graph)
    text = str(info.value)
    assert isinstance(info.value, ValueError)
    for want in wanted:
        assert want in text, (want, text)


def test_simulate_on_mujoco_without_mujoco_says_how_to_get_it(world, monkeypatch, tmp_path,
                                                              capsys):
    """Where the mujoco package is missing, ``engine="mujoco"`` says what to
    install, not an ImportError; the command line exits 2 with it and writes
    nothing."""
    from featuregraph.compiler.cli import main
    from featuregraph.projection import mujoco_engine
    monkeypatch.setattr(mujoco_engine, "available", lambda: False)
    with pytest.raises(fg.InputError, match=r"pip install 'featuregraph\[mujoco\]'"):
        fg.simulate(world, ["down"], engine="mujoco", duration=0.1)
    out = tmp_path / "t.csv"
    assert main(["simulate", "point-hole", "--action", "down", "--engine", "mujoco",
                 "--duration", "0.1", "-o", str(out)]) == 2
    assert "featuregraph[mujoco]" in capsys.readouterr().err and not out.exists()
