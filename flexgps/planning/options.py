"""The planner's static options: method, search window, the GA's and the pattern search's."""

from __future__ import annotations

import dataclasses
import functools

from flexgps import _checks as checks
from flexgps.optim import ga, least_squares
from flexgps.optim import pattern_search as ps

METHODS = ("sequential", "whole-path")
#: The chain planner's pattern-search objectives (:mod:`flexgps.planning.chain_core`).
REFINEMENTS = ("anchored", "displacement", "fitness", "paper")
WINDOWS = ("relative", "absolute")


@dataclasses.dataclass(frozen=True)
class PlannerOptions:
    """Static options of the planner (hashable: they select the compiled program).

    Attributes:
      method: 'sequential' (per point, the paper's; default) or 'whole-path' (all 2n angles in
        one GA + pattern search).
      window: GA bounds. 'relative' (default): θ_{k−1} ± π per joint, so every configuration
        appears once and Dj is unambiguous; the pattern search then refines within a full turn
        around the GA's best. 'absolute': θ ∈ [−π, π]² (sequential) or θ0 ± π (whole-path).
      ga: the GA's options (:class:`flexgps.ga.GAOptions`, MATLAB ga).
      pattern_search: the pattern search's options (:class:`flexgps.pattern_search.PSOptions`).
      hybrid: run the pattern search after the GA (MATLAB HybridFcn); default true.
      ps_starts: how many of the GA's best start a pattern search per point (sequential
        method; vmapped, the lowest Ee wins, the GA's best first). Default 4: measured on
        paper-line and paper-circle (3 seeds each), 4 starts lower the worst error from 2.6 to
        1.9 µm (line) and 1.8 to 1.7 µm (circle) at an unchanged ΣDj, no branch flips and no
        measurable time (the GA's 200 generations dominate); 8 gain 0.26 µm more on the circle
        only. 1 is MATLAB's HybridFcn (the GA's best only). On a chain of links the starts
        compete on the GA's fitness F, a tie-break along the self-motion: measured on
        three-link-line (seeds 0–3, ``python -m benchmarks.redundant --elites --seeds 4``),
        ΣDj 1.08–1.26 / 1.09–1.20 / 1.07–1.13 × the oracle's at C1 = 0.1 for 1 / 4 / 16 starts,
        1.37–1.42 / 1.25–1.38 / 1.17–1.36 at C1 = 0.3, every plan 0.19–0.25 s.
      inversion: the coupled planner's Levenberg–Marquardt options
        (:class:`flexgps.optim.least_squares.LMOptions`; used with ``deflection = "coupled"``).
      refinement: what the pattern search minimises on a chain of links (``flexgps.Arm(links=…)``
        other than the paper's pair; :mod:`flexgps.planning.chain_core`): 'anchored' (default:
        Ee + μ‖θ − θ_GA‖², removes the error and keeps the GA's choice along the self-motion,
        so the final ΣDj follows C1), 'displacement' (Ee + μ‖θ − θ_{k−1}‖²), 'fitness' (the GA's
        C1·Ee + C2·Dj) or 'paper' (Ee alone: the paper's hybrid, which erases the GA's choice on
        a redundant arm). The two-link arm's pattern search is always the paper's (Ee): with no
        self-motion every choice gives the same plan.
    """

    method: str = "sequential"
    window: str = "relative"
    ga: ga.GAOptions = dataclasses.field(default_factory=ga.GAOptions)
    pattern_search: ps.PSOptions = dataclasses.field(default_factory=ps.PSOptions)
    hybrid: bool = True
    ps_starts: int = 4
    inversion: least_squares.LMOptions = dataclasses.field(default_factory=least_squares.LMOptions)
    refinement: str = "anchored"

    def __post_init__(self):
        if self.method not in METHODS:
            raise ValueError(f"planner method must be one of {METHODS}, got {self.method!r}")
        if self.window not in WINDOWS:
            raise ValueError(f"planner window must be one of {WINDOWS}, got {self.window!r}")
        if self.refinement not in REFINEMENTS:
            raise ValueError(
                f"planner refinement must be one of {REFINEMENTS}, got {self.refinement!r}"
            )
        if not isinstance(self.ga, ga.GAOptions):
            raise TypeError(
                f"planner ga must be a flexgps.ga.GAOptions, got {type(self.ga).__name__}"
            )
        if not isinstance(self.pattern_search, ps.PSOptions):
            raise TypeError(
                "planner pattern_search must be a flexgps.pattern_search.PSOptions, "
                f"got {type(self.pattern_search).__name__}"
            )
        if not isinstance(self.inversion, least_squares.LMOptions):
            raise TypeError(
                "planner inversion must be a flexgps.optim.least_squares.LMOptions, "
                f"got {type(self.inversion).__name__}"
            )
        if not isinstance(self.hybrid, bool):
            raise TypeError(f"planner hybrid must be a bool, got {self.hybrid!r}")
        if isinstance(self.ps_starts, bool) or not isinstance(self.ps_starts, int):
            raise TypeError(f"planner ps_starts must be an int, got {self.ps_starts!r}")
        if not 1 <= self.ps_starts <= self.ga.population_total:
            raise ValueError(
                f"planner ps_starts must be in [1, {self.ga.population_total}] (the GA's "
                f"population), got {self.ps_starts!r}"
            )


@dataclasses.dataclass(frozen=True)
class DynamicsOptions:
    """How every plan is judged under the coupled rigid–flexible model (DESIGN §9).

    The plan's samples are joined by the not-a-knot cubic time law and driven through the
    motion-dependent modal equations on a fine grid (:func:`flexgps.simulate`); the damping
    and the masses are the arm's (``[arm] damping``, ``link1_mass``, ``hub_mass``, ...).

    Attributes:
      settle: time the joints are held after the motion, s, over which the residual vibration
        is measured (default 2 s: 4.4 periods of mode 1 of the paper's link, 2.2 Hz; the
        residual's peak comes within the first).
      dt: the largest simulation step, s; default (unset) ω_max·dt = 0.5 for the highest
        retained mode (RK4; 2.06 ms for the paper's arm, DESIGN §9).
      jumps: the arm starts at rest and stops held, so a time law that starts or ends moving
        jumps in joint rate there; true (default) applies the jump as the impulse it is (the
        modal momenta are continuous), false lets the rate change without exciting the link.
      error_tolerance: the coupled tracking error, m, above which a plan warns, when the
        coupled error is also more than 10 times the sampled one (default 1 mm).
    """

    settle: float = 2.0
    dt: float | None = None
    jumps: bool = True
    error_tolerance: float = 1e-3

    def __post_init__(self):
        put = functools.partial(object.__setattr__, self)
        put("settle", checks.real(self.settle, "DynamicsOptions.settle", minimum=0.0, unit="s"))
        if self.dt is not None:
            put("dt", checks.real(self.dt, "DynamicsOptions.dt", positive=True, unit="s"))
        put("jumps", checks.boolean(self.jumps, "DynamicsOptions.jumps"))
        put(
            "error_tolerance",
            checks.real(
                self.error_tolerance, "DynamicsOptions.error_tolerance", positive=True, unit="m"
            ),
        )
