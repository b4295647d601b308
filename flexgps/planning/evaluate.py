"""Judging a plan on the host: the exact IK oracle's gap, obstacle clearances, collisions.

Every function takes final joint angles and the prepared problem and returns numpy arrays; the
heavy parts are jitted once (as one program each instead of dozens of eager dispatches).
"""

from __future__ import annotations

import dataclasses
import functools

import jax
import jax.numpy as jnp
import numpy as np

from flexgps import geometry
from flexgps.geometry import obstacles
from flexgps.physics import deflection, kinematics
from flexgps.planning.scenarios import link_radii

#: An arm point deeper than this inside an obstacle itself counts as a collision (1 µm: the tip may
#: sit on a pushed-out boundary point up to the tracking error, ~1e-6 m, inside).
ARM_TOL = 1e-6


def obstacle_margins(scenario) -> np.ndarray:
    """(M,) each obstacle's safety ``margin`` in m, in the scenario's order.

    Clearances are signed distances to the obstacles *inflated* by their margins: the planner
    keeps its plans out of the inflated shapes. A *collision* (a contact) is a touch of the
    obstacle itself: a clearance below −margin (−ARM_TOL more), i.e. the margin used up
    (issue 13: "the fine-grid tip clearance … must be ≥ −margin"). A link's ``link_radius`` is
    its thickness, part of the body: it counts in both.
    """
    return np.array([float(ob.margin) for ob in scenario.obstacles], dtype=float)

_branch_distance = jax.jit(kinematics.branch_distance)
tip_position = jax.jit(kinematics.tip_position)


def oracle_gap(theta, targets, w_tips, L1, L2):
    """Distance of each θ_k to the nearest exact IK branch (DESIGN §2 oracle).

    ``theta`` is (..., n, 2) (a leading batch of plans is fine). Returns ``(gap (..., n) rad,
    branch (..., n) int, flips (...) int)``: the joint-space distance to the nearest branch, that
    branch's index (see :func:`flexgps.physics.kinematics.inverse_kinematics`), and how many
    times the branch changes along the path.
    """
    dist = np.asarray(_branch_distance(theta, targets, w_tips, L1, L2))
    branch = np.argmin(dist, axis=-1)
    gap = np.take_along_axis(dist, branch[..., None], axis=-1)[..., 0]
    flips = np.count_nonzero(np.diff(branch, axis=-1), axis=-1)
    return gap, branch, flips


def branch_label(branch: np.ndarray) -> str:
    """The elbow branch of a whole path (n,): its name, or ``"mixed"`` if it changes."""
    names = np.unique(branch)
    return kinematics.BRANCH_NAMES[int(names[0])] if names.size == 1 else "mixed"


def clearance(obstacle_list, xy: np.ndarray) -> np.ndarray | None:
    """Min signed distance (m) of each point to all inflated obstacles; None without obstacles."""
    return np.asarray(obstacles.clearance(obstacle_list, xy)) if obstacle_list else None


@functools.partial(jax.jit, static_argnames=("stations",))
def _arm_links(defl, theta, x, t, L1, stations):
    """Link 1 (n, 2, 2): base and elbow; link 2 (n, stations, 2): its deflected stations, m."""
    w = deflection.deflection_at(defl, x[None, :], t[:, None])
    link2 = kinematics.link_points(theta, x, w, L1)
    elbow = kinematics.elbow_position(theta, L1)
    link1 = jnp.stack([jnp.zeros_like(elbow), elbow], axis=-2)
    return link1, link2.astype(link1.dtype)


def body_distances(shapes: tuple, radius: tuple, parts: tuple, closest: bool = False):
    """:func:`flexgps.geometry.body_clearances` of host arrays (its numpy path).

    On the host the numpy path is the cheaper one: no compilation per grid size (measured on
    the 5881-instant grid of paper-obstacle-2, tip and both links against 2 obstacles: 0.65 s
    in numpy against 2.3 s for the first jitted call, 0.21 s for later ones).

    Args:
      shapes: M obstacles; radius: one half-thickness per part, m; parts: P polylines
        (..., N_p, 2) in m (JAX arrays are brought to the host); closest: also the nearest points.

    Returns:
      (..., M, P) signed distances, m; with ``closest`` also the points (..., M, P, 2).
    """
    parts = [np.asarray(p) for p in parts]
    return geometry.body_clearances(shapes, parts, radius=radius, closest=closest)


def exact_shapes(obstacle_list) -> tuple:
    """The obstacles as they are: a triangle as its polygon, not the circle the path avoids."""
    return tuple(
        dataclasses.replace(o, approximation="polygon") if isinstance(o, obstacles.Triangle) else o
        for o in obstacle_list
    )


#: Vertices of link 2's polyline (its deflected curve) in the whole-arm clearance. A chord
#: over a step h = L2/(STATIONS − 1) is off a curve of curvature κ by at most κh²/8 (h =
#: 18.75 mm for the paper's link). Measured on the coupled judge's grid of the built-in
#: obstacle plans (seed 0): 41 against 401 stations changes the clearance by at most 5.8e-6 m
#: (paper-obstacle-2, tip deflection up to 0.28 m), 2.9e-6 m (paper-obstacle-1), 4.7e-8 m
#: (fast-obstacle).
STATIONS = 41


def body_clearance(prep, theta: np.ndarray, *, stations: int = STATIONS,
                   t=None) -> np.ndarray | None:
    """Exact signed distance (m) of each link to each obstacle at each instant t_k, (n, M, 2).

    Link 1 is the segment base → elbow, link 2 the polyline through ``stations`` points of its
    deflected curve w(x, t_k) (the planner's deflection model), each thickened by the
    scenario's ``link_radius``; obstacles are the exact shapes (DESIGN §1: a triangle is its
    polygon here, whatever circle the path avoids), inflated by their margins. None without
    obstacles. ``prep`` is a :class:`flexgps.planning.problem.Prepared`; theta is (n, 2) rad at
    the instants ``t`` (n,) s (default the samples', ``prep.t``).
    """
    scenario = prep.scenario
    if not scenario.obstacles:
        return None
    arm = scenario.arm
    x = np.linspace(0.0, arm.L2, stations)
    t = prep.t if t is None else np.asarray(t, dtype=float)
    link1, link2 = _arm_links(prep.deflection, theta, x, t, arm.L1, stations)
    shapes, radius = exact_shapes(scenario.obstacles), link_radii(scenario)
    return body_distances(shapes, radius, (link1, link2))


def arm_clearance(prep, theta: np.ndarray, *, stations: int = STATIONS) -> np.ndarray | None:
    """Min signed distance (m) of the whole arm to the obstacles at each instant t_k (n,).

    The paper (and the planner) keep only the *tip* out of obstacles; this checks both links
    exactly (:func:`body_clearance`; its minimum over obstacles and links). None without
    obstacles.
    """
    body = body_clearance(prep, theta, stations=stations)
    return None if body is None else body.min(axis=(1, 2))


def collision_depth(body: np.ndarray | None, margins) -> np.ndarray | None:
    """(n,) the body's depth (m) inside the obstacles themselves per instant (< 0: clear).

    ``body`` is (n, M, links) signed distances to the inflated obstacles (:func:`body_clearance`),
    ``margins`` their (M,) margins (:func:`obstacle_margins`): the depth is the deepest
    −(distance + margin) over obstacles and links. None without obstacles.
    """
    if body is None:
        return None
    margins = np.asarray(margins, dtype=float)
    return -np.min(body + margins[None, :, None], axis=(1, 2))


def collision_instants(depth: np.ndarray | None) -> np.ndarray:
    """Indices k of the *interior* instants where the arm is inside an obstacle itself.

    ``depth`` is :func:`collision_depth`'s (n,); inside means deeper than ARM_TOL. The endpoints
    are excluded: they are given, never moved (an endpoint inside an obstacle is reported on its
    own). The summary's count and the plan's warning both use this.
    """
    if depth is None or depth.shape[0] < 3:
        return np.zeros((0,), np.int64)
    return np.flatnonzero(depth[1:-1] > ARM_TOL) + 1


#: A sampled tracking error above this (m) is "not tracking". The pattern search stops at a mesh
#: of ``mesh_tolerance`` rad (1e-6 by default); with lever arms ≤ L1 + L2 its residual is about
#: mesh_tolerance · (L1 + L2) (1.25e-6 m for the paper's arm), so the threshold is 100 times that,
#: and never below 0.1 mm.
ERROR_FLOOR_M = 1e-4


def error_threshold(mesh_tolerance: float, L1: float, L2: float) -> float:
    """The sampled tracking error (m) above which a plan warns: max(1e-4, 100·Δtol·(L1 + L2))."""
    return max(ERROR_FLOOR_M, 100.0 * float(mesh_tolerance) * (float(L1) + float(L2)))


def diagnose(t, error, ps_exit, flips: int, *, threshold: float, hybrid: bool) -> list[str]:
    """One line per way a plan is not good: large error, pattern-search limits hit, branch flips.

    Args:
      t: (n,) s; error: (n,) m, the sampled tracking error.
      ps_exit: (n,) the pattern search's exit reason per point (names).
      flips: elbow-branch changes along the path (the oracle's).
      threshold: error bound in m (:func:`error_threshold`).
      hybrid: whether the pattern search ran (its limits are only judged if it did).
    """
    lines = []
    error = np.asarray(error, dtype=float)
    bad = ~(error <= threshold)  # NaN counts as bad
    if bad.any():
        worst = int(np.nanargmax(np.where(np.isfinite(error), error, np.inf)))
        lines.append(
            f"the tracking error exceeds {threshold:.3g} m at {int(bad.sum())} of {error.size} "
            f"points (max {error[worst]:.3g} m at t = {float(t[worst]):g} s)"
        )
    if hybrid:
        for reason in ("max_iterations", "max_function_evaluations"):
            hit = [k for k, r in enumerate(ps_exit) if r == reason]
            if hit:
                lines.append(
                    f"the pattern search stopped at its {reason.replace('_', ' ')} limit at "
                    f"{len(hit)} of {len(ps_exit)} points (first t = {float(t[hit[0]]):g} s), "
                    "not at its mesh tolerance"
                )
    if flips:
        lines.append(
            f"the elbow branch flips {flips} time(s) along the path: the joints jump between "
            "the two inverse-kinematics solutions"
        )
    return lines
