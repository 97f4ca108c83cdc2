"""JSON reading, schema validation and atomic writing shared by every format.

The JSON Schemas ship inside the package (``featuregraph/geometry/schemas``).
Reading goes through :func:`read_json_document`, which reports *every* problem
(duplicate keys, non-finite numbers, schema violations) with its field path.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import re
import tempfile
from functools import lru_cache
from importlib import resources
from pathlib import Path

import jsonschema

from .errors import FormatError, Problem, format_path

__all__ = [
    "load_schema",
    "schema_problems",
    "read_json_document",
    "validate_document",
    "dumps_document",
    "write_text_atomic",
]


@lru_cache(maxsize=None)
def load_schema(name: str) -> dict:
    """Return the shipped JSON Schema ``name`` (``"world"``, ``"cspace"``, ...).

    Parameters
    ----------
    name : str
        Schema stem; the file is ``schemas/<name>.schema.json``.
    """
    text = resources.files("featuregraph.geometry").joinpath(
        "schemas", f"{name}.schema.json").read_text(encoding="utf-8")
    return json.loads(text)


def _error_sort_key(err):
    return (list(map(str, err.absolute_path)), err.message)


def schema_problems(document, schema_name: str, file: str) -> list[Problem]:
    """Validate ``document`` against a shipped schema; return every problem.

    Parameters
    ----------
    document : object
        Parsed JSON.
    schema_name : str
        Name passed to :func:`load_schema`.
    file : str
        File name used in the problems.

    Returns
    -------
    list of Problem
        Empty when the document is valid.  One problem per leaf error; for
        ``oneOf``/``anyOf`` failures the most specific sub-error is reported.
    """
    schema = load_schema(schema_name)
    validator = jsonschema.Draft202012Validator(schema)
    out = []
    for err in sorted(validator.iter_errors(document), key=_error_sort_key):
        best = jsonschema.exceptions.best_match([err]) if err.context else err
        out.append(Problem(file, format_path(best.absolute_path), best.message))
    return out


def _walk_nonfinite(node, path, file, out):
    if isinstance(node, float) and not math.isfinite(node):
        out.append(Problem(file, format_path(path), f"not a finite number ({node!r})"))
    elif isinstance(node, dict):
        for k, v in node.items():
            _walk_nonfinite(v, path + [k], file, out)
    elif isinstance(node, list):
        for i, v in enumerate(node):
            _walk_nonfinite(v, path + [i], file, out)


def read_json_document(path, schema_name: str, expected_format: str | None = None,
                       error_class=FormatError, display_name: str | None = None):
    """Read a JSON file and validate it, reporting every problem at once.

    Parameters
    ----------
    path : str or Path
        File to read.
    schema_name : str
        Shipped schema to validate against.
    expected_format : str, optional
        Value the ``format`` field must have (checked first, with a clear
        message, before the schema's own complaints).
    error_class : type
        Subclass of :class:`~featuregraph.geometry.errors.InputError` to raise.
    display_name : str, optional
        How to name the file in messages (defaults to ``str(path)``).

    Returns
    -------
    object
        The parsed document.

    Raises
    ------
    InputError
        With one problem per defect.
    """
    file = display_name or str(path)
    try:
        text = Path(path).read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise error_class([Problem(file, "(file)", f"cannot read: {exc}")]) from None
    problems: list[Problem] = []
    duplicates: list[str] = []

    def pairs_hook(pairs):
        seen = {}
        for k, v in pairs:
            if k in seen:
                duplicates.append(k)
            seen[k] = v
        return seen

    try:
        doc = json.loads(text, object_pairs_hook=pairs_hook)
    except json.JSONDecodeError as exc:
        raise error_class([Problem(file, "(file)",
                                   f"not valid JSON: {exc.msg} at line {exc.lineno} "
                                   f"column {exc.colno}")]) from None
    for k in duplicates:
        problems.append(Problem(file, "(file)", f"duplicate key {k!r}"))
    _walk_nonfinite(doc, [], file, problems)
    format_bad = (expected_format is not None and isinstance(doc, dict)
                  and doc.get("format") != expected_format)
    if format_bad:
        problems.append(Problem(file, "format",
                                f"expected {expected_format!r}, got {doc.get('format')!r}"))
    problems.extend(p for p in schema_problems(doc, schema_name, file)
                    if not (format_bad and p.path == "format"))
    if problems:
        raise error_class(problems)
    return doc


def validate_document(document, schema_name: str, file: str = "(document)"):
    """Raise :class:`FormatError` if ``document`` violates a shipped schema.

    Used on every write (and by the tests on every written file).
    """
    problems = schema_problems(document, schema_name, file)
    if problems:
        raise FormatError(problems)


_SCALAR_LIST = re.compile(r"\[\s+([^\[\]{}]*?)\s+\]")


def dumps_document(document) -> str:
    """Serialise deterministically: key order as built, ``repr`` floats, lists
    of scalars on one line."""
    text = json.dumps(document, indent=1, allow_nan=False)
    text = _SCALAR_LIST.sub(lambda m: "[" + re.sub(r"\s*\n\s*", " ", m.group(1)) + "]", text)
    return text + "\n"


def write_text_atomic(path, text: str) -> None:
    """Write ``text`` to ``path`` atomically (temp file + rename).

    No partial file is ever left behind: either the complete new content is in
    place or the old state is untouched.
    """
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp",
                               dir=str(path.parent) if str(path.parent) else ".")
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            fh.write(text)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)   # mkstemp makes 0600; give the usual mode
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise
