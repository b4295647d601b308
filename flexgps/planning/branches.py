"""The elbow branch that keeps the two-link arm's body clear (issue 13 item 2, DESIGN §11).

At every path point the two-link arm reaches the target in exactly two configurations, the
elbow branches of the analytic IK (:func:`flexgps.physics.kinematics.inverse_kinematics`). The
paper keeps only the tip out of obstacles; with ``Scenario.body = "branch"`` the planner also
keeps the *body* clear at the samples by choosing the branch: the host measures both branches'
exact body clearance at every sample before planning (:func:`branch_clearance`, link 1 as its
segment, link 2 as its deflected curve, the exact shapes), and the compiled planner is told the
branch each point must take (:func:`required_branches`).

How it enters the GA and the pattern search: a *feasibility rule* on one number per point, not a
penalty on the geometry. At a point where only one branch is clear, an individual on the other
branch scores :data:`PENALTY` above any feasible one (``C1·Ee + C2·Dj`` is at most ~25 inside
the ±π window), so the GA's selection, the pattern search's polls and the elites' choice all
rank every infeasible configuration behind every feasible one: the first of Deb's feasibility
rules, which MATLAB's ``ga`` applies to nonlinear constraints with its "penalty" algorithm (the
violation is not graded: it is a branch, not a depth). Because the IK is exact, this costs
one comparison per evaluation: the previous session measured exact segment distances in the
GA's fitness at 10–100× the plan's time. When one branch is clear at every point it is
required at every point, so the arm never flips its elbow mid-path (a flip between two samples
sweeps the whole arm through the straight configuration); otherwise the clear branch is
required where only one is clear, and the plan reports the flips. Where neither branch is
clear, no plan with the tip on the path keeps the body clear at that point: :func:`check`
raises, naming the point, its instant and each branch's deepest obstacle.

Between the samples the arm follows the time law; the coupled judge measures that on its fine
grid and the plan says so in one line if the body enters an obstacle there.
"""

from __future__ import annotations

import numpy as np

from flexgps.geometry.obstacles import ObstacleError
from flexgps.physics import kinematics
from flexgps.planning import evaluate, fitness

__all__ = ["ANY", "CLEAR_TOLERANCE", "PENALTY", "branch_clearance", "check", "required_branches"]

#: ``required_branches`` value of a point where either branch may be taken.
ANY = -1

#: Signed distance (m) above which a branch counts as clear: the tip lies on the pushed-out
#: boundary (signed distance 0 to rounding, measured ≥ −1e-16 m), and the IK and link-2
#: polyline carry ~1e-15 m of rounding; 1 µm is the README's tolerance for a tip on a boundary.
CLEAR_TOLERANCE = 1e-6

#: Added to the GA's and the pattern search's objective of a configuration on a forbidden
#: branch (:func:`flexgps.planning.fitness.branch_penalty`).
PENALTY = fitness.BRANCH_PENALTY


def branch_clearance(prep) -> np.ndarray | None:
    """Exact signed distance (m) of each branch's body to each obstacle at each sample.

    Args:
      prep: a :class:`flexgps.planning.problem.Prepared` (path, deflection at the samples).

    Returns:
      ``(n, 2 branches, M obstacles, 2 links)``, m (branch 0 elbow-down, 1 elbow-up, as
      :data:`flexgps.physics.kinematics.BRANCH_NAMES`); None without obstacles.
    """
    if not prep.scenario.obstacles:
        return None
    arm = prep.scenario.arm
    ik = kinematics.solve_ik(prep.targets, prep.w_tips, arm.L1, arm.L2)
    theta = np.asarray(ik.theta, dtype=float)  # (n, 2, 2)
    return np.stack(
        [evaluate.body_clearance(prep, theta[:, b]) for b in range(2)], axis=1
    )


def required_branches(clearance: np.ndarray | None, n: int) -> np.ndarray:
    """The branch each of ``n`` points must take, (n,) int: 0, 1 or :data:`ANY`.

    One branch clear at every point: that branch everywhere. Otherwise, per point, the only
    clear branch where there is one, :data:`ANY` where both are (or neither: :func:`check`
    refuses those). ``clearance`` is :func:`branch_clearance`'s (None: every point ANY).
    """
    if clearance is None:
        return np.full((n,), ANY, np.int32)
    clear = clearance.min(axis=(2, 3)) >= -CLEAR_TOLERANCE  # (n, 2)
    for b in range(2):
        if clear[:, b].all() and not clear[:, 1 - b].all():
            return np.full((n,), b, np.int32)
    out = np.full((n,), ANY, np.int32)
    only = clear[:, 0] != clear[:, 1]
    out[only] = np.where(clear[only, 0], 0, 1)
    return out


def check(prep, clearance: np.ndarray | None) -> None:
    """Raise :class:`~flexgps.geometry.obstacles.ObstacleError` at the first point where
    neither branch keeps the body clear: its index, instant, target and, per branch, the
    deepest obstacle and link."""
    if clearance is None:
        return
    worst = clearance.min(axis=(2, 3))  # (n, 2)
    blocked = np.flatnonzero((worst < -CLEAR_TOLERANCE).all(axis=1))
    if blocked.size == 0:
        return
    k = int(blocked[0])
    obstacles = prep.scenario.obstacles
    parts = []
    for b, name in enumerate(kinematics.BRANCH_NAMES):
        j, link = np.unravel_index(np.argmin(clearance[k, b]), clearance[k, b].shape)
        parts.append(
            f"{name}: link {link + 1} {-clearance[k, b, j, link] * 1e3:.3g} mm inside obstacle "
            f"{j} ({type(obstacles[j]).__name__})"
        )
    x, y = prep.targets[k]
    nearest = int(np.argmin(clearance[k].min(axis=(0, 2))))  # the deepest over both branches
    raise ObstacleError(
        f"{prep.scenario.name}: no elbow branch keeps the arm clear at path point {k} "
        f"(t = {prep.t[k]:g} s, tip at ({x:.4g}, {y:.4g}) m): {'; '.join(parts)}"
        f"{f' (and at {blocked.size - 1} more point(s))' if blocked.size > 1 else ''}; "
        "move the path or the obstacle, or plan with [avoidance] body = \"report\"",
        index=k,
        xy=prep.targets[k].copy(),
        obstacle_index=nearest,
        obstacle=obstacles[nearest],
    )
