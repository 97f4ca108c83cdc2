"""Constraint functions C(g, x), cotangent and tangent bases for every contact.

Conventions: ``C >= 0`` in free space, ``C = 0`` on the contact manifold
(eq. 4.1-4.2).  The cotangent ``Y(x) = dC/dx`` spans the constraint wrenches; the
tangent basis spans the velocities that stay on the manifold (§4.2.3).

A contact's constraint is its constraint component's nominal one: the world's
kind names the component and its geometry
(:meth:`~.kinds.base.WorldKind.nominal_component`) and the component's spec
gives ``C`` and its gradient (:mod:`.component_specs`, where each type is
defined once), so the C-space solvers, the compiler's models and the
runtime's estimators evaluate one formula.  For planar polygons
(x = (r_x, r_y, theta), eq. 8.30-8.48, with X the cross-product matrix of
eq. 8.36):

* type B, moving vertex p on obstacle line (n, d):
  ``C = n.(R p + r) - d`` (8.33, written ``n.r + a1 sin th + a2 cos th - d``
  with ``a = (n^T X p, n^T p)``, 8.37-8.39), ``Y_B = [n; n^T X R p]`` (8.36);
* type A, obstacle vertex q on moving line (m, d_m) in the body frame:
  ``C = m^T R^T (q - r) - d_m`` (8.35), ``Y_A = [-R m; m^T X^T R^T (q - r)]``
  (8.43).

Without rotation the same formulas hold at the fixed theta = 0 restricted to
(r_x, r_y).  Points and disks: ``C = n.x - (d + r)`` on a line, ``C = |x - v| - r``
on a corner.  In 3-D (point or sphere): ``C = n.x - (d + r)`` on a face,
``C = dist(x, line) - r`` on an edge, ``C = |x - v| - r`` on a corner; a
polyhedron's contact plane or curved surface (cylinder, cone, sphere).
Several contacts stack their cotangents; the tangent basis is the null space
of the stack (eq. 8.40 and 8.46 span the same space for one contact).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg import null_space

from .component_specs import nominal, spec
from .errors import ParameterTypeError
from .planar import rotation

__all__ = ["ComponentConstraint", "constraint_for", "stacked_constraints", "type_b_cotangent",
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
class ComponentConstraint:
    """The constraint of one contact: its component's nominal ``C`` and
    gradient (:func:`.component_specs.nominal`).

    Attributes
    ----------
    contact : Contact
    component : dict
        The component's type and nominal geometry (its spec's fields).
    dof : int
        The pose's size: 2 (x, y), 3 (x, y, theta or x, y, z).

    Examples
    --------
    >>> import numpy as np, featuregraph as fg
    >>> world = fg.load_world("point-hole")
    >>> cs = fg.compute_cspace(world)
    >>> top = constraint_for(world, cs.by_id()["E0.0.2"].contacts[0])    # the block's top
    >>> top.kind, top.value(np.array([0.0, 0.001])), top.cotangent(np.array([0.0, 0.001])).tolist()
    ('line', 0.001, [0.0, 1.0])
    >>> top.flat                                     # the same normal everywhere
    True
    >>> abs(top.tangent(np.array([0.0, 0.001]))).ravel().tolist()     # along the top
    [1.0, 0.0]
    """

    contact: object
    component: dict
    dof: int

    @property
    def kind(self) -> str:
        """The component's type (``line``, ``plane``, ``circle``, ``B``, ...)."""
        return self.component["type"]

    def _check(self, x):
        x = np.asarray(x, float)
        if x.shape != (self.dof,):
            raise ParameterTypeError(f"x must have shape ({self.dof},), got {x.shape}")
        return x

    @property
    def flat(self) -> bool:
        """Whether :meth:`cotangent` is the same at every pose (a line or plane)."""
        return spec(self.kind).flat

    def value(self, x) -> float:
        """C(g, x): signed gap, zero on the manifold, positive in free space."""
        return float(nominal(self.component, self._check(x))[0])

    def cotangent(self, x) -> np.ndarray:
        """dC/dx: the contact normal (eq. 8.36 for type B, 8.43 for type A); a
        zero vector where it is not defined (on a corner or an edge's line)."""
        return np.asarray(nominal(self.component, self._check(x))[1], float)

    def tangent(self, x) -> np.ndarray:
        """Orthonormal tangent basis (dof x dof - 1), the null space of the
        cotangent (the span of eq. 8.40 and 8.46)."""
        return null_space(self.cotangent(x)[None, :])


def constraint_for(world, contact) -> ComponentConstraint:
    """The constraint of ``contact`` in ``world`` (its kind names the component).

    Examples
    --------
    >>> import numpy as np, featuregraph as fg
    >>> world = fg.load_world("point-hole")
    >>> cs = fg.compute_cspace(world)
    >>> constraint_for(world, cs.by_id()["V0.0.0"].contacts[0]).kind
    'point'
    >>> world = fg.load_world("guarded-corner")
    >>> face = fg.compute_cspace(world).by_id()["F0.0"].contacts[0]
    >>> round(constraint_for(world, face).value(np.array([0.0, 0.0, 0.03])), 6)
    -0.125
    """
    return ComponentConstraint(contact, world.kind.nominal_component(world, contact), world.dof)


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
