"""Built-in scenarios (DESIGN §5) and TOML scenario files."""

from __future__ import annotations

import math
import textwrap

import numpy as np
import pytest

import flexgps
from flexgps.geometry import obstacles
from flexgps.planning import toml
from flexgps.planning.builtins import BUILTIN
from flexgps.planning.scenarios import ScenarioError, build_path
from flexgps.planning.toml import load_scenario

EXAMPLE = """
name = "my-case"
[arm]
L1 = 0.5
L2 = 0.75
EI = 3.0
modes = 4
deflection = "free"
[path]
kind = "line"
start = [0.8, 0.8]
end = [0.3, 0.3]
points = 21
duration = 5.0
[initial]
theta_deg = [60.0, 90.0]
[weights]
C1 = 0.4
C2 = 0.6
[[obstacles]]
kind = "circle"
center = [0.5, 0.4]
radius = 0.1
margin = 0.01
[[obstacles]]
kind = "triangle"
vertices = [[0.3, 0.5], [0.4, 0.45], [0.35, 0.6]]
approximation = "polygon"
[ga]
population = 60
generations = 40
max_stall_generations = false
scale = 0.8
[pattern_search]
mesh_tolerance = 1e-7
[planner]
method = "sequential"
"""


def write(tmp_path, text, name="case.toml"):
    path = tmp_path / name
    path.write_text(textwrap.dedent(text), encoding="utf-8")
    return path


PAPER = ("paper-line", "paper-circle", "paper-obstacle-1", "paper-obstacle-2")


def test_builtins_are_the_papers_cases_and_the_fast_ones():
    assert set(BUILTIN) == {
        *PAPER, "paper-obstacle-1-coupled", "paper-obstacle-2-coupled",
        "fast-line", "fast-circle", "fast-obstacle",
        "three-link-line", "three-link-obstacle-1", "three-link-obstacle-2", "four-link-line",
        "three-link-fast-line", "three-link-bend", "elbow-switch", "no-clear-branch",
    }
    line = load_scenario("paper-line")
    assert (line.path.start, line.path.end) == ((0.8, 0.8), (0.3, 0.3))
    np.testing.assert_allclose(np.degrees(line.theta0), (60.0, 90.0))
    circle = load_scenario("paper-circle")
    assert circle.path.center == (0.3, 0.7) and circle.path.radius == 0.2
    np.testing.assert_allclose(np.degrees(circle.theta0), (60.0, -90.0))
    o2 = load_scenario("paper-obstacle-2")
    assert isinstance(o2.obstacles[1], obstacles.Triangle)
    for sc in (BUILTIN[name] for name in PAPER):
        assert sc.c1 == 0.3 and sc.path.duration == 10.0 and sc.path.points == 51
        assert sc.arm == flexgps.Arm()
        assert sc.planner.ga.population_size == 100 and sc.planner.ga.generations == 200


def test_toml_example_loads_every_section(tmp_path):
    sc = load_scenario(write(tmp_path, EXAMPLE))
    assert sc.name == "my-case"
    assert sc.arm.EI == 3.0 and sc.arm.modes == 4
    assert sc.path.points == 21 and sc.path.duration == 5.0
    assert sc.theta0 == pytest.approx((math.radians(60), math.radians(90)))
    assert sc.c1 == 0.4
    assert isinstance(sc.obstacles[0], obstacles.Circle) and sc.obstacles[0].margin == 0.01
    assert sc.obstacles[1].approximation == "polygon"
    assert sc.planner.ga.population_size == 60 and sc.planner.ga.generations == 40
    assert sc.planner.ga.max_stall_generations is None
    assert sc.ga_params.mutation_scale == 0.8
    assert sc.planner.pattern_search.mesh_tolerance == 1e-7


def test_toml_scenario_plans(tmp_path):
    plan = flexgps.plan(write(tmp_path, EXAMPLE).as_posix(), seed=3)
    assert plan.theta.shape == (21, 2)
    assert plan.summary["max_error_m"] <= 1e-5
    interior = plan.desired[1:-1]
    for ob in plan.scenario.obstacles:
        assert np.all(np.asarray(obstacles.signed_distance(ob, interior)) >= -1e-12)


def test_waypoint_and_circle_paths_with_obstacles_are_pushed_out(tmp_path):
    text = """
    [path]
    kind = "waypoints"
    waypoints = [[0.8, 0.5], [0.6, 0.7], [0.3, 0.6]]
    [initial]
    theta_rad = [0.5, 1.0]
    [[obstacles]]
    kind = "polygon"
    vertices = [[0.55, 0.6], [0.7, 0.6], [0.7, 0.75], [0.55, 0.75]]
    """
    sc = load_scenario(write(tmp_path, text))
    path, result = build_path(sc)
    assert result is not None and result.moved.any()
    d = np.asarray(obstacles.signed_distance(sc.obstacles[0], path.xy[1:-1]))
    assert np.all(d >= -1e-12)


PATH = "[path]\nkind = 'line'\nstart = [0.8, 0.8]\nend = [0.3, 0.3]\n"
INIT = "[initial]\ntheta_deg = [60, 90]\n"


@pytest.mark.parametrize(
    "doc, match",
    [
        (PATH + "colour = 1\n" + INIT, "unknown key 'colour' in \\[path\\]"),
        ("speed = 3\n" + PATH + INIT, "unknown key 'speed' at top level"),
        (PATH + INIT + "[arm]\nEI = -1.0\n", "EI must be a positive finite number"),
        (PATH + INIT + "[arm]\nEI = 0.0\n", "EI must be a positive finite number"),
        (PATH + INIT + "[weights]\nC1 = 1.2\n", "C1 must be a number in \\[0, 1\\]"),
        (PATH + INIT + "[weights]\nC1 = 0.3\nC2 = 0.3\n", "\\[weights\\] C1 \\+ C2 must be 1"),
        ("[path]\nkind = 'spiral'\n" + INIT, "\\[path\\] kind must be one of"),
        ("[path]\nkind = 'circle'\ncenter = [0.3, 0.7]\n" + INIT, "radius must be given"),
        (PATH + INIT + "[[obstacles]]\nkind = 'blob'\n", "obstacles\\[0\\].kind must be"),
        (PATH + INIT + "[[obstacles]]\nkind = 'circle'\ncenter = [0, 0]\n", "needs 'radius'"),
        (PATH + INIT + "[ga]\ncrossover_fraction = 1.2\n", "\\[ga\\]"),
        (PATH + INIT + "[ga]\npopulaton = 10\n", "unknown key 'populaton' in \\[ga\\]"),
        (PATH + "[initial]\ntheta_deg = [1, 2, 3]\n", "\\[initial\\] theta_deg must be"),
        (PATH, "\\[initial\\] needs exactly one of"),
        ("x = [", "invalid TOML"),
    ],
)
def test_bad_toml_is_named(tmp_path, doc, match):
    with pytest.raises(ScenarioError, match=match):
        load_scenario(write(tmp_path, doc))


def test_missing_file_and_unknown_name(tmp_path):
    with pytest.raises(ScenarioError, match="scenario file not found"):
        load_scenario(tmp_path / "nope.toml")
    with pytest.raises(ScenarioError, match="unknown scenario 'paper-lin'"):
        load_scenario("paper-lin")


def test_schema_documents_every_table():
    assert {
        "arm",
        "path",
        "initial",
        "weights",
        "obstacles",
        "ga",
        "pattern_search",
        "planner",
    } <= set(toml.schema())


#: A valid value for every option field, different from its default where the field has more
#: than one valid value. A new option field without an entry here fails the test below.
EXAMPLES = {
    "arm": {
        "L1": 0.45,
        "L2": 0.7,
        "EI": 3.0,
        "rho": 0.6,
        "modes": 4,
        "payload_mass": 0.1,
        "payload_inertia": 0.001,
        "damping": [0.02, 0.03, 0.04, 0.05],
        "link1_mass": 0.3,
        "hub_mass": 0.2,
        "hub_inertia": [0.01, 0.002],
        "deflection": "rigid",
        "w0": "mode",
        "delta0": 0.02,
        "mode": 2,
        "link_radius": [0.01, 0.02],
    },
    "path": {
        "kind": "circle",
        "start": [0.8, 0.8],
        "end": [0.3, 0.3],
        "center": [0.3, 0.7],
        "radius": 0.15,
        "start_angle_deg": 10.0,
        "turns": 0.5,
        "clockwise": True,
        "waypoints": [[0.8, 0.5], [0.6, 0.7], [0.3, 0.6]],
        "points": 21,
        "duration": 5.0,
        "timing": "smooth",
    },
    "ga": {
        "population_size": 60,
        "generations": 40,
        "elite_count": 3,
        "crossover_fraction": 0.7,
        "crossover": "heuristic",
        "fitness_scaling": "rank",
        "selection": "stochastic_uniform",
        "mutation": "gaussian",
        "bound_policy": "reflect",
        "migration_direction": "forward",
        "migration_fraction": 0.3,
        "migration_interval": 10,
        "max_stall_generations": 30,
        "function_tolerance": 1e-5,
        "mutation_scale": 0.8,
        "mutation_shrink": 0.5,
        "heuristic_ratio": 1.5,
    },
    "pattern_search": {
        "poll_method": "GPSPositiveBasisNp1",
        "complete_poll": False,
        "poll_order": "success",
        "initial_mesh_size": 0.5,
        "mesh_expansion": 3.0,
        "mesh_contraction": 0.25,
        "mesh_tolerance": 1e-7,
        "max_mesh_size": 10.0,
        "max_iterations": 50,
        "max_function_evaluations": 500,
        "bind_tolerance": 1e-4,
    },
    "planner": {"method": "whole-path", "window": "absolute", "hybrid": False, "ps_starts": 2,
                "refinement": "fitness"},
    "dynamics": {"settle": 0.5, "dt": 1e-3, "jumps": False, "error_tolerance": 0.01},
    "inversion": {
        "max_iterations": 7,
        "tolerance": 1e-8,
        "initial_damping": 0.01,
        "damping_increase": 5.0,
        "damping_decrease": 0.5,
        "max_damping": 1e6,
    },
}


def _toml_value(v):
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return f'"{v}"'
    if isinstance(v, list):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    return repr(v)


def _loaded(sc, table):
    ga_opts, ga_params = sc.planner.ga, sc.ga_params
    return {
        "arm": lambda f: getattr(sc.arm, f, None) if hasattr(sc.arm, f) else getattr(sc, f),
        "path": lambda f: getattr(sc.path, f),
        "ga": lambda f: getattr(ga_opts, f) if hasattr(ga_opts, f) else getattr(ga_params, f),
        "pattern_search": lambda f: getattr(sc.planner.pattern_search, f),
        "planner": lambda f: getattr(sc.planner, f),
        "dynamics": lambda f: getattr(sc.dynamics, f),
        "inversion": lambda f: getattr(sc.planner.inversion, f),
    }[table]


@pytest.mark.parametrize("table", list(EXAMPLES))
def test_every_option_field_is_settable_from_toml_and_documented(tmp_path, table):
    keys = toml.schema()[table]
    missing = sorted(k.field for k in keys.values() if k.field not in EXAMPLES[table])
    assert not missing, f"[{table}] fields without an example value here: {missing}"
    undocumented = sorted(k.name for k in keys.values() if len(k.doc) < 5)
    assert not undocumented, f"[{table}] keys without documentation: {undocumented}"
    values = {k.name: EXAMPLES[table][k.field] for k in keys.values()}
    body = "\n".join(f"{name} = {_toml_value(v)}" for name, v in values.items())
    doc = (PATH if table != "path" else "") + INIT + f"[{table}]\n{body}\n"
    sc = load_scenario(write(tmp_path, doc))
    get = _loaded(sc, table)
    for key in keys.values():
        want = EXAMPLES[table][key.field]
        got = get(key.field)
        if isinstance(want, list):
            want = tuple(tuple(x) if isinstance(x, list) else x for x in want)
        assert got == want, (table, key.name, got, want)
    # The schema text lists every key of every table once.
    text = "\n".join(toml.schema_lines())
    for name in keys:
        assert f"  {name} " in text


def test_schema_default_matches_the_dataclass_default():
    keys = toml.schema()
    assert keys["ga"]["generations"].default == flexgps.ga.GAOptions().generations
    assert keys["arm"]["EI"].default == flexgps.Arm().EI
    assert keys["planner"]["hybrid"].default is True


CIRCLE = "[path]\nkind = 'circle'\ncenter = [0.3, 0.7]\nradius = 0.2\n"


@pytest.mark.parametrize(
    "doc, where",
    [
        (CIRCLE + 'clockwise = "no"\n' + INIT, "\\[path\\] clockwise"),  # bool("no") would be True
        (PATH + INIT + "[planner]\nhybrid = 1\n", "\\[planner\\] hybrid"),
        (
            PATH + INIT + '[pattern_search]\ncomplete_poll = "true"\n',
            "\\[pattern_search\\] complete_poll",
        ),
    ],
)
def test_booleans_must_be_toml_booleans(tmp_path, doc, where):
    with pytest.raises(ScenarioError, match=f"{where} must be true or false"):
        load_scenario(write(tmp_path, doc))


def test_false_switches_an_optional_ga_test_off(tmp_path):
    sc = load_scenario(write(tmp_path, PATH + INIT + "[ga]\nfunction_tolerance = false\n"))
    assert sc.ga_params.function_tolerance is None
    assert sc.planner.ga.max_stall_generations == 50  # the stall test stays on (MATLAB)
    with pytest.raises(ScenarioError, match="unknown key 'tolerance_window'"):
        load_scenario(write(tmp_path, PATH + INIT + "[ga]\ntolerance_window = 20\n"))
