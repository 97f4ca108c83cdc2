"""Back-projection partitions of free space under one action (thesis Def. 5.4, Fig 5.4).

Two free-space points are *equivalent under an action* when the same contact
partitions can be reached from both (Def. 5.4); the classes are the index-set
partitions ``F_I = (cap_{i in I} B_i) minus (cup_{i not in I} B_i)`` of the weak
back-projections ``B_i``.  They matter because free space is otherwise one
node: after a body slides off an edge the observer must know which contacts
can come next (Fig 5.3 against Fig 5.4).

Computed here for planar translating bodies (points, disks, polygons without
rotation), with the cone model of generalized-damper uncertainty that Fig 5.4
uses (nominal obstacles, command directions across the cone):

1. the free part of a box around the obstacles and start is the box minus the
   C-obstacles (the obstacles themselves for a point, buffered by the radius
   for a disk, Minkowski sums with the reflected body for a polygon);
2. free-space motion of a damper is a straight line along ``B^-1 F``, so the
   first contact from a grid point along each of ``rays`` directions spread
   over the cone is a ray cast against that boundary;
3. the partitions reachable from a boundary point are found by a damper
   rollout from it (pymunk, :mod:`.damper`), followed through every exit into
   free space by another ray; a generalized damper has no memory (its motion
   depends on the position only), so every boundary cell a rollout passes over
   gets the rest of that rollout's reach set and is never simulated again;
4. a grid point's index set is the union over the cone's rays; cells with the
   same set are one partition ``F_I``; specks smaller than ``min_cells`` join
   their neighbours' most common set.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import shapely

from .damper import DamperSimulation, RolloutSample, rollout_duration, trajectory
from .labels import Labeller, labelled_steps

__all__ = ["FreePartition", "backproject_action", "c_obstacles", "cone_rays",
           "supports_backprojection"]


def supports_backprojection(world) -> bool:
    """Back-projection partitions are computed for planar translating bodies.

    Examples
    --------
    >>> import numpy as np, featuregraph as fg
    >>> world = fg.load_world("point-hole")
    >>> supports_backprojection(world), supports_backprojection(fg.load_world("peg-in-hole"))
    (True, False)
    """
    return world.kind.backprojects


def cone_rays(world, action, rays=None):
    """Directions (unit vectors) and their forces evenly spread across the cone.

    Parameters
    ----------
    rays : int, optional
        Number of directions (odd, the axis included); default one per 5
        degrees of the cone's width, at least 3.

    Examples
    --------
    >>> import numpy as np, featuregraph as fg
    >>> world = fg.load_world("point-hole")
    >>> dirs, forces = cone_rays(world, "down", 3)               # across the 10 degree cone
    >>> dirs.round(6).tolist()
    [[-0.173648, -0.984808], [0.0, -1.0], [0.173648, -0.984808]]
    """
    F = np.asarray(world.actions[action], float)
    alpha = math.radians(world.cone_half_angle_deg)
    if rays is None:
        rays = 1 + 2 * max(1, math.ceil(world.cone_half_angle_deg / 5.0))
    angles = np.linspace(-alpha, alpha, int(rays)) if rays > 1 else np.zeros(1)
    forces = []
    for a in angles:
        c, s = math.cos(a), math.sin(a)
        f = F.copy()
        f[0], f[1] = c * F[0] - s * F[1], s * F[0] + c * F[1]
        forces.append(f)
    v = [f[:2] / np.asarray(world.damping, float)[:2] for f in forces]
    dirs = [x / np.linalg.norm(x) for x in v]
    return np.array(dirs), forces


def c_obstacles(world):
    """The union of the C-obstacles of a planar translating body (shapely): the
    world kind's (:meth:`~featuregraph.geometry.kinds.WorldKind.c_obstacles`).

    Examples
    --------
    >>> import numpy as np, featuregraph as fg
    >>> world = fg.load_world("point-hole")
    >>> round(c_obstacles(world).area, 8)                      # a point: the block itself
    0.0029
    """
    return world.kind.c_obstacles(world)


@dataclass
class FreePartition:
    """The partition of one free-space component under one action.

    Attributes
    ----------
    action, manifold : str
        The action and the free component (manifold id).
    tiles : list of (numpy.ndarray, float, numpy.ndarray)
        One grid per connected part of the component: lower-left corner, cell
        size, and the ``(nx, ny)`` index into ``sets`` of every cell (-1
        outside the part).
    sets : list of frozenset
        The index set (reachable contact manifolds) of each partition.

    Examples
    --------
    >>> import numpy as np, featuregraph as fg
    >>> world = fg.load_world("point-hole")
    >>> cs = fg.compute_cspace(world)
    >>> part = backproject_action(world, cs, "down", cells=16)["free#0"]
    >>> sorted(sorted(s) for s in part.sets)[:3]
    [[], ['E0.0.1', 'E0.0.2', 'V0.0.2'], ['E0.0.2']]
    """

    action: str
    manifold: str
    tiles: list = field(default_factory=list)
    sets: list = field(default_factory=list)

    def locate(self, xy, reach=3):
        """The partition holding ``xy`` (the nearest labelled cell within
        ``reach`` cells of a tile), or None."""
        x = np.asarray(xy[:2], float)
        best, bestd = None, math.inf
        for origin, cell, labels in self.tiles:
            ij = np.floor((x - origin) / cell).astype(int)
            nx, ny = labels.shape
            for di in range(-reach, reach + 1):
                for dj in range(-reach, reach + 1):
                    i, j = ij[0] + di, ij[1] + dj
                    if 0 <= i < nx and 0 <= j < ny and labels[i, j] >= 0:
                        d = (di * di + dj * dj) * cell * cell
                        if d < bestd:
                            best, bestd = int(labels[i, j]), d
        return best

    def cells(self, k):
        """Number of grid cells of partition ``k``."""
        return sum(int(np.count_nonzero(lab == k)) for _, _, lab in self.tiles)

    def area(self, k):
        return sum(int(np.count_nonzero(lab == k)) * c * c for _, c, lab in self.tiles)

    def region(self, k):
        """Partition ``k`` as a shapely (multi)polygon: the union of its cells."""
        boxes = []
        for origin, cell, labels in self.tiles:
            ii, jj = np.nonzero(labels == k)
            x0 = origin[0] + ii * cell
            y0 = origin[1] + jj * cell
            boxes.extend(shapely.box(x0, y0, x0 + cell, y0 + cell))
        return shapely.union_all(boxes)


def _first_hits(P, d, A, B, tmin, chunk=2048):
    """First crossing of rays ``P + t d`` (t > tmin) with segments AB: (t, segment)."""
    e = B - A
    den = d[0] * e[:, 1] - d[1] * e[:, 0]
    ok = np.abs(den) > 1e-300
    T = np.full(len(P), np.inf)
    J = np.full(len(P), -1)
    for s in range(0, len(P), chunk):
        Q = P[s:s + chunk]
        AP = A[None, :, :] - Q[:, None, :]
        with np.errstate(divide="ignore", invalid="ignore"):
            t = (AP[..., 0] * e[None, :, 1] - AP[..., 1] * e[None, :, 0]) / den
            u = (AP[..., 0] * d[1] - AP[..., 1] * d[0]) / den
        valid = ok[None, :] & (t > tmin) & (u >= -1e-12) & (u <= 1 + 1e-12)
        t = np.where(valid, t, np.inf)
        j = np.argmin(t, axis=1)
        T[s:s + chunk] = t[np.arange(len(Q)), j]
        J[s:s + chunk] = np.where(np.isfinite(T[s:s + chunk]), j, -1)
    return T, J


def backproject_action(world, cs, action, cells=64, rays=None, min_cells=4,
                       persist=3, progress=None):
    """The back-projection partitions of every free component under ``action``.

    Parameters
    ----------
    world : World
        A planar translating world (see :func:`supports_backprojection`).
    cs : CSpace
    action : str
    cells : int
        Grid cells along the longer side of the box.
    rays : int, optional
        Directions across the cone (see :func:`cone_rays`).
    min_cells : int
        Smaller specks of one index set join their neighbours.
    persist : int
        Free steps that count as leaving contact.
    progress : callable, optional
        ``progress(done, total)`` over the rays.

    Returns
    -------
    dict
        Free manifold id -> :class:`FreePartition` (components with grid cells).

    Examples
    --------
    >>> import numpy as np, featuregraph as fg
    >>> world = fg.load_world("point-hole")
    >>> cs = fg.compute_cspace(world)
    >>> parts = backproject_action(world, cs, "down", cells=16)
    >>> list(parts), len(parts["free#0"].sets)
    (['free#0'], 5)
    """
    free = [m for m in cs.manifolds if m.is_free]
    cob = c_obstacles(world)
    pts = [np.asarray(ob.rings[0]) for ob in world.obstacles]
    s3 = 4 * np.asarray(world.start_sigma[:2])
    pts += [world.start_pose[:2] - s3, world.start_pose[:2] + s3]
    allp = np.vstack(pts)
    margin = 0.1 * world.scale + world.moving.radius
    if world.moving.vertices is not None:
        margin += float(np.max(np.linalg.norm(world.moving.vertices, axis=1)))
    lo, hi = allp.min(0) - margin, allp.max(0) + margin
    box = shapely.box(*lo, *hi)
    parts = list(shapely.get_parts(box.difference(cob)))
    h_box = float(max(hi - lo)) / cells
    # boundary segments of the free parts; those on the box are escapes
    segA, segB, esc = [], [], []
    eps = world.tol.length
    for part in parts:
        for ring in (part.exterior, *part.interiors):
            c = np.asarray(ring.coords)
            a, b = c[:-1], c[1:]
            segA.append(a)
            segB.append(b)
            on = lambda p: (np.abs(p[:, 0] - lo[0]) < eps) | (np.abs(p[:, 0] - hi[0]) < eps) | \
                (np.abs(p[:, 1] - lo[1]) < eps) | (np.abs(p[:, 1] - hi[1]) < eps)
            same = ((np.abs(a[:, 0] - b[:, 0]) < eps) | (np.abs(a[:, 1] - b[:, 1]) < eps))
            esc.append(on(a) & on(b) & same)
    A, B, ESC = np.vstack(segA), np.vstack(segB), np.concatenate(esc)
    # which free manifold each part belongs to
    bounded = [(m.id, shapely.Polygon(m.geometry["polygon"][0], m.geometry["polygon"][1:]))
               for m in free if m.geometry.get("bounded") and "polygon" in m.geometry]
    unbounded = [m.id for m in free if not m.geometry.get("bounded")]
    owner = []
    for part in parts:
        mid = None
        for bid, poly in bounded:
            if poly.intersection(part).area > 0.5 * part.area:
                mid = bid
        if mid is None and unbounded:
            mid = unbounded[0]
        owner.append(mid)

    dirs, forces = cone_rays(world, action, rays)
    lab = Labeller(world, cs.manifolds, world.tol.label)
    zero = np.zeros((len(world.obstacles), 3))
    hmin = min([h_box] + [math.sqrt(p.area / (cells * cells / 3.0)) for p in parts])
    hb = 0.5 * hmin                                # boundary bucket size
    step0 = 0.1 * world.kind.outline(world).size   # the damper's step (DamperSimulation)
    memo = [dict() for _ in dirs]
    busy = [set() for _ in dirs]
    duration = rollout_duration(world, action)      # the cone's rays share the command's speed

    def bucket(p):
        return (int(math.floor(p[0] / hb)), int(math.floor(p[1] / hb)))

    shared = []

    def simulation(sample):
        """One pymunk space for every boundary rollout (the nominal obstacles),
        restarted per rollout: the same rollouts as new simulations, bit for
        bit, without rebuilding the segments (a rollout is done with it before
        the next begins: the recursion below starts after its loop)."""
        if shared:
            shared[0].restart(sample)
        else:
            shared.append(DamperSimulation(world, sample))
        return shared[0]

    def reach_from(k, hit_point, back, depth=0):
        """Reach set of a rollout that meets the boundary at ``hit_point``."""
        key = bucket(hit_point)
        got = memo[k].get(key)
        if got is not None:
            return got
        if depth > 50:
            return frozenset()
        memo[k][key] = frozenset()                 # in progress: no cycles
        busy[k].add(key)
        d = dirs[k]
        sample = RolloutSample(np.asarray(hit_point, float) - d * back, zero, forces[k])
        sim = simulation(sample)
        step = float(np.linalg.norm(sim.v_d[:2])) * sim.dt
        lab.tol = max(world.tol.label, step)
        lab.gap_tol = world.tol.label
        lab.vertex_tol = 1.05 * sim.rho if sim.rho > 0 else None
        labels, keys = [], []                 # persistent contact states, their buckets
        passed = []                           # every bucket passed in contact, its state
        seen_contact, exit_pose, known = False, None, frozenset()
        cand, run, cand_pose = None, 0, None
        # a damper's velocity depends on its position only: once still, still for
        # good, so a few still steps are a rest here
        steps = trajectory(sim, duration, rest_time=0.0, speed_tol=1e-3,
                           min_rest_steps=persist)
        for i, _, pose, _, at_rest, _, escaped, touch in labelled_steps(steps, sim, lab):
            mid = "free" if touch is None else lab.manifold_of(touch, pose)
            if mid == cand:
                run += 1
            else:
                cand, run, cand_pose = mid, 1, pose
            if run == persist:
                if not mid.startswith("free"):
                    seen_contact = True
                    labels.append(mid)
                    keys.append(bucket(cand_pose))
                elif seen_contact:
                    exit_pose = cand_pose
                    break
            if seen_contact and not mid.startswith("free"):
                # memoryless damper: a cell already done gives the rest of the set
                kk = bucket(pose)
                if kk != key and kk in memo[k] and kk not in busy[k]:
                    known = memo[k][kk]
                    break
                if not passed or passed[-1][0] != kk:
                    passed.append((kk, len(labels) - 1))
            if at_rest or escaped:
                break
        cont = known
        if exit_pose is not None:
            T, J = _first_hits(exit_pose[None, :2], d, A, B, 3 * lab.tol)
            if J[0] >= 0 and not ESC[J[0]]:
                p = exit_pose[:2] + T[0] * d
                cont = reach_from(k, p, min(3 * step, 0.5 * T[0]), depth + 1)
        acc = set(cont)
        suffix = [None] * len(labels)
        for j in range(len(labels) - 1, -1, -1):
            acc.add(labels[j])
            suffix[j] = frozenset(acc)
        for kk, j in list(zip(keys, range(len(keys)))) + passed:
            if kk not in memo[k] and j >= 0:
                memo[k][kk] = suffix[j]
        out = frozenset(acc)
        memo[k][key] = out
        busy[k].discard(key)
        return out

    result = {}
    total = len(parts) * len(dirs)
    done = 0
    for pi, part in enumerate(parts):
        mid = owner[pi]
        if mid is None:
            continue
        # a grid per part, fine enough for at least ``cells`` squared / 3 cells in it
        h = min(h_box, math.sqrt(part.area / (cells * cells / 3.0)))
        plo = np.asarray(part.bounds[:2])
        nx, ny = (max(1, int(math.ceil(x))) for x in (np.asarray(part.bounds[2:]) - plo) / h)
        GX, GY = np.meshgrid(plo[0] + (np.arange(nx) + 0.5) * h,
                             plo[1] + (np.arange(ny) + 0.5) * h, indexing="ij")
        inside = shapely.contains_xy(part, GX, GY)
        P = np.stack([GX[inside], GY[inside]], 1)
        if len(P) == 0:
            continue
        sets = [set() for _ in range(len(P))]
        for k, d in enumerate(dirs):
            T, J = _first_hits(P, d, A, B, world.tol.rounding)
            for n in np.argsort(T, kind="stable")[::-1]:
                # farthest first: a long ray's rollout covers the cells nearer ones hit
                if J[n] < 0 or ESC[J[n]]:
                    continue
                hit = P[n] + T[n] * d
                sets[n] |= reach_from(k, hit, min(3 * step0, 0.5 * T[n]))
            done += 1
            if progress is not None:
                progress(done, total)
        labels = np.full((nx, ny), -1, int)
        uniq = sorted({frozenset(s) for s in sets}, key=lambda s: (len(s), sorted(s)))
        index = {s: i for i, s in enumerate(uniq)}
        labels[inside] = [index[frozenset(s)] for s in sets]
        labels = _merge_specks(labels, min_cells)
        fp = result.setdefault(mid, FreePartition(action, mid))
        base = {s: i for i, s in enumerate(fp.sets)}
        tile = np.full((nx, ny), -1, int)
        for v in np.unique(labels[labels >= 0]):
            st = uniq[int(v)]
            if st not in base:
                base[st] = len(fp.sets)
                fp.sets.append(st)
            tile[labels == v] = base[st]
        fp.tiles.append((plo.copy(), h, tile))
    # canonical numbering: by set size, then members
    for fp in result.values():
        order = sorted(range(len(fp.sets)), key=lambda i: (len(fp.sets[i]), sorted(fp.sets[i])))
        remap = np.empty(len(order) + 1, int)
        remap[-1] = -1
        for new, old in enumerate(order):
            remap[old] = new
        fp.tiles = [(o, c, remap[lab]) for o, c, lab in fp.tiles]
        fp.sets = [fp.sets[i] for i in order]
    return result


def _merge_specks(labels, min_cells):
    """Reassign connected specks smaller than ``min_cells`` to the most common
    neighbouring label (repeated until none is left or nothing changes)."""
    from scipy import ndimage
    labels = labels.copy()
    for _ in range(10):
        changed = False
        for v in np.unique(labels):
            if v < 0:
                continue
            comp, n = ndimage.label(labels == v, structure=np.ones((3, 3)))
            sizes = ndimage.sum(np.ones_like(comp), comp, index=np.arange(1, n + 1))
            for c in np.nonzero(sizes < min_cells)[0] + 1:
                cells = comp == c
                ring = ndimage.binary_dilation(cells, structure=np.ones((3, 3))) & ~cells
                neigh = labels[ring]
                neigh = neigh[(neigh >= 0) & (neigh != v)]
                if len(neigh):
                    vals, counts = np.unique(neigh, return_counts=True)
                    labels[cells] = vals[np.argmax(counts)]
                    changed = True
        if not changed:
            break
    return labels
