"""Per-node estimators: each turns conditioned samples into innovations, their
variances and log-likelihood increments under one node's models (thesis §6.3,
eq. 6.6-6.10; a node's log-likelihood is the sum over its three models, each
one class of :mod:`.models`: constraint §8.1.1, velocity §9.1.1, high
frequency §7.1-7.3), and the noise and bounds they share (:class:`SensorNoise`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .models import ConstraintModel, HFModel, VelocityModel
from .slots import copy_slots

__all__ = ["SensorNoise", "NodeEstimator", "DEVIATION_SIGMAS"]

#: Prior sigmas a contact's estimated geometry may move from the graph's before
#: the misfit counts it (a 5-sigma move of an obstacle: the world does not have
#: that contact there).
DEVIATION_SIGMAS = 5.0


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
    angle_index : int
        The pose coordinate the theta-intervals are of (the first after the
        translations; default the last).

    Examples
    --------
    >>> import featuregraph as fg
    >>> obs = fg.Observer(fg.compile_graph("point-hole", rollouts=0, seed=1))
    >>> obs.noise.friction, obs.noise.force_max > 0
    (0.2, True)
    """

    position: object
    force: object
    velocity: object
    v_max: object
    friction_speed: float
    force_max: float = 0.0
    friction: float = 0.0
    theta_sigma: float = 0.0
    angle_index: int = -1


class _Parts:
    """A node estimator's models, built from the graph's model dicts or taken
    from ``cache`` (model kind, id and what else the model depends on -> the
    model in its prior state and its log-likelihood bound), where an observer
    keeps the models its never-updated estimators share."""

    __slots__ = ("models", "noise", "dims", "cache")

    def __init__(self, models, noise, dims, cache):
        self.models, self.noise, self.dims, self.cache = models, noise, dims, cache

    def get(self, kind, mid, arg=None):
        key = (kind, mid, arg)
        out = self.cache.get(key)
        if out is None:
            spec = self.models[mid]
            if kind == "velocity":
                model = VelocityModel.of(spec, self.noise, self.dims)
            elif kind == "constraint":
                model = ConstraintModel(spec, self.noise, self.dims, arg)
            else:
                model = HFModel.of(spec, arg)
            out = self.cache[key] = (model, model.ll_bound())
        return out


class NodeEstimator:
    """The estimators of one node instance (a node and its start time): one
    model of each kind (:mod:`.models`), their log-likelihoods summed.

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
    parts : dict, optional
        Where models already built are kept, by kind and model id: estimators
        built with the same dict share their models, so such an estimator is
        a prototype to :meth:`copy`, never to update itself (the observer's:
        one per node, sharing the models nodes have in common).

    Examples
    --------
    >>> import featuregraph as fg
    >>> obs = fg.Observer(fg.compile_graph("point-hole", rollouts=0, seed=1))
    >>> node = obs.nodes[next(iter(obs.graph.initial_distribution()))]
    >>> est = NodeEstimator(node, obs.models, obs.noise, obs.dims)
    >>> type(est.velocity).__name__, type(est.hf).__name__
    ('FixedVelocity', 'ARLevel')
    """

    __slots__ = ("node_id", "constraint", "velocity", "hf", "_score_velocity", "entry",
                 "misfit", "ll_bound")

    def __init__(self, node, models, noise: SensorNoise, dims,
                 kinds=("constraint", "velocity", "hf"), parts=None):
        self.node_id = node["id"]
        ids = node["models"]
        part = _Parts(models, noise, dims, {} if parts is None else parts)
        self.velocity, v_bound = part.get("velocity", ids["velocity"])
        self._score_velocity = "velocity" in kinds
        self.constraint, c_bound = part.get("constraint", ids["constraint"],
                                            self.velocity.at_rest) \
            if "constraint" in kinds else (None, 0.0)
        self.hf, h_bound = part.get("hf", ids["hf"], dims if "hf" in kinds else 0)
        #: a free-space partition's region and its edge's uncertainty: the
        #: instance's first position must lie in it (set by the observer)
        self.entry = None
        #: the last sample's squared normalised misfit: its innovations'
        #: energy ``z``, the velocity's excess beyond the moving box and the
        #: contact geometry's beyond DEVIATION_SIGMAS prior sigmas (squared)
        self.misfit = 0.0
        #: an upper bound of :meth:`update`'s log-likelihood on any sample
        #: after the first (which also scores the entry region): the sum of
        #: the models' bounds, a term that may be absent (no velocity yet, a
        #: channel without a sample) counted at no less than 0
        self.ll_bound = c_bound + (max(0.0, v_bound) if self._score_velocity else 0.0) + \
            h_bound

    def copy(self) -> "NodeEstimator":
        """An independent estimator in this one's state: what the observer
        spawns a path with, from a never-updated one per node.

        Examples
        --------
        >>> import featuregraph as fg
        >>> est = fg.Observer(fg.compile_graph("point-hole", rollouts=0)).paths[0].estimator
        >>> twin = est.copy()
        >>> twin.hf.filters[0].kf is est.hf.filters[0].kf, twin.node_id == est.node_id
        (False, True)
        """
        new = copy_slots(self)
        new.velocity, new.hf = self.velocity.copy(), self.hf.copy()
        new.constraint = None if self.constraint is None else self.constraint.copy()
        return new

    @property
    def at_rest(self) -> bool:
        """The node's velocity model is fixed (no stop detection)."""
        return self.velocity.at_rest

    @property
    def stop_llr(self) -> float:
        """For a moving node, the log-likelihood ratio of the fixed velocity model
        to the moving one at the last sample (0 otherwise, or without a velocity)."""
        return self.velocity.stop_llr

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
        """
        ll, z, m = 0.0, 0.0, 0
        if self.entry is not None:
            ll += self.entry.log_likelihood(x, v)
            self.entry = None
        has_v = all(map(math.isfinite, v.tolist())) if isinstance(v, np.ndarray) else \
            bool(np.all(np.isfinite(v)))
        if self.constraint is not None:
            ll, z, m = self.constraint.update(x, f, v if has_v else None, ll, z, m)
        # velocity: none until the conditioner has a full span of samples
        if has_v and self._score_velocity:
            ll, z, m = self.velocity.update(v, ll, z, m)
        else:
            self.velocity.stop_llr = self.velocity.excess = 0.0
        ll, z, m = self.hf.update(hf, ll, z, m)
        far = self.constraint.deviation() - DEVIATION_SIGMAS if self.constraint is not None \
            else 0.0
        self.misfit = z + self.velocity.excess + (far * far if far > 0 else 0.0)
        return ll, z, m

    def parameters(self):
        """The current estimates of the contact geometry (per component)."""
        return [] if self.constraint is None else self.constraint.parameters()

    def deviation(self) -> float:
        """How far the contact geometry's estimate has moved from the graph's,
        in prior sigmas (the largest over the contacts; 0 without any)."""
        return 0.0 if self.constraint is None else self.constraint.deviation()
