"""The bundled worlds (JSON files in this folder, meshes in ``meshes/``), and
:func:`load_world`, which takes either a path or a bundled world's name.

Each world file carries its own one-paragraph ``description``.
"""

from __future__ import annotations

import json
import os
from importlib import resources
from pathlib import Path

from featuregraph.geometry.errors import InputError, Problem
from featuregraph.geometry.world import World, load_world as _load_world_file, world_from_dict

__all__ = ["bundled_world_paths", "bundled_world_path", "describe_bundled", "load_world"]


def load_world(path_or_name) -> World:
    """A validated world, from a world file or the name of a bundled world.

    Parameters
    ----------
    path_or_name : str or os.PathLike or dict
        A world file (JSON, ``"format": "featuregraph.world"``), one of the
        names ``featuregraph worlds`` lists (a file of that name wins over a
        bundled world), or a world document already parsed (mesh paths in it
        are looked up in the working folder).

    Returns
    -------
    World

    Raises
    ------
    InputError
        Neither a readable file nor a bundled world's name, or an invalid world:
        every problem, each naming the file and the field path.

    Examples
    --------
    >>> from featuregraph.worlds import load_world
    >>> w = load_world("gearshift-maze")
    >>> w.dimension, list(w.actions)[:2]
    (2, ['a1', 'a2'])
    >>> load_world("no-such-world")
    Traceback (most recent call last):
    ...
    featuregraph.geometry.errors.InputError: no-such-world: (file): no such file, ...
    >>> load_world(42)
    Traceback (most recent call last):
    ...
    featuregraph.geometry.errors.InputError: load_world(): path_or_name: must be a world file, a bundled world's name or a world document, got int
    """
    if isinstance(path_or_name, dict):
        try:   # a private copy, as JSON would have it (tuples -> lists)
            doc = json.loads(json.dumps(path_or_name, allow_nan=False))
        except (TypeError, ValueError) as exc:
            raise InputError([Problem("(world)", "(root)", f"not a JSON document: "
                                                           f"{exc}")]) from None
        return world_from_dict(doc, file="(world)", folder=Path.cwd())
    if isinstance(path_or_name, World):
        return path_or_name
    if not isinstance(path_or_name, (str, os.PathLike)):
        raise InputError([Problem("load_world()", "path_or_name", "must be a world file, a "
                                  "bundled world's name or a world document, got "
                                  f"{type(path_or_name).__name__}")])
    arg = str(path_or_name)
    path = Path(path_or_name)
    if path.is_file():
        return _load_world_file(path, display_name=arg)
    if path.is_dir():
        raise InputError([Problem(arg, "(file)", "is a folder, not a world file")])
    bundled = bundled_world_path(arg)
    if bundled is not None:
        return _load_world_file(bundled, display_name=arg)
    names = ", ".join(bundled_world_paths())
    raise InputError([Problem(arg, "(file)", f"no such file, and no bundled world of that "
                                             f"name (bundled: {names})")])


def bundled_world_paths() -> dict:
    """Map bundled world name -> path of its JSON file, sorted by name.

    Examples
    --------
    >>> "gearshift-maze" in bundled_world_paths()
    True
    """
    root = resources.files(__name__)
    out = {}
    for entry in root.iterdir():
        if entry.name.endswith(".json"):
            out[entry.name[:-5]] = Path(str(entry))
    return dict(sorted(out.items()))


def bundled_world_path(name: str):
    """Path of the bundled world ``name``, or ``None`` if there is none.

    Examples
    --------
    >>> bundled_world_path("point-hole").name
    'point-hole.json'
    >>> bundled_world_path("no-such-world") is None
    True
    """
    return bundled_world_paths().get(name)


def describe_bundled() -> list:
    """``(name, dimension, first sentence of the description)`` per bundled world.

    Examples
    --------
    >>> name, dimension, description = describe_bundled()[0]
    >>> name, dimension
    ('box-corner', 3)
    """
    rows = []
    for name, path in bundled_world_paths().items():
        doc = json.loads(path.read_text(encoding="utf-8"))
        desc = doc.get("description", "")
        first = desc.split(". ")[0].rstrip(".") + "." if desc else ""
        rows.append((name, int(doc.get("dimension", 0)), first))
    return rows
