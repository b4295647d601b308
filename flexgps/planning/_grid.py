"""A sweep's scenario grid: any numeric scenario field (``arm.EI``, ``path.duration``) as an axis.

A grid maps dotted field paths of :class:`~flexgps.planning.scenarios.Scenario` (the dataclass
fields, as ``to_jsonable`` and ``sweep.csv`` name them) to lists of values. Each combination is one
*variant* of the scenario; a sweep plans every (variant, C1, seed) member, variant-major. Values are
checked by building every variant (the dataclasses' own validation) before anything is compiled.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from flexgps.planning._members import c1_key

#: Fields a grid may not name: the sweep's own axes, or values that are not one number.
RESERVED = ("c1", "seed", "seeds", "name", "description")
#: Fields that change the shape of a member's result (θ is (n, 2) for every member).
FIXED = ("path.points",)


def _walk(scenario, field: str):
    """``(parent objects, leaf value)`` of a dotted field path; ValueError naming what is wrong."""
    if not isinstance(field, str) or not field or field.split(".")[0] in RESERVED:
        raise ValueError(
            f"grid field {field!r} is not a numeric scenario field such as 'arm.EI', "
            f"'arm.payload_mass' or 'path.duration' (C1 and seeds have their own options)"
        )
    if field in FIXED:
        raise ValueError(
            f"grid field {field!r} changes the shape of every member's result; "
            "run one sweep per value instead"
        )
    node, parents = scenario, []
    for name in field.split("."):
        names = [f.name for f in dataclasses.fields(node)] if dataclasses.is_dataclass(node) else []
        if name not in names:
            where = field[: field.rindex(name)].rstrip(".") or "the scenario"
            raise ValueError(
                f"grid field {field!r}: {where} has no field {name!r}; expected one of "
                f"{', '.join(names) if names else '(none: it is a value)'}"
            )
        parents.append(node)
        node = getattr(node, name)
    if isinstance(node, bool) or not isinstance(node, (int, float)):
        raise ValueError(
            f"grid field {field!r} holds {node!r}, not one number: only numeric fields can be swept"
        )
    return parents, node


def set_field(scenario, field: str, value: float):
    """A copy of ``scenario`` with the dotted ``field`` set to ``value`` (validated again).

    An integer field (``arm.modes``, ``path.points``) takes only integral values.
    """
    parents, old = _walk(scenario, field)
    if isinstance(old, int):
        if not float(value).is_integer():
            raise ValueError(f"grid field {field!r} is an integer; got {float(value):g}")
        value = int(value)
    else:
        value = float(value)
    names = field.split(".")
    node = value
    for parent, name in zip(reversed(parents), reversed(names), strict=True):
        node = dataclasses.replace(parent, **{name: node})
    return node


def parse_values(field: str, text: str) -> np.ndarray:
    """``"START:STOP:COUNT"`` (inclusive linspace) or a comma list, for the grid axis ``field``."""
    text = str(text).strip()
    try:
        if ":" in text:
            start, stop, count = text.split(":")
            if int(count) < 1 or int(count) > 10**6:
                raise ValueError
            return np.linspace(float(start), float(stop), int(count))
        return np.array([float(v) for v in text.split(",") if v.strip()], dtype=float)
    except ValueError:
        raise ValueError(
            f"grid {field} = {text!r}: expected START:STOP:COUNT (COUNT in [1, 10**6]) "
            "or a comma list of numbers"
        ) from None


def parse_arg(text: str) -> tuple[str, np.ndarray]:
    """One ``--grid FIELD=VALUES`` option, e.g. ``arm.EI=2:3:3`` or ``path.duration=5,10``."""
    field, sep, values = str(text).partition("=")
    if not sep or not field.strip():
        raise ValueError(f"--grid must be FIELD=VALUES (e.g. arm.EI=2:3:3), got {text!r}")
    return field.strip(), parse_values(field.strip(), values)


def check_grid(scenario, grid: Mapping[str, Any] | None) -> dict[str, np.ndarray]:
    """The grid as ``{field: (V,) float array}``, fields and every variant validated.

    Values may be a sequence of numbers or a ``START:STOP:COUNT`` / comma-list string. Repeated
    values of one field (equal to 12 digits) are a ValueError, as is a non-finite value.
    """
    out: dict[str, np.ndarray] = {}
    for field, values in (grid or {}).items():
        _walk(scenario, field)
        if isinstance(values, str):
            values = parse_values(field, values)
        arr = np.atleast_1d(np.asarray(values, dtype=float))
        if arr.ndim != 1 or arr.size == 0:
            raise ValueError(f"grid {field} must be a non-empty 1-D list, got shape {arr.shape}")
        bad = [v for v in arr if not math.isfinite(v)]
        if bad:
            raise ValueError(f"grid {field} holds {bad[0]!r}; expected finite numbers")
        keys = [c1_key(v) for v in arr]
        if len(set(keys)) != len(keys):
            twice = next(k for k in keys if keys.count(k) > 1)
            raise ValueError(f"grid {field} lists {twice:.12g} more than once")
        out[field] = arr
    for field, arr in out.items():  # every value on its own builds a valid scenario
        for v in arr:
            try:
                set_field(scenario, field, v)
            except ValueError as err:
                raise ValueError(f"grid {field} = {v:.12g}: {err}") from None
    return out


def variants(scenario, grid: Mapping[str, np.ndarray]) -> list[tuple[tuple[float, ...], Any]]:
    """Every combination of the grid's values (first field slowest) and its scenario.

    Returns ``[(values, scenario), …]``; with no grid, ``[((), scenario)]``.
    """
    out = []
    for values in itertools.product(*grid.values()):
        variant = scenario
        for field, v in zip(grid, values, strict=True):
            variant = set_field(variant, field, v)
        out.append((tuple(float(v) for v in values), variant))
    return out


def count(grid: Mapping[str, np.ndarray]) -> int:
    """The number of variants of a grid (1 without one)."""
    return int(np.prod([len(v) for v in grid.values()], dtype=np.int64)) if grid else 1


__all__ = [
    "FIXED",
    "RESERVED",
    "check_grid",
    "count",
    "parse_arg",
    "parse_values",
    "set_field",
    "variants",
]
