"""JSON reading, schema validation and atomic writing shared by every format.

The JSON Schemas ship inside the package (``featuregraph/geometry/schemas``).
Reading goes through :func:`read_json_document`, which reports *every* problem
(duplicate keys, non-finite numbers, schema violations) with its field path.
"""

from __future__ import annotations

import contextlib
import difflib
import json
import math
import os
import re
import sys
import tempfile
from functools import lru_cache
from importlib import resources
from pathlib import Path

from .errors import FormatError, Problem, format_path

__all__ = [
    "MAX_INPUT_BYTES",
    "MAX_JSON_DEPTH",
    "check_input_file",
    "read_text_file",
    "load_schema",
    "schema_fields",
    "schema_problems",
    "read_json_document",
    "validate_document",
    "dumps_document",
    "atomic_output",
    "write_text_atomic",
    "check_output_path",
    "save_text",
]


#: Largest input file read (bytes): larger ones are refused, not loaded.
MAX_INPUT_BYTES = 2 * 2 ** 30
#: Deepest JSON nesting accepted (the formats need fewer than 12 levels).
MAX_JSON_DEPTH = 64


#: A JSON string (quotes and escapes), to be blanked out before counting brackets.
_JSON_STRING = re.compile(r'"(?:[^"\\]|\\.)*"')
#: A number literal that may overflow to infinity: an exponent of 3+ digits, or
#: more digits than a float's largest value has.
_HUGE_NUMBER = re.compile(r"[0-9][eE][+]?0*[0-9]{3,}|[0-9]{309,}")


def _text_depth(text: str) -> int:
    """Nesting depth of a JSON text (brackets outside strings), counted with
    numpy instead of walking the parsed value (0.1 s on a 1 MB graph).

    Examples
    --------
    >>> _text_depth('{"a": [1, {"b": "[[["}]}')
    3
    """
    import numpy as np
    codes = np.frombuffer(_JSON_STRING.sub('""', text).encode("utf-8"), np.uint8)
    brackets = codes[np.isin(codes, (91, 93, 123, 125))]      # only they need memory
    step = np.where((brackets == 91) | (brackets == 123), 1, -1).astype(np.int32)
    return int(np.max(np.cumsum(step), initial=0))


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


def schema_fields(name: str) -> list:
    """Every field of a shipped schema, in order: ``(path, required, what it
    takes, description)``; ``[]`` marks a list's items.

    Examples
    --------
    >>> rows = schema_fields("world")
    >>> [r for r in rows if r[0] == "sensor.rate_hz"]
    [('sensor.rate_hz', True, 'number > 0', 'samples per second (Hz)')]
    """
    schema = load_schema(name)
    out = []

    def visit(node, prefix, required):
        for key, prop in node.get("properties", {}).items():
            path = f"{prefix}{key}"
            out.append((path, key in required, _takes(prop, schema),
                        prop.get("description", "")))
            body = prop["items"] if prop.get("type") == "array" and \
                isinstance(prop.get("items"), dict) and "properties" in prop["items"] else prop
            suffix = "[]." if body is not prop else "."
            if "properties" in body:
                visit(body, path + suffix, set(body.get("required", ())))

    visit(schema, "", set(schema.get("required", ())))
    return out


def _takes(prop, schema) -> str:
    """A short words-and-symbols form of what a schema node accepts."""
    if "$ref" in prop:
        return _takes(schema["$defs"][prop["$ref"].split("/")[-1]], schema)
    if "const" in prop:
        return json.dumps(prop["const"])
    if "enum" in prop:
        return " | ".join(json.dumps(v) for v in prop["enum"])
    if "oneOf" in prop or "anyOf" in prop:
        return " or ".join(_takes(p, schema) for p in prop.get("oneOf", prop.get("anyOf")))
    t = prop.get("type")
    if isinstance(t, list):
        return " or ".join(t)
    if t == "array":
        n = (prop.get("minItems"), prop.get("maxItems"))
        count = f"{n[0]}" if n[0] == n[1] and n[0] else \
            f"{n[0]}-{n[1]}" if n[0] and n[1] else f">= {n[0]}" if n[0] else "any"
        return f"list ({count}) of {_takes(prop.get('items', {}), schema)}"
    if t in ("number", "integer"):
        bounds = [f"> {prop['exclusiveMinimum']}" if "exclusiveMinimum" in prop else
                  f">= {prop['minimum']}" if "minimum" in prop else "",
                  f"< {prop['exclusiveMaximum']}" if "exclusiveMaximum" in prop else
                  f"<= {prop['maximum']}" if "maximum" in prop else ""]
        return " ".join([t, *(b for b in bounds if b)])
    return t or "any"


def _passes_fast(document, schema_name) -> bool:
    """Whether ``document`` is valid by the schema's compiled check
    (fastjsonschema: a 1 MB graph in 10 ms, against jsonschema's 300 ms, and
    without importing jsonschema).  Its verdict is only trusted when it
    passes; a failure goes to jsonschema for the messages (and the last word:
    :func:`schema_problems` returns jsonschema's problems, none if it finds
    none)."""
    try:
        _fast_validator(schema_name)(document)
    except _fast_error():
        return False
    return True


def _fast_error():
    from fastjsonschema import JsonSchemaException
    return JsonSchemaException


@lru_cache(maxsize=None)
def _fast_validator(schema_name):
    """The schema compiled by fastjsonschema as draft 7 (which it supports):
    the one 2020-12 keyword the schemas use, ``dependentRequired``, becomes
    draft 7's ``dependencies``."""
    import fastjsonschema
    return fastjsonschema.compile(_as_draft7(load_schema(schema_name)))


def _as_draft7(node):
    """A copy of a schema node in draft 7's words."""
    if isinstance(node, list):
        return [_as_draft7(v) for v in node]
    if not isinstance(node, dict):
        return node
    out = {}
    for key, value in node.items():
        if key == "$schema":
            out[key] = "http://json-schema.org/draft-07/schema#"
        elif key == "dependentRequired":
            out["dependencies"] = {k: list(v) for k, v in value.items()}
        elif key in ("properties", "$defs"):
            out[key] = {k: _as_draft7(v) for k, v in value.items()}
        else:
            out[key] = _as_draft7(value)
    return out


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

    Examples
    --------
    >>> problems = schema_problems({"format": "featuregraph-graph"}, "graph", "g.json")
    >>> print(problems[0])
    g.json: (root): 'actions' is a required property
    >>> print(problems[-1])
    g.json: format: 'featuregraph.graph' was expected
    """
    if _passes_fast(document, schema_name):
        return []
    import jsonschema
    schema = load_schema(schema_name)
    validator = jsonschema.Draft202012Validator(schema)
    found = []
    for err in sorted(validator.iter_errors(document), key=_error_sort_key):
        best = jsonschema.exceptions.best_match([err]) if err.context else err
        found.append((format_path(best.absolute_path), best))
    meant = {}                  # (path, field) a misspelt field stands for
    out = []
    for where, err in found:
        if err.validator == "additionalProperties" and isinstance(err.instance, dict):
            for message, (key, match) in _unexpected(err):
                out.append(Problem(file, where, message))
                if match is not None:
                    meant[(where, match)] = key
    for where, err in found:
        if err.validator == "additionalProperties" and isinstance(err.instance, dict):
            continue
        if err.validator == "required":
            missing = next((k for k in err.validator_value if k not in err.instance), None)
            if (where, missing) in meant:            # said above, with the misspelling
                continue
        out.append(Problem(file, where, err.message))
    return sorted(out, key=lambda p: p.path)


def _unexpected(err):
    """``(message, (key, closest allowed key or None))`` of each field an
    object's schema does not allow: did you mean the closest one?"""
    allowed = sorted(err.schema.get("properties", {}))
    patterns = list(err.schema.get("patternProperties", {}))
    out = []
    for key in err.instance:
        if key in allowed or any(re.search(pat, key) for pat in patterns):
            continue
        close = difflib.get_close_matches(key, allowed, n=1, cutoff=0.6)
        if close:
            out.append((f"{key!r} is not a field here: did you mean {close[0]!r}?",
                        (key, close[0])))
        else:
            out.append((f"{key!r} is not a field here (its fields: {', '.join(allowed)})",
                        (key, None)))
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


def check_input_file(path, file: str, error_class=FormatError) -> Path:
    """``path`` as a :class:`~pathlib.Path` after checking it names a readable-sized
    file: raises ``error_class`` with one problem otherwise (no such file, a
    folder, larger than :data:`MAX_INPUT_BYTES`).

    Examples
    --------
    >>> import tempfile
    >>> check_input_file(tempfile.mkdtemp(), "data")
    Traceback (most recent call last):
    ...
    featuregraph.geometry.errors.FormatError: data: (file): is a folder, not a file
    """
    p = Path(path)
    if p.is_dir():
        raise error_class([Problem(file, "(file)", "is a folder, not a file")])
    if not p.exists():
        raise error_class([Problem(file, "(file)", "no such file")])
    try:
        size = p.stat().st_size
    except OSError as exc:
        raise error_class([Problem(file, "(file)",
                                   f"cannot read: {exc.strerror or exc}")]) from None
    if size > MAX_INPUT_BYTES:
        raise error_class([Problem(file, "(file)", f"{size / 2**20:.0f} MiB is larger "
                                   f"than the {MAX_INPUT_BYTES / 2**20:.0f} MiB this "
                                   "reader accepts")])
    return p


def read_text_file(path, file: str, error_class=FormatError) -> str:
    """The text of a UTF-8 file (a leading byte-order mark dropped).

    Raises ``error_class`` with one problem saying why it cannot be read: no
    such file, a folder given for a file, no permission, not UTF-8, too large.

    Examples
    --------
    >>> import os, tempfile
    >>> path = os.path.join(tempfile.mkdtemp(), "note.txt")
    >>> with open(path, "w", encoding="utf-8-sig") as fh:
    ...     _ = fh.write("hello")
    >>> read_text_file(path, "note.txt")
    'hello'
    >>> read_text_file(path + ".missing", "x.txt")
    Traceback (most recent call last):
    ...
    featuregraph.geometry.errors.FormatError: x.txt: (file): no such file
    """
    p = check_input_file(path, file, error_class)
    try:
        return p.read_text(encoding="utf-8-sig")
    except UnicodeDecodeError as exc:
        raise error_class([Problem(file, "(file)", f"not UTF-8 text (byte {exc.start} is "
                                   f"0x{exc.object[exc.start]:02x})")]) from None
    except OSError as exc:
        raise error_class([Problem(file, "(file)",
                                   f"cannot read: {exc.strerror or exc}")]) from None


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

    Examples
    --------
    >>> import os, tempfile
    >>> path = os.path.join(tempfile.mkdtemp(), "g.json")
    >>> with open(path, "w") as fh:
    ...     _ = fh.write('{"format": "featuregraph-cspace"}')
    >>> read_json_document(path, "graph", expected_format="featuregraph-graph")
    Traceback (most recent call last):
    ...
    featuregraph.geometry.errors.FormatError: ...g.json: format: ...
    """
    file = display_name or str(path)
    text = read_text_file(path, file, error_class)
    problems: list[Problem] = []
    duplicates: list[str] = []

    def pairs_hook(pairs):
        seen = {}
        for k, v in pairs:
            if k in seen:
                duplicates.append(k)
            seen[k] = v
        return seen

    constants = []                      # NaN, Infinity, -Infinity literals

    def constant_hook(name):
        constants.append(name)
        return float(name)

    try:
        doc = json.loads(text, object_pairs_hook=pairs_hook, parse_constant=constant_hook)
    except json.JSONDecodeError as exc:
        raise error_class([Problem(file, "(file)",
                                   f"not valid JSON: {exc.msg} at line {exc.lineno} "
                                   f"column {exc.colno}")]) from None
    except RecursionError:
        raise error_class([Problem(file, "(file)", "JSON nested too deeply to read (more "
                                   f"than about {sys.getrecursionlimit()} levels)")]) from None
    except ValueError as exc:   # an integer of more digits than Python converts
        raise error_class([Problem(file, "(file)", f"not readable JSON: {exc}; numbers "
                                   "of that many digits are not accepted")]) from None
    if _text_depth(text) > MAX_JSON_DEPTH:
        raise error_class([Problem(file, "(file)", f"JSON nested deeper than "
                                   f"{MAX_JSON_DEPTH} levels: not a featuregraph file")])
    for k in duplicates:
        problems.append(Problem(file, "(file)", f"duplicate key {k!r}"))
    if constants or _HUGE_NUMBER.search(text):       # then find where (rare)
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

    Examples
    --------
    >>> validate_document({"format": "featuregraph-graph"}, "graph", "g.json")
    Traceback (most recent call last):
    ...
    featuregraph.geometry.errors.FormatError: g.json: (root): 'actions' is a required property...
    """
    problems = schema_problems(document, schema_name, file)
    if problems:
        raise FormatError(problems)


_SCALAR_LIST = re.compile(r"\[\s+([^\[\]{}]*?)\s+\]")


def dumps_document(document) -> str:
    """Serialise deterministically: key order as built, ``repr`` floats, lists
    of scalars on one line.

    Examples
    --------
    >>> print(dumps_document({"a": [1.5, 2], "b": {"c": None}}), end="")
    {
     "a": [1.5, 2],
     "b": {
      "c": null
     }
    }
    """
    text = json.dumps(document, indent=1, allow_nan=False)
    text = _SCALAR_LIST.sub(lambda m: "[" + re.sub(r"\s*\n\s*", " ", m.group(1)) + "]", text)
    return text + "\n"


@contextlib.contextmanager
def atomic_output(path):
    """A text file handle whose content replaces ``path`` when the block ends
    (temp file in the same folder + rename); on an exception (Ctrl-C too) the
    temp file is removed and ``path`` is untouched.

    Examples
    --------
    >>> import os, tempfile
    >>> path = os.path.join(tempfile.mkdtemp(), "rows.csv")
    >>> with atomic_output(path) as fh:
    ...     _ = fh.write("t\\n0.0\\n")
    >>> open(path).read().split()
    ['t', '0.0']
    """
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp",
                               dir=str(path.parent) if str(path.parent) else ".")
    try:
        with os.fdopen(fd, "w", encoding="utf-8", newline="") as fh:
            yield fh
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)   # mkstemp makes 0600; give the usual mode
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


def write_text_atomic(path, text: str) -> None:
    """Write ``text`` to ``path`` atomically (temp file + rename).

    No partial file is ever left behind: either the complete new content is in
    place or the old state is untouched.

    Examples
    --------
    >>> import os, tempfile
    >>> path = os.path.join(tempfile.mkdtemp(), "out.json")
    >>> write_text_atomic(path, "{}")
    >>> open(path).read(), sorted(os.listdir(os.path.dirname(path)))
    ('{}', ['out.json'])
    """
    with atomic_output(path) as fh:
        fh.write(text)


def check_output_path(path, suffixes=None, what: str = "output") -> None:
    """Refuse an output path that cannot be written, before any work is done.

    Parameters
    ----------
    path : str or os.PathLike or None
        Where the output goes (``None`` or ``"-"``: standard output, always fine).
    suffixes : collection of str, optional
        The endings the file may have (lower case, with the dot).
    what : str
        What the file is, for the message (``"picture"``).

    Raises
    ------
    FormatError
        An empty name, a folder, a missing folder, a wrong ending, or a folder
        that cannot be written in (found by creating and removing a probe file).

    Examples
    --------
    >>> import tempfile, os
    >>> check_output_path(os.path.join(tempfile.gettempdir(), "g.json"))
    >>> check_output_path("g.txt", {".png"}, "picture")
    Traceback (most recent call last):
    ...
    featuregraph.geometry.errors.FormatError: g.txt: (file): the picture must end in .png (got '.txt')
    """
    if path is None or str(path) == "-":
        return
    out = str(path)
    if out == "":
        raise FormatError([Problem("-o", "(argument)", "empty file name")])
    p = Path(out)
    if p.is_dir():
        raise FormatError([Problem(out, "(file)", "is a folder: give the output a file name "
                                                  "inside it")])
    parent = p.resolve().parent
    if not parent.is_dir():
        raise FormatError([Problem(out, "(file)", "the output folder does not exist")])
    if suffixes is not None and p.suffix.lower() not in suffixes:
        raise FormatError([Problem(out, "(file)", f"the {what} must end in "
                                   f"{' or '.join(sorted(suffixes))} (got "
                                   f"{p.suffix or 'no extension'!r})")])
    try:
        fd, probe = tempfile.mkstemp(prefix=f".{p.name}.", suffix=".tmp", dir=str(parent))
    except OSError as exc:
        raise FormatError([Problem(out, "(file)", f"cannot write in {str(parent)!r}: "
                                   f"{exc.strerror or exc}")]) from None
    os.close(fd)
    os.unlink(probe)


def save_text(path, text: str, suffixes=None, what: str = "output") -> None:
    """Check ``path`` (:func:`check_output_path`), then write ``text`` atomically;
    ``None`` or ``"-"`` writes to standard output.

    Examples
    --------
    >>> save_text("-", "to standard output")
    to standard output
    >>> save_text("/no/such/folder/out.json", "{}")
    Traceback (most recent call last):
    ...
    featuregraph.geometry.errors.FormatError: /no/such/folder/out.json: (file): ...
    """
    check_output_path(path, suffixes, what)
    if path is None or str(path) == "-":
        sys.stdout.write(text)
        return
    try:
        write_text_atomic(path, text)
    except OSError as exc:
        raise FormatError([Problem(str(path), "(file)", f"cannot write: "
                                   f"{exc.strerror or exc}")]) from None
