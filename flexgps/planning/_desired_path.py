"""The desired tip path of a scenario: the path, its obstacles' push-out and, optionally, the
detours that keep its chords out of them (DESIGN §4, §11).
"""

from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING

from flexgps.geometry import obstacles, paths

if TYPE_CHECKING:
    from flexgps.planning.scenarios import Scenario

__all__ = ["build_path"]


def build_path(scenario: Scenario, *, points: int | None = None):
    """The desired tip path after obstacle avoidance.

    ``points`` (default: the scenario's) samples the same continuous path more finely: the
    coupled judge's fine grid (:mod:`flexgps.planning.coupled`).

    Returns ``(path, avoidance)``: a :class:`flexgps.geometry.paths.Path` and the
    :class:`flexgps.geometry.obstacles.AvoidanceResult` (None without obstacles).
    """
    spec = scenario.path
    if points is not None:
        spec = dataclasses.replace(spec, points=points)
    common = {"points": spec.points, "duration": spec.duration, "timing": spec.timing}
    if scenario.obstacles and spec.kind == "line":
        result = obstacles.avoid_obstacles(
            spec.start,
            spec.end,
            scenario.obstacles,
            intermediate=scenario.intermediate,
            max_iterations=scenario.avoidance_iterations,
            **common,
        )
        return _detour(scenario, result)
    if spec.kind == "line":
        path = paths.line(spec.start, spec.end, **common)
    elif spec.kind == "circle":
        path = paths.circle(
            spec.center,
            spec.radius,
            start_angle_deg=spec.start_angle_deg,
            turns=spec.turns,
            clockwise=spec.clockwise,
            **common,
        )
    else:
        path = paths.waypoints(spec.waypoints, **common)
    if not scenario.obstacles:
        return path, None
    result = obstacles.clear_path(
        path, scenario.obstacles, max_iterations=scenario.avoidance_iterations
    )
    return _detour(scenario, result)


def _detour(scenario: Scenario, result):
    """``(path, avoidance)`` of the push-out ``result``, its chords walked round the obstacles
    when ``scenario.detour`` (the record's path, ``moved`` and ``clearance`` then the detour's)."""
    if not scenario.detour:
        return result.path, result
    d = obstacles.follow_boundaries(
        result.path, scenario.obstacles, max_iterations=scenario.avoidance_iterations
    )
    result = result._replace(path=d.path, moved=result.moved | d.moved, clearance=d.clearance)
    return result.path, result
