"""The compiled schema check (fastjsonschema, draft 7) that lets a valid file
skip jsonschema must never pass what jsonschema rejects: every shipped schema,
on valid documents and on thousands of seeded mutations of them."""

import copy
import json

import numpy as np
import pytest

import featuregraph as fg
from featuregraph.geometry import formats
from featuregraph.worlds import bundled_world_path


def _leaves(node, path=()):
    """Every path into a document (dict keys and list indices)."""
    yield path
    if isinstance(node, dict):
        for k, v in node.items():
            yield from _leaves(v, path + (k,))
    elif isinstance(node, list):
        for i, v in enumerate(node[:3]):
            yield from _leaves(v, path + (i,))


_REPLACEMENTS = [None, True, -1, 0, 1.5, -0.0, 1e309, "x", "", [], [1.0], {}, {"z": 1}, 2 ** 40]


def _mutations(doc, rng, count):
    """``count`` documents, each with one change at a random path: a value
    replaced, a key dropped or added, a list emptied or grown."""
    paths = [p for p in _leaves(doc) if p]
    for _ in range(count):
        out = copy.deepcopy(doc)
        path = paths[int(rng.integers(len(paths)))]
        parent = out
        for k in path[:-1]:
            parent = parent[k]
        key = path[-1]
        how = int(rng.integers(4))
        if how == 0:
            parent[key] = copy.deepcopy(_REPLACEMENTS[int(rng.integers(len(_REPLACEMENTS)))])
        elif how == 1 and isinstance(parent, dict):
            del parent[key]
        elif how == 2 and isinstance(parent[key], dict):
            parent[key]["unexpected_field"] = 1
        elif isinstance(parent[key], list):
            parent[key] = [] if rng.random() < 0.5 else parent[key] * 3
        else:
            parent[key] = copy.deepcopy(_REPLACEMENTS[int(rng.integers(len(_REPLACEMENTS)))])
        yield path, out


def _trimmed(node, keep=8):
    """A document with its long lists cut to ``keep`` items (the schema checks
    items alike; jsonschema takes 0.2 s on a whole graph)."""
    if isinstance(node, dict):
        return {k: _trimmed(v, keep) for k, v in node.items()}
    if isinstance(node, list):
        return [_trimmed(v, keep) for v in node[:keep]]
    return node


def _documents():
    world = json.loads(bundled_world_path("point-hole").read_text())
    graph = fg.compile_graph("point-hole", rollouts=5, seed=1, calibration_trials=1)
    cspace = fg.compute_cspace(fg.load_world("box-corner")).to_dict()
    spatial = json.loads(bundled_world_path("round-peg").read_text())
    return [("world", world), ("world", spatial), ("graph", _trimmed(graph.to_dict())),
            ("cspace", _trimmed(cspace))]


@pytest.fixture(scope="module")
def documents():
    return _documents()


def _jsonschema_valid(doc, name):
    import jsonschema
    return not list(jsonschema.Draft202012Validator(formats.load_schema(name))
                    .iter_errors(doc))


def test_valid_documents_pass_the_fast_check(documents):
    for name, doc in documents:
        assert _jsonschema_valid(doc, name)
        assert formats._passes_fast(doc, name), name


def test_the_fast_check_never_passes_what_jsonschema_rejects(documents):
    rng = np.random.default_rng(20261224)
    rejected = 0
    for name, doc in documents:
        for path, bad in _mutations(doc, rng, 500):
            if formats._passes_fast(bad, name):
                assert _jsonschema_valid(bad, name), (name, path)
            else:
                rejected += 1
    assert rejected > 1000          # the mutations do break documents


def test_a_graph_missing_a_partition_action_is_refused():
    """The one 2020-12 keyword (``dependentRequired``) carried over to draft 7."""
    graph = fg.compile_graph("point-hole", rollouts=5, seed=1, calibration_trials=0)
    doc = graph.to_dict()
    node = next(n for n in doc["nodes"] if "partition" in n)
    del node["action"]
    assert not formats._passes_fast(doc, "graph")
    assert any("'action' is a dependency of 'partition'" in p.message
               for p in formats.schema_problems(doc, "graph", "g.json"))
