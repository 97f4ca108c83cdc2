"""Write docs/world-format.md and docs/graph-format.md, the world and graph files'
references, from the shipped JSON Schemas (every field's meaning, units and
default are the schema's ``description``s, so editors show the same words).

Usage: python docs/scripts/schema_pages.py [--check]

``--check`` writes nothing and exits 1 when a page is not what its schema gives.
"""

from __future__ import annotations

import sys
from pathlib import Path

from featuregraph.geometry.formats import schema_fields

__all__ = ["main", "page", "PAGES"]

DOCS = Path(__file__).resolve().parents[1]

WORLD_HEAD = """# The world file

A world is one JSON file (`"format": "featuregraph.world"`, `"version": 1`): the body
that moves, the fixed obstacles, where the body starts and how uncertain that is,
friction, the compliant controller, the named actions and the sensor. Lengths are in
`units.length` (default metres), forces in `units.force` (default newtons), angles in
radians. Mesh paths are relative to the world file's folder and must stay inside it.
`featuregraph cspace WORLD` checks a file and reports every problem with its field
path; the bundled worlds (`featuregraph worlds`, in `worlds/`) are examples of every
kind.

This page is generated from the schema `geometry/schemas/world.schema.json` by
`docs/scripts/schema_pages.py`; editors that read JSON Schemas show the same
descriptions.

A minimal 2-D world (a disk above a table, pushed down):

```json
{"format": "featuregraph.world", "version": 1, "name": "table", "dimension": 2,
 "moving": {"shape": "disk", "radius": 0.002},
 "obstacles": [{"name": "table", "vertices": [[-0.05, -0.01], [0.05, -0.01], [0.05, 0.0], [-0.05, 0.0]]}],
 "start": {"pose": [0.0, 0.01], "sigma": [0.001, 0.0005]},
 "friction": 0.2,
 "controller": {"type": "generalized-damper", "damping": [10.0, 10.0], "cone_half_angle_deg": 5.0},
 "actions": [{"name": "down", "force": [0.0, -1.0]}],
 "sensor": {"rate_hz": 1000, "force_sigma": 0.02, "position_sigma": 2e-05}}
```

| field | required | takes | meaning |
| --- | --- | --- | --- |
"""


GRAPH_HEAD = """# The graph file

`featuregraph compile` writes one JSON file (`"format": "featuregraph.graph"`,
`"version": 1`) that holds everything the observer needs: the world it was compiled
from, the C-space manifolds and their adjacency, the measurement models (each written
once), the nodes with their readable labels, the path and action edges with their
probabilities, the start distribution, and the calibration of the observer's answers.
A node's `id` is its key everywhere (traces' `label` column, the observer's output);
its `label` is the contact state in the world's words. `fg.load_graph(path)` reads and
checks one (every problem with its field path) and `.save(path)` writes it back byte
for byte; `featuregraph inspect` summarises it and `featuregraph export` converts it for
networkx, yEd, Gephi or Graphviz.

This page is generated from the schema `geometry/schemas/graph.schema.json` by
`docs/scripts/schema_pages.py`. The contact objects and manifold geometries are the
cspace file's (`geometry/schemas/cspace.schema.json`); the constraint components'
fields are listed in `featuregraph.geometry.component_specs`.

| field | required | takes | meaning |
| --- | --- | --- | --- |
"""

#: Schema -> (page, its head).
PAGES = {"world": (DOCS / "world-format.md", WORLD_HEAD),
         "graph": (DOCS / "graph-format.md", GRAPH_HEAD)}


def page(name) -> str:
    """A schema's page (Markdown)."""
    rows = [f"| `{path}` | {'yes' if req else ''} | {takes.replace('|', chr(92) + '|')} | "
            f"{text} |" for path, req, takes, text in schema_fields(name)]
    return PAGES[name][1] + "\n".join(rows) + "\n"


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    stale = []
    for name, (out, _) in PAGES.items():
        text = page(name)
        if "--check" in argv:
            if not out.is_file() or out.read_text(encoding="utf-8") != text:
                stale.append(out.name)
        else:
            out.write_text(text, encoding="utf-8")
    return 1 if stale else 0


if __name__ == "__main__":
    sys.exit(main())
