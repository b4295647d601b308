"""``plan`` for a chain of links: the compiled chain planner's result and how it is judged.

The chain's counterpart of :mod:`flexgps.planning._plan` (DESIGN §10): one compiled call plans
the path (:mod:`.chain_core`), then the host measures the plan against the minimum-displacement
oracle (:mod:`flexgps.physics.chain_ik`) point by point and along the path, and checks every link
against the obstacles at the samples.
"""

from __future__ import annotations

import dataclasses
import math
import time
from typing import Any

import jax
import numpy as np

from flexgps.physics import chain_deflection, chain_ik
from flexgps.physics import chain_kinematics as ck
from flexgps.physics.chain_dynamics import chain_grid
from flexgps.planning import evaluate, inversion
from flexgps.planning._plan import _ga_stage, _ps_stage, summary
from flexgps.planning.chain_judge import judge_chain, simulate_plan
from flexgps.planning.chain_problem import (
    ChainPrepared,
    chain_problem_arrays,
    compiled_chain_plan,
    prepare_chain,
)
from flexgps.planning.records import (
    Clearance,
    DynamicsCheck,
    GAStage,
    InversionStage,
    PatternSearchStage,
)
from flexgps.planning.scenarios import Scenario, link_radii

__all__ = [
    "ChainOracle",
    "ChainPlan",
    "assemble_chain",
    "plan_prepared",
    "prepare_chain",
    "simulation_columns",
]

#: Vertices of each link's polyline in the sampled clearance (as
#: :data:`flexgps.planning.evaluate.STATIONS` for the two-link arm's link 2).
STATIONS = evaluate.STATIONS


@dataclasses.dataclass(frozen=True)
class ChainOracle:
    """The plan against the minimum-displacement inverse kinematics (DESIGN §10), N points.

    Attributes:
      theta: (N, n) rad, the greedy oracle chain from θ0: θ*_k = argmin ‖θ − θ*_{k−1}‖² on the path.
      dj: (N,) rad², its Dj_k; ``dj.sum()`` is the ΣDj a plan is compared with.
      local_dj: (N,) rad², per point the least Dj that tracks p_k exactly from the *plan's own*
        θ_{k−1} (the minimum-displacement IK started there).
      dj_gap: (N,) rad², the plan's Dj_k − local_dj_k: ≥ 0 for a plan that tracks exactly; it
        is what the plan's choice along the self-motion costs at that point.
      gap: (N,) rad, ‖θ_k − θ_k^local‖, the joint-space distance to that local solution.
      converged: (N,) bool, the local solves met their tolerance.
    """

    theta: np.ndarray
    dj: np.ndarray
    local_dj: np.ndarray
    dj_gap: np.ndarray
    gap: np.ndarray
    converged: np.ndarray

    @property
    def total_dj(self) -> float:
        """ΣDj of the oracle chain, rad²."""
        return float(np.sum(self.dj))


@dataclasses.dataclass(frozen=True)
class ChainPlan:
    """A planned joint trajectory of a chain of n links (N path points).

    Attributes:
      scenario, seed: what was planned. t: (N,) s; desired: (N, 2) m, after obstacle avoidance.
      tip: (N, 2) m achieved; theta: (N, n) rad, the final joint angles.
      end_w, end_slope: (N, n) every link's end deflection w_j(L_j, t_k) (m) and slope (rad)
        under the planner's model (with 'coupled', the coupled simulation's at the samples).
      error: (N,) m, ‖p(θ_k, t_k) − p_k‖ (eq. 13 per point); joint_step: (N,) rad², Dj_k.
      ga, pattern_search: the stage records (:mod:`.records`; angles (N, n)).
      oracle: :class:`ChainOracle`; clearance: every link at the samples
        (:class:`~.records.Clearance`, ``body`` (N, M, n)).
      warnings: one line per thing that is not good about the plan; empty means it is good.
      compile_time_s, run_time_s: compile time (0.0 if cached) and the compiled call's time.
      dynamics: the plan judged under the coupled model on a fine grid
        (:class:`~.records.DynamicsCheck`, :mod:`flexgps.planning.chain_judge`).
      simulation: ``(ChainSimulation, desired (T, 2) m)``, the judge's own.
      inversion: the coupled planner's inversion (:class:`~.records.InversionStage`,
        :mod:`flexgps.planning.inversion`), None for the 'free' and 'rigid' models.
    """

    scenario: Scenario
    seed: int
    t: np.ndarray
    desired: np.ndarray
    tip: np.ndarray
    theta: np.ndarray
    end_w: np.ndarray
    end_slope: np.ndarray
    error: np.ndarray
    joint_step: np.ndarray
    ga: GAStage
    pattern_search: PatternSearchStage
    oracle: ChainOracle
    clearance: Clearance
    warnings: tuple[str, ...]
    compile_time_s: float
    run_time_s: float
    dynamics: DynamicsCheck | None = None
    simulation: Any = dataclasses.field(default=None, repr=False, compare=False)
    inversion: InversionStage | None = None

    @property
    def links(self) -> int:
        """n, the chain's number of links (joints)."""
        return int(self.theta.shape[1])

    @property
    def summary(self) -> dict[str, Any]:
        """Headline numbers (DESIGN §7), with the oracle's ΣDj and the plan's ratio to it."""
        o = self.oracle
        total = float(np.sum(self.joint_step))
        return summary(self, {
            "links": self.links,
            "max_end_deflection_m": float(np.max(np.abs(self.end_w))),
            "oracle_total_joint_displacement": o.total_dj,
            "oracle_ratio": total / o.total_dj if o.total_dj > 0 else math.inf,
            "oracle_max_dj_gap": float(np.max(o.dj_gap)),
            "oracle_max_gap_rad": float(np.max(o.gap)),
            "coupled_max_error_m": None if self.dynamics is None else self.dynamics.max_error_m,
            "residual_vibration_m": (None if self.dynamics is None
                                     else self.dynamics.residual_vibration_m),
        })

    def trajectory_columns(self) -> dict[str, np.ndarray]:
        """The columns of ``trajectory.csv``: t, desired and tip (x, y), θ1 … θn, every link's
        end deflection w1 … wn (m), the error."""
        out = {
            "t": self.t,
            "desired_x": self.desired[:, 0],
            "desired_y": self.desired[:, 1],
            "tip_x": self.tip[:, 0],
            "tip_y": self.tip[:, 1],
        }
        out.update({f"theta{j + 1}": self.theta[:, j] for j in range(self.links)})
        out.update({f"w{j + 1}": self.end_w[:, j] for j in range(self.links)})
        out["error"] = self.error
        return out


def _oracle(prep: ChainPrepared, theta: np.ndarray, joint_step: np.ndarray) -> ChainOracle:
    s = prep.scenario
    prev = np.concatenate([np.asarray(s.theta0)[None], theta[:-1]], axis=0)
    with jax.enable_x64(True):
        local = chain_ik.min_displacement_ik(
            prev, prep.targets, s.arm.lengths, prep.end_w, prep.end_slope
        )
        local = jax.tree_util.tree_map(np.asarray, local)
    local_dj = np.sum((local.theta - prev) ** 2, axis=-1)
    return ChainOracle(
        theta=np.asarray(prep.oracle.theta, float),
        dj=np.asarray(prep.oracle.dj, float),
        local_dj=local_dj,
        dj_gap=joint_step - local_dj,
        gap=np.linalg.norm(theta - local.theta, axis=-1),
        converged=np.asarray(local.converged, bool),
    )


def body_clearance(prep: ChainPrepared, theta: np.ndarray, eta=None) -> np.ndarray | None:
    """Signed distance (m) of every link to every obstacle at each sample, (N, M, n).

    Each link is the polyline through :data:`STATIONS` points of its deflected curve under the
    planner's sampling model (or, given ``eta`` (N, modes), the coupled model's modal
    coordinates at the samples), thickened by the scenario's ``link_radius``; obstacles are the
    exact shapes inflated by their margins (as :func:`flexgps.planning.evaluate.body_clearance`).
    None without obstacles.
    """
    s = prep.scenario
    if not s.obstacles:
        return None
    lengths = s.arm.lengths
    stations = np.linspace(0.0, 1.0, STATIONS)[None, :] * lengths[:, None]  # (n, S)
    with jax.enable_x64(True):
        if eta is None:
            w = chain_deflection.body_deflection(prep.deflection, stations, prep.t)
        else:
            w = chain_deflection.modal_body_deflection(prep.deflection, stations, eta)
        pts = np.asarray(ck.body_points(theta, lengths, stations, w, prep.end_slope))
    parts = tuple(pts[:, j] for j in range(lengths.shape[0]))
    return evaluate.body_distances(evaluate.exact_shapes(s.obstacles), link_radii(s), parts)


def _clearance(prep: ChainPrepared, tip: np.ndarray, theta: np.ndarray, eta=None) -> Clearance:
    s, avoid = prep.scenario, prep.avoidance
    body = body_clearance(prep, theta, eta)
    arm = None if body is None else body.min(axis=(1, 2))
    depth = evaluate.collision_depth(body, evaluate.obstacle_margins(s))
    return Clearance(
        moved=np.zeros(prep.t.shape, bool) if avoid is None else np.asarray(avoid.moved),
        path=evaluate.clearance(s.obstacles, prep.targets),
        tip=evaluate.clearance(s.obstacles, tip),
        arm=arm,
        collisions=evaluate.collision_instants(depth),
        body=body,
    )


def _coupled(prep: ChainPrepared, theta: np.ndarray):
    """The rigid plan inverted through the coupled model (:func:`.inversion.invert`):
    ``(theta, stage, prep with the coupled end deflections and slopes at the samples, the modal
    coordinates there (N, modes), the judge's (simulation, desired, note))``."""
    s = prep.scenario
    t0 = time.perf_counter()
    theta, stage = inversion.invert(s, prep.t, theta, prep.targets)
    stage = dataclasses.replace(stage, time_s=time.perf_counter() - t0)
    simulated = simulate_plan(s, prep.t, theta, prep.targets)
    sim = simulated[0]
    at = chain_grid(s.arm, prep.t, dt=s.dynamics.dt, settle=s.dynamics.settle).sample_indices()
    prep = prep._replace(end_w=sim.end_w[at].astype(float),
                         end_slope=sim.end_slope[at].astype(float))
    return theta, stage, prep, sim.eta[at], simulated


def assemble_chain(prep: ChainPrepared, seed: int, trace, compile_s: float,
                   run_s: float) -> ChainPlan:
    """Turn the compiled chain planner's per-point trace into a :class:`ChainPlan` (host side).

    With ``deflection = 'coupled'`` the trace is the rigid plan; it is inverted through the
    coupled model here, and the plan's tip, error, oracle gap and clearance at the samples are
    then the coupled model's."""
    s = prep.scenario
    tr = jax.tree_util.tree_map(np.asarray, trace)
    theta = tr.theta.astype(float)
    stage = eta = simulated = None
    if s.deflection == "coupled":
        theta, stage, prep, eta, simulated = _coupled(prep, theta)
    lengths = s.arm.lengths
    with jax.enable_x64(True):
        tip = np.asarray(ck.tip_position(theta, lengths, prep.end_w, prep.end_slope))
    error = np.linalg.norm(tip - prep.targets, axis=-1)
    prev = np.concatenate([np.asarray(s.theta0)[None], theta[:-1]], axis=0)
    joint_step = np.sum((theta - prev) ** 2, axis=-1)
    oracle = _oracle(prep, theta, joint_step)
    clear = _clearance(prep, tip, theta, eta)
    ps_stage = _ps_stage(tr)
    threshold = evaluate.error_threshold(s.planner.pattern_search.mesh_tolerance, s.arm.reach, 0)
    if stage is not None:  # its samples trade the error for the motion: judged by the tolerance
        threshold = max(threshold, s.dynamics.error_tolerance)
    messages = list(prep.warnings)
    messages += evaluate.diagnose(
        prep.t, error, ps_stage.exit, 0, threshold=threshold, hybrid=s.planner.hybrid
    )
    if clear.collisions.size:
        first = clear.collisions[0]
        depth = evaluate.collision_depth(clear.body, evaluate.obstacle_margins(s))[first]
        messages.append(
            f"the arm's links enter an obstacle at {clear.collisions.size} interior sample(s), "
            f"first t = {prep.t[first]:g} s (depth {depth:.3g} m); "
            + ("the self-motion found no clear configuration there" if s.body == "self-motion"
               else "the planner keeps only the tip out of obstacles")
        )
    if stage is not None:
        messages += inversion.diagnose(stage)
    dynamics, lines, simulation = judge_chain(
        s, prep.t, theta, prep.targets, None if stage is not None else prep.deflection,
        float(np.max(error)), simulated=simulated, deflection=prep.deflection,
    )
    messages += lines
    return ChainPlan(
        scenario=s, seed=int(seed), t=prep.t, desired=prep.targets, tip=tip, theta=theta,
        end_w=prep.end_w, end_slope=prep.end_slope, error=error, joint_step=joint_step,
        ga=_ga_stage(tr), pattern_search=ps_stage, oracle=oracle, clearance=clear,
        warnings=tuple(messages), compile_time_s=float(compile_s), run_time_s=float(run_s),
        dynamics=dynamics, simulation=simulation, inversion=stage,
    )


def simulation_columns(plan: ChainPlan) -> dict[str, np.ndarray]:
    """The columns of ``dynamics.csv`` for a chain plan: t, θ1 … θn (rad), every flexible
    link's end deflection w1 … wn (m, 0 for rigid links), the tip and desired (x, y) (m),
    the coupled error (m)."""
    sim, desired = plan.simulation
    n = plan.links
    out = {"t": sim.t}
    out.update({f"theta{j + 1}": sim.theta[:, j] for j in range(n)})
    out.update({f"w{j + 1}": sim.end_w[:, j] for j in range(n)})
    out.update({"tip_x": sim.tip[:, 0], "tip_y": sim.tip[:, 1], "desired_x": desired[:, 0],
                "desired_y": desired[:, 1],
                "error": np.linalg.norm(sim.tip - desired, axis=-1)})
    return out


def plan_prepared(prep: ChainPrepared, seed: int) -> ChainPlan:
    """Plan a prepared chain scenario (``flexgps.plan`` dispatches here; checked input)."""
    key, problem = jax.random.PRNGKey(seed), chain_problem_arrays(prep)
    compiled, compile_s = compiled_chain_plan(key, problem, prep.scenario.planner)
    t0 = time.perf_counter()
    trace = jax.block_until_ready(compiled(key, problem))
    run_s = time.perf_counter() - t0
    return assemble_chain(prep, seed, trace, compile_s, run_s)
