"""The shipped schemas say what every field means (world, graph, cspace,
evaluation: each field's description, with units); the world and graph files'
references (docs/world-format.md, graph-format.md) are what the schemas give,
and the world page's example is a valid world."""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

import featuregraph as fg
from featuregraph.geometry.formats import schema_fields

__all__: list = []

DOCS = Path(__file__).resolve().parents[1] / "docs"


@pytest.mark.parametrize("name", ["world", "graph", "cspace", "evaluation"])
def test_every_field_of_every_schema_says_what_it_means(name):
    rows = schema_fields(name)
    assert len(rows) > 10
    assert [path for path, _, _, text in rows if not text] == [], name


def test_the_page_is_the_schemas():
    proc = subprocess.run([sys.executable, str(DOCS / "scripts" / "schema_pages.py"),
                           "--check"], capture_output=True, text=True)
    assert proc.returncode == 0, "run python docs/scripts/schema_pages.py"


def test_the_pages_example_is_a_world():
    text = (DOCS / "world-format.md").read_text(encoding="utf-8")
    doc = json.loads(re.search(r"```json\n(.*?)```", text, re.S).group(1))
    world = fg.load_world(doc)
    assert world.name == "table" and fg.compute_cspace(world).counts()["free"] == 1
