"""The runtime's measurement models: one class per model kind (thesis §6.3,
§7.1-7.3, §8.1.1, §9.1.1), each chosen from a graph's model by its ``kind``
and, within the kind, its ``type``.

Each class owns what its model means to the observer: the fields a graph file
must give (:meth:`problems`, used by :mod:`.graphio`), its prior (from the
compiler's parameters), its residuals and its log-likelihood terms.  A node's
estimator (:class:`~featuregraph.runtime.estimators.NodeEstimator`) is one
instance of each kind; its log-likelihood increment is their sum (eq. 6.6-6.10).

* :class:`ConstraintModel` (§8.1.1): the contact components of
  :mod:`.components` on the low-passed pose, each normal's push, and one
  Coulomb friction model for every contact (below);
* :class:`VelocityModel` (§9.1.1): ``fixed`` (:class:`FixedVelocity`,
  ``N(0, sigma_v^2 I)``) or ``moving`` (:class:`MovingVelocity`, uniform on
  ``|v_i| <= v_max``);
* :class:`HFModel` (§7.1, §7.3): per force channel, an AR(p)-with-mean filter
  of the log-energy (:class:`ARLevel`) or an impact's trailing edge, the trend
  ``mu + a n`` (:class:`LinearDecay`).

A new velocity or high-frequency form is one subclass here (registered by its
``type`` or ``model``) and its builder in :mod:`featuregraph.compiler.models`; a
new contact type is one class in :mod:`.components` and one builder in
:mod:`featuregraph.compiler.components`.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod

import numpy as np

from featuregraph.geometry.component_specs import SPECS
from featuregraph.geometry.tolerances import BOUND_ROUNDING, DEPENDENT_NORMALS

from .checks import is_number, vector_problem
from .components import (COMPONENTS, complement as _complement, constraint_components,
                         make_component)
from .kalman import LOG_2PI, ARFilter, TrendFilter
from .slots import copy_slots

__all__ = ["ConstraintModel", "VelocityModel", "FixedVelocity", "MovingVelocity",
           "HFModel", "ARLevel", "LinearDecay", "MODEL_KINDS", "model_problems",
           "theta_excess", "FRICTION_MARGIN", "HF_PRIOR_STD"]

#: Noise allowance (in force-noise units) added to the friction cone's radius.
FRICTION_MARGIN = 3.0

#: Prior standard deviation of the high-frequency models' mean and AR
#: coefficients where the graph's model gives none (its ``mean_std``).
HF_PRIOR_STD = (0.5, 0.3)


# ------------------------------------------------------------------ constraint
class ConstraintModel:
    """A node's contact constraint model: positions on its contacts, the force
    along their normals and Coulomb friction along their tangents.

    Every contact component is a constraint ``c(x; g) = 0`` on the low-passed
    pose, its parameters estimated recursively (:mod:`.components`), so a
    contacted object's pose comes out of the estimate (§9.1.3).  Its residuals
    are scored in units of their noise (positions along the normals, forces
    along the tangents: eq. 8.10-8.11's scaling), so hypotheses with different
    numbers of constraints compare fairly.  A rotating polygon's contacts exist
    only on their theta-intervals: outside, a Gaussian tail in the ends'
    uncertainty ``noise.theta_sigma``.

    Parameters
    ----------
    model : dict
        The graph's constraint model (``null`` or ``contact``).
    noise : SensorNoise
    dims : int
        Pose coordinates.
    at_rest : bool
        The node's velocity model is fixed: every contact sticks.

    Examples
    --------
    >>> from featuregraph.runtime.estimators import SensorNoise
    >>> noise = SensorNoise(1e-4, 0.05, 1e-3, 0.1, 3e-3)
    >>> free = ConstraintModel({"kind": "constraint", "type": "null"}, noise, 2, False)
    >>> round(free.update(np.zeros(2), np.zeros(2), None, 0.0, 0.0, 0)[0], 4)
    -1.8379
    """

    kind = "constraint"
    __slots__ = ("components", "null", "ncons", "noise", "dims", "at_rest", "_fsig",
                 "_lam_max", "_theta_iv", "_fixed", "_frame")

    def __init__(self, model, noise, dims, at_rest):
        self.noise, self.dims, self.at_rest = noise, dims, bool(at_rest)
        self.null = model.get("type") == "null"
        self.ncons = int(model.get("constraints", 0))
        pos_var = np.asarray(noise.position, float) ** 2
        comps = constraint_components(model)
        self.components = [make_component(c, pos_var) for c in comps]
        # contacts whose normals and friction directions depend on neither the
        # pose nor the estimate (planes) share one frame over all samples
        self._fixed = all(c.fixed_directions for c in self.components)
        self._frame = None
        self._fsig = np.broadcast_to(np.asarray(noise.force, float), (dims,)).copy()
        self._lam_max = float(noise.force_max)
        ivs = next((c.get("theta_intervals") for c in comps if c.get("theta_intervals")),
                   None)
        self._theta_iv = np.asarray(ivs, float).reshape(-1, 2) \
            if (ivs and noise.theta_sigma > 0) else None
        if self._theta_iv is not None and np.any(self._theta_iv[:, 1] - self._theta_iv[:, 0]
                                                 >= 2.0 * math.pi - 1e-12):
            self._theta_iv = None                  # every angle

    @staticmethod
    def problems(model, where):
        """What a constraint model lacks: ``[(field path, message)]``."""
        t = model.get("type")
        if t == "null":
            return []
        comps = model.get("components")
        if not isinstance(comps, list) or not comps:
            return [(f"{where}.components", f"a {t!r} constraint model needs a non-empty "
                     "list of components")]
        out = []
        for k, c in enumerate(comps):
            out += _component_problems(c, f"{where}.components[{k}]")
        return out

    def update(self, x, f, v, ll, z, m):
        """Add this sample's terms to the running ``ll, z, m`` (log-likelihood,
        squared normalised innovations, their number); ``v`` is None before the
        conditioner has a velocity."""
        normals = []
        for comp in self.components:
            nu, var, l_, n = comp.update(x)
            ll += l_
            z += nu * nu / var
            m += 1
            normals.append(n)
        frame = self._frame
        if frame is None:
            frame = _ContactFrame(self, normals, x)
            if self._fixed:                     # planes: the same at every sample
                self._frame = frame
        l_f, q = self._force_terms(f, v, frame)
        ll += l_f
        z += q[0]
        m += q[1]
        if self._theta_iv is not None:
            # outside the theta-intervals: a Gaussian tail in the ends'
            # uncertainty (it adds to the innovation energy, not to the degrees
            # of freedom: inside, the term is exactly zero)
            e = theta_excess(float(x[self.noise.angle_index]), self._theta_iv) / \
                self.noise.theta_sigma
            if e > 0.0:
                ll -= 0.5 * e * e
                z += e * e
        return ll, z, m

    def force_terms(self, f, v, normals, x=None):
        """Log-likelihood of the force (scaled by its noise) and its innovation
        energy and degrees of freedom: eq. 8.10-8.11's scaled residuals under
        Coulomb's law, one model for every contact.

        * free space: every component is noise, ``N(0, 1)``;
        * along each contact normal: the push ``lambda_i`` is uniform on
          ``[0, L]`` (``L = force_max / sigma_f``), with a Gaussian tail below 0
          (a contact cannot pull) - an Occam factor ``-log L`` per constraint,
          so a hypothesis with an extra, untouched constraint no longer fits as
          well as the truth;
        * tangentially (:meth:`friction`): each contact carries friction in its
          own tangent directions, bounded by Coulomb's ``mu lambda_i`` - a disk
          (a segment in the plane) where the contact point sticks, the half
          against its motion where it slides.
        """
        return self._force_terms(f, v, _ContactFrame(self, normals, x))

    def _force_terms(self, f, v, frame):
        """:meth:`force_terms` on the contact geometry of ``frame``."""
        d = self.dims
        fs = f / self._fsig                # unit-variance, independent components
        if self.null:
            q = float(fs @ fs)
            return -0.5 * (d * LOG_2PI + q), (q, d)
        ll = 0.0
        k = frame.Ns.shape[1]
        pushes = [0.0] * k
        pull = 0.0                         # pushes beyond [0, L]: a misfit (see friction)
        if k and self._lam_max > 0:
            if k <= d:
                scale = frame.scale
                lam = [p * s for p, s in zip(frame.pushes(fs).tolist(), scale)]
                for p, top in zip(lam, frame.Lk):
                    pull += min(p, 0.0) ** 2 + max(p - top, 0.0) ** 2
                ll += frame.neg_log_L - 0.5 * pull
                pushes = [max(p, 0.0) / s for p, s in zip(lam, scale)]     # physical
            else:
                ll -= frame.log_L
        if self.ncons >= d or k >= d:
            return ll, (pull, 0)
        l_t, q = self.friction(fs, frame.tangents(), pushes, frame, v)
        return ll + l_t, (q[0] + pull, q[1])

    def friction(self, fs, T, pushes, frame, v):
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
        sets = self._friction_sets(pushes, frame, v)
        r = T.T @ fs
        m = T.shape[1]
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
            # beyond Coulomb's bound is a misfit the change detector must see: its
            # square adds to the innovation energy, not to the degrees of freedom
            # (inside, it is exactly zero), as the theta-intervals' tails do
            e = _excess(float(r[0]), lo, hi)
            return _uniform_ll(float(r[0]), lo, hi), (e * e, 0)
        (A, b, slide), = sets                    # m == 2: one contact
        r0, r1 = r.tolist()
        if A.shape[1] == 1 or slide is not None:
            # (two numbers each: floats)
            a0, a1 = (A[:, 0] if slide is None else A @ slide).tolist()
            na = math.sqrt(a0 * a0 + a1 * a1)
            if na <= 1e-12:
                q = r0 * r0 + r1 * r1
                return -0.5 * (m * LOG_2PI + q), (q, m)
            u0, u1 = a0 / na, a1 / na
            ra = u0 * r0 + u1 * r1
            o0, o1 = r0 - ra * u0, r1 - ra * u1
            q = o0 * o0 + o1 * o1
            lo, hi = _friction_interval(b * na, 0.0 if slide is None else 1.0)
            e = _excess(ra, lo, hi)
            return _uniform_ll(ra, lo, hi) - 0.5 * (LOG_2PI + q), (q + e * e, 1)
        # sticking on a tangent plane: uniform on the disk of friction
        R = b * math.sqrt(abs(float(np.linalg.det(A)))) + FRICTION_MARGIN
        out = max(math.sqrt(r0 * r0 + r1 * r1) - R, 0.0)
        return -math.log(math.pi * R * R) - 0.5 * out * out, (out * out, 0)

    def _friction_sets(self, pushes, frame, v):
        """Per contact: its tangent directions on ``T`` (noise units), Coulomb's
        bound ``mu lambda_i`` and its sliding direction (None: sticking)."""
        mu = self.noise.friction
        sets = []
        for W, A, lam in zip(frame.W, frame.A, pushes):
            slide = None
            if v is not None and not self.at_rest:
                s = W.T @ v
                speed = math.sqrt(float(s @ s))
                if speed > self.noise.friction_speed:
                    slide = s / speed
            sets.append((A, mu * lam, slide))
        return sets

    def ll_bound(self) -> float:
        """An upper bound of the log-likelihood :meth:`update` adds on any
        sample: each component's Gaussian at zero innovation (its variance is
        at least the noise it is scaled by), each push's uniform density on
        its shortest range (the normal's translational part at its
        :meth:`~.components.Component.normal_floor`, over the largest force
        sigma), friction's densest set (:data:`FRICTION_MARGIN` wide); the
        theta-intervals' tails only subtract.  The observer drops a new path
        whose bound cannot bring it back within its gap (:class:`~.observer.Observer`).

        Examples
        --------
        >>> from featuregraph.runtime.estimators import SensorNoise
        >>> noise = SensorNoise(1e-4, 0.05, 1e-3, 0.1, 3e-3)
        >>> free = ConstraintModel({"kind": "constraint", "type": "null"}, noise, 2, False)
        >>> free.update(np.zeros(2), np.zeros(2), None, 0.0, 0.0, 0)[0] <= free.ll_bound()
        True
        """
        d = self.dims
        if self.null:
            return -0.5 * d * LOG_2PI
        k = len(self.components)
        out = -0.5 * LOG_2PI * k
        if k and self._lam_max > 0:
            t = self.noise.angle_index if 0 <= self.noise.angle_index < d else d
            sig_max = float(np.max(self._fsig[:t]))
            for comp in self.components:
                floor = comp.normal_floor() * (1.0 - BOUND_ROUNDING)
                if not floor > 0:
                    return math.inf
                out -= math.log(self._lam_max * floor / sig_max)
        if self.ncons < d and k < d:
            out += _FRICTION_LL_MAX
        return out

    def copy(self) -> "ConstraintModel":
        """An independent model in this one's state (its components copied)."""
        new = copy_slots(self)
        new.components = [c.copy() for c in self.components]
        return new

    def holds(self, x, sigmas) -> bool:
        """Every contact of the model holds at pose ``x`` within ``sigmas``
        standard deviations (:meth:`~.components.Component.gap_sigmas`; free
        space: always).

        Examples
        --------
        >>> from featuregraph.runtime.estimators import SensorNoise
        >>> noise = SensorNoise(1e-4, 0.05, 1e-3, 0.1, 3e-3)
        >>> wall = {"kind": "constraint", "type": "contact", "constraints": 1, "components": [
        ...     {"type": "line", "normal": [0.0, 1.0], "offset": 0.0,
        ...      "prior_cov": [[0.0, 0.0], [0.0, 1e-6]]}]}
        >>> model = ConstraintModel(wall, noise, 2, True)
        >>> model.holds(np.array([0.3, 0.002]), 5.0), model.holds(np.array([0.3, 0.02]), 5.0)
        (True, False)
        """
        return all(comp.gap_sigmas(x) <= sigmas for comp in self.components)

    def parameters(self):
        """The current estimates of the contact geometry (per component)."""
        return [comp.estimate() for comp in self.components]

    def deviation(self) -> float:
        """The largest of the components' :meth:`~.components.Component.deviation`
        (prior sigmas; 0 in free space)."""
        return max((comp.deviation() for comp in self.components), default=0.0)


class _ContactFrame:
    """A constraint model's contact geometry at one sample: the normals in
    force-noise units, each push's range ``[0, L]`` (eq. 8.10-8.11), the
    pushes' normal equations (eq. 8.69) and, when friction is scored, the
    tangent space ``T`` with each contact's friction directions on it.  A
    model whose contacts are all planes makes one and keeps it for every
    sample (:attr:`~.components.Component.fixed_directions`)."""

    __slots__ = ("Ns", "scale", "Lk", "neg_log_L", "log_L", "T", "W", "A", "_gram",
                 "_model", "_normals", "_x")

    def __init__(self, model, normals, x):
        d, sig = model.dims, model._fsig
        cols = [n / sig for n in normals]
        self.Ns = np.array(cols).T if cols else np.zeros((d, 0))
        k = len(cols)
        self._model, self._normals, self._x = model, normals, x
        self.T = self.W = self.A = self._gram = None
        if k and model._lam_max > 0:
            # a push lambda along the (physical) normal n is lambda * n / sigma here
            # (a handful of numbers: floats, not arrays)
            scale = [math.sqrt(float(c @ c)) for c in cols]
            lk = [model._lam_max * v for v in scale]  # each push's range in noise units
            self.scale, self.Lk = scale, lk
            log_l = 0.0
            for v in lk:
                log_l += math.log(v)
            if k <= d:
                self.neg_log_L = -log_l
            else:
                self.log_L = log_l

    def pushes(self, fs):
        """The pushes nearest the scaled force ``fs`` (:func:`_pushes`)."""
        if self._gram is None:
            self._gram = _gram(self.Ns)
        return _pushes(self.Ns, fs, self._gram)

    def tangents(self):
        """``T``, an orthonormal basis of the normals' complement (and each
        contact's friction directions ``W`` and their projection ``A`` on it)."""
        if self.T is None:
            model = self._model
            d, k = self.Ns.shape
            self.T = _complement(self.Ns, d) if k else np.eye(d)
            self.W = [comp.friction_directions(self._x, n)
                      for comp, n in zip(model.components, self._normals)]
            self.A = [self.T.T @ (W / model._fsig[:, None]) for W in self.W]
            self._model = self._normals = self._x = None
        return self.T


def _component_problems(comp, where):
    """What a constraint component lacks for its estimator (eq. 8.33-8.35)."""
    t = comp.get("type") if isinstance(comp, dict) else None
    if t not in COMPONENTS:
        return [(where + ".type", f"unknown constraint component type {t!r} (known: "
                 f"{', '.join(COMPONENTS)})")]
    fields = COMPONENTS[t].fields
    out = []
    for key, n in fields.items():
        if key not in comp:
            out.append((f"{where}.{key}", f"missing (a {t!r} component needs "
                        f"{', '.join(fields)})"))
        elif n is None:
            if not is_number(comp[key]):
                out.append((f"{where}.{key}", "must be a finite number"))
        else:
            msg = vector_problem(comp[key], n)
            if msg:
                out.append((f"{where}.{key}", msg))
    for key, values in SPECS[t].optional.items():
        if key in comp and comp[key] not in values:
            out.append((f"{where}.{key}", f"must be one of {', '.join(map(repr, values))}, "
                        f"got {comp[key]!r}"))
    if out:
        return out
    nparam = COMPONENTS[t].parameter_count(comp)
    cov = comp.get("prior_cov")
    if not (isinstance(cov, list) and len(cov) == nparam and
            all(isinstance(r, list) and len(r) == nparam and all(is_number(x) for x in r)
                for r in cov)):
        out.append((f"{where}.prior_cov", f"must be a {nparam} x {nparam} matrix of finite "
                    f"numbers (the prior covariance of the {nparam} parameters; a graph "
                    "compiled before obstacle_sigma defaulted to exact obstacles has null: "
                    "recompile it)"))
    elif any(cov[i][i] < 0 for i in range(nparam)):
        out.append((f"{where}.prior_cov", "has a negative variance on its diagonal"))
    return out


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


#: The most any branch of :meth:`ConstraintModel.friction` can score: a
#: uniform range at least FRICTION_MARGIN wide, a unit Gaussian, a disk of
#: radius at least FRICTION_MARGIN.
_FRICTION_LL_MAX = max(-math.log(FRICTION_MARGIN), -LOG_2PI,
                       -math.log(FRICTION_MARGIN) - 0.5 * LOG_2PI,
                       -math.log(math.pi * FRICTION_MARGIN ** 2))


def _uniform_ll(y, lo, hi):
    """Log-density of ``y`` uniform on ``[lo, hi]`` with unit Gaussian tails."""
    return -math.log(max(hi - lo, 1e-12)) - 0.5 * _excess(y, lo, hi) ** 2


def _excess(y, lo, hi):
    """How far ``y`` lies outside ``[lo, hi]`` (0 inside)."""
    return max(lo - y, 0.0) + max(y - hi, 0.0)


def theta_excess(theta, intervals):
    """How far (radians) ``theta`` lies outside the union of ``intervals``
    (``(k, 2)`` array of ``[lo, hi]`` in ``[-pi, pi]``), on the circle; 0 inside.

    Examples
    --------
    >>> round(float(theta_excess(0.5, np.array([[-0.2, 0.2]]))), 12)
    0.3
    """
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


# -------------------------------------------------------------------- velocity
class VelocityModel(ABC):
    """A node's velocity model (§9.1.1), its form chosen by the model's ``type``
    (:meth:`of`).  Subclasses register themselves by ``type``.

    :attr:`stop_llr` is, after each :meth:`update`, the log-likelihood ratio
    of the fixed model to this one at the sample (0 for a fixed node): the
    uniform moving model has no innovations, so a body coming to rest shows
    only in this ratio.  :attr:`excess` is the squared normalised excess of
    the velocity beyond the moving model's box (0 inside it, and for a fixed
    node, whose misfit is in its innovations): what the observer's fit
    statistic adds for it (it is kept out of the change detector's energy).

    Examples
    --------
    >>> from featuregraph.runtime.estimators import SensorNoise
    >>> noise = SensorNoise(1e-4, 0.05, 1e-3, 0.1, 3e-3)
    >>> vm = VelocityModel.of({"kind": "velocity", "type": "moving"}, noise, 2)
    >>> vm.at_rest, round(vm.update(np.zeros(2), 0.0, 0.0, 0)[0], 4)
    (False, 3.2189)
    >>> round(vm.stop_llr, 3)
    8.759
    """

    kind = "velocity"
    type = None
    #: The node does not move (its contacts stick; no stop detector).
    at_rest = False
    TYPES: dict = {}
    __slots__ = ("stop_llr", "excess", "_vvar", "_log_vvar", "_inv_vvar", "_dims")

    def __init_subclass__(cls, **kw):
        super().__init_subclass__(**kw)
        if cls.type is not None:
            VelocityModel.TYPES[cls.type] = cls

    def __init__(self, model, noise, dims):
        self._dims = dims
        self._vvar = np.broadcast_to(np.asarray(noise.velocity, float), (dims,)) ** 2
        self._log_vvar = float(np.sum(np.log(self._vvar)))
        self._inv_vvar = 1.0 / self._vvar
        self.stop_llr = 0.0
        self.excess = 0.0

    def copy(self) -> "VelocityModel":
        """An independent model in this one's state."""
        return copy_slots(self)

    @classmethod
    def of(cls, model, noise, dims):
        """The velocity model of a graph's model dict."""
        return cls.TYPES[model.get("type")](model, noise, dims)

    @classmethod
    def problems(cls, model, where):
        """What a velocity model lacks: ``[(field path, message)]``."""
        t = model.get("type")
        if t not in cls.TYPES:
            return [(f"{where}.type", f"unknown velocity model {t!r} (known: "
                     f"{', '.join(cls.TYPES)})")]
        return cls.TYPES[t].field_problems(model, where)

    @staticmethod
    def field_problems(model, where):
        return []

    def _gaussian(self, v):
        """``(log-density, q)`` of ``v`` under the zero-mean Gaussian of the
        conditioned velocity noise, ``q = v' S^-1 v``."""
        q = float((v * v) @ self._inv_vvar)
        return -0.5 * (self._dims * LOG_2PI + self._log_vvar + q), q

    @abstractmethod
    def update(self, v, ll, z, m):
        """Add this velocity sample's terms to the running ``ll, z, m``."""

    @abstractmethod
    def ll_bound(self) -> float:
        """An upper bound of the log-likelihood :meth:`update` adds."""


class FixedVelocity(VelocityModel):
    """``type: fixed``: the velocity is zero up to the conditioned noise,
    ``N(0, sigma_v^2 I)``.

    Examples
    --------
    >>> from featuregraph.runtime.estimators import SensorNoise
    >>> noise = SensorNoise(1e-4, 0.05, 1e-3, 0.1, 3e-3)
    >>> import numpy as np
    >>> vm = VelocityModel.of({"kind": "velocity", "type": "fixed"}, noise, 2)
    >>> ll_still, _, _ = vm.update(np.zeros(2), 0.0, 0.0, 0)
    >>> ll_moving, _, _ = vm.update(np.array([0.01, 0.0]), 0.0, 0.0, 0)
    >>> bool(ll_still > ll_moving), vm.at_rest
    (True, True)
    """

    type = "fixed"
    at_rest = True
    __slots__ = ()

    @staticmethod
    def field_problems(model, where):
        sig = model.get("velocity_sigma")
        if vector_problem(sig, (2, 3)) or any(x <= 0 for x in sig):
            return [(f"{where}.velocity_sigma", "a fixed velocity model needs a "
                     "positive velocity_sigma per coordinate")]
        return []

    def update(self, v, ll, z, m):
        l_, q = self._gaussian(v)
        self.stop_llr = 0.0
        return ll + l_, z + q, m + self._dims

    def ll_bound(self):
        return -0.5 * (self._dims * LOG_2PI + self._log_vvar)         # at v = 0


class MovingVelocity(VelocityModel):
    """``type: moving``: uniform on the box ``|v_i| <= v_max`` (the
    observer's ``noise.v_max``), with Gaussian tails outside it.

    Examples
    --------
    >>> from featuregraph.runtime.estimators import SensorNoise
    >>> noise = SensorNoise(1e-4, 0.05, 1e-3, 0.1, 3e-3)
    >>> import numpy as np
    >>> vm = VelocityModel.of({"kind": "velocity", "type": "moving"}, noise, 2)
    >>> a = vm.update(np.array([0.05, 0.0]), 0.0, 0.0, 0)[0]      # inside the box
    >>> b = vm.update(np.array([0.0, -0.02]), 0.0, 0.0, 0)[0]
    >>> a == b
    True
    """

    type = "moving"
    __slots__ = ("_vmax", "_log_box")

    def __init__(self, model, noise, dims):
        super().__init__(model, noise, dims)
        self._vmax = np.broadcast_to(np.asarray(noise.v_max, float), (dims,)).copy()
        self._log_box = -float(np.sum(np.log(2.0 * self._vmax)))

    def update(self, v, ll, z, m):
        lm = self._log_box
        excess = np.abs(v) - self._vmax
        self.excess = 0.0
        if excess.max() > 0:
            self.excess = float((excess.clip(0) ** 2) @ self._inv_vvar)
            lm -= 0.5 * self.excess
        self.stop_llr = self._gaussian(v)[0] - lm
        return ll + lm, z, m

    def ll_bound(self):
        return self._log_box                                          # inside the box


# -------------------------------------------------------------- high frequency
class HFModel(ABC):
    """A node's high-frequency model (§7.1, §7.3): one filter per force channel
    on the log-energy signal, its form chosen by the model's ``model`` field
    (:meth:`of`; absent: the AR level).  Subclasses register by ``model``.

    Examples
    --------
    >>> hm = {"kind": "hf", "type": "stationary", "mean": -3.0, "ar_order": 1,
    ...       "ar": [0.0], "noise_var": 0.3, "mean_std": 0.1}
    >>> h = HFModel.of(hm, 2)
    >>> type(h).__name__, len(h.filters)
    ('ARLevel', 2)
    """

    kind = "hf"
    form = None
    #: The model types a graph may give (the compiler's defaults, §7.3).
    TYPES = ("stationary", "moving-free", "moving-contact", "impact")
    FORMS: dict = {}
    __slots__ = ("filters",)

    def __init_subclass__(cls, **kw):
        super().__init_subclass__(**kw)
        if cls.form is not None:
            HFModel.FORMS[cls.form] = cls

    def __init__(self, model, channels):
        self.filters = [self._filter(model) for _ in range(channels)]

    def copy(self) -> "HFModel":
        """An independent model in this one's state (its filters copied)."""
        new = copy_slots(self)
        new.filters = [f.copy() for f in self.filters]
        return new

    @classmethod
    def of(cls, model, channels):
        """The high-frequency model of a graph's model dict, ``channels`` filters."""
        return cls.FORMS[model.get("model", ARLevel.form)](model, channels)

    @classmethod
    def problems(cls, model, where):
        """What a high-frequency model lacks: ``[(field path, message)]``."""
        out = []
        t = model.get("type")
        if t not in cls.TYPES:
            out.append((f"{where}.type", f"unknown high-frequency model {t!r} (known: "
                        f"{', '.join(cls.TYPES)})"))
        form = model.get("model", ARLevel.form)
        if form not in cls.FORMS:
            out.append((f"{where}.model", f"unknown high-frequency form {form!r} (known: "
                        f"{', '.join(cls.FORMS)})"))
        if not is_number(model.get("mean")):
            out.append((f"{where}.mean", "must be a finite number"))
        nv = model.get("noise_var")
        if not (is_number(nv) and nv > 0):
            out.append((f"{where}.noise_var", "must be a positive number"))
        p = model.get("ar_order", 0)
        ar = model.get("ar", [0.0] * p if isinstance(p, int) else [])
        if not (isinstance(p, int) and p >= 0 and isinstance(ar, list) and len(ar) == p and
                all(is_number(x) for x in ar)):
            out.append((f"{where}.ar", "needs ar_order finite coefficients"))
        return out

    @staticmethod
    @abstractmethod
    def _filter(model):
        """One channel's filter of the model's form."""

    def ll_bound(self) -> float:
        """An upper bound of the log-likelihood :meth:`update` adds: each
        channel's Gaussian at zero innovation (its variance is at least the
        driving noise's), or nothing where the channel has no sample.

        Examples
        --------
        >>> h = HFModel.of({"kind": "hf", "type": "stationary", "mean": -3.0,
        ...                 "noise_var": 0.3}, 2)
        >>> h.update(np.array([-3.0, -3.0]), 0.0, 0.0, 0)[0] <= h.ll_bound()
        True
        """
        out = 0.0
        for filt in self.filters:
            if filt.kf.adapt_noise:
                return math.inf
            out += max(0.0, -0.5 * (LOG_2PI + math.log(filt.kf.noise_var)))
        return out

    def update(self, hf, ll, z, m):
        """Add one high-frequency sample per channel (NaN: none this sample)."""
        for k, filt in enumerate(self.filters):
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


class ARLevel(HFModel):
    """An AR(p)-with-mean filter, ``y(n) = mu + sum_i a_i y(n-i) + nu(n)``,
    with the model's mean and coefficients as the prior (``mean_std``).

    Examples
    --------
    >>> import numpy as np
    >>> h = HFModel.of({"kind": "hf", "type": "stationary", "mean": -3.0, "ar_order": 1,
    ...                 "ar": [0.0], "noise_var": 0.3}, 1)
    >>> ll, z, m = h.update(np.array([-3.0]), 0.0, 0.0, 0)    # at its mean: one innovation
    >>> m, round(z, 6)
    (1, 0.0)
    """

    form = "ar"
    __slots__ = ()

    @staticmethod
    def _filter(hm):
        p = int(hm.get("ar_order", 0))
        theta = [hm["mean"] * (1.0 - sum(hm.get("ar", [0.0] * p)))] + \
            list(hm.get("ar", [0.0] * p))
        S = np.diag([hm.get("mean_std", HF_PRIOR_STD[0])] + [HF_PRIOR_STD[1]] * p)
        return ARFilter(p, theta, S, hm["noise_var"])


class LinearDecay(HFModel):
    """An impact's trailing edge, ``mu + a n`` (linear decay in the log-energy
    domain, §7.3), the slope's prior a tenth of the model's.

    Examples
    --------
    >>> h = HFModel.of({"kind": "hf", "type": "impact", "model": "linear-decay", "mean": 0.0,
    ...                 "slope": -0.6, "noise_var": 0.3}, 2)
    >>> type(h).__name__, len(h.filters)
    ('LinearDecay', 2)
    """

    form = "linear-decay"
    __slots__ = ()

    @staticmethod
    def _filter(hm):
        S = np.diag([hm.get("mean_std", HF_PRIOR_STD[0]),
                     0.1 * abs(hm.get("slope", 0.1)) + 1e-3])
        return TrendFilter([hm["mean"], hm.get("slope", 0.0)], S, hm["noise_var"])


#: Model kind -> its class.
MODEL_KINDS = {cls.kind: cls for cls in (ConstraintModel, VelocityModel, HFModel)}


def model_problems(model, where):
    """What one of a graph's models lacks for the runtime, by its ``kind``.

    Examples
    --------
    >>> model_problems({"kind": "velocity", "type": "parked"}, "models[3]")
    [('models[3].type', "unknown velocity model 'parked' (known: fixed, moving)")]
    """
    cls = MODEL_KINDS.get(model.get("kind"))
    return [] if cls is None else cls.problems(model, where)


def _gram(Ns):
    """The pushes' normal equations ``G = Ns' Ns`` and whether they can be
    trusted (the normals independent, :data:`DEPENDENT_NORMALS`)."""
    G = Ns.T @ Ns
    k = Ns.shape[1]
    if k == 1:
        return G, True
    if k == 2:                         # (this runs for every node on every sample)
        (a, b), (_, d) = G.tolist()
        return G, abs(a * d - b * b) > DEPENDENT_NORMALS * a * d
    return G, abs(np.linalg.det(G)) > DEPENDENT_NORMALS * float(np.prod(np.diag(G)))


def _pushes(Ns, fs, gram=None):
    """The pushes ``lambda`` with ``Ns lambda`` nearest ``fs`` (eq. 8.69):
    the normal equations, or the least pushes when the normals are dependent,
    where those equations are singular or too ill-conditioned to trust.
    ``gram``: :func:`_gram` of ``Ns``, where already known.

    Examples
    --------
    >>> n = np.array([[0.0], [0.0], [1.0]])
    >>> _pushes(np.hstack([n, n]), np.array([0.0, 0.0, 2.0])).round(12).tolist()
    [1.0, 1.0]
    """
    G, independent = _gram(Ns) if gram is None else gram
    if Ns.shape[1] == 1:
        return (Ns.T @ fs) / G[0, 0]
    if independent and Ns.shape[1] == 2:          # two pushes (every sample): Cramer
        (a, b), (_, d) = G.tolist()
        r0, r1 = (Ns.T @ fs).tolist()
        det = a * d - b * b
        return np.array([(d * r0 - b * r1) / det, (a * r1 - b * r0) / det])
    if independent:
        return np.linalg.solve(G, Ns.T @ fs)
    return np.linalg.lstsq(Ns, fs, rcond=1e-9)[0]
