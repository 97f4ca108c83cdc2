"""Node labels a person reads: the contact state in the world's own words.

A node id is the key (``E0.0.3+E0.0.4|f``, ``F0.10#0|m``, a cube's 200
characters in a corner); its label names what touches what, from the world's
obstacle names and each contact's kind and facing, and the motion:

====================================  ==========================================
node                                  label
====================================  ==========================================
a point on a block's top, at rest     ``block top, fixed``
a disk in a corner, sliding out       ``block left side + block bottom, sliding``
a triangle's vertex 1 on a table      ``body corner 1 on table top, fixed``
a cube flat in a corner               ``body flat on table top + body flat on
                                      wall-a +x side, fixed``
a round peg on its bore's floor       ``block bore wall + block floor, sliding``
                                      (a face up short of the top: a floor)
free space                            ``free, moving`` (a back-projection region:
                                      ``free, region 3 of down, moving``)
an impact                             ``impact on block top``
====================================  ==========================================

A face's facing is the kind's word for its outward normal
(:meth:`~featuregraph.geometry.kinds.base.WorldKind.facing`).  Labels that
would repeat (two halves of one top face, two bores of one plate) get ``(1)``,
``(2)``, ... in the order of the graph's nodes, so each is unique within the
graph.
"""

from __future__ import annotations

import math
from collections import Counter

import numpy as np

__all__ = ["contact_phrases", "node_labels"]


#: A face that faces up (down) but lies below the obstacle's top (above its
#: bottom) is a floor (a ceiling): a bore's, a pocket's, a step's.
_RECESSED = {"top": "floor", "underside": "ceiling"}


def _obstacle(world, c) -> str:
    return world.obstacles[int(c["obstacle"])].name


def _facing(world, c, normal=None, offset=None) -> str:
    """The kind's word for a face of contact ``c`` (its ``normal`` and
    ``offset``, ``n . x = offset``; ``c``'s own by default): ``floor`` or
    ``ceiling`` for a top or underside short of the obstacle's extreme along
    its normal."""
    normal = c["normal"] if normal is None else normal
    offset = c.get("offset") if offset is None else offset
    word = world.kind.facing(normal)
    if word in _RECESSED and offset is not None:
        n = np.asarray(normal, float)
        n = n / np.linalg.norm(n)
        extreme = float(np.max(world.obstacles[int(c["obstacle"])].points @ n))
        if float(offset) < extreme - world.tol.length:
            return _RECESSED[word]
    return word


def _flat(world, c, how):
    return f"{_obstacle(world, c)} {_facing(world, c)}" if how is None else \
        f"body {how} on {_obstacle(world, c)} {_facing(world, c)}"


def _surface(world, c):
    """A smooth surface contact (:mod:`featuregraph.geometry.surface_cspace`):
    the obstacle's surface, by its kind and which side is free."""
    cs = c.get("c_surface", {})
    inside = cs.get("side") == "inside"
    words = {"cylinder": "bore wall" if inside else "round side",
             "cone": "chamfer" if inside else "cone", "sphere": "socket" if inside else "ball",
             "circle": "round edge", "line": "edge"}
    if c["type"] == "plane":
        return f"{_obstacle(world, c)} {_facing(world, c)}"
    return f"{_obstacle(world, c)} {words.get(c['type'], c['type'])}"


#: Contact type -> its phrase (``None``: the body's touching feature, for
#: the vertex-on-face contacts that are grouped by face first).
_PHRASES = {
    "edge": lambda w, c: _flat(w, c, None) if "normal" in c else f"{_obstacle(w, c)} edge",
    "face": lambda w, c: _flat(w, c, None),
    "vertex": lambda w, c: f"{_obstacle(w, c)} corner",
    "B": lambda w, c: f"body corner {c['moving_vertex']} on {_obstacle(w, c)} "
                      f"{_facing(w, c)}",
    "A": lambda w, c: f"{_obstacle(w, c)} corner on body side {c['moving_edge']}",
    "edge-edge": lambda w, c: f"{_obstacle(w, c)} edge across a body edge",
}

#: How many of the body's vertices on one face (or the obstacle's on one body
#: face) say how it lies there.
_RESTING = {1: "corner", 2: "edge"}


def contact_phrases(world, contacts) -> list:
    """The phrases of a node's contacts (its graph JSON), in order, once each:
    a body's vertices on one obstacle face are one phrase (``body flat on
    table top``).

    Examples
    --------
    >>> import featuregraph as fg
    >>> world = fg.load_world("point-hole")
    >>> contact_phrases(world, [{"type": "edge", "obstacle": 0, "normal": [0.0, 1.0]},
    ...                         {"type": "vertex", "obstacle": 0}])
    ['block-with-hole top', 'block-with-hole corner']
    """
    out, on_face, under_face = [], {}, {}
    for c in contacts:
        groups = {"vertex-face": (on_face, ("obstacle", "face")),
                  "face-vertex": (under_face, ("obstacle", "moving_face"))}.get(c["type"])
        if groups is not None:
            table, fields = groups
            key = tuple(c[f] for f in fields)
            if key not in table:
                table[key] = [c, 0, len(out)]
                out.append(None)
            table[key][1] += 1
            continue
        maker = _PHRASES.get(c["type"])
        out.append(maker(world, c) if maker is not None else _surface(world, c))
    for c, count, at in on_face.values():
        out[at] = _flat(world, c, _RESTING.get(count, "flat"))
    flat_on = {c["obstacle"] for c, count, _ in on_face.values() if count > 2}
    for c, count, at in under_face.values():
        # an obstacle's vertices on a body face the body lies flat against repeat it
        out[at] = None if c["obstacle"] in flat_on else \
            f"{_obstacle(world, c)} {_RESTING.get(count, 'face')} on a body face"
    return list(dict.fromkeys(p for p in out if p is not None))


def _state(node) -> str:
    return "fixed" if node["velocity"] == "fixed" else "sliding"


def _space(node) -> str:
    """``free`` or, beyond the first free component, ``free space 2``, ..."""
    k = node["manifold"].split("#", 1)[-1]
    return "free" if k == "0" else f"free space {int(k) + 1}"


def _label(world, node, phrases_of) -> str:
    if node["kind"] == "impact":
        # what the impact adds, and what the body was already touching
        target = contact_phrases(world, node["contacts"])
        before = set(phrases_of.get(node.get("from"), ()))
        added = [p for p in target if p not in before] or target
        kept = [p for p in target if p in before]
        left = sorted(before - set(target))
        return "impact on " + " + ".join(added) + \
            (" while on " + " + ".join(kept) if kept else
             " from " + " + ".join(left) if left else "")
    if node["kind"] == "free":
        moving = "at rest" if node["velocity"] == "fixed" else "moving"
        if "action" in node:
            region = node["id"].split("|")[0].rsplit("/", 1)[-1]
            return f"{_space(node)}, region {region} of {node['action']}, {moving}"
        return f"{_space(node)}, {moving}"
    return " + ".join(contact_phrases(world, node["contacts"])) + ", " + _state(node)


def _where(geometry):
    """A point of a manifold (its geometry dict), or None."""
    t = geometry.get("type")
    if "representative_point" in geometry:
        return geometry["representative_point"]
    if t == "point":
        return geometry["point"]
    if t == "segment":
        return [0.5 * (a + b) for a, b in zip(geometry["start"], geometry["end"])]
    if t == "curve" and geometry.get("points"):
        return geometry["points"][len(geometry["points"]) // 2]
    if t == "arc":
        mid = 0.5 * (geometry["start_angle"] + geometry["end_angle"])
        return [geometry["center"][0] + geometry["radius"] * math.cos(mid),
                geometry["center"][1] + geometry["radius"] * math.sin(mid)]
    if geometry.get("samples"):
        mid = geometry["samples"][len(geometry["samples"]) // 2]
        if isinstance(mid, dict):                 # a ruled surface's segment at theta
            return [*(0.5 * (a + b) for a, b in zip(mid["start"], mid["end"])), mid["theta"]]
        return mid
    if t == "stratum" and geometry.get("pieces"):
        return _where(geometry["pieces"][0])
    return None


def _near(world, point) -> str:
    """``near (x, y) mm`` (and the body's angle where it turns)."""
    k = world.kind.translation_dims
    text = "near (" + ", ".join(f"{1000.0 * v:.0f}" for v in point[:k]) + ") mm"
    return text + "".join(f", {math.degrees(v):.0f} deg" for v in point[k:])


def node_labels(world, nodes, manifolds=()) -> dict:
    """Node id -> its label, unique within ``nodes``: a label that repeats
    gets where its manifold is (``manifolds``: the graph's, by id), and what
    still repeats a number, in the order of ``nodes``.

    Examples
    --------
    >>> import featuregraph as fg
    >>> world = fg.load_world("point-hole")
    >>> graph = fg.compile_graph(world, rollouts=0, seed=1)
    >>> labels = node_labels(world, graph.document["nodes"], graph.document["manifolds"])
    >>> labels["E0.0.3+E0.0.4|f"], labels["free#0|m"]
    ('block-with-hole left-facing side + block-with-hole floor, fixed', 'free, moving')
    >>> labels["E0.0.2|f"]                         # the top's right half (two halves)
    'block-with-hole top, fixed, near (28, 0) mm'
    >>> len(set(labels.values())) == len(labels)
    True
    """
    where = {m["id"]: _where(m.get("geometry", {})) for m in manifolds}
    phrases_of = {n["manifold"]: contact_phrases(world, n["contacts"]) for n in nodes
                  if n["kind"] == "contact"}
    plain = {n["id"]: _label(world, n, phrases_of) for n in nodes}
    count = Counter(plain.values())
    for n in nodes:
        if n["kind"] != "free" and count[plain[n["id"]]] > 1 and \
                where.get(n["manifold"]) is not None:
            plain[n["id"]] += ", " + _near(world, where[n["manifold"]])
    count = Counter(plain.values())
    seen, out = {}, {}
    for n in nodes:
        text = plain[n["id"]]
        if count[text] > 1:
            seen[text] = seen.get(text, 0) + 1
            text = f"{text} ({seen[text]})"
        out[n["id"]] = text
    return out
