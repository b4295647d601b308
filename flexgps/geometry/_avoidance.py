"""The paper's obstacle avoidance (§6, Fig. 8): push path points out onto inflated boundaries.

:func:`push_out` moves the points inside one inflated obstacle onto its boundary (radially for
circles, paper eqs. 16-18; to the nearest boundary point for polygons); :func:`paper_push_out` is
eqs. 16-18 verbatim, kept as the reference. :func:`clear_path` sweeps a path's interior points
through all obstacles until none is inside, and :func:`avoid_obstacles` builds the paper's path
(a spline through start, intermediate points and goal) and clears it. Endpoints are never moved:
one inside an obstacle is reported and warned about. The pipeline is plain numpy float64, run
once before the compiled planner; :func:`push_out` is also jittable. See docs/geometry.md.
"""

from __future__ import annotations

import numbers
import warnings
from typing import NamedTuple

import numpy as np

from flexgps.geometry import paths as _paths
from flexgps.geometry._distance import (
    _points,
    _polygon_nearest,
    clearance,
    contains,
    signed_distance,
)
from flexgps.geometry._shapes import _check_obstacles, _Disk, _model


class ObstacleError(ValueError):
    """A path point that obstacle avoidance cannot clear.

    Attributes:
      index: the path point's index.
      xy: its coordinates (m) when avoidance gave up.
      obstacle_index: index of the obstacle it is still inside.
      obstacle: that obstacle.
    """

    def __init__(self, message: str, *, index=None, xy=None, obstacle_index=None, obstacle=None):
        super().__init__(message)
        self.index = index
        self.xy = xy
        self.obstacle_index = obstacle_index
        self.obstacle = obstacle


class EndpointInsideWarning(UserWarning):
    """The path's start or goal lies inside an (inflated) obstacle; endpoints are never moved."""


def push_out(obstacle, xy, direction=None, *, atol: float | None = None):
    """Move points that are inside the inflated obstacle onto its boundary (paper eqs. 16-18).

    Circle models: the radial move ``c + R (p - c)/|p - c|`` (eqs. 16-18, see
    :func:`paper_push_out`). A point at the centre (``|p - c| <= 1e-12 R``) moves by R along the
    left normal ``(-d_y, d_x)/|d|`` of ``direction`` (the local path direction), or along +y if no
    direction is given or it is zero. Polygons: to the nearest point of the inflated boundary, the
    move of least length (across the nearest edge to the offset edge from inside the polygon,
    radially from the nearest polygon point from inside the margin band). Points not inside
    (:func:`contains` with ``atol``) are returned unchanged. Jittable for JAX inputs.

    Args:
      obstacle: a :class:`Circle`, :class:`Triangle` or :class:`Polygon`.
      xy: (..., 2) positions in m, numpy or JAX.
      direction: optional (..., 2) (broadcastable) local path directions, any length.
      atol: inside tolerance as in :func:`contains`.

    Returns:
      (..., 2) positions; the moved ones have signed distance 0 to rounding.
    """
    model = _model(obstacle)
    xp, xy = _points(xy)
    inside = contains(obstacle, xy, atol=atol)
    if isinstance(model, _Disk):
        lead = (1,) * (xy.ndim - 1)  # explicit broadcasting (no rank promotion)
        c = xp.asarray(model.center, dtype=xy.dtype).reshape(lead + (2,))
        rel = xy - c
        d = xp.sqrt(xp.sum(rel * rel, axis=-1))
        at_center = d <= 1e-12 * model.radius
        if direction is None:
            direction = xp.asarray([1.0, 0.0], dtype=xy.dtype)
        direction = xp.broadcast_to(xp.asarray(direction, dtype=xy.dtype), xy.shape)
        dn = xp.sqrt(xp.sum(direction * direction, axis=-1))
        left = xp.stack([-direction[..., 1], direction[..., 0]], axis=-1)
        up = xp.asarray([0.0, 1.0], dtype=xy.dtype).reshape(lead + (2,))
        left = xp.where((dn > 0.0)[..., None], left / xp.where(dn > 0.0, dn, 1.0)[..., None], up)
        unit = xp.where(at_center[..., None], left, rel / xp.where(at_center, 1.0, d)[..., None])
        moved = c + model.radius * unit
    else:
        _, nearest, outward = _polygon_nearest(model, xy, xp)
        moved = nearest + model.margin * outward
    return xp.where(inside[..., None], moved, xy)


def paper_push_out(center, radius: float, xy) -> np.ndarray:
    """The paper's eqs. 16-18 verbatim, for reference (numpy).

    ``θ = atan2(x_c - x, y_c - y)`` (16), ``α = π/2 - θ``, ``x_n = x - (R - d) cos α`` (17),
    ``y_n = y - (R - d) sin α`` (18), with ``d = |p - c|`` and R the inflated radius, applied to
    every point given (inside or not).

    Read with MATLAB's (and numpy's) ``atan2(Y, X)`` and θ in radians, (cos α, sin α) =
    (c - p)/d is the unit vector from the point towards the centre, so for a point inside
    (R - d > 0) eqs. 17-18 move it AWAY from the centre by R - d, to ``c + R (p - c)/d``: exactly
    :func:`push_out`'s radial move, onto the inflated circle. The one difference is a point at
    the centre: ``atan2(0, 0) = 0`` moves it straight down (-y) by R, where :func:`push_out` moves
    it perpendicular to the local path direction. The full derivation, and why reading
    ``atan2``'s arguments the other way round is not radial, is in docs/geometry.md.

    Args:
      center: (2,) obstacle centre in m.
      radius: R in m.
      xy: (..., 2) points in m.

    Returns:
      (..., 2) new points.
    """
    xy = np.asarray(xy, dtype=np.float64)
    xc, yc = np.asarray(center, dtype=np.float64)
    x, y = xy[..., 0], xy[..., 1]
    d = np.hypot(x - xc, y - yc)
    theta = np.arctan2(xc - x, yc - y)  # (16)
    alpha = np.pi / 2.0 - theta
    return np.stack(
        [x - (radius - d) * np.cos(alpha), y - (radius - d) * np.sin(alpha)], axis=-1
    )  # (17), (18)


# ---------------------------------------------------------------------------------------------
# The pipeline (paper §6, DESIGN §4).


class AvoidanceResult(NamedTuple):
    """Outcome of :func:`clear_path` / :func:`avoid_obstacles`.

    Attributes:
      path: the cleared :class:`flexgps.geometry.paths.Path` (``path.moved`` set).
      moved: (n,) bool, points moved by the push-out.
      iterations: push-out sweeps performed (0 if the path was already clear).
      endpoint_inside: list of ``(endpoint, obstacle_index)`` with endpoint ``"start"`` or
        ``"goal"``, for endpoints strictly inside an inflated obstacle (they are never moved).
      clearance: (n,) smallest signed distance (m) of each final point to all inflated obstacles
        (+inf without obstacles); negative only at reported endpoints.
      moved_by: (n,) int, index of the obstacle that last moved each point, -1 if none.
    """

    path: _paths.Path
    moved: np.ndarray
    iterations: int
    endpoint_inside: list
    clearance: np.ndarray
    moved_by: np.ndarray


def _check_path(path) -> _paths.Path:
    if not isinstance(path, _paths.Path):
        raise TypeError(f"path must be a flexgps.geometry.paths.Path, got {type(path).__name__}")
    t = np.asarray(path.t, dtype=np.float64)
    xy = np.asarray(path.xy, dtype=np.float64)
    if xy.ndim != 2 or xy.shape[1] != 2 or xy.shape[0] < 2:
        raise ValueError(f"path.xy must have shape (n >= 2, 2), got shape {xy.shape}")
    if t.shape != xy.shape[:1]:
        raise ValueError(f"path.t must have shape ({xy.shape[0]},), got shape {t.shape}")
    if not np.all(np.isfinite(xy)):
        i = int(np.argmax(~np.all(np.isfinite(xy), axis=1)))
        raise ValueError(f"path.xy[{i}] must be finite, got {tuple(xy[i].tolist())}")
    moved = path.moved
    moved = np.zeros(xy.shape[0], bool) if moved is None else np.asarray(moved, dtype=bool)
    if moved.shape != xy.shape[:1]:
        raise ValueError(f"path.moved must have shape ({xy.shape[0]},), got shape {moved.shape}")
    return _paths.Path(t, xy, moved, path.kind)


def _check_count(value, name: str, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < minimum:
        raise ValueError(f"{name} must be an integer >= {minimum}, got {value!r}")
    return int(value)


def clear_path(path, obstacles, *, max_iterations: int = 50) -> AvoidanceResult:
    """Push every interior path point out of every inflated obstacle (paper §6, eqs. 16-18).

    One sweep visits the obstacles in order and moves the interior points strictly inside each onto
    its boundary (:func:`push_out`, with the path's local direction for points at a circle's
    centre). Sweeps repeat until no interior point is inside any obstacle. The endpoints (first and
    last point) are never moved: an endpoint inside an obstacle is reported in
    ``endpoint_inside`` and warned about (:class:`EndpointInsideWarning`). Times are unchanged.

    Args:
      path: any :class:`flexgps.geometry.paths.Path` (line, circle, waypoints), n >= 2 points.
      obstacles: a sequence of :class:`Circle`, :class:`Triangle`, :class:`Polygon`.
      max_iterations: most sweeps, >= 1.

    Returns:
      :class:`AvoidanceResult`.

    Raises:
      ObstacleError: if an interior point is still inside an obstacle after ``max_iterations``
        sweeps (overlapping obstacles pushing it back and forth, or a point enclosed); the message
        names the point index, its coordinates and the obstacle.
    """
    return _clear_path(path, obstacles, max_iterations, stacklevel=3)


def _clear_path(path, obstacles, max_iterations, *, stacklevel: int) -> AvoidanceResult:
    path = _check_path(path)
    obstacles = _check_obstacles(obstacles)
    max_iterations = _check_count(max_iterations, "max_iterations", 1)
    xy = path.xy.copy()
    n = xy.shape[0]
    tangent = np.gradient(path.xy, axis=0)
    interior = np.zeros(n, dtype=bool)
    interior[1:-1] = True

    endpoint_inside = []
    for name, k in (("start", 0), ("goal", n - 1)):
        for j, ob in enumerate(obstacles):
            if contains(ob, xy[k]):
                endpoint_inside.append((name, j))
                warnings.warn(
                    f"the path's {name} {tuple(xy[k].tolist())} lies inside obstacle {j} {ob!r} "
                    f"(signed distance {float(signed_distance(ob, xy[k])):.3g} m); endpoints are "
                    "never moved, so the path starts or ends inside it",
                    EndpointInsideWarning,
                    stacklevel=stacklevel,
                )

    moved = np.zeros(n, dtype=bool)
    moved_by = np.full(n, -1, dtype=np.int64)
    iterations = 0
    while True:
        inside = np.stack([contains(ob, xy) & interior for ob in obstacles]) if obstacles else None
        if inside is None or not inside.any():
            break
        if iterations == max_iterations:
            i, j = (int(a[0]) for a in np.nonzero(inside.T))
            raise ObstacleError(
                f"cannot clear path point {i} at {tuple(xy[i].tolist())}: still inside obstacle "
                f"{j} {obstacles[j]!r} after {max_iterations} push-out sweeps (overlapping "
                "obstacles push it back and forth, or it is enclosed); move or shrink the "
                "obstacles, or route the path around them with waypoints",
                index=i,
                xy=xy[i].copy(),
                obstacle_index=j,
                obstacle=obstacles[j],
            )
        for j, ob in enumerate(obstacles):
            mask = contains(ob, xy) & interior
            if mask.any():
                xy[mask] = push_out(ob, xy[mask], tangent[mask])
                moved |= mask
                moved_by[mask] = j
        iterations += 1

    new_path = _paths.Path(path.t.copy(), xy, path.moved | moved, path.kind)
    return AvoidanceResult(
        path=new_path,
        moved=moved,
        iterations=iterations,
        endpoint_inside=endpoint_inside,
        clearance=clearance(obstacles, xy),
        moved_by=moved_by,
    )


def avoid_obstacles(
    start,
    goal,
    obstacles,
    *,
    points: int = 51,
    duration: float = 10.0,
    intermediate: int = 5,
    max_iterations: int = 50,
    timing: str = "uniform",
) -> AvoidanceResult:
    """The paper's obstacle-avoidance path (§6, Fig. 8; DESIGN §4).

    Start, ``intermediate`` points evenly spaced on the segment to the goal, and the goal are
    interpolated by a cubic spline (chord-length parametrisation,
    :func:`flexgps.geometry.paths.waypoints`; for these collinear, evenly spaced points that is the
    straight segment sampled uniformly), then :func:`clear_path` pushes the interior points out of
    the obstacles.

    Args:
      start, goal: (2,) positions in m, distinct.
      obstacles: a sequence of :class:`Circle`, :class:`Triangle`, :class:`Polygon`.
      points: path points n >= 2; duration: travel time in s, > 0.
      intermediate: number of intermediate spline points, >= 0.
      max_iterations: most push-out sweeps, >= 1.
      timing: ``"uniform"`` (the paper) or ``"smooth"``
        (:func:`flexgps.geometry.paths.progress`).

    Returns:
      :class:`AvoidanceResult` (``path.kind == "waypoints"``).

    Raises:
      ObstacleError: as :func:`clear_path`.
    """
    start = _paths._check_xy(start, "start")
    goal = _paths._check_xy(goal, "goal")
    if np.array_equal(start, goal):
        raise ValueError(f"start and goal must differ, both are {tuple(start.tolist())}")
    intermediate = _check_count(intermediate, "intermediate", 0)
    frac = np.arange(intermediate + 2, dtype=np.float64) / (intermediate + 1)
    wp = start + (goal - start) * frac[:, None]
    wp[-1] = goal
    path = _paths.waypoints(
        wp, points=points, duration=duration, parametrization="chord", timing=timing
    )
    return _clear_path(path, obstacles, max_iterations, stacklevel=3)
