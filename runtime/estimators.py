"""Per-node estimators: each turns conditioned samples into innovations, their
variances and log-likelihood increments under one node's models (thesis §6.3,
eq. 6.6-6.10; a node's log-likelihood is the sum over its three models).

* **Constraint** (§8.1.1, Cartesian contacts).  Every contact component is a
  constraint ``c(x; g) = 0`` on the low-passed position with the node's nominal
  geometry ``g`` and its prior covariance (the compiler's ``prior_cov``, the
  nominal-frame prior of eq. 8.69-8.70): lines ``n(phi).x - d``, planes
  ``n.x - d``, circles, corner points and spheres ``|x - c| - r``, cylinders
  ``|(x - p) x u| - r``; rotating polygons' type A and B (below).  The parameters
  are estimated recursively by a
  linearised square-root Kalman filter (:class:`~featuregraph.runtime.kalman.SqrtKalman`),
  so a contacted object's pose comes out of the estimate (§9.1.3).  Every
  hypothesis scores its constraint-side residuals in units of their noise
  (positions along the normals, forces along the tangents: eq. 8.10-8.11's
  scaling), so hypotheses with different numbers of constraints compare
  fairly.  The contact force: each normal's push is uniform up to the largest
  force a contact may carry, with a Gaussian tail for pulls (the constraint is
  unilateral; the uniform density is an Occam factor per constraint, so an
  untouched extra constraint never fits as well as the truth); tangentially
  one Coulomb model for every contact: each contact's friction lies in its own
  tangent directions within ``mu`` times its push - anywhere in that disk
  (segment in the plane) where the contact point sticks, against its motion
  where it slides (eq. 8.29's compensation) - and the force is uniform on the
  sum of the contacts' sets, the rest a zero-mean residual; in free space the
  whole force is noise.
* **Velocity** (§9.1.1): *fixed* is ``N(0, sigma_v^2 I)`` with ``sigma_v`` from the
  sensor and the conditioning filter; *moving* is uniform on ``|v_i| <= v_max``.
* **High frequency** (§7.1): per force channel, an AR(p)-with-mean filter of the
  log-energy with the model's mean and coefficients as the prior; an impact
  node's trailing edge is the trend model ``mu + a n``.

Rotating polygons' type B and type A contacts (eq. 8.33, 8.35 in the
parameters of eq. 8.39: ``(phi, d, a1, a2)`` and the obstacle vertex) are
estimated the same way, on the pose ``(x, y, theta)``; their "normal" for the
force test is the constraint's gradient (eq. 8.36, 8.43).  The batch
eigenvalue solution of §8.1.3.3 is not used.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .components import complement as _complement, constraint_components, make_component
from .kalman import LOG_2PI, ARFilter, TrendFilter

__all__ = ["SensorNoise", "NodeEstimator", "constraint_components", "theta_excess",
           "HF_PRIOR_STD"]

#: Noise allowance (in force-noise units) added to the friction cone's radius.
FRICTION_MARGIN = 3.0

#: Prior standard deviation of the high-frequency models' mean and AR
#: coefficients where the graph's model gives none (its ``mean_std``).
HF_PRIOR_STD = (0.5, 0.3)


@dataclass(frozen=True)
class SensorNoise:
    """Noise of the conditioned signals and the limits of the velocity models.

    Attributes
    ----------
    position, force, velocity : float or (d,) array
        Standard deviations after conditioning, per coordinate or one for all
        (see :meth:`featuregraph.runtime.signals.Conditioner.noise`).
    v_max : float or (d,) array
        Half-widths of the moving velocity model's uniform box.
    friction_speed : float
        Speed above which the force is friction-compensated (eq. 8.29).
    force_max : float
        Largest contact force a normal may carry (the uniform range of the
        normal forces, see :class:`NodeEstimator`); 0 leaves normal forces unscored.
    friction : float
        Coulomb coefficient (the static friction cone of fixed nodes, the sliding
        friction of moving ones).
    theta_sigma : float
        Uncertainty (radians) of the ends of a rotating polygon's contact
        theta-intervals (obstacle pose and angle noise); 0 leaves the
        intervals unchecked.
    """

    position: object
    force: object
    velocity: object
    v_max: object
    friction_speed: float
    force_max: float = 0.0
    friction: float = 0.0
    theta_sigma: float = 0.0


def _unit(v):
    L = float(np.linalg.norm(v))
    return v / L if L > 0 else v


class NodeEstimator:
    """The estimators of one node instance (a node and its start time).

    Parameters
    ----------
    node : dict
        The graph's node.
    models : dict
        Model id -> model.
    noise : SensorNoise
    dims : int
        Position components.
    kinds : collection of str
        The model kinds scored (``constraint``, ``velocity``, ``hf``; default all):
        an ablation to measure what each contributes (e.g. the high-frequency-only
        recognition of §7.3).
    """

    __slots__ = ("node_id", "dims", "noise", "components", "null", "fixed", "hf",
                 "hf_kind", "ncons", "_vvar", "use_constraint", "use_velocity",
                 "stop_llr", "_fsig", "_vmax", "_lam_max", "_log_vvar", "_inv_vvar",
                 "_log_box", "_theta_iv")

    def __init__(self, node, models, noise: SensorNoise, dims,
                 kinds=("constraint", "velocity", "hf")):
        self.node_id = node["id"]
        self.dims = dims
        self.noise = noise
        cm = models[node["models"]["constraint"]]
        self.null = cm.get("type") == "null"
        self.ncons = int(cm.get("constraints", 0))
        pos_var = np.asarray(noise.position, float) ** 2
        self.use_constraint = "constraint" in kinds
        self.use_velocity = "velocity" in kinds
        self.components = [make_component(c, pos_var) for c in constraint_components(cm)] \
            if self.use_constraint else []
        self.fixed = models[node["models"]["velocity"]].get("type") == "fixed"
        hm = models[node["models"]["hf"]]
        self.hf_kind = hm.get("type")
        self.hf = []
        for _ in range(dims if "hf" in kinds else 0):
            if hm.get("model") == "linear-decay":
                S = np.diag([hm.get("mean_std", HF_PRIOR_STD[0]),
                             0.1 * abs(hm.get("slope", 0.1)) + 1e-3])
                self.hf.append(TrendFilter([hm["mean"], hm.get("slope", 0.0)], S,
                                           hm["noise_var"]))
            else:
                p = int(hm.get("ar_order", 0))
                theta = [hm["mean"] * (1.0 - sum(hm.get("ar", [0.0] * p)))] + \
                    list(hm.get("ar", [0.0] * p))
                S = np.diag([hm.get("mean_std", HF_PRIOR_STD[0])] + [HF_PRIOR_STD[1]] * p)
                self.hf.append(ARFilter(p, theta, S, hm["noise_var"]))
        self._fsig = np.broadcast_to(np.asarray(noise.force, float), (dims,)).copy()
        self._vvar = np.broadcast_to(np.asarray(noise.velocity, float), (dims,)) ** 2
        self._vmax = np.broadcast_to(np.asarray(noise.v_max, float), (dims,)).copy()
        self._lam_max = float(noise.force_max)
        self._log_vvar = float(np.sum(np.log(self._vvar)))
        self._inv_vvar = 1.0 / self._vvar
        self._log_box = -float(np.sum(np.log(2.0 * self._vmax)))
        self.stop_llr = 0.0
        # a rotating polygon's contact exists only on its manifold's theta-intervals
        ivs = next((c.get("theta_intervals") for c in constraint_components(cm)
                    if c.get("theta_intervals")), None)
        self._theta_iv = np.asarray(ivs, float).reshape(-1, 2) \
            if (ivs and self.use_constraint and dims == 3 and noise.theta_sigma > 0) else None
        if self._theta_iv is not None and np.any(self._theta_iv[:, 1] - self._theta_iv[:, 0]
                                                 >= 2.0 * math.pi - 1e-12):
            self._theta_iv = None                  # every angle

    def update(self, x, f, v, hf):
        """One conditioned sample.

        Returns
        -------
        ll : float
            Log-likelihood increment (sum over the models).
        z : float
            Sum of squared normalised innovations (for change detection).
        m : int
            Their number (degrees of freedom of ``z``).

        Also sets :attr:`stop_llr`: for a moving node, the log-likelihood ratio of
        the fixed velocity model to the moving one at this sample (0 otherwise) -
        the uniform moving model has no innovations, so a body coming to rest
        shows only in this ratio.
        """
        ll, z, m = 0.0, 0.0, 0
        self.stop_llr = 0.0
        has_v = bool(np.all(np.isfinite(v)))
        normals = []
        for comp in self.components:
            nu, var, l_, n = comp.update(x)
            # in units of the position noise (every hypothesis then scores its d
            # constraint-side directions - positions along the normals, forces
            # along the tangents - in the same units, as eq. 8.10-8.11 scale them)
            ll += l_
            z += nu * nu / var
            m += 1
            normals.append(n)
        # force, in units of its noise: zero in free space, along the normals
        # in contact (a compressive push of any size up to force_max: uniform, the
        # unilateral constraint), the tangential part zero up to friction
        d = self.dims
        if self.use_constraint:
            l_f, q = self._force_terms(f, v if has_v else None, normals, x)
            ll += l_f
            z += q[0]
            m += q[1]
            if self._theta_iv is not None:
                # outside the theta-intervals: a Gaussian tail in the ends'
                # uncertainty (it adds to the innovation energy, not to the
                # degrees of freedom: inside, the term is exactly zero)
                e = theta_excess(float(x[2]), self._theta_iv) / self.noise.theta_sigma
                if e > 0.0:
                    ll -= 0.5 * e * e
                    z += e * e
        # velocity (none until the conditioner has a full span of samples)
        has_v = has_v and self.use_velocity
        if has_v:
            q = float((v * v) @ self._inv_vvar)
        if has_v and self.fixed:
            ll += -0.5 * (d * LOG_2PI + self._log_vvar + q)
            z += q
            m += d
        elif has_v:
            vmax = self._vmax
            lm = self._log_box
            excess = np.abs(v) - vmax
            if excess.max() > 0:
                lm -= 0.5 * float((excess.clip(0) ** 2) @ self._inv_vvar)
            ll += lm
            self.stop_llr = -0.5 * (d * LOG_2PI + self._log_vvar + q) - lm
        # high frequency, one filter per force channel
        for k, filt in enumerate(self.hf):
            y = hf[k]
            if not math.isfinite(y):
                continue
            out = filt.update(y)
            if out is None:
                continue
            nu, var, l_ = out
            ll += l_
            z += nu * nu / var
            m += 1
        return ll, z, m

    def _force_terms(self, f, v, normals, x=None):
        """Log-likelihood of the force (scaled by its noise) and its innovation
        energy and degrees of freedom: eq. 8.10-8.11's scaled residuals under
        Coulomb's law, one model for every contact.

        * free space: every component is noise, ``N(0, 1)``;
        * along each contact normal: the push ``lambda_i`` is uniform on
          ``[0, L]`` (``L = force_max / sigma_f``), with a Gaussian tail below 0
          (a contact cannot pull) - an Occam factor ``-log L`` per constraint,
          so a hypothesis with an extra, untouched constraint no longer fits as
          well as the truth;
        * tangentially (:meth:`_friction`): each contact carries friction in its
          own tangent directions, bounded by Coulomb's ``mu lambda_i`` - a disk
          (a segment in the plane) where the contact point sticks, the half
          against its motion where it slides.
        """
        d = self.dims
        sig = self._fsig
        fs = f / sig                       # unit-variance, independent components
        if self.null:
            q = float(fs @ fs)
            return -0.5 * (d * LOG_2PI + q), (q, d)
        F = self._lam_max
        ll = 0.0
        # a push lambda along the (physical) normal n is lambda * n / sigma here
        Ns = np.array([n / sig for n in normals]).T if normals else np.zeros((d, 0))
        k = Ns.shape[1]
        pushes = np.zeros(k)
        if k and F > 0:
            scale = np.sqrt(np.einsum("ij,ij->j", Ns, Ns))
            Lk = F * scale                 # each push's range in noise units
            if k <= d:
                try:
                    lam = np.linalg.solve(Ns.T @ Ns, Ns.T @ fs) * scale
                except np.linalg.LinAlgError:
                    lam = np.linalg.lstsq(Ns, fs, rcond=None)[0] * scale
                ll += float(np.sum(-np.log(Lk) - 0.5 * np.minimum(lam, 0.0) ** 2 -
                                   0.5 * np.maximum(lam - Lk, 0.0) ** 2))
                pushes = np.maximum(lam, 0.0) / scale                 # physical
            else:
                ll -= float(np.sum(np.log(Lk)))
        if self.ncons >= d or k >= d:
            return ll, (0.0, 0)
        T = _complement(Ns, d) if k else np.eye(d)
        l_t, q = self._friction(fs, T, pushes, normals, x, v)
        return ll + l_t, q

    def _friction(self, fs, T, pushes, normals, x, v):
        """The tangential force in contact (noise units): Coulomb's law per contact.

        Contact ``i`` can carry friction ``W_i beta`` along its own tangent
        directions ``W_i`` (the wrench of its tangent at its contact point: a
        point, disk or sphere's tangent plane, a polygon vertex's edge
        direction with the moment about the pose's reference point) with
        ``|beta| <= b_i = mu lambda_i`` for its measured push ``lambda_i``:
        anywhere in that ball where the contact point sticks (a fixed node, or
        a contact point slower than the friction speed: its sliding direction
        is in the noise), and ``beta = -s b`` for ``s`` in ``[0, 1]`` against
        its sliding direction otherwise.  Projected on the tangent space ``T``
        of the normals, the sets add: on a one-dimensional ``T`` each is an
        interval and the force is uniform on their sum; with one contact and a
        two-dimensional ``T`` the set is a disk (sticking, uniform on it) or a
        segment (sliding: uniform along it, the rest of ``T`` noise).  Each
        bound is widened by :data:`FRICTION_MARGIN` noise units, with unit
        Gaussian tails outside.
        """
        sig = self._fsig
        mu = self.noise.friction
        r = T.T @ fs
        m = T.shape[1]
        sets = []
        for comp, n, lam in zip(self.components, normals, pushes):
            W = comp.friction_directions(x, n)
            A = T.T @ (W / sig[:, None])
            b = mu * float(lam)
            slide = None
            if v is not None and not self.fixed:
                s = W.T @ v
                speed = math.sqrt(float(s @ s))
                if speed > self.noise.friction_speed:
                    slide = s / speed
            sets.append((A, b, slide))
        if m == 1:
            lo = hi = 0.0
            for A, b, slide in sets:
                a = A[0]
                if slide is None:
                    l_, h_ = _friction_interval(b * math.sqrt(float(a @ a)), 0.0)
                else:
                    along = float(a @ slide)
                    l_, h_ = _friction_interval(b * along, math.copysign(1.0, along)
                                                if along else 0.0)
                lo, hi = lo + l_, hi + h_
            return _uniform_ll(float(r[0]), lo, hi), (0.0, 0)
        (A, b, slide), = sets                    # m == 2: one contact
        if A.shape[1] == 1 or slide is not None:
            a = A[:, 0] if slide is None else A @ slide
            na = math.sqrt(float(a @ a))
            if na <= 1e-12:
                q = float(r @ r)
                return -0.5 * (m * LOG_2PI + q), (q, m)
            u = a / na
            ra = float(u @ r)
            ro = r - ra * u
            q = float(ro @ ro)
            lo, hi = _friction_interval(b * na, 0.0 if slide is None else 1.0)
            return _uniform_ll(ra, lo, hi) - 0.5 * (LOG_2PI + q), (q, 1)
        # sticking on a tangent plane: uniform on the disk of friction
        R = b * math.sqrt(abs(float(np.linalg.det(A)))) + FRICTION_MARGIN
        out = max(math.sqrt(float(r @ r)) - R, 0.0)
        return -math.log(math.pi * R * R) - 0.5 * out * out, (0.0, 0)

    def parameters(self):
        """The current estimates of the contact geometry (per component)."""
        return [comp.estimate() for comp in self.components]


def _friction_interval(extent, direction):
    """Friction's range (noise units) along one direction of ``T``: ``extent`` is
    how far Coulomb's bound reaches along it (``>= 0``); ``direction`` is 0 for
    a sticking contact (the range is symmetric) or the sign of the sliding
    direction's component along it (friction lies on the other side).  The far
    ends are widened by :data:`FRICTION_MARGIN` (so a contact with no push
    still has a range as wide as the noise, never an empty one)."""
    reach = abs(extent) + FRICTION_MARGIN
    if direction == 0.0:
        return -reach, reach
    return (-reach, 0.0) if direction > 0 else (0.0, reach)


def _uniform_ll(y, lo, hi):
    """Log-density of ``y`` uniform on ``[lo, hi]`` with unit Gaussian tails."""
    return -math.log(max(hi - lo, 1e-12)) - 0.5 * max(lo - y, 0.0) ** 2 - \
        0.5 * max(y - hi, 0.0) ** 2


def theta_excess(theta, intervals):
    """How far (radians) ``theta`` lies outside the union of ``intervals``
    (``(k, 2)`` array of ``[lo, hi]`` in ``[-pi, pi]``), on the circle; 0 inside."""
    two_pi = 2.0 * math.pi
    best = math.inf
    for lo, hi in intervals:
        # the angle's offset from lo, in [0, 2 pi): inside when it is within the width
        off = (theta - lo) % two_pi
        w = hi - lo
        if off <= w:
            return 0.0
        best = min(best, off - w, two_pi - off)
    return best
