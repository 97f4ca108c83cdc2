"""Pictures (matplotlib, Agg backend): C-space slices, feature graphs and the
back-projection partitions of free space."""

from __future__ import annotations

import textwrap

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from featuregraph.geometry.cspace import compute_cspace  # noqa: E402
from featuregraph.geometry.errors import InputError, Problem  # noqa: E402
from featuregraph.geometry.formats import check_output_path  # noqa: E402
from featuregraph.geometry.planar import slice_arrangement  # noqa: E402
from featuregraph.geometry.world import world_from_dict  # noqa: E402

from .graph import model_ids  # noqa: E402
from .graphview import layered_layout, summary_graph  # noqa: E402
from .htmlview import write_graph_html  # noqa: E402
from .names import contact_phrases  # noqa: E402

__all__ = ["plot_cspace", "plot_graph", "plot_backprojection", "picture_suffixes"]


def picture_suffixes() -> set:
    """File endings matplotlib can write (``.png``, ``.svg``, ``.pdf``, ...).

    Examples
    --------
    >>> {".png", ".svg", ".pdf"} <= picture_suffixes()
    True
    """
    from matplotlib.figure import Figure
    return {"." + k for k in Figure().canvas.get_supported_filetypes()}


def _check_picture(path):
    check_output_path(path, picture_suffixes(), "picture")


def _check_action(graph, action, function):
    if action is not None and action not in graph.actions:
        raise InputError([Problem(f"{function}()", "action", f"no action named {action!r} "
                                  f"(the graph has {', '.join(graph.actions)})")])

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
        Orientation of a rotating polygon body (default: the start
        orientation).  A 3-D world is drawn in perspective: obstacles, the
        boundaries of the contact patches, the two-contact curves and the
        multi-contact points.

    Raises
    ------
    InputError
        A path matplotlib cannot write, or a ``theta`` that is not finite or
        given for a world that does not rotate.

    Examples
    --------
    >>> import os, tempfile
    >>> import featuregraph as fg
    >>> path = os.path.join(tempfile.mkdtemp(), "maze.png")
    >>> plot_cspace(fg.load_world("gearshift-maze"), path)
    >>> os.path.getsize(path) > 10000
    True
    """
    _check_picture(path)
    if theta is not None:
        import math
        if isinstance(theta, bool) or not isinstance(theta, (int, float)) or \
                not math.isfinite(theta):
            raise InputError([Problem("plot_cspace()", "theta", f"must be a finite angle in "
                                      f"radians, got {theta!r}")])
        if not world.rotating:
            raise InputError([Problem("plot_cspace()", "theta", f"{world.source} is not a "
                                      "rotating polygon world: its C-space has no theta to "
                                      "slice at")])
    return _CSPACE_PICTURES[world.kind.cspace_picture](world, path, theta)


def _planar_axes(world):
    """A figure with the world's obstacles (holes white)."""
    fig, ax = plt.subplots(figsize=(7, 6), dpi=120)
    for ob in world.obstacles:
        for k, ring in enumerate(ob.rings):
            r = np.vstack([ring, ring[:1]])
            ax.fill(r[:, 0], r[:, 1], color="#bbbbbb" if k == 0 else "white", zorder=1,
                    lw=0)
            ax.plot(r[:, 0], r[:, 1], color="#777777", lw=0.8, zorder=2)
    return fig, ax


def _plot_cspace_planar(world, path, theta=None):
    """A translating body: the C-space's manifolds coloured by their models."""
    fig, ax = _planar_axes(world)
    _draw_models(world, ax)
    return _finish_planar(world, ax, fig, path, None)


def _plot_cspace_slice(world, path, theta=None):
    """A rotating polygon: the exact slice of its C-space at ``theta`` (default:
    the start pose's angle)."""
    theta = float(world.start_pose[2]) if theta is None else theta
    fig, ax = _planar_axes(world)
    arr = slice_arrangement(world, theta=theta)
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
    return _finish_planar(world, ax, fig, path, theta)


def _draw_models(world, ax):
    """Colour each manifold by the constraint model the compiler gives it (like
    thesis Figs 9.6/9.7) and label it with its id, the one the graph's nodes
    carry (``ID|f``, ``ID|m``)."""
    cs = compute_cspace(world)
    ids = model_ids(world, cs)
    order = sorted(set(ids.values()), key=lambda m: int(m[1:]))
    cmap = plt.get_cmap("tab20")
    colour = {m: cmap(k % 20) for k, m in enumerate(order)}
    for m in cs.manifolds:
        geo = m.geometry
        if m.is_free and geo.get("bounded"):
            ring = np.asarray(geo["polygon"][0])
            ax.fill(ring[:, 0], ring[:, 1], color="#fff3c4", alpha=0.9, zorder=1.5, lw=0)
    corners = np.array([m.geometry["point"] for m in cs.manifolds
                        if m.dimension == 0 and len(m.contacts) >= 2]).reshape(-1, 2)
    if len(corners):
        ax.plot(corners[:, 0], corners[:, 1], "k.", ms=7, zorder=5, label="two-contact corner")
    for m in cs.manifolds:
        geo = m.geometry
        mid = ids[m.id]
        if geo["type"] == "segment":
            P = np.array([geo["start"], geo["end"]])
        elif geo["type"] == "arc":
            a = np.linspace(geo["start_angle"], geo["end_angle"], 48)
            P = np.asarray(geo["center"]) + geo["radius"] * np.stack([np.cos(a), np.sin(a)], 1)
        else:
            continue
        ax.plot(P[:, 0], P[:, 1], color=colour[mid], lw=2.0, zorder=3,
                ls="--" if geo["type"] == "arc" else "-")
        c = P[len(P) // 2] if len(P) > 2 else P.mean(axis=0)
        ax.annotate(m.id, c, fontsize=5, color="#333333", zorder=7, ha="center", va="center")
    ax.plot([], [], color="#555555", lw=2, label=f"{len(order) - 1} constraint models "
            "(colour); label: manifold id (graph nodes ID|f, ID|m)")
    ax.plot([], [], color="#555555", lw=2, ls="--", label="curved contact (arc)")


def _finish_planar(world, ax, fig, path, theta):
    sp = world.start_pose
    ax.plot([sp[0]], [sp[1]], "*", color="#ff7f0e", ms=11, zorder=6, label="start")
    ax.set_aspect("equal")
    what = "" if theta is None else f" at theta = {theta:.3f} rad"
    ax.set_title(f"{world.name}: C-space slice{what} (reference point of the body)",
                 fontsize=9)
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    # the legend below the axes (inside, it would cover the manifolds' labels), and
    # the picture cut to what is drawn (a wide, flat world leaves empty bands)
    fig.tight_layout()
    below = 46.0 / (72.0 * fig.get_size_inches()[1])   # under the ticks and the x label
    fig.legend(*ax.get_legend_handles_labels(), loc="upper center", ncol=2, fontsize=7,
               frameon=False, bbox_to_anchor=(0.5, ax.get_position().y0 - below))
    fig.savefig(path, bbox_inches="tight")
    plt.close(fig)


def _plot_cspace_3d(world, path, theta=None):
    cs = compute_cspace(world)
    lo = np.min([ob.vertices.min(0) for ob in world.obstacles], axis=0)
    hi = np.max([ob.vertices.max(0) for ob in world.obstacles], axis=0)
    views = [((lo + hi) / 2, (hi - lo).max() / 2, "")]
    near = _near_start(world, cs)
    if near is not None and _zoom_worth(near[1], views[0][1]):    # small features: zoom in too
        scaled = np.ptp(np.broadcast_to(near[1], (3,))) > 0
        views.append((*near, " near the start" + (" (axes not to scale)" if scaled else "")))
    fig = plt.figure(figsize=(8 * len(views), 6.5), dpi=120 if len(views) == 1 else 100)
    for k, (centre, half, where) in enumerate(views):
        ax = fig.add_subplot(1, len(views), k + 1, projection="3d")
        view = (centre - half, centre + half)
        for set_lim, c, h in zip((ax.set_xlim, ax.set_ylim, ax.set_zlim), centre,
                                 np.broadcast_to(half, (3,))):
            set_lim(c - h, c + h)
        _draw_cspace_3d(ax, world, cs, clip=view if k > 0 else None, view=view)
        ax.set_xlabel("x")
        ax.set_ylabel("y")
        ax.set_zlabel("z")
        ax.legend(loc="upper left", fontsize=7)
        ax.set_title(f"{world.name}: C-space of the {world.moving.shape} (its reference "
                     f"point){where}", fontsize=9)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


#: The zoomed view of a 3-D C-space holds the corners and the two-contact
#: curves' ends up to this many times the nearest one's distance from the start.
NEAR_START_REACH = 3.0
#: ... each axis at least this fraction of the longest (not to scale).
NEAR_START_ASPECT = 6.0


#: Zoom in where the box round the start is, in volume, below the scene's
#: cube shrunk this many times per side.
NEAR_START_ZOOM = 4.0


def _zoom_worth(half, scene_half) -> bool:
    """Whether a zoomed view of half sides ``half`` shows more than the scene's:
    their geometric mean below ``scene_half / NEAR_START_ZOOM``."""
    return float(np.prod(np.broadcast_to(half, (3,)))) ** (1 / 3) < scene_half / NEAR_START_ZOOM


def _near_start(world, cs):
    """``(centre, half sides per axis)`` of a box round the corners and the
    ends of the two-contact curves within ``NEAR_START_REACH`` of the nearest
    one to the start pose (round parts meet in curves, not corners), or None
    if there are none."""
    start = np.asarray(world.start_pose, float)[:3]
    ends = {0: ("point",), 1: ("start", "end")}
    P = np.array([geo[k] for m, geo in _drawn_pieces(cs) for k in ends.get(m.dimension, ())
                  if k in geo], float).reshape(-1, 3)
    if not len(P):
        return None
    d = np.linalg.norm(P - start, axis=1)
    P = np.vstack([P[d <= NEAR_START_REACH * d.min()], start])
    lo, hi = P.min(axis=0), P.max(axis=0)          # a bore is tall and thin: per axis
    return (lo + hi) / 2, 0.6 * np.maximum(hi - lo, (hi - lo).max() / NEAR_START_ASPECT)


def _draw_cspace_3d(ax, world, cs, clip=None, view=None):
    """Obstacles, manifolds (faces, creases, corners), start and body on ``ax``;
    ``clip``, the ``(lo, hi)`` corners of a zoomed view, keeps the lines inside
    the axes' limits and fills only the face pieces wholly inside them;
    ``view``, the axes' limits, keeps the labels inside them."""
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    kw = {"axlim_clip": True} if clip is not None else {}

    def fill(B):
        return clip is None or bool(np.all((B >= clip[0]) & (B <= clip[1])))

    for ob in [] if clip is not None else world.obstacles:
        tris = ob.vertices[ob.faces]
        ax.add_collection3d(Poly3DCollection(tris, facecolor="#bbbbbb", alpha=0.18,
                                             edgecolor="#999999", linewidths=0.2), **kw)
    seen = set()

    def lab(name):
        if name in seen:
            return None
        seen.add(name)
        return name

    for m, geo in _drawn_pieces(cs):
        if m.dimension == 2 and m.contacts:
            B = np.asarray(geo["boundary"])
            name, colour = _PATCH_STYLE.get(frozenset(c.type for c in m.contacts),
                                            _MIXED_PATCH)
            if not m.members:              # a smooth stratum's seams are not drawn
                ax.plot(B[:, 0], B[:, 1], B[:, 2], color=colour, lw=0.6, label=lab(name),
                        **kw)
            if fill(B):
                ax.add_collection3d(Poly3DCollection(
                    [B], facecolor=colour, alpha=0.25 if m.members else 0.12,
                    edgecolor="none", label=lab(name) if m.members else None))
        elif m.dimension == 1:
            P = np.asarray(geo["points"] if "points" in geo else [geo["start"], geo["end"]])
            ax.plot(P[:, 0], P[:, 1], P[:, 2], color="black", lw=1.6,
                    label=lab("two-contact curve"), **kw)
        elif m.dimension == 0 and len(m.contacts) >= 2:
            x, y, z = geo["point"]
            ax.scatter([x], [y], [z], color="#2ca02c", s=30, depthshade=False,
                       label=lab("multi-contact point"), **kw)
    _label_patches(ax, world, cs, fill, view)
    sp = world.start_pose
    ax.scatter([sp[0]], [sp[1]], [sp[2]], marker="*", color="#ff7f0e", s=90,
               label="start", **kw)
    if world.kind.body_solid:            # the body at its start pose, as a wire frame
        V = np.asarray(world.moving.vertices, float) + sp[:3]
        for a, b in {tuple(sorted((int(t[i]), int(t[(i + 1) % 3]))))
                     for t in world.moving.faces for i in range(3)}:
            ax.plot(*zip(V[a], V[b]), color="#ff7f0e", lw=0.8, **kw)


#: Contact types whose patches are too thin to carry a label (a crease's
#: cylinder, a corner's sphere): the patches beside them name the obstacle.
_UNLABELLED_TYPES = frozenset({"edge", "vertex", "edge-edge", "line", "circle"})


#: At most this many patch labels in one view, the largest patches'.
MAX_PATCH_LABELS = 18


def _label_patches(ax, world, cs, fill, view=None):
    """Name each drawn face patch as the graph's node labels do
    (:func:`~featuregraph.compiler.names.contact_phrases`: ``table top``,
    ``body flat on wall-a +x side``), once per name, on its largest patch,
    inside ``view`` (the axes' limits, :func:`_label_point`: a patch reaching
    out of the picture is named where it can be seen)."""
    ax.computed_zorder = False          # the labels over the translucent patches
    best = {}
    for m, geo in _drawn_pieces(cs):
        if m.dimension != 2 or not m.contacts or \
                any(c.type in _UNLABELLED_TYPES for c in m.contacts):
            continue
        B = np.asarray(geo["boundary"], float)
        if not fill(B):
            continue
        phrases = contact_phrases(world, [c.to_json() for c in m.contacts])
        if len(phrases) != 1:           # where flush faces meet: their own labels say it
            continue
        text = phrases[0]
        size = float(np.prod(np.sort(np.ptp(B, axis=0))[1:]))
        if size > best.get(text, (-1.0,))[0]:
            best[text] = (size, _label_point(ax, B, view))
    lead = "body flat on "               # a box in a corner: every label says it
    cut = len(lead) if len(best) > 1 and all(t.startswith(lead) for t in best) else 0
    if cut:
        ax.plot([], [], ls="", label="label: the face the body lies flat on")
    largest = sorted(best, key=lambda t: -best[t][0])[:MAX_PATCH_LABELS]
    for text, (_, (x, y, z)) in sorted((t, best[t]) for t in largest):
        ax.text(x, y, z, "\n".join(textwrap.wrap(text[cut:], 28)), fontsize=6, ha="center",
                va="center", zorder=8, bbox={"boxstyle": "round,pad=0.15", "fc": "white",
                                             "ec": "none", "alpha": 0.7})


def _label_point(ax, B, view):
    """Where a patch's label goes: the middle of its boundary ``B``; where that
    falls outside the picture, the middle of the boundary's points inside
    ``view`` (the axes' limits), else the middle pulled inside it (a tenth of
    the view from its edge)."""
    mid = B.mean(axis=0)
    if view is None or _in_picture(ax, mid):
        return mid
    lo, hi = view
    inside = np.all((B >= lo) & (B <= hi), axis=1)
    if inside.any():
        return B[inside].mean(axis=0)
    margin = 0.1 * (hi - lo)
    return np.clip(mid, lo + margin, hi - margin)


def _in_picture(ax, point, margin=0.08):
    """Whether a 3-D point projects inside the axes' box, ``margin`` of its
    width and height from the edges (a label there is not cut)."""
    from mpl_toolkits.mplot3d import proj3d
    x, y, _ = proj3d.proj_transform(*point, ax.get_proj())
    X, Y = ax.transData.transform((x, y))
    b = ax.bbox
    mx, my = margin * b.width, margin * b.height
    return b.x0 + mx <= X <= b.x1 - mx and b.y0 + my <= Y <= b.y1 - my


def _drawn_pieces(cs):
    """``(manifold, geometry)`` to draw: each manifold's own, or a smooth
    stratum's pieces of its own dimension (not the seams between them)."""
    for m in cs.manifolds:
        for p in m.pieces:
            if p.dimension == m.dimension:
                yield m, p.geometry


#: A 3-D face manifold's contact types -> its legend entry and colour.
_PATCH_STYLE = {
    frozenset({"face"}): ("face patch", "#1f77b4"),
    frozenset({"edge"}): ("edge cylinder", "#d62728"),
    frozenset({"vertex"}): ("corner sphere", "#ff7f0e"),
    frozenset({"vertex-face"}): ("body vertex on a face", "#1f77b4"),
    frozenset({"face-vertex"}): ("obstacle vertex on a body face", "#9467bd"),
    frozenset({"edge-edge"}): ("edge on edge", "#d62728"),
    frozenset({"vertex-face", "face-vertex"}): ("face on face", "#17becf"),
    frozenset({"plane"}): ("on a flat surface", "#1f77b4"),
    frozenset({"cylinder"}): ("round side on a cylinder", "#2ca02c"),
    frozenset({"cone"}): ("round rim on a cone", "#e377c2"),
    frozenset({"line"}): ("round side on an edge", "#d62728"),
    frozenset({"circle"}): ("on a round rim", "#bcbd22"),
    frozenset({"sphere"}): ("on a sphere", "#ff7f0e"),
}
#: ... and of a face where flush obstacles' contacts of different kinds meet.
_MIXED_PATCH = ("contacts of several kinds on one plane", "#8c564b")

#: ``world.kind.cspace_picture`` -> what ``plot cspace`` draws.
_CSPACE_PICTURES = {"planar": _plot_cspace_planar, "slice": _plot_cspace_slice,
                    "spatial": _plot_cspace_3d}

_HF_LETTER = {"stationary": "S", "moving-free": "MF", "moving-contact": "MC", "impact": "I"}
#: Above this many groups the graph picture leaves the path edges out.
CROWDED_GROUPS = 40


def _group_text(grp, graph):
    """Two lines: the group's label and what it holds."""
    if grp.kind == "free" and len(grp.members) > 2:
        what = f"{len(grp.members)} partitions"
    else:
        what = " ".join(sorted({graph.nodes[m].velocity[0] for m in grp.members}))
        hf = {graph.models[graph.nodes[m].models["hf"]]["type"] for m in grp.members
              if graph.nodes[m].models.get("hf") in graph.models}
        what += "  " + "/".join(sorted(_HF_LETTER.get(h, "?") for h in hf))
    import textwrap
    lines = textwrap.wrap(grp.label, 30) or [grp.label]
    label = "\n".join(lines[:2]) + ("…" if len(lines) > 2 else "")
    return f"{label}\n{what}"


def plot_graph(graph, path, action=None):
    """Draw a feature graph, folded into groups, in layers from the start (Fig 9.8).

    Each box is a manifold's fixed and moving nodes (labelled by its contacts
    and the velocity and high-frequency models: f/m, S, MF, MC, I), or the
    back-projection partitions of free space under one action; impact nodes
    are drawn as red edges into the contact they enter.  Black edges are
    action edges (width by the rollouts along them), grey ones path edges.
    ``.html`` writes the interactive page of :mod:`.htmlview` instead.

    Parameters
    ----------
    graph : FeatureGraph
    path : str
        A picture file (``.png``, ``.svg``, ``.pdf``, ...) or ``.html``.
    action : str, optional
        Only this action's edges and partitions.

    Examples
    --------
    >>> import os, tempfile
    >>> import featuregraph as fg
    >>> g = fg.compile_graph("point-hole", rollouts=0, backprojection_cells=0)
    >>> out = os.path.join(tempfile.mkdtemp(), "graph.png")
    >>> plot_graph(g, out)
    >>> os.path.getsize(out) > 10000
    True
    """
    import networkx as nx

    if str(path).lower().endswith(".html"):
        _check_action(graph, action, "plot_graph")
        return write_graph_html(graph, path, action=action)
    _check_picture(path)
    _check_action(graph, action, "plot_graph")
    s = summary_graph(graph.document, action)
    pos = layered_layout(s)
    ncols = 1 + max(x for x, _ in pos.values())
    nrows = max(sum(1 for x2, _ in pos.values() if x2 == x) for x in range(ncols))
    fig, ax = plt.subplots(figsize=(min(3.0 + 2.3 * ncols, 60), min(2.0 + 0.55 * nrows, 60)),
                           dpi=100)
    colour = {"free": "#c6dbef", "contact": "#c7e9c0"}
    style = {"path": dict(color="#bbbbbb", lw=0.6, ls=(0, (3, 2))),
             "impact": dict(color="#de2d26", lw=1.0, ls="-"),
             "action": dict(color="black", lw=1.0, ls="-")}
    # a large graph: path edges (C-space adjacency, which the labels say) left out, the
    # action and impact edges are what a reader follows
    crowded = len(s) > CROWDED_GROUPS
    for a, b, d in s.edges(data=True):
        if crowded and d["kind"] == "path":
            continue
        (x0, y0), (x1, y1) = pos[a], pos[b]
        st = dict(style[d["kind"]])
        if crowded and d["kind"] == "impact":
            st["lw"] = 0.5
        if d["kind"] == "action":
            st["lw"] = 0.6 + 0.5 * np.log10(1 + d["count"])
        # within a column: around the boxes between, bulging about 0.6 inch
        bend = min(0.5, 1.2 / max(abs(y1 - y0), 1e-9)) if x0 == x1 else 0.08
        ax.annotate("", xy=(x1, y1), xytext=(x0, y0), zorder=1,
                    arrowprops=dict(arrowstyle="-|>", color=st["color"], lw=st["lw"],
                                    ls=st["ls"], shrinkA=22, shrinkB=22, mutation_scale=8,
                                    connectionstyle=f"arc3,rad={bend}"))
    for k, (x, y) in pos.items():
        grp = s.nodes[k]["group"]
        ax.text(x, y, _group_text(grp, graph), ha="center", va="center", fontsize=6.5,
                zorder=3, bbox=dict(boxstyle="round,pad=0.3", fc=colour[grp.kind],
                                    ec="#08519c" if grp.start > 0 else "#777777",
                                    lw=1.6 if grp.start > 0 else 0.6))
    handles = [plt.Line2D([], [], color=v["color"], lw=1.2, ls=v["ls"],
                          label=f"{k} edge" + (" (not drawn: the HTML page has them)"
                                               if crowded and k == "path" else ""))
               for k, v in style.items()]
    handles += [plt.Line2D([], [], marker="s", ls="", ms=9, color=c, label=k)
                for k, c in colour.items()]
    handles.append(plt.Line2D([], [], marker="s", ls="", ms=9, mfc="white", mec="#08519c",
                              mew=1.6, label="start"))
    ax.legend(handles=handles, loc="upper left", fontsize=7, framealpha=0.9)
    name = graph.document["world"]["name"]
    ax.set_title(f"{name}: {len(graph.nodes)} nodes in {len(s)} groups, in layers from the "
                 "start" + (f", action {action}" if action else ""), fontsize=9)
    starts = [k for k, d in s.nodes(data=True) if d["group"].start > 0]
    reach = set(starts).union(*(nx.descendants(s, k) for k in starts)) if starts else set(s)
    away = [k for k in s if k not in reach]
    if away:
        x = pos[away[0]][0]
        top = max(pos[k][1] for k in away)
        ax.text(x, top + 0.7, "not reachable\nfrom the start", ha="center", va="bottom",
                fontsize=7, color="#777777", style="italic")
    import textwrap
    note = ("boxes: a contact state's fixed and moving nodes, named from the world's "
            "obstacles and their faces (a graph from before labels: by its contact keys, "
            "E edge, V corner, B/A moving vertex/edge, F/L/P face, edge, corner in 3-D); "
            "f/m fixed/moving, S/MF/MC/I high-frequency models; or the back-projection "
            "partitions of one action")
    fig.text(0.01, 0.005, textwrap.fill(note, int(18 * fig.get_figwidth())), fontsize=6.5,
             color="#444444", va="bottom")
    ax.set_xlim(-0.8, ncols - 0.2)
    ys = [y for _, y in pos.values()]
    ax.set_ylim(min(ys) - 0.8, max(ys) + 0.8)
    ax.axis("off")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def plot_backprojection(graph, path, action):
    """Draw the back-projection partitions of free space under ``action`` (Fig 5.4).

    Every partition F_I is filled in its own colour and numbered; the legend
    lists its index set I (the contact manifolds reachable from it).  The
    obstacles are grey and the cone of commands is drawn in a corner.

    Parameters
    ----------
    graph : FeatureGraph
    path : str
    action : str

    Raises
    ------
    InputError
        An unwritable path, an unknown action, or a graph without partitions
        for it.

    Examples
    --------
    >>> import os, tempfile
    >>> import featuregraph as fg
    >>> graph = fg.compile_graph("point-hole", rollouts=10, chain=0, actions=["down"],
    ...                          backprojection_cells=16, seed=1)
    >>> path = os.path.join(tempfile.mkdtemp(), "down.png")
    >>> plot_backprojection(graph, path, "down")
    >>> os.path.getsize(path) > 10000
    True
    """
    import math

    _check_picture(path)
    _check_action(graph, action, "plot_backprojection")
    if not any(n.get("action") == action for n in graph.document["nodes"]):
        raise InputError([Problem("plot_backprojection()", "action", f"the graph has no "
                                  f"back-projection partitions for action {action!r} "
                                  "(compiled with --backprojection-cells 0, or not a planar "
                                  "translating world)")])

    from matplotlib.patches import Polygon as MplPolygon

    world = world_from_dict(graph.document["world"])
    parts = [n for n in graph.document["nodes"] if n.get("action") == action
             and n["velocity"] == "moving" and "partition" in n]
    import shapely
    several = len({n["manifold"] for n in parts}) > 1
    fig, ax = plt.subplots(figsize=(8, 6), dpi=120)
    cmap = plt.get_cmap("tab20")
    for k, n in enumerate(parts):
        colour = cmap(k % 20)
        for poly in n["partition"]["region"]:
            ax.add_patch(MplPolygon(np.asarray(poly[0]), closed=True, facecolor=colour,
                                    edgecolor="none", alpha=0.75, zorder=1))
            for hole in poly[1:]:
                ax.add_patch(MplPolygon(np.asarray(hole), closed=True, facecolor="white",
                                        edgecolor="none", zorder=1))
        reach = n["partition"]["reach"]
        label = n["id"].split("/")[-1].split("|")[0]
        label = f"{n['manifold']}/F{label}" if several else f"F{label}"
        ax.scatter([], [], color=colour, marker="s", s=40,
                   label=f"{label}: {', '.join(reach) if reach else '(none: escapes)'}")
        # number the largest piece at a point inside it
        shp = shapely.union_all([shapely.Polygon(p[0], p[1:]) for p in
                                 n["partition"]["region"]])
        if not shp.is_empty:
            big = max(shapely.get_parts(shp), key=lambda g: g.area)
            q = big.representative_point()
            ax.text(q.x, q.y, label, fontsize=6, ha="center", va="center", zorder=4)
    from matplotlib.patches import PathPatch
    from matplotlib.path import Path
    for ob in world.obstacles:
        poly = shapely.orient_polygons(ob.polygon)       # holes clockwise: left open
        rings = [np.asarray(r.coords) for r in (poly.exterior, *poly.interiors)]
        outline = Path.make_compound_path(*[Path(r, closed=True) for r in rings])
        ax.add_patch(PathPatch(outline, facecolor="#888888", edgecolor="black", lw=0.6,
                               zorder=2))
    # the cone of commands
    F = np.asarray(world.actions[action][:2], float) / np.asarray(world.damping[:2])
    if np.linalg.norm(F) > 0:
        x0, x1 = ax.get_xlim()
        y0, y1 = ax.get_ylim()
        L = 0.08 * max(x1 - x0, y1 - y0)
        o = np.array([x1 - 1.5 * L, y1 - 1.5 * L])
        u = F / np.linalg.norm(F)
        a = math.radians(world.cone_half_angle_deg)
        for s in (-a, 0.0, a):
            c, sn = math.cos(s), math.sin(s)
            d = np.array([c * u[0] - sn * u[1], sn * u[0] + c * u[1]])
            ax.annotate("", xy=o + L * d, xytext=o,
                        arrowprops={"arrowstyle": "->", "lw": 1.2 if s == 0 else 0.6})
    ax.set_aspect("equal")
    ax.autoscale_view()
    ax.set_title(f"{world.name}: back-projection partitions of free space, action "
                 f"{action} (Def. 5.4)", fontsize=9)
    if parts:
        ax.legend(loc="center left", bbox_to_anchor=(1.01, 0.5), fontsize=5.5,
                  frameon=False)
    fig.tight_layout()
    fig.savefig(path, bbox_inches="tight")
    plt.close(fig)
