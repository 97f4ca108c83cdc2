"""docs/tutorial.md as written: its world files are valid, every command it shows
runs, and what it quotes of the C-space and the trials' files holds."""

from __future__ import annotations

import csv
import re
import shlex
from pathlib import Path

import pytest

from featuregraph.compiler.cli import main

__all__: list = []

TUTORIAL = Path(__file__).resolve().parents[1] / "docs" / "tutorial.md"


def _parts():
    text = TUTORIAL.read_text(encoding="utf-8")
    files = dict(re.findall(r"Save this as `([^`]+)`.*?```json\n(.*?)```", text, re.S))
    commands = [shlex.split(line) for block in re.findall(r"```bash\n(.*?)```", text, re.S)
                for line in block.splitlines() if line.strip()]
    return text, files, commands


def test_the_tutorial_runs_as_written(tmp_path, monkeypatch, capsys):
    text, files, commands = _parts()
    assert set(files) == {"step.json", "corner.json"} and len(commands) == 13
    monkeypatch.chdir(tmp_path)
    for name, body in files.items():
        (tmp_path / name).write_text(body, encoding="utf-8")
    said = {}
    for argv in commands:
        assert argv[0] == "featuregraph"
        assert main(argv[1:]) == 0, argv
        said[" ".join(argv[1:3])] = capsys.readouterr().err
    # what it quotes of the C-spaces
    for key in ("cspace step.json", "cspace corner.json"):
        summary = said[key].strip().splitlines()[-1]
        counts = summary.split(";")[0]
        assert counts in text, counts
    # the trial's and the observer's columns
    with open("trial.csv") as fh:
        assert next(csv.reader(fh)) == ["t", "x", "y", "fx", "fy", "action", "label"]
    with open("probs.csv") as fh:
        assert next(csv.reader(fh))[:4] == ["t", "map", "fit", "unexplained"]
    with open("corner-trial.csv") as fh:
        assert next(csv.reader(fh))[:7] == ["t", "x", "y", "z", "fx", "fy", "fz"]
    last = list(csv.DictReader(open("corner-probs.csv")))[-1]["map"]
    assert last == "F0.10+F1.0|f" and "F0.10+F1.0|f" in text
    assert "table top + wall -x face, fixed" in said["observe corner.graph.json"]
