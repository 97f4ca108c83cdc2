"""Measurement models of feature nodes (thesis §5.1, §7.1-7.3, §8.1-8.3, §9.1-9.2):
one builder class per model kind, the compiler's side of
:mod:`featuregraph.runtime.models`.

Every node of a feature graph carries three models, each written once in the
graph file's ``models`` list (:class:`ModelTable`) and referenced by id:

* a **constraint** model (:class:`ConstraintBuilder`) from the C-space
  geometry: ``null`` in free space; ``contact`` with one component per contact
  (:mod:`.components`: lines, planes, corners, circles, spheres, cylinders,
  type A and B), and for line and plane contacts the nominal frame ``P_N`` of
  eq. 8.69 - an orthonormal basis of their normals' span - with its tangent
  basis.  Prior covariances of the parameters are the world's
  ``obstacle_sigma`` propagated through each parameter's Jacobian with respect
  to the obstacle's pose;
* a **velocity** model (:class:`VelocityBuilder`), ``fixed`` or ``moving``
  (§9.1.1);
* a **high-frequency** model (:class:`HFBuilder`, §7.3): ``stationary``,
  ``moving-free``, ``moving-contact`` or ``impact`` (trailing edge of an
  impact, linear decay in the log-energy domain), with defaults derived from
  the world's ``sensor`` block and marked ``"source": "sensor-defaults"`` so
  calibrated ones can replace them.

:func:`observer_limits` writes the bounds the observer's models take from the
world (speeds, the largest command, friction, theta-interval variance).
"""

from __future__ import annotations

import json
import math
from functools import lru_cache

import numpy as np

from .components import (build_component, canonical as _r, obstacle_centroid,
                         obstacle_sigma_used)

__all__ = ["ModelTable", "observer_limits", "ConstraintBuilder", "VelocityBuilder", "HFBuilder",
           "sliding_speed_ratio", "CONTACT_VIBRATION",
           "block_log_energy_var",
           "obstacle_centroid", "obstacle_sigma_used", "LOG_ABS_NORMAL_MEAN", "LOG_ABS_NORMAL_VAR",
           "STATIONARY_MEAN_STD", "MOVING_MEAN_STD"]

#: E[log |z|] for a standard normal z: -(Euler gamma + log 2) / 2.
LOG_ABS_NORMAL_MEAN = -(0.5772156649015329 + math.log(2.0)) / 2.0
#: Prior standard deviations of the high-frequency models' means (log-energy).
STATIONARY_MEAN_STD = 0.1
MOVING_MEAN_STD = 0.5
#: Var[log |z|] for a standard normal z: pi^2 / 8.
LOG_ABS_NORMAL_VAR = math.pi ** 2 / 8.0
#: Ratio of a contact's vibration amplitude, sliding at the commanded speed, to the
#: sensor noise (the default moving-contact level is log of it above stationary;
#: eq. 4.40: the vibration's variance grows with the sliding speed squared).
CONTACT_VIBRATION = 4.0
#: Samples averaged per block of the log-energy signal (§7.1).
HF_BLOCK = 8

class ConstraintBuilder:
    """Builds constraint models (§8.1.1): free space the null constraint; a
    contact manifold one component per distinct contact constraint
    (:mod:`.components`, chosen by the contact's type; contacts on one plane are
    one), and for line and plane contacts the nominal frame
    ``P_N`` of eq. 8.69 with its tangent basis.

    Parameters
    ----------
    world : World
    curved_pieces : int
        When positive, curved planar contacts (a disk on a corner) also carry
        ``linear_pieces``: that many tangent-line models along the arc.

    Examples
    --------
    >>> import featuregraph as fg
    >>> world = fg.load_world("point-hole")
    >>> cs = fg.compute_cspace(world)
    >>> build = ConstraintBuilder(world).build
    >>> [build(m)["type"] for m in cs.manifolds[:1]]
    ['null']
    """

    kind = "constraint"

    def __init__(self, world, curved_pieces=0):
        self.world = world
        self.curved_pieces = int(curved_pieces)

    def build(self, manifold) -> dict:
        """The constraint model of one manifold."""
        world = self.world
        dof = world.dof
        if not manifold.contacts:
            return {"kind": "constraint", "type": "null", "dof": dof, "constraints": 0}
        comps = _distinct([build_component(world, c, manifold, self.curved_pieces)
                           for c in manifold.contacts], world.tol.probe, world.scale)
        out = {"kind": "constraint", "type": "contact", "dof": dof,
               "constraints": len(comps), "components": comps}
        frame = _nominal_frame(comps, dof)
        if frame is not None:
            out["frame"] = frame
        return out


def _distinct(comps, slack=0.0, reach=1.0):
    """The components with repeats left out, in order: contacts whose
    constraints are the same equation (a box flat on a table: each of its
    bottom vertices on the table's face, and each table corner under the box,
    is the one plane) are one constraint, with one push and one Occam factor.
    Lines and planes are the same equation when they differ by at most
    ``slack`` anywhere within ``reach`` of the origin (the builder passes
    ``PROBE`` lengths over the world's scale: a mesh read from STL, in single
    precision, gives one chamfer facet under a peg's two rim vertices offsets
    1e-10 apart, and one side face of the peg normals 5e-8 apart); two of them
    would make the pushes' normal matrix singular (eq. 8.69).

    Examples
    --------
    >>> plane = {"type": "plane", "normal": [0.0, 0.0, 1.0], "offset": 0.01}
    >>> len(_distinct([plane, dict(plane), dict(plane, offset=0.02)]))
    2
    >>> len(_distinct([plane, dict(plane, offset=0.01 + 3e-10)], slack=1e-9))
    1
    """
    out = []
    for cp in comps:
        if not any(_same_equation(cp, other, slack, reach) for other in out):
            out.append(cp)
    return out


def _same_equation(a, b, slack, reach):
    """Whether two components are one constraint (see :func:`_distinct`)."""
    if a["type"] != b["type"] or a["type"] not in ("line", "plane") or slack <= 0:
        return json.dumps(a, sort_keys=True) == json.dumps(b, sort_keys=True)
    if set(a) != set(b) or any(a[k] != b[k] for k in a if k not in ("normal", "offset")):
        return False
    dn = float(np.linalg.norm(np.subtract(a["normal"], b["normal"])))
    return dn * reach + abs(float(a["offset"]) - float(b["offset"])) <= slack


def _nominal_frame(comps, dof):
    """``P_N`` (eq. 8.69) and its tangent basis when every component is a
    line or a plane whose normal spans the pose coordinates, else None."""
    normals = [np.asarray(cp["normal"], float) for cp in comps
               if cp["type"] in ("line", "plane")]
    if not normals or len(normals) != len(comps) or len(normals[0]) != dof:
        return None
    u, sv, vt = np.linalg.svd(np.array(normals))
    rank = int(np.sum(sv > 1e-9))
    basis, tangent = vt[:rank], vt[rank:]
    return {"P_N": _r(_canonical_basis(basis).T.tolist()),
            "tangent": _r(_canonical_basis(tangent).T.tolist()) if len(tangent) else []}


def _canonical_basis(B):
    """Sign-fix rows of an orthonormal basis so equal spans print equally."""
    B = np.array(B, float)
    for i in range(len(B)):
        k = int(np.argmax(np.abs(B[i]) > 1e-9))
        if B[i, k] < 0:
            B[i] = -B[i]
    return B


class VelocityBuilder:
    """Builds the velocity models (§9.1.1), one per ``type``: ``fixed`` (the
    velocity is zero up to the position noise differenced at the sensor rate,
    ``velocity_sigma`` per coordinate) and ``moving`` (uniform; its bounds are
    the graph's ``observer_limits``).

    Examples
    --------
    >>> import featuregraph as fg
    >>> VelocityBuilder(fg.load_world("point-hole")).build("moving")
    {'kind': 'velocity', 'type': 'moving'}
    """

    kind = "velocity"
    types = ("fixed", "moving")

    def __init__(self, world):
        self.world = world

    def build(self, type_) -> dict:
        """The velocity model of one type."""
        if type_ not in self.types:
            raise ValueError(f"unknown velocity model type {type_!r}")
        return getattr(self, "_" + type_)()

    def _fixed(self):
        rate = float(self.world.sensor["rate_hz"])
        ps = self.world.sensor["position_sigma"]
        ps = [float(ps)] * self.world.dof if not isinstance(ps, list) else \
            [float(v) for v in ps]
        return {"kind": "velocity", "type": "fixed",
                "velocity_sigma": _r([math.sqrt(2.0) * s * rate for s in ps])}

    def _moving(self):
        return {"kind": "velocity", "type": "moving"}


class HFBuilder:
    """Builds the high-frequency models (§7.1, §7.3) from the world's
    ``sensor`` block: the four defaults (:meth:`defaults`) and each sliding
    contact's level from its quasi-static sliding speed (:meth:`for_contact`).

    The log-energy signal ``y_h = log |y_d|`` of differenced white force noise of
    standard deviation s has mean ``log(sqrt 2 s) + E log|z|``; after averaging
    blocks of 8 its variance is :func:`block_log_energy_var` (neighbouring
    differences share a sample, so it is larger than ``Var log|z| / 8``).  Motion
    multiplies the vibration energy: by 2 in free space and
    :data:`CONTACT_VIBRATION` in contact; an impact's trailing edge starts 3
    above the stationary level and decays linearly back over 20 ms at the
    250 Hz rate of §7.1.  ``mean_std`` is the prior standard deviation of each
    model's mean (the observer re-estimates it, §7.3): the stationary level is
    the sensor's own noise, known to :data:`STATIONARY_MEAN_STD`; the motion
    levels vary with the speed (eq. 4.40) and the surface,
    :data:`MOVING_MEAN_STD`.

    Parameters
    ----------
    world : World
    forces : list of array_like
        The commanded forces of the graph's actions (for :meth:`for_contact`).

    Examples
    --------
    >>> import featuregraph as fg
    >>> sorted(HFBuilder(fg.load_world("point-hole")).defaults())
    ['impact', 'moving-contact', 'moving-free', 'stationary']
    """

    kind = "hf"
    types = ("stationary", "moving-free", "moving-contact", "impact")

    def __init__(self, world, forces=()):
        self.world = world
        self.forces = list(forces)
        fs = world.sensor["force_sigma"]
        fs = float(np.mean(fs)) if isinstance(fs, list) else float(fs)
        self._mu0 = math.log(math.sqrt(2.0) * max(fs, 1e-300)) + LOG_ABS_NORMAL_MEAN
        self._defaults = None

    def defaults(self) -> dict:
        """Type -> the world's default model of that type."""
        if self._defaults is None:
            mu0, var = self._mu0, block_log_energy_var()
            base = {"kind": "hf", "signal": "log-energy", "rate_hz": 250.0, "ar_order": 1,
                    "source": "sensor-defaults"}
            decay_samples = 0.020 * 250.0
            self._defaults = {
                "stationary": {**base, "type": "stationary", "mean": _r(mu0), "ar": [0.0],
                               "noise_var": _r(var), "mean_std": STATIONARY_MEAN_STD},
                "moving-free": {**base, "type": "moving-free",
                                "mean": _r(mu0 + math.log(2.0)), "ar": [0.0],
                                "noise_var": _r(var), "mean_std": MOVING_MEAN_STD},
                "moving-contact": {**base, "type": "moving-contact",
                                   "mean": _r(mu0 + math.log(CONTACT_VIBRATION)),
                                   "ar": [0.0], "noise_var": _r(var),
                                   "mean_std": MOVING_MEAN_STD},
                "impact": {**base, "type": "impact", "model": "linear-decay",
                           "mean": _r(mu0 + 3.0), "slope": _r(-3.0 / decay_samples),
                           "duration_s": 0.020, "noise_var": _r(var),
                           "mean_std": MOVING_MEAN_STD},
            }
        return self._defaults

    def vibration(self, manifold) -> float:
        """The sliding vibration level ``g`` of a manifold's contacts: the loudest
        obstacle texture among them (``texture.vibration_sigmas``), else
        :data:`CONTACT_VIBRATION`."""
        return self.world.loudest_texture([c.obstacle for c in manifold.contacts],
                                          CONTACT_VIBRATION)

    def for_contact(self, cmodel, vibration=CONTACT_VIBRATION):
        """The moving-contact model of one node from its sliding speed and texture.

        The level is ``0.5 log(1 + (g^2 - 1) s^2)`` above the stationary one
        (the vibration's variance grows with the sliding speed squared, eq.
        4.40; ``g`` is the contacts' ``vibration``, :data:`CONTACT_VIBRATION`
        unless an obstacle's texture says otherwise, so ``s = 1`` gives
        ``log g``), with ``s`` the mean of :func:`sliding_speed_ratio` over the
        commands that press on the node's contacts (1 when none does, or the
        node's contacts are curved or rotating), and everything else from the
        default moving-contact model.  None when that is the default model.
        """
        ratios = [r for r in (sliding_speed_ratio(self.world, cmodel, f)
                              for f in self.forces) if r is not None]
        g = float(vibration)
        if not ratios and g == CONTACT_VIBRATION:
            return None
        s = float(np.mean(ratios)) if ratios else 1.0
        base = self.defaults()["moving-contact"]
        mu0 = base["mean"] - math.log(CONTACT_VIBRATION)
        shift = 0.5 * math.log(1.0 + (g * g - 1.0) * s * s)
        out = {**base, "mean": _r(mu0 + shift)}
        if ratios:
            out.update(source="quasi-static sliding speed", sliding_speed_ratio=_r(s, 6))
        else:
            out["source"] = "obstacle texture"
        if g != CONTACT_VIBRATION:
            out["vibration_sigmas"] = _r(g, 6)
        return out


def sliding_speed_ratio(world, cmodel, force):
    """Quasi-static sliding speed on a node's contacts over the free speed.

    A generalized damper ``B v = F + N lambda - f`` held on flat contacts (lines,
    planes: the columns of ``N`` their outward normals) by a command ``F``: the
    pushes ``lambda = -(N^T B^-1 N)^-1 N^T B^-1 F`` and the unconstrained
    tangential motion ``v0 = B^-1 (F + N lambda)``; Coulomb friction ``mu sum
    lambda`` against the tangential drive slows it to ``v0 (1 - mu sum lambda /
    |F + N lambda|)`` (zero inside the cone: the body sticks).  Returns
    ``|v| / |B^-1 F|``, or None when the model has curved or rotating contacts,
    is fully constrained, or the command does not press on every contact.

    Examples
    --------
    >>> import numpy as np, featuregraph as fg
    >>> world = fg.load_world("point-hole")
    >>> cm = ConstraintBuilder(world).build(fg.compute_cspace(world).by_id()["E0.0.2"])
    >>> round(sliding_speed_ratio(world, cm, np.array([1.0, -1.0])), 6)     # mu = 0.2
    0.565685
    """
    comps = cmodel.get("components", [])
    ntr = world.kind.translation_dims
    if not comps or len(comps) >= ntr or \
            any(c["type"] not in ("line", "plane") for c in comps):
        return None
    F = np.asarray(force, float)[:ntr]
    binv = 1.0 / np.asarray(world.damping, float)[:ntr]
    N = np.array([c["normal"] for c in comps], float).T            # (ntr, k)
    free_speed = float(np.linalg.norm(binv * F))
    if free_speed <= 0:
        return None
    M = N.T @ (binv[:, None] * N)            # singular when normals are dependent:
    lam = -np.linalg.lstsq(M, N.T @ (binv * F), rcond=None)[0]     # the least push
    if np.any(lam <= 1e-12 * float(np.linalg.norm(F))):
        return None
    drive = F + N @ lam
    d = float(np.linalg.norm(drive))
    if d <= 0:
        return 0.0
    v0 = binv * drive
    slow = max(1.0 - float(world.friction) * float(np.sum(lam)) / d, 0.0)
    return float(np.linalg.norm(v0)) * slow / free_speed


@lru_cache(maxsize=None)
def block_log_energy_var(block=HF_BLOCK, samples=1 << 21, seed=20261212) -> float:
    """Variance of the block mean of ``log |f_t - f_(t-1)|`` for white normal f.

    It does not depend on the noise level (a scale only shifts the log).
    Neighbouring differences are correlated (-1/2), which makes the variance
    larger than ``Var log|z| / block``; it is computed once, from a seeded
    simulation of ``samples`` values (relative error about 0.3 %).
    """
    rng = np.random.default_rng(np.random.SeedSequence(seed))
    f = rng.standard_normal(samples + 1)
    y = np.log(np.abs(np.diff(f)))
    n = len(y) // block * block
    return float(y[:n].reshape(-1, block).mean(axis=1).var())


class ModelTable:
    """Identical models are stored once; ids are ``C0, C1 ...`` (constraint),
    ``V0 ...`` (velocity), ``H0 ...`` (high frequency) in order of first use.

    Examples
    --------
    >>> table = ModelTable()
    >>> table.add({"kind": "velocity", "type": "moving"}), table.add({"kind": "hf", "type": "x"})
    ('V0', 'H0')
    >>> table.add({"kind": "velocity", "type": "moving"}), len(table.models)     # stored once
    ('V0', 2)
    """

    _prefix = {"constraint": "C", "velocity": "V", "hf": "H"}

    def __init__(self):
        self._by_key = {}
        self.models = []
        self._count = {"constraint": 0, "velocity": 0, "hf": 0}

    def add(self, model: dict) -> str:
        key = json.dumps(model, sort_keys=True)
        if key not in self._by_key:
            kind = model["kind"]
            mid = f"{self._prefix[kind]}{self._count[kind]}"
            self._count[kind] += 1
            self._by_key[key] = mid
            self.models.append({"id": mid, **model})
        return self._by_key[key]


def observer_limits(world) -> dict:
    """The bounds the observer's models use that come from the world, not the
    sensor: written into the graph (``observer_limits``) so the runtime never
    re-derives them from the world's shape.

    * ``speed_max``: the moving velocity model's half-widths per pose
      coordinate, before the runtime's noise allowance - twice the fastest
      commanded translation on every translational axis (contacts deflect the
      motion), and on an angle twice the fastest commanded turn or what that
      translation turns the body at its rim;
    * ``command_force_max``: three times the largest commanded translational
      force (a normal's push ranges up to it plus the noise: impacts ring over
      the command);
    * ``friction``: Coulomb's coefficient;
    * ``theta_interval_var``: for a rotating polygon, the variance (radians^2)
      of its contacts' theta-interval ends from the obstacles' pose error - the
      angle directly, the translation through the body's rim; ``None`` for
      kinds without theta-intervals.

    Examples
    --------
    >>> import featuregraph as fg
    >>> observer_limits(fg.load_world("point-hole"))["translation_dims"]
    2
    """
    kind = world.kind
    ntr, d = kind.translation_dims, kind.dof
    speeds = np.array([np.abs(np.asarray(f, float) / world.damping)
                       for f in world.actions.values()]).reshape(-1, d)
    v_tr = 2.0 * float(speeds[:, :ntr].max()) if len(speeds) else 0.0
    vmax = np.full(d, v_tr)
    rim = kind.rim(world) or 1.0
    if d > ntr:
        vmax[ntr:] = max(2.0 * float(speeds[:, ntr:].max()), v_tr / rim)
    fmax = max((float(np.linalg.norm(np.asarray(f, float)[:ntr]))
                for f in world.actions.values()), default=0.0)
    theta_var = None
    if kind.rotates:
        osig = np.asarray(obstacle_sigma_used(world), float)
        theta_var = float(osig[2] ** 2 + (float(np.max(osig[:2])) / rim) ** 2)
    return {"translation_dims": ntr, "speed_max": [float(v) for v in vmax],
            "command_force_max": 3.0 * fmax, "friction": float(world.friction),
            "theta_interval_var": theta_var}
