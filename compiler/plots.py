"""Pictures (matplotlib, Agg backend): C-space slices of planar worlds."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from featuregraph.geometry.errors import InputError, Problem  # noqa: E402

__all__ = ["plot_cspace"]

_COLOURS = {"edge": "#1f77b4", "vertex": "#d62728", "B": "#1f77b4", "A": "#2ca02c",
            "flush": "#9467bd"}


def plot_cspace(world, path, theta=None):
    """Draw the obstacles and the labelled C-space slice of a planar world.

    Parameters
    ----------
    world : World
        A planar world.
    path : str
        Output file; the format follows the extension.
    theta : float, optional
        Orientation of a polygon body (default: the start orientation).
    """
    if world.dimension != 2:
        raise InputError([Problem(world.source, "dimension",
                                  "plot cspace draws planar worlds only")])
    from featuregraph.geometry.planar import slice_arrangement
    if theta is None:
        theta = float(world.start_pose[2]) if world.rotating else 0.0
    arr = slice_arrangement(world, theta=theta)
    fig, ax = plt.subplots(figsize=(7, 6), dpi=120)
    for ob in world.obstacles:
        for k, ring in enumerate(ob.rings):
            r = np.vstack([ring, ring[:1]])
            ax.fill(r[:, 0], r[:, 1], color="#bbbbbb" if k == 0 else "white", zorder=1,
                    lw=0)
            ax.plot(r[:, 0], r[:, 1], color="#777777", lw=0.8, zorder=2)
    for face in arr.faces[1:]:
        xs, ys = face.polygon.exterior.xy
        ax.fill(xs, ys, color="#fff3c4", alpha=0.9, zorder=1.5, lw=0)
    seen = set()
    for p in arr.pieces:
        types = {c.type for c in p.contacts}
        kind = "flush" if len(p.contacts) > 1 else next(iter(types))
        label = {"edge": "line contact", "vertex": "corner contact (arc/point)",
                 "B": "type B", "A": "type A", "flush": "two contacts (flush)"}[kind]
        pts = p.curve.polyline()
        lab = None if label in seen else label
        seen.add(label)
        if p.curve.kind == "point":
            ax.plot(pts[:, 0], pts[:, 1], "o", color=_COLOURS[kind], ms=5, zorder=4,
                    label=lab)
        else:
            ax.plot(pts[:, 0], pts[:, 1], color=_COLOURS[kind], lw=1.6, zorder=3, label=lab)
    corners = np.array([j.point for j in arr.corners()]).reshape(-1, 2)
    if len(corners):
        ax.plot(corners[:, 0], corners[:, 1], "k.", ms=7, zorder=5, label="two-contact corner")
    sp = world.start_pose
    ax.plot([sp[0]], [sp[1]], "*", color="#ff7f0e", ms=11, zorder=6, label="start")
    ax.set_aspect("equal")
    ax.legend(loc="upper right", fontsize=7, framealpha=0.9)
    what = f" at theta = {theta:.3f} rad" if world.moving.shape == "polygon" else ""
    ax.set_title(f"{world.name}: C-space slice{what} (reference point of the body)",
                 fontsize=9)
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
