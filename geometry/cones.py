"""Commanded directions uniform in the controller's cone (the generalized
damper's direction error, thesis §4.3: ``cone_half_angle_deg``)."""

from __future__ import annotations

import math

import numpy as np

__all__ = ["cone_direction", "cone_direction_3d"]


def cone_direction(force, half_angle_deg, u):
    """Rotate the translational part of ``force`` by an angle uniform in the cone.

    Parameters
    ----------
    force : array_like
        Commanded generalized force (2 or 3 components; a torque is kept).
    half_angle_deg : float
        The controller's cone half-angle.
    u : float
        A uniform draw in [0, 1).

    Examples
    --------
    >>> import numpy as np
    >>> f = cone_direction(np.array([1.0, 0.0]), 30.0, 0.5)     # the middle of the cone
    >>> np.round(f, 12).tolist()
    [1.0, 0.0]
    """
    f = np.asarray(force, float).copy()
    a = math.radians(half_angle_deg) * (2.0 * u - 1.0)
    c, s = math.cos(a), math.sin(a)
    f[0], f[1] = c * f[0] - s * f[1], s * f[0] + c * f[1]
    return f


def cone_direction_3d(force, half_angle_deg, u1, u2):
    """A spatial force of the same magnitude, its direction uniform over the
    spherical cap of the cone about ``force``.

    Parameters
    ----------
    force : array_like
        Commanded force (3 components).
    half_angle_deg : float
        The controller's cone half-angle.
    u1, u2 : float
        Uniform draws in [0, 1): ``cos`` of the polar angle is uniform on
        ``[cos a, 1]`` (equal areas of the cap), the azimuth uniform.

    Examples
    --------
    >>> import numpy as np
    >>> f = cone_direction_3d(np.array([0.0, 0.0, -2.0]), 10.0, 0.3, 0.8)
    >>> round(float(np.linalg.norm(f)), 12), bool(f[2] < -1.9)
    (2.0, True)
    """
    f = np.asarray(force, float).copy()
    mag = float(np.linalg.norm(f[:3]))
    if mag == 0.0:
        return f
    axis = f[:3] / mag
    cos_t = 1.0 - u1 * (1.0 - math.cos(math.radians(half_angle_deg)))
    sin_t = math.sqrt(max(0.0, 1.0 - cos_t * cos_t))
    phi = 2.0 * math.pi * u2
    a = np.array([1.0, 0.0, 0.0]) if abs(axis[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    e1 = np.cross(axis, a)
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(axis, e1)
    f[:3] = mag * (cos_t * axis + sin_t * (math.cos(phi) * e1 + math.sin(phi) * e2))
    return f
