"""Smooth surfaces in tessellated meshes: planes, cylinders, cones and spheres.

A CAD part exported to STL is its true surfaces cut into flat facets: a round
peg's side is 32-256 strips, a chamfer as many trapezoids.  The facets are not
the part: a contact on the side of a peg is *one* contact whichever strip it
touches, and the observer cannot tell strips a few degrees apart (thesis
Fig. 8.6: frames 5 degrees apart are told apart 90 % of the time from 25
samples, 20 degrees apart 98 %).  This module finds the smooth surfaces that
facets stand for, so that the C-space and the graph can carry one curved
contact where the mesh has hundreds of flat ones.

How a surface is recognised (:func:`smooth_surfaces`):

1. **Flat faces.**  Edge-adjacent triangles on one plane are one facet
   (:func:`.polytope.mesh_facets`).
2. **Smooth runs.**  Facets that meet at an edge where the surface turns by at
   most ``max_turn`` (``SMOOTH_TURN_DEG``, 20 degrees, the angle beyond which
   Fig. 8.6's frames are told apart 98 % of the time) are joined; sharper edges
   are features of the part.
3. **A primitive through the run.**  The facets' normals give the axis (the
   direction the normals are all at one angle to: a right angle for a
   cylinder, another for a cone), and every vertex of the run must lie on the
   primitive within ``fit_tol`` lengths (a CAD tessellation's vertices lie on
   the true surface; a faceted part's do not): a cylinder (its circle fitted
   across the axis), a cone (its apex on every facet's plane), else a sphere
   (its centre fitted to the vertices, normals through it).  A run that fits
   none, such as a fillet with the flat faces it is tangent to, is tried
   again without its facets much larger than the rest (the flat faces).
4. What fits nothing stays faceted: each flat facet is a ``plane``.  A real
   polyhedron (a box, an octagonal prism: 45-degree turns) is all planes.

Each surface says which side the solid is on: ``convex`` when the solid lies
inside the cylinder, cone or sphere (a peg), concave when outside (a bore).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .polytope import mesh_facets
from .tolerances import PROBE, SMOOTH_TURN_DEG

__all__ = ["Surface", "smooth_surfaces", "LARGE_FACET"]

#: A facet this many times the run's median area is a flat face the run is
#: tangent to (tried again without it).
LARGE_FACET = 4.0


@dataclass(frozen=True)
class Surface:
    """One recognised surface of a mesh.

    Attributes
    ----------
    kind : str
        ``"plane"``, ``"cylinder"``, ``"cone"`` or ``"sphere"``.
    triangles : tuple of int
        The mesh triangles it stands for (sorted).
    point : numpy.ndarray
        A plane's point nearest the origin; a cylinder's axis point nearest the
        origin; a cone's apex; a sphere's centre.
    axis : numpy.ndarray or None
        A plane's outward normal; a cylinder's or cone's unit axis (a cone's
        pointing from the apex into the surface); None for a sphere.
    radius : float
        A cylinder's or sphere's radius (0 for planes and cones).
    half_angle : float
        A cone's half-angle in radians, between its surface and its axis.
    convex : bool
        The solid is inside the primitive (a peg); False for a bore or a
        spherical socket.  Planes are convex.
    fit_error : float
        The largest distance of a vertex from the primitive.
    turn : float
        The largest angle (radians) between adjacent facets of it.

    Examples
    --------
    >>> import trimesh
    >>> m = trimesh.creation.cylinder(radius=0.01, height=0.03, sections=64)
    >>> cyl = [s for s in smooth_surfaces(m.vertices, m.faces, 1e-9) if s.kind == "cylinder"][0]
    >>> round(cyl.radius, 9), np.abs(cyl.axis).round(9).tolist(), cyl.convex
    (0.01, [0.0, 0.0, 1.0], True)
    """

    kind: str
    triangles: tuple
    point: np.ndarray
    axis: np.ndarray | None = None
    radius: float = 0.0
    half_angle: float = 0.0
    convex: bool = True
    fit_error: float = 0.0
    turn: float = 0.0
    facets: tuple = field(default=(), compare=False, repr=False)

    def to_json(self) -> dict:
        """The surface as JSON numbers (``facets`` as triangle indices).

        Examples
        --------
        >>> s = Surface("plane", (0, 1), np.array([0.0, 0.0, 1.0]), np.array([0.0, 0.0, 1.0]))
        >>> s.to_json()["kind"], s.to_json()["triangles"]
        ('plane', [0, 1])
        """
        out = {"kind": self.kind, "triangles": [int(t) for t in self.triangles],
               "point": [float(v) for v in self.point], "convex": bool(self.convex)}
        if self.axis is not None:
            out["axis"] = [float(v) for v in self.axis]
        if self.kind in ("cylinder", "sphere"):
            out["radius"] = float(self.radius)
        if self.kind == "cone":
            out["half_angle"] = float(self.half_angle)
        return out


def smooth_surfaces(vertices, faces, tol, max_turn_deg=SMOOTH_TURN_DEG,
                    fit_tol=None) -> list:
    """The smooth surfaces of a closed, outward-wound mesh (see the module).

    Parameters
    ----------
    vertices, faces : array_like
        The mesh.
    tol : float
        The coincidence length (triangles within it of one plane are one facet).
    max_turn_deg : float
        The sharpest turn between adjacent facets of one smooth surface.
    fit_tol : float, optional
        How far a vertex may lie off the primitive (default ``PROBE * tol``).

    Returns
    -------
    list of Surface
        Curved surfaces first (by their first triangle), then the planes.

    Examples
    --------
    >>> import trimesh
    >>> box = trimesh.creation.box([1.0, 1.0, 1.0])
    >>> sorted({s.kind for s in smooth_surfaces(box.vertices, box.faces, 1e-9)})
    ['plane']
    >>> ball = trimesh.creation.icosphere(subdivisions=3, radius=2.0)
    >>> [(s.kind, round(s.radius, 6)) for s in smooth_surfaces(ball.vertices, ball.faces, 1e-9)]
    [('sphere', 2.0)]
    """
    V = np.asarray(vertices, float)
    F = np.asarray(faces, int)
    fit_tol = PROBE * tol if fit_tol is None else float(fit_tol)
    facets = mesh_facets(V, F, tol)
    edges = _facet_edges(F, facets)
    turn_max = math.radians(max_turn_deg)
    joined = [(a, b, t) for (a, b), t in edges.items() if t <= turn_max]
    curved, used = [], set()
    for run in _components(len(facets), joined):
        for s in _fit_run(V, F, facets, run, joined, edges, fit_tol):
            curved.append(s)
            used.update(s.facets)
    curved = _merged(curved, edges, fit_tol)
    used = {k for s in curved for k in s.facets}
    curved.sort(key=lambda s: s.triangles[0])
    planes = [_plane(facets[k], k) for k in range(len(facets)) if k not in used]
    return curved + planes


def _facet_edges(F, facets):
    """``{(facet a, facet b): turn angle}`` for facets that share a mesh edge."""
    of = np.empty(len(F), int)
    for k, f in enumerate(facets):
        of[list(f.triangles)] = k
    by_edge = {}
    for t, tri in enumerate(F):
        for i in range(3):
            e = (min(int(tri[i]), int(tri[(i + 1) % 3])), max(int(tri[i]), int(tri[(i + 1) % 3])))
            by_edge.setdefault(e, []).append(int(of[t]))
    out = {}
    for ks in by_edge.values():
        if len(ks) == 2 and ks[0] != ks[1]:
            a, b = min(ks), max(ks)
            if (a, b) not in out:
                c = float(np.clip(facets[a].normal @ facets[b].normal, -1.0, 1.0))
                out[(a, b)] = math.acos(c)
    return out


def _components(n, links):
    """Connected components (of two or more) of ``n`` nodes under ``links``."""
    group = list(range(n))

    def root(x):
        while group[x] != x:
            group[x] = group[group[x]]
            x = group[x]
        return x

    for a, b, _ in links:
        ra, rb = root(a), root(b)
        if ra != rb:
            group[max(ra, rb)] = min(ra, rb)
    out = {}
    for k in range(n):
        out.setdefault(root(k), []).append(k)
    return [sorted(v) for v in out.values() if len(v) > 1]


def _fit_run(V, F, facets, run, joined, edges, fit_tol):
    """The surfaces a smooth run stands for: one primitive through all of it,
    else (once) the runs left without its large facets."""
    s = _fit(V, facets, run, edges, fit_tol)
    if s is not None:
        return [s]
    areas = np.array([_area(V, F, facets[k]) for k in run])
    small = [k for k, a in zip(run, areas) if a <= LARGE_FACET * float(np.median(areas))]
    if len(small) == len(run):
        return []
    large = [k for k in run if k not in set(small)]
    out = []
    for part in (small, large):
        index = {k: i for i, k in enumerate(part)}
        links = [(index[a], index[b], t) for a, b, t in joined if a in index and b in index]
        out += [s for comp in _components(len(part), links)
                if (s := _fit(V, facets, [part[i] for i in comp], edges, fit_tol)) is not None]
    return out


def _merged(surfaces, edges, fit_tol):
    """Curved surfaces that meet at an edge and are one primitive (a sphere's
    patches between sharper turns, a cylinder's two halves) joined."""
    owner = {k: i for i, s in enumerate(surfaces) for k in s.facets}
    links = [(owner[a], owner[b], 0.0) for a, b in edges
             if a in owner and b in owner and owner[a] != owner[b]
             and _same_primitive(surfaces[owner[a]], surfaces[owner[b]], fit_tol)]
    out, done = [], set()
    for comp in _components(len(surfaces), links):
        group = [surfaces[i] for i in comp]
        done.update(comp)
        first = group[0]
        facets = tuple(sorted(k for g in group for k in g.facets))
        inner = set(facets)
        out.append(Surface(first.kind, tuple(sorted(t for g in group for t in g.triangles)),
                           first.point, first.axis, first.radius, first.half_angle,
                           first.convex, max(g.fit_error for g in group),
                           max(t for (a, b), t in edges.items() if a in inner and b in inner),
                           facets))
    return out + [s for i, s in enumerate(surfaces) if i not in done]


def _same_primitive(a, b, fit_tol):
    """Whether two curved surfaces are one cylinder, cone or sphere."""
    if a.kind != b.kind or a.convex != b.convex or abs(a.radius - b.radius) > fit_tol:
        return False
    if a.kind == "sphere":
        return float(np.linalg.norm(a.point - b.point)) <= fit_tol
    if abs(float(a.axis @ b.axis)) < 1.0 - 1e-9:
        return False
    if a.kind == "cylinder":
        d = b.point - a.point
        return float(np.linalg.norm(d - (d @ a.axis) * a.axis)) <= fit_tol
    return float(a.axis @ b.axis) > 0 and abs(a.half_angle - b.half_angle) <= 1e-9 and \
        float(np.linalg.norm(a.point - b.point)) <= fit_tol


def _area(V, F, facet):
    T = V[F[list(facet.triangles)]]
    return 0.5 * float(np.sum(np.linalg.norm(np.cross(T[:, 1] - T[:, 0], T[:, 2] - T[:, 0]),
                                             axis=1)))


def _fit(V, facets, run, edges, fit_tol):
    """One primitive through a run of three or more facets, or None."""
    if len(run) < 3:
        return None
    N = np.array([facets[k].normal for k in run])
    P = V[sorted({v for k in run for v in facets[k].vertices})]
    C = np.array([V[list(facets[k].vertices)].mean(axis=0) for k in run])
    D = np.array([facets[k].offset for k in run])
    tris = tuple(sorted(t for k in run for t in facets[k].triangles))
    inner = set(run)
    turn = max(t for (a, b), t in edges.items() if a in inner and b in inner)
    common = dict(triangles=tris, turn=float(turn), facets=tuple(run))
    u = np.linalg.svd(N - N.mean(axis=0))[2][-1]
    c = float(np.mean(N @ u))
    if c < 0:
        u, c = -u, -c
    spread = float(np.max(np.abs(N @ u - c)))
    if spread <= 1e-6:
        if c <= 1e-6:
            return _cylinder(P, C, N, u, fit_tol, common)
        return _cone(P, C, N, D, u, fit_tol, common)
    return _sphere(P, C, N, fit_tol, common)


def _cylinder(P, C, N, u, fit_tol, common):
    e1 = np.cross(u, [1.0, 0.0, 0.0] if abs(u[0]) < 0.9 else [0.0, 1.0, 0.0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(u, e1)
    Q = np.stack([P @ e1, P @ e2], axis=1)
    centre, r = _circle(Q)
    err = float(np.max(np.abs(np.linalg.norm(Q - centre, axis=1) - r)))
    if err > fit_tol:
        return None
    axis_point = centre[0] * e1 + centre[1] * e2
    radial = C - axis_point - np.outer((C - axis_point) @ u, u)
    convex = bool(np.sum(np.einsum("ij,ij->i", radial, N)) > 0)
    return Surface("cylinder", point=axis_point, axis=u, radius=float(r), convex=convex,
                   fit_error=err, **common)


def _cone(P, C, N, D, u, fit_tol, common):
    apex = np.linalg.lstsq(N, D, rcond=None)[0]           # on every facet's plane
    h = (C - apex) @ u
    if np.all(h < 0):                                      # the axis from the apex into it
        u, h = -u, -h
    if not np.all(h > 0):
        return None
    W = P - apex
    hp = W @ u
    rho = np.linalg.norm(W - np.outer(hp, u), axis=1)
    far = hp > fit_tol                       # (the facets' normals belong to an inscribed cone)
    if not np.any(far):
        return None
    alpha = math.atan2(float(np.sum(rho[far] * hp[far])), float(np.sum(hp[far] ** 2)))
    err = float(np.max(np.abs(rho * math.cos(alpha) - np.abs(hp) * math.sin(alpha))))
    if err > fit_tol or np.any(hp < -fit_tol):
        return None
    radial = C - apex - np.outer(h, u)
    convex = bool(np.sum(np.einsum("ij,ij->i", radial, N)) > 0)
    return Surface("cone", point=apex, axis=u, half_angle=alpha, convex=convex,
                   fit_error=err, **common)


def _sphere(P, C, N, fit_tol, common):
    A = np.hstack([2 * P, np.ones((len(P), 1))])
    sol = np.linalg.lstsq(A, np.einsum("ij,ij->i", P, P), rcond=None)[0]
    centre = sol[:3]
    r = math.sqrt(max(float(sol[3] + centre @ centre), 0.0))
    err = float(np.max(np.abs(np.linalg.norm(P - centre, axis=1) - r)))
    if err > fit_tol or r <= 0:
        return None
    convex = bool(np.sum(np.einsum("ij,ij->i", C - centre, N)) > 0)
    return Surface("sphere", point=centre, radius=r, convex=convex, fit_error=err, **common)


def _circle(Q):
    """Centre and radius of the circle through 2-D points (algebraic fit)."""
    A = np.hstack([2 * Q, np.ones((len(Q), 1))])
    sol = np.linalg.lstsq(A, np.einsum("ij,ij->i", Q, Q), rcond=None)[0]
    centre = sol[:2]
    return centre, math.sqrt(max(float(sol[2] + centre @ centre), 0.0))


def _plane(facet, k):
    n = np.asarray(facet.normal, float)
    return Surface("plane", tuple(sorted(int(t) for t in facet.triangles)), n * facet.offset,
                   axis=n.copy(), facets=(k,))
