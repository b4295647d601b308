"""The planner on chains of links (issue 12, DESIGN §10): tracking, ΣDj against the
minimum-displacement oracle, weight sweeps, the n = 2 shorthand, outputs and bad input."""

import csv
import json
import warnings

import numpy as np
import pytest

import flexgps
from flexgps import Link, cli
from flexgps.physics import chain_deflection
from flexgps.physics import chain_kinematics as ck
from flexgps.planning import builtins, evaluate
from flexgps.planning.chain_judge import judge_chain
from flexgps.planning.chain_plan import ChainPlan
from flexgps.planning.chain_problem import prepare_chain
from flexgps.planning.scenarios import ScenarioError

PAPER_BEAM = {"EI": 2.4507, "rho": 0.5}
REDUNDANT = ("three-link-line", "three-link-obstacle-1", "three-link-obstacle-2", "four-link-line")


def quiet_plan(scenario, seed=0, **overrides):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", flexgps.PlanWarning)
        return flexgps.plan(scenario, seed=seed, **overrides)


@pytest.fixture(scope="module")
def three_line():
    """three-link-line at C1 = 0.1 and the default 0.3, seed 0 (the paper's 200 generations)."""
    return {c1: quiet_plan("three-link-line", c1=c1) for c1 in (0.1, 0.3)}


def test_the_paper_pair_through_links_is_the_two_link_arm_bit_for_bit():
    arm = flexgps.Arm(links=(Link(0.5), Link(0.75, **PAPER_BEAM)))
    assert arm == flexgps.Arm()
    base = flexgps.load_scenario("paper-line")
    a = quiet_plan(base, generations=25)
    b = quiet_plan(base.replace(arm=arm), generations=25)
    assert not isinstance(b, ChainPlan)
    np.testing.assert_array_equal(a.theta, b.theta)
    np.testing.assert_array_equal(a.error, b.error)


def test_the_papers_start_would_dominate_the_oracle_on_three_links():
    # builtins._START_DEG's reason, measured: from the paper's θ0 = (60°, 0, 90°), off the path,
    # the oracle's first step is 87 % of its ΣDj (0.770 of 0.887 rad²); from the built-in start,
    # on the path, the whole line costs 0.117 rad².
    s = builtins.BUILTIN["three-link-line"]
    off = prepare_chain(s.replace(theta0=tuple(np.radians((60.0, 0.0, 90.0))))).oracle
    assert float(off.dj[0] / np.sum(off.dj)) == pytest.approx(0.87, abs=0.01)
    assert float(np.sum(prepare_chain(s).oracle.dj)) == pytest.approx(0.117, abs=0.001)


def test_builtin_redundant_cases_start_on_their_path():
    # builtins._START_DEG: rounded to 0.01 deg, so the tip starts within 5e-5 m of the path
    # start (a 0.01° turn of the 1.25 m arm moves the tip by at most 2.2e-4 m; measured 3-5e-5).
    for name in REDUNDANT:
        prep = prepare_chain(builtins.BUILTIN[name])
        s = prep.scenario
        tip = ck.tip_position(np.asarray(s.theta0), s.arm.lengths, prep.end_w[0], prep.end_slope[0])
        assert np.linalg.norm(np.asarray(tip) - prep.targets[0]) < 5e-5, name


def test_three_link_plan_tracks_and_stays_near_the_oracle(three_line):
    for c1, bound in ((0.1, 1.25), (0.3, 1.5)):
        p = three_line[c1]
        m = p.summary
        # Tracking: the pattern search's mesh tolerance 1e-6 rad over a 1.25 m arm, ~1.3e-6 m
        # per point; 1e-5 m is the bound (measured max 2-5e-6 m).
        assert m["max_error_m"] <= 1e-5, c1
        assert p.theta.shape == (51, 3)
        # ΣDj against the greedy minimum-displacement chain. Measured over seeds 0-3: C1 = 0.1
        # gives 1.10-1.19x, C1 = 0.3 1.12-1.39x (the GA's choice along the self-motion, which
        # the anchored refinement keeps); the bounds leave that seed noise a margin.
        assert 1.0 <= m["oracle_ratio"] <= bound, (c1, m["oracle_ratio"])
        assert m["oracle_ratio"] == pytest.approx(
            m["total_joint_displacement"] / p.oracle.total_dj
        )
        # Like the paper's own plans, the free-vibration plan does not hold under the coupled
        # model (measured: the tip 0.28 m off the path, 0.27 m of residual vibration); those
        # are the only lines (the samples track, the limits are not hit).
        assert p.warnings and all(
            w.startswith(("under the coupled model", "after the stop", "link 3's end deflects"))
            for w in p.warnings
        ), p.warnings
        assert p.dynamics.max_error_m > 0.1 and p.summary["coupled_max_error_m"] > 0.1


def test_oracle_record_is_a_lower_bound_point_by_point(three_line):
    p = three_line[0.3]
    o = p.oracle
    assert o.converged.all()
    # A plan that tracks exactly (1e-5 m) cannot beat the local minimum-displacement IK from
    # its own previous point by more than what that error buys: |ΔDj| ≲ 2‖Δθ‖·Ee/σ ~ 1e-5 rad².
    assert np.all(o.dj_gap >= -1e-5), o.dj_gap.min()
    np.testing.assert_allclose(o.dj_gap, p.joint_step - o.local_dj)
    # The oracle chain tracks exactly and its own steps sum to the oracle ΣDj.
    s = p.scenario
    tip = np.asarray(ck.tip_position(o.theta, s.arm.lengths, p.end_w, p.end_slope))
    assert np.max(np.linalg.norm(tip - p.desired, axis=-1)) < 1e-9
    prev = np.concatenate([np.asarray(s.theta0)[None], o.theta[:-1]])
    np.testing.assert_allclose(np.sum((o.theta - prev) ** 2, axis=-1), o.dj, rtol=1e-12)


def test_same_seed_same_chain_plan(three_line):
    again = quiet_plan("three-link-line", c1=0.3)
    np.testing.assert_array_equal(again.theta, three_line[0.3].theta)


@pytest.mark.parametrize("name", REDUNDANT[1:])
def test_other_redundant_builtins_track(name):
    p = quiet_plan(name)
    assert p.summary["max_error_m"] <= 2e-5, name  # as above, 4 links: measured ≤ 1.1e-5 m
    assert p.theta.shape[1] == builtins.BUILTIN[name].arm.n
    assert p.summary["oracle_ratio"] < 2.0  # measured 1.45-1.7 at C1 = 0.3


def test_rigid_pair_chain_oracle_is_the_analytic_ik():
    # A two-link chain that is not the paper's pair goes through the chain planner; with no
    # self-motion its local minimum-displacement oracle is the analytic IK's branch nearest
    # θ_{k−1}: the two oracles' distances from the plan agree (both exact, 1e-9 rad).
    arm = flexgps.Arm(links=(Link(0.5), Link(0.75)))
    s = flexgps.load_scenario("paper-line").replace(arm=arm, deflection="rigid")
    p = quiet_plan(s, generations=40)
    assert isinstance(p, ChainPlan) and p.summary["max_error_m"] < 1e-5
    gap, _, flips = evaluate.oracle_gap(p.theta, p.desired, np.zeros(51), 0.5, 0.75)
    np.testing.assert_allclose(p.oracle.gap, gap, atol=1e-9)
    assert flips == 0 and np.max(gap) < 1e-4  # the plan's own 1e-5 m error, ÷ σ ≳ 0.1 m


def test_sweep_joint_displacement_grows_with_c1():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        r = flexgps.sweep("three-link-line", c1=[0.1, 0.5, 0.9], seeds=2, generations=100)
    assert r.theta.shape == (6, 51, 3)
    assert set(r.branch) == {"none"}
    dj = {c: r.total_joint_displacement[r.c1 == c].mean() for c in (0.1, 0.5, 0.9)}
    ga = {c: r.ga_error_sum[r.c1 == c].mean() for c in (0.1, 0.5, 0.9)}
    # Measured (200 generations, 4 seeds): mean ΣDj 0.133, 0.215, 1.81 rad² and GA-stage ΣEe
    # 0.50, 0.24, 0.21 m: gaps far beyond the seed spread (±0.01 rad² at C1 = 0.1).
    assert dj[0.1] < dj[0.5] < dj[0.9], dj
    assert ga[0.1] > ga[0.9], ga
    oracle = prepare_chain(builtins.BUILTIN["three-link-line"]).oracle
    np.testing.assert_allclose(r.oracle_total_joint_displacement, np.sum(oracle.dj))
    assert np.all(r.max_error < 1e-3)


def test_cli_run_writes_n_joint_outputs(tmp_path):
    out = tmp_path / "run"
    assert cli.main(["run", "four-link-line", "--out", str(out), "-q", "--no-cache",
                     "--generations", "30"]) in (0, None)
    doc = json.loads((out / "result.json").read_text())
    assert doc["summary"]["links"] == 4
    assert len(doc["oracle"]["dj"]) == 51 and doc["oracle"]["total_joint_displacement"] > 0
    with open(out / "trajectory.csv") as fh:
        header = next(csv.reader(fh))
    assert header[5:9] == ["theta1", "theta2", "theta3", "theta4"]
    assert {"w1", "w4", "error"} <= set(header)
    assert (out / "configuration.png").stat().st_size > 0
    assert (out / "dynamics.png").stat().st_size > 0
    with open(out / "dynamics.csv") as fh:
        dyn = list(csv.reader(fh))
    assert dyn[0][:5] == ["t", "theta1", "theta2", "theta3", "theta4"]
    assert float(dyn[-1][0]) == pytest.approx(12.0, abs=0.01)  # 10 s of motion + 2 s settle
    assert doc["dynamics"]["max_error_m"] > 0


def test_chain_configuration_draws_every_link(three_line):
    import matplotlib

    matplotlib.use("Agg")
    from flexgps.plotting._chain import plot_chain_configuration

    ax = plot_chain_configuration(three_line[0.3], instants=5)
    arms = [a for a in ax.lines if a.get_gid() == "arm"]
    assert len(arms) == 5
    # Each arm line: the base, then 41 stations of each of the 3 links.
    assert all(a.get_xydata().shape == (1 + 3 * 41, 2) for a in arms)
    tip = arms[-1].get_xydata()[-1]
    np.testing.assert_allclose(tip, three_line[0.3].tip[-1], atol=1e-12)
    joints = next(a for a in ax.lines if a.get_gid() == "joints").get_xydata()
    assert joints.shape == (5 * 2, 2)


def test_whole_path_method_is_refused_for_a_chain():
    s = builtins.BUILTIN["three-link-line"]
    with pytest.raises(ScenarioError, match="'whole-path' is not available for a chain of 3"):
        flexgps.plan(s, method="whole-path")


def test_chain_judge_is_the_two_link_judge_on_the_paper_pair():
    # The coupled judge of a chain, on the paper's (rigid, flexible) pair as a Chain, against
    # the two-link judge of the same plan: the same simulation (the chain simulator reproduces
    # the two-link one to 1e-16 m) and the same fine desired path, so equal to rounding; 1e-9 m
    # leaves float64 accumulation over 5880 RK4 steps a wide margin.
    p = quiet_plan("paper-line", generations=20)
    s = p.scenario
    chain_scenario = s.replace(arm=s.arm.to_chain())
    model = chain_deflection.make_chain_deflection(chain_scenario.arm, "free", s.w0,
                                                   delta0=s.delta0, mode=s.mode)
    record, _, (sim, desired) = judge_chain(chain_scenario, p.t, p.theta, p.desired, model,
                                            float(np.max(p.error)))
    d = p.dynamics
    for field in ("max_error_m", "rms_error_m", "max_error_between_samples_m",
                  "max_tip_deflection_m", "max_link_rate_rad_s", "omega1_rad_s", "dt_s"):
        assert getattr(record, field) == pytest.approx(getattr(d, field), abs=1e-9), field
    assert record.max_error_t_s == d.max_error_t_s
    assert sim.t.shape == desired.shape[:1]


def test_chain_dynamics_figure_draws_the_judges_simulation(three_line):
    import matplotlib

    matplotlib.use("Agg")
    from flexgps.plotting._chain import plot_chain_dynamics

    p = three_line[0.3]
    ax1, ax2, _ = plot_chain_dynamics(p)
    sim, desired = p.simulation
    line = next(a for a in ax1.lines if a.get_gid() == "coupled_error")
    np.testing.assert_allclose(line.get_ydata(),
                               np.maximum(np.linalg.norm(sim.tip - desired, axis=-1), 1e-9))
    assert [a.get_gid() for a in ax2.lines if a.get_gid()] == ["w3"]  # the one flexible link


def test_cli_animate_refuses_a_chain_in_one_line(tmp_path, capsys):
    code = cli.main(["run", "three-link-line", "--animate", "--out", str(tmp_path / "a"), "-q"])
    assert code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["flexgps: error: --animate draws the two-link arm only; three-link-line is a "
                   "chain of 3 links (its motion is in dynamics.csv and dynamics.png)"]
    assert not (tmp_path / "a").exists()


def test_simulate_of_a_chain_plan_is_its_judges_simulation(three_line):
    p = three_line[0.3]
    sim = flexgps.simulate(p)
    assert sim is p.simulation[0] and sim.theta.shape[1] == 3
    with pytest.raises(TypeError, match="takes no t, theta or options"):
        flexgps.simulate(p, dt=1e-3)
