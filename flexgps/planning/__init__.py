"""Planning: scenarios, the fitness, the compiled GA + pattern-search core, plans and sweeps.

Data flows one way: scenario → :mod:`.problem` (checked arrays) → the compiled core
(:func:`plan_arrays`) → :mod:`.evaluate` (oracle, clearances) → :class:`Plan` / sweep results.
"""

from flexgps.planning import (
    builtins,
    comparison,
    coupled,
    evaluate,
    fitness,
    inversion,
    problem,
    records,
    scenarios,
    shaping,
    toml,
)
from flexgps.planning._core import PointTrace, plan_arrays
from flexgps.planning._plan import Plan, PlanWarning, plan
from flexgps.planning._sweep import SweepResult, sweep
from flexgps.planning.builtins import BUILTIN
from flexgps.planning.comparison import Comparison, MethodResult, compare
from flexgps.planning.options import DynamicsOptions, PlannerOptions
from flexgps.planning.problem import Problem
from flexgps.planning.scenarios import (
    PathSpec,
    Scenario,
    ScenarioError,
    apply_overrides,
    build_path,
)
from flexgps.planning.simulation import sampled_model_error, simulate, simulation_columns
from flexgps.planning.toml import load_scenario

__all__ = [
    "BUILTIN",
    "Comparison",
    "DynamicsOptions",
    "MethodResult",
    "PathSpec",
    "Plan",
    "PlanWarning",
    "PlannerOptions",
    "PointTrace",
    "Problem",
    "Scenario",
    "ScenarioError",
    "SweepResult",
    "apply_overrides",
    "build_path",
    "builtins",
    "compare",
    "comparison",
    "coupled",
    "evaluate",
    "fitness",
    "inversion",
    "load_scenario",
    "plan",
    "plan_arrays",
    "problem",
    "records",
    "sampled_model_error",
    "scenarios",
    "shaping",
    "simulate",
    "simulation_columns",
    "sweep",
    "toml",
]
