"""No silent failure: a plan that is not good says so in one line each; silence means it is good."""

from __future__ import annotations

import json

import numpy as np
import pytest

import flexgps
from flexgps import cli
from flexgps.planning import evaluate

SMALL = {"generations": 20, "points": 6}


def test_threshold_is_100_times_the_pattern_search_resolution_and_at_least_a_tenth_mm():
    assert evaluate.error_threshold(1e-6, 0.5, 0.75) == pytest.approx(1.25e-4)
    assert evaluate.error_threshold(1e-9, 0.5, 0.75) == evaluate.ERROR_FLOOR_M == 1e-4
    assert evaluate.error_threshold(1e-3, 0.5, 0.75) == pytest.approx(0.125)


def test_diagnose_names_each_failure_once():
    t = np.linspace(0.0, 10.0, 5)
    good = evaluate.diagnose(
        t, np.full(5, 1e-6), ("mesh_tolerance",) * 5, 0, threshold=1e-4, hybrid=True
    )
    assert good == []
    lines = evaluate.diagnose(
        t,
        np.array([1e-6, 2e-3, np.nan, 1e-6, 5e-4]),
        ("mesh_tolerance", "max_iterations", "max_iterations", "max_function_evaluations", "x"),
        3,
        threshold=1e-4,
        hybrid=True,
    )
    assert len(lines) == 4
    assert "exceeds 0.0001 m at 3 of 5 points" in lines[0] and "t = 5 s" in lines[0]  # NaN worst
    assert "max iterations limit at 2 of 5 points (first t = 2.5 s)" in lines[1]
    assert "max function evaluations limit at 1 of 5" in lines[2]
    assert "flips 3 time(s)" in lines[3]
    # Without the hybrid stage its exit reasons ('not_run') are not judged.
    only_ga = evaluate.diagnose(
        t, np.full(5, 1e-6), ("not_run",) * 5, 0, threshold=1e-4, hybrid=False
    )
    assert only_ga == []


def test_paper_line_plan_is_silent_where_it_is_good():
    # Smooth timing and the rigid model: on the path at the samples, between them and under
    # the coupled model (0.23 mm < the 1 mm tolerance), and no residual vibration to speak of.
    plan = flexgps.plan("paper-line", seed=0, deflection="rigid", timing="smooth")
    assert plan.warnings == () and plan.summary["ok"] is True
    assert plan.dynamics.max_error_m < 1e-3 and plan.dynamics.residual_vibration_m < 1e-4


def test_the_paper_line_plan_is_judged_under_the_coupled_model():
    plan = flexgps.plan("paper-line", seed=0)
    assert plan.summary["max_error_m"] < 1e-5  # the sampled figure: good
    lines = [w for w in plan.warnings if w.startswith("under the coupled model")]
    assert len(lines) == 1 and "'free' deflection model does not hold" in lines[0]
    assert plan.summary["ok"] is False


def test_pattern_search_without_iterations_warns_and_records_it():
    ps = flexgps.pattern_search.PSOptions(max_iterations=0)
    with pytest.warns(flexgps.PlanWarning, match="paper-line: the tracking error exceeds"):
        plan = flexgps.plan("paper-line", seed=0, pattern_search=ps, **SMALL)
    assert not plan.summary["ok"] and plan.summary["warning_count"] == len(plan.warnings) >= 2
    assert any("max iterations limit at 6 of 6 points" in w for w in plan.warnings)
    assert plan.summary["max_error_m"] > 1e-2  # the GA's 20 generations alone


def _run(tmp_path, capsys, *extra):
    toml = tmp_path / "case.toml"
    toml.write_text(
        "[path]\nkind = 'line'\nstart = [0.8, 0.8]\nend = [0.3, 0.3]\npoints = 6\n"
        "[initial]\ntheta_deg = [60, 90]\n[ga]\ngenerations = 20\n"
        "[pattern_search]\nmax_iterations = 0\n",
        encoding="utf-8",
    )
    out = tmp_path / "out"
    code = cli.main(["run", str(toml), "--out", str(out), "--no-figures", "--no-cache", *extra])
    return code, capsys.readouterr().err, out


def test_cli_prints_the_warnings_and_strict_sets_the_exit_status(tmp_path, capsys):
    code, err, out = _run(tmp_path, capsys, "-q")
    assert code == 0
    warned = [line for line in err.splitlines() if line.startswith("flexgps: warning:")]
    assert any("tracking error exceeds" in line for line in warned)
    doc = json.loads((out / "result.json").read_text())
    assert doc["summary"]["ok"] is False and doc["warnings"] == [
        line.removeprefix("flexgps: warning: ") for line in warned
    ]
    code, _, _ = _run(tmp_path, capsys, "-q", "--strict")
    assert code == cli.EXIT_NOT_GOOD == 3
    assert (out / "result.json").exists()  # the files are written all the same


def test_strict_good_plan_exits_zero(tmp_path, capsys):
    # The paper's line, planned rigid and timed rest-to-rest: good under the coupled model too.
    case = tmp_path / "line.toml"
    case.write_text(
        "[arm]\ndeflection = 'rigid'\n[path]\nkind = 'line'\nstart = [0.8, 0.8]\n"
        "end = [0.3, 0.3]\ntiming = 'smooth'\n[initial]\ntheta_deg = [60, 90]\n"
        "[ga]\nmax_stall_generations = false\n",
        encoding="utf-8",
    )
    out = tmp_path / "line"
    code = cli.main(["run", str(case), "--out", str(out), "--no-figures", "--strict", "-q"])
    assert code == 0 and capsys.readouterr().err == ""


def test_strict_paper_plan_exits_not_good_under_the_coupled_model(tmp_path, capsys):
    out = tmp_path / "line"
    code = cli.main(["run", "paper-line", "--out", str(out), "--no-figures", "--strict", "-q"])
    err = capsys.readouterr().err
    assert code == cli.EXIT_NOT_GOOD and "flexgps: warning: under the coupled model" in err


def test_a_meaningless_initial_angle_is_reported_not_silent():
    """θ1 = 1e20 rad leaves no precision for the ±π window: the plan fails, and says so."""
    sc = flexgps.load_scenario("paper-line").replace(theta0=(1e20, 1.5))
    with pytest.warns(flexgps.PlanWarning, match="tracking error exceeds"):
        plan = flexgps.plan(sc, seed=0, **SMALL)
    assert plan.summary["max_error_m"] > 1.0 and not plan.summary["ok"]


def test_the_ignored_top_level_seed_key_is_refused(tmp_path):
    path = tmp_path / "case.toml"
    path.write_text(
        "seed = -1\n[path]\nkind = 'line'\nstart = [0.8, 0.8]\nend = [0.3, 0.3]\n"
        "[initial]\ntheta_deg = [60, 90]\n",
        encoding="utf-8",
    )
    with pytest.raises(flexgps.ScenarioError, match="unknown key 'seed' at top level"):
        flexgps.load_scenario(path)
