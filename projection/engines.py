"""The simulation engines, one per family of world kinds (``world.kind.engine``).

An engine knows how to roll a world of its kinds out and how to label the
poses it visits:

* ``"planar"`` (:class:`PlanarEngine`): the generalized damper in pymunk
  (:class:`~.damper.DamperSimulation`) with the planar
  :class:`~.labels.Labeller`;
* ``"spatial"`` (:class:`SpatialEngine`): the quasi-static damper
  (:class:`~.quasistatic.QuasiStaticSimulation`) with the
  :class:`~.labels.SpatialLabeller`, sharing its features;
* ``"polyhedral"`` (:class:`PolyhedralEngine`): the spatial engine on the point
  among a translating polyhedron's C-obstacles, its labels renamed by feature
  pairs.

A world kind names its engine; nothing here tests a world's dimension or its
body's shape.  A new family of motion adds an engine to :data:`ENGINES`.

What the user picks (``evaluate --engine``, ``simulate --engine``) is the
*physics* (:data:`PHYSICS`): ``native``, the world's engine above, or
``mujoco`` (:class:`~.mujoco_engine.MujocoEngine`, which moves the body in
MuJoCo and labels it with the native engine's labeller).  Every engine has
the :class:`Engine` interface and every simulation the :class:`Simulation`
interface; the command line's choices, the API's checks and MuJoCo's support
check all read these two tables, and no engine name is compared elsewhere.
"""

from __future__ import annotations

import dataclasses
from typing import Protocol, runtime_checkable

import numpy as np

from featuregraph.geometry.errors import ParameterValueError


__all__ = ["Engine", "Simulation", "PlanarEngine", "SpatialEngine", "PolyhedralEngine",
           "ENGINES", "PHYSICS", "engine_for", "physics_engine", "make_labeller"]


@runtime_checkable
class Simulation(Protocol):
    """What one rollout offers its caller (:func:`~.damper.trajectory`, the
    labelled steps, the simulated sensor): a body under a commanded
    generalized force.

    Attributes: ``world``, ``dt`` (the contact step, s) and ``v_d`` (the
    commanded velocity ``B^-1 F``, eq. 4.36).

    Examples
    --------
    >>> import featuregraph as fg
    >>> from featuregraph.projection.damper import nominal_sample
    >>> world = fg.load_world("guarded-corner")
    >>> sim = engine_for(world).simulation(world, nominal_sample(world, "down"))
    >>> isinstance(sim, Simulation), sim.step() > 0
    (True, True)
    """

    world: object
    dt: float
    v_d: np.ndarray

    def step(self) -> float:
        """Advance; returns the seconds the step took."""

    def pose(self) -> np.ndarray:
        """The body's pose (the kind's position columns)."""

    def velocity(self) -> np.ndarray:
        """The body's generalized velocity."""

    def contact_force(self) -> np.ndarray:
        """The generalized contact force of the last step."""

    def in_contact(self) -> bool:
        """Whether a contact carried force in the last step."""

    def escaped(self) -> bool:
        """Out of every obstacle's reach and moving away (free flight for ever)."""

    def set_force(self, force) -> None:
        """Command another generalized force from now on (a new action)."""


@runtime_checkable
class Engine(Protocol):
    """What an engine offers :mod:`.forward`, :mod:`.sensing` and the
    evaluation: its simulations and the labeller of their poses.

    Examples
    --------
    >>> all(isinstance(engine, Engine) for engine in ENGINES.values())
    True
    """

    name: str
    #: rollouts it steps together: 1, one at a time (:meth:`simulation`); more,
    #: and the engine has ``run_batch(world, action, samples, duration,
    #: rest_time, speed_tol, persist)`` giving a :class:`~.batch.Recording` each
    batch_width: int

    def labeller(self, world, manifolds, tol):
        """The labeller of poses (contact keys, manifold ids)."""

    def simulation(self, world, sample, labeller=None, dt=None,
                   fixed_step=False) -> Simulation:
        """A rollout of ``sample`` (start, obstacle offsets, command)."""

    def label_within(self, labeller, sim, tol, steps=1) -> None:
        """Set the labeller's tolerances for ``sim``'s contact model."""


class PlanarEngine:
    """pymunk's generalized damper and the planar labeller.

    Examples
    --------
    >>> import numpy as np, featuregraph as fg
    >>> world = fg.load_world("point-hole")
    >>> from featuregraph.projection.damper import nominal_sample
    >>> type(PlanarEngine.simulation(world, nominal_sample(world, "down"))).__name__
    'DamperSimulation'
    """

    name = "planar"
    #: whether :meth:`prepare` makes something, with progress, before the rollouts
    prepares = False
    #: whether MuJoCo has a model of its worlds (:mod:`.mujoco_engine`)
    mujoco_model = True
    #: rollouts sharing one pymunk space (:class:`~.batch.BatchedDamper`)
    batch_width = 32

    @staticmethod
    def run_batch(world, action, samples, duration, rest_time, speed_tol, persist):
        """The rollouts of ``samples`` in shared spaces (:mod:`.batch`), at the
        action's step; a :class:`~.batch.Recording` each, in order.

        Examples
        --------
        >>> import featuregraph as fg
        >>> from featuregraph.projection.damper import sample_rollout
        >>> world = fg.load_world("point-hole")
        >>> recs = PlanarEngine.run_batch(world, "down", [sample_rollout(world, "down", 1)],
        ...                               3.0, 0.05, 1e-3, 3)
        >>> recs[0].at_rest, recs[0].poses.shape[1]
        (True, 2)
        """
        from .batch import BatchedDamper, batch_step
        from .damper import rest_steps
        dt = batch_step(world, world.actions[action])
        sim = BatchedDamper(world, samples, dt)
        return sim.run(duration, rest_time, speed_tol, rest_steps(persist, rest_time, dt))

    @staticmethod
    def labeller(world, manifolds, tol):
        from .labels import Labeller
        return Labeller(world, manifolds, tol)

    @staticmethod
    def simulation(world, sample, labeller=None, dt=None, fixed_step=False):
        """A rollout of ``sample`` (its start, obstacle offsets and command)."""
        from .damper import DamperSimulation
        return DamperSimulation(world, sample) if dt is None else \
            DamperSimulation(world, sample, dt=dt)

    @staticmethod
    def label_within(labeller, sim, tol, steps=1):
        """Set the labeller's tolerances for ``sim``: a damper body pressed into a
        contact sits about half a step of commanded motion deep (each step starts
        at the commanded velocity), so a contact holds within ``steps`` steps;
        a gap above ``tol`` is free space; a point robot's corner contact within
        its small pymunk radius."""
        labeller.tol = max(tol, steps * float(np.linalg.norm(sim.v_d[:2])) * sim.dt)
        labeller.gap_tol = tol
        labeller.vertex_tol = 1.05 * sim.rho if sim.rho > 0 else None

    @staticmethod
    def obstacle_features(sim):
        """None: planar obstacles go to MuJoCo as their rings."""
        return None

    @staticmethod
    def prepare(world, progress=None):
        """Nothing to make before the rollouts (the labeller is quick)."""


class SpatialEngine:
    """The quasi-static damper among polyhedra and the spatial labeller.

    Examples
    --------
    >>> import featuregraph as fg
    >>> from featuregraph.projection.damper import nominal_sample
    >>> world = fg.load_world("guarded-corner")
    >>> type(SpatialEngine.simulation(world, nominal_sample(world, "down"))).__name__
    'QuasiStaticSimulation'
    """

    name = "spatial"
    prepares = False
    mujoco_model = True
    batch_width = 1

    @staticmethod
    def labeller(world, manifolds, tol):
        from .labels import SpatialLabeller
        return SpatialLabeller(world, manifolds, tol)

    @staticmethod
    def simulation(world, sample, labeller=None, dt=None, fixed_step=False):
        """A rollout of ``sample``; it shares the labeller's features."""
        from .quasistatic import QuasiStaticSimulation
        options = {} if dt is None else {"dt": dt, "fixed_step": fixed_step}
        return QuasiStaticSimulation(world, sample, features=getattr(labeller, "feats", None),
                                     **options)

    @staticmethod
    def label_within(labeller, sim, tol, steps=1):
        """The quasi-static body never sinks into a contact: ``tol`` as it is."""
        labeller.tol = tol

    @staticmethod
    def obstacle_features(sim):
        """The simulation's features of the world's own obstacles (for MuJoCo's
        model of them), or None."""
        return getattr(sim, "feats", None)

    @staticmethod
    def prepare(world, progress=None):
        """Nothing to make before the rollouts (each labeller reads the few
        obstacles' features itself)."""


class PolyhedralEngine:
    """A translating polyhedron: the quasi-static damper of the point among its
    C-obstacles (exact for a translating body: each C-obstacle face is a
    contact plane, its push and Coulomb friction those of all the contact
    points there) and the :class:`~.labels.PolyhedralLabeller`.

    Examples
    --------
    >>> import featuregraph as fg
    >>> from featuregraph.projection.damper import nominal_sample
    >>> world = fg.load_world("box-corner")
    >>> sim = PolyhedralEngine.simulation(world, nominal_sample(world, "down"))
    >>> type(sim).__name__, sim.world.kind.name
    ('QuasiStaticSimulation', 'spatial-point')
    """

    name = "polyhedral"
    prepares = True
    mujoco_model = True
    batch_width = 1

    @staticmethod
    def labeller(world, manifolds, tol):
        from .labels import PolyhedralLabeller
        return PolyhedralLabeller(world, manifolds, tol)

    @staticmethod
    def simulation(world, sample, labeller=None, dt=None, fixed_step=False):
        """A rollout of ``sample`` in the point world; it shares the labeller's.
        Each C-obstacle piece moves with its obstacle's offset."""
        if labeller is not None:               # (built once, not per rollout)
            pw, owners = labeller.point_world, labeller.piece_obstacles
        else:
            pw = world.kind.point_world(world)
            owners = [co.obstacle for co in world.kind.c_obstacles(world)]
        per_piece = dataclasses.replace(
            sample, obstacle_offsets=np.asarray(sample.obstacle_offsets, float)[owners])
        return SpatialEngine.simulation(pw, per_piece, labeller, dt, fixed_step)

    label_within = staticmethod(SpatialEngine.label_within)

    @staticmethod
    def obstacle_features(sim):
        """None: the simulation's features are the C-obstacles', not the
        world's obstacles."""
        return None

    @staticmethod
    def prepare(world, progress=None):
        """Make the point world's features and their renaming once, before the
        rollouts (a round peg's 200 C-obstacle pieces take 15 s), with
        ``progress(done, total)`` per piece; the world keeps them.

        Examples
        --------
        >>> import featuregraph as fg
        >>> world = fg.load_world("box-corner")
        >>> done = []
        >>> PolyhedralEngine.prepare(world, lambda k, n: done.append((k, n)))
        >>> done[-1], "point_features" in world.derived
        ((3, 3), True)
        """
        world.kind.point_features(world, progress)
        world.kind.feature_map(world)


#: Engine name -> engine.
ENGINES = {"planar": PlanarEngine(), "spatial": SpatialEngine(),
           "polyhedral": PolyhedralEngine()}


def engine_for(world):
    """The engine of a world's kind.

    Examples
    --------
    >>> import featuregraph as fg
    >>> engine_for(fg.load_world("guarded-corner")).name
    'spatial'
    """
    try:
        return ENGINES[world.kind.engine]
    except KeyError:
        raise ParameterValueError(f"no simulation engine {world.kind.engine!r} for world "
                                  f"kind {world.kind.name!r}") from None


def _mujoco(world):
    from .mujoco_engine import MujocoEngine
    return MujocoEngine(world, engine_for(world))


#: The physics a user picks: name -> (its engine for a world, what it is).
PHYSICS = {
    "native": (engine_for, "pymunk in the plane, the quasi-static damper in space"),
    "mujoco": (_mujoco, "MuJoCo for every world kind; pip install 'featuregraph[mujoco]'"),
}


def physics_engine(name, world):
    """The engine of the physics ``name`` (:data:`PHYSICS`) for ``world``.

    Examples
    --------
    >>> import featuregraph as fg
    >>> physics_engine("native", fg.load_world("point-hole")).name
    'planar'
    >>> physics_engine("bullet", fg.load_world("point-hole"))
    Traceback (most recent call last):
    ...
    featuregraph.geometry.errors.ParameterValueError: unknown engine 'bullet' (this release has native, mujoco)
    """
    if name not in PHYSICS:
        raise ParameterValueError(f"unknown engine {name!r} (this release has "
                                  f"{', '.join(PHYSICS)})")
    return PHYSICS[name][0](world)


def make_labeller(world, manifolds, tol):
    """The labeller of a world's engine (:class:`~.labels.Labeller` in the plane,
    :class:`~.labels.SpatialLabeller` in space).

    Examples
    --------
    >>> import numpy as np, featuregraph as fg
    >>> world = fg.load_world("point-hole")
    >>> cs = fg.compute_cspace(world)
    >>> type(make_labeller(world, cs.manifolds, world.tol.label)).__name__
    'Labeller'
    """
    return engine_for(world).labeller(world, manifolds, tol)
