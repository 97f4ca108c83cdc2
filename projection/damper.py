"""Planar generalized-damper rollouts in pymunk 7 (thesis §4.3.1, eq. 4.36; §5.3.5).

The commanded velocity of a generalized damper is ``v = B^-1 (F + f_contact)``.
In pymunk this is exact, with no Python callback, when the space keeps no
velocity between steps (``space.damping = 0``) and gravity is the commanded
velocity per step (``space.gravity = v_d / dt``): each step starts from
``v = v_d`` and the contact solver adds ``J / m``, i.e. ``B = m / dt``.  So the
body's mass is ``m = b dt`` for the world's translational damping ``b`` (and
its moment ``I = b_theta dt`` with a per-step torque ``I omega_d / dt`` for a
rotating polygon; a disk or translating polygon has an infinite moment, since
a damper body does not roll).  Coulomb friction is pymunk's (the product of the
two shapes' coefficients: the body's is 1, the obstacles' the world's).

One rollout is one sampled world (the nonparametric sampling of §5.3.5): the
start pose drawn from ``start.sigma``, every obstacle's pose perturbed by
``obstacle_sigma`` about its centroid, and the command's direction drawn
uniformly in the controller's cone.  Obstacles are their boundary segments
(``pymunk.Segment``), so concave obstacles and holes need no convex
decomposition and no seam can give a false contact.  A fresh space per rollout
keeps rollouts bitwise deterministic.

Pitfalls handled here: ``collision_slop`` is scaled to the world (pymunk's
default 0.1 is huge for millimetre worlds); the step is chosen so that the body
moves at most a tenth of its size per step, since pymunk has no continuous
collision detection (a point robot is simulated as a small disk among obstacles
shrunk by its radius for the same reason).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from featuregraph.geometry.cones import cone_direction, cone_direction_3d
from featuregraph.geometry.errors import GeometryError


__all__ = ["RolloutSample", "sample_rollout", "DamperSimulation", "cone_direction",
           "cone_direction_3d", "trajectory", "run_simulation", "nominal_sample",
           "rollout_duration", "obstacle_chains", "shrunk_chains", "add_segments",
           "damper_body", "rest_steps"]


@dataclass(frozen=True)
class RolloutSample:
    """The random draws of one rollout.

    Attributes
    ----------
    start : numpy.ndarray
        Start pose.
    obstacle_offsets : numpy.ndarray
        ``(n_obstacles, 3)``: (dx, dy, dtheta) of each obstacle about its centroid.
    force : numpy.ndarray
        The commanded generalized force with its direction drawn in the cone.

    Examples
    --------
    >>> import numpy as np, featuregraph as fg
    >>> world = fg.load_world("point-hole")
    >>> s = sample_rollout(world, "down", 1)
    >>> s.start.shape, s.obstacle_offsets.shape, round(float(np.linalg.norm(s.force)), 12)
    ((2,), (1, 3), 1.0)
    """

    start: np.ndarray
    obstacle_offsets: np.ndarray
    force: np.ndarray


def sample_rollout(world, action, seed) -> RolloutSample:
    """Draw one rollout's start pose, obstacle perturbations and command.

    Parameters
    ----------
    world : World
    action : str
    seed : int or numpy.random.SeedSequence
        The rollout's own seed (spawned by the caller from the compile seed).

    Examples
    --------
    >>> import numpy as np, featuregraph as fg
    >>> world = fg.load_world("point-hole")
    >>> a, b = sample_rollout(world, "down", 7), sample_rollout(world, "down", 7)
    >>> bool(np.all(a.start == b.start)), bool(np.all(a.start == sample_rollout(world, "down", 8).start))
    (True, False)
    """
    ss = seed if isinstance(seed, np.random.SeedSequence) else np.random.SeedSequence(seed)
    rng = np.random.default_rng(ss)
    start = world.start_pose + rng.standard_normal(len(world.start_pose)) * world.start_sigma
    osig = np.zeros(3) if world.obstacle_sigma is None else np.asarray(world.obstacle_sigma)
    offsets = rng.standard_normal((len(world.obstacles), 3)) * osig
    force = world.kind.command_in_cone(world.actions[action], world.cone_half_angle_deg, rng)
    return RolloutSample(start, offsets, force)


def nominal_sample(world, action):
    """The rollout with no draws: the nominal start and obstacles, the command itself.

    Examples
    --------
    >>> import numpy as np, featuregraph as fg
    >>> world = fg.load_world("point-hole")
    >>> s = nominal_sample(world, "down")
    >>> s.start.tolist(), s.force.tolist(), bool(np.all(s.obstacle_offsets == 0))
    ([-0.02, 0.02], [0.0, -1.0], True)
    """
    return RolloutSample(world.start_pose.copy(), np.zeros((len(world.obstacles), 3)),
                         np.asarray(world.actions[action], float))


class DamperSimulation:
    """A planar generalized-damper body among the world's obstacles (one rollout).

    Parameters
    ----------
    world : World
        A planar world (points, disks, polygons).
    sample : RolloutSample
    dt : float, optional
        Step (seconds); default: the time to move a tenth of the body's size (the
        radius; for a point, its simulation radius) at the commanded speed.

    Examples
    --------
    >>> import numpy as np, featuregraph as fg
    >>> world = fg.load_world("point-hole")
    >>> sim = DamperSimulation(world, nominal_sample(world, "down"))
    >>> sim.pose().tolist()
    [-0.02, 0.02]
    >>> _ = sim.step(100)
    >>> bool(sim.pose()[1] < 0.02), sim.in_contact()
    (True, False)
    """

    def __init__(self, world, sample: RolloutSample, dt=None):
        import pymunk
        if world.kind.obstacle_form != "polygon":
            raise GeometryError(f"DamperSimulation moves a body among polygons; {world.name} "
                                f"is a {world.kind.name} world (engine_for(world) runs it)")
        b = np.asarray(world.damping, float)
        if not math.isclose(b[0], b[1], rel_tol=1e-12):
            raise GeometryError(f"{world.source}: controller.damping: a planar damper "
                                "body needs equal x and y damping (pymunk has one mass)")
        self.world = world
        self._dof = world.dof
        self._b = b
        # a point is simulated as a disk of radius rho among obstacles shrunk by rho
        # (the same C-space up to rounded convex corners), so that it cannot tunnel
        self._outline = world.kind.outline(world)
        self.rho = self._outline.sim_radius
        space = pymunk.Space()
        space.damping = 0.0
        space.iterations = 30
        space.collision_slop = world.tol.collision_slop
        self.space, self.body, self.shape = space, None, None
        self._place(sample, dt)
        self._build_obstacles(np.array(sample.obstacle_offsets, float))

    def restart(self, sample: RolloutSample, dt=None):
        """Begin another rollout of ``sample`` in this space: a new body at its
        start with its command, the obstacles kept (``sample`` must have this
        simulation's obstacle offsets).  The rollout is the one a new
        :class:`DamperSimulation` of ``sample`` makes, without rebuilding the
        obstacles' segments.

        Examples
        --------
        >>> import numpy as np, featuregraph as fg
        >>> world = fg.load_world("point-hole")
        >>> first = nominal_sample(world, "down")
        >>> second = RolloutSample(np.array([0.0, 0.02]), first.obstacle_offsets, first.force)
        >>> sim = DamperSimulation(world, first)
        >>> _ = sim.step(500)
        >>> sim.restart(second)
        >>> fresh = DamperSimulation(world, second)
        >>> _, _ = sim.step(800), fresh.step(800)
        >>> sim.pose().tolist() == fresh.pose().tolist()       # bit for bit
        True
        """
        if not np.array_equal(np.asarray(sample.obstacle_offsets, float), self._offsets):
            raise GeometryError("DamperSimulation.restart: the sample's obstacle offsets "
                                "differ from this simulation's (make a new one)")
        self.space.remove(self.body, self.shape)
        self._place(sample, dt)

    def _place(self, sample, dt):
        """The body at ``sample``'s start under its command; the step ``dt``
        (default a tenth of the body's size at the commanded speed: the damper
        is exact per step, so the step is set by collision detection alone)."""
        world, b, outline = self.world, self._b, self._outline
        self.sample = sample
        vd = sample.force / b
        speed = float(np.linalg.norm(vd[:2])) or 1e-300
        self.dt = float(dt) if dt is not None else 0.1 * outline.size / speed
        self.v_d = vd
        self.space.gravity = (vd[0] / self.dt, vd[1] / self.dt)
        rotating = world.kind.rotates
        body, shape = damper_body(world, sample.start, self.dt, self.rho)
        self.space.add(body, shape)
        self.body, self.shape, self.moment = body, shape, body.moment
        self.force = np.asarray(sample.force, float).copy()
        self.torque = (body.moment * vd[2] / self.dt) if rotating else 0.0

    def _build_obstacles(self, offsets):
        """The obstacles moved by their sampled pose errors, as pymunk segment
        chains (shrunk by a point's simulation radius), and the escape box."""
        self._offsets = offsets
        self.obstacle_rings, chains, self.bounds = obstacle_chains(
            self.world, offsets, self.rho, self._outline)
        add_segments(self.space, chains, self.world.friction)
        self._box = (self.bounds[0].tolist(), self.bounds[1].tolist())

    def set_force(self, force):
        """Command another generalized force from now on (a new action)."""
        b = np.asarray(self.world.damping, float)
        self.force = np.asarray(force, float).copy()
        vd = self.force / b
        self.v_d = vd
        self.space.gravity = (vd[0] / self.dt, vd[1] / self.dt)
        self.torque = (self.moment * vd[2] / self.dt) if self.world.kind.rotates else 0.0

    def pose(self) -> np.ndarray:
        """The body's pose: (x, y) or (x, y, theta)."""
        p = self.body.position
        return np.array((p.x, p.y, self.body.angle)[:self._dof])

    def in_contact(self) -> bool:
        """Whether pymunk reports any contact on the body after the last step."""
        found = []
        self.body.each_arbiter(lambda arb: found.append(1))
        return bool(found)

    def escaped(self) -> bool:
        """Outside every obstacle's reach and moving away: free flight forever
        (in Python floats: this runs on every free step)."""
        p = self.body.position
        (lx, ly), (hx, hy) = self._box
        if lx <= p.x <= hx and ly <= p.y <= hy:
            return False
        vx, vy = self.v_d[:2].tolist()
        return (p.x - 0.5 * (lx + hx)) * vx + (p.y - 0.5 * (ly + hy)) * vy > 0

    def velocity(self) -> np.ndarray:
        v = self.body.velocity
        return np.array((v.x, v.y, self.body.angular_velocity)[:self._dof])

    def contact_force(self) -> np.ndarray:
        """Generalized contact force of the last step: ``B v - F`` (eq. 4.36)."""
        return self._b * self.velocity() - self.force

    @property
    def label_obstacles(self):
        """What the labeller needs of this rollout's obstacles: their rings."""
        return self.obstacle_rings

    def step(self, n=1):
        """Advance ``n`` steps; returns the time taken (seconds)."""
        for _ in range(n):
            if self.torque:
                self.body.torque = self.torque
            self.space.step(self.dt)
        return n * self.dt

    def run(self, duration, rest_time=0.05):
        """Step for ``duration`` seconds or until at rest for ``rest_time``
        (see :func:`run_simulation`)."""
        return run_simulation(self, duration, rest_time)


def damper_body(world, start, dt, rho):
    """The pymunk body and shape of a damper body at ``start`` stepped at ``dt``:
    mass ``b dt`` (a rotating polygon's moment ``b_theta dt``, else infinite: a
    damper body does not roll), its outline (a point: a disk of radius ``rho``),
    friction 1 (pymunk multiplies it by the obstacles').

    Examples
    --------
    >>> import featuregraph as fg
    >>> world = fg.load_world("point-hole")
    >>> body, shape = damper_body(world, world.start_pose, 1e-3, 1e-4)
    >>> round(body.mass / 1e-3, 9) == float(world.damping[0]), type(shape).__name__
    (True, 'Circle')
    """
    import pymunk
    b = np.asarray(world.damping, float)
    outline = world.kind.outline(world)
    rotating = world.kind.rotates
    body = pymunk.Body(b[0] * dt, b[2] * dt if rotating else float("inf"))
    body.position = (float(start[0]), float(start[1]))
    if rotating:
        body.angle = float(start[2])
    if outline.vertices is not None:
        shape = pymunk.Poly(body, [tuple(v) for v in outline.vertices])
    else:
        shape = pymunk.Circle(body, outline.radius or rho)
    shape.friction = 1.0
    return body, shape


def obstacle_chains(world, offsets, rho, outline):
    """A sampled world's obstacles: each obstacle's rings moved by its pose error
    ``offsets[i]`` = (dx, dy, dtheta) about its centroid; the segment chains a
    body of simulation radius ``rho`` collides with (the rings shrunk by it);
    and the escape box ``(lo, hi)`` beyond every obstacle's reach.

    Examples
    --------
    >>> import numpy as np, featuregraph as fg
    >>> world = fg.load_world("point-hole")
    >>> outline = world.kind.outline(world)
    >>> rings, chains, (lo, hi) = obstacle_chains(world, np.zeros((1, 3)), 0.0, outline)
    >>> len(rings[0]), len(chains), bool(np.all(lo < hi))
    (1, 1, True)
    """
    rings_all, out = [], []
    for i, ob in enumerate(world.obstacles):
        c = np.asarray(ob.polygon.centroid.coords[0])
        dx, dy, dth = offsets[i]
        R = np.array([[math.cos(dth), -math.sin(dth)], [math.sin(dth), math.cos(dth)]])
        rings = [(np.asarray(ring, float) - c) @ R.T + c + [dx, dy] for ring in ob.rings]
        rings_all.append(rings)
        out += shrunk_chains(rings, rho)
    allpts = np.vstack([r for rings in rings_all for r in rings])
    margin = 2.0 * (outline.radius + rho) + world.tol.margin + outline.reach
    return rings_all, out, (allpts.min(axis=0) - margin, allpts.max(axis=0) + margin)


def shrunk_chains(rings, rho):
    """A polygon's rings (outer first, then holes) shrunk by ``rho`` (mitred):
    the chains a point simulated as a disk of radius ``rho`` collides with.

    Examples
    --------
    >>> import numpy as np
    >>> square = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    >>> float(shrunk_chains([square], 0.1)[0].min())
    0.1
    """
    if rho <= 0:
        return list(rings)
    import shapely
    shrunk = shapely.Polygon(rings[0], rings[1:]).buffer(-rho, join_style="mitre")
    return [np.asarray(r.coords)[:-1] for part in shapely.get_parts(shrunk)
            for r in (part.exterior, *part.interiors)]


def add_segments(space, chains, friction, shape_filter=None, body=None):
    """Add closed segment chains to ``space`` on ``body`` (default its static
    body; each segment knows its neighbours, so that a body cannot catch on the
    joint of two: a ghost contact at a convex corner); returns the segments.

    Examples
    --------
    >>> import numpy as np, pymunk
    >>> space = pymunk.Space()
    >>> square = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    >>> len(add_segments(space, [square], 0.3)), len(space.shapes)
    (4, 4)
    """
    import pymunk
    out = []
    for pts in chains:
        n = len(pts)
        for j in range(n):
            seg = pymunk.Segment(body if body is not None else space.static_body, tuple(pts[j]),
                                 tuple(pts[(j + 1) % n]), 0.0)
            seg.set_neighbors(tuple(pts[(j - 1) % n]), tuple(pts[(j + 2) % n]))
            seg.friction = float(friction)
            if shape_filter is not None:
                seg.filter = shape_filter
            out.append(seg)
    space.add(*out)
    return out


def rest_steps(persist, rest_time, dt) -> int:
    """Steps a rollout must be still to be at rest: ``rest_time`` of them, and
    at least ``persist`` (a state must last that long to count).

    Examples
    --------
    >>> rest_steps(3, 0.05, 0.001), rest_steps(3, 0.05, 0.1)
    (50, 3)
    """
    return max(persist, int(math.ceil(rest_time / dt)))


def trajectory(sim, duration, rest_time=0.05, speed_tol=1e-6, min_rest_steps=1):
    """Step a simulation, yielding its state after every step (and the start).

    Parameters
    ----------
    sim : DamperSimulation or QuasiStaticSimulation
        Anything with ``step() -> seconds``, ``pose()``, ``velocity()`` and ``v_d``.
    duration : float
        Seconds to simulate at most.
    rest_time : float
        The body is *at rest* once slower than ``speed_tol`` times the commanded
        speed for this long (and at least ``min_rest_steps`` steps).
    speed_tol : float
    min_rest_steps : int

    Yields
    ------
    tuple
        ``(k, t, pose, speed, at_rest)``: step number (0 at the start), time,
        pose, translational speed (0 at the start) and whether the body has
        now been at rest for ``rest_time``; the last item yielded has
        ``at_rest`` true when the run ended at rest.

    Examples
    --------
    >>> import numpy as np, featuregraph as fg
    >>> world = fg.load_world("point-hole")
    >>> steps = list(trajectory(DamperSimulation(world, nominal_sample(world, "down")), 1.0))
    >>> step, t, pose, speed, resting = steps[-1]                # on the block's top
    >>> abs(round(float(pose[1]), 4)), resting
    (0.0, True)
    """
    translation = sim.world.kind.translation
    vref = speed_tol * float(np.linalg.norm(translation(sim.v_d)) or 1.0)
    yield 0, 0.0, sim.pose(), 0.0, False
    t, k, still_since, still_steps = 0.0, 0, None, 0
    while t < duration:
        t_prev = t
        t += sim.step()
        k += 1
        u = translation(sim.velocity())
        speed = math.sqrt(float(u @ u))             # numpy's norm, as it does it
        if speed < vref:
            still_steps += 1
            still_since = t_prev if still_since is None else still_since
        else:
            still_steps, still_since = 0, None
        # rest counts from the start of the first slow step
        at_rest = still_since is not None and still_steps >= min_rest_steps and \
            t - still_since >= rest_time - 1e-12 * max(1.0, rest_time)
        yield k, t, sim.pose(), speed, at_rest
        if at_rest:
            return


def run_simulation(sim, duration, rest_time=0.05):
    """Run a simulation for ``duration`` seconds or until it rests for ``rest_time``.

    Returns
    -------
    dict
        ``poses`` (steps+1, dof), ``forces`` (steps, dof), ``times`` (steps+1),
        ``stuck`` (bool): the body came to rest before the duration ended.

    Examples
    --------
    >>> import numpy as np, featuregraph as fg
    >>> world = fg.load_world("point-hole")
    >>> out = run_simulation(DamperSimulation(world, nominal_sample(world, "down")), 1.0)
    >>> out["stuck"], out["poses"].shape[1], len(out["times"]) == len(out["poses"])
    (True, 2, True)
    """
    poses, forces, times, stuck = [], [], [], False
    for k, t, pose, _, at_rest in trajectory(sim, duration, rest_time):
        poses.append(pose)
        times.append(t)
        if k:
            forces.append(sim.contact_force())
        stuck = at_rest
    return {"poses": np.array(poses), "forces": np.array(forces),
            "times": np.array(times), "stuck": stuck}


def rollout_duration(world, action) -> float:
    """Seconds a rollout of ``action`` may run: three scale lengths at the
    commanded speed.

    Examples
    --------
    >>> import numpy as np, featuregraph as fg
    >>> world = fg.load_world("point-hole")
    >>> round(rollout_duration(world, "down"), 6)              # three scales at 0.1 m/s
    3.354102
    """
    speed = float(np.linalg.norm(world.kind.translation(world.actions[action] /
                                                        world.damping))) or 1e-300
    return 3.0 * world.scale / speed
