"""Scenario files: TOML tables mapped onto the scenario's dataclasses, schema built from them.

Every table's keys are the fields of a dataclass (:class:`~flexgps.Arm`,
:class:`~flexgps.PathSpec`, ``GAOptions`` and ``GAParams``, ``PSOptions``,
:class:`~flexgps.planning.PlannerOptions`, ``DynamicsOptions``, the obstacle shapes),
documented by the field's entry in its class's ``Attributes:`` docstring, so a new option is
settable and documented with no change here. An unknown key is an error that names it (a typo
is never silently ignored); values are checked for their TOML type here and for their range by
the dataclasses.

The arm (``[arm]`` or ``[[arm.links]]``) and ``[initial]`` are read by
:mod:`flexgps.planning._toml_arm`; the TOML type check of every value and the renaming of the
dataclasses' messages to the file's keys are :mod:`flexgps.planning._toml_values`.
"""

from __future__ import annotations

import dataclasses
import tomllib
from collections.abc import Mapping
from pathlib import Path as FilePath

from flexgps.optim import ga, least_squares
from flexgps.optim import pattern_search as ps
from flexgps.physics.arm import Arm
from flexgps.planning._schema import (
    GA_ALIASES,
    Key,
    field_default,
    field_docs,
    schema,
    schema_lines,
)
from flexgps.planning._schema import SHAPES as _SHAPES
from flexgps.planning._toml_arm import arm_from_tables, as_file_names, theta0
from flexgps.planning._toml_values import (
    build,
    class_prefixes,
    number,
    only_fields,
    read_table,
    table_of,
)
from flexgps.planning.builtins import BUILTIN
from flexgps.planning.options import DynamicsOptions, PlannerOptions
from flexgps.planning.scenarios import PathSpec, Scenario, ScenarioError


def _obstacle(entry, index: int):
    label = f"obstacles[{index}]"
    if not isinstance(entry, Mapping):
        raise ScenarioError(f"[[obstacles]] entry {index} must be a table")
    names: dict[str, str] = {}
    fields = read_table(entry, "obstacles", names=names, label=label)
    kind = fields.pop("kind", None)
    cls = _SHAPES.get(kind)
    if cls is None:
        raise ScenarioError(f"{label}.kind must be 'circle', 'triangle' or 'polygon', got {kind!r}")
    names_of = {f.name for f in dataclasses.fields(cls)}
    extra = sorted(set(fields) - names_of)
    if extra:
        raise ScenarioError(f"{label} ({kind}) does not take {', '.join(extra)}")
    missing = [
        f.name for f in dataclasses.fields(cls) if field_default(f) is None and f.name not in fields
    ]
    if missing:
        raise ScenarioError(f"{label} ({kind}) needs {missing[0]!r}")
    prefixes = {f"{cls.__name__}.{f}": f"{label}.{f}" for f in names_of}
    prefixes[f"{cls.__name__}.vertices"] = f"{label}.vertices"
    prefixes[f"{cls.__name__} vertex"] = f"{label} vertex"
    prefixes[cls.__name__] = label
    return build(label, lambda: cls(**fields), prefixes)


def _c1(weights: Mapping) -> float:
    for key in weights:
        if key not in ("C1", "C2"):
            raise ScenarioError(f"unknown key {key!r} in [weights]; expected one of: C1, C2")
    c1 = number(weights.get("C1", 0.3), "[weights] C1")
    if "C2" in weights and abs(c1 + number(weights["C2"], "[weights] C2") - 1.0) > 1e-12:
        raise ScenarioError(
            f"[weights] C1 + C2 must be 1, got C1={weights['C1']!r}, C2={weights['C2']!r}"
        )
    return c1


#: The :class:`Scenario` fields that a scenario file sets in its [arm] table.
_ARM_SCENARIO_FIELDS = ("deflection", "w0", "delta0", "mode", "link_radius")

#: Messages of :class:`Scenario` fields, as the keys of the scenario file that set them.
_SCENARIO_PREFIXES = {
    "Scenario.c1": "[weights] C1",
    "Scenario.theta0": "[initial] theta",
    "Scenario.intermediate": "[avoidance] intermediate",
    "Scenario.avoidance_iterations": "[avoidance] max_iterations",
    "Scenario.detour": "[avoidance] detour",
    "Scenario.body": "[avoidance] body",
    "Scenario.arm": "[arm]",
    **{f"Scenario.{k}": f"[arm] {k}" for k in _ARM_SCENARIO_FIELDS},
}


def scenario_from_dict(doc: Mapping, *, default_name: str = "scenario") -> Scenario:
    """Build a :class:`Scenario` from a parsed TOML document (see :func:`schema`).

    Raises:
      ScenarioError: one line naming the table and key (``[arm] L1 must be ...``) and the value.
    """
    tables = [t for t in schema() if t and "." not in t]  # not [[arm.links]]: inside [arm]
    for key in doc:
        if key not in tables and key not in schema()[""]:
            raise ScenarioError(
                f"unknown key {key!r} at top level; expected one of: "
                f"{', '.join([*schema()[''], *tables])}"
            )
    names: dict[str, dict[str, str]] = {t: {} for t in tables}
    top = read_table({k: v for k, v in doc.items() if k not in tables}, "")
    arm_table = table_of(doc, "arm")
    arm_keys = {k: v for k, v in arm_table.items() if k != "links"}  # links: _toml_arm
    arm_f = read_table(arm_keys, "arm", names=names["arm"])
    path_f = read_table(table_of(doc, "path"), "path", names=names["path"])
    avoid_f = read_table(table_of(doc, "avoidance"), "avoidance")
    ga_f = read_table(table_of(doc, "ga"), "ga", aliases=GA_ALIASES, names=names["ga"])
    ps_f = read_table(
        table_of(doc, "pattern_search"), "pattern_search", names=names["pattern_search"]
    )
    planner_f = read_table(table_of(doc, "planner"), "planner", names=names["planner"])
    dynamics_f = read_table(table_of(doc, "dynamics"), "dynamics", names=names["dynamics"])
    inversion_f = read_table(table_of(doc, "inversion"), "inversion", names=names["inversion"])

    def prefixes(cls, table: str) -> dict[str, str]:
        return class_prefixes(cls, table, names[table])

    if "kind" not in path_f:
        raise ScenarioError("[path] needs kind = 'line' | 'circle' | 'waypoints'")
    raw_obstacles = doc.get("obstacles", [])
    if not isinstance(raw_obstacles, list):
        raise ScenarioError("obstacles must be an array of tables: [[obstacles]]")
    ga_options = build(
        "ga", lambda: ga.GAOptions(**only_fields(ga_f, ga.GAOptions)), prefixes(ga.GAOptions, "ga")
    )
    ga_params = build(
        "ga",
        lambda: ga.check_params(ga.GAParams(**only_fields(ga_f, ga.GAParams))),
        prefixes(ga.GAParams, "ga"),
    )
    pattern_search = build(
        "pattern_search", lambda: ps.PSOptions(**ps_f), prefixes(ps.PSOptions, "pattern_search")
    )
    inversion = build(
        "inversion",
        lambda: least_squares.LMOptions(**inversion_f),
        prefixes(least_squares.LMOptions, "inversion"),
    )
    planner = build(
        "planner",
        lambda: PlannerOptions(
            ga=ga_options, pattern_search=pattern_search, inversion=inversion, **planner_f
        ),
        prefixes(PlannerOptions, "planner"),
    )
    dynamics = build(
        "dynamics",
        lambda: DynamicsOptions(**dynamics_f),
        prefixes(DynamicsOptions, "dynamics"),
    )
    scenario_kw = {k: arm_f.pop(k) for k in _ARM_SCENARIO_FIELDS if k in arm_f}
    arm = arm_from_tables(arm_table, arm_f, names["arm"], prefixes(Arm, "arm"))
    path = build("path", lambda: PathSpec(**path_f), prefixes(PathSpec, "path"))
    try:
        return build(
            "scenario",
            lambda: Scenario(
                name=str(top.get("name", default_name)),
                description=str(top.get("description", "")),
                arm=arm,
                path=path,
                theta0=theta0(table_of(doc, "initial"), arm),
                c1=_c1(table_of(doc, "weights")),
                obstacles=tuple(_obstacle(e, i) for i, e in enumerate(raw_obstacles)),
                planner=planner,
                ga_params=ga_params,
                dynamics=dynamics,
                **scenario_kw,
                **avoid_f,
            ),
            _SCENARIO_PREFIXES,
        )
    except ScenarioError as err:
        raise ScenarioError(as_file_names(str(err))) from None


def sweep_table(name_or_path: str | FilePath) -> dict:
    """A scenario file's ``[sweep]`` table (``c1``, ``seeds``, ``grid``), ``{}`` for a built-in.

    Values are returned as written (the sweep parses them); an unknown key is a ScenarioError.
    """
    if isinstance(name_or_path, str) and name_or_path in BUILTIN:
        return {}
    load_scenario(name_or_path)  # the file's own errors first, as for any scenario
    with FilePath(name_or_path).open("rb") as fh:
        table = tomllib.load(fh).get("sweep", {})
    if not isinstance(table, Mapping):
        raise ScenarioError(f"{name_or_path}: [sweep] must be a table")
    unknown = sorted(set(table) - set(schema()["sweep"]))
    if unknown or not isinstance(table.get("grid", {}), Mapping):
        raise ScenarioError(
            f"{name_or_path}: [sweep] {'key ' + repr(unknown[0]) if unknown else 'grid'} is not "
            f"understood; expected {', '.join(schema()['sweep'])} (grid a table of fields)"
        )
    return dict(table)


def load_scenario(name_or_path: str | FilePath) -> Scenario:
    """A built-in scenario by name, or a scenario from a TOML file (see :func:`schema`).

    Raises:
      ScenarioError: unknown name, missing/unreadable file, invalid TOML, unknown key, bad value.
    """
    if isinstance(name_or_path, str) and name_or_path in BUILTIN:
        return BUILTIN[name_or_path]
    file = FilePath(name_or_path)
    if file.suffix.lower() != ".toml" and not file.exists():
        raise ScenarioError(
            f"unknown scenario {str(name_or_path)!r}: expected one of {', '.join(BUILTIN)} "
            "or a path to a .toml file"
        )
    if not file.is_file():
        raise ScenarioError(f"scenario file not found: {file}")
    try:
        with file.open("rb") as fh:
            doc = tomllib.load(fh)
    except tomllib.TOMLDecodeError as err:
        raise ScenarioError(f"{file}: invalid TOML: {err}") from None
    except UnicodeDecodeError as err:
        raise ScenarioError(f"{file}: not UTF-8 text ({err.reason})") from None
    except OSError as err:
        raise ScenarioError(f"{file}: cannot read the scenario file ({err.strerror})") from None
    try:
        return scenario_from_dict(doc, default_name=file.stem)
    except ScenarioError as err:
        raise ScenarioError(f"{file}: {err}") from None


__all__ = [
    "GA_ALIASES",
    "Key",
    "field_docs",
    "load_scenario",
    "scenario_from_dict",
    "schema",
    "sweep_table",
    "schema_lines",
]
