"""The bundled worlds (JSON files in this folder, meshes in ``meshes/``).

Each world file carries its own one-paragraph ``description``.
"""

from __future__ import annotations

import json
from importlib import resources
from pathlib import Path

__all__ = ["bundled_world_paths", "bundled_world_path", "describe_bundled"]


def bundled_world_paths() -> dict:
    """Map bundled world name -> path of its JSON file, sorted by name."""
    root = resources.files(__name__)
    out = {}
    for entry in root.iterdir():
        if entry.name.endswith(".json"):
            out[entry.name[:-5]] = Path(str(entry))
    return dict(sorted(out.items()))


def bundled_world_path(name: str):
    """Path of the bundled world ``name``, or ``None`` if there is none."""
    return bundled_world_paths().get(name)


def describe_bundled() -> list:
    """``(name, dimension, first sentence of the description)`` per bundled world."""
    rows = []
    for name, path in bundled_world_paths().items():
        doc = json.loads(path.read_text(encoding="utf-8"))
        desc = doc.get("description", "")
        first = desc.split(". ")[0].rstrip(".") + "." if desc else ""
        rows.append((name, int(doc.get("dimension", 0)), first))
    return rows
