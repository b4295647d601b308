"""The coupled planner (deflection = "coupled", flexgps.planning.inversion) and its solver
(flexgps.optim.least_squares), on the fast built-in cases.

The planner's figures are judged by the same coupled judge as every plan (tests/test_coupled.py
checks the judge against independent references). The Levenberg–Marquardt solver is checked
against closed forms (linear least squares by numpy's lstsq, Rosenbrock's minimum).
"""

import dataclasses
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


#: Seed noise of a coupled fast-line sweep, measured over C1 ∈ {0.1, 0.3, 0.5, 0.7, 0.8, 0.9,
#: 0.95} × seeds 0–2 (x64): the spread over seeds of the mean sampled error is at most 0.71 % of
#: it, of the joint motion ΣDj at most 4.0e-6 rad². The bounds are those, rounded up.
SEED_NOISE_ERROR = 0.01
SEED_NOISE_DJ = 1e-5


def test_a_sweep_of_the_coupled_planner_is_vmapped_equals_its_plans_and_trades(fast_line):
    c1, seeds = [0.1, 0.5, 0.9], [0, 1]
    res = flexgps.sweep("fast-line", c1=c1, seeds=seeds)
    member = {(float(c), int(s)): i for i, (c, s) in enumerate(zip(res.c1, res.seed, strict=True))}
    # One vmapped inversion for all members: the same numbers as the single plans (the same
    # operations batched; measured 9e-16 rad).
    low = flexgps.plan("fast-line", seed=1, c1=0.1)
    np.testing.assert_allclose(res.theta[member[0.1, 1]], low.theta, atol=1e-9)
    np.testing.assert_allclose(res.theta[member[0.9, 0]], fast_line["coupled"].theta, atol=1e-9)
    assert res.max_error[member[0.9, 0]] == pytest.approx(
        fast_line["coupled"].summary["max_error_m"], rel=1e-6
    )
    error = np.array([[res.mean_error[member[c, s]] for s in seeds] for c in c1])
    dj = np.array([[res.total_joint_displacement[member[c, s]] for s in seeds] for c in c1])
    # Within one C1 the seeds agree to the measured noise ...
    assert np.all(np.ptp(error, axis=1) <= SEED_NOISE_ERROR * error.mean(axis=1))
    assert np.all(np.ptp(dj, axis=1) <= SEED_NOISE_DJ)
    # ... and across C1 the trade-off is monotone beyond it, for every seed: more weight on the
    # error, less error and more joint motion (measured 0.722 → 0.0866 → 0.0177 mm and
    # 1.25774 → 1.25899 → 1.25914 rad²).
    assert np.all(error[1:] < (1.0 - SEED_NOISE_ERROR) * error[:-1])
    assert np.all(dj[1:] > dj[:-1] + SEED_NOISE_DJ)


@pytest.fixture(scope="module")
def paper_pair():
    return {d: flexgps.plan("paper-obstacle-2", seed=0, deflection=d) for d in ("rigid", "coupled")}


def test_the_coupled_plan_is_never_worse_than_its_start_on_a_paper_case(paper_pair):
    rigid, coupled = paper_pair["rigid"], paper_pair["coupled"]
    # The acceptance step keeps a fraction of the solver's step whose largest errors, during the
    # motion and after it, are no larger than the start's (measured: α = 0.25, 2.35 → 2.13 mm
    # and 2.13 → 1.64 mm residual). The judge's figures are on its own grid, the same as the
    # solver's, so the comparison is exact up to rounding.
    assert 0.0 < coupled.inversion.step_fraction < 1.0
    assert coupled.dynamics.max_error_m <= rigid.dynamics.max_error_m * (1 + 1e-9)
    assert coupled.dynamics.residual_vibration_m <= rigid.dynamics.residual_vibration_m
    assert coupled.inversion.start_max_error_m == pytest.approx(rigid.dynamics.max_error_m)


def test_an_inversion_that_only_makes_the_peak_worse_keeps_its_start():
    # paper-circle's uniform timing starts with a velocity jump: the 10 mm transient at
    # t = 0.12 s is the largest error, and every fraction of the solver's step (which lowers the
    # mean square) raises it, so the plan is the rigid one, and says so in one line.
    rigid = flexgps.plan("paper-circle", seed=0, deflection="rigid")
    coupled = flexgps.plan("paper-circle", seed=0, deflection="coupled")
    assert coupled.inversion.step_fraction == 0.0
    np.testing.assert_array_equal(coupled.theta, rigid.theta)
    assert coupled.dynamics.max_error_m == pytest.approx(rigid.dynamics.max_error_m, rel=1e-12)
    (line,) = [w for w in coupled.warnings if "kept the rigid start plan" in w]
    assert "raised the largest tip error" in line


def test_a_move_too_fast_for_the_model_says_so():
    # fast-line in 0.4 s instead of 2: the inversion meets its tolerance in its own terms, but
    # the motion it plans deflects the tip by 0.12 m (19 % of L2), outside the linear modal
    # model's range, and the plan says so (and is not ok) instead of claiming 9 mm.
    sc = flexgps.load_scenario("fast-line")
    sc = sc.replace(path=dataclasses.replace(sc.path, duration=0.4))
    with pytest.warns(flexgps.PlanWarning, match="large deflection"):
        plan = flexgps.plan(sc, seed=0)
    assert not plan.summary["ok"]
    (line,) = [w for w in plan.warnings if "large deflection" in w]
    assert "over 5% of L2" in line and "linear modal model does not hold" in line
