"""The desired tip path of a scenario: the path, its obstacles' push-out and, optionally, the
detours that keep its chords out of them (DESIGN §4, §11).
"""

from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING

from flexgps.geometry import obstacles, paths

if TYPE_CHECKING:
    from flexgps.planning.scenarios import Scenario

__all__ = ["build_path", "build_path_detours"]


def build_path(scenario: Scenario, *, points: int | None = None, sides=None):
    """The desired tip path after obstacle avoidance.

    ``points`` (default: the scenario's) samples the same continuous path more finely: the
    coupled judge's fine grid (:mod:`flexgps.planning.coupled`). ``sides`` (a mapping of
    obstacle index to ``"left"``/``"right"``, or the pairs of ``Prepared.sides``; default none)
    forces the detour round those obstacles onto that side of the path
    (:func:`flexgps.geometry.obstacles.follow_boundaries`; the body's far-side rule,
    :mod:`flexgps.planning.far_side`); without ``scenario.detour`` only those obstacles are
    walked round, the others keep the push-out.

    Returns ``(path, avoidance)``: a :class:`flexgps.geometry.paths.Path` and the
    :class:`flexgps.geometry.obstacles.AvoidanceResult` (None without obstacles).
    """
    path, avoidance, _ = build_path_detours(scenario, points=points, sides=sides)
    return path, avoidance


def build_path_detours(scenario: Scenario, *, points: int | None = None, sides=None):
    """As :func:`build_path`, and its detours: ``(path, avoidance, detours)``, ``detours`` the
    list of :attr:`flexgps.geometry.obstacles.DetourResult.detours` (``[]`` without a detour)."""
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
        return _detour(scenario, result, sides)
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
        return path, None, []
    result = obstacles.clear_path(
        path, scenario.obstacles, max_iterations=scenario.avoidance_iterations
    )
    return _detour(scenario, result, sides)


def _detour(scenario: Scenario, result, sides):
    """``(path, avoidance, detours)`` of the push-out ``result``, its chords walked round the
    obstacles when ``scenario.detour`` or ``sides`` (the record's path, ``moved`` and
    ``clearance`` then the detour's)."""
    sides = dict(sides or {})
    if not scenario.detour and not sides:
        return result.path, result, []
    d = obstacles.follow_boundaries(
        result.path,
        scenario.obstacles,
        max_iterations=scenario.avoidance_iterations,
        sides=sides or None,
        sides_only=not scenario.detour,  # the paper's push-out elsewhere
    )
    result = result._replace(path=d.path, moved=result.moved | d.moved, clearance=d.clearance)
    return result.path, result, d.detours
