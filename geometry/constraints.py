"""Constraint functions C(g, x), cotangent and tangent bases for every contact.

Conventions: ``C >= 0`` in free space, ``C = 0`` on the contact manifold
(eq. 4.1-4.2).  The cotangent ``Y(x) = dC/dx`` spans the constraint wrenches; the
tangent basis spans the velocities that stay on the manifold (§4.2.3).

Planar polygons (x = (r_x, r_y, theta), eq. 8.30-8.48, with X the cross-product
matrix of eq. 8.36):

* type B, moving vertex p on obstacle line (n, d):
  ``C = n.(R p + r) - d`` (8.33), ``Y_B = [n; n^T X R p]`` (8.36),
  ``J_B1 = [X n; 0]``, ``J_B2 = [R X^T p; 1]`` (8.40);
* type A, obstacle vertex q on moving line (m, d_m) in the body frame:
  ``C = m^T R^T (q - r) - d_m`` (8.35), ``Y_A = [-R m; m^T X^T R^T (q - r)]``
  (8.43), ``J_A1 = [R X^T m; 0]``, ``J_A2 = [-X (q - r); 1]`` (8.46).

Without rotation the same formulas hold at the fixed theta = 0 restricted to
(r_x, r_y).  Points and disks: ``C = n.x - d - r`` on a line, ``C = |x - v| - r``
on a corner.  In 3-D (point or sphere): ``C = n.x - d - r`` on a face,
``C = dist(x, line) - r`` on an edge, ``C = |x - v| - r`` on a corner
(:class:`SpatialConstraint`).  Several contacts stack their cotangents; the tangent basis is the
null space of the stack.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg import null_space

from .component_specs import nominal
from .errors import ParameterTypeError
from .planar import rotation

__all__ = ["planar_constraint", "spatial_constraint", "ContactConstraint",
           "SpatialConstraint", "SurfaceConstraint", "constraint_for", "stacked_constraints", "type_b_cotangent",
           "X_MATRIX"]

#: The planar cross-product matrix X of eq. 8.36.
X_MATRIX = np.array([[0.0, -1.0], [1.0, 0.0]])


def type_b_cotangent(phi, p, theta):
    """Eq. 8.36: the type B cotangent ``Y_B(x) = [n; n^T X R(theta) p]`` of a moving
    vertex ``p`` (body frame) on a fixed edge with normal ``n = (cos phi, sin phi)``:
    the wrench of a unit normal force (force, moment about the reference point).

    Examples
    --------
    >>> import numpy as np
    >>> np.round(type_b_cotangent(0.3, np.array([0.01, 0.0]), 0.1), 6).tolist()
    [0.955336, 0.29552, 0.001987]
    """
    n = np.array([np.cos(phi), np.sin(phi)])
    return np.array([n[0], n[1], float(n @ X_MATRIX @ rotation(theta) @ np.asarray(p, float))])


@dataclass(frozen=True)
class ContactConstraint:
    """The constraint of one contact in a given world.

    Attributes
    ----------
    contact : Contact
    kind : str
        ``"line"``, ``"corner"`` (point/disk), ``"A"``, ``"B"`` (polygon).
    rotating : bool
        Whether x includes theta.
    n : numpy.ndarray
        Line normal (obstacle line for B and line contacts, body-frame moving
        edge normal for A).
    d : float
        Line offset in the same frame.
    p : numpy.ndarray
        Body-frame moving vertex (B) or obstacle vertex (A, corner).
    radius : float
        Disk radius (0 otherwise).

    Examples
    --------
    >>> import numpy as np, featuregraph as fg
    >>> world = fg.load_world("point-hole")
    >>> cs = fg.compute_cspace(world)
    >>> top = constraint_for(world, cs.by_id()["E0.0.2"].contacts[0])    # the block's top
    >>> top.kind, top.value(np.array([0.0, 0.001])), top.cotangent(np.array([0.0, 0.001])).tolist()
    ('line', 0.001, [0.0, 1.0])
    """

    contact: object
    kind: str
    rotating: bool
    n: np.ndarray | None
    d: float
    p: np.ndarray | None
    radius: float = 0.0

    @property
    def dof(self) -> int:
        return 3 if self.rotating else 2

    def _split(self, x):
        x = np.asarray(x, float)
        if x.shape != (self.dof,):
            raise ParameterTypeError(f"x must have shape ({self.dof},), got {x.shape}")
        r = x[:2]
        theta = x[2] if self.rotating else 0.0
        return r, theta, rotation(theta)

    def value(self, x) -> float:
        """C(g, x): signed gap, zero on the manifold, positive in free space."""
        r, _, R = self._split(x)
        if self.kind == "line":
            return float(self.n @ r - self.d - self.radius)
        if self.kind == "corner":
            return float(np.linalg.norm(r - self.p) - self.radius)
        if self.kind == "B":
            return float(self.n @ (R @ self.p + r) - self.d)          # eq. 8.33
        return float(self.n @ (R.T @ (self.p - r)) - self.d)          # eq. 8.35

    def cotangent(self, x) -> np.ndarray:
        """dC/dx: eq. 8.36 (type B), 8.43 (type A); the line/corner normal otherwise."""
        r, _, R = self._split(x)
        X = X_MATRIX
        if self.kind == "line":
            return self.n.copy()
        if self.kind == "corner":
            u = r - self.p
            return u / np.linalg.norm(u)
        if self.kind == "B":
            y = np.concatenate([self.n, [self.n @ X @ R @ self.p]])
        else:
            y = np.concatenate([-R @ self.n, [self.n @ X.T @ R.T @ (self.p - r)]])
        return y if self.rotating else y[:2]

    def tangent(self, x) -> np.ndarray:
        """Tangent basis, columns (eq. 8.40 for type B, 8.46 for type A)."""
        r, _, R = self._split(x)
        X = X_MATRIX
        if self.kind in ("line", "corner"):
            y = self.cotangent(x)
            return (X @ y)[:, None]
        if self.kind == "B":
            j1 = np.concatenate([X @ self.n, [0.0]])
            j2 = np.concatenate([R @ X.T @ self.p, [1.0]])
        else:
            j1 = np.concatenate([R @ X.T @ self.n, [0.0]])
            j2 = np.concatenate([-X @ (self.p - r), [1.0]])
        if self.rotating:
            return np.stack([j1, j2], axis=1)
        return j1[:2, None]


@dataclass(frozen=True)
class SpatialConstraint:
    """The constraint of one 3-D contact of a point or sphere (radius r).

    ``C = n.x - d - r`` on a face (plane ``n.x = d``), ``C = |x - p(x)| - r`` on an
    edge line (p the foot on the line) and ``C = |x - v| - r`` on a corner.

    Attributes
    ----------
    contact : Contact
    kind : {"plane", "line", "corner"}
    a : numpy.ndarray
        Plane normal, a point of the line, or the corner.
    b : numpy.ndarray or float
        Plane offset, or the line's unit direction.
    radius : float

    Examples
    --------
    >>> import numpy as np, featuregraph as fg
    >>> world = fg.load_world("guarded-corner")
    >>> face = fg.compute_cspace(world).by_id()["F0.0"].contacts[0]
    >>> c = spatial_constraint(world, face)
    >>> c.kind, c.cotangent(np.zeros(3)).tolist()
    ('plane', [-1.0, 0.0, 0.0])
    """

    contact: object
    kind: str
    a: np.ndarray
    b: object
    radius: float = 0.0

    dof = 3

    def _check(self, x):
        x = np.asarray(x, float)
        if x.shape != (3,):
            raise ParameterTypeError(f"x must have shape (3,), got {x.shape}")
        return x

    def offset_vector(self, x):
        """x minus its foot on the corner or line (not used for planes)."""
        if self.kind == "corner":
            return x - self.a
        u = x - self.a
        return u - (u @ self.b) * self.b

    def value(self, x) -> float:
        """C(g, x): zero on the manifold, positive in free space."""
        x = self._check(x)
        if self.kind == "plane":
            return float(self.a @ x - self.b - self.radius)
        return float(np.linalg.norm(self.offset_vector(x)) - self.radius)

    def cotangent(self, x) -> np.ndarray:
        """dC/dx: the contact normal at x."""
        x = self._check(x)
        if self.kind == "plane":
            return self.a.copy()
        u = self.offset_vector(x)
        return u / np.linalg.norm(u)

    def tangent(self, x) -> np.ndarray:
        """Orthonormal tangent basis (3 x 2), the null space of the cotangent."""
        return null_space(self.cotangent(x)[None, :])


@dataclass(frozen=True)
class SurfaceConstraint:
    """The constraint of a curved surface contact (:mod:`.surface_cspace`):
    its C-space surface's nominal constraint (:func:`.component_specs.nominal`).

    Attributes
    ----------
    contact : Contact
    component : dict
        The C-space surface as a component's nominal geometry.

    Examples
    --------
    >>> import numpy as np
    >>> bore = {"type": "cylinder", "axis_point": [0.0, 0.0, 0.0],
    ...         "axis_direction": [0.0, 0.0, 1.0], "radius": 0.0005, "side": "inside"}
    >>> c = SurfaceConstraint(None, bore)
    >>> round(c.value(np.array([0.0002, 0.0, 0.0])), 12), c.cotangent(np.array([0.0002, 0.0, 0.0])).tolist()
    (0.0003, [-1.0, -0.0, -0.0])
    """

    contact: object
    component: dict

    dof = 3

    def value(self, x) -> float:
        """C(g, x): zero on the surface, positive in free space."""
        return float(nominal(self.component, np.asarray(x, float))[0])

    def cotangent(self, x) -> np.ndarray:
        """dC/dx: the contact normal at x."""
        return np.asarray(nominal(self.component, np.asarray(x, float))[1], float)

    def tangent(self, x) -> np.ndarray:
        """Orthonormal tangent basis (3 x 2), the null space of the cotangent."""
        return null_space(self.cotangent(x)[None, :])


def constraint_for(world, contact):
    """Build the constraint of ``contact`` in ``world`` (its kind decides how).

    Returns
    -------
    ContactConstraint or SpatialConstraint
        Planar contacts (types ``edge``, ``vertex``, ``A``, ``B``) in a planar
        world, spatial ones (``face``, ``edge``, ``vertex``) in a 3-D world.

    Examples
    --------
    >>> import numpy as np, featuregraph as fg
    >>> world = fg.load_world("point-hole")
    >>> cs = fg.compute_cspace(world)
    >>> constraint_for(world, cs.by_id()["V0.0.0"].contacts[0]).kind
    'corner'
    """
    return world.kind.constraint(world, contact)


def spatial_constraint(world, contact) -> SpatialConstraint:
    """The constraint of a 3-D point or sphere's contact (face, edge, corner).

    Examples
    --------
    >>> import numpy as np, featuregraph as fg
    >>> world = fg.load_world("guarded-corner")
    >>> face = fg.compute_cspace(world).by_id()["F0.0"].contacts[0]
    >>> round(float(spatial_constraint(world, face).value(np.array([0.0, 0.0, 0.03]))), 6)
    -0.125
    """
    r = world.moving.radius
    if contact.type == "face":
        return SpatialConstraint(contact, "plane", np.asarray(contact.normal, float),
                                 float(contact.offset), r)
    if contact.type == "edge":
        pa, pb = np.asarray(dict(contact.extra)["points"], float).reshape(2, 3)
        return SpatialConstraint(contact, "line", pa, (pb - pa) / np.linalg.norm(pb - pa), r)
    if contact.type == "vertex":
        return SpatialConstraint(contact, "corner", np.asarray(contact.point, float), None, r)
    raise ParameterTypeError(f"unknown 3-D contact type {contact.type!r}")


def planar_constraint(world, contact, rotating: bool) -> ContactConstraint:
    """The constraint of a planar contact: a point or disk's line and corner
    contacts, a polygon's type B and A (in (x, y, theta) when ``rotating``).

    Examples
    --------
    >>> import numpy as np, featuregraph as fg
    >>> world = fg.load_world("point-hole")
    >>> cs = fg.compute_cspace(world)
    >>> wall = planar_constraint(world, cs.by_id()["E0.0.3"].contacts[0], rotating=False)
    >>> wall.dof, wall.kind
    (2, 'line')
    """
    if contact.type == "edge":
        return ContactConstraint(contact, "line", False, np.asarray(contact.normal, float),
                                 float(contact.offset), None, world.moving.radius)
    if contact.type == "vertex":
        return ContactConstraint(contact, "corner", False, None, 0.0,
                                 np.asarray(contact.point, float), world.moving.radius)
    verts = np.asarray(world.moving.vertices, float)
    if contact.type == "B":
        return ContactConstraint(contact, "B", rotating, np.asarray(contact.normal, float),
                                 float(contact.offset), verts[contact.moving])
    if contact.type == "A":
        extra = dict(contact.extra)
        return ContactConstraint(contact, "A", rotating,
                                 np.asarray(extra["moving_normal"], float),
                                 float(extra["moving_offset"]), np.asarray(contact.point, float))
    raise ParameterTypeError(f"unknown planar contact type {contact.type!r}")


def stacked_constraints(world, contacts, x):
    """Values, cotangents and tangent basis of several simultaneous contacts (eq. 4.3).

    Returns
    -------
    values : numpy.ndarray, shape (k,)
    cotangents : numpy.ndarray, shape (k, dof)
    tangent : numpy.ndarray, shape (dof, dof - rank)
        Orthonormal basis of the null space of the cotangents.

    Examples
    --------
    >>> import numpy as np, featuregraph as fg
    >>> world = fg.load_world("point-hole")
    >>> cs = fg.compute_cspace(world)
    >>> corner = cs.by_id()["E0.0.3+E0.0.4"].contacts
    >>> values, cotangents, tangents = stacked_constraints(world, corner, np.array([0.005, -0.01]))
    >>> values.round(12).tolist(), tangents.shape
    ([0.0, 0.0], (2, 0))
    """
    cons = [constraint_for(world, c) for c in contacts]
    values = np.array([c.value(x) for c in cons])
    cot = np.array([c.cotangent(x) for c in cons]).reshape(len(cons), -1)
    return values, cot, null_space(cot, rcond=1e-9)
