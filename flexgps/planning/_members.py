"""A sweep's members: the C1 and seed lists, their parsing, bounds and distinct keys.

A member is ``(c1, seed)`` (plus the values of a scenario grid, :mod:`._grid`); :func:`c1_key`
is how sweep.csv writes a float (12 significant digits), so equal keys are one member.
"""

from __future__ import annotations

import collections
import reprlib

import numpy as np

from flexgps.planning._plan import check_seed

#: Host memory a sweep may keep for its members, bytes (see :func:`check_members`).
SWEEP_MEMORY_BYTES = 16 * 2**30


def member_bytes(points: int) -> int:
    """Host bytes a sweep keeps per member of ``points`` path points: ``16·n + 2048``.

    θ (n × 2 float64 = 16·n bytes) and ten statistics stay in the :class:`SweepResult` until the
    end; the member grid, the resume set and the parsed sweep.csv row add about 2 kB of Python
    objects. (A member's GA histories, 2·n·G values, live only while its chunk runs; ``chunk``
    bounds them.)
    """
    return 16 * int(points) + 2048


def max_members(points: int) -> int:
    """The most members a sweep accepts: ``SWEEP_MEMORY_BYTES // member_bytes(points)``."""
    return SWEEP_MEMORY_BYTES // member_bytes(points)


def check_members(n_c1: int, n_seeds: int, points: int, variants: int = 1) -> int:
    """``n_c1 × n_seeds × variants`` members if they fit :func:`max_members`, else ValueError."""
    total, limit = int(n_c1) * int(n_seeds) * int(variants), max_members(points)
    if total > limit:
        grid = f" × {variants} grid variants" if variants > 1 else ""
        raise ValueError(
            f"a sweep of {n_c1} C1 × {n_seeds} seeds{grid} = {total:.3g} members is too large: "
            f"at most {limit} members of {points} points fit the "
            f"{SWEEP_MEMORY_BYTES / 2**30:g} GiB a sweep may hold (16·n + 2048 bytes a member); "
            "split it into several sweeps"
        )
    return total


def _check_count(name: str, count: int) -> None:
    """A count that no sweep could hold is refused before anything of its size is allocated."""
    if count > max_members(1):
        raise ValueError(
            f"{name} count {count} exceeds the {max_members(1)} members any sweep may hold "
            f"({SWEEP_MEMORY_BYTES / 2**30:g} GiB at 16·n + 2048 bytes a member)"
        )


def parse_c1(text: str) -> np.ndarray:
    """``"START:STOP:COUNT"`` (inclusive linspace) or a comma list of C1 values in [0, 1]."""
    text = str(text).strip()
    try:
        if ":" in text:
            parts = text.split(":")
            if len(parts) != 3:
                raise ValueError
            start, stop, count = float(parts[0]), float(parts[1]), int(parts[2])
            if count < 1:
                raise ValueError
        else:
            values = np.array([float(v) for v in text.split(",") if v.strip()])
    except ValueError:
        raise ValueError(
            f"--c1 must be START:STOP:COUNT (e.g. 0:1:11) or a comma list, got {text!r}"
        ) from None
    if ":" in text:
        _check_count("--c1", count)
        values = np.linspace(start, stop, count)
    return check_c1(values)


def check_c1(values) -> np.ndarray:
    values = np.atleast_1d(np.asarray(values, dtype=float))
    if values.ndim != 1 or values.size == 0:
        raise ValueError(f"c1 must be a non-empty 1-D list of weights, got shape {values.shape}")
    bad = np.flatnonzero(~((values >= 0.0) & (values <= 1.0)))
    if bad.size:
        raise ValueError(f"C1 values must lie in [0, 1]; c1[{bad[0]}] = {values[bad[0]]!r}")
    return values


def parse_seeds(seeds) -> np.ndarray:
    """An int N (seeds 0..N−1), a comma list / sequence of ints in [0, 2**32) (as ``plan``)."""
    if isinstance(seeds, str):
        text = seeds.strip()
        try:
            seeds = int(text) if "," not in text else [int(s) for s in text.split(",") if s.strip()]
        except ValueError:
            raise ValueError(
                f"seeds must be a count N or a comma list of ints, got {text!r}"
            ) from None
    if isinstance(seeds, (int, np.integer)) and not isinstance(seeds, bool):
        if not 1 <= seeds <= 2**32:
            raise ValueError(f"seeds must be a count in [1, 2**32] (seeds 0..N-1), got {seeds}")
        _check_count("seeds", int(seeds))
        return np.arange(int(seeds))
    arr = np.atleast_1d(np.asarray(seeds))
    if arr.ndim != 1 or arr.size == 0 or arr.dtype.kind not in "iuO":
        raise ValueError(
            f"seeds must be a count N or a non-empty list of integers, got {reprlib.repr(seeds)}"
        )
    if arr.dtype.kind == "O":  # ints beyond int64/uint64, or mixed types
        bad = [i for i, s in enumerate(arr.tolist()) if not _is_seed(s)]
    else:
        bad = np.flatnonzero((arr < 0) | (arr >= 2**32)).tolist()
    if bad:
        value = arr[bad[0]]
        value = int(value) if isinstance(value, np.integer) else value
        try:
            check_seed(value)
        except ValueError as err:
            raise ValueError(f"{err} (seeds[{bad[0]}])") from None
    return arr.astype(np.int64)


def _is_seed(value) -> bool:
    try:
        check_seed(value)
    except ValueError:
        return False
    return True


def c1_key(c1) -> float:
    """A C1 value as sweep.csv writes it (12 significant digits): equal keys are one member."""
    return float(f"{float(c1):.12g}")


def distinct(c1: np.ndarray, seeds: np.ndarray) -> tuple[np.ndarray, np.ndarray, str | None]:
    """The grid without repeated C1 values (equal :func:`c1_key`) or seeds, first kept.

    Returns ``(c1, seeds, note)``: ``note`` is a one-line message naming the repeats, or None.
    """
    keys = [c1_key(v) for v in c1]
    _, first_c1 = np.unique(keys, return_index=True)
    _, first_seed = np.unique(seeds, return_index=True)
    if first_c1.size == len(c1) and first_seed.size == len(seeds):
        return c1, seeds, None
    c1_d, seeds_d = c1[np.sort(first_c1)], seeds[np.sort(first_seed)]
    repeats = []
    for name, values, uniq in (("C1", keys, c1_d), ("seed", list(seeds), seeds_d)):
        if len(values) != len(uniq):
            counts = collections.Counter(values)
            twice = [v for v in dict.fromkeys(values) if counts[v] > 1]
            shown = ", ".join(f"{v:.12g}" for v in twice[:5]) + (" …" if len(twice) > 5 else "")
            repeats.append(f"{name} {shown}")
    note = (
        f"duplicated members collapsed ({' and '.join(repeats)} listed more than once): "
        f"{len(c1_d) * len(seeds_d)} distinct members of {len(c1) * len(seeds)} listed"
    )
    return c1_d, seeds_d, note
