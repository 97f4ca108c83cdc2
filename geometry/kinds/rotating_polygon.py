"""A polygon that translates and rotates in the plane (pose x, y, theta).

C-space: the ruled surfaces of the type A and B contacts (eq. 8.33, 8.35) with
their theta-intervals, their two-contact curves and three-contact points
(:mod:`..rotating`); constraints in the parameters of eq. 8.39.  Its trace
columns carry the angle and the torque.
"""

from __future__ import annotations

import numpy as np

from .planar_polygon import PlanarPolygon, polygon_start_problems

__all__ = ["RotatingPolygon"]


class RotatingPolygon(PlanarPolygon):
    """``{"shape": "polygon", "vertices": [...], "rotation": true}`` in 2-D.

    Examples
    --------
    >>> import numpy as np, featuregraph as fg
    >>> world = fg.load_world("triangle-block")
    >>> world.kind.body_angle(np.array([0.0, 0.1, 0.25])), world.kind.force_columns
    (0.25, ('fx', 'fy', 'tau'))
    """

    name = "rotating-polygon"
    position_columns = ("x", "y", "theta")
    force_columns = ("fx", "fy", "tau")
    rotates = True
    backprojects = False
    cspace_picture = "slice"

    @classmethod
    def matches(cls, doc):
        mv = doc["moving"]
        return doc["dimension"] == 2 and mv["shape"] == "polygon" and \
            bool(mv.get("rotation", False))

    def body_angle(self, pose):
        return float(pose[2])

    def pose_from_frame(self, position, quat_xyzw):
        """x, y and the angle about z (unwrapped along the sequence: no 2 pi
        jumps).

        Examples
        --------
        >>> import numpy as np
        >>> kind = RotatingPolygon()
        >>> q = [[0, 0, np.sin(1.5), np.cos(1.5)], [0, 0, np.sin(-1.5), np.cos(-1.5)]]
        >>> np.round(kind.pose_from_frame(np.zeros((2, 3)), q)[:, 2], 6)   # 3 rad, then -3
        array([3.      , 3.283185])
        """
        q = np.atleast_2d(np.asarray(quat_xyzw, float))
        x, y, z, w = q.T
        yaw = np.arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
        out = np.empty((len(q), 3))
        out[:, :2] = np.asarray(position, float)[:, :2]
        out[:, 2] = np.unwrap(yaw) if len(yaw) > 1 else yaw
        return out

    def frame_from_pose(self, pose):
        position, quat = super().frame_from_pose(pose)
        half = 0.5 * np.atleast_2d(np.asarray(pose, float))[:, 2]
        quat[:, 2], quat[:, 3] = np.sin(half), np.cos(half)
        return position, quat

    def generalized_from_wrench(self, force, torque):
        return np.column_stack([np.asarray(force, float)[:, :2],
                                np.asarray(torque, float)[:, 2]])

    def wrench_from_generalized(self, generalized):
        g = np.atleast_2d(np.asarray(generalized, float))
        force, torque = super().wrench_from_generalized(g[:, :2])
        torque[:, 2] = g[:, 2]
        return force, torque

    def body_speed(self, world, v):
        """The translation's speed plus the turn's at the rim (turning is motion)."""
        return super().body_speed(world, v) + abs(float(v[2])) * self.rim(world)

    def cspace(self, world, progress=None, **options):
        from ..rotating import rotating_cspace
        return rotating_cspace(world, progress=progress, **options)

    def start_problems(self, world, tol):
        return polygon_start_problems(world, tol, float(world.start_pose[2]))

    def free_inside(self, world, tol):
        return None
