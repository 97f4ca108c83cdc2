"""Reading feature-graph files (the consumer owns the reader) and their statistics.

:func:`load_graph` validates a graph file against the shipped schema (with a
clear error for an unknown ``version``) and returns a :class:`FeatureGraph`;
:meth:`FeatureGraph.dumps` writes it back byte-identically; and
:meth:`FeatureGraph.to_networkx` gives a :class:`networkx.MultiDiGraph`.
:func:`graph_statistics` computes what ``featuregraph inspect`` prints.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import networkx as nx

from featuregraph.geometry.errors import FormatError, Problem
from featuregraph.geometry.formats import dumps_document, read_json_document

__all__ = ["FeatureGraph", "Node", "Edge", "load_graph", "graph_from_document",
           "graph_statistics", "SUPPORTED_VERSIONS"]

SUPPORTED_VERSIONS = (1,)


@dataclass(frozen=True)
class Node:
    """A feature node: its id, kind, velocity, model ids and contacts."""

    id: str
    kind: str
    velocity: str
    models: dict
    contacts: tuple
    manifold: str | None
    initial_probability: float


@dataclass(frozen=True)
class Edge:
    """A path or action edge."""

    source: str
    target: str
    kind: str
    action: str | None
    count: int
    probability: float


@dataclass
class FeatureGraph:
    """A loaded graph file.

    Attributes
    ----------
    document : dict
        The file as read (dumped back unchanged by :meth:`dumps`).
    nodes : dict
        Node id -> :class:`Node`, file order.
    edges : list of Edge
    models : dict
        Model id -> model dict.
    actions : list of str
    """

    document: dict
    nodes: dict = field(default_factory=dict)
    edges: list = field(default_factory=list)
    models: dict = field(default_factory=dict)
    actions: list = field(default_factory=list)

    def dumps(self) -> str:
        """The graph file's text (byte-identical to what the compiler wrote)."""
        return dumps_document(self.document)

    def to_networkx(self) -> nx.MultiDiGraph:
        """Nodes with their attributes; one edge per file edge, keyed by index."""
        g = nx.MultiDiGraph()
        for n in self.nodes.values():
            g.add_node(n.id, kind=n.kind, velocity=n.velocity, manifold=n.manifold,
                       initial_probability=n.initial_probability, **{
                           f"model_{k}": v for k, v in n.models.items()})
        for k, e in enumerate(self.edges):
            g.add_edge(e.source, e.target, key=k, kind=e.kind, action=e.action,
                       count=e.count, probability=e.probability)
        return g

    def initial_distribution(self) -> dict:
        """pi(0): node id -> probability (non-zero entries)."""
        return {n.id: n.initial_probability for n in self.nodes.values()
                if n.initial_probability > 0}


def graph_from_document(doc: dict, file: str = "(graph)") -> FeatureGraph:
    """Build a :class:`FeatureGraph` from a parsed, schema-valid document.

    Raises
    ------
    FormatError
        When an edge or node refers to an id that does not exist.
    """
    g = FeatureGraph(document=doc)
    g.models = {m["id"]: m for m in doc["models"]}
    g.actions = [a["name"] for a in doc["actions"]]
    problems = []
    for i, n in enumerate(doc["nodes"]):
        for k, mid in n["models"].items():
            if mid not in g.models:
                problems.append(Problem(file, f"nodes[{i}].models.{k}",
                                        f"unknown model id {mid!r}"))
        g.nodes[n["id"]] = Node(n["id"], n["kind"], n["velocity"], dict(n["models"]),
                                tuple(n["contacts"]), n.get("manifold"),
                                float(n.get("initial_probability", 0.0)))
    for i, e in enumerate(doc["edges"]):
        for end in ("source", "target"):
            if e[end] not in g.nodes:
                problems.append(Problem(file, f"edges[{i}].{end}",
                                        f"unknown node id {e[end]!r}"))
        if e["kind"] == "action" and e["action"] not in g.actions:
            problems.append(Problem(file, f"edges[{i}].action",
                                    f"unknown action {e['action']!r}"))
        g.edges.append(Edge(e["source"], e["target"], e["kind"], e["action"],
                            int(e["count"]), float(e["probability"])))
    if problems:
        raise FormatError(problems)
    return g


def load_graph(path, display_name: str | None = None) -> FeatureGraph:
    """Read and validate a graph file.

    Raises
    ------
    FormatError
        Unreadable file, wrong ``format``, unknown ``version``, schema violations
        or dangling references - every problem, with its field path.
    """
    import json
    from pathlib import Path
    file = display_name or str(path)
    try:
        head = json.loads(Path(path).read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError):
        head = None
    if isinstance(head, dict) and head.get("format") == "featuregraph.graph" and \
            head.get("version") not in SUPPORTED_VERSIONS:
        raise FormatError([Problem(file, "version",
                                   f"graph format version {head.get('version')!r} is not "
                                   f"supported (this release reads "
                                   f"{', '.join(map(str, SUPPORTED_VERSIONS))})")])
    doc = read_json_document(path, "graph", expected_format="featuregraph.graph",
                             error_class=FormatError, display_name=file)
    return graph_from_document(doc, file)


def _branching(graph: FeatureGraph, action: str | None):
    """Distinct action-edge targets other than itself, per node (contract)."""
    targets = {nid: set() for nid in graph.nodes}
    for e in graph.edges:
        if e.kind == "action" and (action is None or e.action == action) and \
                e.source != e.target:
            targets[e.source].add(e.target)
    return {nid: len(t) for nid, t in targets.items()}


def _summary(values):
    vals = list(values)
    if not vals:
        return {"mean": 0.0, "max": 0}
    hist = {}
    for v in vals:
        hist[str(v)] = hist.get(str(v), 0) + 1
    return {"mean": sum(vals) / len(vals), "max": max(vals),
            "histogram": dict(sorted(hist.items(), key=lambda kv: int(kv[0])))}


def graph_statistics(graph: FeatureGraph, action: str | None = None) -> dict:
    """Counts, branching factors and reachability (what ``inspect`` reports).

    Returns
    -------
    dict
        At least ``{"nodes", "edges", "models", "branching": {"mean", "max",
        "per_action": {name: {"mean", "max"}}}}`` (the contract's keys), plus
        counts by kind, ambiguity groups, the ten most branching nodes, and the
        size of the set reachable along all edges from pi(0) and from the nodes
        where each action's rollouts began.
    """
    by_kind = {}
    for n in graph.nodes.values():
        by_kind[n.kind] = by_kind.get(n.kind, 0) + 1
    edges_by_kind = {}
    for e in graph.edges:
        edges_by_kind[e.kind] = edges_by_kind.get(e.kind, 0) + 1
    models_by_kind = {}
    for m in graph.models.values():
        models_by_kind[m["kind"]] = models_by_kind.get(m["kind"], 0) + 1
    actions = [action] if action is not None else graph.actions
    overall = _branching(graph, None if action is None else action)
    per_action = {a: _summary(_branching(graph, a).values()) for a in actions}
    top = sorted(overall.items(), key=lambda kv: (-kv[1], kv[0]))[:10]
    g = graph.to_networkx()
    start = [nid for nid, p in graph.initial_distribution().items() if p > 0]
    # and where each action's rollouts began (back-projection partitions of free space)
    for per in graph.document.get("start_per_action", {}).values():
        start += [nid for nid, p in per.items() if p > 0 and nid in graph.nodes]
    start = sorted(set(start))
    reach = set(start)
    for s in start:
        reach |= nx.descendants(g, s)
    return {
        "nodes": len(graph.nodes), "edges": len(graph.edges), "models": len(graph.models),
        "nodes_by_kind": dict(sorted(by_kind.items())),
        "edges_by_kind": dict(sorted(edges_by_kind.items())),
        "models_by_kind": dict(sorted(models_by_kind.items())),
        "ambiguity_groups": len(graph.document.get("ambiguity_groups", [])),
        "branching": {**_summary(overall.values()), "per_action": per_action},
        "most_branching": [{"node": nid, "targets": k} for nid, k in top],
        "reachable_from_start": len(reach),
    }
