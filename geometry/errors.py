"""The featuregraph exception tree.

Every exception raised on purpose by featuregraph derives from
:class:`FeatureGraphError`.  Classes that signal bad *values* also derive from
:class:`ValueError`, classes that signal bad *types* from :class:`TypeError`, so
callers that only know the built-in hierarchy still catch them.

Input problems are collected, not raised one at a time: :class:`InputError`
carries a list of :class:`Problem` records (file, field path, message) so that
every problem in a file is reported at once, as ``../shared/CONTRACT.md`` asks.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = [
    "FeatureGraphError",
    "FeatureGraphWarning",
    "Problem",
    "InputError",
    "WorldError",
    "FormatError",
    "ResourceError",
    "GeometryError",
    "ParameterTypeError",
    "ParameterValueError",
    "format_path",
]


class FeatureGraphError(Exception):
    """Base class of every exception featuregraph raises on purpose.

    Examples
    --------
    >>> issubclass(InputError, FeatureGraphError), issubclass(GeometryError, FeatureGraphError)
    (True, True)
    """


class FeatureGraphWarning(UserWarning):
    """Something worth knowing that does not stop the work (a request capped at
    what the machine has, a trace's rate off the graph's).

    Examples
    --------
    >>> import warnings
    >>> with warnings.catch_warnings(record=True) as caught:
    ...     warnings.simplefilter("always")
    ...     warnings.warn("workers capped at 2", FeatureGraphWarning)
    >>> caught[0].category.__name__
    'FeatureGraphWarning'
    """


def format_path(parts) -> str:
    """Render a JSON field path the way the contract spells it.

    Parameters
    ----------
    parts : iterable of str or int
        Keys and list indices from the document root.

    Returns
    -------
    str
        For example ``obstacles[2].vertices[5]``; ``"(root)"`` for the root.

    Examples
    --------
    >>> format_path(["obstacles", 2, "vertices", 5])
    'obstacles[2].vertices[5]'
    """
    out = ""
    for p in parts:
        if isinstance(p, int):
            out += f"[{p}]"
        else:
            out += ("." if out else "") + str(p)
    return out or "(root)"


@dataclass(frozen=True)
class Problem:
    """One problem found in an input file.

    Attributes
    ----------
    file : str
        The file as the user named it.
    path : str
        Field path inside the file (``obstacles[2].vertices[5]``), or
        ``"(root)"`` / ``"(file)"``.
    message : str
        What is wrong, in words.

    Examples
    --------
    >>> str(Problem("w.json", "actions[0].force", "needs 2 numbers"))
    'w.json: actions[0].force: needs 2 numbers'
    """

    file: str
    path: str
    message: str

    def __str__(self) -> str:
        return f"{self.file}: {self.path}: {self.message}"


class InputError(FeatureGraphError, ValueError):
    """Bad user input: one or more :class:`Problem` records.

    Parameters
    ----------
    problems : list of Problem
        Every problem found (never empty).

    Examples
    --------
    >>> err = InputError([Problem("w.json", "name", "missing")])
    >>> isinstance(err, ValueError), err.problems[0].path
    (True, 'name')
    """

    def __init__(self, problems):
        self.problems = list(problems)
        if not self.problems:
            raise ValueError("InputError needs at least one problem")
        super().__init__("\n".join(str(p) for p in self.problems))


class WorldError(InputError):
    """A world file is unreadable or invalid.

    Examples
    --------
    >>> try:
    ...     raise WorldError([Problem("w.json", "dimension", "must be 2 or 3")])
    ... except ValueError as e:
    ...     print(e)
    w.json: dimension: must be 2 or 3
    """


class FormatError(InputError):
    """A cspace/graph/trace file does not match its format.

    Examples
    --------
    >>> issubclass(FormatError, InputError)
    True
    """


class ResourceError(InputError):
    """The work asked for would not fit (memory) or not end (time): refused
    before it starts, with the estimate in the message.

    Examples
    --------
    >>> issubclass(ResourceError, InputError)
    True
    """


class GeometryError(FeatureGraphError, ValueError):
    """A geometric computation met a case it cannot resolve (degenerate input).

    Examples
    --------
    >>> isinstance(GeometryError("degenerate edge"), ValueError)
    True
    """


class ParameterTypeError(FeatureGraphError, TypeError):
    """An API function was called with an argument of the wrong type.

    Examples
    --------
    >>> isinstance(ParameterTypeError("seed must be an int"), TypeError)
    True
    """


class ParameterValueError(FeatureGraphError, ValueError):
    """An API function was called with an argument of the right type but a bad value.

    Examples
    --------
    >>> isinstance(ParameterValueError("threshold must be positive"), ValueError)
    True
    """
