"""The far-side rule of the body's clearance (issue 13 item 3, DESIGN §11).

The push-out moves a path point radially out of an obstacle and the detour walks the run of
points round it on the side where most of them lie
(:func:`flexgps.geometry.obstacles.follow_boundaries`). Neither looks at the arm: when that side
is the obstacle's far side as seen from the base, the tip sits behind the obstacle and link 2
must reach across it, on both elbow branches. With ``Scenario.body = "branch"``, where
:func:`flexgps.planning.branches.check` would refuse at a point that a detour or the push-out
of some obstacle placed, :func:`resolve` builds the path again with that obstacle (its
cluster's obstacles) walked round on the other side (:func:`build_path`'s ``sides``; with
``detour = false`` that obstacle alone is detoured, the others keep the push-out), measures both
branches again and keeps the new path if every point then has a clear branch. The plan says so
in one line, a note (``Prepared.notes``, ``Plan.notes``): the plan is good, on a path the user
did not draw. If the other side cannot be routed, cannot be reached or
leaves a point with no clear branch, the original refusal is raised with a clause saying what
the other side gave. A path that :func:`~flexgps.planning.branches.check` passes is never
rebuilt: only plans refused before can change.
"""

from __future__ import annotations

import warnings

import numpy as np

from flexgps.geometry import obstacles
from flexgps.physics import kinematics
from flexgps.planning import branches
from flexgps.planning._desired_path import build_path

__all__ = ["resolve"]

_OTHER = {"left": "right", "right": "left"}


def resolve(prep, clearance, detours):
    """``(prep, clearance)``: ``prep`` unchanged where a branch is clear at every point, else the
    path round the other side of the first blocked point's obstacle (module doc).

    Args:
      prep: a :class:`flexgps.planning.problem.Prepared` of a ``body = "branch"`` scenario.
      clearance: :func:`flexgps.planning.branches.branch_clearance` of ``prep``,
        (n, 2, M, 2) m, or None (no obstacles).
      detours: the path's detours, :attr:`flexgps.geometry.obstacles.DetourResult.detours`
        (``[]`` without one).

    Returns:
      The :class:`~flexgps.planning.problem.Prepared` to plan (on the other side: new
      ``targets`` (n, 2) m and ``avoidance``, ``sides`` the ``(obstacle, side)`` pairs forced,
      one more line in ``notes``) and its branch clearance.

    Raises:
      ObstacleError: :func:`~flexgps.planning.branches.check`'s refusal where no obstacle's run
        holds the blocked point or the other side fails too (then with a clause saying how).
    """
    blocked = branches.blocked_points(clearance)
    if blocked.size == 0:
        return prep, clearance
    k = int(blocked[0])
    run = _run(prep, k, detours)
    if run is None:
        branches.check(prep, clearance)  # raises: no obstacle placed this point
    members, side, how = run
    other = _OTHER[side]
    s = prep.scenario
    names = ", ".join(f"{j} ({type(s.obstacles[j]).__name__})" for j in members)
    tried = f"the other side was tried, round obstacle {names} on the path's {other},"
    sides = tuple((j, other) for j in members)
    try:
        with warnings.catch_warnings():  # the first build already issued them
            warnings.simplefilter("ignore", obstacles.EndpointInsideWarning)
            path, avoidance = build_path(s, sides=sides)
        kinematics.solve_ik(path.xy, prep.w_tips, s.arm.L1, s.arm.L2)  # raises if unreachable
    except ValueError as err:  # ObstacleError is a ValueError
        branches.check(prep, clearance, tried=f"{tried} and failed: {str(err).split('; ')[0]}")
        raise  # not reached: check raises, point k is blocked
    new = prep._replace(targets=np.asarray(path.xy, float), avoidance=avoidance, sides=sides)
    again = branches.branch_clearance(new)
    still = branches.blocked_points(again)
    if still.size:
        k2 = int(still[0])
        again_at = f"path point {k2} (t = {new.t[k2]:g} s) is blocked too"
        tried = f"{tried} and {again_at} ({branches.depths(new, again, k2)})"
        branches.check(prep, clearance, tried=tried)
    line = (
        f"the path goes round obstacle {names} on its {other}, not on the {side} where the {how} "
        f"put it: there no elbow branch kept the arm clear at path point {k} (t = "
        f"{prep.t[k]:g} s; {branches.depths(prep, clearance, k)}) ([avoidance] body = "
        '"branch")'
    )
    return new._replace(notes=(*prep.notes, line)), again


def _run(prep, k: int, detours):
    """``(members, side, how)`` of the run that placed point ``k``: the last detour holding it,
    else the push-out's run of the obstacle that moved it; None if neither did."""
    for members, first, last, side in reversed(detours):
        if first <= k <= last:
            return tuple(members), side, "detour"
    avoid = prep.avoidance
    j = -1 if avoid is None else int(avoid.moved_by[k])
    if j < 0:
        return None
    lo, hi = k, k  # the maximal run of points that obstacle j pushed out, with k
    while avoid.moved_by[lo - 1] == j:
        lo -= 1
    while avoid.moved_by[hi + 1] == j:
        hi += 1
    side = obstacles.run_side(prep.scenario.obstacles[j], prep.targets[lo - 1 : hi + 2])
    return (j,), side, "push-out"
