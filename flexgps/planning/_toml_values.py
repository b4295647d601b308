"""Reading one table of a scenario file: TOML values to dataclass fields, errors to TOML keys.

The TOML type of each value is checked here (a number, a list of two, a table, a boolean),
against the type hint of the field it sets; its range is the dataclass's job, and a
dataclass's message (``Arm.L1 must be ...``) is renamed to the key the file wrote
(``[arm] L1 must be ...``) by :func:`build`. Used by :mod:`flexgps.planning.toml` and
:mod:`flexgps.planning._toml_arm`.
"""

from __future__ import annotations

import dataclasses
import re
import types
import typing
from collections.abc import Callable, Mapping
from typing import Any

from flexgps import _checks as checks
from flexgps.planning._errors import ScenarioError
from flexgps.planning._schema import schema

__all__ = [
    "build",
    "class_prefixes",
    "convert",
    "number",
    "only_fields",
    "pair",
    "read_table",
    "table_of",
]


def pair(value, where: str) -> tuple[float, float]:
    """A TOML ``[x, y]`` of two finite numbers."""
    if not isinstance(value, list):
        raise ScenarioError(f"{where} must be [x, y] with two finite numbers, got {value!r}")
    try:
        return checks.pair(value, where, unit="")
    except (TypeError, ValueError):
        raise ScenarioError(
            f"{where} must be [x, y] with two finite numbers, got {checks.show(value)}"
        ) from None


def number(value, where: str, *, finite: bool = True) -> float:
    """A TOML number (an integer or a float, not a boolean) as a float."""
    try:
        return checks.real(value, where, finite=finite)
    except (TypeError, ValueError) as err:
        raise ScenarioError(str(err)) from None


def convert(value, hint, where: str):
    """``value`` from TOML as the field of type ``hint`` expects it (lists to tuples, ...)."""
    union = typing.get_origin(hint) in (typing.Union, types.UnionType)
    kinds = [a for a in typing.get_args(hint) if a is not type(None)] if union else [hint]
    if union and value is False and type(None) in typing.get_args(hint):
        return None  # `false` switches an optional setting off (e.g. max_stall_generations)
    if bool in kinds and len(kinds) == 1:
        if not isinstance(value, bool):
            raise ScenarioError(f"{where} must be true or false, got {value!r}")
        return value
    tuples = [k for k in kinds if typing.get_origin(k) is tuple]
    if isinstance(value, list):
        if tuples:
            inner = typing.get_args(tuples[0])
            if inner == (float, float):
                return pair(value, where)
            if inner and typing.get_origin(inner[0]) is tuple:  # tuple of pairs
                if len(value) < 2:
                    raise ScenarioError(
                        f"{where} must be a list of at least two [x, y] pairs, got {value!r}"
                    )
                return tuple(pair(v, f"{where}[{i}]") for i, v in enumerate(value))
            return tuple(value)
        if kinds == [int] or float in kinds or Any in kinds:
            raise ScenarioError(f"{where} must be a single number, got the list {value!r}")
        raise ScenarioError(f"{where} must be a single value, got the list {value!r}")
    if tuples and kinds == tuples:
        raise ScenarioError(f"{where} must be a list, got {checks.show(value)}")
    if isinstance(value, Mapping):
        raise ScenarioError(f"{where} must be a single value, got the table {value!r}")
    if float in kinds and not (int in kinds and isinstance(value, int)):
        return number(value, where, finite=False)  # ranges (finite, > 0) are the classes' job
    if kinds == [int] and (isinstance(value, bool) or not isinstance(value, int)):
        raise ScenarioError(f"{where} must be an integer, got {checks.show(value)}")
    return value


def read_table(
    table: Mapping,
    where: str,
    *,
    aliases: Mapping[str, str] | None = None,
    names: dict[str, str] | None = None,
    label: str | None = None,
) -> dict:
    """``{field: value}`` of one table (``where``: its name in :func:`schema`), every key known
    and type-checked.

    ``names`` receives ``{field: key as written}``, so later messages name the user's key.
    ``label`` names the table in messages (default ``[where]``); a label ending in ``]``
    (``obstacles[0]``, ``[[arm.links]][2]``) names a key as ``label.key``, others ``label key``.
    """
    keys = schema()[where]
    label = label or (f"[{where}]" if where else "top level")
    out: dict[str, Any] = {}
    for name, value in table.items():
        field = (aliases or {}).get(name)
        key = next((k for k in keys.values() if k.field == field), None) if field else None
        key = key or keys.get(name)
        if key is None:
            raise ScenarioError(
                f"unknown key {name!r} in {label}; expected one of: {', '.join(keys)}"
            )
        if key.field in out:
            raise ScenarioError(f"{label} sets {key.field!r} twice (through {name!r})")
        spot = name if label == "top level" else f"{label} {name}"
        if label.startswith("obstacles[") or label.startswith("[[arm.links]]["):
            spot = f"{label}.{name}"
        out[key.field] = convert(value, key.hint, spot)
        if names is not None:
            names[key.field] = name
    return out


def table_of(doc: Mapping, name: str) -> Mapping:
    """``doc[name]`` (``{}`` if absent), which must be a table."""
    table = doc.get(name, {})
    if not isinstance(table, Mapping):
        raise ScenarioError(f"[{name}] must be a table, got {type(table).__name__}")
    return table


def _renamed(message: str, prefixes: Mapping[str, str]) -> str | None:
    """``message`` with its leading ``Class.field`` replaced by the TOML name, else None."""
    for prefix, label in prefixes.items():
        if re.match(re.escape(prefix) + r"(?![\w])", message):
            return label + message[len(prefix) :]
    return None


def build(where: str, make: Callable[[], Any], prefixes: Mapping[str, str] | None = None):
    """``make()``; its ValueError/TypeError as a ScenarioError naming the table and key."""
    try:
        return make()
    except (ValueError, TypeError) as err:  # ScenarioError is a ValueError
        message = str(err)
    renamed = _renamed(message, prefixes or {})
    if renamed is not None:
        raise ScenarioError(renamed) from None
    if message.startswith(("[", "obstacles[")) or where == "scenario":
        raise ScenarioError(message) from None
    raise ScenarioError(f"[{where}] {message}") from None


def class_prefixes(cls, table: str, names: Mapping[str, str]) -> dict[str, str]:
    """``{"Arm.L1": "[arm] L1", ...}`` for every field of dataclass or NamedTuple ``cls`` read
    from ``[table]``, as the file wrote its key (``names``: field -> key)."""
    fields = cls._fields if hasattr(cls, "_fields") else [f.name for f in dataclasses.fields(cls)]
    out = {}
    for field in sorted(fields, key=len, reverse=True):
        out[f"{cls.__name__}.{field}"] = f"[{table}] {names.get(field, field)}"
    return out


def only_fields(values: Mapping, cls) -> dict:
    """The entries of ``values`` that are fields of ``cls``."""
    names = cls._fields if hasattr(cls, "_fields") else {f.name for f in dataclasses.fields(cls)}
    return {k: v for k, v in values.items() if k in names}
