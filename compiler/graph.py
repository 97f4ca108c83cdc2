"""Feature nodes and path edges from C-space manifolds (thesis §5.1, §5.3.1, §9.1-9.2).

* Every manifold becomes a *fixed* and a *moving* node (§9.2: "each partition
  was simply doubled"); a 0-dimensional manifold (a corner a translating body
  cannot move along) has only its fixed node.
* Impact transient nodes (§5.3.1, §4.3.2): a move from a manifold into an adjacent
  one of lower dimension (more constraint) enters with a velocity that is not
  tangent to the new manifold - an impact.  An impact node sits between the
  moving node of the source and both nodes of the target; it has the target's
  constraint and velocity models and the impact high-frequency model.  The direct
  edges are kept as well, since an impact may be too small to see.
* Path edges join adjacent manifolds' moving nodes both ways, a moving node to
  the fixed node of a neighbour (arriving and stopping there), the fixed and
  moving twins of each region, and a corner's fixed node to the moving nodes of
  its neighbours (a corner is left by moving along or away from a wall).  Their probability is uniform over a node's path
  edges.  The action-dependent edges of forward projection (issue 4) go into
  the same ``edges`` list with ``kind: "action"``.
* pi(0): Monte-Carlo samples of the start pose (``start.sigma``) that are free,
  assigned to the free component containing them (planar translation worlds) or
  to the start's component.

The result is the contract's graph document (:func:`build_graph_document`).
"""

from __future__ import annotations

import numpy as np
import shapely

from featuregraph.projection.forward import wilson_interval

from .models import (ConstraintBuilder, HFBuilder, ModelTable, VelocityBuilder,
                     observer_limits, obstacle_sigma_used)
from .names import node_labels

__all__ = ["build_graph_document", "model_ids", "GRAPH_FORMAT", "GRAPH_VERSION",
           "compiler_version"]

GRAPH_FORMAT = "featuregraph.graph"
GRAPH_VERSION = 1


def compiler_version() -> str:
    """The installed featuregraph version (recorded in every graph file).

    Examples
    --------
    >>> import featuregraph
    >>> compiler_version() == featuregraph.__version__
    True
    """
    from importlib.metadata import PackageNotFoundError, version
    try:
        return version("featuregraph")
    except PackageNotFoundError:  # running from a source tree
        return "0+unknown"


def _initial_distribution(world, cs, seed, samples=2000):
    """pi(0) over free components from the start pose and its sigma."""
    free = [m for m in cs.manifolds if m.is_free]
    if len(free) == 1:
        return {free[0].id: 1.0}
    rng = np.random.default_rng(np.random.SeedSequence(seed).spawn(1)[0])
    pose = world.start_pose
    pts = pose + rng.normal(size=(samples, len(pose))) * world.start_sigma
    inside = world.kind.free_inside(world, 10 * world.tol.length)
    if inside is not None:
        ok = ~inside(pts[:, :2])
        counts = {}
        bounded = [(m, shapely.Polygon(m.geometry["polygon"][0], m.geometry["polygon"][1:]))
                   for m in free if m.geometry.get("bounded")]
        for p in pts[ok, :2]:
            where = next((m.id for m, poly in bounded if poly.contains(shapely.Point(*p))),
                         free[0].id)
            counts[where] = counts.get(where, 0) + 1
        total = sum(counts.values())
        return {k: v / total for k, v in sorted(counts.items())} if total else \
            {free[0].id: 1.0}
    return {free[0].id: 1.0}


def _model_table(world, cs, curved_pieces=0, actions=None):
    table = ModelTable()
    forces = [world.actions[a] for a in (world.actions if actions is None else actions)]
    hf_builder = HFBuilder(world, forces)
    hf = {k: table.add(v) for k, v in hf_builder.defaults().items()}
    velocity = VelocityBuilder(world)
    vel = {k: table.add(velocity.build(k)) for k in velocity.types}
    constraint = ConstraintBuilder(world, curved_pieces)
    cmodel, hf_contact = {}, {}
    for m in cs.manifolds:
        cm = constraint.build(m)
        cmodel[m.id] = table.add(cm)
        if m.contacts and m.dimension > 0:
            # a sliding contact's vibration level from its quasi-static sliding speed
            h = hf_builder.for_contact(cm, hf_builder.vibration(m))
            hf_contact[m.id] = table.add(h) if h is not None else hf["moving-contact"]
    hf["contact"] = hf_contact
    return table, hf, vel, cmodel


def model_ids(world, cs, curved_pieces=0) -> dict:
    """Manifold id -> the constraint model id the compiled graph gives it.

    Examples
    --------
    >>> import featuregraph as fg
    >>> world = fg.load_world("point-hole")
    >>> cs = fg.compute_cspace(world)
    >>> ids = model_ids(world, cs)
    >>> ids["free#0"], ids["E0.0.0"]
    ('C0', 'C1')
    """
    return _model_table(world, cs, curved_pieces)[3]


def _coarsen(nodes, edges):
    """Merge nodes sharing all three models (Fig 5.1's coarse graph)."""
    rep, merged, index = {}, [], {}
    for n in nodes:
        key = (n["models"]["constraint"], n["models"]["velocity"], n["models"]["hf"])
        if key not in rep:
            node = dict(n, id=n["id"], members=[n["id"]])
            rep[key] = node
            index[node["id"]] = len(merged)
            merged.append(node)
        else:
            node = rep[key]
            node["members"].append(n["id"])
            node["initial_probability"] = node["initial_probability"] + \
                n["initial_probability"]
    name = {}
    for node in merged:
        for member in node["members"]:
            name[member] = node["id"]
    out = {(name[a], name[b]) for a, b in edges if name[a] != name[b]}
    return merged, sorted(out), index


def build_graph_document(world, cs, seed=0, rollouts=0, actions=None, curved_pieces=0,
                         loss_impacts=False, coarse=False, projection=None):
    """The contract's graph document: models, nodes and path edges.

    Parameters
    ----------
    world : World
    cs : CSpace
    seed : int
        Root seed (pi(0) sampling; projection rollouts in issue 4).
    rollouts : int
        Recorded in ``compiler``; forward projection uses it.
    actions : list of str, optional
        Actions to include (default: all of the world's, in file order).
    curved_pieces : int
        Tangent-line pieces per curved contact (0: exact curved models only).
    loss_impacts : bool
        Also insert an impact node on every move out of a constraint (into an
        adjacent manifold of higher dimension): the release of stored elastic
        energy (§4.3.2).
    coarse : bool
        Merge the nodes that share all three models into one node each (the
        coarse graph of Fig 5.1); off by default, since the finer graph of
        path-connected pieces is what context needs.
    projection : callable, optional
        ``projection(action, node_ids) -> dict`` (see
        :func:`featuregraph.projection.forward.project_action`): the forward
        projection that gives the action edges.  Without it the graph has path
        edges only.

    Returns
    -------
    dict

    Examples
    --------
    >>> import featuregraph as fg
    >>> world = fg.load_world("point-hole")
    >>> cs = fg.compute_cspace(world)
    >>> doc = build_graph_document(world, cs, seed=1)
    >>> doc["format"], len(doc["nodes"])
    ('featuregraph.graph', 56)
    """
    names = list(world.actions) if actions is None else list(actions)
    table, hf, vel, cmodel = _model_table(world, cs, curved_pieces, names)
    by_id = cs.by_id()
    initial = _initial_distribution(world, cs, seed)
    nodes, index = [], {}

    def add_node(node):
        index[node["id"]] = len(nodes)
        nodes.append(node)

    for m in cs.manifolds:
        kind = "free" if m.is_free else "contact"
        contacts = [c.to_json() for c in m.contacts]
        twins = ("fixed", "moving") if m.dimension > 0 else ("fixed",)
        for v in twins:
            h = hf["stationary"] if v == "fixed" else \
                hf["moving-free"] if m.is_free else hf["contact"][m.id]
            add_node({"id": f"{m.id}|{v[0]}", "kind": kind, "manifold": m.id,
                      "dimension": m.dimension, "contacts": contacts, "velocity": v,
                      "models": {"constraint": cmodel[m.id], "velocity": vel[v], "hf": h},
                      "initial_probability": float(initial.get(m.id, 0.0))
                      if v == "fixed" else 0.0})
    edges = []

    def edge(a, b):
        if a in index and b in index and a != b:
            edges.append((a, b))

    for m in cs.manifolds:
        edge(f"{m.id}|f", f"{m.id}|m")
        edge(f"{m.id}|m", f"{m.id}|f")
    for a, b in cs.adjacency:
        for src, dst in ((a, b), (b, a)):
            ms, md = by_id[src], by_id[dst]
            edge(f"{src}|m", f"{dst}|m")
            edge(f"{src}|m", f"{dst}|f")
            if ms.dimension == 0:
                # a corner has no moving twin: it is left by moving into a neighbour
                edge(f"{src}|f", f"{dst}|m")
            if md.dimension < ms.dimension and f"{src}|m" in index:
                # entering more constraint: an impact between the two
                imp = f"{src}>{dst}|i"
                add_node({"id": imp, "kind": "impact", "manifold": dst,
                          "dimension": md.dimension,
                          "contacts": [c.to_json() for c in md.contacts],
                          "velocity": "fixed" if md.dimension == 0 else "moving",
                          "from": src,
                          "models": {"constraint": cmodel[dst],
                                     "velocity": vel["fixed" if md.dimension == 0
                                                     else "moving"],
                                     "hf": hf["impact"]},
                          "initial_probability": 0.0})
                edge(f"{src}|m", imp)
                edge(imp, f"{dst}|f")
                edge(imp, f"{dst}|m")
            elif loss_impacts and md.dimension > ms.dimension and ms.contacts:
                # leaving a constraint releases the stored elastic energy
                imp = f"{src}<{dst}|i"
                add_node({"id": imp, "kind": "impact", "manifold": dst,
                          "dimension": md.dimension,
                          "contacts": [c.to_json() for c in md.contacts],
                          "velocity": "moving", "from": src, "loss": True,
                          "models": {"constraint": cmodel[dst], "velocity": vel["moving"],
                                     "hf": hf["impact"]},
                          "initial_probability": 0.0})
                for origin in (f"{src}|f", f"{src}|m"):
                    edge(origin, imp)
                edge(imp, f"{dst}|m")
    if coarse:
        nodes, edges, index = _coarsen(nodes, edges)
    edges = sorted(set(edges), key=lambda e: (index[e[0]], index[e[1]]))
    outdeg = {}
    for a, _ in edges:
        outdeg[a] = outdeg.get(a, 0) + 1
    edge_docs = [{"source": a, "target": b, "kind": "path", "action": None, "count": 0,
                  "probability": 1.0 / outdeg[a]} for a, b in edges]
    stuck, start_per_action, stopping = {}, {}, {}
    if projection is not None and not coarse:
        ids = set(index)
        for a in names:
            res = projection(a, ids)
            for fn in res.get("free_nodes", []):
                # a back-projection partition F_I of free space under this action
                base = index[f"{fn['manifold']}|f"]
                for v in ("fixed", "moving"):
                    twin = nodes[index[f"{fn['manifold']}|{v[0]}"]]
                    add_node({"id": f"{fn['id']}|{v[0]}", "kind": "free",
                              "manifold": fn["manifold"], "dimension": nodes[base]["dimension"],
                              "contacts": [], "velocity": v, "models": dict(twin["models"]),
                              "initial_probability": 0.0, "action": a,
                              "partition": {"reach": fn["reach"], "cells": fn["cells"],
                                            "area": fn["area"], "region": fn["region"]}})
                for x, y in (("f", "m"), ("m", "f")):
                    edge_docs.append({"source": f"{fn['id']}|{x}", "target": f"{fn['id']}|{y}",
                                      "kind": "path", "action": None, "count": 0,
                                      "probability": 1.0})
            for (src, dst), c in sorted(res["edges"].items(),
                                        key=lambda kv: (index[kv[0][0]], index[kv[0][1]])):
                lo, hi = wilson_interval(c, res["departures"][src])
                edge_docs.append({"source": src, "target": dst, "kind": "action",
                                  "action": a, "count": int(c),
                                  "probability": c / res["departures"][src],
                                  "interval": [lo, hi]})
            stuck[a] = {n: res["stuck"][n] / res["visits"][n]
                        for n in sorted(res["stuck"], key=index.get)}
            total = sum(res["start"].values())
            start_per_action[a] = {n: c / total for n, c in
                                   sorted(res["start"].items(), key=lambda kv: index[kv[0]])}
            stopping[a] = {"rollouts": res["rollouts"], "rule": res["rule"],
                           "chained": {k: int(v) for k, v in res.get("chained", {}).items()}}
    # ambiguity groups: nodes sharing all three models (only context tells them apart)
    groups = {}
    for n in nodes:
        key = (n["models"]["constraint"], n["models"]["velocity"], n["models"]["hf"])
        groups.setdefault(key, []).append(n["id"])
    ambiguity = [ids for ids in groups.values() if len(ids) > 1]
    for gi, g in enumerate(ambiguity):
        for nid in g:
            nodes[index[nid]]["ambiguity_group"] = gi
    for nid, label in node_labels(world, nodes, [m.to_json() for m in cs.manifolds]).items():
        nodes[index[nid]]["label"] = label
    return {
        "format": GRAPH_FORMAT, "version": GRAPH_VERSION, "world": world.document,
        "compiler": {"version": compiler_version(), "seed": int(seed),
                     "rollouts": int(rollouts), "curved_pieces": int(curved_pieces),
                     "loss_impacts": bool(loss_impacts), "coarse": bool(coarse),
                     "obstacle_sigma": obstacle_sigma_used(world),
                     "obstacle_sigma_source": "world" if world.obstacle_sigma is not None
                     else "absent from the world: exact obstacles (zero prior_cov)",
                     **({"decomposed": dict(cs.stats["decomposed"])}
                        if cs.stats.get("decomposed") else {}),
                     "action_edges": "forward projection" if stopping else
                     "not computed for this world" if projection is None else "none",
                     "stopping": stopping},
        "observer_limits": observer_limits(world),
        "actions": [{"name": a, "force": [float(v) for v in world.actions[a]]} for a in names],
        "manifolds": [m.to_json() for m in cs.manifolds],
        "adjacency": [list(p) for p in cs.adjacency],
        "models": table.models,
        "nodes": nodes,
        "edges": edge_docs,
        "ambiguity_groups": ambiguity,
        "initial": {k: v for k, v in sorted(initial.items())},
        "stuck": stuck,
        "start_per_action": start_per_action,
    }
