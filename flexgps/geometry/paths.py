"""Desired end-effector paths: lines, circles and cubic splines through waypoints (DESIGN §1, §4).

Every builder returns a :class:`Path` of ``points`` samples uniform in time,
``t_k = duration · k / (points - 1)`` s (DESIGN §1: n = 51 points over 10 s by default). Where the
samples lie along the path is the ``timing``: ``"uniform"`` (the paper: equal steps along the
path's parameter, so the tip starts and stops at full speed) or ``"smooth"`` (the same path under
the rest-to-rest quintic time scaling σ(τ) = 10τ³ − 15τ⁴ + 6τ⁵, zero speed and acceleration at
both ends; DESIGN §9's time law). Building the same path with more points samples the same
continuous curve at finer instants, which is how the coupled judge gets the desired path
between the samples. Positions
are in metres in the arm's base frame. These are plain numpy float64 geometry builders: they run
once, before the compiled planner, which casts the arrays to its own dtype.

A :class:`Path` is a NamedTuple and also a JAX pytree whose leaves are ``t``, ``xy`` and ``moved``
(``kind`` is static metadata), so it can be passed straight into jitted code.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import jax
import numpy as np

from flexgps import _checks as checks
from flexgps.geometry import spline as _spline

__all__ = [
    "KINDS",
    "PARAMETRIZATIONS",
    "TIMINGS",
    "Path",
    "circle",
    "line",
    "progress",
    "spline_parameters",
    "waypoints",
]

KINDS = ("line", "circle", "waypoints")
PARAMETRIZATIONS = ("chord", "uniform")
TIMINGS = ("uniform", "smooth")


class Path(NamedTuple):
    """A sampled tip path.

    Attributes:
      t: (n,) sample times in s, ``t_k = duration · k / (n - 1)``.
      xy: (n, 2) desired tip positions in m.
      moved: (n,) bool, True where obstacle avoidance moved the point
        (:func:`flexgps.geometry.obstacles.clear_path`); all False from the builders.
      kind: how the path was built: ``"line"``, ``"circle"`` or ``"waypoints"`` (static).
    """

    t: np.ndarray
    xy: np.ndarray
    moved: np.ndarray
    kind: str = "line"


jax.tree_util.register_pytree_node(
    Path,
    lambda p: ((p.t, p.xy, p.moved), p.kind),
    lambda kind, leaves: Path(*leaves, kind=kind),
)


# ---------------------------------------------------------------------------------------------
# Validation at the Python boundary.


#: Bound on the number of path points n: a path holds t, xy and moved (25 bytes a point), the
#: planner several arrays per point more (the paper: n = 51).
MAX_POINTS = 10**6


def _check_points(points, name: str = "points") -> int:
    """n: an integer >= 2 and <= :data:`MAX_POINTS`."""
    n = checks.integer(points, name, minimum=2)
    checks.size_bound({name: n}, MAX_POINTS, "path points", bytes_per=25)
    return n


def _check_positive(value, name: str) -> float:
    return checks.real(value, name, positive=True)


def _check_finite(value, name: str) -> float:
    return checks.real(value, name)


def _check_xy(value, name: str) -> np.ndarray:
    """A point (x, y) in m as a (2,) float64 array (:func:`flexgps._checks.pair`)."""
    return np.asarray(checks.pair(value, name), dtype=np.float64)


def _times(points: int, duration: float) -> np.ndarray:
    return duration * np.arange(points, dtype=np.float64) / (points - 1)


def progress(points: int, timing: str = "uniform") -> np.ndarray:
    """Fraction of the path's parameter reached at each sample, (points,) in [0, 1].

    ``"uniform"``: τ_k = k / (points − 1). ``"smooth"``: σ(τ_k) = 10τ³ − 15τ⁴ + 6τ⁵, the
    rest-to-rest quintic (σ′ = σ″ = 0 at τ = 0 and 1; peak speed 15/8 of the uniform one).
    """
    points = _check_points(points)
    timing = checks.choice(timing, "timing", TIMINGS)
    tau = np.arange(points, dtype=np.float64) / (points - 1)
    if timing == "uniform":
        return tau
    out = tau**3 * (10.0 - 15.0 * tau + 6.0 * tau**2)
    out[0], out[-1] = 0.0, 1.0
    return out


# ---------------------------------------------------------------------------------------------
# Builders.


def line(start, end, *, points: int = 51, duration: float = 10.0, timing: str = "uniform") -> Path:
    """Straight line from ``start`` to ``end`` (the paper's line case, §5).

    ``xy_k = start + (end - start) · f_k``, ``t_k = duration · k / (points - 1)``, with
    ``f_k = k / (points - 1)`` (the paper's uniform timing) or the smooth :func:`progress`.

    Args:
      start, end: (2,) positions in m. ``start == end`` is allowed (hold the position).
      points: number of samples n >= 2.
      duration: travel time in s, > 0.
      timing: ``"uniform"`` (default) or ``"smooth"`` (:func:`progress`).

    Returns:
      :class:`Path` with ``t`` (n,), ``xy`` (n, 2), ``kind="line"``.
    """
    start = _check_xy(start, "start")
    end = _check_xy(end, "end")
    points = _check_points(points)
    duration = _check_positive(duration, "duration")
    frac = progress(points, timing)
    xy = start + (end - start) * frac[:, None]
    xy[-1] = end  # exact endpoint, no rounding in start + (end - start)
    return Path(_times(points, duration), xy, np.zeros(points, dtype=bool), "line")


def circle(
    center,
    radius: float,
    *,
    start_angle_deg: float = 0.0,
    turns: float = 1.0,
    points: int = 51,
    duration: float = 10.0,
    clockwise: bool = False,
    timing: str = "uniform",
) -> Path:
    """Circle (or arc), uniform in angle and time by default (the paper's circle case, §5).

    ``φ_k = start_angle + s · 2π · turns · f_k`` with ``f_k`` the :func:`progress` of ``timing``
    (``k / (points - 1)`` when uniform) and ``s = -1`` if ``clockwise`` else
    ``+1``; ``xy_k = center + radius · (cos φ_k, sin φ_k)``. One full turn returns to the start
    point (first and last samples coincide).

    Args:
      center: (2,) in m.
      radius: in m, > 0.
      start_angle_deg: angle of the first point from the +x axis, degrees.
      turns: number of turns, > 0 (0.5 is a half circle).
      points: number of samples n >= 2.
      duration: travel time in s, > 0.
      clockwise: direction of travel.
      timing: ``"uniform"`` (default) or ``"smooth"`` (:func:`progress`).

    Returns:
      :class:`Path` with ``kind="circle"``.
    """
    center = _check_xy(center, "center")
    radius = _check_positive(radius, "radius")
    start_angle_deg = _check_finite(start_angle_deg, "start_angle_deg")
    turns = _check_positive(turns, "turns")
    points = _check_points(points)
    duration = _check_positive(duration, "duration")
    clockwise = checks.boolean(clockwise, "clockwise")
    sign = -1.0 if clockwise else 1.0
    frac = progress(points, timing)
    phi = math.radians(start_angle_deg) + sign * 2.0 * math.pi * turns * frac
    xy = center + radius * np.stack([np.cos(phi), np.sin(phi)], axis=-1)
    return Path(_times(points, duration), xy, np.zeros(points, dtype=bool), "circle")


def _check_waypoints(points_xy) -> np.ndarray:
    try:
        arr = np.asarray(points_xy, dtype=np.float64)
    except (TypeError, ValueError):
        raise TypeError(
            f"waypoints must be an array of shape (K >= 2, 2) of finite numbers, got {points_xy!r}"
        ) from None
    if arr.ndim != 2 or arr.shape[0] < 2 or arr.shape[1] != 2:
        raise ValueError(f"waypoints must have shape (K >= 2, 2), got shape {arr.shape}")
    bad = ~np.all(np.isfinite(arr), axis=1)
    if np.any(bad):
        i = int(np.argmax(bad))
        raise ValueError(f"waypoint {i} must be finite, got {tuple(arr[i].tolist())}")
    same = np.all(arr[1:] == arr[:-1], axis=1)
    if np.any(same):
        i = int(np.argmax(same))
        raise ValueError(
            f"waypoints {i} and {i + 1} are identical {tuple(arr[i].tolist())}; "
            "consecutive waypoints must differ"
        )
    return arr


def spline_parameters(points_xy: np.ndarray, parametrization: str = "chord") -> np.ndarray:
    """Spline parameter of each waypoint: cumulative chord length (m) or the index.

    Args:
      points_xy: (K, 2) waypoints, consecutive ones distinct.
      parametrization: ``"chord"`` (s_0 = 0, s_i = s_{i-1} + |P_i - P_{i-1}|) or ``"uniform"``
        (s_i = i).

    Returns:
      (K,) strictly increasing parameters.
    """
    if parametrization == "chord":
        seg = np.linalg.norm(np.diff(points_xy, axis=0), axis=1)
        return np.concatenate([[0.0], np.cumsum(seg)])
    if parametrization == "uniform":
        return np.arange(points_xy.shape[0], dtype=np.float64)
    raise ValueError(f"parametrization must be one of {PARAMETRIZATIONS}, got {parametrization!r}")


def waypoints(
    points_xy,
    *,
    points: int = 51,
    duration: float = 10.0,
    parametrization: str = "chord",
    timing: str = "uniform",
) -> Path:
    """Cubic spline through waypoints, resampled uniformly in the spline parameter (paper §6).

    Each coordinate is a not-a-knot cubic spline (:mod:`flexgps.geometry.spline`, MATLAB's
    ``spline`` default) of the parameter ``s`` (:func:`spline_parameters`); the path samples
    ``s_k = s_{K-1} · f_k`` (``f_k = k / (points - 1)``, or the smooth :func:`progress`) at
    ``t_k = duration · k / (points - 1)``. The first and
    last samples are the first and last waypoints; interior waypoints are passed through but are
    samples only where their parameter falls on the grid. Chord-length parametrisation makes the
    tip speed roughly uniform; two waypoints give the straight line, and collinear waypoints equally
    spaced give the line with uniform speed.

    Args:
      points_xy: (K, 2) waypoints in m, K >= 2, no two consecutive ones identical.
      points: number of samples n >= 2.
      duration: travel time in s, > 0.
      parametrization: ``"chord"`` (default) or ``"uniform"``.
      timing: ``"uniform"`` (default) or ``"smooth"`` (:func:`progress`).

    Returns:
      :class:`Path` with ``kind="waypoints"``.
    """
    if parametrization not in PARAMETRIZATIONS:
        raise ValueError(
            f"parametrization must be one of {PARAMETRIZATIONS}, got {parametrization!r}"
        )
    wp = _check_waypoints(points_xy)
    points = _check_points(points)
    duration = _check_positive(duration, "duration")
    s = spline_parameters(wp, parametrization)
    sp = _spline.cubic_spline(s, wp)
    sq = s[-1] * progress(points, timing)
    xy = _spline.evaluate(sp, sq)
    xy[0], xy[-1] = wp[0], wp[-1]  # exact endpoints
    return Path(_times(points, duration), xy, np.zeros(points, dtype=bool), "waypoints")
