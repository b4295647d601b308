"""flexgps: optimal trajectory planning for a rigid-flexible two-link manipulator.

A JAX-vectorised implementation (and extension) of "Optimal trajectory planning and obstacle
avoidance for flexible manipulators using generalized pattern search": a genetic algorithm for the
global search and a compass-poll pattern search to refine, per path point, with the flexible
link's deflection from its vibration modes.

Quick use::

    import flexgps
    plan = flexgps.plan("paper-line", seed=0)
    plan.summary["max_error_m"]

Layers (each imports only the ones above it):

- :mod:`flexgps.physics` — modal analysis, the arm, deflection models, kinematics;
- :mod:`flexgps.optim` — robot-agnostic GA and pattern search (``flexgps.ga``,
  ``flexgps.pattern_search``);
- :mod:`flexgps.geometry` — splines, paths, obstacles, the paper's avoidance;
- :mod:`flexgps.planning` — scenarios, fitness, the compiled core, plans, sweeps, evaluation;
- :mod:`flexgps.io`, :mod:`flexgps.plotting`, :mod:`flexgps.cli` — files, figures, commands.

The names below load on first use (PEP 562), so ``flexgps.cli`` starts, and can turn a Ctrl-C
into one line, before JAX is imported.
"""

from __future__ import annotations

import importlib

__version__ = "0.1.0"

#: Public name -> the module that defines it.
_EXPORTS = {
    "Arm": "flexgps.physics",
    "Chain": "flexgps.physics",
    "Link": "flexgps.physics",
    "Circle": "flexgps.geometry.obstacles",
    "ObstacleError": "flexgps.geometry.obstacles",
    "Polygon": "flexgps.geometry.obstacles",
    "Triangle": "flexgps.geometry.obstacles",
    "ga": "flexgps.optim",
    "pattern_search": "flexgps.optim",
    "DynamicsOptions": "flexgps.planning",
    "PathSpec": "flexgps.planning",
    "Plan": "flexgps.planning",
    "PlanWarning": "flexgps.planning",
    "PlannerOptions": "flexgps.planning",
    "Scenario": "flexgps.planning",
    "ScenarioError": "flexgps.planning",
    "SweepResult": "flexgps.planning",
    "load_scenario": "flexgps.planning",
    "plan": "flexgps.planning",
    "sweep": "flexgps.planning",
    "simulate": "flexgps.planning",
    "Simulation": "flexgps.physics",
    "animate": "flexgps.plotting",
    "explore": "flexgps.plotting",
}
_SUBPACKAGES = ("physics", "optim", "geometry", "planning", "io", "plotting", "cli")

__all__ = sorted(_EXPORTS)


def __getattr__(name: str):
    if name in _EXPORTS:
        value = getattr(importlib.import_module(_EXPORTS[name]), name)
    elif name in _SUBPACKAGES:
        value = importlib.import_module(f"flexgps.{name}")
    else:
        raise AttributeError(f"module 'flexgps' has no attribute {name!r}")
    globals()[name] = value  # later look-ups skip __getattr__
    return value


def __dir__() -> list[str]:
    return sorted([*globals(), *_EXPORTS, *_SUBPACKAGES])
