"""Levenberg–Marquardt for smooth nonlinear least squares, min_x ½‖r(x)‖², jitted end to end.

The coupled planner's inversion (DESIGN §9, issue 11): the residual is the fine-grid tip error
of a whole trajectory, smooth in its joint samples and nearly linear in them (the modal
equations are linear in η for a given motion), so a Gauss–Newton step with an adaptive
Marquardt damping converges in a few iterations where a GA over the same 2(n − 2) genes would
need thousands of simulations per generation.

* :func:`run` ``(residual, x0, options) -> LMResult`` — a ``lax.while_loop`` of damped
  Gauss–Newton steps (the Jacobian by ``jax.jacfwd``), traceable and vmappable;
* :func:`minimize` — :func:`run` under ``jax.jit`` after validating ``x0``.

Exit codes are the shared :class:`~flexgps.optim.ExitReason` table (``cost_tolerance``,
``max_iterations``, ``no_descent``, ``non_finite``).
"""

from flexgps.optim._exits import EXIT_REASONS, ExitReason
from flexgps.optim.least_squares._algorithm import LMResult, minimize, run
from flexgps.optim.least_squares._options import LMOptions

__all__ = ["EXIT_REASONS", "ExitReason", "LMOptions", "LMResult", "minimize", "run"]
