"""Every bad input gets exit 2 with a clear message; awkward valid input exits 0.

The corpus (``bad_inputs``) is seeded; each case runs the CLI's ``main`` in
process inside a fresh folder holding the shared fixtures, and is checked for
its exit code, one ``featuregraph: ...`` line per problem with no traceback and
no numpy reprs, the words the case names, and no output file left behind.
"""

from __future__ import annotations

import contextlib
import io
import os
import shutil
from pathlib import Path

import pytest

from bad_inputs import corpus, make_fixtures

from featuregraph.compiler.cli import main

FIXTURES = ("w2.json", "w3.json", "g.json", "t.csv")


@pytest.fixture(scope="module")
def fixture_dir(tmp_path_factory):
    folder = tmp_path_factory.mktemp("fixtures")
    make_fixtures(folder)
    return folder


def run_case(case, fixtures: Path, work: Path):
    """Run one case in ``work``; returns (exit code, stderr text)."""
    for name in FIXTURES:
        shutil.copy(fixtures / name, work / name)
    for name, content in case.files.items():
        path = work / name
        path.parent.mkdir(parents=True, exist_ok=True)
        if isinstance(content, bytes):
            path.write_bytes(content)
        else:
            path.write_text(content, encoding="utf-8", newline="")
    err, out = io.StringIO(), io.StringIO()
    old = os.getcwd()
    os.chdir(work)
    try:
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(out):
            try:
                code = main(case.argv)
            except SystemExit as exc:     # argparse's own usage errors
                code = exc.code
    finally:
        os.chdir(old)
    return code, err.getvalue()


def check_case(case, code, err, work):
    allowed = case.exit if isinstance(case.exit, tuple) else (case.exit,)
    assert code in allowed, f"{case.name}: exit {code}, expected {case.exit}\n{err}"
    low = err.lower()
    for word in case.stderr_lacks:
        assert word not in low, f"{case.name}: stderr has {word!r}\n{err}"
    if code == 2:
        lines = [ln for ln in err.splitlines() if ln.strip()]
        assert lines, f"{case.name}: exit 2 with nothing on stderr"
        problems = [ln for ln in lines if not ln.startswith("usage:")]
        assert all(ln.startswith("featuregraph: ") for ln in problems), err
        for word in case.stderr_has:
            assert word.lower() in low, f"{case.name}: stderr lacks {word!r}\n{err}"
        if case.output:
            assert not (work / case.output).exists(), f"{case.name}: left {case.output}"
        leftovers = [p.name for p in work.iterdir() if p.name.endswith(".tmp")]
        assert not leftovers, leftovers
    elif code == 0 and case.exit == 0:
        for word in case.stderr_has:
            assert word.lower() in low, f"{case.name}: stderr lacks {word!r}\n{err}"


CASES = None


def _cases():
    global CASES
    if CASES is None:
        import tempfile
        folder = Path(tempfile.mkdtemp(prefix="fg-corpus-"))
        make_fixtures(folder)
        CASES = (folder, corpus(folder, seed=0, mutations=60))
    return CASES


def pytest_generate_tests(metafunc):
    if "case" in metafunc.fixturenames:
        folder, cases = _cases()
        metafunc.parametrize("case", cases, ids=[c.name for c in cases])


def test_corpus_case(case, tmp_path):
    folder, _ = _cases()
    code, err = run_case(case, folder, tmp_path)
    check_case(case, code, err, tmp_path)


def test_corpus_covers_every_class():
    _, cases = _cases()
    classes = {c.klass for c in cases}
    assert {"world value", "optional field", "malformed graph", "trace", "output path",
            "flag", "unbounded", "broken file", "mutation", "file"} <= classes
    assert len(cases) >= 200
