"""The chain planner's body constraint: the self-motion keeps every link clear (issue 13).

With ``[avoidance] body = "self-motion"`` the planner of a chain of n > 2 links keeps its whole
body (every link, flexible links as their deflected curves under the sampling model, thickened
by ``link_radius``) out of the obstacles at every sample, using the self-motion: at a path point
the arm's configurations that put the tip on the path form an (n − 2)-dimensional family, and
the GA and the pattern search choose among them one that is clear.

How it enters the search: Deb's feasibility rules, as a penalty (as MATLAB's ``ga`` does with
its "penalty" nonlinear-constraint algorithm, and as :func:`flexgps.planning.fitness
.branch_penalty` does for the two-link arm's elbow branch). A configuration's violation

    v(θ) = Σ_obstacles Σ_links max(0, −sd_link,obstacle(θ) − CLEAR_TOLERANCE)   (m)

is the summed depth of every link inside every (inflated) obstacle, exact for segments and
polylines (:mod:`flexgps.geometry._traced`), beyond the 1 µm within which a link counts as clear
(:data:`flexgps.planning.branches.CLEAR_TOLERANCE`: the last link ends at the tip, which sits on
the pushed-out boundary up to its tracking error). The objective of both the GA (F = C1·Ee + C2·Dj)
and the pattern search (their Ee-based objectives) gains

    P(θ) = BODY_PENALTY + BODY_SLOPE·v(θ)   where v > 0,   0 where v = 0 (exactly),

so every infeasible configuration ranks behind every feasible one (F < BODY_PENALTY inside the
search window: Ee ≤ the reach, Dj ≤ n·π²), infeasible ones rank by their depth (the search
moves out of the obstacle before it tracks), and feasible ones by the user's fitness alone.
With the default ``body = "report"`` the term is not compiled at all. Why a penalty and not a
repair or a projection: the GA's operators stay box-bounded and unconstrained, the pattern
search's polls stay a compass poll, and one extra term of exact geometry per evaluation is the
whole cost (P links × M obstacles segment distances; a disk is ~10 flops per segment).

Per point the rule is greedy, as the planner is, and it walks into dead ends where the family
of clear configurations near the previous one ends. For three links the look-ahead
(:mod:`.chain_lookahead`) plans the self-motion for the whole path first, and the per-point
search refines it (``ChainBody.reference``); longer chains keep the greedy rule. The coupled
judge's fine grid says whether the body between the samples is clear too.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from flexgps.geometry._traced import obstacle_arrays, traced_body_clearances
from flexgps.physics import chain_deflection
from flexgps.physics import chain_kinematics as ck
from flexgps.planning import chain_lookahead, evaluate
from flexgps.planning.branches import CLEAR_TOLERANCE
from flexgps.planning.scenarios import link_radii

__all__ = ["BODY_PENALTY", "BODY_SLOPE", "BODY_STATIONS", "BODY_STIFFNESS", "ChainBody",
           "body_arrays", "penalty", "smooth_penalty", "station_deflection",
           "violation"]

#: The constant part of the penalty: above any feasible F in the search window (as
#: :data:`flexgps.planning.fitness.BRANCH_PENALTY`).
BODY_PENALTY = 100.0
#: Penalty per metre of summed depth, 1/m: 1 mm inside costs 1, so infeasible configurations
#: are told apart at float32's resolution of 100 + v·1000 (~1e-5, i.e. 10 nm of depth).
BODY_SLOPE = 1000.0
#: K of the pattern search's quadratic penalty K·v², 1/m: its minimiser on the constraint sits
#: ~|∇Ee|/(2K·|∇v|) ≈ 0.5 µm deep, inside the 1 µm a link counts as clear.
BODY_STIFFNESS = 1e6
#: Vertices of each link's polyline in the fitness: a chord over h = L/8 is off the curve by at
#: most κh²/8; for the paper's beam under its sampling models (tip deflection ≤ 1e-5 m) that is
#: below 1e-7 m. The plan's own clearance (``chain_plan.STATIONS`` vertices) checks it.
BODY_STATIONS = 9


class ChainBody(NamedTuple):
    """The body constraint's arrays (a pytree; N samples, n links, S stations, M obstacles)."""

    obstacles: tuple  # M records of flexgps.geometry._traced.obstacle_arrays (exact shapes)
    stations: jax.Array  # (n, S) m, along each link from its joint
    w: jax.Array  # (N, n, S) m, each link's deflection at its stations at every sample
    radii: jax.Array  # (n,) m, each link's half-thickness
    #: (N, n) rad, the look-ahead path (:mod:`.chain_lookahead`, three links), or None
    reference: jax.Array | None = None


def station_deflection(prep) -> tuple[np.ndarray, np.ndarray]:
    """Each link's :data:`BODY_STATIONS` stations (n, S) m and its deflection there under the
    sampling model at every sample (N, n, S) m: the body the fitness and the look-ahead see."""
    lengths = prep.scenario.arm.lengths
    stations = np.linspace(0.0, 1.0, BODY_STATIONS)[None, :] * lengths[:, None]
    with jax.enable_x64(True):
        w = np.asarray(chain_deflection.body_deflection(prep.deflection, stations, prep.t))
    return stations, w


def body_arrays(prep, dtype) -> ChainBody:
    """The :class:`ChainBody` of a prepared chain scenario (host side, before jit)."""
    s = prep.scenario
    stations, w = station_deflection(prep)
    return ChainBody(
        obstacles=obstacle_arrays(evaluate.exact_shapes(s.obstacles), dtype),
        stations=jnp.asarray(stations, dtype),
        w=jnp.asarray(w, dtype),
        radii=jnp.asarray(link_radii(s), dtype),
        reference=(jnp.asarray(chain_lookahead.clear_path(prep, stations, w).theta, dtype)
                   if s.arm.n == 3 else None),
    )


def violation(theta, lengths, body: ChainBody, w, end_slope, tolerance=CLEAR_TOLERANCE):
    """v(θ): the summed depth (m, ≥ 0) of every link in every obstacle at one sample.

    Args:
      theta: (..., n) rad; lengths: (n,) m; body: the scene (its ``w`` is not used here).
      w: (n, S) this sample's deflections at ``body.stations``, m; end_slope: (n,) rad.
      tolerance: depth (m) within which a link counts as clear.

    Returns:
      (...) m; 0 exactly where the body is clear.
    """
    pts = ck.body_points(theta, lengths, body.stations, w, end_slope)  # (..., n, S, 2)
    parts = [pts[..., j, :, :] for j in range(pts.shape[-3])]
    sd = traced_body_clearances(body.obstacles, parts, body.radii)  # (..., M, n)
    return jnp.sum(jnp.maximum(-sd - tolerance, 0.0), axis=(-2, -1))


def smooth_penalty(theta, lengths, body: ChainBody, w, end_slope) -> jax.Array:
    """K·v(θ)², the pattern search's form of the constraint (module docstring), m; its depth
    counts from 1 µm outside the obstacle (not 1 µm inside), so its minimiser, ~0.5 µm below
    that, is clear."""
    v = violation(theta, lengths, body, w, end_slope, -CLEAR_TOLERANCE)
    return BODY_STIFFNESS * v * v


def penalty(theta, lengths, body: ChainBody, w, end_slope) -> jax.Array:
    """P(θ) (module docstring): 0 where the body is clear, BODY_PENALTY + BODY_SLOPE·v else."""
    v = violation(theta, lengths, body, w, end_slope)
    return jnp.where(v > 0.0, BODY_PENALTY + BODY_SLOPE * v, 0.0).astype(v.dtype)
