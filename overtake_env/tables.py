"""State tables and config vectors: the simulation's state as a few arrays, one per dtype, with
named columns, and the constants of every config block as one float vector with named entries.

A table is an array whose *leading* axis is the column, named by an ``IntEnum`` (as the vehicle's
``P`` parameters and the DSTP state ``S`` are), and whose other axes are the batch: the traffic's
float table has shape (len(TF), E, N), an episode table (len(EF), E). ``table[COL]`` is then a
contiguous (E, N) or (E,) view, so a compiled kernel takes the table as one argument, unpacks the
columns it reads by name at its top (``s = tf[TF.S]``) and loops over them exactly as over separate
arrays: the arithmetic, and so every result, is the same bit for bit; numba unboxes three arrays
instead of thirty.

Python code reads and writes the same columns by attribute through :class:`Column`.

A config vector is what a kernel reads of a config block: an ``IntEnum`` names its entries, and
:func:`pack` fills it from a mapping entry -> where the value comes from (a dotted path into the
config, or a number). Every block (traffic, reward, controllers, observation, road) is packed so, and
a kernel reads ``cfg[TK.POLITENESS]``, never a bare position.
"""

from __future__ import annotations

from collections.abc import Mapping
from enum import IntEnum
from typing import Any, TypeVar

import numpy as np

__all__ = ["Column", "column_names", "new_table", "pack", "with_columns"]

#: the IntEnum that names a config vector's entries
K = TypeVar("K", bound=IntEnum)


class Column:
    """A named column of a state table as an attribute: ``obj.name`` is the view
    ``getattr(obj, table)[col]``; assigning to it writes into that view (shapes must match, the
    table is never re-bound)."""

    __slots__ = ("col", "name", "table")

    def __init__(self, table: str, col: IntEnum) -> None:
        self.table = table
        self.col = int(col)
        self.name = col.name.lower()

    def __set_name__(self, owner: type, name: str) -> None:
        self.name = name

    def __get__(self, obj: Any, objtype: type | None = None) -> Any:
        if obj is None:
            return self
        return getattr(obj, self.table)[self.col]

    def __set__(self, obj: Any, value: Any) -> None:
        getattr(obj, self.table)[self.col][...] = value


def new_table(columns: type[IntEnum], shape: tuple[int, ...], dtype: Any = np.float64,
              fill: dict[IntEnum, Any] | None = None) -> np.ndarray:
    """A zero table of ``len(columns)`` columns over the batch ``shape``, with some columns set to
    other initial values (``fill``: column -> value)."""
    table = np.zeros((len(columns), *shape), dtype=dtype)
    for col, value in (fill or {}).items():
        table[col] = value
    return table


def column_names(columns: type[IntEnum]) -> tuple[str, ...]:
    """The attribute names of a table's columns, in column order (lower-case member names)."""
    return tuple(c.name.lower() for c in columns)


def with_columns(**tables: type[IntEnum]) -> Any:
    """Class decorator: every column of every named table as a :class:`Column` attribute, e.g.
    ``@with_columns(ef=EF)`` gives ``obj.frenet_s`` for ``obj.ef[EF.FRENET_S]``."""

    def decorate(cls: type) -> type:
        for table, columns in tables.items():
            for col in columns:
                name = col.name.lower()
                if name in cls.__dict__:
                    raise TypeError(f"{cls.__name__}.{name}: already defined")
                setattr(cls, name, Column(table, col))
        return cls

    return decorate


def pack(columns: type[K], sources: Mapping[K, Any], obj: Any = None) -> np.ndarray:
    """The float64 config vector of ``columns``: entry c is ``sources[c]``, either a number or a
    dotted path into ``obj`` (``"reward.K_overtake"``, ``"car_size.0"`` for an item of a tuple).

    :raises KeyError: an entry has no source, or a source names no entry of ``columns``.
    """
    missing = [c.name for c in columns if c not in sources]
    extra = [str(k) for k in sources if not (isinstance(k, columns) and k in columns)]
    if missing or extra:
        raise KeyError(f"pack({columns.__name__}): no source for {missing}, unknown entries {extra}")
    out = np.empty(len(columns), dtype=np.float64)
    for c in columns:
        value = sources[c]
        if isinstance(value, str):
            value = _resolve(obj, value)
        out[c] = float(value)
    return out


def _resolve(obj: Any, path: str) -> Any:
    for part in path.split("."):
        obj = obj[int(part)] if part.isdigit() else getattr(obj, part)
    return obj
