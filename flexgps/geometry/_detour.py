"""Detours along inflated boundaries: a sampled path whose chords stay out of every obstacle.

The push-out (:mod:`._avoidance`) puts samples onto the boundary, but chords between them still
cut through: :func:`follow_boundaries` walks such runs round the obstacle, same times, each chord
on a support line (docs/geometry.md, "Detours"). Plain numpy float64, run before the planner.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import NamedTuple

import numpy as np

from flexgps import _checks as checks
from flexgps.geometry import paths as _paths
from flexgps.geometry._avoidance import ObstacleError, _check_count, _check_path, _clear_path
from flexgps.geometry._body import segment_signed_distance
from flexgps.geometry._distance import _default_atol, clearance, signed_distance
from flexgps.geometry._shapes import _check_obstacles, _Disk, _model

#: Most the two chords at a detour point may exceed the boundary between its contacts: on an arc
#: tan(δ/2)/(δ/2) ≤ 4/π ⇔ turn δ ≤ π/2 (ρ ≤ 1.41 R); a sharp corner: 1. Else the run widens.
_STRETCH = 4.0 / math.pi
_PARALLEL = 1e-8  # rad: tangent lines closer than this count as one; the point goes on the path


class DetourResult(NamedTuple):
    """Outcome of :func:`follow_boundaries`.

    Attributes:
      path: the new :class:`flexgps.geometry.paths.Path` (same ``t``, ``kind``, n; ``moved`` or'd).
      moved: (n,) bool, points whose position differs from the input path's.
      detours: ``(obstacles, first_index, last_index, side)`` per detour, in order: points
        first..last walk round the hull of ``obstacles`` (a tuple of indices, several for a
        cluster), on the path's ``"left"`` (clockwise round it) or ``"right"``.
      chord_clearance: (n - 1,) exact smallest signed distance (m) of each chord to all inflated
        obstacles (+inf without any); negative only next to an endpoint inside one.
      clearance: (n,) smallest signed distance (m) of each point to all inflated obstacles.
      sweeps: sweeps that made a detour (0: none was needed).
    """

    path: _paths.Path
    moved: np.ndarray
    detours: list
    chord_clearance: np.ndarray
    clearance: np.ndarray
    sweeps: int


def chord_clearance(obstacles, xy) -> np.ndarray:
    """Exact smallest signed distance (m) of each chord ``xy[k] → xy[k + 1]`` to all obstacles.

    ``obstacles``: a sequence of :class:`Circle`, :class:`Triangle`, :class:`Polygon` (or one);
    ``xy``: (n >= 2, 2) points in m. Returns (n - 1,) float64 (< 0: the chord enters an inflated
    obstacle, by that depth; +inf without obstacles), :func:`._body.segment_signed_distance`.
    """
    obstacles = _check_obstacles(obstacles)
    arr = checks.real_array(xy, "xy", unit="m")
    if arr.ndim != 2 or arr.shape[1] != 2 or arr.shape[0] < 2:
        raise ValueError(f"xy must have shape (n >= 2, 2) (points in m), got shape {arr.shape}")
    sd = [segment_signed_distance(ob, arr[:-1], arr[1:]) for ob in obstacles]
    return np.min([np.full(len(arr) - 1, np.inf), *sd], axis=0)


def _fail(what: str, i: int, xy, j: int, obstacle) -> ObstacleError:
    message = f"{what}; use more path points, move the obstacles or route around them (waypoints)"
    return ObstacleError(message, index=i, xy=xy[i].copy(), obstacle_index=j, obstacle=obstacle)


def _unit(theta):
    return np.stack([np.cos(theta), np.sin(theta)], axis=-1)


def _disks(obstacles, flip: bool):
    """(K, 2) centres, (K,) radii (m) of disks with the obstacles' hull: a circle's (R), a polygon's
    vertices (margin). Mirrored y → -y if flip: a clockwise walk is made counter-clockwise there."""
    models = [_model(ob) for ob in obstacles]
    v = [np.atleast_2d(m.center if isinstance(m, _Disk) else m.vertices) for m in models]
    r = [np.full(len(x), m[1]) for m, x in zip(models, v, strict=True)]  # radius or margin
    return np.concatenate(v) * (np.array([1.0, -1.0]) if flip else 1.0), np.concatenate(r)


def _support_normal(v, r, p, last: bool, tol: float):
    """Outward normal angle of the line through p supporting the hull on its left; None inside.

    The line leaving p (``last=False``: the smallest direction from p to the hull, −π/2) or
    arriving at p (the largest, +π/2). Directions are measured from the one to the centres' mean,
    inside the hull, so for p outside every disk lies within (−π, π) of it.
    """
    w = v - p
    d = np.hypot(w[:, 0], w[:, 1])
    keep = (d > 1e-12) | (r > 0.0)  # p at a polygon's vertex: the other vertices decide
    ref = v.mean(axis=0) - p
    rel = np.arctan2(ref[0] * w[:, 1] - ref[1] * w[:, 0], w @ ref)[keep]
    half = np.arcsin(np.clip(r / np.where(d > 0.0, d, 1.0), 0.0, 1.0))[keep]
    turn = np.max(rel + half) + math.pi / 2 if last else np.min(rel - half) - math.pi / 2
    theta = math.atan2(ref[1], ref[0]) + float(turn)
    n = _unit(theta)  # p must lie on a support line: at least as far out as every disk
    return theta if float(np.max(v @ n + r) - p @ n) <= tol else None


def _walk(v, r, start, end, tol):
    """The taut CCW path start → tangent → hull boundary → tangent → end as pieces, or None.

    Pieces (a, b, centre, radius, th0, th1, arc), each (P, ...): a segment a → b of outward normal
    angle th0 = th1, or an arc of a disk from normal angle th0 to th1 (unwrapped, increasing).
    Disk i hands over to disk k where (v_k − v_i)·u(θ) = r_i − r_k, along a bitangent.
    """
    th_s, th_e = _support_normal(v, r, start, False, tol), _support_normal(v, r, end, True, tol)
    if th_s is None or th_e is None:
        return None
    th_e = th_s + (th_e - th_s) % math.tau
    h, dh = v @ _unit(th_s) + r, v @ _unit(th_s + math.pi / 2)
    i = int(np.argmax(np.where(h >= h.max() - 1e-12, dh, -np.inf)))  # the disk active after
    pieces, th = [(start, v[i] + r[i] * _unit(th_s), v[i], 0.0, th_s, th_s, False)], th_s
    for _ in range(2 * len(v)):
        w = v - v[i]
        dist = np.hypot(w[:, 0], w[:, 1])
        ok = dist > np.abs(r - r[i])  # k neither inside disk i nor containing it
        cos = np.clip((r[i] - r) / np.where(ok, dist, 1.0), -1.0, 1.0)
        hand = np.arctan2(w[:, 1], w[:, 0]) - np.arccos(cos)
        nxt = np.where(ok, th + (hand - th) % math.tau, np.inf)
        k = int(np.argmin(nxt))
        if not nxt[k] < th_e:
            break
        n = _unit(nxt[k])
        pieces.append((v[i], v[i], v[i], r[i], th, nxt[k], True))
        pieces.append((v[i] + r[i] * n, v[k] + r[k] * n, v[i], 0.0, nxt[k], nxt[k], False))
        th, i = nxt[k], k
    pieces.append((v[i], v[i], v[i], r[i], th, th_e, True))
    pieces.append((v[i] + r[i] * _unit(th_e), end, v[i], 0.0, th_e, th_e, False))
    return tuple(np.array(col) for col in zip(*pieces, strict=True))


def _at(pieces, frac):
    """Points (m, 2), unwrapped normal angles (m,) at fractions frac (m,) of the length; length."""
    a, b, c, rad, th0, th1, arc = pieces
    length = np.where(arc, rad * (th1 - th0), np.hypot(*(b - a).T))
    cum = np.cumsum(length)
    lam = frac * cum[-1]
    k = np.clip(np.searchsorted(cum, lam, side="left"), 0, len(cum) - 1)
    f = np.clip((lam - (cum[k] - length[k])) / np.where(length[k] > 0, length[k], 1.0), 0.0, 1.0)
    th = th0[k] + f * (th1[k] - th0[k])
    seg = a[k] + f[:, None] * (b[k] - a[k])
    return np.where(arc[k][:, None], c[k] + rad[k][:, None] * _unit(th), seg), th, cum[-1]


def _detour(v, r, start, end, frac, tol):
    """(m, 2) CCW detour points at path fractions frac (m,) in (0, 1), or None if infeasible.

    Contacts κ_0 = start, κ_i midway between targets i and i + 1 along the taut path, κ_m = end;
    point i is where the support lines at κ_{i−1}, κ_i meet: chord i → i + 1 lies on κ_i's.
    """
    pieces = _walk(v, r, start, end, tol)
    if pieces is None or len(frac) == 0:
        return None
    on_path, _, total = _at(pieces, frac)
    mu = np.concatenate([[0.0], 0.5 * (frac[:-1] + frac[1:]), [1.0]])
    kap, kth, _ = _at(pieces, mu)
    turn = np.diff(kth)
    if not total > 0.0 or np.any(turn > math.pi - 1e-6):
        return None
    n1, tau0, bent = _unit(kth[1:]), _unit(kth[:-1] + math.pi / 2), turn > _PARALLEL
    t = np.sum((kap[1:] - kap[:-1]) * n1, axis=1) / np.where(bent, np.sum(tau0 * n1, axis=1), 1.0)
    pts = np.where(bent[:, None], kap[:-1] + t[:, None] * tau0, on_path)
    legs = t + np.hypot(*(kap[1:] - pts).T)  # the two chords' parts between the contacts
    return None if np.any(bent & (legs > _STRETCH * np.diff(mu) * total + 1e-15)) else pts


def _side(centre, xy) -> str:
    """The push-out's side: where most of xy[1:-1] lie, seen from the centre, between the ends."""
    ang = np.arctan2(*(xy - centre).T[::-1])
    span, pos = (ang[-1] - ang[0]) % math.tau, (ang[1:-1] - ang[0]) % math.tau
    eps = 1e-9  # rad: a point on the ray through an end (collapsed there) votes for neither
    vote = (pos > eps) & (pos < math.tau - eps) & (np.abs(pos - span) > eps)
    ccw, cw = int(np.sum(vote & (pos < span))), int(np.sum(vote & (pos > span)))
    if ccw != cw:
        return "right" if ccw > cw else "left"
    d, q = xy[-1] - xy[0], centre - xy[0]  # a tie: away from the centre, else the left normal
    return "right" if d[0] * q[1] - d[1] * q[0] > 1e-9 * np.hypot(*d) * np.hypot(*q) else "left"


def run_side(obstacles, xy) -> str:
    """The side, ``"left"`` or ``"right"`` of the path, that :func:`follow_boundaries` takes
    round the hull of ``obstacles`` (a sequence, or one) for the run ``xy`` (m >= 3, 2) m, its two
    brackets included: where most of its interior points lie (docs/geometry.md, "Detours")."""
    obs = _check_obstacles(obstacles)
    arr = checks.real_array(xy, "xy", unit="m")
    if arr.ndim != 2 or arr.shape[1] != 2 or arr.shape[0] < 3 or not obs:
        raise ValueError(f"run_side needs obstacles and xy of shape (m >= 3, 2), got {arr.shape}")
    return _side(_disks(obs, False)[0].mean(axis=0), arr)


def _check_sides(sides, count: int) -> dict:
    """``sides`` as ``{obstacle index: "left" | "right"}`` (None: {}); ValueError otherwise."""
    if sides is None:
        return {}
    if not isinstance(sides, Mapping):
        raise TypeError(f"sides must be a mapping of obstacle index to side, got {sides!r:.60}")
    out = {}
    for k, side in sides.items():
        ok = isinstance(k, (int, np.integer)) and not isinstance(k, bool) and 0 <= k < count
        if not ok or side not in ("left", "right"):
            raise ValueError(
                f"sides maps an obstacle index in [0, {count}) to 'left' or 'right', got "
                f"{k!r}: {side!r}"
            )
        out[int(k)] = side
    return out


def _route(members, obstacles, xy, s, left, right, ends, tol, forced=None):
    """(left, right, side, points): a detour round the members' hull for points left+1..right-1.

    On the side ``forced`` ("left", "right"; None: :func:`_side`'s). Widened by a point a side
    (brackets inside an obstacle skipped) until it fits; ObstacleError past the allowed brackets
    (``ends``: obstacles holding the start, the goal, not allowed).
    """
    obs = [obstacles[k] for k in members]
    lo, hi = int(bool(ends[0] & set(members))), len(xy) - 1 - int(bool(ends[1] & set(members)))
    side = forced or _side(_disks(obs, False)[0].mean(axis=0), xy[left : right + 1])
    mirror = np.array([1.0, -1.0]) if side == "left" else np.ones(2)
    v, r = _disks(obs, side == "left")
    while True:
        a, b, idx = xy[left], xy[right], np.arange(left + 1, right)
        span = s[right] - s[left]  # the input path's arclength fractions, or index fractions
        frac = (s[idx] - s[left]) / span if span > 0 else (idx - left) / (right - left)
        if len(idx) and min(segment_signed_distance(ob, a, b) for ob in obs) >= -tol:
            return left, right, side, a + frac[:, None] * (b - a)  # the straight chord is clear
        pts = _detour(v, r, a * mirror, b * mirror, frac, tol)
        if pts is not None:
            return left, right, side, pts * mirror
        if left <= lo and right >= hi:
            run = np.arange(left + 1, max(right, left + 2))  # the run, or its right bracket
            i = int(run[np.argmin(clearance(obs, xy[run]))])
            names = ", ".join(f"{k} {obstacles[k]!r}" for k in members)
            what = (
                f"cannot route path points {left + 1}..{right - 1} (closest: point {i} at "
                f"{tuple(xy[i].tolist())}) around obstacle(s) {names}: too few points to turn "
                "round it in chords of at most 90° of arc, or an end between obstacles"
            )
            if forced:
                what += f" on its {forced} side (forced)"
            raise _fail(what, i, xy, members[0], obs[0])
        left, right = max(lo, left - 1), min(hi, right + 1)
        while left > lo and clearance(obs, xy[left]) < -tol:
            left -= 1
        while right < hi and clearance(obs, xy[right]) < -tol:
            right += 1


def follow_boundaries(
    path,
    obstacles,
    *,
    max_iterations: int = 50,
    max_sweeps: int = 20,
    sides=None,
    sides_only: bool = False,
):
    """Push the path out (:func:`clear_path`), then route its chords around the obstacles.

    Each sweep, obstacle by obstacle, takes the maximal runs of chords entering it (first sweep:
    also those at points the push-out moved out of it) and replaces the points between a run's
    brackets, at the same times, by a walk round the inflated obstacle on the side where most
    lie (a tie: away from its centre, else the left, the push-out's left normal), at their
    fractions of the input path's arclength between the brackets; each chord lies on a support
    line of the obstacle (docs/geometry.md, "Detours"). Short runs are widened; a detour entering
    an obstacle whose points it replaced goes round both. Endpoints never move; the chord from
    one inside an obstacle is left (the push-out warns, :class:`EndpointInsideWarning`).

    ``sides`` forces the side round particular obstacles (the body's far-side rule,
    :mod:`flexgps.planning.far_side`): a detour round a cluster goes round on the side of its
    lowest-indexed member in ``sides``, the other side possibly the long way round (widened and
    refused as any other). In the first sweep a forced obstacle's runs also take the chords at
    interior points on or inside its boundary (the push-out's points when ``path`` is already
    pushed out), so they are walked round on that side even where no chord enters it.

    Args:
      path: a :class:`flexgps.geometry.paths.Path`, n >= 2 points.
      obstacles: a sequence of :class:`Circle`, :class:`Triangle`, :class:`Polygon`.
      max_iterations: most push-out sweeps (:func:`clear_path`), >= 1.
      max_sweeps: most detour sweeps, >= 1.
      sides: None (each side chosen as above; the same output bit for bit) or a mapping of
        obstacle index to ``"left"`` or ``"right"`` (of the path, as in ``detours``).
      sides_only: walk round the obstacles in ``sides`` only (and those they cluster with);
        the others' chords are left as the push-out put them.

    Returns:
      :class:`DetourResult`; the path unchanged where no chord enters an obstacle.

    Raises:
      ObstacleError: a run cannot be routed even widened to the endpoints, or a chord still
        enters an obstacle after ``max_sweeps`` sweeps; names the point, its coordinates and
        the obstacle.
    """
    path = _check_path(path)
    max_sweeps = _check_count(max_sweeps, "max_sweeps", 1)
    pushed = _clear_path(path, obstacles, max_iterations, stacklevel=3)
    obstacles = _check_obstacles(obstacles)
    sides = _check_sides(sides, len(obstacles))
    xy, tol = pushed.path.xy.copy(), _default_atol(np.float64)
    s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(path.xy, axis=0).T))])
    ends = tuple({k for name, k in pushed.endpoint_inside if name == e} for e in ("start", "goal"))
    group = list(range(len(obstacles)))  # cluster labels: a detour goes round a cluster's hull
    owner = pushed.moved_by.copy()  # the obstacle whose push-out or detour placed each point
    detours, sweeps = [], 0
    for sweep in range(max_sweeps + 1):
        found = False
        for j, ob in enumerate(obstacles):
            if sides_only and not any(group[k] == group[j] for k in sides):
                continue
            sd = segment_signed_distance(ob, xy[:-1], xy[1:])
            bad = sd < -tol
            if sweep == 0:  # and the chords at the points pushed out of this obstacle
                by = np.flatnonzero(pushed.moved_by == j)
                bad[by - 1], bad[by] = True, True
                if j in sides:  # and at its interior points on (or in) its boundary
                    on = 1 + np.flatnonzero(signed_distance(ob, xy[1:-1]) <= tol)
                    bad[on - 1], bad[on] = True, True
            bad[: int(j in ends[0])], bad[len(bad) - int(j in ends[1]) :] = False, False
            if bad.any() and sweep == max_sweeps:
                k = int(np.argmin(np.where(bad, sd, np.inf)))
                what = (
                    f"the chord from path point {k} at {tuple(xy[k].tolist())} to point {k + 1} "
                    f"still enters obstacle {j} {ob!r} by {-sd[k]:.3g} m after {max_sweeps} sweeps"
                )
                raise _fail(what, k, xy, j, ob)
            edges = np.flatnonzero(np.diff(np.concatenate([[0], bad.astype(np.int8), [0]])))
            done = -1
            for left, right in zip(edges[::2].tolist(), edges[1::2].tolist(), strict=True):
                if left < done:  # swallowed by the previous, widened run
                    continue
                hit = True
                while hit:  # a detour entering an obstacle whose points it replaced: merge them
                    members = [k for k, g in enumerate(group) if g == group[j]]
                    forced = next((sides[k] for k in members if k in sides), None)
                    lft, rgt, side, pts = _route(
                        members, obstacles, xy, s, left, right, ends, tol, forced
                    )
                    c = np.concatenate([xy[lft : lft + 1], pts, xy[rgt : rgt + 1]])
                    near = {k for k in owner[lft + 1 : rgt] if k >= 0 and group[k] != group[j]}
                    hit = {group[k] for k in near if min(chord_clearance(obstacles[k], c)) < -tol}
                    group = [group[j] if g in hit else g for g in group]
                xy[lft + 1 : rgt], owner[lft + 1 : rgt] = pts, j
                detours.append((tuple(members), lft + 1, rgt - 1, side))
                done, found = rgt, True
        if not found:
            break
        sweeps += 1
    moved = np.any(xy != path.xy, axis=1)
    new_path = _paths.Path(path.t.copy(), xy, path.moved | moved, path.kind)
    chords = chord_clearance(obstacles, xy)
    return DetourResult(new_path, moved, detours, chords, clearance(obstacles, xy), sweeps)


__all__ = ["DetourResult", "chord_clearance", "follow_boundaries", "run_side"]
