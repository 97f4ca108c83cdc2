"""A feature graph folded for people to read: groups of nodes, laid out in layers.

A compiled graph has a fixed and a moving node per manifold, an impact node per
move into more constraint and, with back-projection, dozens of free-space
partitions per action (Def. 5.4).  Drawn node by node a 600-node graph is a
wall of identical circles.  :func:`summary_graph` folds it:

* the fixed and moving twins of a manifold become one group, labelled by the
  manifold's contacts (``E0.0.3`` an edge, ``V0.0.6`` a corner, ...);
* the free-space partitions of one action become one group per free component
  (``free#0 · a8``: 124 partitions), the start partitions marked;
* impact nodes are not drawn: a path through an impact is an *impact* edge
  between the groups it joins;

and :func:`layered_layout` places the groups in columns by their distance
from the start distribution (like thesis Fig. 9.8).
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field

import networkx as nx

__all__ = ["Group", "summary_graph", "layered_layout", "group_of", "natural_key"]


def natural_key(text: str) -> tuple:
    """Sort key that orders ``E0.1.2`` before ``E0.1.10``.

    Examples
    --------
    >>> sorted(["E0.1.10", "E0.1.2", "V0.1.1"], key=natural_key)
    ['E0.1.2', 'E0.1.10', 'V0.1.1']
    """
    return tuple((0, int(t), "") if t.isdigit() else (1, 0, t)
                 for t in re.findall(r"\d+|\D+", text))


@dataclass
class Group:
    """Nodes of a graph shown as one.

    Attributes
    ----------
    key : str
        The group's id (a manifold id, or ``manifold · action`` for partitions).
    kind : str
        ``free`` or ``contact``.
    label : str
        Short text to draw.
    members : list of str
        Node ids, file order.
    dimension : int
    start : float
        Start probability of its members (pi(0) and the per-action starts).

    Examples
    --------
    >>> import featuregraph as fg
    >>> graph = fg.compile_graph("point-hole", rollouts=0, seed=1)
    >>> group = summary_graph(graph.to_dict()).nodes["free#0"]["group"]
    >>> group.kind, group.members
    ('free', ['free#0|f', 'free#0|m'])
    """

    key: str
    kind: str
    label: str
    dimension: int
    members: list = field(default_factory=list)
    start: float = 0.0


def group_of(node: dict) -> str:
    """The group key of a graph node (document dict): its manifold, the
    manifold and action for a back-projection partition, and for an impact node
    the manifold it impacts.

    Examples
    --------
    >>> group_of({"id": "E0.0.1|m", "kind": "contact", "manifold": "E0.0.1"})
    'E0.0.1'
    """
    if node.get("action") is not None and node["kind"] == "free":
        return f"{node['manifold']} · {node['action']}"
    return node["manifold"] or node["id"]


#: The motion words of a node's label (:mod:`.names`), which a group (a
#: manifold's fixed and moving nodes) leaves out.
_MOTIONS = (", fixed", ", sliding", ", at rest", ", moving")


def _label(node: dict) -> str:
    """A group's label: its node's readable label without the motion (the
    contact keys for a graph that predates labels)."""
    if node.get("label"):
        text = node["label"]
        for word in _MOTIONS:
            text = text.replace(word, "")
        return text
    keys = [c.get("key", c["type"]) for c in node["contacts"]]
    if not keys:
        return node["manifold"] or node["id"]
    return "+".join(keys)


def _starts(doc) -> dict:
    out = {n["id"]: float(n.get("initial_probability", 0.0)) for n in doc["nodes"]}
    for per in doc.get("start_per_action", {}).values():
        for nid, p in per.items():
            if nid in out:
                out[nid] = max(out[nid], float(p))
    return out


def summary_graph(doc: dict, action: str | None = None) -> nx.DiGraph:
    """The graph of groups of a graph document.

    Parameters
    ----------
    doc : dict
        A graph document (``FeatureGraph.document``).
    action : str, optional
        Keep only this action's edges and partitions (path edges always).

    Returns
    -------
    networkx.DiGraph
        Nodes are group keys with a ``group`` attribute (:class:`Group`); edges
        carry ``kind`` (``action``, ``impact`` or ``path``), ``count`` (compiled
        rollouts along them) and ``actions`` (the set of actions).

    Examples
    --------
    >>> import featuregraph as fg
    >>> g = fg.compile_graph("point-hole", rollouts=0, backprojection_cells=0)
    >>> s = summary_graph(g.document)
    >>> len(s) < len(g.nodes), sorted({d["group"].kind for _, d in s.nodes(data=True)})
    (True, ['contact', 'free'])
    """
    nodes = {n["id"]: n for n in doc["nodes"]}
    starts = _starts(doc)
    out = nx.DiGraph()
    for n in doc["nodes"]:
        if n["kind"] == "impact" or (action is not None and n.get("action") not in
                                     (None, action)):
            continue
        key = group_of(n)
        if key not in out:
            kind = "free" if n["kind"] == "free" else "contact"
            label = _label(n) if n.get("action") is None else \
                f"free, the regions of {n['action']}" if n.get("label") else key
            out.add_node(key, group=Group(key, kind, label, int(n.get("dimension", 0))))
        grp = out.nodes[key]["group"]
        grp.members.append(n["id"])
        grp.start += starts.get(n["id"], 0.0)
    impacts = {nid for nid, n in nodes.items() if n["kind"] == "impact"}
    into = {}       # impact node -> its targets (the contact it enters)
    for e in doc["edges"]:
        if e["source"] in impacts:
            into.setdefault(e["source"], set()).add(e["target"])
    for e in doc["edges"]:
        if e["kind"] == "action" and action is not None and e["action"] != action:
            continue
        if e["source"] in impacts:
            continue
        targets = into.get(e["target"], {e["target"]}) if e["target"] in impacts \
            else {e["target"]}
        kind = "impact" if e["target"] in impacts and e["kind"] == "path" else e["kind"]
        for t in targets:
            _add_edge(out, nodes, e["source"], t, kind, e)
    return out


def _add_edge(out, nodes, source, target, kind, e):
    a, b = group_of(nodes[source]), group_of(nodes[target])
    if a == b or a not in out or b not in out:
        return
    if out.has_edge(a, b):
        d = out.edges[a, b]
        rank = ("path", "impact", "action")
        if rank.index(kind) > rank.index(d["kind"]):
            d["kind"] = kind
        d["count"] += int(e.get("count", 0))
        if e.get("action"):
            d["actions"].add(e["action"])
    else:
        out.add_edge(a, b, kind=kind, count=int(e.get("count", 0)),
                     actions={e["action"]} if e.get("action") else set())


#: Boxes in one column of the layered layout; a longer layer wraps.
MAX_ROWS = 18


def layered_layout(s: nx.DiGraph) -> dict:
    """Columns by breadth-first distance from the start groups (action edges
    first, then path edges), unreachable groups in a last column; within a
    column free groups first, then by dimension (high to low) and key; a
    layer of more than :data:`MAX_ROWS` groups wraps into several columns.

    Returns
    -------
    dict
        Group key -> (column, row), rows centred on 0; the groups no edge
        reaches from the start in a last column.

    Examples
    --------
    >>> import featuregraph as fg
    >>> graph = fg.compile_graph("point-hole", rollouts=0, seed=1)
    >>> layout = layered_layout(summary_graph(graph.to_dict()))
    >>> layout["free#0"]                           # the start: column 0
    (0, 0.0)
    """
    start = [k for k, d in s.nodes(data=True) if d["group"].start > 0] or list(s)[:1]
    layer = {k: 0 for k in start}
    frontier = sorted(start)
    while frontier:
        nxt = []
        for u in frontier:
            for v in sorted(s.successors(u)):
                if v not in layer:
                    layer[v] = layer[u] + 1
                    nxt.append(v)
        frontier = nxt
    last = max(layer.values(), default=-1) + 1
    cols = {}
    for k in s:
        cols.setdefault(layer.get(k, last), []).append(k)
    pos = {}
    x = 0
    for _, keys in sorted(cols.items()):
        keys.sort(key=lambda k: (s.nodes[k]["group"].kind != "free",
                                 -s.nodes[k]["group"].dimension, natural_key(k)))
        # a long layer wraps into columns of at most MAX_ROWS, side by side
        for c in range(0, len(keys), MAX_ROWS):
            part = keys[c:c + MAX_ROWS]
            for r, k in enumerate(part):
                pos[k] = (x, (len(part) - 1) / 2 - r)
            x += 1
    return pos
