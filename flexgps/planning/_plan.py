"""``plan(scenario, seed)``: the Python boundary around the compiled planner, and ``Plan``.

Everything that can be wrong with the input is checked before jit (:mod:`.problem`); then one
compiled call plans the whole path, and the host judges the result (:mod:`.evaluate`).
"""

from __future__ import annotations

import dataclasses
import math
import os
import time
import warnings
from typing import TYPE_CHECKING, Any

import jax
import numpy as np

from flexgps.optim import ga
from flexgps.optim import pattern_search as ps
from flexgps.physics import dynamics
from flexgps.physics.chain import Chain
from flexgps.planning import coupled, evaluate, inversion
from flexgps.planning._compile import compiled_plan
from flexgps.planning._core import PointTrace
from flexgps.planning.problem import Prepared, prepare, problem_arrays
from flexgps.planning.records import (
    Clearance,
    DynamicsCheck,
    GAStage,
    InversionStage,
    OracleCheck,
    PatternSearchStage,
)
from flexgps.planning.scenarios import Scenario, apply_overrides
from flexgps.planning.toml import load_scenario

if TYPE_CHECKING:
    from flexgps.planning.chain_plan import ChainPlan


class PlanWarning(UserWarning):
    """A plan that is not good: large sampled error, optimiser limits hit, flips, a collision.

    Issued once per :func:`plan` with every line of ``plan.warnings`` that the scenario's own
    checks did not already issue (an endpoint inside an obstacle is an ``EndpointInsideWarning``).
    """


@dataclasses.dataclass(frozen=True)
class Plan:
    """A planned joint trajectory and everything needed to judge it.

    Per-point arrays have leading axis n (path points); angles in rad, lengths in m, time in s.

    Attributes:
      scenario: the :class:`Scenario` planned; seed: its PRNG seed.
      t: (n,) s; desired: (n, 2) m, the path after obstacle avoidance; tip: (n, 2) m, achieved.
      theta: (n, 2) rad, the final joint angles; w_tip: (n,) m, tip deflection w(L2, t_k).
      error: (n,) m, tracking error ‖p(θ_k, t_k) − p_k‖ (eq. 13 per point).
      joint_step: (n,) rad², Dj_k = ‖θ_k − θ_{k−1}‖² (eq. 14 per step).
      ga, pattern_search, oracle, clearance: the stage records (:mod:`.records`).
      dynamics: the plan judged under the coupled model on a fine grid
        (:class:`~.records.DynamicsCheck`, :mod:`flexgps.planning.coupled`).
      inversion: the coupled planner's inversion (:class:`~.records.InversionStage`), None for
        the 'free' and 'rigid' models. With 'coupled', ``w_tip``, ``tip`` and ``error`` are the
        coupled model's at the samples.
      warnings: one line per thing that is not good about this plan (a sampled error above
        :func:`flexgps.planning.evaluate.error_threshold`, pattern-search limits hit, elbow
        branch flips, an endpoint or a link inside an obstacle, a coupled error far above the
        sampled one, joint rates outside the coupled model's range); empty means it is good.
      compile_time_s, run_time_s: compile time (0.0 if cached) and the compiled call's time.
      simulation: the coupled judge's :class:`~flexgps.physics.Simulation` (numpy, with the
        desired path), which ``flexgps.simulate(plan)`` returns without simulating again while
        it is still this plan's (:meth:`judged_simulation`); simulation_of: what it simulated.
      notes: lines about the plan that are no fault of it (e.g. the far-side rule took the path
        round an obstacle's other side); unlike ``warnings`` they leave ``summary['ok']``.
      detour_sides: ``(obstacle index, "left" | "right")`` pairs whose detour side the body's
        far-side rule forced (:mod:`flexgps.planning.far_side`; ``()``: none), so that
        ``build_path(plan.scenario, sides=plan.detour_sides)`` is this plan's path.
    """

    scenario: Scenario
    seed: int
    t: np.ndarray
    desired: np.ndarray
    tip: np.ndarray
    theta: np.ndarray
    w_tip: np.ndarray
    error: np.ndarray
    joint_step: np.ndarray
    ga: GAStage
    pattern_search: PatternSearchStage
    oracle: OracleCheck
    clearance: Clearance
    dynamics: DynamicsCheck
    inversion: InversionStage | None
    warnings: tuple[str, ...]
    compile_time_s: float
    run_time_s: float
    simulation: Any = dataclasses.field(default=None, repr=False, compare=False)
    simulation_of: Any = dataclasses.field(default=None, repr=False, compare=False)
    detour_sides: tuple = ()
    notes: tuple[str, ...] = ()

    def judged_simulation(self):
        """The judge's simulation if it is still this plan's (the same scenario object, the
        same t and θ: a ``dataclasses.replace`` that changes them invalidates it), else None."""
        key = self.simulation_of
        if self.simulation is None or key is None:
            return None
        scenario, t, theta = key
        same = scenario is self.scenario and np.array_equal(t, self.t)
        return self.simulation if same and np.array_equal(theta, self.theta) else None

    @property
    def summary(self) -> dict[str, Any]:
        """Headline numbers (DESIGN §7)."""
        return summary(self, {
            "max_tip_deflection_m": float(np.max(np.abs(self.w_tip))),
            "coupled_max_error_m": self.dynamics.max_error_m,
            "residual_vibration_m": self.dynamics.residual_vibration_m,
            "oracle_max_gap_rad": float(np.max(self.oracle.gap)),
            "oracle_branch": evaluate.branch_label(self.oracle.branch),
            "oracle_branch_flips": self.oracle.flips,
        })

    def animate(self, **options):
        """This plan's motion under the coupled model as a Matplotlib animation (inline in a
        notebook): :func:`flexgps.plotting.animate` with the judge's simulation.

        A convenience reached through the top-level package, which imports Matplotlib lazily
        (as pandas' ``DataFrame.plot`` does): the planning layer itself imports no plotting.
        """
        import flexgps

        options.setdefault("simulation", self.judged_simulation())
        return flexgps.animate(self, **options)

    def trajectory_columns(self) -> dict[str, np.ndarray]:
        """The columns of ``trajectory.csv`` (DESIGN §7)."""
        return {
            "t": self.t,
            "desired_x": self.desired[:, 0],
            "desired_y": self.desired[:, 1],
            "tip_x": self.tip[:, 0],
            "tip_y": self.tip[:, 1],
            "theta1": self.theta[:, 0],
            "theta2": self.theta[:, 1],
            "w_tip": self.w_tip,
            "error": self.error,
        }


def summary(plan, middle: dict[str, Any]) -> dict[str, Any]:
    """A plan's headline numbers (DESIGN §7): errors, ΣDj and the GA stage's, then ``middle``
    (the arm's own: deflection, oracle, ...), the stages' exits, times, the clearance at the
    samples and on the coupled judge's fine grid. Shared by :class:`Plan` and the chain's
    ``ChainPlan``."""
    g, c = plan.ga, plan.clearance
    out: dict[str, Any] = {
        "max_error_m": float(np.max(plan.error)),
        "mean_error_m": float(np.mean(plan.error)),
        "total_joint_displacement": float(np.sum(plan.joint_step)),
        "ga_max_error_m": float(np.max(g.error)),
        "ga_total_joint_displacement": float(np.sum(g.dj)),
        "ga_total_fitness": float(np.sum(g.fitness)),
        **middle,
        "ga_exit_reasons": _counts(g.exit),
        "ps_exit_reasons": _counts(plan.pattern_search.exit),
        "ps_improved_points": int(np.count_nonzero(plan.pattern_search.improved)),
        "compile_time_s": plan.compile_time_s,
        "run_time_s": plan.run_time_s,
        "points": int(plan.t.shape[0]),
        "moved_points": int(np.count_nonzero(c.moved)),
        "ok": not plan.warnings,
        "warning_count": len(plan.warnings),
    }
    if c.path is not None:
        interior = slice(1, -1)
        has_interior = plan.t.shape[0] > 2
        out["path_clearance_m"] = float(np.min(c.path[interior])) if has_interior else math.inf
        out["tip_clearance_m"] = float(np.min(c.tip[interior])) if has_interior else math.inf
        out["arm_clearance_m"] = float(np.min(c.arm))
        out["arm_collision_instants"] = int(c.collisions.size)
    fine = getattr(plan.dynamics, "clearance", None)
    if fine is not None:  # the judge's fine grid, motion and settle, per obstacle
        out["fine_tip_clearance_m"] = min(fine.tip_m)
        out["fine_body_clearance_m"] = min(fine.body_m)
        out["collision_count"] = len(fine.contacts)
        out["first_collision_t_s"] = fine.contacts[0].start_s if fine.contacts else None
    return out


def _counts(labels) -> dict[str, int]:
    out: dict[str, int] = {}
    for label in labels:
        out[label] = out.get(label, 0) + 1
    return out


def _ga_stage(tr: PointTrace) -> GAStage:
    return GAStage(
        theta=tr.ga_theta.astype(float),
        error=tr.ga_error.astype(float),
        dj=tr.ga_dj.astype(float),
        fitness=tr.ga_fitness.astype(float),
        history_best=tr.ga_history_best.astype(float),
        history_mean=tr.ga_history_mean.astype(float),
        generations=tr.ga_generations.astype(int),
        exit=tuple(ga.EXIT_REASONS[int(c)] for c in tr.ga_exit),
    )


def _ps_stage(tr: PointTrace) -> PatternSearchStage:
    return PatternSearchStage(
        iterations=tr.ps_iterations.astype(int),
        evaluations=tr.ps_evaluations.astype(int),
        exit=tuple(ps.EXIT_REASONS[int(c)] for c in tr.ps_exit),  # 'not_run' without hybrid
        improved=tr.ps_improved.astype(bool),
    )


def assemble(prep: Prepared, seed: int, trace: PointTrace, compile_s: float, run_s: float) -> Plan:
    """Turn the compiled planner's per-point trace into a :class:`Plan` (host side)."""
    s = prep.scenario
    tr = jax.tree_util.tree_map(np.asarray, trace)
    theta = tr.theta.astype(float)
    stage = simulated = None
    if s.deflection == "coupled":  # the rigid plan, inverted through the coupled model
        t0 = time.perf_counter()
        theta, stage = inversion.invert(s, prep.t, theta, prep.targets)
        stage = dataclasses.replace(stage, time_s=time.perf_counter() - t0)
        simulated, w_tips = _coupled_simulation(s, prep, theta)  # the judge's too
        prep = prep._replace(w_tips=w_tips)
    tip = np.asarray(evaluate.tip_position(theta, prep.w_tips, s.arm.L1, s.arm.L2))
    error = np.linalg.norm(tip - prep.targets, axis=-1)
    prev = np.concatenate([np.asarray(s.theta0)[None], theta[:-1]], axis=0)
    joint_step = np.sum((theta - prev) ** 2, axis=-1)
    gap, branch, flips = evaluate.oracle_gap(theta, prep.targets, prep.w_tips, s.arm.L1, s.arm.L2)
    avoid = prep.avoidance
    dynamics, lines, sim = coupled.judge(
        s, prep.t, theta, prep.targets, float(np.max(error)), simulated=simulated
    )
    if stage is None:
        body = evaluate.body_clearance(prep, theta)
    else:  # the inverted joints bend against the deflection: the arm as it really is there
        body = _sampled_body(s, prep, sim)
    arm_clear = None if body is None else body.min(axis=(1, 2))
    depth = evaluate.collision_depth(body, evaluate.obstacle_margins(s))
    clear = Clearance(
        moved=np.zeros(prep.t.shape, bool) if avoid is None else np.asarray(avoid.moved),
        path=evaluate.clearance(s.obstacles, prep.targets),
        tip=evaluate.clearance(s.obstacles, tip),
        arm=arm_clear,
        collisions=evaluate.collision_instants(depth),
        body=body,
    )
    messages = list(prep.warnings)
    ps_stage = _ps_stage(tr)
    threshold = evaluate.error_threshold(
        s.planner.pattern_search.mesh_tolerance, s.arm.L1, s.arm.L2
    )
    if stage is not None:  # its samples trade the error for the motion: judged by the tolerance
        threshold = max(threshold, s.dynamics.error_tolerance)
    messages += evaluate.diagnose(
        prep.t, error, ps_stage.exit, int(flips), threshold=threshold, hybrid=s.planner.hybrid
    )
    if clear.collisions.size:
        first = clear.collisions[0]
        messages.append(
            f"the arm's links enter an obstacle at {clear.collisions.size} interior instant(s), "
            f"first t = {prep.t[first]:g} s (depth {depth[first]:.3g} m); like the paper, "
            "flexgps keeps only the tip out of obstacles"
        )
    if stage is not None:
        messages += inversion.diagnose(stage)
    messages += lines
    return Plan(
        scenario=s,
        seed=int(seed),
        t=prep.t,
        desired=prep.targets,
        tip=tip,
        theta=theta,
        w_tip=prep.w_tips,
        error=error,
        joint_step=joint_step,
        ga=_ga_stage(tr),
        pattern_search=ps_stage,
        oracle=OracleCheck(gap=gap, branch=branch, flips=int(flips)),
        clearance=clear,
        dynamics=dynamics,
        inversion=stage,
        warnings=tuple(messages),
        simulation=sim,
        simulation_of=(s, prep.t.copy(), theta.copy()),
        compile_time_s=float(compile_s),
        run_time_s=float(run_s),
        detour_sides=prep.sides,
        notes=prep.notes,
    )


def _sample_indices(s: Scenario, prep: Prepared) -> np.ndarray:
    """(n,) the coupled judge's fine-grid indices of the sample instants t_k."""
    return dynamics.grid(s.arm, prep.t, dt=s.dynamics.dt, settle=s.dynamics.settle).sample_indices()


def _coupled_simulation(s: Scenario, prep: Prepared, theta) -> tuple[tuple, np.ndarray]:
    """The coupled simulation of ``theta`` (n, 2) rad, :func:`coupled.simulate`'s ``(Simulation,
    note)``, which the judge reuses; and w(L2, t_k) at the sample instants, (n,) m."""
    with np.errstate(all="ignore"):  # a diverged simulation is the judge's to report
        simulated = coupled.simulate(s, prep.t, theta, prep.targets)
    w_tips = np.asarray(simulated[0].w_tip[_sample_indices(s, prep)], dtype=float)
    return simulated, w_tips


def _sampled_body(s: Scenario, prep: Prepared, sim) -> np.ndarray | None:
    """(n, M, 2) the links' clearances (m) at the samples in the coupled simulation ``sim``: link
    2 as it bends there (φ·η), not as the planner's rigid model draws it (a coupled plan's
    joints are off the rigid IK on purpose: fast-obstacle's read 8.96 mm deep that way)."""
    at = _sample_indices(s, prep)
    samples = sim._replace(theta=np.asarray(sim.theta)[at], eta=np.asarray(sim.eta)[at],
                           tip=np.asarray(sim.tip)[at])  # the n instants only, not the grid
    body = coupled.body_clearance(s, samples)
    return None if body is None else np.asarray(body[0][:, :, 1:])


def check_seed(seed) -> int:
    """A PRNG seed: a non-negative integer below 2**32 (the key's word), else ValueError."""
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or not 0 <= seed < 2**32:
        raise ValueError(f"seed must be an integer in [0, 2**32), got {seed!r}")
    return int(seed)


def plan(scenario: Scenario | str, seed: int = 0, **overrides) -> Plan | ChainPlan:
    """Plan the joint trajectory of ``scenario`` (DESIGN §4).

    Args:
      scenario: a :class:`Scenario`, a built-in name (``"paper-line"``, ...) or a TOML path.
      seed: PRNG seed (int in [0, 2**32)); the same seed and options give the same plan.
      **overrides: scenario fields or shortcuts, see
        :func:`flexgps.planning.scenarios.apply_overrides` (e.g. ``c1=0.5``,
        ``generations=50``, ``method="whole-path"``).

    Returns:
      :class:`Plan`, or for an arm of links other than the paper's (rigid, flexible) pair
      (``flexgps.Arm(links=…)``, a :class:`~flexgps.physics.chain.Chain`) a
      :class:`~flexgps.planning.chain_plan.ChainPlan`. What is not good about it is in
      ``plan.warnings`` (``summary["ok"]`` is
      False) and is also issued with :func:`warnings.warn`: :class:`PlanWarning`, or
      ``EndpointInsideWarning`` for an endpoint inside an obstacle.
    """
    seed = check_seed(seed)
    if isinstance(scenario, (str, os.PathLike)):
        scenario = load_scenario(scenario)
    elif not isinstance(scenario, Scenario):
        raise TypeError(
            "plan(scenario) must be a Scenario, a built-in name or a .toml path, got "
            f"{scenario!r:.80} ({type(scenario).__name__})"
        )
    if overrides:
        scenario = apply_overrides(scenario, **overrides)
    if isinstance(scenario.arm, Chain):  # any chain but the paper's (rigid, flexible) pair
        from flexgps.planning.chain_plan import plan_prepared, prepare_chain

        prep = prepare_chain(scenario)
        result = plan_prepared(prep, seed)
    else:
        prep = prepare(scenario)  # EndpointInsideWarning is issued here
        key, problem = jax.random.PRNGKey(seed), problem_arrays(prep)
        compiled, compile_s = compiled_plan(key, problem, scenario.planner)
        t0 = time.perf_counter()
        trace = jax.block_until_ready(compiled(key, problem))
        run_s = time.perf_counter() - t0
        result = assemble(prep, seed, trace, compile_s, run_s)
    news = result.warnings[len(prep.warnings) :]  # the endpoints' lines were issued already
    if news:
        warnings.warn(f"{scenario.name}: " + "; ".join(news), PlanWarning, stacklevel=2)
    return result
