"""Maximum-likelihood constraint frames (thesis §8.1.1, eq. 8.22-8.24) and the
degree-of-constraint test (§8.2) on synthetic blocks of 25 samples."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from featuregraph.projection.sensing import constraint_block
from featuregraph.runtime.constraint_mle import (block_log_likelihood,
                                                 degree_of_constraint, estimate_frame,
                                                 frame_angle_error, frame_log_likelihood,
                                                 friction_compensate, scatter_matrix)

SX, SW = 1e-5, 0.0026     # the low-passed noise of the bundled sensors (§7.1)


def block(rng, k, n=25, mu=0.3, d=3):
    """k rigid constraints with random normals; hand-like motion in the tangent space
    (250 Hz), normal forces about 0.2 N, Coulomb friction against the motion
    (:func:`featuregraph.projection.sensing.constraint_block`)."""
    b = constraint_block(rng, k, n=n, d=d, position_sigma=SX, force_sigma=SW, friction=mu)
    return b["position"], b["force"], b["normals"], b["velocity"]


def test_friction_filter_removes_the_velocity_component():
    F = np.array([[1.0, 2.0, 3.0]])
    V = np.array([[0.0, 0.0, 5.0]])
    np.testing.assert_allclose(friction_compensate(F, V), [[1.0, 2.0, 0.0]])


def test_block_likelihood_without_friction_is_the_scatter_form():
    """Eq. 8.23: with no friction term the score is -(log det P^T I P + d) / 2."""
    rng = np.random.default_rng(1)
    X, W, _, _ = block(rng, 1)
    I = scatter_matrix(X, W, SX, SW, friction=False)
    for _ in range(5):
        R = Rotation.random(random_state=int(rng.integers(1 << 30))).as_matrix()
        a = block_log_likelihood((X - X.mean(0)) / SX, W / SW, None, R, 1, friction=False)
        assert a == pytest.approx(frame_log_likelihood(I, R, 1), rel=1e-12)


@pytest.mark.parametrize("k", [1, 2])
def test_estimate_is_the_maximum_and_close_to_the_truth(k):
    rng = np.random.default_rng(10 + k)
    errs = []
    for _ in range(15):
        X, W, N, V = block(rng, k)
        Ne, ll = estimate_frame(X, W, k, SX, SW, velocity=V)
        errs.append(frame_angle_error(Ne, N))
        # the optimum beats the true frame and random frames (reciprocal bases)
        Xs, Ws = (X - X.mean(0)) / SX, W / SW
        R_true = np.linalg.qr(np.column_stack([N, rng.standard_normal((3, 3 - k))]))[0]
        R_true[:, :k] = N
        n = len(X)
        assert ll >= n * block_log_likelihood(Xs, Ws, V, R_true, k) - 1e-6
        for _ in range(20):
            R = Rotation.random(random_state=int(rng.integers(1 << 30))).as_matrix()
            assert ll >= n * block_log_likelihood(Xs, Ws, V, R, k) - 1e-6
    # Table 8.3 had 1.2 and 0.5 degrees mean error with 1 and 2 constraints on the
    # thesis's data; these blocks (25 samples, 10 mm/s, 2e-5 m and 5e-3 N noise) give
    # about 2 and 1 degrees
    assert np.mean(errs) < (3.0 if k == 1 else 2.0)


def test_degree_of_constraint_confusion_in_3d():
    """§8.2 with blocks of 25 samples: the thesis's diagonal is 1.00 / 0.97 / 0.97 / 1.00.
    The velocity given is the motion's own: friction follows it, and a velocity
    differenced from these noisy positions (18 degrees of direction noise at
    10 mm/s) leaves enough friction in the tangent plane to make one contact
    look like two - the velocity estimate, not the test, limits it then."""
    rng = np.random.default_rng(3)
    conf = np.zeros((4, 4))
    trials = 30
    for k in range(4):
        for _ in range(trials):
            X, W, _, V = block(rng, k)
            conf[k, degree_of_constraint(X, W, SX, SW, velocity=V)[0]] += 1
    conf /= trials
    assert np.all(np.diag(conf) >= 0.93), conf


def test_a_constraint_must_push():
    """A smooth free-space path is planar within the noise over 25 samples; the
    likelihood alone calls some such blocks one (unloaded) contact, the push rule
    none, and it keeps every loaded block's count."""
    rng = np.random.default_rng(8)
    free_ungated, free_gated, loaded = 0, 0, 0
    trials = 40
    for _ in range(trials):
        b = constraint_block(rng, 0, n=25, position_sigma=SX, force_sigma=SW,
                             tremor_correlation=0.9)
        X, W, V = b["position"], b["force"], b["velocity"]
        free_ungated += degree_of_constraint(X, W, SX, SW, velocity=V, min_push=0.0)[0] == 0
        free_gated += degree_of_constraint(X, W, SX, SW, velocity=V)[0] == 0
        X, W, _, V = block(rng, 2)
        loaded += degree_of_constraint(X, W, SX, SW, velocity=V)[0] == 2
    assert free_ungated < trials and free_gated == trials
    assert loaded == trials


def test_planar_frames():
    rng = np.random.default_rng(4)
    for k in (0, 1, 2):
        X, W, N, V = block(rng, k, d=2)
        assert degree_of_constraint(X, W, SX, SW, velocity=V)[0] == k
        if k == 1:
            Ne, _ = estimate_frame(X, W, 1, SX, SW, velocity=V)
            assert frame_angle_error(Ne, N) < 2.0


def test_bad_k():
    with pytest.raises(ValueError):
        estimate_frame(np.zeros((5, 3)), np.zeros((5, 3)), 4, SX, SW)


def test_alignment_deviation_and_prior_rate():
    from featuregraph.runtime.constraint_mle import alignment_deviation, frame_prior_rate
    R = np.eye(3)
    assert alignment_deviation(R, 1, np.array([[1.0], [0.0], [0.0]])) == pytest.approx(0, abs=1e-12)
    c = math.cos(math.radians(20))
    Rx = Rotation.from_euler("y", 20, degrees=True).as_matrix()
    # one normal 20 degrees off: 1 - cos for the normal and the tangent it shares
    dev = alignment_deviation(Rx, 1, np.array([[1.0], [0.0], [0.0]]))
    assert dev == pytest.approx(2 * (1 - c), abs=1e-9)
    assert frame_prior_rate(15.0) == pytest.approx((2 / 3) / (1 - math.cos(math.radians(15))))


@pytest.mark.slow
def test_frame_discrimination_with_the_nominal_prior():
    """§8.3, Fig 8.6: a block scored against the true nominal frame and one rotated by
    20 degrees about x (prior sd 15 degrees, 25 samples): the true one wins in at
    least 95 % of the blocks (the thesis: over 98 %)."""
    rng = np.random.default_rng(8)
    wins, trials = 0, 40
    for _ in range(trials):
        X, W, N, V = block(rng, 1)
        alt = Rotation.from_euler("x", 20, degrees=True).as_matrix() @ N
        _, l_true = estimate_frame(X, W, 1, SX, SW, velocity=V, nominal=N)
        _, l_alt = estimate_frame(X, W, 1, SX, SW, velocity=V, nominal=alt)
        wins += l_true > l_alt
    assert wins / trials >= 0.95
