"""Options of the Levenberg–Marquardt solver (all static)."""

from __future__ import annotations

import dataclasses
import functools

from flexgps import _checks as checks

__all__ = ["LMOptions"]


@dataclasses.dataclass(frozen=True)
class LMOptions:
    """Levenberg–Marquardt options (hashable; a static argument of ``jit``).

    The step solves (JᵀJ + μ·diag(JᵀJ) + ε·I) δ = −Jᵀr (Marquardt's scaling: invariant to the
    units of each variable); a step that lowers the cost is taken and μ shrinks, else μ grows
    and the step is retried from the same linearisation.

    Attributes:
      max_iterations: most accepted steps (each one Jacobian), >= 0; default 20.
      tolerance: stop when an accepted step lowers the cost by less than this fraction of it;
        default 1e-6.
      initial_damping: μ0 > 0, default 1e-3 (near Gauss–Newton: the residuals are nearly
        linear near a rigid plan).
      damping_increase: μ's factor after a rejected step, >= 1; default 4.
      damping_decrease: μ's factor after an accepted step, in (0, 1]; default 1/3.
      max_damping: give up (``no_descent``) when μ passes this; default 1e8.
    """

    max_iterations: int = 20
    tolerance: float = 1e-6
    initial_damping: float = 1e-3
    damping_increase: float = 4.0
    damping_decrease: float = 1.0 / 3.0
    max_damping: float = 1e8

    def __post_init__(self):
        put = functools.partial(object.__setattr__, self)
        put(
            "max_iterations",
            checks.integer(self.max_iterations, "LMOptions.max_iterations", minimum=0),
        )
        put("tolerance", checks.real(self.tolerance, "LMOptions.tolerance", minimum=0.0))
        for name in ("initial_damping", "max_damping"):
            put(name, checks.real(getattr(self, name), f"LMOptions.{name}", positive=True))
        put(
            "damping_increase",
            checks.real(self.damping_increase, "LMOptions.damping_increase", minimum=1.0),
        )
        decrease = checks.real(self.damping_decrease, "LMOptions.damping_decrease", positive=True)
        if decrease > 1.0:
            raise ValueError(f"LMOptions.damping_decrease must be in (0, 1], got {decrease!r}")
        put("damping_decrease", decrease)
        if self.max_damping <= self.initial_damping:
            raise ValueError(
                f"LMOptions.max_damping must exceed initial_damping ({self.initial_damping!r}), "
                f"got {self.max_damping!r}"
            )
