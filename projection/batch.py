"""Many planar damper rollouts in one pymunk space, stepped together (issue 29).

One :class:`~.damper.DamperSimulation` per rollout pays pymunk's Python
bindings on every step: 2.5 us of calls around 0.6-0.9 us of ``space.step``.
Here up to :data:`BATCH_WIDTH` rollouts share one space: each has its own body
and its own copy of the (perturbed) obstacles, in a collision category of its
own (pymunk's categories are 32 bits), so that no two rollouts ever touch.
Every step reads and writes all bodies at once (``pymunk.batch``), finds the
bodies in contact from the space's arbiters, and runs the rest and escape
tests of :func:`~.damper.trajectory` as array operations.

The damper is the same (thesis eq. 4.36): each step starts at the commanded
velocity ``v_d`` and the contact solver adds ``J / m``, ``m = b dt``.  Only
the way each step's ``v_d`` comes about differs (a force ``m v_d / dt`` per
body, where one body's space uses gravity ``v_d / dt``), and which contacts
the solver takes first, so the low bits of a rollout may differ from the
one-body rollout's.  The edge statistics are held to the one-body engine's
by ``tests/test_batch.py`` and to ``570e692``'s by ``benchmarks/acceptance.py``.
A batch's rollouts are fixed by their place in the caller's list (never by
how the work is spread over workers), and its step is the action's
(:func:`batch_step`), so the same rollouts give the same bits whatever the
workers.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from featuregraph.geometry.errors import GeometryError

from .damper import add_segments, damper_body, obstacle_chains

__all__ = ["BATCH_WIDTH", "Recording", "BatchedDamper", "batch_step"]

#: Rollouts a space holds at once: one pymunk collision category each.
BATCH_WIDTH = 32


@dataclass
class Recording:
    """One batched rollout's steps, and what its labeller needs of it.

    Attributes
    ----------
    poses : numpy.ndarray
        ``(steps + 1, dof)``, the start first.
    speeds : numpy.ndarray
        Translational speed after each step (0 at the start).
    contact : numpy.ndarray
        Whether a contact carried force after each step (False at the start).
    escaped : numpy.ndarray
        Out of every obstacle's reach and moving away, after each step.
    at_rest : bool
        The rollout ended at rest.
    v_d, dt, rho, label_obstacles
        Its commanded velocity, step, simulation radius and obstacle rings
        (what :meth:`~.engines.PlanarEngine.label_within` and the labeller read).

    Examples
    --------
    >>> import featuregraph as fg
    >>> from featuregraph.projection.damper import sample_rollout
    >>> world = fg.load_world("point-hole")
    >>> rec = BatchedDamper(world, [sample_rollout(world, "down", 2)],
    ...                     batch_step(world, world.actions["down"])).run(3.0, 0.05, 1e-3, 3)[0]
    >>> len(rec.poses) == len(rec.speeds) == len(rec.contact), bool(rec.contact[0]), rec.at_rest
    (True, False, True)
    """

    poses: np.ndarray
    speeds: np.ndarray
    contact: np.ndarray
    escaped: np.ndarray
    at_rest: bool
    v_d: np.ndarray
    dt: float
    rho: float
    label_obstacles: list


def batch_step(world, force) -> float:
    """The step of every batched rollout of a command ``force``: the time to
    move a tenth of the body's size at its speed (the one-space default; the
    cone's directions share the nominal command's speed).

    Examples
    --------
    >>> import featuregraph as fg
    >>> world = fg.load_world("point-hole")
    >>> round(batch_step(world, world.actions["down"]), 9) > 0
    True
    """
    vd = np.asarray(force, float) / np.asarray(world.damping, float)
    speed = float(np.linalg.norm(vd[:2])) or 1e-300
    return 0.1 * world.kind.outline(world).size / speed


class _Slot:
    """One rollout in the space: its body and shapes, its obstacles' rings and
    escape box, its clock and rest counters."""

    def __init__(self, index, bit, body, shapes, v_d, box, rings):
        self.index, self.bit, self.body, self.shapes = index, bit, body, shapes
        self.v_d, self.box, self.rings = v_d, box, rings
        self.chunks = []                    # (poses, speeds, contact, escaped) arrays
        self.t, self.still_steps, self.still_since = 0.0, 0, math.nan


class BatchedDamper:
    """Rollouts of one planar world and command, :data:`BATCH_WIDTH` at a time
    in one pymunk space (see the module).

    Parameters
    ----------
    world : World
        A planar world.
    samples : list of RolloutSample
        The rollouts (their starts, obstacle offsets and commands).
    dt : float
        The step (:func:`batch_step` of the action).

    Examples
    --------
    >>> import featuregraph as fg
    >>> from featuregraph.projection.damper import sample_rollout
    >>> world = fg.load_world("point-hole")
    >>> samples = [sample_rollout(world, "down", seed) for seed in range(3)]
    >>> sim = BatchedDamper(world, samples, batch_step(world, world.actions["down"]))
    >>> recs = sim.run(3.0, rest_time=0.05, speed_tol=1e-3, min_rest_steps=3)
    >>> [r.at_rest for r in recs], bool(recs[0].contact[-1])      # each lands and rests
    ([True, True, True], True)
    """

    def __init__(self, world, samples, dt):
        import pymunk
        if world.kind.obstacle_form != "polygon":
            raise GeometryError(f"BatchedDamper moves bodies among polygons; {world.name} "
                                f"is a {world.kind.name} world")
        self.world, self.samples, self.dt = world, list(samples), float(dt)
        self._b = np.asarray(world.damping, float)
        self._outline = world.kind.outline(world)
        self.rho = self._outline.sim_radius
        self._dof = world.dof
        space = pymunk.Space()
        space.damping = 0.0                 # no velocity kept between steps
        space.iterations = 30
        space.collision_slop = world.tol.collision_slop
        self.space = space
        self._segments = {}                 # bit -> (obstacle offsets, its segments)

    def _start(self, index, bit):
        """Rollout ``index`` into the space in collision category ``bit``."""
        import pymunk
        world, outline = self.world, self._outline
        sample = self.samples[index]
        offsets = np.asarray(sample.obstacle_offsets, float)
        rings, chains, (lo, hi) = obstacle_chains(world, offsets, self.rho, outline)
        only = pymunk.ShapeFilter(categories=1 << bit, mask=1 << bit)
        self._place_segments(bit, offsets, chains, only)
        body, shape = damper_body(world, sample.start, self.dt, self.rho)
        shape.filter = only
        self.space.add(body, shape)
        slot = _Slot(index, bit, body, [shape], sample.force / self._b, (lo, hi), rings)
        slot.chunks.append((np.asarray(sample.start, float)[None, :self._dof], np.zeros(1),
                            np.zeros(1, bool), np.zeros(1, bool)))
        return slot

    def _place_segments(self, bit, offsets, chains, only):
        """Category ``bit``'s obstacle segments for a rollout of obstacle
        ``offsets``: the last rollout's where the offsets are the same, else
        made afresh at their place on the space's static body.  (Two ways of
        moving them were tried and change the physics: pymunk's
        ``unsafe_set_endpoints`` turns a segment's normal over, and segments on
        a static body per obstacle, placed by its pose, make the peg-in-hole's
        sliding peg stop a quarter more often, 45 % against 36.5 % of 2 000
        departures, where the one-body engine and these agree.)"""
        old_offsets, segments = self._segments.get(bit, (None, []))
        if old_offsets is not None and np.array_equal(old_offsets, offsets):
            return
        if segments:
            self.space.remove(*segments)
        self._segments[bit] = (offsets, add_segments(self.space, chains, self.world.friction,
                                                     only))

    def _stop(self, slot):
        self.space.remove(slot.body, *slot.shapes)

    def run(self, duration, rest_time, speed_tol, min_rest_steps):
        """Step every rollout until it rests (:func:`~.damper.trajectory`'s rule),
        escapes (out of reach and moving away, not in contact) or has run
        ``duration`` seconds; returns a :class:`Recording` per sample, in order."""
        queue = list(range(len(self.samples)))[::-1]
        free_bits = list(range(BATCH_WIDTH))[::-1]
        slots, done = [], {}
        while queue or slots:
            while queue and free_bits:
                slots.append(self._start(queue.pop(), free_bits.pop()))
            finished = self._run_until_one_ends(slots, duration, rest_time, speed_tol,
                                                min_rest_steps)
            for slot, at_rest in finished:
                self._stop(slot)
                slots.remove(slot)
                free_bits.append(slot.bit)
                done[slot.index] = self._recording(slot, at_rest)
        return [done[i] for i in range(len(self.samples))]

    def _recording(self, slot, at_rest):
        poses, speeds, contact, escaped = (np.concatenate(c) for c in zip(*slot.chunks))
        return Recording(poses, speeds, contact, escaped, bool(at_rest), slot.v_d, self.dt,
                         self.rho, slot.rings)

    def _run_until_one_ends(self, slots, duration, rest_time, speed_tol, min_rest_steps):
        """Step the space until at least one rollout ends; returns the ended
        ``(slot, at_rest)``."""
        from pymunk import batch
        fields = batch.BodyFields
        out, arb, push_buf = batch.Buffer(), batch.Buffer(), batch.Buffer()
        batch.get_space_bodies(self.space, fields.BODY_ID, out)
        every = np.frombuffer(out.int_buf(), np.uint64).copy()   # pymunk's own order
        by_id = {s.body.id: s for s in slots}
        moving = np.array([int(i) in by_id for i in every])     # (not the static body)
        ids = every[moving]
        order = [by_id[int(i)] for i in ids]
        rank = np.argsort(ids)
        sorted_ids = ids[rank]
        vd = np.array([s.v_d for s in order], float)
        # the commanded velocity as this step's force: v = (f / m) dt = v_d
        push = np.zeros((len(every), 3))             # (fx, fy, torque) per body
        mass = np.array([[s.body.mass, s.body.mass, s.body.moment] for s in order])
        push[np.flatnonzero(moving)[:, None], np.arange(vd.shape[1])[None, :]] = \
            mass[:, :vd.shape[1]] * vd / self.dt
        push_buf.set_float_buf(push.ravel())
        lo = np.array([s.box[0] for s in order])
        hi = np.array([s.box[1] for s in order])
        centre = 0.5 * (lo + hi)
        vref = speed_tol * np.linalg.norm(vd[:, :2], axis=1)
        vref[vref == 0] = speed_tol
        t = np.array([s.t for s in order])
        still_steps = np.array([s.still_steps for s in order])
        still_since = np.array([s.still_since for s in order])
        dt, dof, n = self.dt, self._dof, len(order)
        slack = rest_time - 1e-12 * max(1.0, rest_time)
        read = fields.POSITION | fields.ANGLE | fields.VELOCITY
        write = fields.FORCE | fields.TORQUE
        pair = batch.ArbiterFields.BODY_A_ID | batch.ArbiterFields.BODY_B_ID | \
            batch.ArbiterFields.CONTACT_COUNT
        columns = [1, 2, 0][:dof]                   # (x, y, angle) of (angle, x, y, vx, vy)
        poses, speeds, contacts, escapes = [], [], [], []
        space, step = self.space, self.space.step
        while True:
            batch.set_space_bodies(space, write, push_buf)
            step(dt)
            out.clear()
            batch.get_space_bodies(space, read, out)
            rec = np.frombuffer(out.float_buf()).reshape(len(every), 5)[moving]
            arb.clear()
            batch.get_space_arbiters(space, pair, arb)
            touching = np.zeros(n, bool)
            # (the space keeps a separated pair's arbiter a few steps, without contacts)
            found = np.frombuffer(arb.int_buf(), np.uint64).reshape(-1, 3)
            held = found[found[:, 2] > 0, :2].ravel()
            if len(held):
                at = np.searchsorted(sorted_ids, held).clip(0, n - 1)
                touching[rank[at[sorted_ids[at] == held]]] = True
            speed = np.sqrt(rec[:, 3] * rec[:, 3] + rec[:, 4] * rec[:, 4])
            t_prev, t = t, t + dt
            still = speed < vref
            still_steps = np.where(still, still_steps + 1, 0)
            still_since = np.where(still, np.where(np.isnan(still_since), t_prev,
                                                   still_since), math.nan)
            at_rest = ~np.isnan(still_since) & (still_steps >= min_rest_steps) & \
                (t - still_since >= slack)
            p = rec[:, 1:3]
            outside = ((p < lo) | (p > hi)).any(axis=1)
            away = ((p - centre) * vd[:, :2]).sum(axis=1) > 0
            escaped = ~touching & outside & away
            poses.append(rec[:, columns])
            speeds.append(speed)
            contacts.append(touching)
            escapes.append(escaped)
            ended = at_rest | escaped | (t >= duration)
            if ended.any():
                break
        columns_of = [np.stack(a, axis=1) for a in (poses, speeds, contacts, escapes)]
        for i, s in enumerate(order):
            s.chunks.append(tuple(c[i] for c in columns_of))
            s.t, s.still_steps, s.still_since = float(t[i]), int(still_steps[i]), \
                float(still_since[i])
        return [(order[i], bool(at_rest[i])) for i in np.flatnonzero(ended)]
