"""The coupled judge of every plan (flexgps.planning.coupled, DESIGN §9): the fine-grid desired
path, the error between the samples, the record's figures and the warnings.

References are independent of the code under test: the paths' closed forms, SciPy's not-a-knot
``CubicSpline`` for the time law, the paper's free vibration evaluated by hand, and the exact
two-link inverse kinematics for joint samples that are on the path.
"""

import json
import math

import numpy as np
import pytest
from scipy.interpolate import CubicSpline

import flexgps
from flexgps import cli
from flexgps.geometry import paths
from flexgps.physics import kinematics
from flexgps.planning import coupled

SMALL = dict(generations=20, population_size=40)


def _on_path(scenario):
    """Exact IK samples of the scenario's own path (elbow branch of θ0) and the path."""
    path, _ = flexgps.planning.build_path(scenario)
    w = np.zeros(path.t.shape)
    if scenario.deflection == "free":
        prep = flexgps.planning.problem.prepare(scenario)
        w = prep.w_tips
    sol = kinematics.solve_ik(path.xy, w, scenario.arm.L1, scenario.arm.L2)
    branches = np.asarray(sol.theta)  # (n, branch, joint)
    gap = np.linalg.norm(branches[0] - np.asarray(scenario.theta0), axis=-1)
    return path, np.unwrap(branches[:, int(np.argmin(gap)), :], axis=0)


# ----------------------------------------------------------------------------------------------
# Timing and the fine-grid desired path


def test_smooth_progress_is_the_rest_to_rest_quintic():
    f = paths.progress(101, "smooth")
    tau = np.linspace(0.0, 1.0, 101)
    np.testing.assert_allclose(f, 10 * tau**3 - 15 * tau**4 + 6 * tau**5, atol=1e-15)
    assert f[0] == 0.0 and f[-1] == 1.0 and np.all(np.diff(f) > 0)
    np.testing.assert_array_equal(paths.progress(5), np.linspace(0.0, 1.0, 5))
    with pytest.raises(ValueError, match=r"timing must be one of \('uniform', 'smooth'\)"):
        paths.progress(5, "fast")
    line = paths.line((0.8, 0.8), (0.3, 0.3), points=11, timing="smooth")
    sigma = 10 * (line.t / 10) ** 3 - 15 * (line.t / 10) ** 4 + 6 * (line.t / 10) ** 5
    np.testing.assert_allclose(line.xy, np.repeat(0.8 - 0.5 * sigma[:, None], 2, 1), atol=1e-15)
    with pytest.raises(flexgps.ScenarioError, match="PathSpec.timing must be one of"):
        flexgps.plan("paper-line", timing="jerky")


@pytest.mark.parametrize("timing", ["uniform", "smooth"])
def test_the_fine_desired_path_is_the_paths_closed_form(timing):
    sc = flexgps.load_scenario("paper-line").replace(
        path=flexgps.PathSpec(kind="line", start=(0.8, 0.8), end=(0.3, 0.3), timing=timing)
    )
    t = np.linspace(0.0, 10.0, 51)
    sim_t = np.arange(5001 + 250) * (10.0 / 5000)  # 5000 motion steps, then a settle
    desired, note = coupled.fine_desired(sc, t, None, sim_t)
    tau = np.minimum(sim_t / 10.0, 1.0)
    f = tau if timing == "uniform" else 10 * tau**3 - 15 * tau**4 + 6 * tau**5
    assert note == ""
    np.testing.assert_allclose(desired, np.repeat(0.8 - 0.5 * f[:, None], 2, 1), atol=1e-14)


def test_the_fine_desired_path_of_a_circle_and_an_obstacle_path():
    sc = flexgps.load_scenario("paper-circle")
    t = np.linspace(0.0, 10.0, 51)
    sim_t = np.linspace(0.0, 10.0, 1001)
    desired, _ = coupled.fine_desired(sc, t, None, sim_t)
    phi = 2 * math.pi * sim_t / 10.0
    ref = np.stack([0.3 + 0.2 * np.cos(phi), 0.7 + 0.2 * np.sin(phi)], -1)
    np.testing.assert_allclose(desired, ref, atol=1e-14)
    # Around an obstacle: the continuous path pushed out, so every fine point is clear of the
    # (inflated) circle, and the samples are where the planner's path has them.
    sc = flexgps.load_scenario("paper-obstacle-1")
    path, _ = flexgps.planning.build_path(sc)
    desired, note = coupled.fine_desired(sc, path.t, path.xy, sim_t)
    assert note == ""
    gap = np.linalg.norm(desired - np.asarray(sc.obstacles[0].center), axis=1) - 0.1
    assert gap.min() >= -1e-12
    np.testing.assert_allclose(desired[::20], path.xy, atol=1e-12)


# ----------------------------------------------------------------------------------------------
# The record's figures against independent computations


@pytest.fixture(scope="module")
def rigid_line():
    """Exact rigid IK of the paper's line, judged (no GA: the samples are on the path)."""
    sc = flexgps.load_scenario("paper-line").replace(deflection="rigid")
    path, theta = _on_path(sc)
    record, lines = coupled.check(sc, path.t, theta, path.xy, 1e-12)
    sim, _ = coupled.simulate(sc, path.t, theta, path.xy)
    return sc, path, theta, record, lines, sim


def test_the_error_between_samples_against_scipy(rigid_line):
    sc, path, theta, record, _, sim = rigid_line
    motion = sim.t <= path.t[-1] + 1e-9
    spline = CubicSpline(path.t, theta, bc_type="not-a-knot")
    th = spline(sim.t[motion])
    tip = np.stack(
        [
            0.5 * np.cos(th[:, 0]) + 0.75 * np.cos(th[:, 0] + th[:, 1]),
            0.5 * np.sin(th[:, 0]) + 0.75 * np.sin(th[:, 0] + th[:, 1]),
        ],
        -1,
    )
    line = 0.8 - 0.5 * sim.t[motion] / 10.0
    ref = np.linalg.norm(tip - line[:, None], axis=1)
    assert record.max_error_between_samples_m == pytest.approx(ref.max(), rel=1e-9, abs=1e-15)
    assert 1e-7 < ref.max() < 1e-4  # a cubic in θ is not a straight line in x, but nearly
    k = np.rint(path.t / (sim.t[1] - sim.t[0])).astype(int)
    assert ref[k].max() < 1e-12  # on the path at the samples (exact IK)


def test_the_record_is_the_simulation_summarised(rigid_line):
    sc, path, theta, r, lines, sim = rigid_line
    motion = sim.t <= path.t[-1] + 1e-9
    np.testing.assert_allclose(sim.error, np.linalg.norm(sim.tip - sim.desired, axis=1))
    assert r.max_error_m == pytest.approx(sim.error[motion].max(), rel=1e-12)
    assert r.rms_error_m == pytest.approx(np.sqrt(np.mean(sim.error[motion] ** 2)), rel=1e-12)
    assert r.residual_vibration_m == pytest.approx(np.abs(sim.w_tip[~motion]).max(), rel=1e-12)
    np.testing.assert_allclose(r.peak_torque_Nm, np.abs(sim.torque).max(axis=0), rtol=1e-12)
    assert r.settle_s == pytest.approx(2.0, abs=r.dt_s) and r.damping == (0.01,) * 3
    assert r.omega1_rad_s == pytest.approx(sc.arm.natural_frequencies()[0], rel=1e-12)
    # The uniform line starts and stops at full speed: the stop's jump leaves the link ringing.
    assert r.residual_vibration_m > sc.dynamics.error_tolerance
    assert any(line.startswith("after the stop the tip vibrates") for line in lines)
    assert not any(line.startswith("under the coupled model") for line in lines)


def test_far_above_the_sampled_error_warns_and_says_how_far():
    sc = flexgps.load_scenario("paper-line")  # the free-vibration model
    path, theta = _on_path(sc)
    record, lines = coupled.check(sc, path.t, theta, path.xy, 1e-6)
    assert record.max_error_m > 0.05  # resonance (DESIGN §9)
    far = [w for w in lines if w.startswith("under the coupled model")]
    assert len(far) == 1 and f"{record.max_error_m / 1e-6:.3g}×" in far[0]
    assert any("over 5% of L2" in w for w in lines)
    # The same plan with a tolerance above its coupled error: silent on that count.
    loose = sc.replace(dynamics=flexgps.DynamicsOptions(error_tolerance=1.0))
    _, lines = coupled.check(loose, path.t, theta, path.xy, 1e-6)
    assert not any(w.startswith("under the coupled model") for w in lines)


def test_fast_joint_rates_leave_the_models_range():
    sc = flexgps.load_scenario("paper-circle").replace(deflection="rigid")
    sc = flexgps.planning.apply_overrides(
        sc, duration=0.25, dynamics=flexgps.DynamicsOptions(settle=0.2)
    )
    path, theta = _on_path(sc)
    record, lines = coupled.check(sc, path.t, theta, path.xy, 1e-12)
    assert record.max_link_rate_rad_s > 0.5 * record.omega1_rad_s
    assert any(w.startswith("link 2 turns at up to") for w in lines)


def test_a_step_that_does_not_resolve_the_modes_is_reported():
    sc = flexgps.load_scenario("paper-line").replace(deflection="rigid")
    sc = sc.replace(dynamics=flexgps.DynamicsOptions(dt=0.2, settle=20.0))  # ω3·dt ≈ 49
    path, theta = _on_path(sc)
    record, lines = coupled.check(sc, path.t, theta, path.xy, 1e-12)
    assert not math.isfinite(record.max_tip_deflection_m)
    assert lines == [lines[0]] and lines[0].startswith("the coupled simulation diverged")


def test_two_and_three_samples_use_the_line_and_the_parabola():
    arm = flexgps.Arm(modes=2)
    for n in (2, 3):
        t = np.linspace(0.0, 0.4, n)
        theta = np.stack([0.2 * t**2, -t], -1)
        sim = flexgps.simulate(arm, t=t, theta=theta, settle=0.0)
        ref = CubicSpline(t, theta, bc_type="not-a-knot")
        np.testing.assert_allclose(sim.theta, ref(sim.t), atol=1e-13)
        np.testing.assert_allclose(sim.theta_ddot, ref(sim.t, 2), atol=1e-12)


# ----------------------------------------------------------------------------------------------
# Plans, files and the scenario table


def test_a_plan_carries_its_judgement(tmp_path, capsys):
    plan = flexgps.plan("paper-obstacle-1", seed=0, **SMALL)
    d = plan.dynamics
    assert plan.summary["coupled_max_error_m"] == d.max_error_m
    assert d.min_arm_clearance_m <= d.min_tip_clearance_m  # the tip is part of the arm
    sim = flexgps.simulate(plan)
    k = np.rint(plan.t / d.dt_s).astype(int)
    np.testing.assert_allclose(sim.desired[k], plan.desired, atol=1e-12)
    np.testing.assert_allclose(sim.theta[k], plan.theta, atol=1e-12)
    sampled = flexgps.planning.sampled_model_error(plan, sim)
    np.testing.assert_allclose(sampled[k], plan.error, atol=1e-12)
    assert d.max_error_between_samples_m == pytest.approx(
        sampled[sim.t <= plan.t[-1] + 1e-9].max(), rel=1e-12
    )


def test_run_writes_the_dynamics_block_and_csv(tmp_path, capsys):
    out = tmp_path / "line"
    code = cli.main(["run", "paper-line", "--out", str(out), "--generations", "20", "-q"])
    assert code == 0
    doc = json.loads((out / "result.json").read_text())
    block = doc["dynamics"]
    for key in (
        "max_error_m",
        "rms_error_m",
        "max_error_between_samples_m",
        "max_tip_deflection_m",
        "residual_vibration_m",
        "peak_torque_Nm",
        "damping",
        "min_tip_clearance_m",
        "min_arm_clearance_m",
    ):
        assert key in block, key
    assert doc["options"]["dynamics"]["settle"] == 2.0
    header = (out / "dynamics.csv").read_text().splitlines()[0].split(",")
    assert header == [
        "t",
        "theta1",
        "theta2",
        "theta_dot1",
        "theta_dot2",
        "theta_ddot1",
        "theta_ddot2",
        "w_tip",
        "tip_x",
        "tip_y",
        "desired_x",
        "desired_y",
        "error",
        "torque1",
        "torque2",
    ]
    rows = np.loadtxt(out / "dynamics.csv", delimiter=",", skiprows=1)
    assert rows.shape == (5881, 15)  # 10 s + 2 s at 2.04 ms (49 steps per 0.2 s sample)
    assert np.max(rows[rows[:, 0] <= 10.0 + 1e-9, 12]) == pytest.approx(
        block["max_error_m"], rel=1e-12
    )
    assert (out / "dynamics.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_the_dynamics_table_in_toml(tmp_path):
    body = (
        "[path]\nkind = 'line'\nstart = [0.8, 0.8]\nend = [0.3, 0.3]\ntiming = 'smooth'\n"
        "[initial]\ntheta_deg = [60, 90]\n[dynamics]\nsettle = 0.5\ndt = 1e-3\n"
    )
    case = tmp_path / "case.toml"
    case.write_text(body, encoding="utf-8")
    sc = flexgps.load_scenario(case)
    assert sc.dynamics == flexgps.DynamicsOptions(settle=0.5, dt=1e-3)
    assert sc.path.timing == "smooth"
    case.write_text(body.replace("settle = 0.5", "settle = -1"), encoding="utf-8")
    with pytest.raises(flexgps.ScenarioError, match=r"\[dynamics\] settle must be"):
        flexgps.load_scenario(case)
    case.write_text(body + "step = 1\n", encoding="utf-8")
    with pytest.raises(flexgps.ScenarioError, match="unknown key 'step' in \\[dynamics\\]"):
        flexgps.load_scenario(case)


def test_a_judge_too_large_to_simulate_is_refused_before_planning():
    sc = flexgps.load_scenario("paper-line")
    with pytest.raises(flexgps.ScenarioError, match=r"the coupled judge would need 4\.86e\+07 RK4"):
        flexgps.planning.apply_overrides(sc, duration=1e5)
    # a coarser step the user chose is honoured
    coarse = flexgps.DynamicsOptions(dt=0.01)
    assert flexgps.planning.apply_overrides(sc, duration=1000.0, dynamics=coarse)


def test_simulate_reuses_the_judges_simulation_only_while_it_is_the_plans():
    import dataclasses

    plan = flexgps.plan("paper-line", seed=0, **SMALL)
    assert flexgps.simulate(plan) is plan.simulation  # no second simulation
    moved = dataclasses.replace(plan, theta=plan.theta + 1e-3)
    assert moved.judged_simulation() is None
    sim = flexgps.simulate(moved)
    assert sim is not plan.simulation
    k = np.rint(plan.t / plan.dynamics.dt_s).astype(int)
    np.testing.assert_allclose(sim.theta[k], moved.theta, atol=1e-12)
    other = dataclasses.replace(plan, scenario=plan.scenario.replace(c1=0.5))
    assert other.judged_simulation() is None


def test_a_float32_simulation_is_matched_on_the_grids_float64_instants():
    # A float32 user (JAX's default) once got "the simulation grid does not hold the sample
    # instants" from every 10 s coupled plan: the simulation's own float32 t drifts by ~1e-6 s
    # over 4900 steps. The judge now carries the grid's float64 instants.
    sc = flexgps.load_scenario("paper-line").replace(deflection="rigid")
    path, theta = _on_path(sc)
    theta32 = np.asarray(theta, np.float32)
    raw = flexgps.simulate(sc.arm, path.t, theta32, settle=sc.dynamics.settle)
    g = flexgps.physics.dynamics.grid(sc.arm, path.t, settle=sc.dynamics.settle)
    k = g.sample_indices()
    np.testing.assert_array_equal(k, np.arange(path.t.shape[0]) * (g.n_motion // 50))
    assert raw.t.dtype == np.float32 and np.max(np.abs(raw.t[k] - path.t)) > 1e-7  # the drift
    sim, _ = coupled.simulate(sc, path.t, theta32, path.xy)
    assert sim.t.dtype == np.float64 and sim.tip.dtype == np.float32
    np.testing.assert_allclose(sim.t[k], path.t, rtol=0.0, atol=1e-12)
    # The samples lie on the path, so the float32 simulation's error at rest is the float32
    # rounding of the IK (≈ 1e-7 m), far below the coupled motion error.
    assert sim.error[0] < 1e-6
    with pytest.raises(ValueError, match="not on the simulation grid"):
        flexgps.physics.dynamics.grid(sc.arm, path.t**1.1, settle=0.0).sample_indices()
