"""A look-ahead along the path for the self-motion body rule of three-link chains (issue 13).

The chain planner is per point: at each sample it chooses a configuration near the previous
one. With obstacles that is greedy, and measured it walks into dead ends: the straight arm's
family of clear configurations ends under an obstacle, and the plan gives up 65–322 mm of
tracking to keep the body clear (README). The look-ahead plans the self-motion for the whole
path first, by dynamic programming over it, discretised:

- **Candidates.** For a chain of three links the configurations that put the tip exactly on
  target k form a one-parameter family. For each θ1 on a grid of :data:`GRID` values over a full
  turn, links 2–3 reach the target by the two-link IK, with both elbow signs. Each flexible
  link is its chord: length √(L² + w²), turned by atan2(w, L), with the next axis turned by the
  end slope, so the tip is exact under the sampling model. That gives up to 2·GRID candidates
  per sample.
- **Clearance.** Every candidate's links are measured to every obstacle, exactly
  (:func:`flexgps.geometry.body_clearances`, the deflected polylines of
  :data:`~.chain_body.BODY_STATIONS` vertices, link radii, inflated exact shapes). v is the
  summed depth beyond 1 µm, as the planner's penalty (:func:`.chain_body.violation`).
- **The path.** The sequence of candidates that minimises Σ_k ‖θ_k − θ_{k−1}‖² (angles wrapped,
  θ_{−1} = θ0) + :data:`DEPTH_COST`·Σ_k v_k, by Viterbi's recursion over the samples. Its
  joint steps are the paper's Dj, so it is the minimum-displacement path that tracks exactly
  and stays clear, where one exists. Where none does at some sample, it is the shallowest.
- **Between the samples** (issue 13 item 2). A transition k → k+1 between two clear samples may
  still sweep a link through an obstacle. Each chosen one is checked on its joint-space line
  θ_k + s·Δθ (Δθ wrapped), the deflections and end slopes linear in s too (the look-ahead has
  them at the samples only; under the sampling models they are ≤ 1e-5 m). Check points:
  s = i/m, 0 < i < m, m the least multiple of 4 with D/m ≤ :data:`CHECK_STEP`, where
  D = Σ_l |Δφ_l|·ℓ_l + max_x |Δw_l(x)| bounds how far any body point moves over the transition
  (φ_l link l's axis angle, ℓ_l = √(L_l² + max w_l²)). So the body moves ≤ 1 mm between check
  points and every instant is within 0.5 mm of a checked one: a link clear at the check points
  enters at most 0.5 mm between them (three-link-bend: D ≤ 0.15 m a step, 4225 points, ~30 ms).
  The measure is the candidates', except that the last link counts only beyond the tip's own
  depth: the tip follows the path, whose chords may cut an obstacle it is pushed onto (0.1–0.24
  mm in three-link-obstacle-1 and -2), and no self-motion moves that. θ0 → sample 0 is not a
  motion of the time law and is not checked; nor is a transition to a sample itself inside.
- **Lazily.** A chosen transition found inside is forbidden (cost +inf) and the recursion runs
  again from it, at most :data:`MAX_ROUNDS` times: only transitions a path uses get checked.
  With it, the pairs of its θ1-grid neighbours within :data:`SCREEN` steps at both ends (a band
  that doubles each time that transition is found inside again) are screened at s = 1/4, 1/2,
  3/4, check points as m is a multiple of 4, and those inside are forbidden too: a round moves
  the path off a patch, not one grid step. Every forbidden pair is inside at a check point, so a
  path found clear is the least-cost one whose transitions are clear at their check points (a
  test checks it against brute force). Where the first path is clear, it is today's, bitwise.
- **Else today's rule, flagged.** Where the forbidden pairs leave no candidate reachable at a
  sample, that transition keeps every pair; where the rounds run out, each run of consecutive
  transitions with forbidden pairs around one still inside gets them all back and the recursion
  runs once more. Those transitions keep today's choice: :attr:`LookAhead.unclear` counts the
  ones inside, :attr:`LookAhead.between` gives each transition's depth, for the planner to say.

The planner then refines this path point by point (:mod:`flexgps.planning.chain_core`): the
look-ahead's configuration starts the pattern search and anchors it, and wins among the results
that track and are clear. The cost is O(N·(2·GRID)²), over the reachable candidates: measured
at 51 samples, 1.2 s on this machine's 2 cores (warm); each further round reruns the recursion
from the first transition it changes. For n ≥ 4 the family is (n − 2)-dimensional and a grid
over it does not scale: those chains keep the per-point rule.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import numpy as np

from flexgps import geometry
from flexgps.physics import chain_kinematics as ck
from flexgps.planning import evaluate
from flexgps.planning.branches import CLEAR_TOLERANCE
from flexgps.planning.scenarios import link_radii

__all__ = ["CHECK_STEP", "DEPTH_COST", "GRID", "MAX_ROUNDS", "SCREEN", "LookAhead",
           "between", "candidates", "clear_path", "viterbi"]

#: θ1 values over a full turn (0.5°): the look-ahead's θ1 is within 0.25° of the optimum's,
#: which the refinement then polishes.
GRID = 720
#: Cost of a metre of summed depth against rad² of joint steps: 1 mm inside weighs as much as a
#: 3.2 rad joint step (a whole path's ΣDj is ~0.1–1 rad²), so it is only taken where no
#: candidate is clear.
DEPTH_COST = 1e4
#: Most travel (m) of any point of the body between two check points of a transition: a link
#: clear at them enters at most CHECK_STEP/2 between them.
CHECK_STEP = 1e-3
#: Most runs of Viterbi's recursion, each with the transitions found inside forbidden.
MAX_ROUNDS = 8
#: θ1-grid steps around a transition found inside whose pairs are screened at once.
SCREEN = 4
#: The screened band doubles each round its transition is found inside again, this many times
#: at most (to 64 steps, 32°: 129² pairs).
SCREEN_DOUBLINGS = 4
_CHUNK = 2048  # configurations per evaluation of the between-sample check: one shape


class LookAhead(NamedTuple):
    """The look-ahead path (N samples, n = 3 links)."""

    theta: np.ndarray  # (N, 3) rad, continuous from θ0 (no wrap between samples)
    violation: np.ndarray  # (N,) m, its summed depth beyond 1 µm at each sample (0: clear)
    dj: np.ndarray  # (N,) rad², its joint steps
    #: (N − 1,) m, each transition k → k+1's largest summed depth at its check points (0: clear)
    between: np.ndarray
    #: transitions between two clear samples that still enter an obstacle between them (0: none):
    #: no clear one was left there, or the rounds ran out (module docstring)
    unclear: int
    rounds: int  # Viterbi's runs (1: its first path was clear between the samples)


def _wrap(a):
    return (a + np.pi) % (2.0 * np.pi) - np.pi


def candidates(targets, lengths, end_w, end_slope, grid: int = GRID) -> np.ndarray:
    """Every configuration on the θ1 grid that puts the tip exactly on each target.

    Args:
      targets: (N, 2) m; lengths: (3,) m; end_w, end_slope: (N, 3) m, rad (the sampling model).

    Returns:
      (N, 2·grid, 3) rad, NaN where the target is out of links 2–3's reach from that θ1.
    """
    L = np.asarray(lengths, float)
    w, s = np.asarray(end_w, float), np.asarray(end_slope, float)
    alpha, ell = np.arctan2(w, L), np.hypot(L, w)  # (N, 3): each link's chord
    t1 = np.linspace(-np.pi, np.pi, grid, endpoint=False)[None, :]  # (1, G)
    psi1 = t1 + alpha[:, :1]
    j2 = ell[:, :1, None] * np.stack([np.cos(psi1), np.sin(psi1)], axis=-1)  # (N, G, 2)
    d = np.asarray(targets, float)[:, None, :] - j2
    r2 = np.sum(d * d, axis=-1)
    l2, l3 = ell[:, 1:2], ell[:, 2:3]
    c = (r2 - l2 * l2 - l3 * l3) / (2.0 * l2 * l3)
    out = []
    for sign in (1.0, -1.0):
        with np.errstate(invalid="ignore"):
            q = sign * np.arccos(np.where(np.abs(c) <= 1.0, c, np.nan))
        psi2 = np.arctan2(d[..., 1], d[..., 0]) - np.arctan2(l3 * np.sin(q), l2 + l3 * np.cos(q))
        psi3 = psi2 + q
        phi1 = np.broadcast_to(t1, psi2.shape)
        phi2, phi3 = psi2 - alpha[:, 1:2], psi3 - alpha[:, 2:3]
        theta2 = phi2 - phi1 - s[:, :1]
        theta3 = phi3 - phi2 - s[:, 1:2]
        out.append(np.stack([phi1, _wrap(theta2), _wrap(theta3)], axis=-1))
    return np.concatenate(out, axis=1)


def _depths(prep, theta, stations, w, slope, beyond_tip: bool = False) -> np.ndarray:
    """(...) summed depth (m) beyond 1 µm of the links of configurations ``theta`` (..., 3) rad,
    with deflections ``w`` (..., n, S) m at ``stations`` (n, S) m and end slopes ``slope``
    (..., n) rad (broadcast against each other). ``beyond_tip``: the last link's depth counts
    only beyond the tip's own (the tip's path is the path's, not the self-motion's)."""
    s = prep.scenario
    with jax.enable_x64(True):
        pts = np.asarray(ck.body_points(theta, s.arm.lengths, stations, w, slope))
    parts = tuple(pts[..., j, :, :] for j in range(s.arm.n))
    radii = link_radii(s)
    if beyond_tip:
        parts, radii = parts + (pts[..., -1, -1:, :],), radii + radii[-1:]
    sd = geometry.body_clearances(evaluate.exact_shapes(s.obstacles), parts, radius=radii)
    if beyond_tip:
        tip = np.maximum(-sd[..., -1], 0.0)
        sd = sd[..., :-1]
        sd[..., -1] += tip  # what the link enters beyond the tip
    return np.sum(np.maximum(-sd - CLEAR_TOLERANCE, 0.0), axis=(-2, -1))


def _violation(prep, theta: np.ndarray, stations, w) -> np.ndarray:
    """(N, C) summed depth (m) beyond 1 µm of every candidate's links (NaN candidates: inf);
    ``stations`` (n, S) m and ``w`` (N, n, S) m as :func:`.chain_body.station_deflection`'s."""
    ok = np.isfinite(theta).all(axis=-1)
    th = np.where(ok[..., None], theta, 0.0)
    v = _depths(prep, th, stations, np.asarray(w)[:, None], prep.end_slope[:, None])
    return np.where(ok, v, np.inf)


def _steps(prev, here) -> np.ndarray:
    """(P, C) wrapped squared joint steps from every ``prev`` (P, 3) to every ``here`` (C, 3)."""
    step = np.zeros((prev.shape[0], here.shape[0]))
    for j in range(3):  # (P, C) without a (P, C, 3) temporary
        d = here[None, :, j] - prev[:, None, j]
        d -= 2.0 * np.pi * np.rint(d / (2.0 * np.pi))
        step += d * d
    return step


def viterbi(here, first, depth, forbidden=None, memo=None, start=1):
    """The sequence of least Σ‖θ_k − θ_{k−1}‖² + DEPTH_COST·Σ v_k, without forbidden transitions.

    Args:
      here: N arrays (C_k, 3) rad, the candidates at each sample; first: (C_0,) the cost of
        each first candidate (its step from θ0 and its depth's); depth: N arrays (C_k,) m.
      forbidden: {k: (rows, cols)}: transitions k−1 → k (indices into ``here[k−1]``, ``here[k]``)
        of cost +inf. Where they leave no candidate at k reachable, that stretch keeps every
        transition (today's rule) and k is in ``fell``.
      memo, start: the ``(costs, back, fell)`` of an earlier call (updated in place), its
        ``forbidden`` changed at samples ≥ ``start`` only: the recursion restarts there.

    Returns:
      ``(pick, memo)``: pick (N,) indices into each ``here[k]``; memo (costs, back, fell).
    """
    forbidden = forbidden or {}
    costs, back, fell = memo if memo is not None else ([first], [None], set())
    del costs[start:], back[start:]
    fell = {k for k in fell if k < start}
    for k in range(start, len(here)):
        total = costs[k - 1][:, None] + _steps(here[k - 1], here[k])
        if k in forbidden:
            kept = total.copy()
            total[forbidden[k]] = np.inf
            if not np.isfinite(total).any():  # no clear transition left: today's rule here
                total = kept
                fell.add(k)
        back.append(np.argmin(total, axis=0))
        costs.append(total[back[k], np.arange(here[k].shape[0])] + DEPTH_COST * depth[k])
    pick = np.zeros(len(here), np.int64)
    pick[-1] = int(np.argmin(costs[-1]))
    for k in range(len(here) - 1, 0, -1):
        pick[k - 1] = back[k][pick[k]]
    return pick, (costs, back, fell)


def _travel(prep, w, k, a, d) -> np.ndarray:
    """(T,) m, a bound on how far any point of the body moves over transitions k → k+1 from
    ``a`` by ``d`` (T, 3) rad (module docstring): Σ_l |Δφ_l|·ℓ_l + max_x |Δw_l(x)|."""
    lengths = np.asarray(prep.scenario.arm.lengths, float)
    ds = prep.end_slope[k + 1] - prep.end_slope[k]  # (T, n)
    turn = np.cumsum(d, axis=-1)
    turn[:, 1:] += np.cumsum(ds[:, :-1], axis=-1)  # Δφ_l = Σ_{i≤l} Δθ_i + Σ_{i<l} Δs_i
    reach = np.hypot(lengths[None, :], np.maximum(np.abs(w[k]), np.abs(w[k + 1])).max(axis=-1))
    return np.sum(np.abs(turn) * reach + np.abs(w[k + 1] - w[k]).max(axis=-1), axis=-1)


def between(prep, stations, w, k, a, b, fractions=None) -> np.ndarray:
    """The largest summed depth (m) beyond 1 µm at the check points of transitions k → k+1.

    Args:
      k: (T,) samples; a, b: (T, 3) rad, the configurations at k and k+1 (joined by the wrapped
        step); ``stations``, ``w`` as :func:`clear_path`'s.
      fractions: the check points s ∈ (0, 1) of every transition; None: s = i/m, i < m, with m
        the least multiple of 4 whose sub-steps move the body at most :data:`CHECK_STEP`.

    Returns:
      (T,) m, 0 where every check point is clear.
    """
    k, a = np.asarray(k, np.int64), np.asarray(a, float)
    d = _wrap(np.asarray(b, float) - a)
    if fractions is None:
        m = 4 * np.maximum(np.ceil(_travel(prep, w, k, a, d) / (4.0 * CHECK_STEP)), 1.0)
        m = m.astype(np.int64)
        owner = np.repeat(np.arange(k.size), m - 1)
        first = np.cumsum(m - 1) - (m - 1)
        frac = (np.arange(owner.size) - first[owner] + 1) / m[owner]
    else:
        owner = np.repeat(np.arange(k.size), len(fractions))
        frac = np.tile(np.asarray(fractions, float), k.size)
    kk = k[owner]
    th = a[owner] + frac[:, None] * d[owner]
    ww = w[kk] + frac[:, None, None] * (w[kk + 1] - w[kk])
    sl = prep.end_slope[kk] + frac[:, None] * (prep.end_slope[kk + 1] - prep.end_slope[kk])
    v = np.empty(owner.size)
    for lo in range(0, owner.size, _CHUNK):  # one shape: the kinematics compile once
        part = slice(lo, min(lo + _CHUNK, owner.size))
        pad = ((0, _CHUNK - (part.stop - lo)),)
        args = [np.pad(x[part], pad + ((0, 0),) * (x.ndim - 1), mode="edge")
                for x in (th, ww, sl)]
        v[part] = _depths(prep, args[0], stations, *args[1:], True)[: part.stop - lo]
    out = np.zeros(k.size)
    np.maximum.at(out, owner, v)
    return out


def _band(keep, grid, c, width) -> np.ndarray:
    """Indices into ``keep`` (a sample's reachable candidates, sorted) of candidate c's θ1-grid
    neighbours within ``width`` steps, on its elbow sign."""
    sign, t = divmod(int(c), grid)
    near = np.unique(sign * grid + (t + np.arange(-width, width + 1)) % grid)
    at = np.searchsorted(keep, near)
    hit = (at < keep.size) & (keep[np.minimum(at, keep.size - 1)] == near)
    return at[hit]


def _arrays(forbidden) -> dict:
    """{k: (rows, cols)} of :func:`viterbi` from {k: set of pairs}."""
    return {k: tuple(np.array(sorted(p)).T) for k, p in forbidden.items()}


def _stretches(forbidden, bad) -> list:
    """The samples t of the runs of consecutive forbidden transitions t−1 → t that hold a
    transition k → k+1 in ``bad`` (none if ``bad`` is empty)."""
    out = set()
    for k in bad:
        lo = hi = k + 1
        while lo - 1 in forbidden:
            lo -= 1
        while hi + 1 in forbidden:
            hi += 1
        out.update(t for t in range(lo, hi + 1) if t in forbidden)
    return sorted(out)


def clear_path(prep, stations, w, grid: int = GRID) -> LookAhead:
    """The look-ahead path of a prepared three-link chain scenario (module docstring).

    ``stations`` (n, S) m and ``w`` (N, n, S) m: each link's stations and its deflection there
    at every sample (:func:`.chain_body.station_deflection`, the planner's own).

    Raises:
      ValueError: the chain has not three links, or a point is out of reach from every θ1
        (the oracle's reach check names such points first).
    """
    s = prep.scenario
    if s.arm.n != 3:
        raise ValueError(f"the look-ahead is for chains of 3 links, got {s.arm.n}")
    cand = candidates(prep.targets, s.arm.lengths, prep.end_w, prep.end_slope, grid)
    v = _violation(prep, cand, stations, w)
    keep = [np.flatnonzero(np.isfinite(v[k])) for k in range(cand.shape[0])]  # reachable
    for k, idx in enumerate(keep):
        if idx.size == 0:
            raise ValueError(f"the look-ahead found no configuration reaching path point {k}")
    theta0 = np.asarray(s.theta0, float)
    here = [cand[k, keep[k]] for k in range(cand.shape[0])]
    depth = [v[k, keep[k]] for k in range(cand.shape[0])]
    first = np.sum(_wrap(here[0] - theta0) ** 2, axis=-1) + DEPTH_COST * depth[0]
    pick, memo = viterbi(here, first, depth)
    n = cand.shape[0] - 1  # transitions
    forbidden: dict[int, set] = {}  # k: the pairs (i, j) of transitions k−1 → k found inside
    tries: dict[int, int] = {}  # k: rounds in which transition k → k+1 was found inside
    checked: dict[tuple, float] = {}  # (k, i, j): transition k → k+1's depth at its check points

    def inside():  # the chosen transitions found inside (each checked once: lazily)
        ks = [k for k in range(n) if (k, pick[k], pick[k + 1]) not in checked]
        if ks:
            u = between(prep, stations, w, ks, np.array([here[k][pick[k]] for k in ks]),
                        np.array([here[k + 1][pick[k + 1]] for k in ks]))
            checked.update({(k, pick[k], pick[k + 1]): x for k, x in zip(ks, u, strict=True)})
        return [k for k in range(n) if checked[k, pick[k], pick[k + 1]] > 0.0
                and depth[k][pick[k]] == 0.0 and depth[k + 1][pick[k + 1]] == 0.0
                and k + 1 not in memo[2]]

    rounds, bad = 1, inside()
    while bad and rounds < MAX_ROUNDS:
        screen = []  # (k, i, j): the neighbours of transitions found inside, to screen
        for k in bad:
            forbidden.setdefault(k + 1, set()).add((pick[k], pick[k + 1]))
            width = SCREEN << min(tries.get(k, 0), SCREEN_DOUBLINGS)
            tries[k] = tries.get(k, 0) + 1
            screen += [(k, i, j) for i in _band(keep[k], grid, keep[k][pick[k]], width)
                       for j in _band(keep[k + 1], grid, keep[k + 1][pick[k + 1]], width)
                       if (i, j) not in forbidden[k + 1]]
        if screen:  # at s = 1/4, 1/2, 3/4: check points of every transition (m = 4, 8, …)
            u = between(prep, stations, w, [k for k, _, _ in screen],
                        np.array([here[k][i] for k, i, _ in screen]),
                        np.array([here[k + 1][j] for k, _, j in screen]), (0.25, 0.5, 0.75))
            for (k, i, j), x in zip(screen, u, strict=True):
                if x > 0.0:
                    forbidden[k + 1].add((int(i), int(j)))
        pick, memo = viterbi(here, first, depth, _arrays(forbidden), memo, min(bad) + 1)
        rounds, bad = rounds + 1, inside()
    drop = _stretches(forbidden, bad)
    if drop:  # the rounds ran out: those stretches keep every transition (today's rule)
        for t in drop:
            del forbidden[t]
        pick, memo = viterbi(here, first, depth, _arrays(forbidden), memo, min(drop))
        rounds += 1
        inside()  # check what it chose
    gaps = np.array([checked[k, pick[k], pick[k + 1]] for k in range(n)])
    vs = np.array([depth[k][pick[k]] for k in range(n + 1)])
    pick = np.array([keep[k][pick[k]] for k in range(cand.shape[0])])
    theta = cand[np.arange(cand.shape[0]), pick]
    out, last = np.empty_like(theta), theta0
    for k in range(theta.shape[0]):  # continuous from θ0
        last = last + _wrap(theta[k] - last)
        out[k] = last
    steps = np.diff(np.concatenate([theta0[None], out]), axis=0)
    unclear = int(np.sum((gaps > 0.0) & (vs[:-1] == 0.0) & (vs[1:] == 0.0)))
    return LookAhead(out, vs, np.sum(steps**2, axis=-1), gaps, unclear, rounds)
