"""The remedies compared under the coupled model (flexgps.planning.comparison, ``flexgps compare``):
on a fast move, input shaping removes the rigid plan's residual vibration but lags the path."""

from __future__ import annotations

import csv
import json
import textwrap

import numpy as np
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

import flexgps
from flexgps import cli, plotting
from flexgps.cli import _compare as cli_compare
from flexgps.planning import comparison

PNG = b"\x89PNG\r\n\x1a\n"

#: The paper's line in 2 s, rest to rest, 41 points; a small GA budget (the pattern search
#: solves every point's inverse kinematics to its mesh tolerance anyway).
FAST = dict(
    duration=2.0,
    points=41,
    timing="smooth",
    dynamics=flexgps.DynamicsOptions(settle=0.5),
    generations=20,
    population_size=40,
)

FAST_TOML = """\
name = "fast-line-test"
[path]
kind = "line"
start = [0.8, 0.8]
end = [0.3, 0.3]
points = 41
duration = 2.0
timing = "smooth"
[initial]
theta_deg = [60.0, 90.0]
[ga]
generations = 20
population = 40
[dynamics]
settle = 0.5
"""


@pytest.fixture(scope="module")
def fast():
    return flexgps.planning.apply_overrides(flexgps.load_scenario("paper-line"), **FAST)


@pytest.fixture(scope="module")
def result(fast):
    return comparison.compare(fast, seed=0)


def test_every_method_is_compared_in_order(result):
    assert result.methods == comparison.METHODS == cli_compare.METHODS
    assert set(result.plans) == {"free", "rigid", "coupled"}
    assert set(result.shapers) == {"rigid+zv", "rigid+zvd"}
    assert not result.notes
    for r in result.results:
        assert r.planning_time_s > 0 and all(v > 0 for v in r.peak_torque_Nm)
        assert r.t.shape == r.error.shape == r.geometric_error.shape == r.w_tip.shape


def test_the_plans_rows_are_their_own_coupled_judgement(result):
    """A plan's row is what ``plan.dynamics`` says (same simulation, same motion window)."""
    for model in ("free", "rigid", "coupled"):
        row, d = result[model], result.plans[model].dynamics
        assert row.max_error_m == pytest.approx(d.max_error_m, rel=1e-12)
        assert row.rms_error_m == pytest.approx(d.rms_error_m, rel=1e-12)
        assert row.residual_vibration_m == pytest.approx(d.residual_vibration_m, rel=1e-12)
        assert row.delay_s == 0.0 and row.end_s == pytest.approx(2.0)


def test_the_geometric_error_never_exceeds_the_timed_one(result):
    """The distance to the curve is at most the distance to one point on it (the 4001-point
    polyline is exact for a line)."""
    for r in result.results:
        motion = r.t <= r.end_s + 1e-9
        assert np.all(r.geometric_error[motion] <= r.error[motion] + 1e-12), r.method


def test_the_shapers_delay_the_move_by_half_and_one_damped_period(result, fast):
    period = 2 * np.pi / (fast.arm.natural_frequencies()[0] * np.sqrt(1 - 0.01**2))
    assert result["rigid+zv"].delay_s == pytest.approx(period / 2, rel=1e-12)
    assert result["rigid+zvd"].delay_s == pytest.approx(period, rel=1e-12)
    assert result["rigid+zvd"].end_s == pytest.approx(2.0 + period, rel=1e-12)


def test_zvd_shaping_removes_most_of_the_rigid_plans_residual_vibration(result):
    """Measured: the rigid plan rings by 2.65 mm after its stop, shaped ZV 0.23 mm, ZVD 0.14 mm
    (18×). In the linear single-mode model ZVD leaves nothing, and in the coupled model it
    leaves 1/2600 of a joint-2-only move (tests/test_shaping.py). Here both joints move and θ2
    sweeps 1.67 rad, so the base-acceleration forcing −A_iL1(θ̈1 cos θ2 + θ̇1² sin θ2) is not
    linear in θ(t): shaping the joint motion does not shape that forcing, and ~5 % is left.
    The coupled planner, which plans against that forcing, leaves 0.07 mm."""
    rigid, zv, zvd = result["rigid"], result["rigid+zv"], result["rigid+zvd"]
    assert rigid.residual_vibration_m > 2e-3
    assert zvd.residual_vibration_m < rigid.residual_vibration_m / 10
    assert zv.residual_vibration_m < rigid.residual_vibration_m / 5
    assert result["coupled"].max_error_m < rigid.max_error_m


def test_a_shaped_move_lags_so_its_timed_error_is_worse_than_its_geometric_one(result):
    """Measured: ZVD 150 mm timed (the tip is T_d = 0.45 s late on a 2 s move) against 7.4 mm
    geometric, 6.9 mm of which the joint-space shaping itself bends off the line (the rigid
    body's tip of the shaped joint motion); ZV 77 mm against 4.5 mm."""
    for method in ("rigid+zv", "rigid+zvd"):
        r = result[method]
        assert r.max_error_m > 10 * r.max_geometric_error_m
        assert r.max_error_m > 10 * result["rigid"].max_error_m
        assert r.max_rigid_geometric_error_m > 1e-3  # shaping θ(t) bends the Cartesian line
    assert result["rigid"].max_rigid_geometric_error_m < 1e-5  # the plan's own motion does not


def test_the_geometric_error_is_the_distance_to_the_path_curve():
    """Against a circle of radius 0.2 m joined by 4001 points: points at radius 0.2 + δ are
    |δ| away, to the chord's sagitta (0.2·(1 − cos(π/4000)) = 6e-8 m)."""
    phi = np.linspace(0.0, 2 * np.pi, comparison.GEOMETRIC_POINTS)
    curve = np.stack([0.3 + 0.2 * np.cos(phi), 0.7 + 0.2 * np.sin(phi)], axis=1)
    rng = np.random.default_rng(0)
    angle, delta = rng.uniform(0, 2 * np.pi, 500), rng.uniform(-0.05, 0.05, 500)
    points = np.stack(
        [0.3 + (0.2 + delta) * np.cos(angle), 0.7 + (0.2 + delta) * np.sin(angle)], axis=1
    )
    gap = comparison._polyline_distance(points, curve)
    np.testing.assert_allclose(gap, np.abs(delta), rtol=0, atol=1e-7)


def test_columns_and_summary_hold_every_method(result):
    cols = result.columns()
    assert tuple(cols) == comparison.COLUMNS
    assert cols["method"] == list(comparison.METHODS)
    doc = result.summary()
    assert [m["method"] for m in doc["methods"]] == list(comparison.METHODS)
    zvd = doc["shapers"]["rigid+zvd"]
    assert sum(zvd["amplitudes"]) == pytest.approx(1.0) and len(zvd["times_s"]) == 3
    json.dumps(flexgps.io.to_jsonable(doc))


def test_plot_comparison_labels_every_method(result):
    fig = Figure()
    FigureCanvasAgg(fig)
    ax_err, ax_w = plotting.plot_comparison(result, axes=fig.subplots(2, 1))
    gids = {line.get_gid() for ax in (ax_err, ax_w) for line in ax.get_lines()}
    for m in comparison.METHODS:
        assert {f"error:{m}", f"geometric_error:{m}", f"w_tip:{m}", f"end:{m}"} <= gids
    assert ax_err.get_yscale() == ax_w.get_yscale() == "log"
    with pytest.raises(TypeError, match="Comparison"):
        plotting.plot_comparison(object())


@pytest.mark.parametrize(
    ("kwargs", "error", "match"),
    [
        (dict(methods=("rigid", "zvd")), ValueError, "unknown method 'zvd'"),
        (dict(methods="rigid"), TypeError, "sequence"),
        (dict(seed=-1), ValueError, "seed"),
    ],
)
def test_bad_arguments_are_refused(fast, kwargs, error, match):
    with pytest.raises(error, match=match):
        comparison.compare(fast, **kwargs)


def test_a_scenario_that_is_not_one_is_refused():
    with pytest.raises(TypeError, match="Scenario"):
        comparison.compare(42)


def test_cli_compare_writes_the_table_csv_json_and_figure(tmp_path, capsys):
    toml = tmp_path / "fast.toml"
    toml.write_text(textwrap.dedent(FAST_TOML))
    out = tmp_path / "cmp"
    argv = ["compare", str(toml), "--out", str(out), "--only", "rigid,rigid+zv,rigid+zvd", "-q"]
    assert cli.main([*argv, "--no-cache"]) == 0
    printed = capsys.readouterr().out
    assert "rigid+zvd" in printed and "residual (mm)" in printed
    with (out / "comparison.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert list(rows[0]) == list(comparison.COLUMNS)
    assert [r["method"] for r in rows] == ["rigid", "rigid+zv", "rigid+zvd"]
    assert float(rows[2]["residual_vibration_m"]) < float(rows[0]["residual_vibration_m"]) / 10
    doc = json.loads((out / "comparison.json").read_text())
    assert doc["scenario"] == "fast-line-test" and doc["seed"] == 0
    assert set(doc["shapers"]) == {"rigid+zv", "rigid+zvd"} and "environment" in doc
    assert (out / "comparison.png").read_bytes()[:8] == PNG
    assert not [p.name for p in out.iterdir() if p.name.startswith(".")]  # no temporaries


@pytest.mark.parametrize(
    "argv",
    [
        ["compare", "no-such-scenario"],
        ["compare", "paper-line", "--only", "rigid,zvd"],
        ["compare", "paper-line", "--seed", "-3"],
        ["compare", "three-link-line"],  # a chain: the shapers take the two-link arm
    ],
)
def test_cli_compare_bad_input_is_one_line_and_status_2(argv, capsys, tmp_path):
    assert cli.main([*argv, "--out", str(tmp_path / "x"), "--no-cache"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("flexgps: error:") and err.count("\n") == 1
