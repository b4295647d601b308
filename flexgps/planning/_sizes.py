"""Bounds on a scenario's sizes, from the memory its arrays need: refused before anything compiles.

Re-exported by :mod:`flexgps.planning.scenarios`, whose :class:`~flexgps.planning.scenarios.
Scenario` runs both checks when it is made. The arm sets two of the sizes: its number of links n
(the genes of a point) and its modes (the coupled judge's step).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from flexgps import _checks as checks
from flexgps.optim import ga
from flexgps.physics.chain import Chain
from flexgps.planning._errors import ScenarioError

if TYPE_CHECKING:
    from flexgps.physics.arm import Arm
    from flexgps.planning.options import DynamicsOptions, PlannerOptions
    from flexgps.planning.scenarios import PathSpec

__all__ = [
    "MAX_HISTORY_VALUES",
    "MAX_POLL_VALUES",
    "MAX_SIMULATION_STEPS",
    "check_simulation_size",
    "check_sizes",
]

#: Bounds on the planner's sizes, from the memory its arrays need (float64, 8 bytes a value):
#: - history: the GA's best and mean per generation at every point, ``points × generations``
#:   values each (the paper: 51 × 200 = 10 200), at most :data:`MAX_HISTORY_VALUES`;
#: - population: ``population_size × genes`` values per generation, genes = n (sequential) or
#:   n·points (whole-path) for an arm of n links (the paper's: n = 2), at most
#:   ``ga.MAX_POPULATION_VALUES`` (1e7: 80 MB a copy);
#: - whole-path poll: the pattern search polls 2·genes trial points of genes values at once,
#:   ``2 × genes × genes`` values, at most :data:`MAX_POLL_VALUES`.
#: Checked when a :class:`Scenario` is made, so before anything compiles.
MAX_HISTORY_VALUES = 10**8  # 2 histories × 800 MB
MAX_POLL_VALUES = 10**8  # 800 MB

#: Bound on the coupled judge's grid: RK4 steps of (duration + settle). Each step keeps ~20
#: values of the simulation and 164 of the whole-arm clearance (82 stations × 2), about
#: 1.5 kB; 2e5 steps (400 s at the paper's 2 ms) are 300 MB.
MAX_SIMULATION_STEPS = 200_000


def _mode_step(arm: Arm | Chain) -> float:
    """The largest RK4 step of ω_max·dt = 0.5 (s) over the arm's modes: the two-link arm's
    link 2, or every flexible link of a chain (inf for a chain without one)."""
    from flexgps.physics.dynamics import step_size  # the modal solve: only when it is needed

    if isinstance(arm, Chain):
        return min((step_size(arm.links[i].beam()) for i in arm.flexible), default=math.inf)
    return step_size(arm)


def check_simulation_size(arm: Arm | Chain, path: PathSpec, dynamics: DynamicsOptions) -> int:
    """The judge's step count, refused (one line) above :data:`MAX_SIMULATION_STEPS`.

    The step is ``[dynamics] dt`` or ω_max·dt = 0.5 over the modes of every flexible link
    (:func:`flexgps.physics.dynamics.step_size`), and never more than the path's sample step
    (the only bound for a chain of rigid links).
    """
    try:
        with np.errstate(all="ignore"):
            dt = dynamics.dt if dynamics.dt is not None else _mode_step(arm)
            dt = min(dt, path.duration / (path.points - 1))
            steps = math.ceil(path.duration / dt) + math.ceil(dynamics.settle / dt)
    except (ArithmeticError, ValueError):
        return 0  # an arm whose modes cannot be computed is refused where they are needed
    if not steps <= MAX_SIMULATION_STEPS:
        if dynamics.dt is not None:
            source = "[dynamics] dt"
        elif not isinstance(arm, Chain):
            source = "ω_max·dt = 0.5 of the arm"
        elif arm.flexible:
            source = "ω_max·dt = 0.5 of the chain's flexible links"
        else:
            source = "the path's sample step (the chain has no flexible link)"
        raise ScenarioError(
            f"the coupled judge would need {steps:.3g} RK4 steps ((duration {path.duration:g} s "
            f"+ settle {dynamics.settle:g} s) / dt {dt:.3g} s from {source}), more than "
            f"{MAX_SIMULATION_STEPS:.0e}: shorten the path's duration or the settle, or use "
            "fewer modes"
        )
    return steps


def check_sizes(path: PathSpec, planner: PlannerOptions, links: int = 2) -> None:
    """Refuse sizes whose arrays cannot fit in memory (see :data:`MAX_HISTORY_VALUES`).

    ``links`` is the arm's number of links (and joints) n: n genes a point (sequential),
    n·points (whole-path).
    """
    n, g = path.points, planner.ga
    checks.size_bound(
        {"points": n, "generations": g.generations}, MAX_HISTORY_VALUES, "GA history values"
    )
    whole = planner.method == "whole-path"
    genes = links * n if whole else links
    checks.size_bound(
        {"population_size": g.population_total, "genes": genes},
        ga.MAX_POPULATION_VALUES,
        "population values per generation",
        hint=f"genes = {f'{links} × points' if whole else links} ({planner.method})",
    )
    if whole and planner.hybrid:
        checks.size_bound(
            [("2", 2), ("genes", genes), ("genes", genes)],
            MAX_POLL_VALUES,
            "pattern-search poll values",
            hint=f"genes = {links} × points (whole-path)",
        )
