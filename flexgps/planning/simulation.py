"""A plan under the coupled rigid–flexible model: :func:`simulate` of a :class:`Plan` or of samples.

The planner's own deflection models (the paper's free vibration, or rigid) do not depend on the
motion; this drives the plan's joint samples, joined by the not-a-knot cubic time law, through
the motion-driven modal equations of :mod:`flexgps.physics.dynamics` (DESIGN §9), and measures the
tip against the path's own continuous form (:mod:`flexgps.planning.coupled`).
"""

from __future__ import annotations

import numpy as np

from flexgps.physics import Arm, Simulation
from flexgps.physics import simulate as simulate_samples
from flexgps.planning import coupled
from flexgps.planning._plan import Plan


def simulate(plan_or_arm: Plan | Arm, t=None, theta=None, **options) -> Simulation:
    """``simulate(plan)`` or ``simulate(arm, t=…, theta=…)``: the coupled model on a fine grid.

    Args:
      plan_or_arm: a :class:`Plan` (its arm, sample times, joint angles and path are used, with
        its scenario's :class:`~flexgps.planning.DynamicsOptions`), or an :class:`~flexgps.Arm`
        with ``t`` (n,) s and ``theta`` (n, 2) or (P, n, 2) rad.
      **options: ``dt``, ``settle``, ``eta0``, ``jumps`` of
        :func:`flexgps.physics.dynamics.simulate` (for a plan they replace the scenario's).

    Returns:
      :class:`~flexgps.physics.Simulation` (t, theta, theta_dot, theta_ddot, eta, eta_dot,
      w_tip, tip, torque on the fine grid); for a plan on a chain of links
      (:class:`~flexgps.planning.chain_plan.ChainPlan`) its judge's
      :class:`~flexgps.physics.chain_dynamics.ChainSimulation` (no options). For a plan, numpy
      arrays with ``desired`` (T, 2), the
      path at the same instants, and ``error`` (T,); for an arm (no path), they are None.
    """
    from flexgps.planning.chain_plan import ChainPlan

    if isinstance(plan_or_arm, ChainPlan):  # a chain of links: its judge's own simulation
        if t is not None or theta is not None or options:
            raise TypeError(
                "simulate(plan) of a chain of links returns its judge's simulation and takes no "
                "t, theta or options; for others call "
                "flexgps.physics.chain_dynamics.simulate_chain(plan.scenario.arm, plan.t, ...)"
            )
        return plan_or_arm.simulation[0]
    if isinstance(plan_or_arm, Plan):
        if t is not None or theta is not None:
            raise TypeError("simulate(plan) takes the plan's own t and theta; pass no t or theta")
        plan = plan_or_arm
        cached = plan.judged_simulation()
        if not options and cached is not None:  # the judge's own, on its options
            return cached
        sim, _ = coupled.simulate(plan.scenario, plan.t, plan.theta, plan.desired, **options)
        return sim
    if not isinstance(plan_or_arm, Arm):
        raise TypeError(
            f"simulate needs a flexgps.Plan or a flexgps.Arm, got {type(plan_or_arm).__name__}"
        )
    if t is None or theta is None:
        raise TypeError("simulate(arm, t=..., theta=...) needs the sample times and angles")
    return simulate_samples(plan_or_arm, t, theta, **options)


def sampled_model_error(plan: Plan, sim: Simulation) -> np.ndarray:
    """(T,) m: the tip error on ``sim``'s grid under the plan's own deflection model.

    The time law's θ(t) with the planner's w(L2, t) (free vibration or rigid) against the same
    desired path: what the planner believes between (and at) its samples. ``sim`` is
    ``simulate(plan)`` (it carries the desired path).
    """
    if sim.desired is None:
        raise ValueError("sampled_model_error needs simulate(plan): the simulation has no path")
    believed = coupled.planner_model_tip(plan.scenario, sim)
    return np.linalg.norm(believed - np.asarray(sim.desired), axis=-1)


def simulation_columns(sim: Simulation) -> dict[str, np.ndarray]:
    """The columns of ``dynamics.csv``: t, θ, θ̇, θ̈ per joint, w_tip, tip, desired, error, τ.

    ``sim`` is one simulation of a plan (``simulate(plan)``, so desired and error are set).
    """
    if sim.desired is None or np.ndim(sim.t) != 1:
        raise ValueError("simulation_columns needs one simulate(plan) result (with its path)")
    joints = np.shape(sim.theta)[-1]
    out: dict[str, np.ndarray] = {"t": np.asarray(sim.t)}
    for name, values in (
        ("theta", sim.theta),
        ("theta_dot", sim.theta_dot),
        ("theta_ddot", sim.theta_ddot),
    ):
        out.update({f"{name}{j + 1}": np.asarray(values)[:, j] for j in range(joints)})
    tip, desired = np.asarray(sim.tip), np.asarray(sim.desired)
    out.update(
        w_tip=np.asarray(sim.w_tip),
        tip_x=tip[:, 0],
        tip_y=tip[:, 1],
        desired_x=desired[:, 0],
        desired_y=desired[:, 1],
        error=np.asarray(sim.error),
    )
    out.update({f"torque{j + 1}": np.asarray(sim.torque)[:, j] for j in range(joints)})
    return out
