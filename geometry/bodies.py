"""The bodies of a world: the moving body and the fixed obstacles (plain records).

:mod:`.world` builds them from a validated file; the world kinds
(:mod:`.kinds`) read them, and a kind that solves its C-space as another
kind's (a translating polyhedron as a point among C-obstacles) builds them
too.  Index conventions are in :mod:`.world`'s docstring.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:                 # the world's loader makes them; the runtime needs no shapely
    from shapely.geometry import Polygon

__all__ = ["BOX_FACES", "MovingBody", "Obstacle2D", "Obstacle3D", "rpy_matrix"]

#: Triangles of a box, vertex ``i = 4*bx + 2*by + bz``, wound outward.
BOX_FACES = np.array([
    [0, 1, 3], [0, 3, 2],  # -x
    [4, 6, 7], [4, 7, 5],  # +x
    [0, 4, 5], [0, 5, 1],  # -y
    [2, 3, 7], [2, 7, 6],  # +y
    [0, 2, 6], [0, 6, 4],  # -z
    [1, 5, 7], [1, 7, 3],  # +z
], dtype=np.int64)


def rpy_matrix(rpy) -> np.ndarray:
    """Rotation matrix ``Rz(yaw) @ Ry(pitch) @ Rx(roll)`` for ``rpy`` in radians.

    Examples
    --------
    >>> import numpy as np
    >>> np.round(rpy_matrix([0.0, 0.0, np.pi / 2]) @ [1.0, 0.0, 0.0], 12).tolist()
    [0.0, 1.0, 0.0]
    """
    r, p, y = (float(v) for v in rpy)
    cr, sr, cp, sp, cy, sy = (math.cos(r), math.sin(r), math.cos(p), math.sin(p),
                              math.cos(y), math.sin(y))
    rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return rz @ ry @ rx


@dataclass(frozen=True)
class MovingBody:
    """The moving body.

    Attributes
    ----------
    shape : {"point", "disk", "polygon", "sphere", "box", "polyhedron"}
    radius : float
        Disk/sphere radius; 0 for points, polygons and polyhedra.
    vertices : numpy.ndarray or None
        Polygon vertices in the body frame, shape ``(n, 2)``, file order; a
        polyhedron's ``(n, 3)`` (a box's 8 in the order of :data:`BOX_FACES`,
        centred on the body frame's origin).
    rotation : bool
        Whether a polygon body may rotate (C-space is then (x, y, theta)).
    faces : numpy.ndarray or None
        A polyhedron's triangles ``(m, 3)``, wound outward (a box's
        :data:`BOX_FACES`).

    Examples
    --------
    >>> import featuregraph as fg
    >>> body = fg.load_world("peg-in-hole").moving
    >>> body.shape, body.rotation, len(body.vertices) >= 3
    ('polygon', True, True)
    """

    shape: str
    radius: float = 0.0
    vertices: np.ndarray | None = None
    rotation: bool = False
    faces: np.ndarray | None = None


@dataclass(frozen=True)
class Obstacle2D:
    """A fixed planar polygon with optional holes.

    Attributes
    ----------
    name : str
    rings : list of numpy.ndarray
        Ring 0 is the outer boundary, ring ``k`` is hole ``k-1``; each
        ``(n, 2)`` in file order (any orientation).
    polygon : shapely.Polygon
        The same region as a shapely polygon.

    Examples
    --------
    >>> import featuregraph as fg
    >>> ob = fg.load_world("point-hole").obstacles[0]
    >>> ob.name, len(ob.rings), round(ob.polygon.area, 6)
    ('block-with-hole', 1, 0.0029)
    """

    name: str
    rings: list
    polygon: Polygon

    @property
    def points(self) -> np.ndarray:
        """The outer ring's vertices (what bounds the obstacle)."""
        return self.rings[0]

    def centroid(self) -> np.ndarray:
        """The area centroid (what a pose error rotates the obstacle about)."""
        c = self.polygon.centroid
        return np.array([c.x, c.y])


@dataclass(frozen=True)
class Obstacle3D:
    """A fixed closed polyhedron.

    Attributes
    ----------
    name : str
    kind : {"box", "faces", "mesh"}
    vertices : numpy.ndarray
        ``(n, 3)`` world coordinates, index convention in the module docstring.
    faces : numpy.ndarray
        ``(m, 3)`` triangles wound outward.

    Examples
    --------
    >>> import featuregraph as fg
    >>> from featuregraph.worlds import bundled_world_paths
    >>> spatial = [n for n in bundled_world_paths() if fg.load_world(n).dimension == 3]
    >>> ob = fg.load_world(spatial[0]).obstacles[0]
    >>> ob.vertices.shape[1], ob.faces.shape[1]
    (3, 3)
    """

    name: str
    kind: str
    vertices: np.ndarray
    faces: np.ndarray

    @property
    def points(self) -> np.ndarray:
        """The polyhedron's vertices (what bounds the obstacle)."""
        return self.vertices

    def centroid(self) -> np.ndarray:
        """The volume centroid (what a pose error rotates the obstacle about)."""
        return np.asarray(self.trimesh().center_mass, float)

    def trimesh(self):
        """A ``trimesh.Trimesh`` on the same vertices and faces (no reordering)."""
        import trimesh
        return trimesh.Trimesh(self.vertices, self.faces, process=False)
