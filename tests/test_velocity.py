"""The RTS velocity smoother against closed forms: with no acceleration it is the
least-squares line through the block, slope and standard error alike."""

import numpy as np
import pytest

from featuregraph.geometry.errors import ParameterValueError
from featuregraph.projection.sensing import constraint_block
from featuregraph.runtime.velocity import smoothed_velocity


def test_no_acceleration_is_the_least_squares_line():
    rng = np.random.default_rng(3)
    n, sigma = 40, 0.02
    t = np.arange(n, dtype=float)
    X = np.column_stack([1.0 + 0.3 * t, -2.0 + 0.05 * t]) + sigma * rng.standard_normal((n, 2))
    V, v_sigma = smoothed_velocity(X, sigma, 1e-12)
    slopes = [np.polyfit(t, X[:, j], 1)[0] for j in range(2)]
    np.testing.assert_allclose(V, np.tile(slopes, (n, 1)), atol=1e-9)
    # the standard error of a fitted slope: sigma sqrt(12 / (n^3 - n))
    np.testing.assert_allclose(v_sigma, sigma * np.sqrt(12.0 / (n ** 3 - n)), rtol=1e-2)


def test_dt_scales_the_velocity():
    rng = np.random.default_rng(4)
    X = np.cumsum(rng.standard_normal((30, 3)), axis=0)
    V1, s1 = smoothed_velocity(X, 0.1, 0.5)
    V2, s2 = smoothed_velocity(X, 0.1, 0.5 / 0.004 ** 2, dt=0.004)
    np.testing.assert_allclose(V2 * 0.004, V1, rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(s2 * 0.004, s1, rtol=1e-6)


def test_direction_better_than_differences_on_a_hand_motion():
    rng = np.random.default_rng(5)
    errs = {"smoothed": [], "differenced": []}
    for _ in range(30):
        b = constraint_block(rng, 0, n=60, tremor_correlation=0.9)
        X, V = b["position"], b["velocity"]
        Vs, _ = smoothed_velocity(X, 1e-5, 1.5e-5 * np.sqrt(1 - 0.81))
        Vd = np.zeros_like(X)
        Vd[4:-4] = (X[8:] - X[:-8]) / 8.0
        for name, E in (("smoothed", Vs), ("differenced", Vd)):
            errs[name].append(np.linalg.norm(E[4:-4] - V[4:-4], axis=1))
    rms = {k: float(np.sqrt(np.mean(np.concatenate(v) ** 2))) for k, v in errs.items()}
    assert rms["smoothed"] < 0.8 * rms["differenced"]


@pytest.mark.parametrize("X,sx,sa", [(np.zeros((1, 2)), 1.0, 1.0), (np.zeros(5), 1.0, 1.0),
                                     (np.zeros((5, 2)), 0.0, 1.0), (np.zeros((5, 2)), 1.0, -1.0)])
def test_bad_arguments(X, sx, sa):
    with pytest.raises(ParameterValueError):
        smoothed_velocity(X, sx, sa)
