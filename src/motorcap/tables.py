"""Tables: named columns without pandas on the command line's path, CSV files read with one
clear error per problem, and columns with units in their names.

A :class:`Table` is a few named 1-D columns of one length, what the commands on one
configuration compute and print (importing pandas costs 0.3 s, more than their whole work).
:meth:`Table.to_pandas` gives the ``DataFrame`` for analysis, :meth:`Table.to_csv` writes what
``DataFrame.to_csv(index=False)`` writes, and :func:`read_table` reads a CSV file as pandas
would (``#`` comments, empty cells and ``NaN``/``NA`` as missing, each column as integers,
floats, booleans or text).

A length column carries its unit in its name (``distance_m``, ``width_mm``, ``amplitude_in``);
motorcap converts it to metres once, here, and refuses mixed units.
"""

from __future__ import annotations

import csv
import io
import re
from collections.abc import Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType
from typing import TYPE_CHECKING, Any

import numpy as np

from motorcap._io import input_problem
from motorcap.exceptions import TableError
from motorcap.units import INCH

if TYPE_CHECKING:
    import pandas as pd

# what pandas.read_csv reads as missing by default
MISSING = frozenset({"", "#N/A", "#N/A N/A", "#NA", "-1.#IND", "-1.#QNAN", "-NaN", "-nan", "1.#IND", "1.#QNAN",
                     "<NA>", "N/A", "NA", "NULL", "NaN", "None", "n/a", "nan", "null"})
_BOOLS = {"True": True, "TRUE": True, "true": True, "False": False, "FALSE": False, "false": False}
_INTEGER = re.compile(r"\s*[+-]?\d+\s*")
_FLOAT = re.compile(r"\s*[+-]?(\d+\.?\d*([eE][+-]?\d+)?|\.\d+([eE][+-]?\d+)?|inf|infinity)\s*", re.IGNORECASE)
_COMMENT = re.compile(r'("(?:[^"]|"")*")|#[^\r\n]*')  # a quoted field (kept whole), or a comment to the line's end
OWN_READER_BYTES = 1 << 20  # larger files go through pandas' C parser (5x faster from about 10^5 cells)


def _column(values: Any, rows: int | None) -> np.ndarray:
    """A read-only 1-D column: numbers and booleans as numpy gives them, text as an object array
    of str with None where missing; a scalar is repeated ``rows`` times."""
    a = np.asarray(values)
    if a.ndim == 0:
        if rows is None:
            raise ValueError("a table needs at least one column of values to know its length")
        a = np.full(rows, a.item(), dtype=object if a.dtype.kind in "OUS" else a.dtype)
    if a.ndim != 1:
        raise ValueError(f"a column must be 1-D, got shape {a.shape}")
    if a.dtype.kind in "US":
        a = a.astype(object)
    elif a.dtype.kind == "O":
        a = np.array([None if _is_missing(x) else x for x in a], dtype=object)
    elif a.dtype.kind not in "biuf":
        raise ValueError(f"a column of {a.dtype} has no place in a table")
    if a.base is not None or a.flags.writeable:
        a = a.copy()
    a.setflags(write=False)
    return a


def _is_missing(x: Any) -> bool:
    return x is None or (isinstance(x, float) and x != x)


@dataclass(frozen=True)
class Table:
    """Named columns of one length (read-only 1-D arrays: float64, int64, bool, or objects holding
    str with None where a value is missing), in order.  ``Table({"x": [1.0, 2.0], "robot": "r"})``
    repeats a scalar over the rows.  ``table["x"]``, ``"x" in table``, ``len(table)`` (rows) and
    ``table.columns`` read as a DataFrame's do; a change returns a new table."""

    data: Mapping[str, Any]  # name -> values; stored as read-only (m,) arrays

    def __post_init__(self) -> None:
        lengths = {np.shape(v)[0] for v in self.data.values() if np.ndim(v) == 1}
        if len(lengths) > 1:
            raise ValueError(f"columns of different lengths {sorted(lengths)}")
        rows = lengths.pop() if lengths else None
        object.__setattr__(self, "data", MappingProxyType({str(k): _column(v, rows)
                                                           for k, v in self.data.items()}))

    def __reduce__(self) -> tuple[Any, ...]:
        """Pickled as a plain dictionary (a read-only mapping does not pickle), rebuilt frozen."""
        return (Table, (dict(self.data),))

    @property
    def columns(self) -> tuple[str, ...]:
        return tuple(self.data)

    def __len__(self) -> int:
        return next(iter(self.data.values())).shape[0] if self.data else 0

    def __getitem__(self, name: str) -> np.ndarray:
        values: np.ndarray = self.data[name]
        return values

    def __contains__(self, name: object) -> bool:
        return name in self.data

    def with_columns(self, columns: Mapping[str, Any]) -> Table:
        """This table with ``columns`` added at the end, or replacing those of the same name in place."""
        return Table({**self.data, **columns})  # a scalar repeats over the rows this table has

    def select(self, names: Iterable[str]) -> Table:
        """Only the columns ``names``, in that order."""
        return Table({n: self.data[n] for n in names})

    def take(self, rows: Any) -> Table:
        """The rows an index array or a boolean mask (length ``len(self)``) picks, in that order."""
        index = np.asarray(rows)
        return Table({k: v[index] for k, v in self.data.items()})

    @staticmethod
    def concat(tables: Sequence[Table]) -> Table:
        """Tables with the same columns, one below the other."""
        names = tables[0].columns
        if any(t.columns != names for t in tables):
            raise ValueError("tables to stack must have the same columns in the same order")
        return Table({n: np.concatenate([t.data[n] for t in tables]) for n in names})

    def records(self) -> list[dict[str, Any]]:
        """One dictionary of Python values (float, int, bool, str or None) per row."""
        names = self.columns
        cols = [v.tolist() for v in self.data.values()]
        return [dict(zip(names, row, strict=True)) for row in zip(*cols, strict=True)]

    def groups(self, keys: Sequence[str]) -> Iterator[tuple[tuple[Any, ...], np.ndarray]]:
        """``(key values, row indices)`` of each distinct combination of ``keys``, keys sorted
        (missing values last), rows in table order: ``DataFrame.groupby(keys, sort=True,
        dropna=False)``'s groups."""
        if not keys:
            yield (), np.arange(len(self))
            return
        codes, levels = zip(*(_codes(self.data[k]) for k in keys), strict=True)
        combined = np.stack(codes, axis=-1)
        unique, inverse = np.unique(combined, axis=0, return_inverse=True)
        inverse = inverse.reshape(-1)
        order = np.argsort(inverse, kind="stable")
        starts = np.searchsorted(inverse[order], np.arange(len(unique)))
        for g, (code, start) in enumerate(zip(unique, starts, strict=True)):
            end = starts[g + 1] if g + 1 < len(unique) else len(order)
            key = tuple(level[c] for level, c in zip(levels, code, strict=True))
            yield key, order[start:end]

    def to_pandas(self) -> pd.DataFrame:
        import pandas as pd

        return pd.DataFrame({k: v.copy() for k, v in self.data.items()}, columns=list(self.data))

    @staticmethod
    def from_pandas(frame: pd.DataFrame) -> Table:
        """A DataFrame's columns (its index dropped)."""
        return Table({str(k): _from_series(frame[k]) for k in frame.columns})

    def to_csv(self, float_format: str | None = None) -> str:
        """CSV text (``\\n`` line ends), byte for byte what pandas' ``to_csv(index=False,
        float_format=float_format)`` writes: missing values empty, floats by ``float_format``
        (``%.17g``) or else shortest round trip, text quoted where it needs to be."""
        columns = [_cells(v, float_format) for v in self.data.values()]
        rows = map(",".join, zip(*columns, strict=True)) if len(columns) != 1 else (
            '""' if cell == "" else cell for cell in columns[0])  # csv quotes a row's one empty field
        return "\n".join([",".join(map(_quoted, self.columns)), *rows]) + "\n"


def _codes(values: np.ndarray) -> tuple[np.ndarray, list[Any]]:
    """Each value's rank among the distinct values (missing last), and the distinct values."""
    if values.dtype.kind == "O":
        present = [x for x in values if x is not None]
        levels: list[Any] = sorted(set(present))
        rank = {x: i for i, x in enumerate(levels)}
        codes = np.array([rank[x] if x is not None else len(levels) for x in values], dtype=np.int64)
        return codes, [*levels, None]
    unique, codes = np.unique(values, return_inverse=True)  # NaN last, once
    return codes.reshape(-1), unique.tolist()


def _cells(values: np.ndarray, float_format: str | None) -> list[str]:
    if values.dtype.kind == "f":
        fmt = float_format or "%r"
        return ["" if x != x else fmt % x for x in values.tolist()]
    if values.dtype.kind == "O":
        return ["" if x is None else _quoted(str(x)) for x in values.tolist()]
    return [str(x) for x in values.tolist()]


def _quoted(text: str) -> str:
    """A CSV field as the csv module writes it (``QUOTE_MINIMAL``)."""
    if any(c in text for c in ',"\r\n'):
        return '"' + text.replace('"', '""') + '"'
    return text


def _from_series(series: Any) -> np.ndarray:
    a: np.ndarray = series.to_numpy()
    if a.dtype.kind in "biuf":
        return a
    return np.array([None if _is_missing(x) else (x if isinstance(x, str | int | bool) else str(x))
                     for x in a.tolist()], dtype=object)


def _typed(cells: list[str]) -> np.ndarray:
    """A column of CSV cells typed as pandas types it: integers (when none is missing), floats,
    booleans (when none is missing), else text with None where missing."""
    if not cells:  # a header without rows: text columns, as in pandas
        return np.array([], dtype=object)
    present = [c for c in cells if c not in MISSING]
    complete = len(present) == len(cells)
    if present and all(_INTEGER.fullmatch(c) for c in present):
        values = [int(c) for c in present]
        if complete and all(-(2**63) <= v < 2**63 for v in values):
            return np.array(values, dtype=np.int64)
    if all(_FLOAT.fullmatch(c) for c in present):  # every cell missing reads as floats, as in pandas
        return np.array([np.nan if c in MISSING else float(c) for c in cells], dtype=np.float64)
    if complete and all(c in _BOOLS for c in cells):
        return np.array([_BOOLS[c] for c in cells], dtype=bool)
    return np.array([None if c in MISSING else c for c in cells], dtype=object)


def _parsed(text: str, source: str) -> Table:
    """CSV text as a table: the first line that is not blank or a ``#`` comment names the
    columns; ``#`` outside quotes ends a line's values; blank lines are skipped."""
    if "#" in text:
        text = _COMMENT.sub(lambda m: m.group(1) or "", text)
    rows = [row for row in csv.reader(io.StringIO(text, newline="")) if row and not (len(row) == 1
                                                                                    and not row[0].strip())]
    if not rows:
        raise TableError(source, "empty file")
    header, body = rows[0], rows[1:]
    seen: set[str] = set()
    for name in header:
        if name in seen:
            raise TableError(source, f"column {name!r} appears more than once; keep one")
        seen.add(name)
    width = len(header)
    for i, row in enumerate(body):
        if len(row) > width:
            raise TableError(source, f"not a readable CSV: row {i + 1} has {len(row)} fields, the header {width}")
    cells = list(zip(*(row + [""] * (width - len(row)) for row in body), strict=True)) if body else [()] * width
    return Table({name: _typed(list(col)) for name, col in zip(header, cells, strict=True)})


def read_table(path: str | Path, max_rows: int | None = None) -> Table:
    """A CSV file as a :class:`Table` (see the module docstring), every failure a
    :class:`TableError`; with ``max_rows``, a file that holds more rows is refused, estimated from
    its size before it is read.  Files above :data:`OWN_READER_BYTES` go through pandas' parser."""
    path = _readable(path, max_rows)
    if path.stat().st_size > OWN_READER_BYTES:
        table = Table.from_pandas(_pandas_read(path, max_rows))
    else:
        try:
            text = path.read_text(encoding="utf-8-sig")
        except UnicodeDecodeError as exc:
            raise TableError(str(path), f"not a readable CSV: {str(exc).splitlines()[0]}") from None
        except OSError as exc:
            raise TableError(str(path), f"cannot read: {exc.strerror}") from None
        try:
            table = _parsed(text, str(path))
        except csv.Error as exc:
            raise TableError(str(path), f"not a readable CSV: {exc}") from None
        if not table.columns:
            raise TableError(str(path), "empty file")
    _at_most(len(table), max_rows, path)
    return table


def _readable(path: str | Path, max_rows: int | None) -> Path:
    """``path`` once it is a regular file of sane size that holds, by its size, no more than
    about ``max_rows`` rows (else a :class:`TableError` saying which)."""
    path = Path(path)
    problem = input_problem(path)
    if problem:
        raise TableError(str(path), problem)
    if max_rows is not None:
        estimate = _estimated_rows(path)
        if estimate > 1.2 * max_rows:
            raise TableError(str(path), f"about {estimate:,.0f} rows, more than the {max_rows:,} this table may hold; "
                                        "give the per-condition means (or a sample) instead")
    return path


def _at_most(rows: int, max_rows: int | None, path: Path) -> None:
    if max_rows is not None and rows > max_rows:
        raise TableError(str(path), f"more than {max_rows:,} rows; give the per-condition means (or a sample) instead")


def read_csv(path: str | Path, max_rows: int | None = None) -> pd.DataFrame:
    """A CSV file as a DataFrame (``#`` comments allowed), every failure a :class:`TableError`;
    with ``max_rows``, a file that holds more rows is refused, estimated from its size before
    it is read and checked while reading."""
    return _pandas_read(_readable(path, max_rows), max_rows)


def _pandas_read(path: Path, max_rows: int | None) -> pd.DataFrame:
    """:func:`read_csv` once :func:`_readable` passed ``path``."""
    import pandas as pd

    try:
        table = pd.read_csv(path, comment="#", nrows=None if max_rows is None else max_rows + 1)
    except FileNotFoundError:
        raise TableError(str(path), "file not found") from None
    except IsADirectoryError:
        raise TableError(str(path), "is a directory, expected a CSV file") from None
    except pd.errors.EmptyDataError:
        raise TableError(str(path), "empty file") from None
    except (pd.errors.ParserError, UnicodeDecodeError, ValueError, OverflowError) as exc:
        raise TableError(str(path), f"not a readable CSV: {str(exc).splitlines()[0]}") from None
    _at_most(len(table), max_rows, path)
    dup = sorted({c.split(".")[0] for c in table.columns if _mangled(c, table.columns)})
    if dup:
        raise TableError(str(path), f"column {dup[0]!r} appears more than once; keep one")
    return table


def _estimated_rows(path: Path, sample: int = 1 << 16) -> float:
    """Rows of a text file from its size and the line length of its first ``sample`` bytes."""
    size = path.stat().st_size
    try:
        with path.open("rb") as fh:
            head = fh.read(sample)
    except OSError:
        return 0.0
    lines = head.count(b"\n")
    return size / (len(head) / lines) if lines else 1.0


def _mangled(name: str, columns: Any) -> bool:
    """pandas renames a repeated column ``x`` to ``x.1``: is ``name`` such a repeat?"""
    base, dot, tail = name.rpartition(".")
    return bool(dot) and tail.isdigit() and base in columns


LENGTH_UNITS = {"m": 1.0, "mm": 1e-3, "in": INCH}

TableLike = Any  # a Table or a pandas DataFrame: both answer ``t[name]``, ``name in t.columns`` and len(t)


def length_column(table: TableLike, stems: tuple[str, ...], source: str, required: bool = True) -> str | None:
    """The one column giving a length under any of ``stems`` in any unit (``distance_in``...),
    or None; two (mixed units) or none (when required) are errors."""
    present = [f"{s}_{u}" for s in stems for u in LENGTH_UNITS if f"{s}_{u}" in table.columns]
    if len(present) > 1:
        raise TableError(source, f"mixed units: {', '.join(present)}; give one")
    if not present:
        if required:
            raise TableError(source, f"missing column {stems[0]}_m (or {stems[0]}_mm, {stems[0]}_in)")
        return None
    return present[0]


def length_values(table: TableLike, stems: tuple[str, ...], source: str,
                  required: bool = True) -> np.ndarray | None:
    """That column's values in metres (finite), or None."""
    col = length_column(table, stems, source, required)
    if col is None:
        return None
    return np.asarray(numeric_column(table, col, source) * LENGTH_UNITS[col.rsplit("_", 1)[1]])


def one_unit(table: TableLike, stem: str, source: str, required: bool = True) -> str | None:
    col = length_column(table, (stem,), source, required)
    return None if col is None else col.rsplit("_", 1)[1]


def as_table(table: TableLike) -> Table:
    """A :class:`Table` as it is; a DataFrame's columns as a Table."""
    return table if isinstance(table, Table) else Table.from_pandas(table)


def text_values(values: Any) -> list[str]:
    """A column's values as text, as pandas' ``astype(str)`` gives them (missing: ``"nan"``)."""
    return ["nan" if _is_missing(x) else str(x) for x in np.asarray(values).tolist()]


def numbers(values: Any) -> np.ndarray:
    """A column's values as float64 (m,), NaN where a cell is missing or not a number
    (``pandas.to_numeric(errors="coerce")``)."""
    a = np.asarray(values)
    if a.dtype.kind in "biuf":
        return a.astype(np.float64)
    return np.array([_number(x) for x in a.tolist()], dtype=np.float64)


def _number(x: Any) -> float:
    if isinstance(x, bool | int | float | np.number):
        return float(x)
    return float(x) if isinstance(x, str) and _FLOAT.fullmatch(x) else np.nan


def numeric_column(table: TableLike, col: str, source: str) -> np.ndarray:
    """Column ``col`` as finite float64 values (m,); the first cell that is missing or not a
    finite number is an error naming its row."""
    raw = np.asarray(table[col])
    values = numbers(raw)
    bad = ~np.isfinite(values)
    if bad.any():
        row = int(np.flatnonzero(bad)[0])
        cell = raw[row]
        shown = "an empty cell or NaN" if _is_missing(cell) else repr(cell.item() if isinstance(cell, np.generic)
                                                                      else cell)
        raise TableError(source, f"column {col} row {row + 1}: {shown} is not a finite number")
    return values
