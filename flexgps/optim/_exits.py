"""One exit-reason table and one NaN/±inf policy for every optimiser (as diffrax's ``RESULTS``)."""

from __future__ import annotations

import enum
from typing import Literal

import jax
import jax.numpy as jnp

__all__ = [
    "EXIT_REASONS",
    "NOT_RUN",
    "RUNNING",
    "ExitReason",
    "evaluate",
    "matlab_exitflag",
    "matlab_exitflags",
    "sanitize",
    "unbounded",
]


class ExitReason(enum.IntEnum):
    """Why an optimiser stopped: the ``exit_reason`` int32 of every state and result.

    The codes are flexgps's own, the same for the GA, the pattern search and the least-squares
    solver (MATLAB's
    ``exitflag`` numbers collide between ``ga`` and ``patternsearch``, so they cannot be the
    keys; :func:`matlab_exitflag` gives them). ``RUNNING`` marks a state that has not stopped;
    ``NOT_RUN`` (0, what a zero-filled buffer holds) marks an optimiser that was skipped, e.g.
    the planner's pattern search with ``hybrid=False``.

    ========================  ====  ======================  ==================================
    member                    code  used by                 stops when
    ========================  ====  ======================  ==================================
    RUNNING                   -1    both                    (not stopped yet)
    NOT_RUN                    0    (callers)               (never started)
    GENERATIONS                1    ga                      ``MaxGenerations`` reached
    FUNCTION_TOLERANCE         2    ga                      average relative change <= tol
    STALL                      3    ga                      no improvement for too long
    MESH_TOLERANCE             4    pattern_search          Δ < ``MeshTolerance``
    MAX_ITERATIONS             5    pattern_search          ``MaxIterations`` polls done
    MAX_FUNCTION_EVALUATIONS   6    pattern_search          ``MaxFunctionEvaluations`` spent
    OBJECTIVE_UNBOUNDED        7    both                    the best value is −inf
    X0_INFEASIBLE              8    pattern_search          ``x0`` outside the bounds
    COST_TOLERANCE             9    least_squares           relative cost decrease <= tol
    NO_DESCENT                10    least_squares           no damped step lowers the cost
    NON_FINITE                11    least_squares           the residual at x0 is not finite
    ========================  ====  ======================  ==================================
    """

    RUNNING = -1
    NOT_RUN = 0
    GENERATIONS = 1
    FUNCTION_TOLERANCE = 2
    STALL = 3
    MESH_TOLERANCE = 4
    MAX_ITERATIONS = 5
    MAX_FUNCTION_EVALUATIONS = 6
    OBJECTIVE_UNBOUNDED = 7
    X0_INFEASIBLE = 8
    COST_TOLERANCE = 9
    NO_DESCENT = 10
    NON_FINITE = 11


#: Exit code -> name (``EXIT_REASONS[int(result.exit_reason)]``), the whole shared table.
EXIT_REASONS: dict[int, str] = {int(r): r.name.lower() for r in ExitReason}
#: ``exit_reason`` of a state that has not stopped (the same in every optimiser).
RUNNING = int(ExitReason.RUNNING)
#: ``exit_reason`` a caller writes for an optimiser it skipped.
NOT_RUN = int(ExitReason.NOT_RUN)

# MATLAB's exitflag for each reason, per solver (None: MATLAB has no such stop).
_MATLAB: dict[str, dict[int, int | None]] = {
    "ga": {
        ExitReason.GENERATIONS: 0,
        ExitReason.FUNCTION_TOLERANCE: 1,
        ExitReason.STALL: 3,
        ExitReason.OBJECTIVE_UNBOUNDED: 5,  # FitnessLimit (default −Inf) reached
    },
    "patternsearch": {
        ExitReason.MESH_TOLERANCE: 1,
        ExitReason.MAX_ITERATIONS: 0,
        ExitReason.MAX_FUNCTION_EVALUATIONS: 0,
        ExitReason.OBJECTIVE_UNBOUNDED: 1,  # isconverged: "objective has reached -Inf"
        ExitReason.X0_INFEASIBLE: None,  # MATLAB moves x0 into the bounds instead
    },
}


def matlab_exitflag(code: int, solver: Literal["ga", "patternsearch"]) -> int | None:
    """MATLAB's ``exitflag`` for exit ``code`` of ``solver`` ("ga" or "patternsearch").

    ``None`` where MATLAB has no matching stop (``X0_INFEASIBLE``). Raises ``ValueError`` for a
    code the solver never returns (``RUNNING``, ``NOT_RUN``, or the other solver's reasons).
    """
    if solver not in _MATLAB:
        raise ValueError(f"solver must be 'ga' or 'patternsearch', got {solver!r}")
    table = _MATLAB[solver]
    code = int(code)
    if code not in table:
        name = EXIT_REASONS.get(code, f"unknown code {code}")
        raise ValueError(f"{solver} never stops with exit reason {name!r} (code {code})")
    return table[code]


def matlab_exitflags(solver: Literal["ga", "patternsearch"]) -> dict[int, int | None]:
    """Exit code -> MATLAB ``exitflag`` for every reason ``solver`` returns."""
    if solver not in _MATLAB:
        raise ValueError(f"solver must be 'ga' or 'patternsearch', got {solver!r}")
    return {int(k): v for k, v in _MATLAB[solver].items()}


def sanitize(values: jax.Array) -> jax.Array:
    """The one NaN/±inf policy of every flexgps optimiser, applied to raw objective values.

    * NaN is a failed evaluation and becomes ``+inf``, the worst value: it never wins a
      comparison, is never the best point, and the mean of a GA generation skips it;
    * ``+inf`` is kept (the worst value; a failure too);
    * ``−inf`` is kept, as a legitimate value: the objective is unbounded below. It is the best
      possible value, so an optimiser that sees it takes that point as its best and stops with
      :attr:`ExitReason.OBJECTIVE_UNBOUNDED` at its next stop test (the GA after the
      generation, the pattern search after the poll or the initial evaluation). This is
      MATLAB's behaviour in both solvers: ``ga`` stops once the best score is ``<= FitnessLimit``
      (default ``−Inf``, exitflag 5) and ``patternsearch`` once the objective reaches ``−Inf``.

    ``values`` of any shape; returns the same shape and dtype.
    """
    return jnp.where(jnp.isnan(values), jnp.inf, values)


def evaluate(objective, points: jax.Array, *, name: str = "objective") -> jax.Array:
    """``objective`` on ``points`` (P, D) in one batched call, checked to be (P,), cast to the
    points' dtype and passed through :func:`sanitize`: how every optimiser scores candidates.

    ``name`` ("fitness" for the GA) is how the error message calls the function.
    """
    values = jnp.asarray(objective(points))
    if values.shape != points.shape[:1]:
        raise ValueError(
            f"{name} must map a (P, D) = {points.shape} batch to (P,) = {points.shape[:1]} "
            f"values, got shape {values.shape}"
        )
    return sanitize(values.astype(points.dtype))


def unbounded(best: jax.Array) -> jax.Array:
    """True where ``best`` (sanitized) is ``−inf``: the objective is unbounded below."""
    return best == -jnp.inf
