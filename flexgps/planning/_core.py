"""The compiled core of the Generalized Pattern Search planner: GA + pattern search along a path.

Per point k = 1..n (DESIGN §4, the paper's method, ``method="sequential"``): a GA on
F = C1·Ee + C2·Dj (paper eqs. 12–14) in the box θ_{k−1} ± π, then a compass-poll pattern search
on Ee alone (eq. 15) from the GA's best, kept only if it lowers Ee (MATLAB's ``HybridFcn``). The
loop over points is one ``lax.scan``, so every point's GA runs without returning to Python.
``method="whole-path"`` optimises all 2n angles at once on the summed fitness.

:func:`plan_arrays` is pure and takes only a key, a :class:`Problem` pytree and static options,
so a sweep vmaps it over keys and weights.
"""

from __future__ import annotations

import collections
from typing import NamedTuple

import jax
import jax.numpy as jnp

from flexgps.optim import ga
from flexgps.optim import pattern_search as ps
from flexgps.planning import fitness as fit
from flexgps.planning.options import PlannerOptions
from flexgps.planning.problem import Problem

#: How often :func:`plan_arrays` has been traced, per options (a test proves no retrace).
TRACES: collections.Counter = collections.Counter()


class PointTrace(NamedTuple):
    """Per-point output of the compiled planner (leading axis n = path points)."""

    theta: jax.Array  # (n, 2) rad, final joint angles
    ga_theta: jax.Array  # (n, 2) rad, the GA's best
    ga_error: jax.Array  # (n,) m, Ee of the GA's best
    ga_dj: jax.Array  # (n,) rad², Dj of the GA's best
    ga_fitness: jax.Array  # (n,) C1·Ee + C2·Dj of the GA's best
    ga_history_best: jax.Array  # (n, G) best fitness per generation
    ga_history_mean: jax.Array  # (n, G) mean fitness per generation
    ga_generations: jax.Array  # (n,) generations run
    ga_exit: jax.Array  # (n,) GA exit code
    ps_error: jax.Array  # (n,) m, Ee after the pattern search
    ps_iterations: jax.Array  # (n,)
    ps_evaluations: jax.Array  # (n,)
    ps_exit: jax.Array  # (n,) PS exit code
    ps_improved: jax.Array  # (n,) bool: the PS result was kept


def point_trace(res, ga_err, ga_dj, pres=None, ps_err=None, improved=None) -> PointTrace:
    """One point's :class:`PointTrace` from the GA's result ``res`` and, with the hybrid stage,
    the pattern search's ``pres`` (kept where ``improved``; its error ``ps_err``)."""
    if pres is None:
        zero = jnp.asarray(0, jnp.int32)
        theta, ps_err, improved = res.x, ga_err, jnp.asarray(False)
        ps_stats = (zero, zero, jnp.asarray(ps.NOT_RUN, jnp.int32))
    else:
        theta = jnp.where(improved, pres.x, res.x)
        ps_stats = (pres.iterations, pres.evaluations, pres.exit_reason)
    return PointTrace(
        theta=theta,
        ga_theta=res.x,
        ga_error=ga_err,
        ga_dj=ga_dj,
        ga_fitness=res.f,
        ga_history_best=res.history.best,
        ga_history_mean=res.history.mean,
        ga_generations=res.generations,
        ga_exit=res.exit_reason,
        ps_error=ps_err,
        ps_iterations=ps_stats[0],
        ps_evaluations=ps_stats[1],
        ps_exit=ps_stats[2],
        ps_improved=improved,
    )


def _window(center, options: PlannerOptions):
    if options.window == "relative":
        return center - jnp.pi, center + jnp.pi
    half = jnp.full_like(center, jnp.pi)
    return -half, half


def _ps_window(x_ga, lower, upper, options: PlannerOptions):
    """Pattern-search bounds. Relative window: a full turn around the GA's best, x_ga ± π.

    Not the GA's θ_{k−1} ± π box: the GA's best may sit at that box's edge (e.g. with C1 = 1,
    when Dj does not pull it inwards) with the exact IK solution just across it, and a compass
    poll discards every trial point outside its bounds, so it could never get there.
    """
    if options.window == "relative":
        return x_ga - jnp.pi, x_ga + jnp.pi
    return lower, upper


def _refine(f_ps, res, lower, upper, options: PlannerOptions):
    """The pattern search from the GA's best, or from its ``ps_starts`` best (vmapped).

    With several starts (the best individual ever, then the final population's best), each is
    refined in its own window and the lowest Ee wins (the first on ties, so the GA's best);
    ``evaluations`` then counts every start's.
    """
    k = options.ps_starts
    if k == 1:
        ps_lower, ps_upper = _ps_window(res.x, lower, upper, options)
        return ps.run(f_ps, res.x, ps_lower, ps_upper, options.pattern_search)
    order = jnp.argsort(res.scores)
    starts = jnp.concatenate([res.x[None], res.population[order[: k - 1]]], axis=0)

    def one(x0):
        ps_lower, ps_upper = _ps_window(x0, lower, upper, options)
        return ps.run(f_ps, x0, ps_lower, ps_upper, options.pattern_search)

    runs = jax.vmap(one)(starts)
    best = jnp.argmin(runs.f)
    chosen = jax.tree_util.tree_map(lambda a: a[best], runs)
    return chosen._replace(evaluations=jnp.sum(runs.evaluations).astype(chosen.evaluations.dtype))


def _sequential(key, problem: Problem, options: PlannerOptions) -> PointTrace:
    targets, w_tips, theta0, c1, L1, L2, ga_params, branches = problem
    keys = jax.random.split(key, targets.shape[0])

    def body(prev, inputs):
        k_key, target, w, branch = inputs
        lower, upper = _window(prev, options)

        def f_ga(x):
            return fit.point_fitness(x, target, prev, w, c1, L1, L2) + fit.branch_penalty(
                x, branch, w, L2)

        def f_ps(x):
            return fit.tracking_error(x, target, w, L1, L2) + fit.branch_penalty(
                x, branch, w, L2)

        res = ga.run(k_key, f_ga, lower, upper, options.ga, ga_params)
        ga_err = fit.tracking_error(res.x, target, w, L1, L2)
        if options.hybrid:
            pres = _refine(f_ps, res, lower, upper, options)
            improved = pres.f < ga_err
            trace = point_trace(res, ga_err, fit.joint_displacement(res.x, prev), pres,
                                jnp.where(improved, pres.f, ga_err), improved)
        else:
            trace = point_trace(res, ga_err, fit.joint_displacement(res.x, prev))
        theta = trace.theta
        return theta, trace

    _, trace = jax.lax.scan(body, theta0, (keys, targets, w_tips, branches))
    return trace


def _whole_path(key, problem: Problem, options: PlannerOptions) -> PointTrace:
    targets, w_tips, theta0, c1, L1, L2, ga_params, branches = problem
    n = targets.shape[0]
    center = jnp.tile(theta0, n)
    lower, upper = center - jnp.pi, center + jnp.pi

    def unflatten(x):
        return x.reshape(x.shape[:-1] + (n, 2))

    def off_branch(x):
        return jnp.sum(fit.branch_penalty(unflatten(x), branches, w_tips, L2), axis=-1)

    def f_ga(x):
        return fit.path_fitness(unflatten(x), targets, theta0, w_tips, c1, L1, L2) + off_branch(x)

    def f_ps(x):
        return fit.path_error(unflatten(x), targets, w_tips, L1, L2) + off_branch(x)

    res = ga.run(key, f_ga, lower, upper, options.ga, ga_params)
    ga_x = unflatten(res.x)
    ga_err_total = f_ps(res.x[None])[0]
    if options.hybrid:
        pres = ps.run(f_ps, res.x, lower, upper, options.pattern_search)
        improved = pres.f < ga_err_total
        x = jnp.where(improved, pres.x, res.x)
        ps_stats = (pres.iterations, pres.evaluations, pres.exit_reason)
    else:
        improved = jnp.asarray(False)
        x = res.x
        zero = jnp.asarray(0, jnp.int32)
        ps_stats = (zero, zero, jnp.asarray(ps.NOT_RUN, jnp.int32))
    theta = unflatten(x)
    prev = jnp.concatenate([theta0[None], ga_x[:-1]], axis=0)
    ga_err = fit.tracking_error(ga_x, targets, w_tips, L1, L2)
    full = lambda a: jnp.broadcast_to(a, (n,) + jnp.shape(a))  # noqa: E731
    return PointTrace(
        theta=theta,
        ga_theta=ga_x,
        ga_error=ga_err,
        ga_dj=fit.joint_displacement(ga_x, prev),
        ga_fitness=full(res.f),
        ga_history_best=full(res.history.best),
        ga_history_mean=full(res.history.mean),
        ga_generations=full(res.generations),
        ga_exit=full(res.exit_reason),
        ps_error=fit.tracking_error(theta, targets, w_tips, L1, L2),
        ps_iterations=full(ps_stats[0]),
        ps_evaluations=full(ps_stats[1]),
        ps_exit=full(ps_stats[2]),
        ps_improved=full(improved),
    )


def plan_arrays(key, problem: Problem, options: PlannerOptions) -> PointTrace:
    """The compiled core of the planner: pure, traceable, vmappable over ``key`` and ``problem``.

    Args:
      key: PRNG key; point k uses the k-th of ``jax.random.split(key, n)`` (sequential).
      problem: :class:`flexgps.planning.problem.Problem` (targets (n, 2) m, w_tips (n,) m,
        theta0 (2,) rad, c1, link lengths, GA parameters).
      options: :class:`PlannerOptions` (static).

    Returns:
      :class:`PointTrace` with leading axis n.
    """
    TRACES[options] += 1  # runs once per trace, never in the compiled program
    if options.method == "sequential":
        return _sequential(key, problem, options)
    return _whole_path(key, problem, options)
