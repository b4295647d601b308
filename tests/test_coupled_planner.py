"""The coupled planner (deflection = "coupled", flexgps.planning.inversion) and its solver
(flexgps.optim.least_squares), on the fast built-in cases.

The planner's figures are judged by the same coupled judge as every plan (tests/test_coupled.py
checks the judge against independent references). The Levenberg–Marquardt solver is checked
against closed forms (linear least squares by numpy's lstsq, Rosenbrock's minimum).
"""

from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import flexgps
from flexgps.optim import least_squares as ls
from flexgps.planning import inversion

SCENARIOS = Path(__file__).resolve().parents[1] / "docs" / "scenarios"


# ----------------------------------------------------------------------------------------------
# The solver


def test_linear_least_squares_equals_lstsq():
    rng = np.random.default_rng(0)
    a, b = rng.normal(size=(30, 6)), rng.normal(size=30)
    options = ls.LMOptions(tolerance=1e-15, max_iterations=50)
    r = ls.minimize(lambda x: jnp.asarray(a) @ x - jnp.asarray(b), jnp.zeros(6), options)
    ref = np.linalg.lstsq(a, b, rcond=None)[0]
    # Damped Gauss–Newton on a linear residual contracts the error by μ/(1 + μ) a step.
    np.testing.assert_allclose(r.x, ref, atol=1e-10)
    assert ls.EXIT_REASONS[int(r.exit_reason)] == "cost_tolerance"
    assert float(r.cost) == pytest.approx(0.5 * np.sum((a @ ref - b) ** 2), rel=1e-12)
    hist = np.asarray(r.history)[: int(r.iterations) + 1]
    assert hist[0] == pytest.approx(0.5 * np.sum(b**2)) and np.all(np.diff(hist) <= 0)


def test_rosenbrock_reaches_its_minimum_and_the_exit_reasons():
    def rosen(x):
        return jnp.stack([10.0 * (x[1] - x[0] ** 2), 1.0 - x[0]])

    r = ls.minimize(rosen, jnp.asarray([-1.2, 1.0]), ls.LMOptions(max_iterations=100))
    np.testing.assert_allclose(r.x, [1.0, 1.0], atol=1e-8)
    assert ls.EXIT_REASONS[int(r.exit_reason)] == "cost_tolerance"
    few = ls.minimize(rosen, jnp.asarray([-1.2, 1.0]), ls.LMOptions(max_iterations=2))
    assert int(few.iterations) == 2 and ls.EXIT_REASONS[int(few.exit_reason)] == "max_iterations"
    bad = ls.minimize(lambda x: x / 0.0 * jnp.nan, jnp.ones(2))
    assert ls.EXIT_REASONS[int(bad.exit_reason)] == "non_finite" and int(bad.iterations) == 0
    # vmapped over start points, each equals its own run
    starts = jnp.asarray([[-1.2, 1.0], [2.0, 2.0], [0.0, 0.0]])
    batch = jax.vmap(lambda x0: ls.run(rosen, x0, ls.LMOptions(max_iterations=100)))(starts)
    for i in range(3):
        one = ls.minimize(rosen, starts[i], ls.LMOptions(max_iterations=100))
        np.testing.assert_allclose(batch.x[i], one.x, atol=1e-12)


def test_bad_solver_input_is_named():
    with pytest.raises(ValueError, match="LMOptions.max_damping must exceed initial_damping"):
        ls.LMOptions(initial_damping=1.0, max_damping=0.5)
    with pytest.raises(ValueError, match="LMOptions.damping_decrease must be in"):
        ls.LMOptions(damping_decrease=2.0)
    with pytest.raises(ValueError, match="x0 must be a 1-D float array"):
        ls.minimize(lambda x: x, jnp.zeros((2, 2)))
    with pytest.raises(ValueError, match="x0 must be finite"):
        ls.minimize(lambda x: x, jnp.asarray([jnp.nan, 0.0]))


# ----------------------------------------------------------------------------------------------
# The planner on fast-line


@pytest.fixture(scope="module")
def fast_line():
    return {d: flexgps.plan("fast-line", seed=0, deflection=d) for d in ("rigid", "coupled")}


def test_the_coupled_plan_stays_on_the_path_where_the_rigid_one_does_not(fast_line):
    rigid, coupled = fast_line["rigid"].dynamics, fast_line["coupled"].dynamics
    # The built-in's duration was chosen for a rigid coupled error of at least 5 mm (measured
    # 6.1 mm); the target is 0.05 of it (measured 0.02–0.04 over seeds and C1).
    assert rigid.max_error_m >= 5e-3
    assert coupled.max_error_m <= 0.05 * rigid.max_error_m
    assert coupled.residual_vibration_m <= rigid.residual_vibration_m
    plan = fast_line["coupled"]
    assert plan.inversion.exit == "cost_tolerance" and 1 <= plan.inversion.iterations <= 10
    assert plan.inversion.cost < plan.inversion.cost0 == pytest.approx(1.0)
    assert plan.inversion.start_max_error_m == pytest.approx(rigid.max_error_m, rel=1e-6)
    assert plan.warnings == () and plan.summary["ok"]


def test_the_coupled_plans_samples_are_the_coupled_model_at_the_samples(fast_line):
    plan = fast_line["coupled"]
    sim = flexgps.simulate(plan)
    k = np.rint(plan.t / plan.dynamics.dt_s).astype(int)
    np.testing.assert_allclose(plan.w_tip, sim.w_tip[k], atol=1e-12)
    np.testing.assert_allclose(plan.tip, sim.tip[k], atol=1e-12)
    np.testing.assert_allclose(plan.error, sim.error[k], atol=1e-12)
    # Its own model is the coupled one: no gap between "believed" and simulated.
    assert plan.dynamics.max_error_between_samples_m == pytest.approx(plan.dynamics.max_error_m)
    # The ends stay where the rigid plan put them: the arm starts and ends at rest, undeformed.
    np.testing.assert_array_equal(plan.theta[[0, -1]], fast_line["rigid"].theta[[0, -1]])


def test_an_inversion_cut_short_says_so(fast_line):
    rigid = fast_line["rigid"]
    sc = rigid.scenario.replace(deflection="coupled")
    short = sc.planner.inversion.__class__(max_iterations=1)
    sc = flexgps.planning.apply_overrides(
        sc, planner=sc.planner.__class__(ga=sc.planner.ga, inversion=short)
    )
    theta, stage = inversion.invert(sc, rigid.t, rigid.theta, rigid.desired)
    assert stage.exit == "max_iterations" and stage.iterations == 1
    (line,) = inversion.diagnose(stage)
    assert line.startswith("the coupled inversion stopped at 'max_iterations' after 1 step(s)")
    assert theta.shape == rigid.theta.shape


def test_the_fast_scenario_files_are_the_builtins():
    for name in ("fast-line", "fast-circle", "fast-obstacle"):
        sc = flexgps.load_scenario(SCENARIOS / f"{name}.toml")
        assert sc == flexgps.load_scenario(name), name
        assert sc.deflection == "coupled" and sc.path.timing == "smooth"
    with pytest.raises(flexgps.ScenarioError, match=r"Scenario.deflection must be one of"):
        flexgps.plan("paper-line", deflection="elastic")


def test_a_sweep_of_the_coupled_planner_is_vmapped_equals_its_plans_and_trades(fast_line):
    res = flexgps.sweep("fast-line", c1=[0.3, 0.9], seeds=[0])
    low = flexgps.plan("fast-line", seed=0, c1=0.3)
    # One vmapped inversion for both members: the same numbers as the single plans (the same
    # operations batched; measured 9e-16 rad).
    np.testing.assert_allclose(res.theta[0], low.theta, atol=1e-9)
    np.testing.assert_allclose(res.theta[1], fast_line["coupled"].theta, atol=1e-9)
    assert res.max_error[1] == pytest.approx(fast_line["coupled"].summary["max_error_m"], rel=1e-6)
    # The trade-off: more weight on the error, less error and more joint motion (measured
    # 0.267 → 0.135 mm and 1.25893 → 1.25914 rad²; one seed, the GA stage converged, so no
    # seed noise enters the inversion's start beyond 1e-6 rad).
    assert res.max_error[1] < 0.75 * res.max_error[0]
    assert res.total_joint_displacement[1] > res.total_joint_displacement[0]
