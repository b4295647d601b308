"""The compiled core of the planner for chains of n links: GA + refinement per path point.

Per point k (DESIGN §4 and §10; the paper's references [1, 2] for redundant arms): a GA over the n
joint angles on F = C1·Ee + C2·Dj (paper eqs. 12–14) in the box θ_{k−1} ± π, then a compass-poll
pattern search from the GA's best, kept only if it lowers Ee (MATLAB's ``HybridFcn``). The loop
over points is one ``lax.scan``, as in :mod:`flexgps.planning._core` (the two-link core, which the
paper's arm keeps).

With n > 2 joints the arm has a self-motion at every point, and the pattern search's objective
decides whether the GA's choice along it survives (:data:`REFINEMENTS`):

* ``"anchored"`` (default): Ee(θ) + μ‖θ − θ_GA‖². Ee is a norm, so this is an exact penalty: for
  μ below σ_min(J)/(2‖θ* − θ_GA‖) its minimiser tracks exactly (Ee = 0) and is the point of the
  self-motion manifold nearest the GA's best — the error is removed, the GA's choice (what C1 and
  C2 did) is kept. μ = :data:`ANCHOR_WEIGHT` m/rad²; a MATLAB-size first poll of 1 rad then costs
  μ·1 rad² = 1 m, so the polls no longer jump along the self-motion.
* ``"displacement"``: Ee + μ‖θ − θ_{k−1}‖², the same exact penalty anchored at the previous
  point: it pulls towards the minimum-displacement solution instead of keeping the GA's choice.
* ``"fitness"``: the GA's own objective C1·Ee + C2·Dj: refines towards the objective's minimiser,
  the locally minimum-displacement solution wherever C1 is large enough that exact tracking is
  optimal (for small C1 the refinement stops short of the path: measured 0.47 m at C1 = 0.1).
* ``"paper"``: Ee alone, the paper's literal hybrid: its polls move freely along the self-motion
  and may erase the GA's choice (DESIGN §10 measured ΣDj 3.8–5.2 rad² against 0.82 on a
  0.4/0.35/0.3 m chain; on three-link-line it costs less: 1.22–1.43× the oracle's at C1 = 0.1
  from the GA's best alone, against 1.09–1.20× anchored from 4 starts; README).

Every refinement runs from the GA's best and its ``ps_starts − 1`` next elites (vmapped); the
results compete on the GA's fitness F, which is itself a tie-break along the self-motion. The
refinements that must track exactly add a plain Ee search from the GA's best as a fallback.

With the body rule (``ChainProblem.body``, ``[avoidance] body = "self-motion"``,
:mod:`flexgps.planning.chain_body`) the GA's fitness and the error the results are ranked by
gain the feasibility penalty, the pattern search's objectives its smooth form, and the previous
point's angles are one more start. With a look-ahead path (three links,
:mod:`flexgps.planning.chain_lookahead`) its configuration is a start too and anchors every
start, and the results that track and are clear compete on their distance to it, not on F.

:func:`chain_plan_arrays` is pure and takes only a key, a :class:`ChainProblem` pytree and static
options, so a sweep vmaps it over keys and weights.
"""

from __future__ import annotations

import collections
from typing import NamedTuple

import jax
import jax.numpy as jnp

from flexgps.optim import ga
from flexgps.optim import pattern_search as ps
from flexgps.physics import chain_kinematics as ck
from flexgps.planning import chain_body
from flexgps.planning._core import PointTrace, _window, point_trace
from flexgps.planning.fitness import nan_to_inf
from flexgps.planning.options import REFINEMENTS, PlannerOptions

__all__ = [
    "ANCHOR_WEIGHT",
    "REFINEMENTS",
    "ChainProblem",
    "chain_plan_arrays",
    "joint_displacement",
    "point_fitness",
    "tracking_error",
]

#: μ of the ``"anchored"`` refinement, m/rad². Exact tracking needs 2μ‖θ* − θ_GA‖ < σ_min(J):
#: with the GA's best within ~0.01 rad of the manifold and σ_min ~ 0.1 m/rad away from
#: singularities, μ = 1 keeps a factor of 5.
ANCHOR_WEIGHT = 1.0
#: Above this error of a start (m) its μ shrinks as ANCHOR_ERROR/Ee: a start Ee off the path is
#: ~Ee/σ rad from it, so 2μ‖θ* − θ_start‖ stays ~2·ANCHOR_WEIGHT·ANCHOR_ERROR/σ whatever Ee
#: (measured: with the paper's θ0 off the path start, C1 = 0.3 leaves the GA's best 0.88 m off
#: the first point, where μ = 1 stopped 18 mm short).
ANCHOR_ERROR = 0.01
#: The floor of the error (m) below which a refined point "tracks" (as
#: :data:`flexgps.planning.evaluate.ERROR_FLOOR_M`, the plans' warning threshold).
TRACKED_M = 1e-4

#: How often :func:`chain_plan_arrays` has been traced, per options.
TRACES: collections.Counter = collections.Counter()


class ChainProblem(NamedTuple):
    """The numeric inputs of :func:`chain_plan_arrays` (a pytree; vmap over any leaf).

    N path points, n links.
    """

    targets: jax.Array  # (N, 2) m, desired tip positions p_k
    end_w: jax.Array  # (N, n) m, every link's end deflection w_j(L_j, t_k)
    end_slope: jax.Array  # (N, n) rad, every link's end slope w_j'(L_j, t_k)
    theta0: jax.Array  # (n,) rad, the "previous" angles of point 0
    c1: jax.Array  # () weight of Ee (C2 = 1 − C1), paper eq. 12
    lengths: jax.Array  # (n,) m
    anchor: jax.Array  # () m/rad², μ of the anchored refinement
    ga_params: ga.GAParams
    #: the body constraint (``body = "self-motion"``), or None: only the tip avoids obstacles
    body: chain_body.ChainBody | None = None


def tracking_error(theta, target, end_w, end_slope, lengths) -> jax.Array:
    """Ee = ‖p(θ; w_k, s_k) − p_k‖, m (eq. 13 for one point), for ``theta`` of shape (..., n)."""
    tip = ck.tip_position(theta, lengths, end_w, end_slope)
    d = tip - jnp.broadcast_to(target, tip.shape)
    return nan_to_inf(jnp.sqrt(jnp.sum(d * d, axis=-1)))


def joint_displacement(theta, theta_prev) -> jax.Array:
    """Dj = ‖θ − θ_{k−1}‖², rad² (eq. 14 for one step), over the last axis."""
    d = theta - jnp.broadcast_to(theta_prev, theta.shape)
    return nan_to_inf(jnp.sum(d * d, axis=-1))


def point_fitness(theta, target, theta_prev, end_w, end_slope, c1, lengths) -> jax.Array:
    """F = C1·Ee + (1 − C1)·Dj at one path point (eq. 12), ``theta`` (..., n) -> (...)."""
    ee = tracking_error(theta, target, end_w, end_slope, lengths)
    return nan_to_inf(c1 * ee + (1 - c1) * joint_displacement(theta, theta_prev))


def _ps_window(x, options: PlannerOptions):
    if options.window == "relative":
        return x - jnp.pi, x + jnp.pi
    half = jnp.full_like(x, jnp.pi)
    return -half, half


def _refine(objective, fitness, ee, res, options: PlannerOptions, refinement: str, e_tol,
            prev=None, reference=None):
    """Pattern searches from the GA's best and its next ``ps_starts − 1`` elites (vmapped).

    ``objective(x0, plain)`` gives each start its batched objective (the anchor is the start
    itself; ``plain`` asks for Ee alone). The refinements that must track exactly ('anchored',
    'displacement') add one plain Ee search from the GA's best, a fallback: the results that
    track (Ee ≤ ``e_tol``) compete on the GA's fitness F (what the user weighted), the GA's
    best first on ties; if none does, the lowest Ee wins. ``evaluations`` counts every start's.
    ``prev`` (the previous point's angles, given under the body constraint) is one more start:
    clear at the previous target, it is where a body sliding along an obstacle continues from.
    ``reference`` (the look-ahead's configuration, :mod:`.chain_lookahead`) is one more start,
    and the results that track then compete on their distance to it instead of on F.
    """
    k = options.ps_starts
    order = jnp.argsort(res.scores)
    starts = jnp.concatenate([res.x[None], res.population[order[: k - 1]]], axis=0)
    if prev is not None:
        starts = jnp.concatenate([starts, prev[None]], axis=0)
    if reference is not None:
        starts = jnp.concatenate([starts, reference[None]], axis=0)
    plain = jnp.zeros((starts.shape[0],), bool)
    if refinement in ("anchored", "displacement"):
        starts = jnp.concatenate([starts, res.x[None]], axis=0)
        plain = jnp.concatenate([plain, jnp.ones((1,), bool)])

    def one(x0, flag):
        lo, hi = _ps_window(x0, options)
        return ps.run(objective(x0, flag), x0, lo, hi, options.pattern_search)

    runs = jax.vmap(one)(starts, plain)
    errors = ee(runs.x)
    tracked = errors <= e_tol
    rank = (fitness(runs.x) if reference is None
            else jnp.sum((runs.x - reference[None]) ** 2, axis=-1))
    score = jnp.where(jnp.any(tracked), jnp.where(tracked, rank, jnp.inf), errors)
    best = jnp.argmin(score)
    chosen = jax.tree_util.tree_map(lambda a: a[best], runs)
    return chosen._replace(evaluations=jnp.sum(runs.evaluations).astype(chosen.evaluations.dtype))


def _sequential(key, problem: ChainProblem, options: PlannerOptions, refinement: str):
    targets, end_w, end_slope = problem.targets, problem.end_w, problem.end_slope
    c1, lengths, anchor, ga_params = problem.c1, problem.lengths, problem.anchor, problem.ga_params
    scene = problem.body
    keys = jax.random.split(key, targets.shape[0])
    # "Tracks" for the fallback: the plan's warning threshold (evaluate.error_threshold).
    e_tol = jnp.maximum(TRACKED_M, 100.0 * options.pattern_search.mesh_tolerance * jnp.sum(lengths))
    stations_w = jnp.zeros(targets.shape[:1]) if scene is None else scene.w
    lookahead = scene is not None and scene.reference is not None
    references = scene.reference if lookahead else jnp.zeros(targets.shape[:1])

    def body(prev, inputs):
        k_key, target, w, s, ws, ref = inputs
        lower, upper = _window(prev, options)

        def pen(x):  # the body constraint's ranking (chain_body): 0 without it or where clear
            return 0.0 if scene is None else chain_body.penalty(x, lengths, scene, ws, s)

        def smooth(x):  # ... and its smooth form, for the pattern search's polls
            return 0.0 if scene is None else chain_body.smooth_penalty(x, lengths, scene, ws, s)

        def f_plain(x):
            return point_fitness(x, target, prev, w, s, c1, lengths)

        def f_ga(x):
            return f_plain(x) + pen(x)

        def ee_plain(x):
            return tracking_error(x, target, w, s, lengths)

        def ee(x):  # the error as the refinement ranks it: behind every clear point if not
            return ee_plain(x) + pen(x)

        def objective(x0, plain):
            if refinement == "paper":
                return lambda x: ee_plain(x) + smooth(x)
            if refinement == "fitness":
                return lambda x: f_plain(x) + smooth(x)
            if refinement == "displacement":
                mu = jnp.where(plain, 0.0, anchor)
                return lambda x: ee_plain(x) + smooth(x) + mu * joint_displacement(x, prev)
            mu = anchor * jnp.minimum(1.0, ANCHOR_ERROR / jnp.maximum(ee_plain(x0), ANCHOR_ERROR))
            mu = jnp.where(plain, 0.0, mu)
            at = ref if lookahead else x0  # the look-ahead anchors every start
            return lambda x: ee_plain(x) + smooth(x) + mu * joint_displacement(x, at)

        res = ga.run(k_key, f_ga, lower, upper, options.ga, ga_params)
        ga_err = ee_plain(res.x)
        ga_dj = joint_displacement(res.x, prev)
        if options.hybrid:
            pres = _refine(objective, f_ga, ee, res, options, refinement, e_tol,
                           None if scene is None else prev, ref if lookahead else None)
            err = ee_plain(pres.x)
            improved = ee(pres.x) < ee(res.x)
            if lookahead:  # a result that tracks near the look-ahead beats the GA's
                improved = improved | (ee(pres.x) <= e_tol)
            trace = point_trace(res, ga_err, ga_dj, pres, jnp.where(improved, err, ga_err),
                                improved)
        else:
            trace = point_trace(res, ga_err, ga_dj)
        theta = trace.theta
        return theta, trace

    _, trace = jax.lax.scan(body, problem.theta0,
                            (keys, targets, end_w, end_slope, stations_w, references))
    return trace


def chain_plan_arrays(key, problem: ChainProblem, options: PlannerOptions) -> PointTrace:
    """The compiled core of the chain planner: pure, traceable, vmappable over key and problem.

    Args:
      key: PRNG key; point k uses the k-th of ``jax.random.split(key, N)``.
      problem: :class:`ChainProblem`.
      options: :class:`PlannerOptions` (static; ``method`` must be 'sequential'; its
        ``refinement`` picks the pattern search's objective, :data:`REFINEMENTS`).

    Returns:
      :class:`~flexgps.planning._core.PointTrace` with leading axis N; angles (N, n).
    """
    if options.method != "sequential":
        raise ValueError(
            f"the chain planner is sequential (per point); got method {options.method!r}"
        )
    TRACES[options] += 1
    return _sequential(key, problem, options, options.refinement)
