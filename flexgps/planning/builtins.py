"""The built-in scenarios: the paper's four cases (DESIGN §5) and the fast ones (issue 11).

``paper-line``, ``paper-circle``, ``paper-obstacle-1``, ``paper-obstacle-2`` are the paper's, with
its planner settings; ``fast-line``, ``fast-circle``, ``fast-obstacle`` move the paper's arm along
the same paths fast enough that the link's bending matters, and plan under the coupled model.
"""

from __future__ import annotations

import math

from flexgps.geometry import obstacles
from flexgps.optim import ga
from flexgps.planning.options import DynamicsOptions, PlannerOptions
from flexgps.planning.scenarios import PathSpec, Scenario

#: The paper's planner: "The termination criterion applied here is the number of generation"
#: (§4), so its scenarios run all 200 generations (MATLAB's stall and tolerance tests off).
PAPER_PLANNER = PlannerOptions(ga=ga.GAOptions(max_stall_generations=None))


def _paper(name, path, theta0_deg, obstacle_list=(), description=""):
    return Scenario(
        name=name,
        path=path,
        theta0=tuple(math.radians(a) for a in theta0_deg),
        obstacles=tuple(obstacle_list),
        planner=PAPER_PLANNER,
        description=description,
    )


def _builtins() -> dict[str, Scenario]:
    return {
        "paper-line": _paper(
            "paper-line",
            PathSpec(kind="line", start=(0.8, 0.8), end=(0.3, 0.3)),
            (60.0, 90.0),
            description="Paper §5, Figs. 2–4: straight line (0.8, 0.8) → (0.3, 0.3) m in 10 s.",
        ),
        "paper-circle": _paper(
            "paper-circle",
            PathSpec(kind="circle", center=(0.3, 0.7), radius=0.2),
            (60.0, -90.0),
            description="Paper §5, Figs. 5–7: circle centre (0.3, 0.7) m, radius 0.2 m, one turn.",
        ),
        "paper-obstacle-1": _paper(
            "paper-obstacle-1",
            PathSpec(kind="line", start=(0.7, 0.7), end=(0.3, 0.3)),
            (60.0, -90.0),
            [obstacles.Circle(center=(0.5, 0.4), radius=0.1)],
            description="Paper §6, Figs. 10–12: (0.7, 0.7) → (0.3, 0.3) m around a circle.",
        ),
        "paper-obstacle-2": _paper(
            "paper-obstacle-2",
            PathSpec(kind="line", start=(0.7, 0.7), end=(0.3, 0.3)),
            (60.0, -90.0),
            [
                obstacles.Circle(center=(0.6, 0.5), radius=0.08),
                obstacles.Triangle(vertices=((0.3, 0.3), (0.4, 0.2), (0.4, 0.4))),
            ],
            description="Paper §6, Figs. 13–15: around a circle and a triangle (goal on a vertex).",
        ),
    }


#: The fast cases (issue 11): the paper's arm and paths, rest-to-rest smooth timing, durations
#: chosen so the rigid plan's coupled tip error is at least 5 mm (measured, seed 0: fast-line
#: 2 s → 6.1 mm, fast-circle 5 s → 7.5 mm, fast-obstacle 3 s → 42 mm), planned with the coupled
#: model, tracking first (C1 = 0.9), 1 s of settle.
FAST_DYNAMICS = DynamicsOptions(settle=1.0)


def _fast(name, path, theta0_deg, obstacle_list=(), description=""):
    return Scenario(
        name=name,
        path=path,
        theta0=tuple(math.radians(a) for a in theta0_deg),
        obstacles=tuple(obstacle_list),
        c1=0.9,
        deflection="coupled",
        planner=PAPER_PLANNER,
        dynamics=FAST_DYNAMICS,
        description=description,
    )


def _fast_builtins() -> dict[str, Scenario]:
    line = dict(start=(0.8, 0.8), end=(0.3, 0.3))
    return {
        "fast-line": _fast(
            "fast-line",
            PathSpec(kind="line", **line, points=41, duration=2.0, timing="smooth"),
            (60.0, 90.0),
            description="The paper's line in 2 s, rest to rest, planned under the coupled model.",
        ),
        "fast-circle": _fast(
            "fast-circle",
            PathSpec(
                kind="circle",
                center=(0.3, 0.7),
                radius=0.2,
                points=51,
                duration=5.0,
                timing="smooth",
            ),
            (60.0, -90.0),
            description="The paper's circle in 5 s, rest to rest, planned under the coupled model.",
        ),
        "fast-obstacle": _fast(
            "fast-obstacle",
            PathSpec(
                kind="line",
                start=(0.7, 0.7),
                end=(0.3, 0.3),
                points=41,
                duration=3.0,
                timing="smooth",
            ),
            (60.0, -90.0),
            [obstacles.Circle(center=(0.5, 0.4), radius=0.1)],
            description="paper-obstacle-1 in 3 s, rest to rest, planned under the coupled model.",
        ),
    }


BUILTIN = {**_builtins(), **_fast_builtins()}


def builtin_names() -> tuple[str, ...]:
    """Names of the built-in scenarios."""
    return tuple(BUILTIN)


__all__ = ["BUILTIN", "FAST_DYNAMICS", "PAPER_PLANNER", "builtin_names"]
