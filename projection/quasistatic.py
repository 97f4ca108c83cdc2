"""Spatial quasi-static generalized-damper rollouts (thesis §4.3.1, eq. 4.33-4.36, 4.46).

A point or sphere among fixed polyhedra moves as a generalized damper,

    v = B^-1 (F + f_contact)                                   (eq. 4.36)

with a contact force ``f_contact = sum_i (n_i lambda_i + T_i t_i)`` that keeps
every active contact from penetrating (``n_i . v >= 0`` on contact,
``lambda_i >= 0``, complementary) and obeys Coulomb friction
(``|t_i| <= mu lambda_i``, opposing the sliding velocity, eq. 4.46 for a
stable manifold: a sliding body stays on it while the force points into it).
This is the thesis's own model of motion: quasi-static, no inertia.

Each step is a small complementarity problem over the *active set* of contacts
(every obstacle feature within reach of the step, found from the exact
point-to-triangle distances of :mod:`featuregraph.geometry.mesh3d`), solved by
projected Gauss-Seidel on the contact forces with the previous step's forces as
a warm start (the same model pymunk solves in the plane).  The constraints are
*speculative*: a feature ``gap`` away may be approached by at most
``(gap - rest_gap) / dt`` per second, so nothing tunnels whatever the step and
a body pressed onto a face rests ``rest_gap`` above it (which keeps the contact
normal of a point robot defined).  Far from every obstacle the body flies
straight (the damper's free motion is exact) in one long step.

Why not python-fcl for the distances: its sphere-convex distance was off by
4.5e-5 m in aligned configurations and its signed distance aborted the process
once on these worlds; the exact vectorised distances here are also faster for
the few dozen triangles of a bundled world (python-fcl stays the tests'
independent check).
"""

from __future__ import annotations

import numpy as np

from featuregraph.geometry.errors import GeometryError
from featuregraph.geometry.mesh3d import closest_on_triangles
from featuregraph.geometry.spatial import spatial_features
from featuregraph.geometry.tolerances import RELATIVE_POINT_RADIUS

from .jit import compiled
from .nearest import _near, _nearest_per_feature
from .pgs import _pgs

__all__ = ["QuasiStaticSimulation", "REST_GAP", "PGS_ITERATIONS", "STEP_FRACTION",
           "CANDIDATE_REACH"]

#: Gap (fraction of the world's scale) at which a body pressed onto a contact rests.
REST_GAP = 1e-6

#: Step length in contact, as a fraction of the radius (the speculative contacts
#: keep it from tunnelling; the fraction bounds the error of linearising a
#: curved contact and the resolution of the labels).
STEP_FRACTION = 0.25

#: The candidate triangles of the contact search are those within this many
#: reaches beyond the reach, kept while the body moves less than that.
CANDIDATE_REACH = 4.0

#: Cap on projected Gauss-Seidel sweeps per step.
PGS_ITERATIONS = 200


@compiled
def _contact_step(x, A, B, C, tri_normal, lo, hi, cand, r, band, touch, feature_ids,
                  v_d, w, rest_gap, dt, warm_ids, warm_n, warm_t, mu, stop, iterations):
    """One step's contact search and solve in one compiled call: the boxes of
    the candidate triangles within reach, the near features
    (:func:`~.nearest.near_features`), their warm start from the last step's
    forces by feature number, and projected Gauss-Seidel (:func:`~.pgs._pgs`).
    The same operations in the same order as those functions called one by one
    from Python, so the same numbers, without 20 us of calls a step.

    Returns the velocity, the features (ascending), their gaps, and the normal
    and friction forces."""
    reach = r + band
    sel = np.empty(cand.shape[0], np.int64)
    m = 0
    for j in range(cand.shape[0]):
        t = cand[j]
        if lo[t, 0] <= x[0] + reach and lo[t, 1] <= x[1] + reach and \
                lo[t, 2] <= x[2] + reach and hi[t, 0] >= x[0] - reach and \
                hi[t, 1] >= x[1] - reach and hi[t, 2] >= x[2] - reach:
            sel[m] = t
            m += 1
    tris, region, gap, normal, gmin = _near(x, A, B, C, tri_normal, sel[:m], r, band, touch)
    found, gaps, normals = _nearest_per_feature(tris, region, gap, normal, feature_ids)
    k = found.shape[0]
    if k == 0:
        return v_d.copy(), found, gaps, np.zeros(0), np.zeros((0, 3))
    approach = (gaps - rest_gap) / dt
    wn = np.zeros(k)
    wt = np.zeros((k, 3))
    for i in range(k):
        for j in range(warm_ids.shape[0]):
            if warm_ids[j] == found[i]:
                wn[i] = warm_n[j]
                wt[i, 0], wt[i, 1], wt[i, 2] = warm_t[j, 0], warm_t[j, 1], warm_t[j, 2]
                break
    v, ln, lt = _pgs(v_d, w, normals, approach, wn, wt, mu, stop, iterations)
    return v, found, gaps, ln, lt


class QuasiStaticSimulation:
    """A spatial generalized-damper point or sphere among the world's obstacles.

    Parameters
    ----------
    world : World
        A 3-D world.
    sample : RolloutSample
        Start, per-obstacle translations (``obstacle_sigma`` is x, y, z in 3-D)
        and the commanded force.
    dt : float, optional
        Contact step (seconds); default: the time to move ``STEP_FRACTION`` of
        the radius (for a point robot, of ``RELATIVE_POINT_RADIUS`` times the scale) at the
        commanded speed.
    features : SpatialFeatures, optional
        The world's nominal features (computed when not given; share them
        between rollouts).
    fixed_step : bool
        Always step ``dt`` (a simulated sensor samples at its rate), never the
        long free-flight step.

    Examples
    --------
    >>> import featuregraph as fg
    >>> from featuregraph.projection.damper import nominal_sample, run_simulation
    >>> world = fg.load_world("guarded-corner")
    >>> out = run_simulation(QuasiStaticSimulation(world, nominal_sample(world, "down")), 3.0)
    >>> out["stuck"], round(float(out["poses"][-1][2]), 4)      # resting on the table
    (True, 0.005)
    """

    def __init__(self, world, sample, dt=None, features=None, fixed_step=False):
        if world.kind.obstacle_form != "polyhedron" or world.kind.body_solid:
            raise GeometryError(f"QuasiStaticSimulation moves a point or sphere among "
                                f"polyhedra; {world.name} is a {world.kind.name} world "
                                "(engine_for(world) runs it)")
        self.world, self.sample = world, sample
        feats = features if features is not None else spatial_features(world)
        self.feats = feats
        self.r = float(world.moving.radius)
        self.b = np.asarray(world.damping, float)[:3]
        self.w = 1.0 / self.b
        self.set_force(sample.force)
        size = self.r if self.r > 0 else RELATIVE_POINT_RADIUS * world.scale
        self.step_length = STEP_FRACTION * size
        self.dt = float(dt) if dt is not None else \
            (self.step_length / self.speed if self.speed > 0 else 1.0)
        self.rest_gap = REST_GAP * world.scale
        self.mu = float(world.friction)
        self.label_obstacles = np.asarray(sample.obstacle_offsets, float)
        off = self.label_obstacles[feats.tri_obstacle]
        self.A, self.B, self.C = feats.tri_A + off, feats.tri_B + off, feats.tri_C + off
        nrm = np.cross(self.B - self.A, self.C - self.A)
        self.tri_normal = nrm / np.linalg.norm(nrm, axis=1)[:, None]
        self.lo = np.minimum(np.minimum(self.A, self.B), self.C)
        self.hi = np.maximum(np.maximum(self.A, self.B), self.C)
        margin = self.r + 2 * self.step_length
        self.bounds = (self.lo.min(0) - margin, self.hi.max(0) + margin)
        self.x = np.asarray(sample.start, float)[:3].copy()
        self.v = np.zeros(3)
        self.fixed_step = bool(fixed_step)
        self._near = None                   # (reach, where, slack, candidate triangles)
        self._feature_ids = feats.feature_table()[0]
        # the last step's contacts (feature numbers, gaps, normal forces)
        self._found, self._gaps, self._ln = np.zeros(0, np.int64), np.zeros(0), np.zeros(0)
        # the forces of the last step that had contacts: the next one's warm start
        self._warm = (np.zeros(0, np.int64), np.zeros(0), np.zeros((0, 3)))

    def set_force(self, force):
        """Command a force (at the start, and from now on for a new action)."""
        self.force = np.asarray(force, float)[:3].copy()
        self.v_d = self.force * self.w
        self.speed = float(np.linalg.norm(self.v_d))
        self._stop = 1e-12 * (float(np.linalg.norm(self.force)) + 1e-300)

    # ------------------------------------------------------------------ state
    def pose(self) -> np.ndarray:
        """The centre's position (x, y, z)."""
        return self.x.copy()

    def velocity(self) -> np.ndarray:
        return self.v.copy()

    def contact_force(self) -> np.ndarray:
        """Contact force of the last step: ``B v - F`` (eq. 4.36)."""
        return self.b * self.v - self.force

    def in_contact(self) -> bool:
        """Whether a contact of the last step carries force or is within 10 rest gaps."""
        if not len(self._found):             # (most steps: in free flight)
            return False
        return bool(np.any((self._gaps < 10 * self.rest_gap) | (self._ln > 0)))

    def escaped(self) -> bool:
        """Beyond every obstacle on some axis and moving further out on it."""
        lo, hi = self.bounds
        out = ((self.x > hi) & (self.v_d >= 0)) | ((self.x < lo) & (self.v_d <= 0))
        return bool(np.any(out))

    # ------------------------------------------------------------------ geometry
    def _candidates(self, reach):
        """Triangles whose boxes come within ``reach`` of the body: those within
        ``reach + CANDIDATE_REACH * reach`` of where the list was made, kept
        while the body stays within ``CANDIDATE_REACH * reach`` of there (the
        same triangles, in the same order, as a search of all of them)."""
        x = self.x
        near = self._near
        if near is None or near[0] != reach or max(abs(a - b) for a, b in
                                                  zip(x.tolist(), near[1])) > near[2]:
            slack = CANDIDATE_REACH * reach
            wide = reach + slack
            cand = np.flatnonzero(np.all((self.lo <= x + wide) & (self.hi >= x - wide), axis=1))
            near = self._near = (reach, x.tolist(), slack, cand)
        return near[3]

    # ------------------------------------------------------------------ motion
    def step(self):
        """Advance one step; returns the time it took (seconds).

        Within reach of an obstacle the step is ``dt``: its contacts solved by
        :func:`_contact_step`; in open space the body flies straight to within
        reach of the nearest triangle in one step.
        """
        band = 2.0 * self.step_length + 10 * self.rest_gap
        cand = self._candidates(self.r + band)
        v, found, gaps, ln, lt = _contact_step(
            self.x, self.A, self.B, self.C, self.tri_normal, self.lo, self.hi, cand, self.r,
            band, self.world.tol.length, self._feature_ids, self.v_d, self.w, self.rest_gap,
            self.dt, *self._warm, self.mu, self._stop, PGS_ITERATIONS)
        dt = self.dt
        if len(found) == 0 and self.speed > 0 and not self.fixed_step:
            # the nearest of all triangles (those outside the box may be nearer
            # than the boxed ones)
            gmin = float(np.min(closest_on_triangles(self.x[None], self.A, self.B,
                                                     self.C)[0])) - self.r
            free = gmin - band
            if free > self.step_length:
                dt = free / self.speed
        self._found, self._gaps, self._ln = found, gaps, ln
        if len(found):
            self._warm = (found, ln, lt)
        self.v = v
        self.x = self.x + self.v * dt
        return dt
