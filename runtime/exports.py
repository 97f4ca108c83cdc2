"""Feature graphs in other tools' formats: GraphML, Graphviz DOT, node-link JSON."""

from __future__ import annotations

import io
import json

import networkx as nx

__all__ = ["export_graph", "FORMATS"]

FORMATS = ("graphml", "dot", "node-link")


def _scalar(v):
    if v is None:
        return ""
    if isinstance(v, (bool, int, float, str)):
        return v
    return json.dumps(v)


def _flat(graph):
    """A MultiDiGraph whose attributes are all scalars (GraphML needs that)."""
    g = nx.MultiDiGraph()
    for n, data in graph.to_networkx().nodes(data=True):
        g.add_node(n, **{k: _scalar(v) for k, v in data.items()})
    for a, b, k, data in graph.to_networkx().edges(keys=True, data=True):
        g.add_edge(a, b, key=k, **{kk: _scalar(v) for kk, v in data.items()})
    return g


def _dot_id(s):
    return '"' + str(s).replace('\\', '\\\\').replace('"', '\\"') + '"'


def export_graph(graph, fmt: str) -> str:
    """Text of ``graph`` (a :class:`~featuregraph.runtime.graphio.FeatureGraph`) in
    ``fmt``: ``graphml``, ``dot`` or ``node-link``.

    Examples
    --------
    >>> import featuregraph as fg
    >>> graph = fg.compile_graph("point-hole", rollouts=0, seed=1)
    >>> export_graph(graph, "dot").splitlines()[0]
    'digraph "point-hole" {'
    """
    g = _flat(graph)
    if fmt == "graphml":
        buf = io.BytesIO()
        nx.write_graphml(g, buf, encoding="utf-8")
        return buf.getvalue().decode("utf-8")
    if fmt == "node-link":
        return json.dumps(nx.node_link_data(g, edges="edges"), indent=1) + "\n"
    if fmt == "dot":
        colour = {"free": "lightblue", "contact": "palegreen", "impact": "salmon"}
        lines = [f"digraph {_dot_id(graph.document['world']['name'])} {{",
                 "  node [style=filled];"]
        for n in graph.nodes.values():
            label = _dot_id(n.id)[:-1] + "\\n" + \
                f"{n.models['constraint']} {n.velocity[0]} {n.models['hf']}" + '"'
            lines.append(f"  {_dot_id(n.id)} [label={label}, "
                         f"fillcolor={colour.get(n.kind, 'white')}];")
        for e in graph.edges:
            attrs = f"label={_dot_id(e.action)}" if e.action else "style=dashed"
            lines.append(f"  {_dot_id(e.source)} -> {_dot_id(e.target)} [{attrs}];")
        lines.append("}")
        return "\n".join(lines) + "\n"
    raise ValueError(f"unknown export format {fmt!r}")
