"""Damped Gauss–Newton (Levenberg–Marquardt) as one ``lax.while_loop``."""

from __future__ import annotations

import functools
from collections.abc import Callable
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from flexgps.optim._exits import RUNNING, ExitReason
from flexgps.optim.least_squares._options import LMOptions

__all__ = ["LMResult", "minimize", "run"]


class LMResult(NamedTuple):
    """The outcome of :func:`run` (leading batch axes if vmapped).

    Attributes:
      x: (D,) the best point; cost: () ½‖r(x)‖² there; cost0: () at ``x0``.
      iterations: () accepted steps (Jacobians evaluated = iterations + 1 unless stopped at
        ``x0``); rejected: () damped steps retried.
      history: (max_iterations + 1,) the cost after each accepted step (``cost0`` first), NaN
        beyond ``iterations``.
      damping: () the final μ; exit_reason: () int32, an :class:`~flexgps.optim.ExitReason`.
    """

    x: jax.Array
    cost: jax.Array
    cost0: jax.Array
    iterations: jax.Array
    rejected: jax.Array
    history: jax.Array
    damping: jax.Array
    exit_reason: jax.Array


#: The default options (a module-level value: a dataclass call is not a default argument).
DEFAULT = LMOptions()


def _cost(r):
    return 0.5 * jnp.sum(r * r)


def run(residual: Callable[[jax.Array], jax.Array], x0, options: LMOptions = DEFAULT):
    """Minimise ½‖residual(x)‖² from ``x0`` (D,); ``residual`` maps (D,) to (M,), smooth.

    Each iteration linearises once (``jax.jacfwd``: D tangents, cheap when D is small against M)
    and tries damped steps until one lowers the cost (μ ← μ·decrease) or μ passes
    ``max_damping`` (``no_descent``). Stops after an accepted step that lowered the cost by at
    most ``tolerance``·cost, or at a zero cost (``cost_tolerance``), or after ``max_iterations``
    steps. A non-finite residual at ``x0`` stops at once (``non_finite``); a non-finite trial is
    rejected.
    """
    o = options
    x0 = jnp.asarray(x0)
    dtype = x0.dtype
    r0 = residual(x0)
    c0 = _cost(r0)
    history = jnp.full((o.max_iterations + 1,), jnp.nan, dtype).at[0].set(c0)
    start = jnp.where(
        jnp.isfinite(c0),
        jnp.where(o.max_iterations > 0, RUNNING, int(ExitReason.MAX_ITERATIONS)),
        int(ExitReason.NON_FINITE),
    ).astype(jnp.int32)
    eye = jnp.eye(x0.shape[0], dtype=dtype)
    tiny = jnp.asarray(np.finfo(np.dtype(dtype)).eps, dtype)

    def outer(carry):
        x, r, cost, mu, it, rejected, hist, _ = carry
        jac = jax.jacfwd(residual)(x)
        a = jac.T @ jac
        g = jac.T @ r
        scale = jnp.diag(a) + tiny * jnp.max(jnp.diag(a))

        def trial(mu):
            step = jnp.linalg.solve(a + mu * jnp.diag(scale) + tiny * eye, -g)
            rn = residual(x + step)
            cn = _cost(rn)
            return step, rn, jnp.where(jnp.isfinite(cn), cn, jnp.inf)

        def retry(state):
            mu, n_rej, _, _, _ = state
            mu = mu * o.damping_increase
            step, rn, cn = trial(mu)
            return mu, n_rej + 1, step, rn, cn

        step, rn, cn = trial(mu)
        mu, n_rej, step, rn, cn = jax.lax.while_loop(
            lambda s: (s[4] >= cost) & (s[0] <= o.max_damping),
            retry,
            (mu, jnp.zeros((), jnp.int32), step, rn, cn),
        )
        accepted = cn < cost
        x_new = jnp.where(accepted, x + step, x)
        r_new = jnp.where(accepted, rn, r)
        c_new = jnp.where(accepted, cn, cost)
        it_new = it + accepted.astype(jnp.int32)
        hist = jnp.where(accepted, hist.at[it_new].set(cn), hist)
        small = (cost - c_new) <= o.tolerance * cost
        reason = jnp.where(
            ~accepted,
            jnp.where(cost > 0, int(ExitReason.NO_DESCENT), int(ExitReason.COST_TOLERANCE)),
            jnp.where(
                small,
                int(ExitReason.COST_TOLERANCE),
                jnp.where(it_new >= o.max_iterations, int(ExitReason.MAX_ITERATIONS), RUNNING),
            ),
        ).astype(jnp.int32)
        mu_new = jnp.where(accepted, mu * o.damping_decrease, mu)
        return x_new, r_new, c_new, mu_new, it_new, rejected + n_rej, hist, reason

    init = (
        x0,
        r0,
        c0,
        jnp.asarray(o.initial_damping, dtype),
        jnp.zeros((), jnp.int32),
        jnp.zeros((), jnp.int32),
        history,
        start,
    )
    x, _, cost, mu, it, rejected, hist, reason = jax.lax.while_loop(
        lambda c: c[-1] == RUNNING, outer, init
    )
    return LMResult(x, cost, c0, it, rejected, hist, mu, reason)


@functools.partial(jax.jit, static_argnames=("residual", "options"))
def _jitted(residual, x0, options):
    return run(residual, x0, options)


def minimize(residual, x0, options: LMOptions = DEFAULT) -> LMResult:
    """:func:`run` under ``jax.jit`` (``residual`` hashable: the same function reuses the
    compiled program) after checking ``x0`` is a finite (D,) float array and ``options``."""
    x0 = jnp.asarray(x0)
    if x0.ndim != 1 or not jnp.issubdtype(x0.dtype, jnp.floating):
        raise ValueError(f"x0 must be a 1-D float array (D,), got {x0.dtype} {tuple(x0.shape)}")
    if not bool(jnp.all(jnp.isfinite(x0))):
        raise ValueError("x0 must be finite")
    if not isinstance(options, LMOptions):
        raise TypeError(f"options must be an LMOptions, got {type(options).__name__}")
    return _jitted(residual, x0, options)
