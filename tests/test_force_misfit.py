"""A contact node's force misfits - friction beyond Coulomb's bound, a pulling
contact - reach the innovation energy the change detector tests, while a force
the model allows adds none (Coulomb's cone is uniform inside, eq. 4.35)."""

import numpy as np
import pytest

from featuregraph.runtime.estimators import SensorNoise
from featuregraph.runtime.models import ConstraintModel

SIGMA = 0.01
NOISE = SensorNoise(position=np.array([1e-5, 1e-5]), force=np.array([SIGMA, SIGMA]),
                    velocity=np.array([1e-3, 1e-3]), v_max=np.array([0.1, 0.1]),
                    friction_speed=3e-3, force_max=1.0, friction=0.2)
FLOOR = {"kind": "constraint", "type": "contact", "dof": 2, "constraints": 1,
         "components": [{"type": "line", "normal": [0.0, 1.0], "offset": 0.0,
                         "parameters": ["phi", "d"],
                         "prior_cov": [[1e-6, 0.0], [0.0, 1e-8]]}]}


def _terms(force, at_rest=True):
    model = ConstraintModel(FLOOR, NOISE, 2, at_rest)
    return model.force_terms(np.asarray(force, float), np.zeros(2), [np.array([0.0, 1.0])],
                             np.zeros(2))


@pytest.mark.parametrize("tangential", [0.0, 0.05, -0.19])
def test_inside_the_cone_adds_no_energy(tangential):
    _, (z, m) = _terms([tangential, 1.0])           # |f_t| <= mu f_n = 0.2 (+ margin)
    assert z == 0.0 and m == 0


def test_beyond_coulomb_is_a_misfit():
    ll_in, _ = _terms([0.1, 1.0])
    ll_out, (z, m) = _terms([0.6, 1.0])             # 0.4 N past the 0.2 N bound
    excess = 0.4 / SIGMA - 3.0                      # less the 3-sigma margin
    assert z == pytest.approx(excess ** 2, rel=1e-6) and m == 0
    assert ll_out < ll_in - 0.4 * excess ** 2


def test_a_pull_is_a_misfit():
    _, (z, _) = _terms([0.0, -0.05])                # the floor pulling down
    assert z == pytest.approx((0.05 / SIGMA) ** 2, rel=1e-6)


def test_one_line_twice_splits_its_push():
    """A graph whose contact set names one line twice (exactly, or 1e-14 rad
    apart, as a single-precision mesh gives) scores a press without a singular
    solve: the push splits between the two, neither pulls, and both copies
    give the same likelihood."""
    twice = dict(FLOOR, constraints=2, components=FLOOR["components"] * 2)
    model = ConstraintModel(twice, NOISE, 2, True)
    out = []
    for gap in (0.0, 1e-14):
        n2 = np.array([np.sin(gap), np.cos(gap)])
        out.append(model.force_terms(np.array([0.05, 1.0]), np.zeros(2),
                                     [np.array([0.0, 1.0]), n2], np.zeros(2)))
    (ll_a, (z_a, _)), (ll_b, (z_b, _)) = out
    assert np.isfinite(ll_a) and z_a == 0.0 and z_b == 0.0
    assert ll_b == pytest.approx(ll_a, abs=1e-9)
