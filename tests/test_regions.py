"""Free-space partitions told apart by where their flight starts (the entry
region), and the observer's whole decoded best path."""

import numpy as np
import pytest
import shapely

import featuregraph as fg
from featuregraph.compiler.evaluate import score_trial
from featuregraph.projection.sensing import simulate_trace
from featuregraph.runtime.observer import Observer
from featuregraph.runtime.regions import EntryRegion


@pytest.fixture(scope="module")
def maze_a3():
    world = fg.load_world("gearshift-maze")
    cs = fg.compute_cspace(world)
    graph = fg.compile_graph(world, rollouts=20, chain=5, seed=1, actions=["a3"])
    # seed 0 starts in the partition the start distribution ranks second
    tr = simulate_trace(world, cs, [("a3", 0.0)], seed=0, graph_doc=graph.document)
    return graph, tr


def _first_label(graph, tr):
    obs = Observer(graph, action="a3")
    res = obs.run(tr["t"], tr["position"], tr["force"], actions=tr["action"])
    return next(iter(res[5][1])).split("|")[0], obs, res


def test_the_start_position_names_the_partition(maze_a3):
    graph, tr = maze_a3
    label, obs, res = _first_label(graph, tr)
    assert label == tr["label"][20].split("|")[0] == "free#1/a3/14"
    score = score_trial(graph.document, tr, res, decoded=obs.decoded_nodes())
    assert score["correct"] / score["samples"] > 0.9
    assert score["correct_decoded"] >= score["correct"]


def test_without_the_region_the_prior_decides(maze_a3, monkeypatch):
    graph, tr = maze_a3
    monkeypatch.setattr(Observer, "_entry_region", lambda self, node: None)
    label, _, _ = _first_label(graph, tr)
    assert label != tr["label"][20].split("|")[0]


def test_region_distance_against_shapely():
    rng = np.random.default_rng(2)
    ring = [[0.0, 0.0], [2.0, 0.0], [2.0, 1.0], [1.0, 1.0], [1.0, 2.0], [0.0, 2.0]]   # an L
    r = EntryRegion([[ring]], 0.05)
    poly = shapely.Polygon(ring)
    for x in rng.uniform(-1.0, 3.0, size=(50, 2)):
        d = poly.exterior.distance(shapely.Point(x)) if not poly.contains(shapely.Point(x)) \
            else 0.0
        assert r.log_likelihood(x) == pytest.approx(-0.5 * (d / 0.05) ** 2)


def test_region_distance_with_holes_and_overlaps_against_shapely():
    """The runtime's own distance (no shapely in an observer's process) on
    regions with holes, overlapping and touching polygons, and closed rings."""
    from featuregraph.runtime.regions import region_geometry
    rng = np.random.default_rng(11)
    donut = [[[0.0, 0.0], [4.0, 0.0], [4.0, 4.0], [0.0, 4.0]],
             [[1.0, 1.0], [3.0, 1.0], [3.0, 3.0], [1.0, 3.0]]]
    star = [[[5.0 + np.cos(a) * (1.5 if k % 2 else 0.6), 2.0 + np.sin(a) * (1.5 if k % 2 else 0.6)]
             for k, a in enumerate(np.linspace(0.0, 2 * np.pi, 10, endpoint=False))]]
    closed = [[[3.5, 3.5], [6.0, 3.5], [6.0, 5.0], [3.5, 5.0], [3.5, 3.5]]]   # overlaps both
    region = [donut, star, closed]
    r = EntryRegion(region, 0.05)
    union = region_geometry(region)
    points = np.vstack([rng.uniform(-1.0, 7.0, size=(400, 2)), [[2.0, 2.0], [4.0, 2.0]]])
    for x in points:
        assert r.distance(x) == pytest.approx(union.distance(shapely.Point(x)), abs=1e-12)


def test_decoded_covers_every_sample_and_ends_on_the_map():
    world = fg.load_world("point-hole")
    graph = fg.compile_graph(world, rollouts=0, seed=1)
    trace = fg.simulate(world, ["down"], seed=3)
    obs = Observer(graph, action="down")
    probs = obs.update(trace.t, trace.position, trace.force)
    nodes = obs.decoded_nodes()
    assert len(nodes) == obs.k and nodes[-1] == next(iter(probs))
    starts = [s for s, _ in obs.decoded()]
    assert starts == sorted(starts) and starts[0] == 0
