"""A second physics engine for evaluation: MuJoCo (the extra ``featuregraph[mujoco]``).

:class:`MujocoEngine` builds a MuJoCo model of one sampled world (the start,
the obstacles moved by their sampled pose errors, the command in the cone)
and steps it at the sensor's rate; :func:`~.sensing.simulate_trace` drives it
exactly as it drives the native engines, so the sensor (its spring-damper
response, vibration and noise) and the labelling are shared, while the motion
and the contact forces are MuJoCo's own.

The model:

- the body is on one slide joint per translational axis, with the
  controller's damping on the joints (``v = B^-1 (F + f_c)``, eq. 4.14, with a
  small mass: a time constant of :data:`LAG_PERIODS` sensor periods) and a
  motor per joint applying the commanded force; no gravity; a disk or sphere
  is a sphere, a planar point a sphere of its simulation radius (the kind's
  outline) among obstacles shrunk by that radius, as in the native planar
  engine (a spatial point: a sphere of a quarter of the position sigma,
  unshrunk);
- obstacles are convex pieces, because MuJoCo collides convex hulls: a planar
  polygon (holes included) is cut into triangles (shapely's constrained
  Delaunay triangulation), each extruded into a prism; a polyhedron is one
  convex mesh when it is convex, else one thin slab per face;
- Coulomb friction (elliptic cones, :data:`IMPRATIO`) with the world's
  coefficient; contacts are stiff (the push of the largest command sinks the
  body :data:`SINK_SIGMAS` position sigmas; MuJoCo's units: :class:`_Params`)
  and overdamped (:data:`CONTACT_DAMPING_RATIO`), with a margin of a quarter of
  the position sigma on each geom so that a resting contact stays active (the
  body rests half a sigma off the surface); while sliding, MuJoCo's push
  chatters at about 100 Hz by some 20 % (a sensor sees it as vibration);
- the contact force on the body is averaged over the substeps of each sensor
  sample (a sensor integrates MuJoCo's contact chatter over its period); the
  body is in contact when a contact's normal push, averaged over the sample,
  exceeds :data:`IN_FORCE_SIGMAS` sensor sigmas, and the true contact set is the
  world's features near the MuJoCo pose on the obstacles MuJoCo reports in
  force.

A polygon body (translating or turning) is its triangles, each a prism, in one
MuJoCo body; a turning one adds a hinge about z after the two slides (so a
body point v sits at R(theta) v + (x, y), the world's pose convention), with
the angular damping and a motor for the commanded torque; the generalized
contact force adds each contact's moment about the reference point.
"""

from __future__ import annotations

import math

import numpy as np

from featuregraph.geometry.errors import InputError, Problem


__all__ = ["MujocoEngine", "MujocoSimulation", "model_xml", "LAG_PERIODS",
           "IN_FORCE_SIGMAS", "MIN_SUBSTEPS", "IMPRATIO", "CONTACT_DAMPING_RATIO", "available"]

#: The damper's lag (mass / damping) in sensor periods.
LAG_PERIODS = 2.0
#: A contact is in force above this many sensor force sigmas of normal push,
#: averaged over a sensor period.  0: any push, as the native engines label
#: (a wall slid along under a light push is still touched, and the observer sees
#: it in the position; "in force only above a few sigma" is a labelling choice
#: to make in both engines alike, issue 16 part 2).
IN_FORCE_SIGMAS = 0.0
#: MuJoCo's frictional-to-normal impedance ratio: with elliptic cones, a high
#: ratio makes static friction hold (measured on a flat contact under 0.25 of
#: its friction limit: creep 1.3 mm/s at MuJoCo's default 1, 0.018 mm/s at 100).
IMPRATIO = 100.0
#: The contacts' damping ratio (on the body's mass).  Overdamped: at 1 a
#: turning polygon resting on two corners rocks and walks down a slope
#: (measured: triangle-block's triangle 2 mm off the native engine's rest after
#: 3 s, still moving; at 3 it rests within 0.01 mm of it).
CONTACT_DAMPING_RATIO = 3.0
#: A contact's constant impedance (MuJoCo's ``solimp``).
IMPEDANCE = 0.95
#: The largest command sinks a contact this many position sigmas.
SINK_SIGMAS = 0.25
#: Substeps are at most this fraction of the contact's natural period.
STEP_FRACTION = 0.2
#: A sensor sample is at least this many substeps.  MuJoCo's contact chatters
#: in a limit cycle of about 3.4 substeps while a light push slides it along a
#: wall (measured on the maze's a7: 70 % of the substeps carry no force, at any
#: substep length), so with 4 substeps whole samples had no contact and the
#: truth flickered between the wall and free space (the sample-averaged push
#: varied by 80 % of its mean, and a7 scored 59 %); 16 substeps hold about
#: five cycles a sample (the push varies by 21 %; a7 91 %, as natively).
MIN_SUBSTEPS = 16


def available() -> bool:
    """Whether the ``mujoco`` package imports.

    Examples
    --------
    >>> isinstance(available(), bool)
    True
    """
    try:
        import mujoco  # noqa: F401
    except ImportError:
        return False
    return True


def _need_mujoco():
    if not available():
        raise InputError([Problem("--engine", "(argument)", "mujoco: the mujoco package is "
                                  "not installed (pip install 'featuregraph[mujoco]')")])


def _supported(world, native):
    """Every native engine that says it has a MuJoCo model
    (:data:`~.engines.ENGINES`' ``mujoco_model``); an engine added later must
    say how."""
    if not getattr(native, "mujoco_model", False):
        raise InputError([Problem(world.source, "moving", f"--engine mujoco has no model of "
                                  f"a {world.kind.name} body yet")])


def _fmt(values):
    return " ".join(repr(float(v)) for v in np.ravel(values))


def _prism(tri, height):
    return np.vstack([np.column_stack([tri, np.full(3, -height)]),
                      np.column_stack([tri, np.full(3, height)])])


def _planar_pieces(rings_per_obstacle, shrink, height):
    """Convex vertex sets of the planar obstacles: triangles of each (shrunk)
    polygon as prisms, with the obstacle index of each."""
    import shapely
    pieces = []
    for i, rings in enumerate(rings_per_obstacle):
        poly = shapely.Polygon(rings[0], rings[1:])
        if shrink > 0:
            poly = poly.buffer(-shrink, join_style="mitre")
        for tri in shapely.get_parts(shapely.constrained_delaunay_triangles(poly)):
            pts = np.asarray(tri.exterior.coords)[:3]
            pieces.append((i, _prism(pts, height)))
    return pieces


def _spatial_pieces(world, offsets, thickness, feats=None):
    """Convex vertex sets of the polyhedra (moved by their offsets): a convex
    obstacle whole, else one slab per face (its triangle and a copy
    ``thickness`` inside)."""
    import trimesh

    from featuregraph.geometry.spatial import spatial_features
    feats = spatial_features(world) if feats is None else feats
    pieces = []
    for i in range(len(world.obstacles)):
        sel = np.nonzero(feats.tri_obstacle == i)[0]
        tris = np.stack([feats.tri_A[sel], feats.tri_B[sel], feats.tri_C[sel]], axis=1) + \
            np.asarray(offsets[i], float)[:3]
        mesh = trimesh.Trimesh(tris.reshape(-1, 3), np.arange(len(sel) * 3).reshape(-1, 3),
                               process=True)
        if mesh.is_convex:
            pieces.append((i, np.asarray(mesh.vertices)))
            continue
        normals = np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0])
        normals /= np.linalg.norm(normals, axis=1)[:, None]
        for tri, n in zip(tris, normals):
            pieces.append((i, np.vstack([tri, tri - thickness * n])))
    return pieces


def _body_pieces(world):
    """The body's convex pieces in its frame, as vertex sets: a polygon's
    triangles as prisms, a convex polyhedron whole (None for a round body)."""
    if world.kind.body_solid:
        return [np.asarray(world.moving.vertices, float)]
    tris = _body_triangles(world)
    return None if tris is None else [_prism(tri, 0.5 * world.scale) for tri in tris]


def _body_triangles(world):
    """A polygon body cut into triangles (its frame; None for a round body)."""
    outline = world.kind.outline(world) if world.kind.obstacle_form == "polygon" else None
    if outline is None or outline.vertices is None:
        return None
    import shapely
    poly = shapely.Polygon(np.asarray(outline.vertices, float))
    return [np.asarray(t.exterior.coords)[:3]
            for t in shapely.get_parts(shapely.constrained_delaunay_triangles(poly))]


class _Params:
    """The numbers of one model: mass, contact stiffness and damping, substep.

    MuJoCo's direct ``solref`` ``(-k, -b)`` is a reference acceleration per
    metre and per m/s; with a constant impedance ``d`` (``solimp``) the force
    a contact pushes with is ``m_eff d / (1 - d)`` times it.  So the stiffness
    ``K`` wanted in N/m (the push of the largest command sinks the body
    :data:`SINK_SIGMAS` position sigmas) is ``k = K (1 - d) / (m d)``, and the
    contact's natural frequency ``sqrt(K / m)`` sets the substep.
    """

    def __init__(self, world, period):
        ntr = world.kind.translation_dims
        b = np.asarray(world.damping, float)
        self.mass = float(b[:ntr].max()) * LAG_PERIODS * period
        self.inertia = float(b[ntr]) * LAG_PERIODS * period if world.kind.dof > ntr else \
            self.mass * 1e-6
        psig = float(np.min(np.atleast_1d(world.sensor["position_sigma"])))
        fmax = max(float(np.linalg.norm(world.kind.translation(f))) for f in
                   world.actions.values()) or 1.0
        gain = IMPEDANCE / (1.0 - IMPEDANCE)
        self.stiffness = 1.25 * fmax / (SINK_SIGMAS * psig)                  # N/m
        omega = math.sqrt(self.stiffness / self.mass)
        self.solref = (f"{-self.stiffness / (self.mass * gain)!r} "
                       f"{-2.0 * CONTACT_DAMPING_RATIO * omega / gain!r}")
        self.solimp = f"{IMPEDANCE!r} {IMPEDANCE!r} 0.001 0.5 2"
        self.substeps = max(MIN_SUBSTEPS, int(math.ceil(period * omega / (2 * math.pi * STEP_FRACTION))))
        self.h = period / self.substeps
        self.margin = 0.25 * psig
        self.in_force = IN_FORCE_SIGMAS * float(np.max(np.atleast_1d(
            world.sensor["force_sigma"])[:world.kind.translation_dims]))


def model_xml(world, sample, period, rings=None, features=None) -> tuple:
    """The MuJoCo XML of one sampled world, its parameters and the obstacle of
    each geom (``(xml, params, geom_obstacles)``).

    Examples
    --------
    >>> import featuregraph as fg
    >>> from featuregraph.projection.damper import nominal_sample
    >>> world = fg.load_world("point-hole")
    >>> xml, params, owners = model_xml(world, nominal_sample(world, "down"), 1e-3,
    ...                                 rings=[[r for r in ob.rings] for ob in world.obstacles])
    >>> xml.count("<joint"), params.substeps > 1, set(owners)
    (2, True, {0})
    """
    p = _Params(world, period)
    ntr = world.kind.translation_dims
    outline_r = float(world.moving.radius)
    if world.kind.obstacle_form == "polygon":
        rho = world.kind.outline(world).sim_radius       # a point's radius (else 0)
        pieces = _planar_pieces(rings, rho, world.scale)
    else:
        rho = p.margin if outline_r == 0 else 0.0
        pieces = _spatial_pieces(world, sample.obstacle_offsets, 0.05 * world.scale, features)
    radius = outline_r or rho
    start = np.zeros(3)
    start[:ntr] = np.asarray(sample.start, float)[:ntr]
    body = _body_pieces(world)
    friction = float(world.friction)
    solref = f'{p.solref}" solimp="{p.solimp}'     # both attributes, quoted by the caller
    assets, geoms, owners = [], [], []
    for k, (i, verts) in enumerate(pieces):
        assets.append(f'<mesh name="m{k}" vertex="{_fmt(verts)}"/>')
        geoms.append(f'<geom type="mesh" mesh="m{k}" friction="{friction!r} 0 0" '
                     f'solref="{solref}" margin="{p.margin!r}" contype="1" conaffinity="1"/>')
        owners.append(i)
    axes = ("1 0 0", "0 1 0", "0 0 1")[:ntr]
    b = np.asarray(world.damping, float)
    joints = "".join(f'<joint name="q{j}" type="slide" axis="{axes[j]}" damping="{float(b[j])!r}"/>'
                     for j in range(ntr))
    if world.kind.dof > ntr:                  # the turn about z, after the translation
        joints += f'<joint name="q{ntr}" type="hinge" axis="0 0 1" damping="{float(b[ntr])!r}"/>'
    motors = "".join(f'<motor joint="q{j}" gear="1"/>' for j in range(world.kind.dof))
    contact = f'friction="{friction!r} 0 0" solref="{solref}" margin="{p.margin!r}"'
    if body is None:
        tip = f'<geom name="tip0" type="sphere" size="{radius!r}" {contact}/>'
    else:
        for k, piece in enumerate(body):
            assets.append(f'<mesh name="b{k}" vertex="{_fmt(piece)}"/>')
        tip = "".join(f'<geom name="tip{k}" type="mesh" mesh="b{k}" {contact}/>'
                      for k in range(len(body)))
    inertial = (f'<inertial pos="0 0 0" mass="{p.mass!r}" '
                f'diaginertia="{p.inertia!r} {p.inertia!r} {p.inertia!r}"/>')
    xml = (f'<mujoco><compiler inertiafromgeom="false"/><option timestep="{p.h!r}" '
           f'gravity="0 0 0" integrator="implicitfast" impratio="{IMPRATIO!r}" '
           f'cone="elliptic"/><asset>{"".join(assets)}</asset><worldbody>'
           f'{"".join(geoms)}<body name="body" pos="{_fmt(start)}">{inertial}{joints}{tip}'
           f'</body></worldbody><actuator>{motors}</actuator></mujoco>')
    return xml, p, owners


class MujocoSimulation:
    """One sampled world in MuJoCo, stepped one sensor period at a time (the
    interface of the native engines' simulations).

    Examples
    --------
    >>> import featuregraph as fg
    >>> from featuregraph.projection.damper import nominal_sample
    >>> world = fg.load_world("point-hole")
    >>> from featuregraph.projection.engines import engine_for
    >>> sim = MujocoSimulation(world, nominal_sample(world, "down"), 1e-3, engine_for(world))
    >>> for _ in range(300):
    ...     _ = sim.step()
    >>> bool(sim.pose()[1] < 0.02), sim.velocity().shape
    (True, (2,))
    """

    def __init__(self, world, sample, dt, engine):
        import mujoco
        _supported(world, engine)
        self.world, self.sample, self.dt = world, sample, float(dt)
        native = engine.simulation(world, sample, None, dt=self.dt)
        self.label_obstacles = native.label_obstacles
        self.rho = float(getattr(native, "rho", 0.0))
        rings = native.label_obstacles if world.kind.obstacle_form == "polygon" else None
        feats = engine.obstacle_features(native)
        xml, self.params, self.owners = model_xml(world, sample, self.dt, rings, feats)
        self.model = mujoco.MjModel.from_xml_string(xml)
        self.data = mujoco.MjData(self.model)
        self._mj = mujoco
        self.ntr = world.kind.translation_dims
        self.dof = world.kind.dof
        start = np.asarray(sample.start, float)
        self.origin = np.zeros(self.dof)
        self.origin[:self.ntr] = start[:self.ntr]
        self.data.qpos[self.ntr:self.dof] = start[self.ntr:self.dof]   # the start angle
        self.tips = {self.model.geom(k).id for k in range(self.model.ngeom)
                     if (self.model.geom(k).name or "").startswith("tip")}
        self._f6 = np.zeros(6)
        self.set_force(sample.force)
        self.force_avg = np.zeros(self.dof)
        self.touched = set()

    def set_force(self, force):
        """Command another generalized force from now on (a new action)."""
        self.force = np.asarray(force, float)[:self.dof].copy()
        self.v_d = self.force / np.asarray(self.world.damping, float)[:self.dof]
        self.data.ctrl[:] = self.force

    def _contact_forces(self):
        """Per contact on the body: its obstacle, the generalized force on the
        body (a turning body adds the moment about its reference point) and the
        normal push, in floats (this runs on every substep: numpy's
        products and sums, in its order, on lists)."""
        out = []
        d = self.data
        n = d.ncon
        if n == 0:                            # (most substeps in free flight)
            return out
        con, tips, f6, ntr = d.contact, self.tips, self._f6, self.ntr
        g1, g2 = con.geom1.tolist(), con.geom2.tolist()
        frames = pos = ref = None
        for i in range(n):
            a, b = g1[i], g2[i]
            mine = b in tips
            if not mine and a not in tips:
                continue
            if frames is None:
                frames = con.frame.tolist()     # every contact's frame (rows: normal first)
                pos = con.pos.tolist()
                if self.dof > ntr:
                    ref = self.pose()[:2].tolist()
            self._mj.mj_contactForce(self.model, d, i, f6)
            x, y, z, *_ = f6.tolist()
            r = frames[i]
            s = 1.0 if mine else -1.0
            f = [(r[0] * x + r[3] * y + r[6] * z) * s, (r[1] * x + r[4] * y + r[7] * z) * s,
                 (r[2] * x + r[5] * y + r[8] * z) * s]
            g = f[:ntr]
            if ref is not None:
                p0, p1, _ = pos[i]
                g.append((p0 - ref[0]) * f[1] - (p1 - ref[1]) * f[0])
            out.append((self.owners[a if mine else b], g, x))
        return out

    def step(self, n=1):
        """Advance ``n`` sensor periods; returns the time taken."""
        mj_step, model, data = self._mj.mj_step, self.model, self.data
        k = self.params.substeps
        for _ in range(n):
            total = [0.0] * self.dof
            push = {}
            for _ in range(k):
                mj_step(model, data)
                for owner, f, normal in self._contact_forces():
                    total = [t + v for t, v in zip(total, f)]
                    push[owner] = push.get(owner, 0.0) + normal
            self.force_avg = np.array(total) / k
            self.touched = {o for o, v in push.items() if v / k > max(self.params.in_force, 0.0)}
        return n * self.dt

    def pose(self) -> np.ndarray:
        pose = self.origin + self.data.qpos[:self.dof]
        pose[self.ntr:] = self.data.qpos[self.ntr:self.dof]
        return pose

    def velocity(self) -> np.ndarray:
        return self.data.qvel[:self.dof].copy()

    def contact_force(self) -> np.ndarray:
        """The contact force on the body, averaged over the last sensor period."""
        return self.force_avg.copy()

    def in_contact(self) -> bool:
        """Whether a contact pushed more than :data:`IN_FORCE_SIGMAS` sensor sigmas."""
        return bool(self.touched)

    def escaped(self) -> bool:
        return False


class MujocoEngine:
    """MuJoCo's motion with the native engine's labeller (its tolerance widened
    by MuJoCo's contact compliance and margin), keeping only the features of
    obstacles MuJoCo has in force.

    Examples
    --------
    >>> MujocoEngine.name
    'mujoco'
    """

    name = "mujoco"
    #: MuJoCo runs the evaluation's trials, one at a time
    batch_width = 1

    def __init__(self, world, native):
        _need_mujoco()
        _supported(world, native)
        self.native = native

    def labeller(self, world, manifolds, tol):
        return _ForceFilteredLabeller(self.native.labeller(world, manifolds, tol), manifolds)

    def simulation(self, world, sample, labeller=None, dt=None, fixed_step=False):
        sim = MujocoSimulation(world, sample, dt if dt is not None else
                               1.0 / float(world.sensor["rate_hz"]), self.native)
        if labeller is not None:
            labeller.sim = sim
        return sim

    def label_within(self, labeller, sim, tol, steps=1):
        p = sim.params
        labeller.inner.tol = max(tol, 4.0 * p.margin)
        if hasattr(labeller.inner, "gap_tol"):
            labeller.inner.gap_tol = labeller.inner.tol
        if hasattr(labeller.inner, "vertex_tol"):
            labeller.inner.vertex_tol = 1.05 * sim.rho if sim.rho > 0 else None


class _ForceFilteredLabeller:
    """The native labeller's contact keys at a MuJoCo pose, kept where MuJoCo has
    that key's obstacle in force."""

    def __init__(self, inner, manifolds):
        self.inner = inner
        self.sim = None
        # the labeller names the exact pieces' contacts (a smooth stratum's own
        # contacts are its surfaces', which it never touches by name)
        self.obstacle_of = {c.key: c.obstacle for m in manifolds
                            for p in (m, *m.pieces) for c in p.contacts}

    def touching(self, obstacles, pose):
        keys = self.inner.touching(obstacles, pose)
        if self.sim is None:
            return keys
        return {k for k in keys if self.obstacle_of.get(k) in self.sim.touched}

    def touching_many(self, obstacles, poses, states=None):
        """:meth:`touching` at each of ``poses``, with the obstacles MuJoCo had in
        force at each (``states``, :meth:`state` at the time; default now)."""
        found = self.inner.touching_many(obstacles, poses)
        if states is None:
            states = [self.state()] * len(found)
        return [keys if held is None else {k for k in keys if self.obstacle_of.get(k) in held}
                for keys, held in zip(found, states)]

    def state(self):
        """What :meth:`touching` reads of the simulation beside the pose: the
        obstacles in force now (None before a simulation is attached)."""
        return None if self.sim is None else frozenset(self.sim.touched)

    def manifold_of(self, keys, pose):
        return self.inner.manifold_of(keys, pose)
