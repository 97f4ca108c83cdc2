"""The force/torque sensor's frame: from a measured wrench to the world's
generalized force, and back.

A real sensor reports the wrench ``(f_s, tau_s)`` in its own frame, mounted on
the tool at the world's ``sensor.mount`` (``xyz``, ``rpy``: the sensor frame in
the moving body's frame).  The observer's models (thesis §4.2, eq. 4.9: the
generalized force ``J^T f``) need the contact force in the world frame and the
torque about the body's reference point (the pose's origin).  With the body's
orientation ``R_wb`` at that instant,

    R_ws = R_wb R_bs,   f = R_ws f_s,   tau_ref = R_ws tau_s + (R_wb p_bs) x f

(``p_bs`` the mount's origin in the body frame: the moment of ``f`` applied at
the sensor's origin about the reference point).  A planar world keeps
``f_x, f_y`` and, for a rotating body, ``tau_z``; a spatial point or sphere
keeps ``f``.  :meth:`SensorFrame.to_sensor` is the inverse, used to write
simulated traces as a real sensor would have recorded them.

Rotations are :class:`scipy.spatial.transform.Rotation`; ``rpy`` is roll,
pitch, yaw about the fixed axes x, y, z (ROS REP 103: ``R = Rz(y) Ry(p) Rx(r)``).
"""

from __future__ import annotations

import math

import numpy as np
from scipy.spatial.transform import Rotation

from featuregraph.geometry.errors import ParameterValueError

__all__ = ["SensorFrame", "mount_rotation"]


def mount_rotation(rpy) -> Rotation:
    """The rotation of roll, pitch, yaw about the fixed axes x, y, z.

    Examples
    --------
    >>> import numpy as np
    >>> r = mount_rotation([np.pi, 0.0, np.pi / 2])      # upside down, turned 90 deg
    >>> np.round(r.apply([1.0, 0.0, 0.0]), 12) + 0.0
    array([0., 1., 0.])
    """
    return Rotation.from_euler("xyz", np.asarray(rpy, float))


class SensorFrame:
    """Wrenches between the sensor's frame and a world's generalized forces.

    Parameters
    ----------
    kind : WorldKind
        The world's kind: which components of the world-frame wrench are its
        generalized force (:meth:`~featuregraph.geometry.kinds.base.WorldKind.generalized_from_wrench`).
    mount : dict or None
        The world's ``sensor.mount``: ``{"xyz": [...], "rpy": [...]}``, the
        origin in the same length unit as the wrenches' torques (None: the
        sensor frame is the body frame).

    Examples
    --------
    A sensor upside down (roll pi) and turned 90 degrees (yaw), 1 cm above the
    body's origin, on a body in the world's orientation: a push of 1 N along
    the sensor's x is a push along the world's y.

    >>> import numpy as np
    >>> import featuregraph as fg
    >>> kind = fg.load_world("point-hole").kind
    >>> sf = SensorFrame(kind, {"xyz": [0.0, 0.0, 0.01], "rpy": [np.pi, 0.0, np.pi / 2]})
    >>> q = np.array([[0.0, 0.0, 0.0, 1.0]])
    >>> np.round(sf.to_world(q, [[1.0, 0.0, 0.0]], [[0.0, 0.0, 0.0]]), 12) + 0.0
    array([[0., 1.]])
    >>> f, tau = sf.to_sensor(q, [[0.0, 1.0]])
    >>> np.round(f, 12) + 0.0
    array([[1., 0., 0.]])
    """

    def __init__(self, kind, mount=None):
        mount = mount or {"xyz": [0.0, 0.0, 0.0], "rpy": [0.0, 0.0, 0.0]}
        self.kind = kind
        self.offset = np.asarray(mount["xyz"], float)
        if self.offset.shape != (3,) or not np.isfinite(self.offset).all():
            raise ParameterValueError("SensorFrame: mount.xyz needs 3 finite numbers")
        rpy = np.asarray(mount["rpy"], float)
        if rpy.shape != (3,) or not np.isfinite(rpy).all():
            raise ParameterValueError("SensorFrame: mount.rpy needs 3 finite numbers")
        self.rotation = mount_rotation(rpy)
        self._r_bs = self.rotation.as_matrix().tolist()
        self._p_bs = self.offset.tolist()

    def _world(self, quat_xyzw):
        r_wb = Rotation.from_quat(np.atleast_2d(np.asarray(quat_xyzw, float)))
        return r_wb, r_wb * self.rotation

    def to_world(self, quat_xyzw, force_s, torque_s) -> np.ndarray:
        """The world's generalized forces, shape (n, dof), of wrenches measured
        in the sensor frame (each (n, 3)) with the body's orientations (n, 4)
        as quaternions ``(x, y, z, w)``."""
        r_wb, r_ws = self._world(quat_xyzw)
        f = r_ws.apply(np.atleast_2d(np.asarray(force_s, float)))
        tau = r_ws.apply(np.atleast_2d(np.asarray(torque_s, float)))
        tau = tau + np.cross(r_wb.apply(self.offset), f)
        return self.kind.generalized_from_wrench(f, tau)

    def to_sensor(self, quat_xyzw, generalized) -> tuple:
        """The wrench ``(force, torque)`` in the sensor frame, each (n, 3), that
        :meth:`to_world` maps onto ``generalized`` (n, dof), with no components
        the world does not model (a planar world's f_z and torques about x and y
        at the reference point are 0)."""
        f, tau_ref = self.kind.wrench_from_generalized(generalized)
        r_wb, r_ws = self._world(quat_xyzw)
        tau_s = tau_ref - np.cross(r_wb.apply(self.offset), f)
        return r_ws.inv().apply(f), r_ws.inv().apply(tau_s)

    def wrench_one(self, quat_xyzw, force_s, torque_s) -> tuple:
        """One sample of :meth:`to_world`'s first step, in Python floats (the
        per-sample path of a control loop: no arrays built): the world-frame
        force and the torque about the reference point, each a list of 3."""
        x, y, z, w = quat_xyzw
        n = 1.0 / math.sqrt(x * x + y * y + z * z + w * w)
        x, y, z, w = x * n, y * n, z * n, w * n
        r_wb = ((1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)),
                (2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)),
                (2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)))
        b = self._r_bs
        r_ws = [[sum(r_wb[i][k] * b[k][j] for k in range(3)) for j in range(3)]
                for i in range(3)]
        f = [sum(r_ws[i][k] * force_s[k] for k in range(3)) for i in range(3)]
        t = [sum(r_ws[i][k] * torque_s[k] for k in range(3)) for i in range(3)]
        r = [sum(r_wb[i][k] * self._p_bs[k] for k in range(3)) for i in range(3)]
        return f, [t[0] + r[1] * f[2] - r[2] * f[1], t[1] + r[2] * f[0] - r[0] * f[2],
                   t[2] + r[0] * f[1] - r[1] * f[0]]
