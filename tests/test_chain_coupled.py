"""Planning a chain of links under the coupled model (DESIGN §9–10, issue 12).

(a) the derivative the inversion descends: the chain simulator's forward-mode Jacobian in the
joint samples (through its custom JVP of the modal rows) against central differences, reverse
mode against forward mode, and a tangent in the model's arrays refused; (b) the paper's pair as
a Chain inverts as the two-link arm does; (c) the built-in ``three-link-fast-line``: the coupled
plan stays on the path where the rigid one does not, its samples are the simulation's, its
result document carries the inversion; (d) a sweep of the coupled chain planner equals its plans.
Tolerances are stated and justified where they are asserted.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import flexgps
from flexgps.io.results import result_document
from flexgps.physics import _timelaw, chain_dynamics
from flexgps.planning import inversion
from flexgps.planning.builtins import THREE_LINK

# ----------------------------------------------------------------------------------------------
# (a) the derivative


def _min_jerk(s):
    return 10 * s**3 - 15 * s**4 + 6 * s**5


T = np.linspace(0.0, 1.0, 11)
THETA = np.stack([0.5 - 0.4 * _min_jerk(T), 0.3 * _min_jerk(T), 1.0 - 0.8 * _min_jerk(T)], -1)


@pytest.fixture(scope="module")
def tip_of_interior():
    """The tip on the fine grid (T·2,) m as a function of the 9 interior samples' 27 angles."""
    g = chain_dynamics.chain_grid(THREE_LINK, T, settle=0.3)
    model = jax.tree.map(jnp.asarray, chain_dynamics.chain_model(THREE_LINK))
    grid = _timelaw.Grid(jnp.asarray(g.knots), jax.tree.map(jnp.asarray, g.law),
                         jnp.asarray(g.step), jnp.asarray(g.n_motion), jnp.asarray(g.n_settle))
    ends = jnp.asarray(THETA[[0, -1]])

    @jax.jit
    def tip(x, model=model):
        theta = jnp.concatenate([ends[:1], x.reshape(-1, 3), ends[1:]])
        sim = chain_dynamics.chain_trajectory(model, grid, theta, steps=g.steps, jumps=True)
        return sim.tip.ravel()

    return tip, jnp.asarray(THETA[1:-1].ravel()), model, grid, g.steps


def test_the_jacobian_in_the_joint_samples_equals_central_differences(tip_of_interior):
    """Float64; central differences with h = 1e-6 rad err by h²·f''' (~1e-12 of the scale) and
    by rounding ε·|f|/h (~2e-10 m for a 1.2 m tip). Measured (637 RK4 steps): the largest
    difference 1.1e-10 of the Jacobian's largest entry (2.2 m/rad), the vector–Jacobian
    product's 2.5e-17 of its scale. Bounds 1e-6 and 1e-10 (still far below any real error: a
    dropped term of the rows' derivative changes entries by percents)."""
    tip, x, _, _, _ = tip_of_interior
    jac = np.asarray(jax.jacfwd(tip)(x))
    h = 1e-6
    eye = np.eye(x.shape[0])
    fd = np.stack([(np.asarray(tip(x + h * e)) - np.asarray(tip(x - h * e))) / (2 * h)
                   for e in eye], -1)
    scale = float(np.max(np.abs(jac)))
    assert scale > 0.1  # the tip moves with the joints (m/rad)
    assert float(np.max(np.abs(jac - fd))) <= 1e-6 * scale
    # Reverse mode transposes the same linear rule: a vector–Jacobian product equals Jᵀ·v.
    v = jnp.asarray(np.random.default_rng(0).standard_normal(jac.shape[0]))
    _, pull = jax.vjp(tip, x)
    np.testing.assert_allclose(np.asarray(pull(v)[0]), jac.T @ np.asarray(v), rtol=0,
                               atol=1e-10 * scale * float(np.sum(np.abs(v))))


def test_a_tangent_in_the_models_arrays_is_refused(tip_of_interior):
    tip, x, model, _, _ = tip_of_interior
    with pytest.raises(NotImplementedError, match="joint motion only"):
        jax.jacfwd(lambda m: tip(x, m))(model)


# ----------------------------------------------------------------------------------------------
# (b) the paper's pair as a chain


def test_the_paper_pair_as_a_chain_inverts_as_the_two_link_arm():
    """fast-line shortened (11 samples, 1 s, 0.3 s settle): the same start plan inverted through
    the two-link model and through the (rigid, flexible) chain's. Both simulate the same
    equations by the same RK4 (test_chain_dynamics: tips equal to 1e-12 m), so the two
    Levenberg–Marquardt runs take the same steps up to rounding. Measured (float64): 4 steps
    each, θ equal to 4.4e-16 rad, the costs equal, the start errors (25.4 mm) to 3e-16
    relative. Bounds: 1e-8 rad, 1e-6 and 1e-9 relative (rounding amplified by the solver's
    linear solves, far below the 26 mrad the inversion moves the plan)."""
    sc = flexgps.load_scenario("fast-line")
    sc = sc.replace(path=dataclasses.replace(sc.path, points=11, duration=1.0),
                    dynamics=dataclasses.replace(sc.dynamics, settle=0.3))
    rigid = flexgps.plan(sc, seed=0, deflection="rigid")
    two, stage2 = inversion.invert(sc, rigid.t, rigid.theta, rigid.desired)
    chain, stage_c = inversion.invert(sc.replace(arm=sc.arm.to_chain()), rigid.t, rigid.theta,
                                      rigid.desired)
    assert stage2.start_max_error_m > 1e-3  # there is something to invert
    assert stage_c.iterations == stage2.iterations and stage_c.exit == stage2.exit
    assert stage_c.start_max_error_m == pytest.approx(stage2.start_max_error_m, rel=1e-9)
    assert stage_c.cost == pytest.approx(stage2.cost, rel=1e-6)
    np.testing.assert_allclose(chain, two, rtol=0, atol=1e-8)
    assert float(np.max(np.abs(two - rigid.theta))) > 1e-3  # and the inversion moved the plan


# ----------------------------------------------------------------------------------------------
# (c) the built-in


@pytest.fixture(scope="module")
def fast_three():
    return {d: flexgps.plan("three-link-fast-line", seed=0, deflection=d)
            for d in ("rigid", "coupled")}


def test_the_coupled_chain_plan_stays_on_the_path_where_the_rigid_one_does_not(fast_three):
    rigid, plan = fast_three["rigid"], fast_three["coupled"]
    # Measured, seed 0: the rigid plan's coupled error 62.4 mm and residual 33.5 mm; the coupled
    # plan's 1.31 mm and 0.50 mm. Bounds: the rigid error at least 30 mm (the built-in's point),
    # the coupled plan's both within 0.05 of the rigid one's (issue 8's target).
    assert rigid.dynamics.max_error_m >= 0.03
    assert plan.dynamics.max_error_m <= 0.05 * rigid.dynamics.max_error_m
    assert plan.dynamics.residual_vibration_m <= 0.05 * rigid.dynamics.residual_vibration_m
    stage = plan.inversion
    assert stage.start_max_error_m == pytest.approx(rigid.dynamics.max_error_m, rel=1e-6)
    assert stage.start_residual_vibration_m == pytest.approx(
        rigid.dynamics.residual_vibration_m, rel=1e-6)
    assert stage.cost < stage.cost0 and stage.iterations >= 1
    assert rigid.inversion is None
    # The plan's sampled figures are the coupled model's: the same simulation, at the samples.
    sim, _ = plan.simulation
    at = np.rint(plan.t / plan.dynamics.dt_s).astype(int)
    np.testing.assert_allclose(plan.end_w, sim.end_w[at], atol=1e-12)
    np.testing.assert_allclose(plan.tip, sim.tip[at], atol=1e-9)
    assert plan.dynamics.max_error_between_samples_m == pytest.approx(plan.dynamics.max_error_m)
    np.testing.assert_array_equal(plan.theta[[0, -1]], rigid.theta[[0, -1]])


def test_the_coupled_chain_plans_document_carries_the_inversion(fast_three):
    doc = json.loads(json.dumps(result_document(fast_three["coupled"])))
    inv = doc["inversion"]
    assert inv["iterations"] == fast_three["coupled"].inversion.iterations
    assert inv["start_max_error_m"] > doc["dynamics"]["max_error_m"]
    assert doc["definition"]["deflection"]["model"] == "coupled"
    assert json.loads(json.dumps(result_document(fast_three["rigid"])))["inversion"] is None


# ----------------------------------------------------------------------------------------------
# (d) a sweep


def test_a_sweep_of_the_coupled_chain_planner_equals_its_plans():
    """Two members in one vmapped inversion: the same operations batched as the single plan
    (the two-link sweep measured 9e-16 rad); bound 1e-9 rad. 21 samples keep it short."""
    sc = flexgps.load_scenario("three-link-fast-line")
    sc = sc.replace(path=dataclasses.replace(sc.path, points=21))
    res = flexgps.sweep(sc, c1=[0.5, 0.9], seeds=[0])
    assert res.theta.shape == (2, 21, 3)
    plan = flexgps.plan(sc, seed=0, c1=0.9)
    i = int(np.flatnonzero(res.c1 == 0.9)[0])
    np.testing.assert_allclose(res.theta[i], plan.theta, atol=1e-9)
    assert res.max_error[i] == pytest.approx(plan.summary["max_error_m"], rel=1e-6)
    assert res.total_joint_displacement[i] == pytest.approx(
        plan.summary["total_joint_displacement"], rel=1e-9)


def test_the_scenario_file_is_the_builtin():
    path = Path(__file__).resolve().parents[1] / "docs" / "scenarios" / "three-link-fast-line.toml"
    sc = flexgps.load_scenario(path)
    assert sc == flexgps.load_scenario("three-link-fast-line")
    assert sc.deflection == "coupled" and sc.arm.n == 3
