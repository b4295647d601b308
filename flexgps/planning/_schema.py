"""The scenario-file schema: every table and key, documented from the dataclasses' docstrings.

Every table's keys are the fields of a dataclass (:class:`~flexgps.Arm`,
:class:`~flexgps.PathSpec`, ``GAOptions`` and ``GAParams``, ``PSOptions``,
:class:`~flexgps.planning.PlannerOptions`, ``DynamicsOptions``, the obstacle shapes),
documented by the field's entry in its class's ``Attributes:`` docstring, so a new option is
settable and documented with no change here. ``[[arm.links]]`` (one table per link of a chain,
inside ``[arm]``) has the fields of :class:`~flexgps.physics.chain.Link`, documented in the
file's terms. Read by :mod:`flexgps.planning.toml`.
"""

from __future__ import annotations

import dataclasses
import functools
import re
import typing
from collections.abc import Mapping
from typing import Any

from flexgps.geometry import obstacles
from flexgps.optim import ga, least_squares
from flexgps.optim import pattern_search as ps
from flexgps.physics.arm import Arm
from flexgps.physics.beam import MAX_MODES
from flexgps.physics.chain import MAX_LINKS, Link
from flexgps.planning.options import DynamicsOptions, PlannerOptions
from flexgps.planning.scenarios import PathSpec, Scenario

SHAPES = {"circle": obstacles.Circle, "triangle": obstacles.Triangle, "polygon": obstacles.Polygon}


@dataclasses.dataclass(frozen=True)
class Key:
    """One TOML key: where it goes, its documentation and its default."""

    name: str
    doc: str
    default: Any = None
    field: str = ""  # the dataclass field it sets (default: ``name``)
    hint: Any = Any  # the field's type, for the TOML type check


# ---------------------------------------------------------------------------------------------
# Documentation from the dataclasses


def field_docs(cls) -> dict[str, str]:
    """``{field: text}`` from the ``Attributes:`` section of ``cls``'s docstring (Google style)."""
    lines = (cls.__doc__ or "").splitlines()
    start = next((i for i, ln in enumerate(lines) if ln.strip().startswith("Attributes")), None)
    if start is None:
        return {}
    docs: dict[str, str] = {}
    indent, current = None, None
    for line in lines[start + 1 :]:
        if not line.strip():
            if current is not None and indent is not None:
                current = None  # a blank line ends the entry (but not the section)
            continue
        width = len(line) - len(line.lstrip())
        if indent is None:
            indent = width
        if width < indent:
            break
        match = re.match(r"(\w+):\s*(.*)", line.strip()) if width == indent else None
        if match:
            current = match.group(1)
            docs[current] = match.group(2)
        elif current is not None:
            docs[current] += " " + line.strip()
    return docs


def field_default(field: dataclasses.Field) -> Any:
    if field.default is not dataclasses.MISSING:
        return field.default
    if field.default_factory is not dataclasses.MISSING:
        return field.default_factory()
    return None


def _keys_of(cls, *, exclude=(), rename: Mapping[str, str] | None = None) -> dict[str, Key]:
    """The :class:`Key` of every field of dataclass or NamedTuple ``cls``."""
    docs = field_docs(cls)
    hints = typing.get_type_hints(cls)
    if dataclasses.is_dataclass(cls):
        defaults = {f.name: field_default(f) for f in dataclasses.fields(cls)}
    else:  # NamedTuple
        defaults = {name: cls._field_defaults.get(name) for name in cls._fields}
    keys = {}
    for name, default in defaults.items():
        if name in exclude:
            continue
        key = (rename or {}).get(name, name)
        keys[key] = Key(key, docs.get(name, ""), default, name, hints.get(name, Any))
    return keys


def _manual(name: str, doc: str, default: Any = None) -> Key:
    return Key(name, doc, default, name)


_SCENARIO_DOCS = functools.cache(lambda: field_docs(Scenario))

#: [[arm.links]] keys documented in the file's terms (a field left out is None in Python);
#: a Link field not listed here is documented by Link's own docstring.
_LINK_DOCS = {
    "length": "undeformed link length, m (required)",
    "mass": "total mass of the link, kg; default ρ·L for a flexible link, 0 for a rigid one "
    "(the dynamics only)",
    "EI": "bending stiffness, N·m²: a link with EI is flexible (an Euler–Bernoulli beam), "
    "leave it out for a rigid link",
    "rho": "mass per length, kg/m; required with EI (flexible links only)",
    "modes": f"retained vibration modes, 1..{MAX_MODES} (flexible links only; default 3)",
    "damping": "modal damping ratio ζ, one number or one per mode (flexible links only; "
    "default 0.01)",
}

#: Legacy short names of [ga] keys, still accepted: key -> field.
GA_ALIASES = {
    "population": "population_size",
    "ratio": "heuristic_ratio",
    "scale": "mutation_scale",
    "shrink": "mutation_shrink",
}


@functools.cache
def schema() -> dict[str, dict[str, Key]]:
    """Every table of a scenario file and its keys (``""`` is the top level)."""
    sd = _SCENARIO_DOCS()
    scenario_fields = {f.name: f for f in dataclasses.fields(Scenario)}

    def scenario_key(name: str, field: str) -> Key:
        return Key(name, sd.get(field, ""), field_default(scenario_fields[field]), field)

    obstacle_keys: dict[str, Key] = {
        "kind": _manual("kind", "'circle' | 'triangle' | 'polygon'"),
    }
    for kind, cls in SHAPES.items():
        for key in _keys_of(cls).values():
            if key.name in obstacle_keys:
                continue
            obstacle_keys[key.name] = dataclasses.replace(key, doc=f"({kind}) {key.doc}")
    return {
        "": {
            "name": _manual("name", "scenario name (default: the file's stem)"),
            "description": scenario_key("description", "description"),
        },
        "arm": {
            **_keys_of(Arm),
            **{k: scenario_key(k, k) for k in ("deflection", "w0", "delta0", "mode")},
            # typed, so that TOML's [r1, r2] reaches the Scenario as a pair
            "link_radius": dataclasses.replace(
                scenario_key("link_radius", "link_radius"),
                hint=typing.get_type_hints(Scenario)["link_radius"],
            ),
        },
        # [[arm.links]]: inside [arm] (TOML's arm.links), one table per link, base first
        "arm.links": {
            key.name: dataclasses.replace(key, doc=_LINK_DOCS.get(key.field, key.doc))
            for key in _keys_of(Link).values()
        },
        "path": _keys_of(PathSpec),
        "initial": {
            "theta_deg": _manual(
                "theta_deg", "initial [θ1, θ2], deg ([[arm.links]]: [θ1, …, θn], one per link)"
            ),
            "theta_rad": _manual(
                "theta_rad", "initial [θ1, θ2], rad (likewise one per link); give one of the two"
            ),
        },
        "weights": {
            "C1": _manual("C1", sd.get("c1", ""), 0.3),
            "C2": _manual("C2", "optional; must equal 1 − C1"),
        },
        "obstacles": obstacle_keys,
        "avoidance": {
            "intermediate": scenario_key("intermediate", "intermediate"),
            "max_iterations": scenario_key("max_iterations", "avoidance_iterations"),
            "detour": scenario_key("detour", "detour"),
            "body": scenario_key("body", "body"),
        },
        "ga": {**_keys_of(ga.GAOptions), **_keys_of(ga.GAParams)},
        "pattern_search": _keys_of(ps.PSOptions),
        "planner": _keys_of(PlannerOptions, exclude=("ga", "pattern_search", "inversion")),
        "inversion": _keys_of(least_squares.LMOptions),
        "dynamics": _keys_of(DynamicsOptions),
        "sweep": {  # read by `flexgps sweep` only (flexgps.planning.toml.sweep_table)
            "c1": _manual("c1", "C1 values: a list, or 'START:STOP:COUNT' (default 0:1:11)"),
            "seeds": _manual("seeds", "a count N (seeds 0..N-1) or a list of seeds (default 4)"),
            "grid": _manual(
                "grid",
                "table of numeric scenario fields to sweep: 'arm.EI' = [2.0, 2.5] or "
                "'START:STOP:COUNT'",
            ),
        },
    }


def schema_lines() -> list[str]:
    """The schema as text, one key per line (``flexgps scenarios --schema``)."""
    out = ["# Every key of a scenario file; `false` switches an optional setting off (None)."]
    for table, keys in schema().items():
        if table == "arm.links":
            out += [
                "[[arm.links]]",
                f"  # an arm as a chain of 2..{MAX_LINKS} links: one table per link, base first; "
                "a link with EI is flexible, one without is rigid",
                "  # replaces [arm] L1, L2, EI, rho, modes, damping, link1_mass (a rigid link then "
                "a flexible one is the two-link arm); in messages [[arm.links]][i] counts from 0",
            ]
        elif table == "obstacles":
            out.append("[[obstacles]]")
        else:
            out.append(f"[{table}]" if table else "# top level")
        for key in keys.values():
            default = "" if key.default is None else f" (default {_show(key.default)})"
            out.append(f"  {key.name:<26} {key.doc.replace('``', '')}{default}")
        if table == "ga":
            aliases = ", ".join(f"{a} = {f}" for a, f in GA_ALIASES.items())
            out.append(f"  (accepted aliases: {aliases})")
    return out


def _show(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return repr(value)
    return str(value)


__all__ = ["GA_ALIASES", "SHAPES", "Key", "field_default", "field_docs", "schema", "schema_lines"]
