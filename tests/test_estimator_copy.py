"""The observer spawns paths with copies of one never-updated estimator per
node: a copy must behave as an estimator built from the graph's dicts, and
updating it must leave the original as it was."""

import numpy as np
import pytest

import featuregraph as fg
from featuregraph.runtime.estimators import NodeEstimator


@pytest.mark.parametrize("name", ["point-hole", "triangle-block", "square-peg"])
def test_a_copy_scores_as_a_new_estimator_and_leaves_its_original(name):
    graph = fg.compile_graph(name, rollouts=0, backprojection_cells=0)
    obs = fg.Observer(graph)
    world = fg.load_world(name)
    trace = fg.simulate(world, [graph.actions[0]], seed=2, duration=0.4)
    cs = obs.conditioner.process(trace.t, trace.position, trace.force)
    contact = [n for n, nd in obs.nodes.items() if nd.get("contacts")][:3]
    for node in [next(iter(obs._free_nodes))] + contact:
        proto = NodeEstimator(obs.nodes[node], obs.models, obs.noise, obs.dims)
        before = proto.copy()
        twins = [proto.copy(), proto.copy()]
        built = NodeEstimator(obs.nodes[node], obs.models, obs.noise, obs.dims)
        for i in range(len(cs)):
            sample = (cs.position[i], cs.force[i], cs.velocity[i], cs.hf[i])
            want = built.update(*sample)
            assert twins[0].update(*sample) == want, (node, i)
        # the second copy, updated only now, starts where the prototype is: unmoved
        first = (cs.position[0], cs.force[0], cs.velocity[0], cs.hf[0])
        assert twins[1].update(*first) == before.update(*first)
        assert [f.past for f in proto.hf.filters] == [
            f.past for f in NodeEstimator(obs.nodes[node], obs.models, obs.noise,
                                          obs.dims).hf.filters]
        if proto.constraint is not None:          # its contact estimates: the graph's
            for comp in proto.constraint.components:
                assert np.array_equal(comp.kf.theta, comp.g) and comp.kf.n == 0
