"""Part files of a distributed sweep, and the merge that joins them into ``sweep.csv``.

Each process of a distributed sweep writes every finished chunk as one part file,
``parts/p{process}-{run}-{chunk}.csv`` in the sweep folder, atomically (a process killed mid-chunk
leaves no part of that chunk). The merge reads every part file like a resumed ``sweep.csv``:
header, every field and the member's place in the folder's grids are checked
(:func:`flexgps.io.sweep_csv.load`), damaged lines are reported and their members left to rerun,
members that ``sweep.csv`` (or an earlier part) already holds are dropped. The trusted new rows are
added to ``sweep.csv`` in the sweep's member order (one atomic rewrite), then the merged part
files are removed. A crash between the two leaves part files whose rows are already in
``sweep.csv``: the next merge drops them as repeats, so no member is ever written twice.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import NamedTuple

from flexgps.io import sweep_csv
from flexgps.io.files import atomic_open

#: The folder (inside a sweep folder) that holds the part files.
PARTS = "parts"


def part_path(folder, run: str, process: int, index: int) -> Path:
    """The part file of chunk ``index`` of ``process`` in run ``run`` of a sweep."""
    return Path(folder) / PARTS / f"p{process:05d}-{run}-{index:06d}.csv"


def write_part(folder, run: str, process: int, index: int, result) -> Path:
    """Write ``result``'s rows (one chunk, a :class:`flexgps.SweepResult`) as a part, atomically."""
    path = part_path(folder, run, process, index)
    names = sweep_csv.columns(result.grid_fields)
    with atomic_open(path, "w", encoding="utf-8", newline="") as fh:
        fh.write(f"{','.join(names)}\n{sweep_csv.rows_text(result)}")
    return path


def part_files(folder) -> list[Path]:
    """The folder's part files, in name order (process, run, chunk)."""
    return sorted((Path(folder) / PARTS).glob("p*-*-*.csv"))


class Merged(NamedTuple):
    """What :func:`merge` did: rows added, repeats dropped, one-line notes on damage."""

    added: int
    repeats: int
    notes: list[str]


def merge(folder, accept, names=sweep_csv.COLUMNS, order=None) -> Merged:
    """Join every part file of ``folder`` into its ``sweep.csv`` (validated, without repeats).

    Args:
      folder: the sweep folder (its lock is held by the caller).
      accept: ``accept(c1, seed, *values)``: whether a member belongs to the folder's grids
        (:func:`flexgps.io.sweep_folder.accepts`).
      names: the columns (:func:`flexgps.io.sweep_csv.columns`).
      order: ``{member key: position}`` for the new rows (the sweep's member order; members
        not in it go last, in part order). None: part order.

    A part file that is not a sweep.csv of these columns is renamed ``*.rejected`` and named in
    a note; its members are rerun.
    """
    folder = Path(folder)
    csv_path = folder / "sweep.csv"
    table = sweep_csv.load(csv_path, accept=accept, names=names)
    notes = [line] if (line := sweep_csv.damage_note(csv_path, table)) else []
    done = table.members()
    new: list[sweep_csv.Row] = []
    repeats = 0
    merged: list[Path] = []
    for path in part_files(folder):
        try:
            part = sweep_csv.load(path, accept=accept, names=names)
        except ValueError as err:
            os.replace(path, path.with_suffix(".rejected"))
            notes.append(f"{str(err).split(';')[0]}: set aside as {path.name[:-4]}.rejected")
            continue
        if line := sweep_csv.damage_note(path, part):
            notes.append(line)
        for row in part.rows:
            if row.member in done:
                repeats += 1
                continue
            done.add(row.member)
            new.append(row)
        merged.append(path)
    if new or table.needs_repair or not csv_path.exists():
        if order is not None:
            last = len(order)
            new.sort(key=lambda r: order.get(r.member, last))
        sweep_csv.rewrite(csv_path, sweep_csv.Table([*table.rows, *new], [], False), names)
    for path in merged:
        path.unlink(missing_ok=True)
    if (folder / PARTS).is_dir() and not any((folder / PARTS).iterdir()):
        (folder / PARTS).rmdir()
    return Merged(len(new), repeats, notes)


__all__ = ["PARTS", "Merged", "merge", "part_files", "part_path", "write_part"]
