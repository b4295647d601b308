"""Robot-agnostic optimisers: a MATLAB-faithful GA, a compass-poll pattern search and a
Levenberg–Marquardt least-squares solver (the coupled planner's inversion).

All share one exit-reason table (:class:`ExitReason`, :data:`EXIT_REASONS`, the same
:data:`RUNNING` code, :data:`NOT_RUN` for a skipped optimiser) and one NaN/±inf policy
(:func:`sanitize`).
"""

from flexgps.optim import ga, least_squares, pattern_search
from flexgps.optim._exits import (
    EXIT_REASONS,
    NOT_RUN,
    RUNNING,
    ExitReason,
    matlab_exitflag,
    matlab_exitflags,
    sanitize,
)

__all__ = [
    "EXIT_REASONS",
    "NOT_RUN",
    "RUNNING",
    "ExitReason",
    "ga",
    "least_squares",
    "matlab_exitflag",
    "matlab_exitflags",
    "pattern_search",
    "sanitize",
]
