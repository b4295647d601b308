"""The coupled planner: a whole-trajectory inversion of the motion-driven model (DESIGN §9).

``deflection = "coupled"`` plans in two stages. The paper's GA + pattern search plan the path
with the rigid model (w ≡ 0): every sample on the path, a consistent elbow branch, Dj small.
Then the interior joint samples θ_1..θ_{n−2} are moved together (the first and last stay: the arm
starts undeformed at rest and ends held) to minimise, under the coupled simulation on the fine
grid,

    J(θ) = C1 · ½ (E_motion / E_motion,ref + E_settle / E_settle,ref)
         + C2 · Σ_k ‖θ_k − θ_{k−1}‖² / Dj_ref,      E = mean_j e(t_j)² over the phase,

with e(t_j) the tip's distance to the path's continuous form, during the motion and during the
settle (residual vibration), each relative to the start plan's (J = 1 there: the weights trade
relative improvements, dimensionless). The two phases are normalised apart because a residual
vibration much larger than the motion error (a move that stops with a velocity jump, as the
paper's uniform timing does) would otherwise dominate one pooled mean, and the solver would buy
a smaller residual with a larger error on the path: measured on paper-line, pooled, the motion
error rose from 0.77 to 5.2 mm while the residual fell from 6.7 to 2.6 mm.

J is a sum of squares, smooth in θ and nearly linear in it near the rigid plan (the modal
equations are linear in η for a given motion), so Levenberg–Marquardt
(:mod:`flexgps.optim.least_squares`) with the Jacobian through the simulator by ``jax.jacfwd``
converges in a few steps. This is a stable, non-causal inversion: the least squares over the
whole trajectory lets the joints act before the tip must move, which a causal per-sample
correction cannot (tip tracking of a flexible link is non-minimum-phase; the naive fixed point
"re-plan with the simulated w(t_k)" diverges, DESIGN §9). An acceptance step (:func:`_accept`)
then keeps the part of the solver's step that raises neither maximum the judge reports, so the
coupled plan is never worse than its start on them. Measured on the paper's arm, a 2 s smooth
line of 41 samples: the rigid plan's 6.1 mm coupled error falls to 0.165 mm in four steps.

The same inversion takes a chain of links (DESIGN §10): θ_k is then (n,), the simulation
:func:`flexgps.physics.chain_dynamics.chain_trajectory`, chosen by the model's type. Its
Jacobian goes through a custom JVP of the chain's modal rows (:mod:`flexgps.physics._chain_motion`;
measured for a 41-sample three-link plan, 117 unknowns: 13.5 s → 1.0 s a Jacobian). Measured on
``three-link-fast-line`` (seed 0): the rigid plan's 62.4 mm coupled error falls to 1.31 mm in ten
steps, its residual vibration from 33.5 to 0.50 mm.
"""

from __future__ import annotations

import functools
import math
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from flexgps.optim import least_squares as ls
from flexgps.physics import _chain_energy, chain_dynamics, dynamics
from flexgps.physics.chain import Chain
from flexgps.planning import coupled
from flexgps.planning.records import InversionStage
from flexgps.planning.scenarios import Scenario

#: An RMS error below this (m) is taken as this: a start plan that is already exact.
ERROR_FLOOR_M = 1e-9
#: The same for ΣDj (rad²).
DJ_FLOOR = 1e-12


class Target(NamedTuple):
    """The arrays of one inversion (a pytree; a sweep vmaps over ``c1``).

    Attributes:
      theta: (n, J) the start plan's joint samples, rad (its ends stay); J joints (2 for the
        two-link arm, the chain's n for a chain of links).
      desired: (T, 2) the path on the fine grid, m; weight: (T,) 1/m, each instant's error
        weight, √(1/(2·T_phase·E_phase,ref)) (√(1/(T·E_ref)) without a settle).
      c1: () weight of the error term (C2 = 1 − C1); dj_ref: () rad².
      motion: (T,) bool, the instants of the motion (the rest is the settle).
    """

    theta: jax.Array
    desired: jax.Array
    weight: jax.Array
    c1: jax.Array
    dj_ref: jax.Array
    motion: jax.Array


def _samples(theta_start, x):
    return jnp.concatenate([theta_start[:1], x.reshape(-1, theta_start.shape[1]),
                            theta_start[-1:]])


def _trajectory(coef, g, theta, *, steps: int, jumps: bool):
    """The coupled simulation of ``theta`` on ``g``: the two-link arm's
    (:func:`flexgps.physics.dynamics.trajectory`) or a chain's
    (:func:`flexgps.physics.chain_dynamics.chain_trajectory`), chosen by the model's type (static
    under ``jit``). Both carry ``tip`` (T, 2), m."""
    if isinstance(coef, _chain_energy.ChainModel):
        return chain_dynamics.chain_trajectory(coef, g, theta, steps=steps, jumps=jumps)
    return dynamics.trajectory(coef, g, theta, steps=steps, jumps=jumps)


def _sampled(sim, indices, axis: int = 0):
    """The deflection at the sample instants (``indices`` into the grid's ``axis``): the
    two-link arm's w(L2, t_k) (n,), m, or a chain's (end_w, end_slope) (n, links) each, m and
    rad."""
    take = lambda v: jnp.take(v, indices, axis=axis)  # noqa: E731
    if isinstance(sim, chain_dynamics.ChainTrajectory):
        return take(sim.end_w), take(sim.end_slope)
    return take(sim.w_tip)


def _residuals(coef, g: dynamics.Grid, steps: int, jumps: bool, target: Target, x):
    """(the residual vector r, J = ‖r‖², and the tip's distance to the path (T,), m)."""
    theta = _samples(target.theta, x)
    sim = _trajectory(coef, g, theta, steps=steps, jumps=jumps)
    diff = sim.tip - target.desired
    err = (diff * target.weight[:, None]).ravel()
    dj = jnp.diff(theta, axis=0).ravel() / jnp.sqrt(target.dj_ref)
    return jnp.concatenate([jnp.sqrt(target.c1) * err, jnp.sqrt(1.0 - target.c1) * dj]), diff


def _residual(coef, g, steps, jumps, target, x):
    return _residuals(coef, g, steps, jumps, target, x)[0]


#: The fractions of the solver's step x0 → x that the acceptance step tries, the full step first.
STEP_FRACTIONS = (1.0, 0.75, 0.5, 0.25, 0.0)


def _accept(coef, g, steps, jumps, target: Target, x0, x):
    """(the point kept on the segment x0 → x, its fraction α of the step).

    J is a mean square, the judge's figures are maxima: the solver can lower J while the largest
    tip error during the motion, or after it, grows (a smaller error nearly everywhere for a
    larger peak). The point kept is the one of lowest J among the fractions in
    :data:`STEP_FRACTIONS` whose largest error during the motion and during the settle are both
    no larger than the start plan's (α = 0 always is, so the coupled plan is never worse than its
    start on either maximum). Five simulations, vmapped: cheap beside the solver's Jacobians.
    """
    alphas = jnp.asarray(STEP_FRACTIONS, x.dtype)

    def figures(a):
        r, diff = _residuals(coef, g, steps, jumps, target, x0 + a * (x - x0))
        e = jnp.linalg.norm(diff, axis=-1)
        return (
            jnp.sum(r * r),
            jnp.max(jnp.where(target.motion, e, 0.0)),
            jnp.max(jnp.where(target.motion, 0.0, e)),
        )

    cost, e_motion, e_settle = jax.vmap(figures)(alphas)
    ok = (e_motion <= e_motion[-1]) & (e_settle <= e_settle[-1])
    i = jnp.argmin(jnp.where(ok & jnp.isfinite(cost), cost, jnp.inf))
    return x0 + alphas[i] * (x - x0), alphas[i]


def _invert_one(coef, g, target: Target, *, steps, jumps, options):
    x0 = target.theta[1:-1].ravel()
    residual = functools.partial(_residual, coef, g, steps, jumps, target)
    result = ls.run(residual, x0, options)
    x, alpha = _accept(coef, g, steps, jumps, target, x0, result.x)
    return _samples(target.theta, x), result, alpha


#: One compiled program per (grid length, samples, options): the grid's values are traced.
_invert = jax.jit(_invert_one, static_argnames=("steps", "jumps", "options"))


_simulate = jax.jit(_trajectory, static_argnames=("steps", "jumps"))


def _traced_grid(g: dynamics.Grid) -> dynamics.Grid:
    """``g`` as arrays (a pytree of leaves for ``jit``: no recompilation per grid)."""
    return dynamics.Grid(
        jnp.asarray(g.knots),
        jax.tree.map(jnp.asarray, g.law),
        jnp.asarray(g.step),
        jnp.asarray(g.n_motion),
        jnp.asarray(g.n_settle),
    )


def model_and_grid(scenario: Scenario, t):
    """(the coupled model's arrays, the fine grid) of the scenario's arm at sample times ``t``
    (s): :func:`flexgps.physics.dynamics.coefficients` and ``grid`` for the two-link arm,
    :func:`~flexgps.physics.chain_dynamics.chain_model` and ``chain_grid`` for a chain."""
    opts, arm = scenario.dynamics, scenario.arm
    if isinstance(arm, Chain):
        g = chain_dynamics.chain_grid(arm, t, dt=opts.dt, settle=opts.settle)
        return jax.tree.map(jnp.asarray, chain_dynamics.chain_model(arm)), g
    g = dynamics.grid(arm, t, dt=opts.dt, settle=opts.settle)
    return jax.tree.map(jnp.asarray, dynamics.coefficients(arm)), g


def residual_vibration(sim, desired, settle) -> float | None:
    """The start plan's residual vibration over the settle instants (T,) bool, m, as its judge
    reads it: the two-link arm's max |w(L2, t)|, a chain's max ‖tip − goal‖
    (:mod:`flexgps.planning.chain_judge`); None without a settle."""
    if not settle.any():
        return None
    if isinstance(sim, chain_dynamics.ChainTrajectory):
        return float(np.max(np.linalg.norm(sim.tip[settle] - desired[-1], axis=-1)))
    return float(np.max(np.abs(sim.w_tip[settle])))


def setup(scenario: Scenario, t, theta_start, targets, c1=None, desired=None):
    """(coef, grid, Target, start simulation) for :func:`invert`, at Python level.

    ``c1`` (a scalar or (M,) for a sweep) defaults to the scenario's. ``desired`` (T, 2), m:
    the fine-grid path of an earlier call on the same scenario and ``t`` (a sweep's members
    share it; building it pushes thousands of points out of the obstacles).
    """
    opts = scenario.dynamics
    t = np.asarray(t, dtype=float)
    theta_start = np.asarray(theta_start, dtype=float)
    coef, g = model_and_grid(scenario, t)
    start = _simulate(
        coef, _traced_grid(g), jnp.asarray(theta_start), steps=g.steps, jumps=opts.jumps
    )
    start = jax.tree.map(np.asarray, start)._replace(t=g.instants())  # float64 instants
    if desired is None:
        desired, _ = coupled.fine_desired(scenario, t, targets, start.t)
    desired = np.asarray(desired, dtype=float)
    err = np.linalg.norm(start.tip - desired, axis=1)
    motion = coupled.in_motion(t, start.t)
    phases = [motion, ~motion] if (~motion).any() else [motion]
    weight = np.zeros(err.shape[0])
    for phase in phases:
        e_ref = max(float(np.sqrt(np.mean(err[phase] ** 2))), ERROR_FLOOR_M)
        weight[phase] = 1.0 / (e_ref * math.sqrt(len(phases) * np.count_nonzero(phase)))
    dj_ref = max(float(np.sum(np.diff(theta_start, axis=0) ** 2)), DJ_FLOOR)
    target = Target(
        theta=jnp.asarray(theta_start),
        desired=jnp.asarray(desired),
        weight=jnp.asarray(weight),
        c1=jnp.asarray(scenario.c1 if c1 is None else c1, dtype=float),
        motion=jnp.asarray(motion),
        dj_ref=jnp.asarray(dj_ref),
    )
    return coef, g, target, start


def invert(scenario: Scenario, t, theta_start, targets) -> tuple[np.ndarray, InversionStage]:
    """The coupled plan's joint samples (n, J) from a start plan, and the stage's record.

    Args:
      scenario: its arm (the two-link arm, J = 2, or a chain of J links), path, dynamics
        options (grid, jumps), ``c1`` and ``planner.inversion``
        (:class:`~flexgps.optim.least_squares.LMOptions`).
      t: (n,) s; theta_start: (n, J) rad, the rigid plan; targets: (n, 2) m, the sampled path.
    """
    coef, g, target, start = setup(scenario, t, theta_start, targets)
    options = scenario.planner.inversion
    theta, result, alpha = _invert(
        coef,
        _traced_grid(g),
        target,
        steps=g.steps,
        jumps=scenario.dynamics.jumps,
        options=options,
    )
    result = jax.tree.map(np.asarray, result)
    motion = coupled.in_motion(np.asarray(t, dtype=float), start.t)
    start_err = np.linalg.norm(start.tip - np.asarray(target.desired), axis=1)
    stage = InversionStage(
        iterations=int(result.iterations),
        rejected=int(result.rejected),
        exit=ls.EXIT_REASONS[int(result.exit_reason)],
        cost0=2.0 * float(result.cost0),  # J = ‖r‖² (the solver's cost is ½‖r‖²)
        cost=2.0 * float(result.cost),
        history=2.0 * result.history.astype(float),
        start_max_error_m=float(np.max(start_err[motion])),
        start_residual_vibration_m=residual_vibration(start, np.asarray(target.desired),
                                                      ~motion),
        step_fraction=float(alpha),
    )
    return np.asarray(theta, dtype=float), stage


@functools.partial(jax.jit, static_argnames=("steps", "jumps", "options"))
def _invert_batch(coef, g, targets: Target, indices, *, steps, jumps, options):
    """:func:`_invert` vmapped over members (every leaf of ``targets`` has a leading axis M),
    with the members' deflection at the grid instants ``indices`` (the samples)."""

    def one(target):
        return _invert_one(coef, g, target, steps=steps, jumps=jumps, options=options)

    theta, result, _ = jax.vmap(one)(targets)
    sim = jax.vmap(lambda th: _trajectory(coef, g, th, steps=steps, jumps=jumps))(theta)
    return theta, result, _sampled(sim, indices, axis=1)


def invert_batch(scenario: Scenario, t, thetas, targets, c1s):
    """:func:`invert` of M start plans at once (a sweep's members), in one vmapped call.

    Args:
      thetas: (M, n, J) the members' rigid plans, rad; c1s: (M,) their weights.

    Returns:
      ``(theta (M, n, J), deflection at the samples, exit (M,) names)``; the deflection is the
      two-link arm's coupled w(L2, t_k) (M, n), m, or a chain's (end_w, end_slope) (M, n, J)
      each, m and rad.
    """
    thetas = np.asarray(thetas, dtype=float)
    first = setup(scenario, t, thetas[0], targets, c1=c1s[0])[:3]
    coef, g, desired = first[0], first[1], first[2].desired
    parts = [first] + [
        setup(scenario, t, th, targets, c1=c, desired=desired)[:3]
        for th, c in zip(thetas[1:], c1s[1:], strict=True)
    ]
    stacked = jax.tree.map(lambda *a: jnp.stack(a), *[p[2] for p in parts])
    theta, result, w = _invert_batch(
        coef,
        _traced_grid(g),
        stacked,
        jnp.asarray(g.sample_indices()),
        steps=g.steps,
        jumps=scenario.dynamics.jumps,
        options=scenario.planner.inversion,
    )
    w = jax.tree.map(lambda v: np.asarray(v, dtype=float), w)
    exits = tuple(ls.EXIT_REASONS[int(c)] for c in np.asarray(result.exit_reason))
    return np.asarray(theta, dtype=float), w, exits


def diagnose(stage: InversionStage) -> list[str]:
    """One line when the inversion did not converge (its cost-tolerance test did not stop it),
    one when the acceptance step kept none of it (the plan is the start plan)."""
    lines = []
    if stage.exit != "cost_tolerance":
        lines.append(
            f"the coupled inversion stopped at '{stage.exit}' after {stage.iterations} step(s) "
            f"(cost {stage.cost0:.3g} → {stage.cost:.3g}), not at its tolerance: the plan may "
            "not be the coupled optimum"
        )
    if stage.step_fraction == 0.0:
        lines.append(
            "the coupled inversion kept the rigid start plan: every step toward its "
            "least-squares optimum raised the largest tip error during the motion or after it"
        )
    return lines


__all__ = ["Target", "diagnose", "invert", "invert_batch", "model_and_grid", "residual_vibration",
           "setup"]
