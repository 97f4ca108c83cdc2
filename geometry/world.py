"""World files: loading, schema and semantic validation, and the in-memory model.

The format is fixed in ``../shared/CONTRACT.md`` (``"format":
"featuregraph.world", "version": 1``).  :func:`load_world` reads a file,
validates it against the shipped JSON Schema and then checks what a schema
cannot: polygon validity (shapely ``is_valid_reason``), closed and consistently
wound polyhedra (trimesh), vector dimensions, mesh paths that stay inside the
world file's folder, and a start pose that is not in collision.  Every problem
is reported, not only the first.

Index conventions (they name contacts in the ``cspace`` and graph files):

* 2-D obstacle ring 0 is ``vertices``, ring ``k >= 1`` is ``holes[k-1]``; edge
  ``j`` of a ring runs from vertex ``j`` to vertex ``j+1`` (cyclic).
* 3-D ``vertices``/``faces`` obstacles use the file's own indices.  A ``mesh``
  obstacle uses the vertex and face order of the mesh after trimesh merges
  duplicate vertices (``trimesh.load(..., process=True)``).  A ``box`` has
  vertices ``i = 4*bx + 2*by + bz`` at ``center + R(rpy) (b - 1/2) * size``
  for bits ``bx, by, bz`` and 12 triangles listed in :data:`BOX_FACES`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path

import numpy as np

from .bodies import BOX_FACES, MovingBody, Obstacle2D, Obstacle3D, rpy_matrix
from .errors import Problem, WorldError, format_path
from .formats import read_json_document, schema_problems
from .kinds import WorldKind, kind_of, kind_problems
from .tolerances import (MAX_MAGNITUDE, MAX_RATE_HZ, MIN_POSITIVE, RELATIVE_LENGTH_TOL,
                         RELATIVE_MIN_FEATURE, RELATIVE_ROUNDING, SLACK, Tolerances)

__all__ = [
    "BOX_FACES",
    "trace_columns",
    "MovingBody",
    "Obstacle2D",
    "Obstacle3D",
    "World",
    "load_world",
    "world_from_dict",
    "world_document_problems",
    "rpy_matrix",
    "single_precision_rounding",
]

@dataclass(frozen=True)
class World:
    """A validated world.

    Attributes
    ----------
    name, description : str
    dimension : int
        2 or 3.
    moving : MovingBody
    obstacles : list of Obstacle2D or Obstacle3D
    start_pose, start_sigma : numpy.ndarray
        Nominal start pose and its per-coordinate standard deviation.
    obstacle_sigma : numpy.ndarray or None
    friction : float
    damping : numpy.ndarray
    cone_half_angle_deg : float
    actions : dict
        Action name -> commanded generalized force (numpy array), file order.
    sensor : dict
    document : dict
        The world document exactly as read (echoed into output files).
    source : str
        The file as the user named it.
    kind : WorldKind
        What the body is and how it moves (:mod:`.kinds`): it decides the
        pose's coordinates, the C-space solver and the constraint equations.

    Examples
    --------
    >>> import featuregraph as fg
    >>> w = fg.load_world("point-hole")
    >>> w.dof, w.kind.name, sorted(w.actions)[:2]
    (2, 'planar-point', ['down', 'down-right'])
    """

    name: str
    description: str
    dimension: int
    moving: MovingBody
    obstacles: list
    start_pose: np.ndarray
    start_sigma: np.ndarray
    obstacle_sigma: np.ndarray | None
    friction: float
    damping: np.ndarray
    cone_half_angle_deg: float
    actions: dict
    sensor: dict
    document: dict
    source: str = "(world)"
    folder: Path | None = None
    units: dict = field(default_factory=dict)

    kind: WorldKind | None = None

    @property
    def dof(self) -> int:
        """Number of generalized coordinates (2 or 3)."""
        return self.kind.dof

    @cached_property
    def vibration_sigmas(self) -> tuple:
        """Per obstacle, its surface texture: the force vibration (RMS, in force
        sigmas) sliding on it at the commanded speed excites, or None where the
        world gives none (the simulator's and compiler's default level).

        Examples
        --------
        >>> import featuregraph as fg
        >>> fg.load_world("point-hole").vibration_sigmas
        (None,)
        """
        return tuple((ob.get("texture") or {}).get("vibration_sigmas")
                     for ob in self.document["obstacles"])

    def loudest_texture(self, obstacles, default) -> float:
        """The largest :attr:`vibration_sigmas` among the obstacle indices given
        (``default`` for an obstacle without a texture, and for none given).

        Examples
        --------
        >>> import featuregraph as fg
        >>> fg.load_world("gearshift-maze").loudest_texture([0], 4.0)
        12.0
        """
        levels = self.vibration_sigmas
        return max((default if levels[i] is None else float(levels[i]) for i in obstacles),
                   default=default)

    @property
    def rotating(self) -> bool:
        """True for a rotating planar polygon (C-space is (x, y, theta))."""
        return self.kind.rotates

    @cached_property
    def scale(self) -> float:
        """Diagonal of the bounding box of obstacles, body and start pose
        (computed once: the world is immutable)."""
        pts = [np.atleast_2d(self.start_pose[: self.dimension])]
        for ob in self.obstacles:
            pts.append(ob.points)
        if self.moving.vertices is not None:
            pts.append(self.moving.vertices)
        allp = np.vstack(pts)
        diag = float(np.linalg.norm(allp.max(axis=0) - allp.min(axis=0)))
        return max(diag, 4.0 * self.moving.radius, 1e-12)

    @cached_property
    def derived(self) -> dict:
        """What the world's kind computes from it once and keeps (the world is
        immutable): a translating polyhedron's C-obstacles, the point world
        among them and its features.

        Examples
        --------
        >>> import featuregraph as fg
        >>> fg.load_world("point-hole").derived
        {}
        """
        return {}

    @cached_property
    def input_rounding(self) -> float:
        """How far the world's mesh coordinates may be off what they stand
        for: half a single-precision step of the largest where every vertex
        of a polyhedron is a float32 (a binary STL), else 0
        (:func:`single_precision_rounding`; a box's corners are short decimals).

        Examples
        --------
        >>> import featuregraph as fg
        >>> fg.load_world("square-peg").input_rounding
        0.0
        """
        bodies = [*self.obstacles, self.moving]
        return max((single_precision_rounding(b.vertices) for b in bodies
                    if getattr(b, "faces", None) is not None), default=0.0)

    @cached_property
    def tol(self) -> Tolerances:
        """Absolute tolerances for this world (widened for rounded input,
        :attr:`input_rounding`)."""
        return Tolerances(self.scale, self.input_rounding)


# --------------------------------------------------------------------------- loading

def load_world(path, display_name: str | None = None) -> World:
    """Read and validate a world file.

    Parameters
    ----------
    path : str or Path
        The world file.
    display_name : str, optional
        How to name the file in error messages (the bundled world's name, say).

    Returns
    -------
    World

    Raises
    ------
    WorldError
        Listing every problem found, each with its field path.

    Examples
    --------
    >>> from featuregraph.worlds import bundled_world_path
    >>> load_world(bundled_world_path("point-hole")).name
    'point-hole'
    >>> load_world("no-such-file.json")
    Traceback (most recent call last):
    ...
    featuregraph.geometry.errors.WorldError: no-such-file.json: (file): no such file
    """
    path = Path(path)
    file = display_name or str(path)
    doc = read_json_document(path, "world", expected_format="featuregraph.world",
                             error_class=WorldError, display_name=file)
    return world_from_dict(doc, file=file, folder=path.resolve().parent)


def world_from_dict(doc: dict, file: str = "(world)", folder=None) -> World:
    """Validate an already parsed world document and build a :class:`World`.

    Parameters
    ----------
    doc : dict
        The document (it is validated against the schema here as well).
    file : str
        Name used in error messages.
    folder : Path, optional
        Folder that relative mesh paths are resolved against (and must stay
        inside).  Without it, ``mesh`` obstacles are an error.

    Raises
    ------
    WorldError

    Examples
    --------
    >>> import json
    >>> from featuregraph.worlds import bundled_world_path
    >>> doc = json.loads(bundled_world_path("point-hole").read_text())
    >>> world_from_dict(doc).moving.shape
    'point'
    >>> world_from_dict({**doc, "dimension": 3})
    Traceback (most recent call last):
    ...
    featuregraph.geometry.errors.WorldError: (world): ...
    """
    problems = schema_problems(doc, "world", file)
    if problems:
        raise WorldError(problems)
    checker = _Checker(file, folder)
    world = checker.build(doc)
    if checker.problems:
        raise WorldError(checker.problems)
    return world


def world_document_problems(doc, file: str, prefix: str = "") -> list:
    """Problems of a world document that need no geometry: the schema, number
    magnitudes and the sensor's values (what a runtime reading a graph's
    embedded world checks; mesh files are not opened).

    Parameters
    ----------
    doc : object
        The parsed world document.
    file : str
        Name used in messages.
    prefix : str
        Prepended to every field path (``"world."`` inside a graph).

    Returns
    -------
    list of Problem

    Examples
    --------
    >>> import json
    >>> from featuregraph.worlds import bundled_world_path
    >>> doc = json.loads(bundled_world_path("point-hole").read_text())
    >>> world_document_problems(doc, "w.json")
    []
    >>> [str(p) for p in world_document_problems({**doc, "sensor": {}}, "w.json")][0]
    "w.json: sensor: 'force_sigma' is a required property"
    """
    problems = schema_problems(doc, "world", file)
    if not problems:
        checker = _Checker(file, None)
        checker.magnitudes(doc, [])
        for path, message in ([] if checker.problems else kind_problems(doc)):
            checker.bad(path, message)
        if not checker.problems:
            checker.sensor_values(doc["sensor"], kind_of(doc).dof)
        problems = checker.problems
    if not prefix:
        return problems
    return [Problem(p.file, prefix + p.path if p.path not in ("(root)", "(file)")
                    else prefix.rstrip("."), p.message) for p in problems]


class _Checker:
    """Semantic checks; appends to ``self.problems`` and keeps going."""

    def __init__(self, file, folder):
        self.file = file
        self.folder = Path(folder) if folder is not None else None
        self.problems: list[Problem] = []

    def bad(self, path, message):
        self.problems.append(Problem(self.file, format_path(path), message))

    # ---- 2-D rings
    def ring(self, pts, path, min_vertices=3):
        bad = [j for j, v in enumerate(pts) if len(v) != 2]
        for j in bad:
            self.bad(path + [j], f"a planar vertex is [x, y]; this one has {len(pts[j])} "
                     "numbers")
        if bad:
            return None
        arr = np.asarray(pts, dtype=float)
        ok = True
        if arr.ndim != 2 or arr.shape[1] != 2:
            self.bad(path, "vertices must be [x, y] pairs")
            return None
        n = len(arr)
        if n < min_vertices:
            self.bad(path, f"needs at least {min_vertices} vertices, has {n}")
            return None
        for j in range(n):
            if np.array_equal(arr[j], arr[(j + 1) % n]):
                what = ("the last vertex repeats the first (rings are closed implicitly)"
                        if j == n - 1 else f"vertex {j} equals vertex {j + 1}")
                self.bad(path + [(j + 1) % n], f"zero-length edge {j}: {what}")
                ok = False
        if ok and abs(_ring_area(arr)) <= 0.0:
            centred = arr - arr.mean(axis=0)
            sv = np.linalg.svd(centred, compute_uv=False)
            if sv[1] <= RELATIVE_LENGTH_TOL * sv[0]:   # rank 1: one line
                self.bad(path, "ring has zero area: all its vertices are collinear")
            else:
                self.bad(path, "ring crosses itself (a bow-tie: its signed area is zero); "
                         "self-intersecting rings are not polygons")
            ok = False
        return arr if ok else None

    def polygon(self, rings, path_of_ring):
        import shapely
        from shapely.geometry import Polygon
        if any(r is None for r in rings):
            return None
        poly = Polygon(rings[0], rings[1:])
        reason = shapely.is_valid_reason(poly)
        if reason != "Valid Geometry":
            where = path_of_ring(0)
            if "Hole lies outside shell" in reason or "Self-intersection" in reason \
                    or "Ring Self-intersection" in reason:
                where = self._locate(reason, rings, path_of_ring)
            self.bad(where, f"invalid polygon: {reason}")
            return None
        return poly

    def _locate(self, reason, rings, path_of_ring):
        # find which ring the reported location belongs to
        import shapely
        from shapely.geometry import Point
        import re
        m = re.search(r"\[([-0-9.eE+]+) ([-0-9.eE+]+)\]", reason)
        if not m:
            return path_of_ring(0)
        p = Point(float(m.group(1)), float(m.group(2)))
        best, bestd = 0, math.inf
        for k, r in enumerate(rings):
            d = shapely.LinearRing(r).distance(p)
            if d < bestd:
                best, bestd = k, d
        return path_of_ring(best)

    # ---- 3-D
    def polyhedron(self, vertices, faces, path):
        import trimesh
        v = np.asarray(vertices, dtype=float)
        f = np.asarray(faces, dtype=np.int64)
        ok = True
        if v.ndim != 2 or v.shape[1] != 3 or len(v) < 4:
            self.bad(path + ["vertices"], "needs at least 4 vertices of [x, y, z]")
            return None
        if f.ndim != 2 or f.shape[1] != 3:
            self.bad(path + ["faces"], "faces must be [i, j, k] triangles")
            return None
        for i, tri in enumerate(f):
            if tri.max() >= len(v):
                self.bad(path + ["faces", i], f"vertex index {int(tri.max())} out of range "
                         f"(there are {len(v)} vertices)")
                ok = False
            elif len(set(tri.tolist())) < 3:
                self.bad(path + ["faces", i], "repeats a vertex")
                ok = False
        if not ok:
            return None
        area = np.linalg.norm(np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]]), axis=1)
        scale = float(np.linalg.norm(v.max(0) - v.min(0)))
        for i in np.nonzero(area <= (RELATIVE_ROUNDING * scale) ** 2)[0]:
            self.bad(path + ["faces", int(i)], "degenerate triangle (zero area)")
            ok = False
        if not ok:
            return None
        mesh = trimesh.Trimesh(v, f, process=False)
        if not mesh.is_watertight:
            self.bad(path, "polyhedron is not closed (some edge is not shared by exactly two "
                     "faces)")
            return None
        if not mesh.is_winding_consistent:
            self.bad(path, "faces are not consistently wound")
            return None
        if mesh.volume <= 0:
            self.bad(path, "faces are wound inward (negative volume); wind them "
                     "counter-clockwise seen from outside")
            return None
        return v, f

    def solid_body(self, mv):
        """A convex polyhedron body's ``(vertices, faces)`` in its own frame: a
        box's (centred on the frame's origin, :data:`BOX_FACES`) or the file's,
        checked closed, outward and convex."""
        from .polytope import convexity_problem
        if mv["shape"] == "box":
            bits = np.array([[(i >> 2) & 1, (i >> 1) & 1, i & 1] for i in range(8)], float)
            return (bits - 0.5) * np.asarray(mv["size"], float), BOX_FACES.copy()
        if "mesh" in mv:
            got = self.mesh_file(mv["mesh"], ["moving", "mesh"])
        else:
            bad_len = [i for i, v in enumerate(mv["vertices"]) if len(v) != 3]
            for i in bad_len:
                self.bad(["moving", "vertices", i], "needs [x, y, z]")
            if bad_len:
                return None
            got = self.polyhedron(mv["vertices"], mv["faces"], ["moving"])
        if got is None:
            return None
        v, f = got
        scale = float(np.linalg.norm(v.max(0) - v.min(0)))
        why = convexity_problem(v, f, SLACK * RELATIVE_LENGTH_TOL * scale)
        if why is not None:
            where = ["moving", "mesh"] if "mesh" in mv else ["moving", "faces"]
            self.bad(where, f"{why} (a moving polyhedron must be convex)")
            return None
        return v, f

    def mesh_file(self, rel, path):
        import trimesh
        if self.folder is None:
            self.bad(path, "mesh paths need a world file to be relative to")
            return None
        if Path(rel).is_absolute():
            self.bad(path, f"mesh path {rel!r} must be relative to the world file's folder")
            return None
        target = (self.folder / rel).resolve()
        try:
            target.relative_to(self.folder.resolve())
        except ValueError:
            self.bad(path, f"mesh path {rel!r} leaves the world file's folder")
            return None
        if not target.is_file():
            self.bad(path, f"mesh file {rel!r} does not exist")
            return None
        if target.suffix.lower() not in (".stl", ".obj", ".ply", ".off"):
            self.bad(path, f"mesh file {rel!r}: unsupported type (use STL, OBJ, PLY or OFF)")
            return None
        try:
            mesh = trimesh.load(str(target), force="mesh", process=True)
        except Exception as exc:  # trimesh raises many kinds; report, never trace
            self.bad(path, f"cannot read mesh {rel!r}: {exc}")
            return None
        if len(mesh.faces) == 0:
            self.bad(path, f"mesh {rel!r} has no faces")
            return None
        return self.polyhedron(mesh.vertices, mesh.faces, path)

    # ---- numbers: magnitudes and positivity
    def magnitudes(self, node, path):
        """Every number within +-MAX_MAGNITUDE (and no sigma, size or damping so
        small that its square or reciprocal underflows)."""
        if isinstance(node, dict):
            for k, v in node.items():
                self.magnitudes(v, path + [k])
        elif isinstance(node, list):
            for i, v in enumerate(node):
                if self.problems and len(self.problems) > 50:
                    return
                self.magnitudes(v, path + [i])
        elif isinstance(node, (int, float)) and not isinstance(node, bool):
            if abs(node) > MAX_MAGNITUDE:
                self.bad(path, f"{_num(node)} is beyond +-{_num(MAX_MAGNITUDE)}, the largest "
                         "magnitude featuregraph computes with (rescale the world's units)")
            elif 0 < abs(node) < MIN_POSITIVE:
                self.bad(path, f"{_num(node)} is too small to compute with (below "
                         f"{_num(MIN_POSITIVE)}); use 0 or a representable value")

    def sensor_values(self, sensor, dof):
        rate = sensor["rate_hz"]
        if rate > MAX_RATE_HZ:
            self.bad(["sensor", "rate_hz"], f"{_num(rate)} Hz is above the {_num(MAX_RATE_HZ)} "
                     "Hz this supports")
        for key in ("force_sigma", "position_sigma"):
            val = sensor[key]
            vals = val if isinstance(val, list) else [val]
            for k, v in enumerate(vals):
                if v <= 0:
                    self.bad(["sensor", key] + ([k] if isinstance(val, list) else []),
                             "must be positive: the observer scores residuals in units of "
                             "the sensor's noise")

    def controller_speed(self, world):
        """A commanded speed that crosses the whole world within one sensor sample
        means the damping is degenerate (too small)."""
        step = 1.0 / float(world.sensor["rate_hz"])
        ntr = world.kind.translation_dims
        for name, f in world.actions.items():
            speed = np.abs(f) / world.damping
            dist = float(np.max(speed[:ntr])) * step
            if dist > world.scale:
                self.bad(["controller", "damping"], f"action {name!r} commands "
                         f"{_num(float(np.max(speed[:ntr])))} units/s: it would cross the "
                         f"whole world ({_num(world.scale)}) within one sensor sample; the "
                         "damping is too small")
                return

    def feature_sizes(self, world):
        """Obstacle edges and box sides far above the geometric resolution."""
        least = RELATIVE_MIN_FEATURE * world.scale
        for i, ob in enumerate(world.obstacles):
            if isinstance(ob, Obstacle3D):
                doc = world.document["obstacles"][i]
                if "box" in doc:
                    for k, v in enumerate(doc["box"]["size"]):
                        if v < least:
                            self.bad(["obstacles", i, "box", "size", k], f"{_num(v)} is "
                                     f"below {_num(RELATIVE_MIN_FEATURE)} of the world's size "
                                     f"({_num(world.scale)}): a degenerate box")
                continue
            for k, ring in enumerate(ob.rings):
                lengths = np.linalg.norm(np.roll(ring, -1, axis=0) - ring, axis=1)
                j = int(np.argmin(lengths))
                if lengths[j] < RELATIVE_LENGTH_TOL * world.scale:
                    where = ["obstacles", i] + (["vertices"] if k == 0 else ["holes", k - 1])
                    self.bad(where + [(j + 1) % len(ring)], f"edge {j} is "
                             f"{_num(float(lengths[j]))} long, below the geometric "
                             f"resolution ({_num(RELATIVE_LENGTH_TOL)} of the world's size)")

    # ---- the whole document
    def build(self, doc):
        self.magnitudes(doc, [])
        if self.problems:
            return None
        dim = doc["dimension"]
        mv = doc["moving"]
        shape = mv["shape"]
        for path, message in kind_problems(doc):
            self.bad(path, message)
        kind = kind_of(doc) if not self.problems else None
        body_vertices = None
        if kind is not None and kind.body_ring:
            ring = self.ring(mv["vertices"], ["moving", "vertices"])
            if ring is not None:
                poly = self.polygon([ring], lambda k: ["moving", "vertices"])
                if poly is not None:
                    body_vertices = ring
        body_faces = None
        if kind is not None and kind.body_solid:
            solid = self.solid_body(mv)
            if solid is not None:
                body_vertices, body_faces = solid
        moving = MovingBody(shape=shape, radius=float(mv.get("radius", 0.0)),
                            vertices=body_vertices, rotation=bool(mv.get("rotation", False)),
                            faces=body_faces)
        if kind is None:
            return None
        dof = kind.dof

        obstacles = []
        names = set()
        for i, ob in enumerate(doc["obstacles"]):
            p = ["obstacles", i]
            if ob["name"] in names:
                self.bad(p + ["name"], f"duplicate obstacle name {ob['name']!r}")
            names.add(ob["name"])
            built = getattr(self, "obstacle_" + kind.obstacle_form)(ob, p)
            if built is not None:
                obstacles.append(built)

        start = doc["start"]
        for key in ("pose", "sigma"):
            if len(start[key]) != dof:
                self.bad(["start", key], f"needs {dof} numbers ({', '.join(kind.position_columns)}), has "
                         f"{len(start[key])}")
        osig = doc.get("obstacle_sigma")
        ctrl = doc["controller"]
        if len(ctrl["damping"]) != dof:
            self.bad(["controller", "damping"], f"needs {dof} numbers ({', '.join(kind.position_columns)}), "
                     f"has {len(ctrl['damping'])}")
        actions = {}
        for i, act in enumerate(doc["actions"]):
            if act["name"] in actions:
                self.bad(["actions", i, "name"], f"duplicate action name {act['name']!r}")
            if len(act["force"]) != dof:
                self.bad(["actions", i, "force"], f"needs {dof} numbers ({', '.join(kind.force_columns)}), "
                         f"has {len(act['force'])}")
            actions[act["name"]] = np.asarray(act["force"], dtype=float)
        sensor = dict(doc["sensor"])
        for key in ("force_sigma", "position_sigma"):
            val = sensor[key]
            if isinstance(val, list) and len(val) != dof:
                self.bad(["sensor", key], f"needs one number or {dof}, has {len(val)}")
        self.sensor_values(sensor, dof)

        if self.problems:
            return None
        world = World(
            name=doc["name"], description=doc.get("description", ""), dimension=dim,
            moving=moving, obstacles=obstacles,
            start_pose=np.asarray(start["pose"], dtype=float),
            start_sigma=np.asarray(start["sigma"], dtype=float),
            obstacle_sigma=None if osig is None else np.asarray(osig, dtype=float),
            friction=float(doc["friction"]), damping=np.asarray(ctrl["damping"], dtype=float),
            cone_half_angle_deg=float(ctrl["cone_half_angle_deg"]), actions=actions,
            sensor=sensor, document=doc, source=self.file, folder=self.folder,
            units=dict(doc.get("units", {})), kind=kind)
        self.feature_sizes(world)
        self.controller_speed(world)
        for path, message in world.kind.world_problems(world) if not self.problems else ():
            self.bad(path, message)
        if not self.problems:
            self.start_collision(world)
        return world

    def obstacle_polygon(self, ob, p):
        for key in ("box", "faces", "mesh"):
            if key in ob:
                self.bad(p + [key], f"{key!r} is a 3-D obstacle field; this world has "
                         "dimension 2")
        if "vertices" not in ob:
            self.bad(p, "a planar obstacle needs 'vertices'")
            return None
        rings = [self.ring(ob["vertices"], p + ["vertices"])]
        for k, h in enumerate(ob.get("holes", [])):
            rings.append(self.ring(h, p + ["holes", k]))
        poly = self.polygon(rings, lambda k: p + (["vertices"] if k == 0 else ["holes", k - 1]))
        if poly is None:
            return None
        return Obstacle2D(name=ob["name"], rings=rings, polygon=poly)

    def obstacle_polyhedron(self, ob, p):
        if "holes" in ob:
            self.bad(p + ["holes"], "'holes' is a planar obstacle field; this world has "
                     "dimension 3")
        kinds = [k for k in ("box", "faces", "mesh") if k in ob]
        if len(kinds) != 1:
            self.bad(p, "a 3-D obstacle needs exactly one of 'box', 'vertices'+'faces' or "
                     "'mesh'")
            return None
        kind = kinds[0]
        if kind == "box":
            if "vertices" in ob:
                self.bad(p + ["vertices"], "a box obstacle takes no 'vertices'")
                return None
            box = ob["box"]
            bits = np.array([[(i >> 2) & 1, (i >> 1) & 1, i & 1] for i in range(8)], float)
            local = (bits - 0.5) * np.asarray(box["size"], float)
            verts = local @ rpy_matrix(box.get("rpy", [0, 0, 0])).T + np.asarray(box["center"])
            return Obstacle3D(ob["name"], "box", verts, BOX_FACES.copy())
        if kind == "faces":
            if "vertices" not in ob:
                self.bad(p, "'faces' needs 'vertices'")
                return None
            bad_len = [i for i, v in enumerate(ob["vertices"]) if len(v) != 3]
            for i in bad_len:
                self.bad(p + ["vertices", i], "needs [x, y, z]")
            if bad_len:
                return None
            got = self.polyhedron(ob["vertices"], ob["faces"], p)
        else:
            if "vertices" in ob:
                self.bad(p + ["vertices"], "a mesh obstacle takes no 'vertices'")
                return None
            got = self.mesh_file(ob["mesh"], p + ["mesh"])
        if got is None:
            return None
        return Obstacle3D(ob["name"], kind, np.asarray(got[0], float), np.asarray(got[1]))

    def start_collision(self, world):
        for path, message in world.kind.start_problems(world, world.tol.length * 10):
            self.bad(path, message)

def single_precision_rounding(points) -> float:
    """Half a float32 step of the largest coordinate when every coordinate is
    a float32 and not all are short decimals (a binary STL; ``0.5`` or
    ``0.02`` typed by hand is exact), else 0.

    Examples
    --------
    >>> import numpy as np
    >>> cube = np.array([[0.0, 0.0, 0.0], [0.5, 0.25, 1.0]])
    >>> single_precision_rounding(cube), single_precision_rounding([[0.03, 0.01, 0.0]])
    (0.0, 0.0)
    >>> f"{single_precision_rounding(np.float32([[0.03, 0.01, 0.0]])):.2e}"
    '1.79e-09'
    """
    v = np.asarray(points, float).ravel()
    if v.size == 0 or not np.array_equal(v.astype(np.float32).astype(float), v):
        return 0.0
    if all(float(f"{x:.8g}") == x for x in v.tolist()):
        return 0.0
    return float(np.abs(v).max()) * 2.0 ** -24


def _num(v) -> str:
    """A number for a message: plain Python formatting, never a numpy repr."""
    v = float(v)
    return f"{v:.6g}"


def _ring_area(arr) -> float:
    x, y = arr[:, 0], arr[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))


def trace_columns(doc) -> tuple:
    """The position and force column names of a world's sensor traces (the contract):
    ``x,y`` / ``fx,fy``, ``x,y,theta`` / ``fx,fy,tau`` for a rotating polygon, and
    ``x,y,z`` / ``fx,fy,fz`` in 3-D (the world kind's columns).

    Parameters
    ----------
    doc : dict
        A world document (``World.document``).

    Examples
    --------
    >>> trace_columns({"dimension": 2, "moving": {"shape": "polygon", "rotation": True}})
    (['x', 'y', 'theta'], ['fx', 'fy', 'tau'])
    """
    kind = kind_of(doc)
    return list(kind.position_columns), list(kind.force_columns)
