"""A feature graph as one self-contained interactive web page (no network).

The page draws the folded graph of :mod:`.graphview` as SVG and embeds every
node's record, so that a graph of hundreds of nodes can be explored: drag to
pan, wheel to zoom, click a group to list its nodes (kind, velocity, models,
contacts with their geometry, start probability) and the action edges leaving
them with their probabilities, pick one action to see only its edges, search
by node id or contact key.
"""

from __future__ import annotations

import html
import json

from featuregraph.geometry.formats import save_text

from .graphview import layered_layout, summary_graph

__all__ = ["graph_page", "write_graph_html"]

_PAGE = """<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8">
<title>__TITLE__</title>
<style>
body { margin: 0; font: 13px sans-serif; display: flex; height: 100vh; }
#view { flex: 1; position: relative; background: #fafafa; }
#bar { position: absolute; top: 8px; left: 8px; background: #fffe; padding: 6px;
       border: 1px solid #ccc; border-radius: 4px; }
#side { width: 380px; overflow: auto; border-left: 1px solid #ccc; padding: 8px;
        background: white; }
svg { width: 100%; height: 100%; cursor: grab; }
.g rect { stroke: #777; stroke-width: 0.6; rx: 5; }
.g.free rect { fill: #c6dbef; } .g.contact rect { fill: #c7e9c0; }
.g.start rect { stroke: #08519c; stroke-width: 2; }
.g.hit rect { stroke: #e6550d; stroke-width: 2.5; }
.g text { font-size: 10px; text-anchor: middle; pointer-events: none; }
.e { fill: none; stroke-width: 1; }
.e.path { stroke: #bbb; stroke-dasharray: 3 2; } .e.impact { stroke: #de2d26; }
.e.action { stroke: #222; } .e.dim { opacity: 0.08; } .e.on { stroke-width: 2.5; }
#legend { position: absolute; bottom: 8px; left: 8px; background: #fffe; padding: 6px;
          border: 1px solid #ccc; border-radius: 4px; font-size: 12px; }
#legend svg { width: 34px; height: 12px; vertical-align: middle; cursor: default; }
table { border-collapse: collapse; } td { padding: 1px 4px; vertical-align: top; }
h3 { margin: 10px 0 4px; } code { font-size: 12px; }
</style></head><body>
<div id="view"><div id="bar"><b>__TITLE__</b><br>
action <select id="act"><option value="">all</option></select>
search <input id="q" size="14" placeholder="label, node id or contact">
<br><small>drag: pan · wheel: zoom · click a box: its nodes</small></div>
<div id="legend">
<svg><rect x="2" y="1" width="30" height="10" rx="3" fill="#c7e9c0" stroke="#777"/></svg>
a contact state (its fixed and moving nodes)<br>
<svg><rect x="2" y="1" width="30" height="10" rx="3" fill="#c6dbef" stroke="#777"/></svg>
free space (or one back-projection region)<br>
<svg><rect x="2" y="1" width="30" height="10" rx="3" fill="#fff" stroke="#08519c"
stroke-width="2"/></svg> where the body may start<br>
<svg><path d="M2,6H28" stroke="#222" marker-end="url(#ar)"/></svg> action edge
(rollouts went there; thicker: more)<br>
<svg><path d="M2,6H28" stroke="#de2d26" marker-end="url(#ar)"/></svg> through an
impact<br>
<svg><path d="M2,6H28" stroke="#bbb" stroke-dasharray="3 2" marker-end="url(#ar)"/></svg>
path edge (adjacent in C-space)<br>
<small>second line of a box: f fixed, m moving; the high-frequency class
(S stationary, MF moving free, MC moving in contact, I impact)</small></div>
<svg id="svg"><defs><marker id="ar" viewBox="0 0 10 10" refX="10" refY="5"
markerUnits="userSpaceOnUse" markerWidth="9" markerHeight="9" orient="auto">
<path d="M0,0L10,5L0,10z" fill="#555"/></marker></defs><g id="root"></g></svg></div>
<div id="side"><p>Click a box to see its nodes.</p>__SUMMARY__</div>
<script id="data" type="application/json">__DATA__</script>
<script>
"use strict";
const D = JSON.parse(document.getElementById("data").textContent);
const NS = "http://www.w3.org/2000/svg", W = 230, H = 34, DX = 320, DY = 52;
const root = document.getElementById("root"), side = document.getElementById("side");
const act = document.getElementById("act");
D.actions.forEach(a => { const o = document.createElement("option");
  o.value = o.textContent = a; act.appendChild(o); });
function el(tag, attrs, parent) { const e = document.createElementNS(NS, tag);
  for (const k in attrs) e.setAttribute(k, attrs[k]); parent.appendChild(e); return e; }
const at = k => [D.groups[k].x * DX, -D.groups[k].y * DY];
// an edge ends on its target box's border (the arrowhead outside the box)
function border(x, y, mx, my) { const dx = x - mx, dy = y - my,
  s = Math.min((W / 2 + 3) / Math.max(Math.abs(dx), 1e-9), (H / 2 + 3) / Math.max(Math.abs(dy), 1e-9));
  return s < 1 ? [x - dx * s, y - dy * s] : [x, y]; }
const edges = D.edges.map(e => { const [x0, y0] = at(e.s), [x1, y1] = at(e.t);
  const bend = x0 === x1 ? Math.min(0.5, 220 / Math.max(Math.abs(y1 - y0), 1)) : 0.08, mx = (x0 + x1) / 2 - (y1 - y0) * bend,
        my = (y0 + y1) / 2 + (x1 - x0) * bend;
  const [ex, ey] = border(x1, y1, mx, my);
  const p = el("path", {d: `M${x0},${y0} Q${mx},${my} ${ex},${ey}`,
    class: "e " + e.kind, "marker-end": "url(#ar)"}, root);
  p.style.strokeWidth = e.kind === "action" ? 0.6 + 0.5 * Math.log10(1 + e.count) : "";
  return Object.assign({el: p}, e); });
const boxes = {};
for (const k in D.groups) { const g = D.groups[k], [x, y] = at(k);
  const b = el("g", {class: "g " + g.kind + (g.start > 0 ? " start" : "")}, root);
  el("rect", {x: x - W / 2, y: y - H / 2, width: W, height: H}, b);
  el("text", {x: x, y: y - 3}, b).textContent = g.label.length > 40 ?
    g.label.slice(0, 38) + "\u2026" : g.label;
  el("text", {x: x, y: y + 11}, b).textContent = g.what;
  const t = el("title", {}, b); t.textContent = g.label;
  b.addEventListener("click", ev => { ev.stopPropagation(); show(k); });
  boxes[k] = b; }
function esc(s) { return String(s).replace(/[&<>"]/g, c => ({"&": "&amp;", "<": "&lt;",
  ">": "&gt;", '"': "&quot;"}[c])); }
function contact(c) { const g = c.normal ? `n=(${c.normal.map(v => v.toPrecision(3))}),
  d=${(+c.offset).toPrecision(4)}` : c.point ? `at (${c.point.map(v => v.toPrecision(4))})` : "";
  return `<code>${esc(c.key || c.type)}</code> ${esc(c.type)} ${g}`; }
function show(k) { const g = D.groups[k], a = act.value;
  edges.forEach(e => { const on = e.s === k || e.t === k;
    e.el.classList.toggle("on", on); e.el.classList.toggle("dim", !on ||
      (a && e.kind === "action" && !e.actions.includes(a))); });
  let h = `<h3>${esc(g.label)}</h3><p>${g.members.length} node(s), start probability
    ${g.start.toPrecision(3)}</p>`;
  for (const id of g.members) { const n = D.nodes[id];
    h += `<h3>${esc(n.label || id)}</h3><p><code>${esc(id)}</code></p><table><tr><td>kind</td><td>${n.kind},
      ${n.velocity}</td></tr><tr><td>models</td><td>${Object.entries(n.models).map(
      ([s, m]) => `${s} <code>${esc(m)}</code> (${esc(D.models[m] || "?")})`).join("<br>")}
      </td></tr>`;
    if (n.contacts.length) h += `<tr><td>contacts</td><td>${n.contacts.map(contact)
      .join("<br>")}</td></tr>`;
    if (n.reach) h += `<tr><td>reaches</td><td>${n.reach.map(esc).join(", ")}</td></tr>`;
    const out = (D.out[id] || []).filter(e => !a || e.a === a);
    if (out.length) h += `<tr><td>action edges</td><td>${out.map(e => `${esc(e.a)} \u2192
      ${esc((D.nodes[e.t] || {}).label || e.t)} p=${e.p.toPrecision(3)} (${e.c})`)
      .join("<br>")}</td></tr>`;
    h += "</table>"; }
  side.innerHTML = h; }
act.addEventListener("change", () => { const a = act.value;
  edges.forEach(e => e.el.classList.toggle("dim", !!a && e.kind === "action" &&
    !e.actions.includes(a))); });
document.getElementById("q").addEventListener("input", ev => {
  const q = ev.target.value.trim().toLowerCase();
  for (const k in boxes) boxes[k].classList.toggle("hit", !!q &&
    (k.toLowerCase().includes(q) || D.groups[k].label.toLowerCase().includes(q) ||
     D.groups[k].members.some(m => m.toLowerCase().includes(q)))); });
const svg = document.getElementById("svg");
let view = {x: 0, y: 0, s: 1}, drag = null;
function apply() { root.setAttribute("transform",
  `translate(${-view.x * view.s},${-view.y * view.s}) scale(${view.s})`); }
function fit() { const r = svg.getBoundingClientRect();
  let x0 = Infinity, x1 = -Infinity, y0 = Infinity, y1 = -Infinity;
  for (const k in D.groups) { const [x, y] = at(k); x0 = Math.min(x0, x - W / 2);
    x1 = Math.max(x1, x + W / 2); y0 = Math.min(y0, y - H); y1 = Math.max(y1, y + H); }
  view.s = Math.min(r.width / (x1 - x0 + 40), r.height / (y1 - y0 + 40), 1.5) || 1;
  view.x = (x0 + x1) / 2 - r.width / view.s / 2;
  view.y = (y0 + y1) / 2 - r.height / view.s / 2; apply(); }
svg.addEventListener("mousedown", ev => { drag = [ev.clientX, ev.clientY, view.x, view.y]; });
window.addEventListener("mouseup", () => { drag = null; });
window.addEventListener("mousemove", ev => { if (!drag) return;
  view.x = drag[2] - (ev.clientX - drag[0]) / view.s;
  view.y = drag[3] - (ev.clientY - drag[1]) / view.s; apply(); });
svg.addEventListener("wheel", ev => { ev.preventDefault();
  const r = svg.getBoundingClientRect(), f = ev.deltaY < 0 ? 1.15 : 1 / 1.15;
  const px = view.x + (ev.clientX - r.left) / view.s, py = view.y + (ev.clientY - r.top) / view.s;
  view.s *= f; view.x = px - (ev.clientX - r.left) / view.s;
  view.y = py - (ev.clientY - r.top) / view.s; apply(); }, {passive: false});
svg.addEventListener("click", () => { edges.forEach(e => e.el.classList.remove("on", "dim"));
  act.dispatchEvent(new Event("change")); });
fit();
</script></body></html>
"""


def _what(grp, nodes, models):
    if grp.kind == "free" and len(grp.members) > 2:
        return f"{len(grp.members)} partitions"
    vel = " ".join(sorted({nodes[m]["velocity"][0] for m in grp.members}))
    hf = sorted({models.get(nodes[m]["models"].get("hf"), "?") for m in grp.members})
    return f"{vel}  {'/'.join(hf)}"


def graph_page(graph, action=None) -> str:
    """The page's HTML text.

    Parameters
    ----------
    graph : FeatureGraph
    action : str, optional
        Only this action's edges and partitions (the page can still filter).

    Returns
    -------
    str
        One HTML document with its data, styles and script inline.

    Examples
    --------
    >>> import featuregraph as fg
    >>> g = fg.compile_graph("point-hole", rollouts=0, backprojection_cells=0)
    >>> page = graph_page(g)
    >>> page.startswith("<!DOCTYPE html>"), "src=" in page, "<link" in page
    (True, False, False)
    """
    doc = graph.document
    s = summary_graph(doc, action)
    pos = layered_layout(s)
    nodes = {n["id"]: n for n in doc["nodes"]}
    hf_type = {m["id"]: m.get("type", m["kind"]) for m in doc["models"]}
    letters = {"stationary": "S", "moving-free": "MF", "moving-contact": "MC", "impact": "I"}
    short = {mid: letters.get(t, t) for mid, t in hf_type.items()}
    groups = {}
    for k, (x, y) in pos.items():
        grp = s.nodes[k]["group"]
        groups[k] = {"label": grp.label, "kind": grp.kind, "x": x, "y": y,
                     "start": grp.start, "members": grp.members,
                     "what": _what(grp, nodes, short)}
    out = {}
    for e in doc["edges"]:
        if e["kind"] == "action" and (action is None or e["action"] == action):
            out.setdefault(e["source"], []).append({"a": e["action"], "t": e["target"],
                                                    "p": e["probability"], "c": e["count"]})
    shown = {m for g in groups.values() for m in g["members"]}
    targets = {e["t"] for es in out.values() for e in es}
    data = {
        "groups": groups,
        "edges": [{"s": a, "t": b, "kind": d["kind"], "count": d["count"],
                   "actions": sorted(d["actions"])} for a, b, d in s.edges(data=True)],
        "nodes": {nid: {"kind": n["kind"], "velocity": n["velocity"], "models": n["models"],
                        "contacts": n["contacts"], "label": n.get("label", nid),
                        "reach": (n.get("partition") or {}).get("reach")}
                  for nid, n in nodes.items() if nid in shown or nid in targets},
        "models": hf_type, "out": out,
        "actions": [a["name"] for a in doc["actions"]] if action is None else [action],
        "width": 1 + max((x for x, _ in pos.values()), default=0),
        "height": max((sum(1 for x2, _ in pos.values() if x2 == x)
                       for x, _ in pos.values()), default=1),
    }
    title = (f"{doc['world']['name']}: feature graph, {len(doc['nodes'])} nodes in "
             f"{len(groups)} groups" + (f", action {action}" if action else ""))
    impacts = sum(1 for n in doc["nodes"] if n["kind"] == "impact")
    summary = (f"<p>{len(doc['nodes'])} nodes ({impacts} impact nodes drawn as red edges), "
               f"{len(doc['edges'])} edges, {len(doc['models'])} models.</p>")
    text = json.dumps(data, separators=(",", ":")).replace("</", "<\\/")
    return (_PAGE.replace("__TITLE__", html.escape(title)).replace("__SUMMARY__", summary)
            .replace("__DATA__", text))


def write_graph_html(graph, path, action=None) -> None:
    """Write :func:`graph_page` to ``path`` atomically.

    Examples
    --------
    >>> import featuregraph as fg
    >>> graph = fg.compile_graph("point-hole", rollouts=0, seed=1)
    >>> import os, tempfile
    >>> path = os.path.join(tempfile.mkdtemp(), "graph.html")
    >>> write_graph_html(graph, path)
    >>> open(path, encoding="utf-8").read(15)
    '<!DOCTYPE html>'
    """
    save_text(path, graph_page(graph, action), {".html", ".htm"}, "page")
