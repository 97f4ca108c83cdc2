"""Column maps for other people's CSV files: ``--columns t=time,fx=Fx[N],...``.

Each entry maps one of the contract's trace columns (``t``, the position and
force columns of the graph's world, ``action``, ``label``) to the file's own
column, optionally with the unit the file uses in brackets; values are then
converted to the world's ``units``.  Without a unit a column is taken in the
world's own units (seconds for ``t``): the summary line says so, so nothing is
assumed silently.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from featuregraph.geometry.errors import FormatError, Problem

from .alignment import units_of

__all__ = ["ColumnMap", "parse_columns", "UNITS"]

#: Units a column may be given in, per quantity, as SI factors.
UNITS = {
    "time": {"s": 1.0, "ms": 1e-3, "us": 1e-6, "ns": 1e-9},
    "length": {"m": 1.0, "cm": 1e-2, "mm": 1e-3},
    "angle": {"rad": 1.0, "deg": 3.141592653589793 / 180.0},
    "force": {"N": 1.0, "mN": 1e-3},
    "torque": {"N*m": 1.0, "N*mm": 1e-3, "mN*m": 1e-3, "mN*mm": 1e-6},
}


@dataclass
class ColumnMap:
    """Contract column -> the file's column, and the factor to the world's units.

    Examples
    --------
    >>> import featuregraph as fg
    >>> doc = fg.load_world("point-hole").document
    >>> cm = parse_columns("t=time[ms],x=X[mm],fx=Fx", doc)
    >>> cm.column("x"), cm.scale("x"), cm.scale("t"), cm.column("y")
    ('X', 0.001, 0.001, 'y')
    """

    mapping: dict = field(default_factory=dict)
    scales: dict = field(default_factory=dict)

    def column(self, name: str) -> str:
        return self.mapping.get(name, name)

    def scale(self, name: str) -> float:
        return self.scales.get(name, 1.0)

    def __bool__(self) -> bool:
        return bool(self.mapping)


def _quantity(name, kind):
    if name == "t":
        return "time"
    if name in kind.position_columns:
        return "length" if kind.position_columns.index(name) < kind.translation_dims \
            else "angle"
    if name in kind.force_columns:
        return "force" if kind.force_columns.index(name) < kind.translation_dims else "torque"
    return None


def _world_factor(quantity, units):
    """SI -> the world's units."""
    return {"time": 1.0, "angle": 1.0, "length": units.length, "force": units.force,
            "torque": units.torque}[quantity]


def parse_columns(spec: str, world_doc, flag: str = "--columns") -> ColumnMap:
    """Parse ``NAME=COLUMN[UNIT],...`` for the world of a graph.

    Raises
    ------
    FormatError
        An entry without ``=``, an unknown name (the valid ones listed), a name
        given twice, a unit that does not fit the quantity.

    Examples
    --------
    >>> import featuregraph as fg
    >>> doc = fg.load_world("peg-in-hole").document
    >>> parse_columns("theta=angle[deg],tau=Tz[N*mm]", doc).scales["tau"]
    0.001
    """
    from featuregraph.geometry.kinds import kind_of
    kind = kind_of(world_doc)
    units = units_of(world_doc)
    names = ["t", *kind.position_columns, *kind.force_columns, "action", "label"]
    out = ColumnMap()
    for entry in (e.strip() for e in spec.split(",") if e.strip()):
        name, eq, rest = entry.partition("=")
        name, rest = name.strip(), rest.strip()
        if not eq or not rest:
            raise FormatError([Problem("(argument)", flag, f"{entry!r}: needs NAME=COLUMN")])
        if name not in names:
            raise FormatError([Problem("(argument)", flag, f"{name!r} is not a trace column "
                                       f"of this graph's world ({', '.join(names)})")])
        if name in out.mapping:
            raise FormatError([Problem("(argument)", flag, f"{name!r} given twice")])
        column, unit = rest, None
        if rest.endswith("]") and "[" in rest:
            column, unit = rest[:-1].split("[", 1)
            column, unit = column.strip(), unit.strip()
        out.mapping[name] = column
        if unit is not None:
            out.scales[name] = _unit_scale(name, unit, kind, units, flag)
    return out


def _unit_scale(name, unit, kind, units, flag):
    quantity = _quantity(name, kind)
    table = UNITS.get(quantity, {})
    if unit not in table:
        raise FormatError([Problem("(argument)", flag, f"{name}: unit {unit!r} is not a unit "
                                   f"of {quantity or 'a text column'}"
                                   + (f" ({', '.join(table)})" if table else ""))])
    return table[unit] * _world_factor(quantity, units)
