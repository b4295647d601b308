"""The explorer: its update re-plans without retracing and equals flexgps.plan with the same values.

Traces are counted on the real compiled paths: the planner's core
(:data:`flexgps.planning._core.TRACES`, once per trace of ``plan_arrays``) and the coupled
simulator (:data:`flexgps.physics.dynamics.TRACES`, once per step count). The explorer plans
paper-line on a small budget (11 points × 20 generations); the claims do not depend on it.
"""

from __future__ import annotations

import dataclasses
import math
import sys

import numpy as np
import pytest

import flexgps
from flexgps import plotting
from flexgps.geometry.obstacles import Circle
from flexgps.physics import dynamics
from flexgps.physics.dynamics import step_size
from flexgps.planning import _core
from flexgps.plotting import _widgets

SMALL = {"generations": 20, "points": 11}


def traces() -> tuple[int, int]:
    return sum(_core.TRACES.values()), sum(dynamics.TRACES.values())


@pytest.fixture(scope="module")
def explorer():
    ex = plotting.Explorer("paper-line", seed=0, **SMALL)
    ex.update()  # compiles the planner and the simulator for this grid
    return ex


def _same_plan(a, b) -> None:
    for name in ("t", "desired", "tip", "theta", "w_tip", "error", "joint_step"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)
    assert a.dynamics == b.dynamics and a.warnings == b.warnings and a.scenario == b.scenario


def test_first_update_is_the_scenarios_own_plan(explorer):
    u = explorer.last
    base = flexgps.load_scenario("paper-line")
    plain = flexgps.plan(base, seed=0, **SMALL)
    # The base grid is the scenario's own: same plan, same coupled judgement.
    for name in ("theta", "error", "w_tip"):
        np.testing.assert_array_equal(getattr(u.plan, name), getattr(plain, name))
    assert u.plan.dynamics == plain.dynamics
    assert u.values["obstacle"] is False and u.scenario.obstacles == ()


def test_updates_replan_without_retracing_and_equal_plan(explorer):
    base = explorer.base
    before = traces()
    changes = [
        {"c1": 0.8},
        {"EI": 1.6},  # softer: the base grid resolves it
        {"rho": 0.9, "payload": 0.15},
        {"duration": 6.0},
        {"obstacle": True, "obstacle_x": 0.6, "obstacle_y": 0.5, "obstacle_radius": 0.06},
        {"obstacle_radius": 0.04, "c1": 0.1},
    ]
    for change in changes:
        u = explorer.update(**change)
        assert traces() == before, f"{change} retraced"
        v = u.values
        for key, value in change.items():
            assert v[key] == value
        arm = base.arm.replace(EI=v["EI"], rho=v["rho"], payload_mass=v["payload"])
        obstacles = (
            (Circle((v["obstacle_x"], v["obstacle_y"]), v["obstacle_radius"]),)
            if v["obstacle"]
            else ()
        )
        same = flexgps.plan(
            base,
            seed=0,
            c1=v["c1"],
            arm=arm,
            duration=v["duration"],
            obstacles=obstacles,
            dynamics=u.scenario.dynamics,
        )
        _same_plan(u.plan, same)
        sim = flexgps.simulate(same)
        np.testing.assert_array_equal(u.simulation.error, sim.error)
        np.testing.assert_array_equal(
            u.sampled_error, flexgps.planning.sampled_model_error(same, sim)
        )
        assert set(u.seconds) == {"plan", "simulate", "draw", "total"}
        assert u.seconds["total"] >= u.seconds["plan"] > 0
    assert traces() == before


def test_the_grid_resolves_the_arm_and_scales_with_the_duration(explorer):
    base = explorer.base
    n1 = base.path.points - 1
    k0, s0 = explorer.steps(base.arm, base.path.duration)
    assert k0 == math.ceil(base.path.duration / n1 / step_size(base.arm))
    for values in ({"EI": 4.5}, {"rho": 0.3}, {"duration": 19.0}, {"duration": 5.0, "EI": 1.3}):
        sc = explorer.scenario_for(**values)
        d = sc.path.duration
        k, s = explorer.steps(sc.arm, d)
        assert k in (k0, 2 * k0, 4 * k0)  # doubles only when a finer step is needed
        dt = sc.dynamics.dt
        assert dt == pytest.approx(d / (n1 * k), rel=1e-15)
        assert dt <= step_size(sc.arm) * (1 + 1e-12)  # ω_max·dt ≤ 0.5 (DESIGN §9)
        assert k == k0 or dt * 2 > step_size(sc.arm)  # not finer than needed
        assert sc.dynamics.settle == pytest.approx(base.dynamics.settle * d / base.path.duration)
        assert s == s0 * k // k0
    # A settle that is no whole number of steps is rounded up as the simulator rounds it, so
    # the first values keep the scenario's own grid.
    odd = plotting.Explorer("paper-line", dynamics=flexgps.DynamicsOptions(settle=1.37), **SMALL)
    k, s = odd.steps(base.arm, base.path.duration)
    step = base.path.duration / (n1 * k)
    assert k == k0 and s == math.ceil(1.37 / step * (1 - 1e-12)) and s * step >= 1.37
    # "stiffest": one grid for every value in the ranges.
    stiff = plotting.Explorer("paper-line", grid="stiffest", **SMALL)
    sl = stiff.sliders
    ks = {
        stiff.steps(base.arm.replace(EI=e, rho=r, payload_mass=p), d)[0]
        for e in (sl["EI"].low, sl["EI"].high)
        for r in (sl["rho"].low, sl["rho"].high)
        for p in (sl["payload"].low, sl["payload"].high)
        for d in (sl["duration"].low, sl["duration"].high)
    }
    assert len(ks) == 1 and ks.pop() >= 4 * k0 - 1


def test_a_stiffer_grid_traces_the_simulator_once(explorer):
    explorer.update(duration=10.0, EI=2.4507, rho=0.5, payload=0.0, obstacle=False)
    planner, simulator = traces()
    explorer.update(EI=3.2)  # stiffer than the base grid resolves: the doubled grid, once
    assert traces() == (planner, simulator + 1)
    explorer.update(EI=3.6)
    explorer.update(EI=2.0)  # back on the base grid: compiled already
    assert traces() == (planner, simulator + 1)


def test_bad_values_are_one_line_errors(explorer):
    values = dict(explorer.values)
    with pytest.raises(ValueError, match=r"EI = 10 is outside the explorer's range \["):
        explorer.update(EI=10.0)
    with pytest.raises(TypeError, match="unknown explorer control"):
        explorer.update(stiffness=1.0)
    with pytest.raises(TypeError, match="obstacle must be"):
        explorer.update(obstacle="yes")
    with pytest.raises(ValueError, match="ranges\\['EI'\\] must be"):
        plotting.Explorer("paper-line", ranges={"EI": (3.0, 4.0)}, **SMALL)
    with pytest.raises(TypeError, match="unknown controls"):
        plotting.Explorer("paper-line", ranges={"mass": (0.0, 1.0)}, **SMALL)
    assert explorer.values == values  # a refused update changes nothing


def test_figure_and_status(explorer):
    u = explorer.update(obstacle=True)
    axes = explorer.figure.axes
    assert len(axes) == 3
    gids = {line.get_gid() for ax in axes for line in ax.lines}
    assert {"arm", "desired", "theta1", "sampled_error", "coupled_error", "error"} <= gids
    (coupled,) = [ln for ln in axes[2].lines if ln.get_gid() == "coupled_error"]
    np.testing.assert_array_equal(coupled.get_xdata(), u.simulation.t)
    assert any(p.get_gid() == "obstacle" for p in axes[0].patches)
    line = explorer.status()
    assert "\n" not in line and "updated in" in line and "coupled" in line


def test_explore_without_ipywidgets_says_how_to_install(monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "ipywidgets", None)  # `import ipywidgets` raises
    ex = plotting.explore("paper-line", **SMALL)
    out = capsys.readouterr().out
    assert out == _widgets.INSTALL + "\n" and "pip install 'flexgps[explore]'" in out
    assert ex.last is not None and ex.last.plan.scenario.name == "paper-line"
    with pytest.raises(ImportError, match="pip install"):
        plotting.explore("paper-line", interactive=True, **SMALL)


def test_widgets_drive_the_update(monkeypatch):
    import ipywidgets as widgets  # in the dev extra: the widgets run in the tests

    ex = plotting.Explorer("paper-line", **SMALL)
    box = _widgets.widget(ex)
    sliders = [w for w in box.children[0].children[0].children]
    assert ex.last is not None  # drawn once for the initial values
    (c1,) = [w for w in sliders if w.description == "C1"]
    c1.value = 0.6
    assert ex.values["c1"] == 0.6 and ex.last.scenario.c1 == 0.6
    assert isinstance(box.children[1], widgets.HTML) and "updated in" in box.children[1].value


def test_explorer_scenario_keeps_other_obstacles():
    ex = plotting.Explorer("paper-obstacle-2", **SMALL)
    assert ex.values["obstacle"] is True  # its circle is the explored obstacle
    sc = ex.scenario_for(obstacle_radius=0.05)
    circle, triangle = sc.obstacles
    assert circle == dataclasses.replace(ex.base.obstacles[0], radius=0.05)
    assert triangle == ex.base.obstacles[1]
    assert ex.scenario_for(obstacle=False).obstacles == (triangle,)
