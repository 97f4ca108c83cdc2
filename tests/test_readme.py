"""The README's Python examples run as written (the worked example of a world
from scratch, and the lower-level modules)."""

import re
from pathlib import Path

import pytest

__all__: list = []

README = Path(__file__).resolve().parents[1] / "README.md"
RUN = ("## Python API", "### Lower-level modules", "## Your robot's data")


def _blocks():
    text = README.read_text(encoding="utf-8")
    out = []
    for title in RUN:
        start = text.index(title + "\n")
        nxt = re.search(r"^#{2,3} ", text[start + len(title):], re.M)
        section = text[start:start + len(title) + (nxt.start() if nxt else len(text))]
        out += [(title, b) for b in re.findall(r"```python\n(.*?)```", section, re.S)]
    return out


@pytest.mark.parametrize("title,code", _blocks(), ids=lambda v: v[:24] if isinstance(v, str)
                         else None)
def test_readme_example_runs(title, code, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    exec(compile(code, f"README {title}", "exec"), {"__name__": "readme"})  # noqa: S102
    out = capsys.readouterr().out
    if title == "## Python API":
        assert "the observer says" in out and (tmp_path / "step.graph.json").is_file()


def test_the_examples_are_found():
    assert {t for t, _ in _blocks()} == set(RUN)
