"""Pictures (matplotlib, Agg backend): C-space slices, feature graphs and the
back-projection partitions of free space."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

__all__ = ["plot_cspace", "plot_graph", "plot_backprojection"]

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
        Orientation of a polygon body (default: the start orientation).  A 3-D
        world is drawn in perspective: obstacles, the boundaries of the contact
        patches, the two-contact curves and the multi-contact points.
    """
    if world.dimension == 3:
        return _plot_cspace_3d(world, path)
    from featuregraph.geometry.planar import slice_arrangement
    if theta is None:
        theta = float(world.start_pose[2]) if world.rotating else 0.0
    fig, ax = plt.subplots(figsize=(7, 6), dpi=120)
    for ob in world.obstacles:
        for k, ring in enumerate(ob.rings):
            r = np.vstack([ring, ring[:1]])
            ax.fill(r[:, 0], r[:, 1], color="#bbbbbb" if k == 0 else "white", zorder=1,
                    lw=0)
            ax.plot(r[:, 0], r[:, 1], color="#777777", lw=0.8, zorder=2)
    if not world.rotating:
        _draw_models(world, ax)
        return _finish_planar(world, ax, fig, path, theta)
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
    """Colour each manifold by its constraint model and label it with the model id
    the compiler gives it (like thesis Figs 9.6/9.7)."""
    from featuregraph.compiler.graph import model_ids
    from featuregraph.geometry.cspace import compute_cspace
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
        ax.annotate(mid, c, fontsize=5, color="#333333", zorder=7, ha="center", va="center")
    ax.plot([], [], color="#555555", lw=2, label=f"{len(order) - 1} constraint models "
            "(colour, label)")
    ax.plot([], [], color="#555555", lw=2, ls="--", label="curved contact (arc)")


def _finish_planar(world, ax, fig, path, theta):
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


def _plot_cspace_3d(world, path):
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    from featuregraph.geometry.cspace import compute_cspace
    cs = compute_cspace(world)
    fig = plt.figure(figsize=(8, 6.5), dpi=120)
    ax = fig.add_subplot(projection="3d")
    for ob in world.obstacles:
        tris = ob.vertices[ob.faces]
        ax.add_collection3d(Poly3DCollection(tris, facecolor="#bbbbbb", alpha=0.18,
                                             edgecolor="#999999", linewidths=0.2))
    seen = set()

    def lab(name):
        if name in seen:
            return None
        seen.add(name)
        return name

    for m in cs.manifolds:
        geo = m.geometry
        if m.dimension == 2 and m.contacts:
            B = np.asarray(geo["boundary"])
            kind = m.contacts[0].type
            colour = {"face": "#1f77b4", "edge": "#d62728", "vertex": "#ff7f0e"}[kind]
            name = {"face": "face patch", "edge": "edge cylinder",
                    "vertex": "corner sphere"}[kind]
            ax.plot(B[:, 0], B[:, 1], B[:, 2], color=colour, lw=0.6, label=lab(name))
        elif m.dimension == 1:
            P = np.asarray(geo["points"] if "points" in geo else [geo["start"], geo["end"]])
            ax.plot(P[:, 0], P[:, 1], P[:, 2], color="black", lw=1.6,
                    label=lab("two-contact curve"))
        elif m.dimension == 0 and len(m.contacts) >= 2:
            x, y, z = geo["point"]
            ax.scatter([x], [y], [z], color="#2ca02c", s=30, depthshade=False,
                       label=lab("multi-contact point"))
    sp = world.start_pose
    ax.scatter([sp[0]], [sp[1]], [sp[2]], marker="*", color="#ff7f0e", s=90,
               label="start")
    lo = np.min([ob.vertices.min(0) for ob in world.obstacles], axis=0)
    hi = np.max([ob.vertices.max(0) for ob in world.obstacles], axis=0)
    c, half = (lo + hi) / 2, (hi - lo).max() / 2
    ax.set_xlim(c[0] - half, c[0] + half)
    ax.set_ylim(c[1] - half, c[1] + half)
    ax.set_zlim(c[2] - half, c[2] + half)
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    ax.set_zlabel("z")
    ax.legend(loc="upper left", fontsize=7)
    ax.set_title(f"{world.name}: C-space of the {world.moving.shape} (centre)", fontsize=9)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


_HF_LETTER = {"stationary": "S", "moving-free": "MF", "moving-contact": "MC", "impact": "I"}


def plot_graph(graph, path, action=None):
    """Draw a feature graph in layers from its start nodes (like thesis Fig 9.8).

    Nodes are labelled with their model letters (constraint model id, f/m, and
    the high-frequency model: S, MF, MC, I) and coloured by kind; path edges are
    grey, action edges (of ``action``, or all) black.

    Parameters
    ----------
    graph : FeatureGraph
    path : str
    action : str, optional
    """
    import networkx as nx
    g = nx.DiGraph()
    for n in graph.nodes.values():
        g.add_node(n.id)
    for e in graph.edges:
        if e.kind == "path" or action is None or e.action == action:
            g.add_edge(e.source, e.target, kind=e.kind)
    start = [nid for nid, p in graph.initial_distribution().items() if p > 0] or \
        [next(iter(graph.nodes))]
    layer = {s: 0 for s in start}
    frontier = list(start)
    while frontier:
        nxt = []
        for u in frontier:
            for v in sorted(g.successors(u)):
                if v not in layer:
                    layer[v] = layer[u] + 1
                    nxt.append(v)
        frontier = nxt
    depth = max(layer.values()) + 1
    for nid in graph.nodes:          # unreachable nodes in a last column
        layer.setdefault(nid, depth)
    cols = {}
    for nid in graph.nodes:
        cols.setdefault(layer[nid], []).append(nid)
    pos = {}
    for x, ids in cols.items():
        for k, nid in enumerate(ids):
            pos[nid] = (x, -(k - (len(ids) - 1) / 2))
    hf = {mid: m for mid, m in graph.models.items() if m["kind"] == "hf"}
    labels = {n.id: f"{n.models['constraint']}{n.velocity[0]}\n"
                    f"{_HF_LETTER.get(hf.get(n.models['hf'], {}).get('type'), '?')}"
              for n in graph.nodes.values()}
    colour = {"free": "#9ecae1", "contact": "#a1d99b", "impact": "#fc9272"}
    width = max(6.0, 1.1 * len(cols))
    height = max(4.0, 0.45 * max(len(v) for v in cols.values()))
    fig, ax = plt.subplots(figsize=(min(width, 40), min(height, 40)), dpi=100)
    path_edges = [(a, b) for a, b, d in g.edges(data=True) if d["kind"] == "path"]
    act_edges = [(a, b) for a, b, d in g.edges(data=True) if d["kind"] == "action"]
    nx.draw_networkx_edges(g, pos, edgelist=path_edges, ax=ax, edge_color="#bbbbbb",
                           arrows=True, arrowsize=6, width=0.5)
    nx.draw_networkx_edges(g, pos, edgelist=act_edges, ax=ax, edge_color="black",
                           arrows=True, arrowsize=8, width=1.0)
    nx.draw_networkx_nodes(g, pos, ax=ax, node_size=420,
                           node_color=[colour.get(graph.nodes[n].kind, "white")
                                       for n in g.nodes])
    nx.draw_networkx_labels(g, pos, labels=labels, ax=ax, font_size=6)
    for kind, c in colour.items():
        ax.scatter([], [], color=c, label=kind, s=60)
    ax.legend(loc="upper left", fontsize=7)
    name = graph.document["world"]["name"]
    ax.set_title(f"{name}: feature graph in layers from the start"
                 + (f", action {action}" if action else ""), fontsize=9)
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
    """
    import math

    from matplotlib.patches import Polygon as MplPolygon

    from featuregraph.geometry.world import world_from_dict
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
