"""The README's and the reference's Python examples run as written (the worked
example of a world from scratch, and the lower-level modules)."""

import re
from pathlib import Path

import pytest

__all__: list = []

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
#: The sections whose Python examples run, and the file each is in.
RUN = {"## Python API": README, "### Lower-level modules": ROOT / "docs" / "reference.md",
       "## Your robot's data": README}


def _blocks():
    out = []
    for title, path in RUN.items():
        text = path.read_text(encoding="utf-8")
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
