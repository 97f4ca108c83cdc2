"""Reading feature-graph files (the consumer owns the reader) and their statistics.

:func:`load_graph` validates a graph file against the shipped schema (with a
clear error for an unknown ``version``) and returns a :class:`FeatureGraph`;
:meth:`FeatureGraph.dumps` writes it back byte-identically; and
:meth:`FeatureGraph.to_networkx` gives a :class:`networkx.MultiDiGraph`.
:func:`graph_statistics` computes what ``featuregraph inspect`` prints.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass, field
from pathlib import Path

from featuregraph.geometry.errors import FormatError, InputError, Problem
from featuregraph.geometry.formats import dumps_document, read_json_document, save_text
from featuregraph.geometry.kinds import kind_of
from featuregraph.geometry.world import world_document_problems

from .checks import is_number as _is_number
from .models import model_problems

__all__ = ["FeatureGraph", "require_graph", "Node", "Edge", "load_graph", "graph_from_document",
           "graph_statistics", "SUPPORTED_VERSIONS"]

SUPPORTED_VERSIONS = (1,)


@dataclass(frozen=True)
class Node:
    """A feature node: its id, kind, velocity, model ids and contacts.

    Examples
    --------
    >>> import featuregraph as fg
    >>> graph = fg.compile_graph("point-hole", rollouts=0, seed=1)
    >>> node = graph.nodes["free#0|f"]
    >>> node.kind, node.velocity, node.initial_probability, node.label
    ('free', 'fixed', 1.0, 'free, at rest')
    """

    id: str
    kind: str
    velocity: str
    models: dict
    contacts: tuple
    manifold: str | None
    initial_probability: float
    #: a short readable name of the contact state (the id where the graph
    #: predates labels)
    label: str = ""


@dataclass(frozen=True)
class Edge:
    """A path or action edge.

    Examples
    --------
    >>> import featuregraph as fg
    >>> graph = fg.compile_graph("point-hole", rollouts=0, seed=1)
    >>> edge = graph.edges[0]
    >>> edge.source, edge.target, edge.kind
    ('free#0|f', 'free#0|m', 'path')
    """

    source: str
    target: str
    kind: str
    action: str | None
    count: int
    probability: float


@dataclass
class FeatureGraph:
    """A validated feature graph: compiled (:func:`featuregraph.compile_graph`)
    or read back (:func:`load_graph`).

    Attributes
    ----------
    document : dict
        The graph document (written unchanged by :meth:`save`; treat it as
        read-only, :meth:`to_dict` gives a copy to change).
    nodes : dict
        Node id -> :class:`Node`, file order.
    edges : list of Edge
    models : dict
        Model id -> model dict.
    actions : list of str
    path : pathlib.Path or None
        The file it was read from (mesh paths of its world are looked up next
        to it), ``None`` for a graph compiled in memory.

    Examples
    --------
    >>> import featuregraph as fg
    >>> g = fg.compile_graph(fg.load_world("point-hole"), rollouts=0,
    ...                      backprojection_cells=0)
    >>> g.statistics()["nodes"] == len(g.nodes)
    True
    >>> import os, tempfile
    >>> path = os.path.join(tempfile.mkdtemp(), "point-hole.graph.json")
    >>> g.save(path)
    >>> fg.load_graph(path).to_dict() == g.to_dict()
    True
    """

    document: dict
    nodes: dict = field(default_factory=dict)
    edges: list = field(default_factory=list)
    models: dict = field(default_factory=dict)
    actions: list = field(default_factory=list)
    path: Path | None = None
    #: what the observers of this graph build once and never change (their
    #: nodes' estimators in the prior state, entry regions, nominal contact
    #: models), by the observer's settings: a second observer of the graph (an
    #: evaluation's next trial) does not build them again; not pickled
    _shared: dict = field(default_factory=dict, init=False, repr=False, compare=False)

    def __getstate__(self):
        state = dict(self.__dict__)
        state["_shared"] = {}                   # (rebuilt where it is unpickled)
        return state

    def shared(self, key) -> dict:
        """The dict the observers of this graph with settings ``key`` share
        (what they build from the graph alone and never change).

        Examples
        --------
        >>> import featuregraph as fg
        >>> g = fg.compile_graph("point-hole", rollouts=0, seed=1)
        >>> g.shared("a") is g.shared("a"), g.shared("a") is g.shared("b")
        (True, False)
        """
        return self._shared.setdefault(key, {})

    def dumps(self) -> str:
        """The graph file's text (byte-identical to what the compiler wrote)."""
        return dumps_document(self.document)

    def save(self, path) -> None:
        """Write the graph file atomically (``"-"``: standard output).

        Raises
        ------
        FormatError
            The path cannot be written (a folder, a missing folder, no permission).
        """
        save_text(path, self.dumps())

    def to_dict(self) -> dict:
        """A deep copy of the graph document (the graph file as a dict)."""
        return copy.deepcopy(self.document)

    def statistics(self, action: str | None = None) -> dict:
        """Counts and branching factors: what ``featuregraph inspect --json`` prints
        (:func:`graph_statistics`)."""
        return graph_statistics(self, action)

    def to_networkx(self):
        """Nodes with their attributes; one edge per file edge, keyed by index
        (a ``networkx.MultiDiGraph``)."""
        import networkx as nx
        g = nx.MultiDiGraph()
        for n in self.nodes.values():
            g.add_node(n.id, kind=n.kind, velocity=n.velocity, manifold=n.manifold,
                       initial_probability=n.initial_probability, **{
                           f"model_{k}": v for k, v in n.models.items()})
        for k, e in enumerate(self.edges):
            g.add_edge(e.source, e.target, key=k, kind=e.kind, action=e.action,
                       count=e.count, probability=e.probability)
        return g

    def label(self, node_id) -> str:
        """A node's readable label (its id for an unknown node or an old graph).

        Examples
        --------
        >>> import featuregraph as fg
        >>> fg.compile_graph("point-hole", rollouts=0, seed=1).label("E0.0.3+E0.0.4|f")
        'block-with-hole left-facing side + block-with-hole floor, fixed'
        """
        node = self.nodes.get(node_id)
        return node.label if node is not None else str(node_id)

    def initial_distribution(self) -> dict:
        """pi(0): node id -> probability (non-zero entries)."""
        return {n.id: n.initial_probability for n in self.nodes.values()
                if n.initial_probability > 0}


def _start_problems(doc, node_ids, actions):
    """pi(0) and the per-action start distributions: known nodes, some mass."""
    out = []
    initial = doc.get("initial", {})
    if not isinstance(initial, dict):
        return [("initial", "must be an object {node id: probability}")]
    manifolds = {m.get("id") for m in doc.get("manifolds", []) if isinstance(m, dict)}
    for nid, p in initial.items():
        if nid not in node_ids and nid not in manifolds:
            out.append((f"initial.{nid}", f"unknown manifold id {nid!r}"))
        elif not (_is_number(p) and p >= 0):
            out.append((f"initial.{nid}", "must be a probability"))
    per = doc.get("start_per_action", {})
    if not isinstance(per, dict):
        return out + [("start_per_action", "must be an object {action: {node: p}}")]
    for a, dist in per.items():
        if a not in actions:
            out.append((f"start_per_action.{a}", f"unknown action {a!r}"))
            continue
        if not isinstance(dist, dict):
            out.append((f"start_per_action.{a}", "must be an object {node id: probability}"))
            continue
        for nid, p in dist.items():
            if nid not in node_ids:
                out.append((f"start_per_action.{a}.{nid}", f"unknown node id {nid!r}"))
            elif not (_is_number(p) and p >= 0):
                out.append((f"start_per_action.{a}.{nid}", "must be a probability"))
    node_mass = sum(float(n.get("initial_probability", 0.0)) for n in doc["nodes"])
    init_mass = sum(p for p in initial.values() if _is_number(p))
    per_mass = [sum(p for p in d.values() if _is_number(p)) for d in per.values()
                if isinstance(d, dict)]
    if node_mass <= 0 and init_mass <= 0 and not any(m > 0 for m in per_mass):
        out.append(("start", "the graph has no start distribution: no node has "
                    "initial_probability > 0 and no 'initial' or 'start_per_action' entry "
                    "gives any mass"))
    return out


def _limits_problems(doc):
    """``observer_limits`` sized for the embedded world's pose."""
    lim = doc.get("observer_limits")
    if lim is None:
        return []
    kind = kind_of(doc["world"])
    out = []
    if len(lim["speed_max"]) != kind.dof:
        out.append(("observer_limits.speed_max", f"needs {kind.dof} numbers "
                    f"({', '.join(kind.position_columns)}), has {len(lim['speed_max'])}"))
    if lim["translation_dims"] != kind.translation_dims:
        out.append(("observer_limits.translation_dims", f"the world's body translates in "
                    f"{kind.translation_dims} dimensions, not {lim['translation_dims']}"))
    return out


def graph_from_document(doc: dict, file: str = "(graph)") -> FeatureGraph:
    """Build a :class:`FeatureGraph` from a parsed, schema-valid document.

    Checks what the schema cannot: unique node and model ids, every reference
    (a node's model slots, edges, start distributions, stuck nodes) resolving
    to something of the right kind, every model carrying the fields the
    estimators need, a non-empty start, and the embedded world's own values
    (its problems are reported under ``world.``).

    Raises
    ------
    FormatError
        Every problem found, each with its field path.

    Examples
    --------
    >>> import featuregraph as fg
    >>> graph = fg.compile_graph("point-hole", rollouts=0, seed=1)
    >>> again = graph_from_document(graph.to_dict())
    >>> sorted(again.nodes) == sorted(graph.nodes)
    True
    """
    problems = list(world_document_problems(doc["world"], file, prefix="world."))
    bad = []
    g = FeatureGraph(document=doc)
    for i, m in enumerate(doc["models"]):
        if m["id"] in g.models:
            bad.append((f"models[{i}].id", f"duplicate model id {m['id']!r}"))
        g.models[m["id"]] = m
        bad += model_problems(m, f"models[{i}]")
    g.actions = [a["name"] for a in doc["actions"]]
    if len(set(g.actions)) != len(g.actions):
        bad.append(("actions", "duplicate action names"))
    for i, n in enumerate(doc["nodes"]):
        if n["id"] in g.nodes:
            bad.append((f"nodes[{i}].id", f"duplicate node id {n['id']!r}"))
        for k, mid in n["models"].items():
            if mid not in g.models:
                bad.append((f"nodes[{i}].models.{k}", f"unknown model id {mid!r}"))
            elif g.models[mid]["kind"] != k:
                bad.append((f"nodes[{i}].models.{k}", f"model {mid!r} is a "
                            f"{g.models[mid]['kind']} model, not a {k} model"))
        g.nodes[n["id"]] = Node(n["id"], n["kind"], n["velocity"], dict(n["models"]),
                                tuple(n["contacts"]), n.get("manifold"),
                                float(n.get("initial_probability", 0.0)),
                                n.get("label") or n["id"])
    for i, e in enumerate(doc["edges"]):
        for end in ("source", "target"):
            if e[end] not in g.nodes:
                bad.append((f"edges[{i}].{end}", f"unknown node id {e[end]!r}"))
        if e["kind"] == "action" and e["action"] not in g.actions:
            bad.append((f"edges[{i}].action", f"unknown action {e['action']!r}"))
        g.edges.append(Edge(e["source"], e["target"], e["kind"], e["action"],
                            int(e["count"]), float(e["probability"])))
    bad += _start_problems(doc, g.nodes, g.actions)
    if not problems:
        bad += _limits_problems(doc)
    for a, per in (doc.get("stuck") or {}).items():
        for nid in per if isinstance(per, dict) else ():
            if nid not in g.nodes:
                bad.append((f"stuck.{a}.{nid}", f"unknown node id {nid!r}"))
    problems += [Problem(file, path, msg) for path, msg in bad]
    if problems:
        raise FormatError(problems[:100] + ([Problem(file, "(file)", f"{len(problems) - 100} "
                                                     "more problems not shown")]
                                            if len(problems) > 100 else []))
    return g


def load_graph(path, display_name: str | None = None) -> FeatureGraph:
    """Read and validate a graph file.

    Parameters
    ----------
    path : str or os.PathLike
        A graph file written by ``featuregraph compile`` or
        :meth:`FeatureGraph.save`.
    display_name : str, optional
        How to name the file in error messages.

    Returns
    -------
    FeatureGraph
        Whose :meth:`~FeatureGraph.save` writes the file back byte-identically.

    Raises
    ------
    FormatError
        Unreadable file, wrong ``format``, unknown ``version``, schema violations
        or dangling references - every problem, with its field path.

    Examples
    --------
    >>> import featuregraph as fg
    >>> fg.load_graph("no-such.graph.json")
    Traceback (most recent call last):
    ...
    featuregraph.geometry.errors.FormatError: no-such.graph.json: (file): no such file
    """
    import json
    import os
    from pathlib import Path
    if not isinstance(path, (str, os.PathLike)):
        raise InputError([Problem("load_graph()", "path", "must be a graph file's path, got "
                                  f"{type(path).__name__}")])
    file = display_name or str(path)
    try:
        head = json.loads(Path(path).read_text(encoding="utf-8-sig"))
    except (OSError, ValueError, RecursionError):
        head = None
    if isinstance(head, dict) and head.get("format") == "featuregraph.graph" and \
            head.get("version") not in SUPPORTED_VERSIONS:
        raise FormatError([Problem(file, "version",
                                   f"graph format version {head.get('version')!r} is not "
                                   f"supported (this release reads "
                                   f"{', '.join(map(str, SUPPORTED_VERSIONS))})")])
    doc = read_json_document(path, "graph", expected_format="featuregraph.graph",
                             error_class=FormatError, display_name=file)
    graph = graph_from_document(doc, file)
    graph.path = Path(path)
    return graph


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

    Examples
    --------
    >>> import featuregraph as fg
    >>> graph = fg.compile_graph("point-hole", rollouts=0, seed=1)
    >>> stats = graph_statistics(graph)
    >>> stats["nodes"], stats["nodes_by_kind"]["free"]
    (56, 2)
    """
    import networkx as nx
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


def require_graph(graph, function, name="graph"):
    """``graph`` if it is a :class:`FeatureGraph`, else an :class:`InputError`
    naming the function and parameter and how to make one.

    Examples
    --------
    >>> import featuregraph as fg
    >>> try:
    ...     require_graph(fg.load_world("point-hole"), "Observer")
    ... except fg.InputError as exc:
    ...     print(exc.problems[0].message)
    must be a FeatureGraph (fg.compile_graph(world) or fg.load_graph(path)), got World
    """
    if not isinstance(graph, FeatureGraph):
        raise InputError([Problem(f"{function}()", name, "must be a FeatureGraph "
                                  "(fg.compile_graph(world) or fg.load_graph(path)), got "
                                  f"{type(graph).__name__}")])
    return graph
