"""``sweep.csv``: one row per sweep member, appended as chunks finish, validated on read.

A sweep over a scenario grid adds one column per grid field after :data:`COLUMNS` (its dotted
name, e.g. ``arm.EI``; :func:`columns`). A row is trusted only if it is whole: ended by a
newline, the 12 columns of :data:`COLUMNS` (and finite grid values),
numbers that parse and are finite (and ≥ 0 where they are errors or displacements), a seed in
[0, 2**32), a known branch name, a member of the sweep's grid, and the first row of its member.
:func:`load` sorts the rows into trusted and damaged ones; :func:`rewrite` keeps the trusted
ones, atomically. Appends are plain appends of whole rows (one ``write``, then ``fsync``): a write
cut short leaves a last row without its newline, which the next :func:`load` finds damaged.
"""

from __future__ import annotations

import csv
import io
import math
import os
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import NamedTuple

import numpy as np

from flexgps.io.files import atomic_open
from flexgps.physics.kinematics import BRANCH_NAMES
from flexgps.planning._sweep import c1_key

#: Columns of sweep.csv, one row per member.
COLUMNS = (
    "c1",
    "c2",
    "seed",
    "ga_error_sum_m",
    "ga_dj_sum",
    "ga_fitness_sum",
    "ga_max_error_m",
    "max_error_m",
    "mean_error_m",
    "total_joint_displacement",
    "branch",
    "branch_flips",
)
HEADER = ",".join(COLUMNS)
#: Columns that hold errors or joint displacements: finite and ≥ 0.
STATISTICS = COLUMNS[3:10]
#: The values of the branch column (a branch per member, "mixed" if it changes on the path, or
#: "none" for a chain of links, which has no elbow branches).
BRANCHES = (*BRANCH_NAMES, "mixed", "none")


def columns(grid_fields=()) -> tuple[str, ...]:
    """The columns of a sweep over ``grid_fields``: :data:`COLUMNS`, then one per field."""
    return (*COLUMNS, *grid_fields)


def rows(result) -> Iterator[tuple]:
    """The rows of a :class:`flexgps.SweepResult`, in :func:`columns` order."""
    values = result.grid_values
    for i in range(result.c1.shape[0]):
        extra = () if values is None else tuple(float(v) for v in values[i])
        yield (
            float(result.c1[i]),
            1.0 - float(result.c1[i]),
            int(result.seed[i]),
            float(result.ga_error_sum[i]),
            float(result.ga_dj_sum[i]),
            float(result.ga_fitness_sum[i]),
            float(result.ga_max_error[i]),
            float(result.max_error[i]),
            float(result.mean_error[i]),
            float(result.total_joint_displacement[i]),
            result.branch[i],
            int(result.branch_flips[i]),
            *extra,
        )


def rows_text(result) -> str:
    """``result``'s rows as CSV text, each ended by a newline (floats to 12 digits)."""
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    for row in rows(result):
        writer.writerow([f"{v:.12g}" if isinstance(v, float) else v for v in row])
    return buf.getvalue()


class Row(NamedTuple):
    """A trusted row: its line number in the file, its text, and its parsed values."""

    line: int
    text: str
    values: tuple

    @property
    def member(self) -> tuple:
        """``(c1, seed, *grid values)``, floats to 12 digits (as ``_sweep.member_key``)."""
        return (c1_key(self.values[0]), self.values[2], *(c1_key(v) for v in self.values[12:]))


class Table(NamedTuple):
    """What :func:`load` found: trusted rows (file order), damaged lines, and repair needed."""

    rows: list[Row]
    damaged: list[tuple[int, str]]  # (line number, why)
    needs_repair: bool  # damaged lines, or no header, or no final newline

    def members(self) -> set[tuple]:
        return {r.member for r in self.rows}


def _number(name: str, text: str, *, low: float = -math.inf) -> float:
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and value >= low):
        bound = "" if low == -math.inf else f" ≥ {low:g}"
        raise ValueError(f"{name} = {text!r} is not a finite number{bound}")
    return value


def _integer(name: str, text: str, high: int) -> int:
    try:
        value = int(text)
    except ValueError:
        value = -1
    if not 0 <= value < high:
        raise ValueError(f"{name} = {text!r} is not an integer in [0, {high})")
    return value


def parse_row(fields: list[str], names: tuple[str, ...] = COLUMNS) -> tuple:
    """The typed values of one row (``names`` order, :func:`columns`); ValueError naming the bad
    field."""
    if len(fields) != len(names):
        raise ValueError(f"{len(fields)} fields, expected {len(names)}")
    c1 = _number("c1", fields[0], low=0.0)
    c2 = _number("c2", fields[1])
    if c1 > 1.0 or abs(c1 + c2 - 1.0) > 1e-9:
        raise ValueError(f"c1 = {fields[0]!r}, c2 = {fields[1]!r} are not weights summing to 1")
    seed = _integer("seed", fields[2], 2**32)
    stats = tuple(_number(n, t, low=0.0) for n, t in zip(STATISTICS, fields[3:10], strict=True))
    if fields[10] not in BRANCHES:
        raise ValueError(f"branch = {fields[10]!r} is not one of {', '.join(BRANCHES)}")
    flips = _integer("branch_flips", fields[11], 2**31)
    extra = tuple(_number(n, t) for n, t in zip(names[12:], fields[12:], strict=True))
    return (c1, c2, seed, *stats, fields[10], flips, *extra)


def load(
    csv_path: str | os.PathLike,
    accept: Callable[..., bool] | None = None,
    names: tuple[str, ...] = COLUMNS,
) -> Table:
    """Read ``sweep.csv`` and sort its lines into trusted rows and damaged ones.

    Args:
      csv_path: the file (a missing or empty file has no rows).
      accept: ``accept(c1, seed, *grid values)`` says whether a member belongs to the sweep.
      names: the expected columns (:func:`columns` of the sweep's grid fields).

    Raises:
      ValueError: the first line is not the header of ``names`` (not a flexgps sweep.csv of
        this sweep: nothing is repaired in a file that may be someone else's).
    """
    csv_path = Path(csv_path)
    header = ",".join(names)
    data = csv_path.read_bytes() if csv_path.exists() else b""
    if not data:
        return Table([], [], csv_path.exists())
    lines = data.split(b"\n")
    tail = lines.pop()  # the text after the last newline (b"" if the file ends with one)
    if not lines and tail.rstrip(b"\r") == header.encode():
        return Table([], [], True)  # the header without its newline
    if not lines or lines[0].rstrip(b"\r") != header.encode():
        first = data.split(b"\n", 1)[0][:80].decode("utf-8", "replace")
        raise ValueError(
            f"{csv_path} is not a flexgps sweep.csv (its first line is {first!r}, "
            f"expected {header!r}); remove it or choose another --out"
        )
    good: list[Row] = []
    damaged: list[tuple[int, str]] = []
    seen: dict[tuple[float, int], int] = {}
    for number, raw in enumerate(lines[1:], start=2):
        try:
            text = raw.decode("utf-8").rstrip("\r")
            values = parse_row(next(csv.reader([text]), []), names)
            member = Row(number, text, values).member
            if accept is not None and not accept(*member):
                where = "".join(
                    f", {n} {v:.12g}" for n, v in zip(names[12:], member[2:], strict=True)
                )
                raise ValueError(f"C1 {values[0]:.12g}, seed {values[2]}{where} is not in the grid")
            if member in seen:
                raise ValueError(f"it repeats the member of line {seen[member]}")
        except UnicodeDecodeError:
            damaged.append((number, "not UTF-8 text"))
            continue
        except ValueError as err:
            damaged.append((number, str(err)))
            continue
        seen[member] = number
        good.append(Row(number, text, values))
    if tail:  # a write cut short: whatever it holds, it is not a whole row
        damaged.append((len(lines) + 1, "no line end: a write was cut short"))
    return Table(good, damaged, bool(damaged))


def damage_note(csv_path: str | os.PathLike, table: Table) -> str | None:
    """One line on the damaged lines of ``table`` (None if there are none)."""
    if not table.damaged:
        return None
    if len(table.damaged) == 1:
        line, why = table.damaged[0]
        return f"line {line} of {csv_path} is damaged ({why}); its member will be rerun"
    shown = "; ".join(f"line {n}: {why}" for n, why in table.damaged[:3])
    more = f"; and {len(table.damaged) - 3} more" if len(table.damaged) > 3 else ""
    return (
        f"{len(table.damaged)} lines of {csv_path} are damaged ({shown}{more}); "
        "their members will be rerun"
    )


def rewrite(csv_path: str | os.PathLike, table: Table, names: tuple[str, ...] = COLUMNS) -> None:
    """Replace ``csv_path`` by the header of ``names`` and the trusted rows of ``table``,
    atomically."""
    text = "".join(f"{r.text}\n" for r in table.rows)
    with atomic_open(csv_path, "w", encoding="utf-8", newline="") as fh:
        fh.write(f"{','.join(names)}\n{text}")


def _ends_with_newline(path: Path) -> bool:
    with path.open("rb") as fh:
        if fh.seek(0, os.SEEK_END) == 0:
            return False
        fh.seek(-1, os.SEEK_END)
        return fh.read(1) == b"\n"


def append(csv_path: str | os.PathLike, result) -> None:
    """Append ``result``'s rows to ``csv_path`` in one write, then ``fsync``.

    A new file gets its header first (atomically). A file that does not end with a newline (a
    write cut short) is repaired first, so a row is never glued onto a partial one. The caller
    holds the folder's lock (:func:`flexgps.io.lock.folder_lock`): appends are not atomic
    against other writers.
    """
    csv_path = Path(csv_path)
    names = columns(result.grid_fields)
    if not csv_path.exists() or not _ends_with_newline(csv_path):
        rewrite(csv_path, load(csv_path, names=names), names)
    text = rows_text(result)
    if not text:
        return
    with csv_path.open("a", encoding="utf-8", newline="") as fh:
        fh.write(text)
        fh.flush()
        os.fsync(fh.fileno())


def read_done(csv_path: str | os.PathLike) -> set[tuple[float, int]]:
    """Members with a trusted row in ``sweep.csv``, as ``(c1 to 12 digits, seed)``."""
    return load(csv_path).members()


def read_rows(
    csv_path: str | os.PathLike, names: tuple[str, ...] = COLUMNS
) -> dict[str, np.ndarray]:
    """The trusted rows of sweep.csv as columns (branch as strings, the rest as floats)."""
    table = load(csv_path, names=names)
    out: dict[str, np.ndarray] = {}
    for i, col in enumerate(names):
        values = [r.values[i] for r in table.rows]
        out[col] = np.asarray(values, dtype=str if col == "branch" else float)
    return out


__all__ = [
    "BRANCHES",
    "COLUMNS",
    "HEADER",
    "Row",
    "Table",
    "append",
    "columns",
    "damage_note",
    "load",
    "parse_row",
    "read_done",
    "read_rows",
    "rewrite",
    "rows",
    "rows_text",
]
