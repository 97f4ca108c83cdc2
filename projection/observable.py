"""The simulated truth as a sensor sees it: which contacts push, whether the body moves.

A simulator knows more than any sensor: a contact touching with no load, a body
creeping at a hundredth of a millimetre a second.  Labelled by the simulator's
bare state, such samples ask the observer for what no measurement shows (thesis
§8.1: a constraint shows in the position *and* the force; §9.1.1: a velocity
below its noise is rest).  So the truth of a simulated trace is labelled by what
is observable, with the observer's own noise levels (the conditioned signals of
:meth:`featuregraph.runtime.signals.Conditioner.noise`), the same for every
physics engine:

* a touching contact is *in force* when its push, decomposed from the contact
  force as the observer decomposes the measured force (least squares on the
  contact set's cotangents, in units of the force noise along each), is
  positive; the weakest contact without one is dropped and the rest decomposed
  again.  A contact touching without net load (a body resting in a clearance,
  a flush edge whose load its neighbour carries) is not a contact to any sensor;
* the body is *moving* when its velocity, in units of the velocity noise, is at
  least :data:`~featuregraph.geometry.observability.MOTION_SIGMAS` from rest.

Measured on the bundled worlds (issue 16): the motion rule is what the
observer's models see sample by sample - the uniform moving model never wins
below about three sigmas, however long the creep - and it lifted the guarded
corner from 73 % to 99 % and the peg from 59 % to 71 % (MuJoCo: 72 % to 86 %).
A push rule of three force sigmas per sample was tried and is wrong: the
observer integrates a weak push over the whole slide (a disk sliding down a
maze wall under the cone's 0-1.7-sigma side push is seen), and a7 fell from
84 % to 52 %; 1.5 sigmas changed nothing against zero.
"""

from __future__ import annotations

import math

import numpy as np

from featuregraph.geometry.observability import MOTION_SIGMAS
from featuregraph.geometry.tolerances import RELATIVE_ROUNDING
from featuregraph.runtime.signals import Conditioner

__all__ = ["ObservableTruth"]


class ObservableTruth:
    """What of a simulated state the observer can see.

    Parameters
    ----------
    world : World
    manifolds : list of Manifold
        The nominal C-space's manifolds (their contacts give each key's constraint).

    Examples
    --------
    >>> import numpy as np, featuregraph as fg
    >>> world = fg.load_world("point-hole")
    >>> truth = ObservableTruth(world, fg.compute_cspace(world).manifolds)
    >>> top = np.array([0.02, 0.0])                             # on the block's top
    >>> sorted(truth.in_force({"E0.0.2"}, top, np.array([0.0, 1.0])))     # pressed
    ['E0.0.2']
    >>> sorted(truth.in_force({"E0.0.2"}, top, np.zeros(2)))              # resting on it
    []
    >>> truth.moving(np.zeros(2)), truth.moving(np.array([0.01, 0.0]))
    (False, True)
    """

    def __init__(self, world, manifolds):
        self.world = world
        dof = len(world.start_pose)
        rate = float(world.sensor["rate_hz"])
        psig = np.broadcast_to(np.asarray(world.sensor["position_sigma"], float), (dof,))
        fsig = np.broadcast_to(np.asarray(world.sensor["force_sigma"], float), (dof,))
        cond = Conditioner(rate, dof, float(np.max(fsig)))
        noise = cond.noise(psig, fsig)
        self.force_sigma = np.asarray(noise["force"], float)
        self.velocity_sigma = np.asarray(noise["velocity"], float)
        self.contacts = {c.key: c for m in manifolds for p in m.pieces for c in p.contacts}
        self._constraints = {}
        self._flat_sets = {}

    def vibration_sigmas(self, keys, default) -> float:
        """The loudest texture among the obstacles of ``keys`` (the world's
        ``texture.vibration_sigmas``; ``default`` where an obstacle has none)."""
        return self.world.loudest_texture(
            [self.contacts[k].obstacle for k in keys if k in self.contacts], default)

    def moving(self, velocity) -> bool:
        """Whether the velocity is :data:`MOTION_SIGMAS` of its noise from rest."""
        v = np.asarray(velocity, float) / self.velocity_sigma
        return math.sqrt(float(v @ v)) >= MOTION_SIGMAS          # numpy's norm, as it does it

    def _cotangent(self, key, pose):
        """The contact's normal at ``pose`` (a flat one's computed once)."""
        con, fixed = self._constraints.get(key, (None, None))
        if con is None:
            con = self.world.kind.constraint(self.world, self.contacts[key])
            if con.flat:
                fixed = np.asarray(con.cotangent(np.asarray(pose, float)), float).ravel()
            self._constraints[key] = (con, fixed)
        return fixed if fixed is not None else np.asarray(con.cotangent(pose), float).ravel()

    def pushes(self, keys, pose, force):
        """Each contact's push in force-noise units along it (the observer's
        decomposition), as ``{key: push}``; keys the nominal C-space lacks are left out."""
        keys = sorted(k for k in keys if k in self.contacts)
        if not keys:
            return {}
        fs = np.asarray(force, float) / self.force_sigma
        if len(keys) == 1:                 # one normal: the projection on it, in closed form
            n = self._cotangent(keys[0], pose) / self.force_sigma
            nn = float(n @ n)
            return {keys[0]: float(n @ fs) / nn * math.sqrt(nn) if nn > 0 else 0.0}
        Ns, scale = self._normals(tuple(keys), pose)
        lam = np.linalg.lstsq(Ns, fs, rcond=None)[0] * scale
        return dict(zip(keys, lam.tolist()))

    def _normals(self, keys, pose):
        """The contacts' normals in force-noise units (columns) and their
        lengths; a set of flat contacts' once."""
        hit = self._flat_sets.get(keys)
        if hit is not None:
            return hit
        Ns = np.array([self._cotangent(k, pose) for k in keys]).T / self.force_sigma[:, None]
        out = Ns, np.linalg.norm(Ns, axis=0)
        if all(self._constraints[k][1] is not None for k in keys):
            self._flat_sets[keys] = out
        return out

    def in_force(self, keys, pose, force) -> set:
        """The contacts of ``keys`` that push (keys the nominal C-space lacks are
        kept: nothing to judge them by)."""
        kept = set(keys)
        if not kept:
            return kept
        # a push at the decomposition's rounding is none
        fs = np.asarray(force, float) / self.force_sigma
        floor = RELATIVE_ROUNDING * math.sqrt(float(fs @ fs))
        while True:
            push = self.pushes(kept, pose, force)
            if not push:
                return kept
            weakest = min(push, key=lambda k: (push[k], k))
            if push[weakest] > floor:
                return kept
            kept.discard(weakest)
