"""The C-space surface of a pair of smooth features: what a curved contact stands for.

A translating convex body ``M`` touches an obstacle ``O`` where its reference
point ``x`` is on the boundary of the C-obstacle ``O (+) (-M)`` (Lozano-Perez);
where the features in contact are smooth, that boundary has a closed form.
A *feature* here is what one side of a contact lies on, named from the mesh's
recognised surfaces (:mod:`.surfaces`): one surface, or the curve where two
meet (:func:`feature_of`):

===========  ==============================================  =====================
``type``     geometry (world frame on the obstacle, body      from surfaces
             frame on the body)
===========  ==============================================  =====================
``plane``    ``normal``, ``offset`` (``n.y = d``, n outward)  one plane
``cylinder`` ``axis_point``, ``axis_direction``, ``radius``   one cylinder
``cone``     ``apex``, ``axis_direction`` (into the cone),    one cone
             ``half_angle``
``sphere``   ``center``, ``radius``                           one sphere
``line``     ``axis_point``, ``axis_direction``               two surfaces meeting
                                                              on a straight line
``circle``   ``center``, ``axis_direction``, ``radius``       two surfaces meeting
                                                              on a circle (a rim)
``corner``   (none)                                           anything else
===========  ==============================================  =====================

Curved obstacle features carry ``side``: ``"inside"`` when free space is
inside the cylinder, cone, sphere or circle (a bore, a socket, a bore's rim),
``"outside"`` otherwise.  :func:`c_surface` gives the C-space surface of an
obstacle feature against a body feature, as a constraint component's nominal
geometry (:mod:`.component_specs`: ``plane``, ``cylinder``, ``cone`` or
``sphere``, curved ones with their ``side``), or None where this module has no
closed form (the stratum then keeps its exact flat pieces):

=======================  ===================================  ===================================
obstacle                 body                                 C-space surface
=======================  ===================================  ===================================
plane ``(n, d)``         anything (its vertices' support)     plane ``n.x = d - min n.b``
cylinder, circle or line  parallel cylinder or circle (r)      cylinder about the axis shifted by
(R; a line: R = 0)                                            the body's, ``R - r`` inside /
                                                              ``R + r`` outside
cone (alpha, inside)     coaxial circle (r)                   cone, apex ``r / tan alpha`` along
                                                              the axis
sphere (R)               sphere (r)                           sphere ``R - r`` inside /
                                                              ``R + r`` outside
cylinder (outside)       plane along the axis                 plane (the support line)
sphere (outside)         plane                                plane
=======================  ===================================  ===================================
"""

from __future__ import annotations

import math

import numpy as np

from .tolerances import ANGLE_TOL, PROBE

__all__ = ["feature_of", "c_surface", "PARALLEL"]

#: ``|cos|`` of two axes at least ``1 - PARALLEL`` are parallel (a fitted axis
#: of an STL mesh, in single precision, is off by ~1e-8).
PARALLEL = PROBE * ANGLE_TOL


def _vec(v):
    return [float(x) + 0.0 for x in np.asarray(v, float)]


def _surface_feature(s, side_of):
    """One surface as a feature."""
    if s.kind == "plane":
        return {"type": "plane", "normal": _vec(s.axis), "offset": float(s.axis @ s.point)}
    side = {"side": side_of(s)}
    if s.kind == "cylinder":
        return {"type": "cylinder", "axis_point": _vec(s.point), "axis_direction": _vec(s.axis),
                "radius": float(s.radius), **side}
    if s.kind == "cone":
        return {"type": "cone", "apex": _vec(s.point), "axis_direction": _vec(s.axis),
                "half_angle": float(s.half_angle), **side}
    return {"type": "sphere", "center": _vec(s.point), "radius": float(s.radius), **side}


def _side(s):
    return "outside" if s.convex else "inside"


def feature_of(surfaces, vertices, shared, tol) -> dict:
    """The feature a contact side lies on (see the module's table).

    Parameters
    ----------
    surfaces : list of Surface
        The surfaces it lies on (one, two, or more).
    vertices : numpy.ndarray
        The mesh's vertices.
    shared : array of int
        The mesh vertices common to the surfaces (where two meet).
    tol : float
        How far a shared vertex may lie off the line or circle.

    Examples
    --------
    >>> import trimesh
    >>> from featuregraph.geometry.surfaces import smooth_surfaces
    >>> m = trimesh.creation.cylinder(radius=0.01, height=0.03, sections=32)
    >>> S = smooth_surfaces(m.vertices, m.faces, 1e-10)
    >>> side, bottom = S[0], next(s for s in S if s.kind == "plane" and s.axis[2] < 0)
    >>> feature_of([side], m.vertices, [], 1e-10)["type"]
    'cylinder'
    >>> shared = sorted(set(m.faces[list(side.triangles)].ravel()) &
    ...                 set(m.faces[list(bottom.triangles)].ravel()))
    >>> rim = feature_of([side, bottom], m.vertices, shared, 1e-9)
    >>> rim["type"], round(rim["radius"], 9), np.round(rim["center"], 12).tolist()
    ('circle', 0.01, [-0.0, 0.0, -0.015])
    """
    if len(surfaces) == 1:
        return _surface_feature(surfaces[0], _side)
    if len(surfaces) == 2 and len(shared) >= 2:
        P = np.asarray(vertices, float)[np.asarray(shared, int)]
        side = "inside" if any(s.kind != "plane" and not s.convex for s in surfaces) \
            else "outside"
        line = _line_through(P, tol)
        if line is not None:
            return {"type": "line", "axis_point": _vec(line[0]), "axis_direction": _vec(line[1])}
        axis = next((s.axis for s in surfaces if s.kind in ("cylinder", "cone")), None)
        circle = None if axis is None else _circle_through(P, axis, tol)
        if circle is not None:
            return {"type": "circle", "center": _vec(circle[0]), "axis_direction": _vec(axis),
                    "radius": float(circle[1]), "side": side}
    return {"type": "corner"}


def _line_through(P, tol):
    """``(point nearest the origin, unit direction)`` of a line through all of
    ``P``, or None."""
    c = P.mean(axis=0)
    _, sv, vt = np.linalg.svd(P - c)
    u = vt[0]
    if sv[0] <= tol or np.max(np.linalg.norm(np.cross(P - c, u), axis=1)) > tol:
        return None
    u = u if u[np.argmax(np.abs(u))] > 0 else -u
    return c - (c @ u) * u, u


def _circle_through(P, axis, tol):
    """``(centre, radius)`` of a circle about a line parallel to ``axis``
    through all of ``P`` (at least three points, on one plane across it), or None."""
    if len(P) < 3:
        return None
    h = P @ axis
    if np.ptp(h) > tol:
        return None
    # the centre: least squares on |p - c|^2 = r^2 in the plane across the axis
    a = np.cross(axis, [1.0, 0.0, 0.0] if abs(axis[0]) < 0.9 else [0.0, 1.0, 0.0])
    a /= np.linalg.norm(a)
    b = np.cross(axis, a)
    uv = np.column_stack([P @ a, P @ b])
    A = np.column_stack([2 * uv, np.ones(len(uv))])
    sol = np.linalg.lstsq(A, (uv ** 2).sum(axis=1), rcond=None)[0]
    r = math.sqrt(max(float(sol[2] + sol[:2] @ sol[:2]), 0.0))
    centre2 = sol[:2]
    if r <= tol or np.max(np.abs(np.linalg.norm(uv - centre2, axis=1) - r)) > tol:
        return None
    return centre2[0] * a + centre2[1] * b + float(np.mean(h)) * axis, r


def _parallel(u, v) -> bool:
    return abs(float(np.dot(u, v))) >= 1.0 - PARALLEL


def _round_centre(body):
    """``(a point of the axis, radius, axis)`` of a body cylinder or circle, or None."""
    if body["type"] == "cylinder":
        return np.asarray(body["axis_point"]), body["radius"], np.asarray(body["axis_direction"])
    if body["type"] == "circle":
        return np.asarray(body["center"]), body["radius"], np.asarray(body["axis_direction"])
    return None


def c_surface(obstacle, body, body_vertices):
    """The C-space surface of an obstacle feature against a body feature, as a
    constraint component's nominal geometry, or None (the module's table).

    Examples
    --------
    >>> bore = {"type": "cylinder", "axis_point": [0.0, 0.0, 0.0],
    ...         "axis_direction": [0.0, 0.0, 1.0], "radius": 0.0105, "side": "inside"}
    >>> rim = {"type": "circle", "center": [0.0, 0.0, -0.015],
    ...        "axis_direction": [0.0, 0.0, 1.0], "radius": 0.01}
    >>> c = c_surface(bore, rim, [[0.0, 0.0, -0.015]])
    >>> c["type"], round(c["radius"], 12), c["side"], c["axis_point"]
    ('cylinder', 0.0005, 'inside', [0.0, 0.0, 0.0])
    """
    kind = obstacle["type"]
    B = np.asarray(body_vertices, float)
    if kind == "plane":
        n = np.asarray(obstacle["normal"], float)
        return {"type": "plane", "normal": _vec(n),
                "offset": float(obstacle["offset"] - np.min(B @ n))}
    if body["type"] == "plane" and obstacle.get("side") == "outside" and \
            kind in ("cylinder", "sphere"):
        return _plane_on_round(obstacle, body, B)
    rb = _round_centre(body)
    if kind in ("cylinder", "circle", "line") and rb is not None and \
            not (kind == "circle" and body["type"] == "circle"):        # two rims: a torus
        u = np.asarray(obstacle["axis_direction"], float)
        if not _parallel(u, rb[2]):
            return None
        R = float(obstacle.get("radius", 0.0))
        side = obstacle.get("side", "outside")
        radius = R - rb[1] if side == "inside" else R + rb[1]
        if radius <= 0:
            return None
        p = np.asarray(obstacle.get("axis_point", obstacle.get("center")), float) - rb[0]
        return {"type": "cylinder", "axis_point": _vec(p - (p @ u) * u),
                "axis_direction": _vec(u), "radius": radius, "side": side}
    if kind == "cone" and obstacle["side"] == "inside" and body["type"] == "circle":
        u = np.asarray(obstacle["axis_direction"], float)
        if not _parallel(u, body["axis_direction"]):
            return None
        alpha = float(obstacle["half_angle"])
        apex = np.asarray(obstacle["apex"]) + (body["radius"] / math.tan(alpha)) * u - \
            np.asarray(body["center"])
        return {"type": "cone", "apex": _vec(apex), "axis_direction": _vec(u),
                "half_angle": alpha, "side": "inside"}
    if kind == "sphere" and body["type"] == "sphere":
        side = obstacle["side"]
        radius = obstacle["radius"] - body["radius"] if side == "inside" else \
            obstacle["radius"] + body["radius"]
        if radius <= 0:
            return None
        centre = np.asarray(obstacle["center"]) - np.asarray(body["center"])
        return {"type": "sphere", "center": _vec(centre), "radius": float(radius), "side": side}
    return None


def _plane_on_round(obstacle, body, B):
    """A body face on a convex cylinder (the face along its axis) or sphere:
    the C-plane of the obstacle's support in the face's inward direction."""
    n = -np.asarray(body["normal"], float)              # from the obstacle to the body
    if obstacle["type"] == "cylinder":
        u = np.asarray(obstacle["axis_direction"], float)
        if abs(float(n @ u)) > PARALLEL:
            return None
        centre = np.asarray(obstacle["axis_point"], float)
    else:
        centre = np.asarray(obstacle["center"], float)
    support = float(n @ centre) + float(obstacle["radius"])
    return {"type": "plane", "normal": _vec(n), "offset": float(support - np.min(B @ n))}
