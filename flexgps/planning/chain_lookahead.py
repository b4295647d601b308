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

The planner then refines this path point by point (:mod:`flexgps.planning.chain_core`): the
look-ahead's configuration starts the pattern search and anchors it, and wins among the results
that track and are clear. The cost is O(N·(2·GRID)²), over the reachable candidates: measured
at 51 samples, 1.2 s on this machine's 2 cores (warm). For n ≥ 4 the family is
(n − 2)-dimensional and a grid over it does not scale: those chains keep the per-point rule.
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

__all__ = ["DEPTH_COST", "GRID", "LookAhead", "clear_path", "candidates"]

#: θ1 values over a full turn (0.5°): the look-ahead's θ1 is within 0.25° of the optimum's,
#: which the refinement then polishes.
GRID = 720
#: Cost of a metre of summed depth against rad² of joint steps: 1 mm inside weighs as much as a
#: 3.2 rad joint step (a whole path's ΣDj is ~0.1–1 rad²), so it is only taken where no
#: candidate is clear.
DEPTH_COST = 1e4


class LookAhead(NamedTuple):
    """The look-ahead path (N samples, n = 3 links)."""

    theta: np.ndarray  # (N, 3) rad, continuous from θ0 (no wrap between samples)
    violation: np.ndarray  # (N,) m, its summed depth beyond 1 µm at each sample (0: clear)
    dj: np.ndarray  # (N,) rad², its joint steps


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


def _violation(prep, theta: np.ndarray, stations, w) -> np.ndarray:
    """(N, C) summed depth (m) beyond 1 µm of every candidate's links (NaN candidates: inf);
    ``stations`` (n, S) m and ``w`` (N, n, S) m as :func:`.chain_body.station_deflection`'s."""
    s = prep.scenario
    lengths = s.arm.lengths
    with jax.enable_x64(True):
        ok = np.isfinite(theta).all(axis=-1)
        th = np.where(ok[..., None], theta, 0.0)
        pts = np.asarray(ck.body_points(th, lengths, stations, np.asarray(w)[:, None],
                                        prep.end_slope[:, None]))
    parts = tuple(pts[..., j, :, :] for j in range(lengths.shape[0]))
    sd = geometry.body_clearances(evaluate.exact_shapes(s.obstacles), parts, radius=link_radii(s))
    v = np.sum(np.maximum(-sd - CLEAR_TOLERANCE, 0.0), axis=(-2, -1))
    return np.where(ok, v, np.inf)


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
    here = cand[0, keep[0]]
    cost = np.sum(_wrap(here - theta0) ** 2, axis=-1) + DEPTH_COST * v[0, keep[0]]
    back = [None]
    for k in range(1, cand.shape[0]):
        prev, here = here, cand[k, keep[k]]
        step = np.zeros((prev.shape[0], here.shape[0]))
        for j in range(3):  # (C, C) without a (C, C, 3) temporary
            d = here[None, :, j] - prev[:, None, j]
            d -= 2.0 * np.pi * np.rint(d / (2.0 * np.pi))
            step += d * d
        total = cost[:, None] + step
        back.append(np.argmin(total, axis=0))
        cost = total[back[k], np.arange(here.shape[0])] + DEPTH_COST * v[k, keep[k]]
    pick = np.zeros(cand.shape[0], np.int64)
    pick[-1] = int(np.argmin(cost))
    for k in range(cand.shape[0] - 1, 0, -1):
        pick[k - 1] = back[k][pick[k]]
    pick = np.array([keep[k][pick[k]] for k in range(cand.shape[0])])
    theta = cand[np.arange(cand.shape[0]), pick]
    out, last = np.empty_like(theta), theta0
    for k in range(theta.shape[0]):  # continuous from θ0
        last = last + _wrap(theta[k] - last)
        out[k] = last
    steps = np.diff(np.concatenate([theta0[None], out]), axis=0)
    return LookAhead(out, v[np.arange(v.shape[0]), pick], np.sum(steps**2, axis=-1))
