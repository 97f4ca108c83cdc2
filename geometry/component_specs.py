"""One spec per constraint component type: what the graph file holds, and what it means.

A contact's constraint model is a list of *components* (the graph file's
``models[].components``), each of one ``type``.  The compiler writes them
(:data:`featuregraph.compiler.components.BUILDERS`, one builder per type) and
the runtime estimates them (:data:`featuregraph.runtime.components.COMPONENTS`,
one class per type).  This module is where a type is defined, once: its
fields (what a graph file must give), its estimated parameters, and its
nominal constraint ``c(x) = 0`` with its gradient in the pose (the contact's
normal, pointing into free space), from the fields alone.  Both sides take
their fields and parameter counts from here, and the test suite checks that
the three registries have the same types and that each runtime estimator,
started at the nominal parameters, gives the spec's constraint and normal.

=============  =============================  =====================================
``type``       parameters ``g``               nominal ``c(x)``
=============  =============================  =====================================
``line``       ``(phi, d)``                   ``n.x - offset`` (eq. 4.1)
``plane``      ``(d,)``                       ``n.x - offset``
``circle``     the centre (2)                 ``|x - center| - radius``
``point``      the corner (2 or 3)            ``|x - center|``
``sphere``     the centre (3)                 ``|x - center| - radius``
``cylinder``   a point of the axis (3)        ``|(x - p) x u| - radius``
``cone``       the apex (3)                   ``h sin(alpha) - rho cos(alpha)``
``B``          ``(phi, d, a1, a2)``           ``n.r + a1 sin th + a2 cos th - d`` (8.39)
``A``          the obstacle vertex (2)        ``m.R(th)^T (q - r) - d`` (8.35)
=============  =============================  =====================================

``sphere``, ``cylinder`` and ``cone`` take an optional ``side``:
``"outside"`` (free space outside: a sphere on a corner or an edge, a peg
beside a post; the default) or ``"inside"`` (free space inside: a peg in a
bore, its rim in a chamfer); inside, ``c`` changes sign so that it stays
positive in free space.  A cone's ``h`` is the height along its axis ``u``
(from the apex into the cone) and ``rho`` the distance from the axis; near its
surface ``c`` is the distance to it (positive inside).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

__all__ = ["ComponentSpec", "SPECS", "SIDES", "spec", "nominal", "side_sign", "cone_gap",
           "rotation"]


@dataclass(frozen=True)
class ComponentSpec:
    """One constraint component type.

    Attributes
    ----------
    type : str
        The ``type`` a graph file's component carries.
    fields : dict
        Field name -> its length (``None``: a number; a tuple: any of them).
    parameters : tuple of str
        Names of the estimated parameters ``g`` (empty: the centre's
        coordinates, as many as it has).
    constraint : callable
        ``constraint(comp, x) -> (c, gradient)``: the nominal constraint at
        pose ``x`` and its gradient in ``x`` (the contact normal, into free
        space; for a rotating polygon it mixes length and angle).
    doc : str
        What the component is.
    optional : dict
        Optional field name -> the values it may take.
    flat : bool
        The gradient is the same at every pose (a line or plane: ``c`` is
        affine in ``x``).

    Examples
    --------
    >>> SPECS["plane"].fields, SPECS["plane"].n_params({}), SPECS["plane"].flat
    ({'normal': 3, 'offset': None}, 1, True)
    """

    type: str
    fields: dict
    parameters: tuple
    constraint: Callable
    doc: str
    optional: dict = field(default_factory=dict)
    flat: bool = False

    def n_params(self, comp) -> int:
        """Size of ``g`` for one component dict of this type."""
        return len(self.parameters) if self.parameters else len(comp["center"])


def _angle(x):
    return float(x[2]) if len(x) > 2 else 0.0


def _flat(comp, x):
    n = np.asarray(comp["normal"], float)
    grad = np.zeros(len(x))
    grad[:len(n)] = n
    return float(n @ np.asarray(x, float)[:len(n)]) - float(comp["offset"]), grad


def side_sign(comp) -> float:
    """+1 when free space is outside a curved component (the default), -1 inside.

    Examples
    --------
    >>> side_sign({"type": "cylinder"}), side_sign({"type": "cone", "side": "inside"})
    (1.0, -1.0)
    """
    return -1.0 if comp.get("side", "outside") == "inside" else 1.0


def _round(comp, x):
    c = np.asarray(comp["center"], float)
    r = np.asarray(x, float)[:len(c)] - c
    L = float(np.linalg.norm(r))
    s = side_sign(comp)
    return s * (L - float(comp.get("radius", 0.0))), s * r / (L or 1e-300)


def _cylinder(comp, x):
    u = np.asarray(comp["axis_direction"], float)
    u = u / np.linalg.norm(u)
    r = np.asarray(x, float) - np.asarray(comp["axis_point"], float)
    radial = r - (r @ u) * u
    L = float(np.linalg.norm(radial))
    s = side_sign(comp)
    return s * (L - float(comp["radius"])), s * radial / (L or 1e-300)


def cone_gap(apex, u, alpha, x) -> tuple:
    """``(c, gradient)`` of a cone with free space inside: ``h sin(alpha) -
    rho cos(alpha)`` (see the module) and its gradient in ``x``.

    Examples
    --------
    >>> c, g = cone_gap(np.zeros(3), np.array([0.0, 0.0, 1.0]), math.pi / 4,
    ...                 np.array([0.0, 0.0, 1.0]))
    >>> round(c, 12), g.round(12).tolist()            # on the axis, 1 above the apex
    (0.707106781187, [0.0, 0.0, 0.707106781187])
    """
    w = np.asarray(x, float) - apex
    h = float(w @ u)
    radial = w - h * u
    rho = float(np.linalg.norm(radial))
    sa, ca = math.sin(alpha), math.cos(alpha)
    out = radial / rho if rho > 0 else np.zeros(3)
    return h * sa - rho * ca, sa * u - ca * out


def _cone(comp, x):
    u = np.asarray(comp["axis_direction"], float)
    c, grad = cone_gap(np.asarray(comp["apex"], float), u / np.linalg.norm(u),
                       float(comp["half_angle"]), x)
    s = -side_sign(comp)
    return s * c, s * grad


def rotation(theta: float) -> np.ndarray:
    """Planar rotation R(theta), eq. 8.30.

    Examples
    --------
    >>> import numpy as np
    >>> np.round(rotation(np.pi / 2), 12).tolist()
    [[0.0, -1.0], [1.0, 0.0]]
    """
    c, s = math.cos(theta), math.sin(theta)
    return np.array([[c, -s], [s, c]])


_X = np.array([[0.0, -1.0], [1.0, 0.0]])          # the cross-product matrix of eq. 8.36


def _type_b(comp, x):
    # C = n.(R p + r) - d (eq. 8.33; = n.r + a1 sin th + a2 cos th - d, 8.39), Y_B (8.36)
    n = np.asarray(comp["n"], float)
    p = np.asarray(comp["moving_vertex"], float)
    x = np.asarray(x, float)
    R = rotation(_angle(x))
    value = float(n @ (R @ p + x[:2]) - float(comp["d"]))
    return value, np.concatenate([n, [n @ _X @ R @ p]])[:len(x)]


def _type_a(comp, x):
    # C = m^T R^T (q - r) - d_m (eq. 8.35), Y_A = [-R m; m^T X^T R^T (q - r)] (8.43)
    m = np.asarray(comp["n"], float)
    q = np.asarray(comp["obstacle_vertex"], float)
    x = np.asarray(x, float)
    R = rotation(_angle(x))
    rel = q - x[:2]
    value = float(m @ (R.T @ rel) - float(comp["d"]))
    return value, np.concatenate([-R @ m, [m @ _X.T @ R.T @ rel]])[:len(x)]


#: The values of a curved component's ``side``.
SIDES = ("outside", "inside")

#: Component type -> its spec.
SPECS = {s.type: s for s in (
    ComponentSpec("line", {"normal": 2, "offset": None}, ("phi", "d"), _flat,
                  "a planar line n(phi).x = d: a point or disk on an edge (offset by r)",
                  flat=True),
    ComponentSpec("plane", {"normal": 3, "offset": None}, ("d",), _flat,
                  "a plane n.x = d: a point or sphere on a face, a polyhedron's contact plane",
                  flat=True),
    ComponentSpec("circle", {"center": 2, "radius": None}, ("cx", "cy"), _round,
                  "a disk on a corner: the arc |x - c| = r"),
    ComponentSpec("point", {"center": (2, 3)}, (), _round,
                  "a point robot on a corner (2-D or 3-D)"),
    ComponentSpec("sphere", {"center": 3, "radius": None}, ("cx", "cy", "cz"), _round,
                  "a sphere on a corner in space; a ball on a ball, or in a socket",
                  {"side": SIDES}),
    ComponentSpec("cylinder", {"axis_point": 3, "axis_direction": 3, "radius": None},
                  ("px", "py", "pz"), _cylinder,
                  "a point or sphere on an edge in space: |(x - p) x u| = r; a round "
                  "peg beside an edge or post, or in a bore", {"side": SIDES}),
    ComponentSpec("cone", {"apex": 3, "axis_direction": 3, "half_angle": None},
                  ("ax", "ay", "az"), _cone,
                  "a round rim in a conical chamfer or seat", {"side": ("inside",)}),
    ComponentSpec("B", {"n": 2, "d": None, "a": 2, "moving_vertex": 2},
                  ("phi", "d", "a1", "a2"), _type_b,
                  "a moving vertex on an obstacle edge (eq. 8.33, 8.39)"),
    ComponentSpec("A", {"n": 2, "d": None, "obstacle_vertex": 2}, ("qx", "qy"), _type_a,
                  "an obstacle vertex on a moving edge (eq. 8.35)"),
)}


def spec(type_) -> ComponentSpec:
    """The spec of one component type; a ``KeyError`` naming the known ones.

    Examples
    --------
    >>> spec("cylinder").parameters
    ('px', 'py', 'pz')
    """
    try:
        return SPECS[type_]
    except KeyError:
        raise KeyError(f"unknown constraint component type {type_!r} "
                       f"(known: {', '.join(SPECS)})") from None


def nominal(comp, x) -> tuple:
    """``(c, normal)``: a component dict's nominal constraint at pose ``x``.

    Examples
    --------
    >>> nominal({"type": "sphere", "center": [0.0, 0.0, 0.0], "radius": 0.01},
    ...         np.array([0.0, 0.0, 0.03]))
    (0.019999999999999997, array([0., 0., 1.]))
    """
    return spec(comp["type"]).constraint(comp, x)
