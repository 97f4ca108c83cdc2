"""A constraint component type is defined once (issue 27): the compiler's
builders, the runtime's estimators and the specs have the same types; every
bundled world's components carry exactly their spec's fields and parameters;
each spec's nominal constraint holds on the manifold the component was built
from (sampled where the C-space put it), and each runtime estimator, started
at the nominal parameters, gives the spec's constraint and normal; the
C-space solvers' constraint of each contact is its component's."""

from __future__ import annotations

import numpy as np
import pytest

import featuregraph as fg
from featuregraph.compiler.components import BUILDERS
from featuregraph.compiler.models import ConstraintBuilder
from featuregraph.geometry.component_specs import SPECS, nominal
from featuregraph.geometry.constraints import constraint_for
from featuregraph.runtime.components import COMPONENTS, make_component

from world_params import bundled_world_params

__all__: list = []


def test_the_registries_agree():
    assert set(BUILDERS) == set(COMPONENTS) == set(SPECS)
    for t, cls in COMPONENTS.items():
        assert cls.fields == SPECS[t].fields


def _poses(m, dof):
    """Poses on a manifold: its samples, ends, points (with theta where the
    kind rotates); empty where its geometry gives none of those."""
    g = m.geometry
    t = g.get("type")
    if t == "stratum":               # a smooth stratum: poses on its exact pieces
        P = [_poses(p, dof) for p in m.pieces if p.dimension == m.dimension]
        return np.vstack(P) if P else np.zeros((0, dof))
    if t == "segment":
        a, b = np.array(g["start"], float), np.array(g["end"], float)
        P = a + np.linspace(0.2, 0.8, 3)[:, None] * (b - a)
        if "theta" in g:
            P = np.hstack([P, np.full((3, 1), float(g["theta"]))])
        return P
    if t == "arc":
        ang = np.linspace(g["start_angle"], g["end_angle"], 5)[1:-1]
        return np.array(g["center"]) + g["radius"] * np.stack([np.cos(ang), np.sin(ang)], 1)
    if t == "point":
        return np.array([g["point"]], float)
    if t == "curve" and "points" in g:
        return np.array(g["points"], float)[1:-1]
    if t is not None and t.endswith("patch"):
        return np.array(g["samples"], float)
    return np.zeros((0, dof))


@pytest.mark.parametrize("name", bundled_world_params())
def test_bundled_components_match_their_specs(name):
    world = fg.load_world(name)
    cs = fg.compute_cspace(world)
    builder = ConstraintBuilder(world)
    rng = np.random.default_rng(0)
    checked = held = 0
    for m in cs.manifolds:
        if m.is_free:
            continue
        model = builder.build(m)
        poses = _poses(m, world.dof)
        # the exact pieces of a tessellated surface's stratum lie off its smooth
        # C-surface by the sagitta, 1 - cos(pi / 64) = 1.2e-3 of its radius (the
        # curve's own spread where the component has none)
        curved = m.geometry.get("type") == "stratum" and len(poses)
        spread = float(np.max(np.linalg.norm(poses - poses.mean(0), axis=1))) if curved else 0
        for contact, comp in zip(m.contacts, model["components"]):
            sp = SPECS[comp["type"]]
            # the C-space solvers' constraint is the same component, unrounded
            solver = constraint_for(world, contact)
            assert solver.kind == comp["type"]
            for X in poses[:2]:
                if len(X) == world.dof:
                    assert solver.value(X) == pytest.approx(nominal(comp, X)[0],
                                                            abs=1e-9 * world.scale)
            assert set(sp.fields) <= set(comp), (m.id, comp["type"])
            k = sp.n_params(comp)
            assert len(comp["parameters"]) == k and np.shape(comp["prior_cov"]) == (k, k)
            if sp.parameters:
                assert tuple(comp["parameters"]) == sp.parameters
            # the constraint holds where the C-space put the manifold
            held_tol = 1e-6 * world.scale + \
                (1.5e-3 * max(spread, float(comp.get("radius", 0.0))) if curved else 0.0)
            for X in poses:
                if len(X) == world.dof:
                    c, _ = nominal(comp, X)
                    assert abs(c) < held_tol, (m.id, comp["type"], c)
                    held += 1
            # the runtime estimator at the nominal parameters is the spec
            est = make_component(comp, 1e-12)
            for _ in range(3):
                X = np.asarray(world.start_pose, float)[:world.dof] + \
                    rng.normal(size=world.dof) * 0.01 * world.scale
                c, grad = nominal(comp, X)
                c_rt, _, grad_rt = est.residual(X)
                assert c_rt == pytest.approx(c, abs=1e-12 * world.scale), (m.id, comp["type"])
                np.testing.assert_allclose(grad_rt, grad, atol=1e-9)
                checked += 1
    assert checked > 0 and held > 0
