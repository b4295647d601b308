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

Between the samples the arm follows the time law, the not-a-knot cubic spline through the
joint samples that the coupled judge drives (:mod:`flexgps.physics._timelaw`). A branch can be
clear at every sample and still sweep a link through an obstacle in between (a thin pole that
link 1 passes between two samples). :func:`between_clearance` measures each branch's body along
that law, at instants close enough that no point of the arm moves more than
:data:`SWEEP_STEP` between two of them, and a branch that is clear at the samples and between
them is preferred to one that is clear at the samples only (:func:`required_branches`). The
coupled judge then measures the real motion on its fine grid and the plan says so in one line
if the body enters an obstacle there.
"""

from __future__ import annotations

import numpy as np

from flexgps.geometry.obstacles import ObstacleError
from flexgps.physics import _timelaw, kinematics
from flexgps.planning import evaluate, fitness

__all__ = [
    "ANY",
    "CLEAR_TOLERANCE",
    "PENALTY",
    "SWEEP_STEP",
    "between_clearance",
    "blocked_points",
    "branch_clearance",
    "check",
    "depths",
    "required_branches",
]

#: ``required_branches`` value of a point where either branch may be taken.
ANY = -1

#: Signed distance (m) above which a branch counts as clear: the tip lies on the pushed-out
#: boundary (signed distance 0 to rounding, measured ≥ −1e-16 m), and the IK and link-2
#: polyline carry ~1e-15 m of rounding; 1 µm is the README's tolerance for a tip on a boundary.
CLEAR_TOLERANCE = 1e-6

#: Added to the GA's and the pattern search's objective of a configuration on a forbidden
#: branch (:func:`flexgps.planning.fitness.branch_penalty`).
PENALTY = fitness.BRANCH_PENALTY


#: Most an arm point moves between two instants at which :func:`between_clearance` measures a
#: branch, m. The bound of a point's motion over a joint step Δθ is L1·|Δθ1| + L2·(|Δθ1| + |Δθ2|);
#: the instants are spaced evenly in time by the largest step of the path. 2 mm is the scale of
#: the tip's tracking tolerances here (the coupled error of the fast cases is 0.1–3 mm).
SWEEP_STEP = 2e-3

#: Most instants inside one interval [t_k, t_{k+1}] (a path whose joints jump by more than
#: 64 · SWEEP_STEP / reach between samples is measured more coarsely).
MAX_SUBSTEPS = 64


def _branch_angles(prep) -> np.ndarray:
    """(n, 2 branches, 2) rad: the exact IK of every sample, each branch unwrapped in time."""
    arm = prep.scenario.arm
    ik = kinematics.solve_ik(prep.targets, prep.w_tips, arm.L1, arm.L2)
    return np.unwrap(np.asarray(ik.theta, dtype=float), axis=0)


def between_clearance(prep) -> np.ndarray | None:
    """Each branch's smallest body clearance (m) inside each interval of the time law.

    For each elbow branch b the joint samples are its exact IK at every path point (unwrapped),
    joined by the time law's not-a-knot cubic spline (:mod:`flexgps.physics._timelaw`, the
    coupled judge's); the body (:func:`flexgps.planning.evaluate.body_clearance`: link 1 its
    segment, link 2 its polyline under the planner's deflection model at that instant, the
    exact shapes) is measured at the m − 1 interior instants t_k + j·h_k/m, j = 1 … m − 1, m
    chosen so that no point moves more than :data:`SWEEP_STEP` between two of them (at most
    :data:`MAX_SUBSTEPS`).

    Returns:
      ``(n − 1, 2 branches, M obstacles, 2 links)`` m, the minimum over each interval's interior
      instants (+inf for an interval of m = 1); None without obstacles.
    """
    if not prep.scenario.obstacles:
        return None
    arm = prep.scenario.arm
    theta = _branch_angles(prep)
    t = np.asarray(prep.t, dtype=float)
    step = np.abs(np.diff(theta, axis=0))  # (n − 1, 2 branches, 2 joints)
    move = arm.L1 * step[..., 0] + arm.L2 * (step[..., 0] + step[..., 1])
    m = int(np.clip(np.ceil(np.max(move) / SWEEP_STEP), 1, MAX_SUBSTEPS))
    n, obstacles = t.shape[0], len(prep.scenario.obstacles)
    if m == 1:
        return np.full((n - 1, 2, obstacles, 2), np.inf)
    frac = np.arange(1, m) / m  # (m − 1,)
    s = t[:-1, None] + frac[None, :] * np.diff(t)[:, None]  # (n − 1, m − 1)
    moments = np.einsum("ij,jbd->ibd", _timelaw.not_a_knot_matrix(t), theta)  # (n, 2, 2)
    out = []
    for b in range(2):
        y, mo = theta[:, b], moments[:, b]  # (n, 2)
        value, _, _ = _timelaw.piece(
            y[:-1, None], y[1:, None], mo[:-1, None], mo[1:, None],
            t[:-1, None, None], t[1:, None, None], s[..., None],
        )  # (n − 1, m − 1, 2)
        body = evaluate.body_clearance(prep, value.reshape(-1, 2), t=s.reshape(-1))
        out.append(body.reshape(n - 1, m - 1, obstacles, 2).min(axis=1))
    return np.stack(out, axis=1)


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
    theta = _branch_angles(prep)  # (n, 2, 2)
    return np.stack(
        [evaluate.body_clearance(prep, theta[:, b]) for b in range(2)], axis=1
    )


def required_branches(clearance: np.ndarray | None, n: int,
                      between: np.ndarray | None = None) -> np.ndarray:
    """The branch each of ``n`` points must take, (n,) int: 0, 1 or :data:`ANY`.

    One branch clear at every point and between them (``between``, :func:`between_clearance`'s,
    when given) while the other is not: that branch everywhere. Else one branch clear at every
    point: that branch everywhere. Otherwise, per point, the only clear branch where there is
    one, :data:`ANY` where both are (or neither: :func:`check` refuses those). ``clearance`` is
    :func:`branch_clearance`'s (None: every point ANY).
    """
    if clearance is None:
        return np.full((n,), ANY, np.int32)
    clear = clearance.min(axis=(2, 3)) >= -CLEAR_TOLERANCE  # (n, 2)
    if between is not None:
        swept = clear.all(axis=0) & (between.min(axis=(0, 2, 3)) >= -CLEAR_TOLERANCE)  # (2,)
        if swept[0] != swept[1]:
            return np.full((n,), 0 if swept[0] else 1, np.int32)
    for b in range(2):
        if clear[:, b].all() and not clear[:, 1 - b].all():
            return np.full((n,), b, np.int32)
    out = np.full((n,), ANY, np.int32)
    only = clear[:, 0] != clear[:, 1]
    out[only] = np.where(clear[only, 0], 0, 1)
    return out


def depths(prep, clearance: np.ndarray, k: int) -> str:
    """Per branch at point ``k``, its deepest obstacle and link: 'elbow-down: link 2 15.7 mm
    inside obstacle 0 (Circle); elbow-up: …' (``clearance`` as :func:`branch_clearance`'s)."""
    parts = []
    for b, name in enumerate(kinematics.BRANCH_NAMES):
        j, link = np.unravel_index(np.argmin(clearance[k, b]), clearance[k, b].shape)
        parts.append(
            f"{name}: link {link + 1} {-clearance[k, b, j, link] * 1e3:.3g} mm inside obstacle "
            f"{j} ({type(prep.scenario.obstacles[j]).__name__})"
        )
    return "; ".join(parts)


def blocked_points(clearance: np.ndarray | None) -> np.ndarray:
    """Indices of the points where neither branch is clear (deeper than CLEAR_TOLERANCE in
    some obstacle), ``clearance`` as :func:`branch_clearance`'s (None: none)."""
    if clearance is None:
        return np.zeros((0,), np.int64)
    return np.flatnonzero((clearance.min(axis=(2, 3)) < -CLEAR_TOLERANCE).all(axis=1))


def check(prep, clearance: np.ndarray | None, *, tried: str = "") -> None:
    """Raise :class:`~flexgps.geometry.obstacles.ObstacleError` at the first point where
    neither branch keeps the body clear: its index, instant, target and, per branch, the
    deepest obstacle and link; ``tried``, a clause on what else was tried (the far-side rule,
    :mod:`flexgps.planning.far_side`), goes before the advice."""
    blocked = blocked_points(clearance)
    if blocked.size == 0:
        return
    k = int(blocked[0])
    obstacles = prep.scenario.obstacles
    x, y = prep.targets[k]
    nearest = int(np.argmin(clearance[k].min(axis=(0, 2))))  # the deepest over both branches
    raise ObstacleError(
        f"{prep.scenario.name}: no elbow branch keeps the arm clear at path point {k} "
        f"(t = {prep.t[k]:g} s, tip at ({x:.4g}, {y:.4g}) m): {depths(prep, clearance, k)}"
        f"{f' (and at {blocked.size - 1} more point(s))' if blocked.size > 1 else ''}; "
        f"{f'{tried}; ' if tried else ''}"
        "move the path or the obstacle, or plan with [avoidance] body = \"report\"",
        index=k,
        xy=prep.targets[k].copy(),
        obstacle_index=nearest,
        obstacle=obstacles[nearest],
    )
