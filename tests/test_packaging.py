"""Every source folder of the package is installed: the wheel's package list
in ``pyproject.toml`` names each folder that holds an ``__init__.py``."""

from pathlib import Path

import pytest

__all__: list = []

tomllib = pytest.importorskip("tomllib")       # Python >= 3.11

REPO = Path(__file__).resolve().parents[1]


def test_every_subpackage_is_listed_for_installation():
    conf = tomllib.loads((REPO / "pyproject.toml").read_text())["tool"]["setuptools"]
    listed = set(conf["packages"])
    found = {"featuregraph"}
    for init in REPO.rglob("__init__.py"):
        rel = init.parent.relative_to(REPO)
        if rel.parts and rel.parts[0] in ("geometry", "compiler", "projection", "runtime",
                                          "worlds"):
            found.add(".".join(("featuregraph",) + rel.parts))
    assert found == listed, (sorted(found - listed), sorted(listed - found))
    for pkg, folder in conf["package-dir"].items():
        assert (REPO / folder / "__init__.py").is_file(), pkg
