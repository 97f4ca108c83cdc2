"""The components of a contact constraint model: one class per component ``type``.

Each class owns what its component means to the runtime: the fields a graph
file must give (checked by :mod:`.graphio`), its geometric parameters ``g``
(estimated by a linearised square-root Kalman filter,
:class:`~featuregraph.runtime.kalman.SqrtKalman`, from the nominal value and
the compiler's ``prior_cov``: the nominal-frame prior of eq. 8.69-8.70), the
constraint ``c(x; g) = 0`` with its gradients, and how it reports its
estimate.  A new constraint type is one spec, one class here and one builder
in the compiler.

The types, their fields, parameters and nominal constraints are defined once,
in :mod:`featuregraph.geometry.component_specs`; each class here takes its
``fields`` from there.
"""

from __future__ import annotations

import math

import numpy as np

from featuregraph.geometry.component_specs import SPECS, cone_gap, side_sign

from .kalman import SqrtKalman
from .slots import copy_slots

__all__ = ["Component", "COMPONENTS", "make_component", "constraint_components",
           "complement"]


def _turned(v, angle):
    """The plane vector ``v`` turned by ``angle`` (radians), as two floats."""
    c, s = math.cos(angle), math.sin(angle)
    v0, v1 = v.tolist()
    return c * v0 - s * v1, s * v0 + c * v1


def _rotated(n0, phi):
    return np.array(_turned(n0, phi))


#: A plane's residual gradient in its offset (read, never written).
_MINUS_ONE = np.array([-1.0])
_MINUS_ONE.setflags(write=False)


def _cross3(a0, a1, a2, b0, b1, b2):
    """The cross product of two 3-vectors given as floats (``numpy.cross``'s
    products and differences)."""
    return a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0


def complement(N, d):
    """Orthonormal basis of the orthogonal complement of the columns of N.

    One or two columns in two or three dimensions (what a contact frame has on
    every sample) are done in floats; QR otherwise.

    Examples
    --------
    >>> import numpy as np
    >>> T = complement(np.array([[0.0], [0.0], [1.0]]), 3)       # the plane's tangents
    >>> T.shape, np.round(np.abs(T.T @ [0.0, 0.0, 1.0]), 12).tolist()
    ((3, 2), [0.0, 0.0])
    """
    if N.size == 0:
        return np.eye(d)
    k = N.shape[1]
    if k >= d and d in (2, 3):
        # square or wider: empty unless the columns are degenerate
        M = N[:, :d]
        scale = float(np.prod(np.sqrt(np.einsum("ij,ij->j", M, M))))
        if scale > 0 and abs(float(np.linalg.det(M))) > 1e-9 * scale:
            return np.zeros((d, 0))
    if d == 3 and k == 1:
        n0, n1, n2 = N[:, 0].tolist()
        L = math.sqrt(n0 * n0 + n1 * n1 + n2 * n2)
        n0, n1, n2 = n0 / L, n1 / L, n2 / L
        a = (1.0, 0.0, 0.0) if abs(n0) < 0.9 else (0.0, 1.0, 0.0)
        t0, t1, t2 = _cross3(n0, n1, n2, *a)
        L = math.sqrt(t0 * t0 + t1 * t1 + t2 * t2)
        t0, t1, t2 = t0 / L, t1 / L, t2 / L
        u0, u1, u2 = _cross3(n0, n1, n2, t0, t1, t2)
        return np.array([[t0, u0], [t1, u1], [t2, u2]])
    if d == 3 and k == 2:
        (a0, b0), (a1, b1), (a2, b2) = N.tolist()
        c0, c1, c2 = _cross3(a0, a1, a2, b0, b1, b2)
        L = math.sqrt(c0 * c0 + c1 * c1 + c2 * c2)
        if L > 1e-9:
            return np.array([[c0 / L], [c1 / L], [c2 / L]])
    if d == 2 and k == 1:
        n0, n1 = N[:, 0].tolist()
        L = math.sqrt(n0 * n0 + n1 * n1)
        return np.array([[-n1 / L], [n0 / L]])
    Q, R = np.linalg.qr(N, mode="complete")
    rank = int(np.sum(np.abs(np.diag(R[:min(R.shape)]) if R.ndim == 2 else R) > 1e-9))
    return Q[:, rank:]


class Component:
    """One contact constraint with a linearised Kalman estimate of its geometry.

    Attributes
    ----------
    type : str
        The component type (class attribute).
    fields : dict
        Field name -> its length (``None``: a number; a tuple: any of them), as
        a graph file must give it (class attribute, from the type's spec in
        :mod:`featuregraph.geometry.component_specs`).

    Examples
    --------
    >>> import numpy as np
    >>> c = make_component({"type": "circle", "center": [0.0, 0.0], "radius": 0.01,
    ...                     "prior_cov": [[1e-8, 0.0], [0.0, 1e-8]]}, 1e-10)
    >>> value, var, gradient = c.residual(np.array([0.0, 0.012]))
    >>> round(value, 12), np.round(gradient, 12).tolist()          # 2 mm outside the circle
    (0.002, [0.0, 1.0])
    """

    type = ""
    fields: dict = {}
    #: Its normal and friction directions depend on neither the pose nor the
    #: estimate (a plane's): its constraint model's contact frame is made once.
    fixed_directions = False
    __slots__ = ("kind", "g", "kf", "radius", "axis", "n0", "pvar", "vertex", "sign",
                 "prior_inv")

    def __init__(self, comp, pos_var):
        self.kind = self.type
        self.radius, self.axis, self.n0, self.vertex = 0.0, None, None, None
        self.sign = side_sign(comp)           # -1: free space inside a curved one
        g = self.initial(comp)
        cov = np.asarray(comp.get("prior_cov", np.eye(len(g)) * 1e-8), float)
        w, V = np.linalg.eigh(0.5 * (cov + cov.T))
        S = V * np.sqrt(np.maximum(w, 0.0))[None, :]
        self.g = g
        # the prior's information (directions the graph fixes exactly: none)
        keep = w > 1e-12 * max(float(w.max()), 0.0) if len(w) else w > 0
        self.prior_inv = (V[:, keep] / w[keep]) @ V[:, keep].T
        # the position noise per coordinate (a scalar: the same for all)
        self.pvar = np.atleast_1d(np.asarray(pos_var, float))
        self.kf = SqrtKalman(g, S, float(np.mean(self.pvar)))

    def copy(self) -> "Component":
        """An independent component in this one's state (the geometry shared)."""
        new = copy_slots(self)
        new.kf = self.kf.copy()
        return new

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        if cls.type:                        # the fields from the type's one spec
            cls.fields = SPECS[cls.type].fields

    @classmethod
    def parameter_count(cls, comp) -> int:
        """Size of ``g`` for a component dict of this type."""
        return SPECS[cls.type].n_params(comp)

    def initial(self, comp) -> np.ndarray:
        """The nominal parameters (and the fixed geometry kept on ``self``)."""
        raise NotImplementedError

    def residual(self, x):
        """c(x; g) and its gradients with respect to g and to x (the latter not
        normalised: for a rotating polygon it mixes length and angle)."""
        raise NotImplementedError

    def contact(self, x):
        """A rotating polygon's contact point (world) and unit tangent at pose
        ``x``: where friction acts (types A and B)."""
        raise NotImplementedError(f"a {self.type!r} component has no contact point")

    def normal_floor(self) -> float:
        """A lower bound of the length of the translational part of the
        residual's gradient in ``x`` (:meth:`residual`'s third value) at any
        pose: 1 where it is a unit vector (round parts; a point exactly at a
        corner's centre, where it vanishes, excepted), a rotated or fixed
        normal's own length otherwise.  What bounds a push's range from below
        (:meth:`~.models.ConstraintModel.ll_bound`).

        Examples
        --------
        >>> c = make_component({"type": "line", "normal": [0.0, 1.0], "offset": 0.0,
        ...                     "prior_cov": [[0.0, 0.0], [0.0, 1e-8]]}, 1e-10)
        >>> c.normal_floor()
        1.0
        """
        if self.n0 is None:
            return 1.0
        return math.sqrt(float(self.n0 @ self.n0))

    def friction_directions(self, x, n) -> np.ndarray:
        """The directions (columns, pose space) friction can push along at this
        contact: the tangent plane of its normal ``n`` for a point, disk or
        sphere (the body translates, so the contact point moves with it)."""
        return complement(np.asarray(n, float)[:, None], len(n))

    def update(self, x):
        """Update with one position; (innovation, variance, log-likelihood in
        units of the residual's position noise, gradient with respect to x)."""
        c, J, n = self.residual(x)
        r = self._noise_var(n)
        self.kf.noise_var = r
        # linearised: 0 = c + J (g - g_hat) + noise  ->  y = J g_hat - c, psi = J
        kf = self.kf
        theta = kf.values()
        y = (float(J[0]) * theta[0] if len(theta) == 1 else float(J @ kf.theta)) - c
        nu, var, ll = kf.update(J, y)
        # dimensionless (every hypothesis's residuals in units of their noise)
        return nu, var, ll + 0.5 * math.log(r), n

    def gap_sigmas(self, x) -> float:
        """How far pose ``x`` lies off this contact, in standard deviations of
        the residual under the current estimate's uncertainty and the position
        noise: ``|c| / sqrt(J P J' + n' Sigma_x n)`` (0: on it).

        Examples
        --------
        >>> import numpy as np
        >>> c = make_component({"type": "line", "normal": [0.0, 1.0], "offset": 0.0,
        ...                     "prior_cov": [[0.0, 0.0], [0.0, 1e-6]]}, 1e-12)
        >>> round(c.gap_sigmas(np.array([0.3, 0.004])), 3)       # 4 mm off, sigma 1 mm
        4.0
        """
        c, J, n = self.residual(x)
        sj = self.kf.S.T @ J
        var = float(sj @ sj) + self._noise_var(n)
        return abs(c) / math.sqrt(var) if var > 0 else (0.0 if c == 0 else math.inf)

    def _noise_var(self, n) -> float:
        """The residual's noise: the positions' noise through its gradient ``n``."""
        return float((n * n) @ self.pvar) if self.pvar.size > 1 else \
            self.pvar[0] * float(n @ n)

    def deviation(self) -> float:
        """How far the estimate has moved from the graph's nominal geometry,
        in prior sigmas: ``sqrt((g - g0)' P0^-1 (g - g0))``.

        Examples
        --------
        >>> import numpy as np
        >>> c = make_component({"type": "circle", "center": [0.0, 0.0], "radius": 0.01,
        ...                     "prior_cov": [[1e-6, 0.0], [0.0, 1e-6]]}, 1e-10)
        >>> c.kf.theta = np.array([0.003, 0.004])               # moved 5 mm: 5 sigma
        >>> round(c.deviation(), 9)
        5.0
        """
        if len(self.g) == 1:                                    # a plane's offset
            d = self.kf.values()[0] - float(self.g[0])
            return math.sqrt(max(d * float(self.prior_inv[0, 0]) * d, 0.0))
        d = self.kf.theta - self.g
        return math.sqrt(max(float(d @ self.prior_inv @ d), 0.0))

    def estimate(self) -> dict:
        """The current estimate of the contact geometry, with its covariance."""
        key = "axis_point" if self.type == "cylinder" else "center"
        out = {"type": self.type, key: self.kf.theta.tolist(), "radius": self.radius,
               "cov": self.kf.cov.tolist()}
        if self.sign < 0:
            out["side"] = "inside"
        return out


class Line(Component):
    """A planar line ``n(phi).x = d`` (a point or disk on an edge; offset by r)."""

    type = "line"
    __slots__ = ()

    def initial(self, comp):
        self.n0 = np.asarray(comp["normal"], float)
        return np.array([0.0, float(comp["offset"])])          # (phi, d)

    def residual(self, x):
        phi, d = self.kf.values()
        n0, n1 = _turned(self.n0, phi)
        x0, x1 = x[:2].tolist()
        full = [n0, n1] + [0.0] * (len(x) - 2)
        return (n0 * x0 + n1 * x1) - d, np.array([-n1 * x0 + n0 * x1, -1.0]), np.array(full)

    def estimate(self):
        g = self.kf.theta
        return {"type": "line", "normal": _rotated(self.n0, g[0]).tolist(),
                "offset": float(g[1]), "cov": self.kf.cov.tolist()}


class Plane(Component):
    """A plane ``n.x = d`` in space (a point or sphere on a face)."""

    type = "plane"
    fixed_directions = True
    __slots__ = ()

    def initial(self, comp):
        self.n0 = np.asarray(comp["normal"], float)
        return np.array([float(comp["offset"])])                # (d,)

    def residual(self, x):
        return float(self.n0 @ x) - self.kf.values()[0], _MINUS_ONE, self.n0

    def estimate(self):
        return {"type": "plane", "normal": self.n0.tolist(), "offset": float(self.kf.theta[0]),
                "cov": self.kf.cov.tolist()}


class _Round(Component):
    """``|x - c| - r``: a disk or sphere on a corner, a point on a corner."""

    __slots__ = ()

    def initial(self, comp):
        self.radius = float(comp.get("radius", 0.0))
        return np.asarray(comp["center"], float).copy()

    def residual(self, x):
        r = x - self.kf.theta
        L = math.sqrt(float(r @ r)) or 1e-300          # numpy's norm of a vector
        u = (self.sign / L) * r
        return self.sign * (L - self.radius), -u, u


class Circle(_Round):
    """A disk on a corner: the arc ``|x - c| = r`` in the plane."""

    type = "circle"
    __slots__ = ()


class Point(_Round):
    """A point robot on a corner (2-D or 3-D)."""

    type = "point"
    __slots__ = ()


class Sphere(_Round):
    """A sphere on a corner in space (``|x - c| = r``); a ball on a ball, or
    in a socket (``side`` inside: ``r - |x - c|``)."""

    type = "sphere"
    __slots__ = ()


class Cylinder(Component):
    """A point or sphere on an edge in space: ``|(x - p) x u| = r``; a round
    peg beside an edge or a post, or in a bore (``side`` inside:
    ``r - |(x - p) x u|``)."""

    type = "cylinder"
    __slots__ = ()

    def initial(self, comp):
        u = np.asarray(comp["axis_direction"], float)
        self.axis = u / np.linalg.norm(u)
        self.radius = float(comp["radius"])
        return np.asarray(comp["axis_point"], float).copy()

    def residual(self, x):
        r = x - self.kf.theta
        radial = r - (r @ self.axis) * self.axis
        L = math.sqrt(float(radial @ radial)) or 1e-300
        u = (self.sign / L) * radial
        return self.sign * (L - self.radius), -u, u


class Cone(Component):
    """A round rim in a conical chamfer or seat (free space inside): ``h
    sin(alpha) - rho cos(alpha)`` about the apex ``g`` (the spec's)."""

    type = "cone"
    __slots__ = ()

    def initial(self, comp):
        u = np.asarray(comp["axis_direction"], float)
        self.axis = u / np.linalg.norm(u)
        self.radius = float(comp["half_angle"])             # the half-angle
        return np.asarray(comp["apex"], float).copy()

    def residual(self, x):
        c, grad = cone_gap(self.kf.theta, self.axis, self.radius, x)
        return c, -grad, grad

    def normal_floor(self):
        # sin(alpha) u - cos(alpha) (radial unit): 1, or sin(alpha) on the axis
        return abs(math.sin(self.radius))

    def estimate(self):
        return {"type": "cone", "apex": self.kf.theta.tolist(),
                "axis_direction": self.axis.tolist(), "half_angle": self.radius,
                "side": "inside", "cov": self.kf.cov.tolist()}


class TypeB(Component):
    """A moving vertex on an obstacle edge (eq. 8.33 in the form of eq. 8.39):
    ``C = n(phi).r + a1 sin(theta) + a2 cos(theta) - d``."""

    type = "B"
    __slots__ = ()

    def initial(self, comp):
        self.n0 = np.asarray(comp["n"], float)
        self.vertex = np.asarray(comp["moving_vertex"], float)
        return np.array([0.0, float(comp["d"]), *map(float, comp["a"])])

    def residual(self, x):
        phi, d, a1, a2 = self.kf.values()
        n0, n1 = _turned(self.n0, phi)
        xs = x.tolist()
        th = _angle(x)
        st, ct = math.sin(th), math.cos(th)
        val = (n0 * xs[0] + n1 * xs[1]) + a1 * st + a2 * ct - d
        grad_x = np.array([n0, n1, a1 * ct - a2 * st]) if len(xs) > 2 else np.array([n0, n1])
        return val, np.array([-n1 * xs[0] + n0 * xs[1], -1.0, st, ct]), grad_x

    def friction_directions(self, x, n):
        return _contact_wrench(self, x)

    def contact(self, x):
        xs = x.tolist()
        th = _angle(x)
        ct, st = math.cos(th), math.sin(th)
        n = _turned(self.n0, self.kf.values()[0])
        p0, p1 = self.vertex.tolist()
        c = (xs[0] + ct * p0 - st * p1, xs[1] + st * p0 + ct * p1)
        return c, (-n[1], n[0])


def _contact_wrench(comp, x):
    """A polygon contact's friction direction: its tangent at the contact point
    with the moment it has about the pose's reference point, ``(t, (c - r) x t)``."""
    (cx, cy), (tx, ty) = comp.contact(x)
    if len(x) < 3:
        return np.array([[tx], [ty]])                               # (x, y): no moment
    x0, x1 = x[:2].tolist()
    rx, ry = cx - x0, cy - x1
    return np.array([[tx], [ty], [rx * ty - ry * tx]])


def _angle(x) -> float:
    """A polygon pose's angle: ``x[2]``, or 0 for a translating polygon's (x, y)."""
    return float(x[2]) if len(x) > 2 else 0.0


class TypeA(Component):
    """An obstacle vertex ``q`` on a moving edge ``(m, d_m)`` (eq. 8.35):
    ``C = m . R(theta)^T (q - r) - d_m``, estimated: ``q``."""

    type = "A"
    __slots__ = ()

    def initial(self, comp):
        self.n0 = np.asarray(comp["n"], float)
        self.radius = float(comp["d"])
        return np.asarray(comp["obstacle_vertex"], float).copy()

    def residual(self, x):
        xs = x.tolist()
        r0, r1 = _turned(self.n0, _angle(x))                    # R(theta) m
        q0, q1 = self.kf.values()
        e0, e1 = q0 - xs[0], q1 - xs[1]                         # q - r
        val = (r0 * e0 + r1 * e1) - self.radius
        # d/dtheta of (R m).rel: (X R m).rel
        dth = -r1 * e0 + r0 * e1
        grad = np.array([-r0, -r1, dth]) if len(xs) > 2 else np.array([-r0, -r1])
        return val, np.array([r0, r1]), grad

    def friction_directions(self, x, n):
        return _contact_wrench(self, x)

    def contact(self, x):
        nw = _turned(self.n0, _angle(x))
        c0, c1 = self.kf.values()
        return (c0, c1), (-nw[1], nw[0])


#: Component type -> its class.
COMPONENTS = {cls.type: cls for cls in (Line, Plane, Circle, Point, Sphere, Cylinder,
                                         Cone, TypeB, TypeA)}


def make_component(comp, pos_var) -> Component:
    """The estimator of one component dict of a graph's constraint model.

    Examples
    --------
    >>> c = make_component({"type": "line", "normal": [0.0, 1.0], "offset": 0.0,
    ...                     "prior_cov": [[0.0, 0.0], [0.0, 1e-8]]}, 1e-10)
    >>> round(c.residual(np.array([0.3, 0.002]))[0], 12)
    0.002
    """
    return COMPONENTS[comp["type"]](comp, pos_var)


def constraint_components(model):
    """The estimable components of a constraint model (empty for null).

    Examples
    --------
    >>> constraint_components({"type": "null"})
    []
    >>> [c["type"] for c in constraint_components({"components": [{"type": "line"}]})]
    ['line']
    """
    return [c for c in model.get("components", []) if c["type"] in COMPONENTS]
