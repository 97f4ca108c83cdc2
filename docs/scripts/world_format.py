"""Write docs/world-format.md, the world file's reference, from the shipped JSON
Schema (every field's meaning, units and default are the schema's
``description``s, so editors show the same words).

Usage: python docs/scripts/world_format.py [--check]

``--check`` writes nothing and exits 1 when the file is not what the schema gives.
"""

from __future__ import annotations

import sys
from pathlib import Path

from featuregraph.geometry.formats import schema_fields

__all__ = ["main", "page"]

OUT = Path(__file__).resolve().parents[1] / "world-format.md"

HEAD = """# The world file

A world is one JSON file (`"format": "featuregraph.world"`, `"version": 1`): the body
that moves, the fixed obstacles, where the body starts and how uncertain that is,
friction, the compliant controller, the named actions and the sensor. Lengths are in
`units.length` (default metres), forces in `units.force` (default newtons), angles in
radians. Mesh paths are relative to the world file's folder and must stay inside it.
`featuregraph cspace WORLD` checks a file and reports every problem with its field
path; the bundled worlds (`featuregraph worlds`, in `worlds/`) are examples of every
kind.

This page is generated from the schema `geometry/schemas/world.schema.json` by
`docs/scripts/world_format.py`; editors that read JSON Schemas show the same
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


def page() -> str:
    """The page's Markdown."""
    rows = [f"| `{path}` | {'yes' if req else ''} | {takes.replace('|', chr(92) + '|')} | "
            f"{text} |" for path, req, takes, text in schema_fields("world")]
    return HEAD + "\n".join(rows) + "\n"


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    text = page()
    if "--check" in argv:
        return 0 if OUT.read_text(encoding="utf-8") == text else 1
    OUT.write_text(text, encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
