"""Tests of flexgps.plotting on a synthetic but physically consistent plan.

The plan tracks the paper's line (0.8, 0.8) → (0.3, 0.3) m. Its joint angles come from a
closed-form two-link IK written here (independent of flexgps.physics.kinematics), perturbed by
known amounts so the tracking errors span several decades; tips and errors are then forward
kinematics (paper eqs. 1–2) computed here in numpy float64. Tip deflections come from
flexgps.physics.deflection (free vibration of the paper's arm) or are zero (rigid). The plan is a
real flexgps.planning.Plan with real stage records (built from the dataclasses' own fields, so it
cannot drift from them); the fields the figures do not read are None.
"""

from __future__ import annotations

import dataclasses
import math
import os
import struct
import types
import typing
import warnings
from pathlib import Path

import jax
import matplotlib
import matplotlib.pyplot as plt
import numpy as np
import pytest
from matplotlib.axes import Axes

from flexgps import plotting
from flexgps.geometry import obstacles
from flexgps.physics import deflection
from flexgps.physics.arm import Arm
from flexgps.planning import Plan
from flexgps.plotting._common import _SIZES
from flexgps.plotting._pareto import _pareto_mask

matplotlib.use("Agg")

L1, L2 = 0.5, 0.75
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    plt.close("all")


# ---------------------------------------------------------------------------------------------
# The synthetic plan.


def ik(p: np.ndarray, w: np.ndarray, sign: float = 1.0) -> np.ndarray:
    """Closed-form IK of the deflected arm: link 2 as a rigid link of length √(L2² + w²)."""
    le = np.hypot(L2, w)
    gamma = np.arctan2(w, L2)
    r2 = np.sum(p * p, axis=-1)
    q2 = sign * np.arccos((r2 - L1**2 - le**2) / (2 * L1 * le))
    th1 = np.arctan2(p[:, 1], p[:, 0]) - np.arctan2(le * np.sin(q2), L1 + le * np.cos(q2))
    return np.stack([th1, q2 - gamma], axis=-1)


def fk(theta: np.ndarray, w: np.ndarray) -> np.ndarray:
    """Paper eqs. 1–2 at x = L2."""
    t1, t = theta[:, 0], theta[:, 0] + theta[:, 1]
    x = L1 * np.cos(t1) + L2 * np.cos(t) - w * np.sin(t)
    y = L1 * np.sin(t1) + L2 * np.sin(t) + w * np.cos(t)
    return np.stack([x, y], axis=-1)


def record(cls, **values):
    """An instance of the dataclass ``cls`` (the real :class:`Plan` or one of its stage records).

    Every name in ``values`` must be a field of ``cls`` (a renamed field fails here, not silently
    in a figure); the fields the figures do not read are None.
    """
    names = [f.name for f in dataclasses.fields(cls)]
    unknown = sorted(set(values) - set(names))
    assert not unknown, f"{cls.__name__} has no fields {unknown}"
    return cls(**{name: values.get(name) for name in names})


#: The classes of Plan's stage records, from the dataclass itself: {"ga": GAStage, ...}.
STAGES = {
    name: hint
    for name, hint in typing.get_type_hints(Plan).items()
    if dataclasses.is_dataclass(hint)
}


N, G, STOPPED = 21, 12, 7  # points, generations, generations run by the stalled point N // 2


def make_plan(model: str = "rigid", obstacle_list=(), n: int = N, shared_ga: bool = False):
    t = np.linspace(0.0, 10.0, n)
    s = np.linspace(0.0, 1.0, n)[:, None]
    desired = (1 - s) * np.array([0.8, 0.8]) + s * np.array([0.3, 0.3])
    arm = Arm()
    if model == "rigid":
        w_tip = np.zeros(n)
    else:
        defl = deflection.make_deflection(arm, model, "tip-load", delta0=0.01)
        w_tip = np.asarray(deflection.tip_deflection(defl, t), dtype=float)
    exact = ik(desired, w_tip)
    theta = exact + np.stack([np.logspace(-9, -3, n), np.zeros(n)], axis=-1)
    ga_theta = exact + 1e-2
    tip = fk(theta, w_tip)
    theta0 = np.radians([60.0, 90.0])
    prev = np.concatenate([theta0[None], theta[:-1]])
    gen = np.arange(1, G + 1)
    best = 1e-6 * (1 + np.arange(n))[:, None] + 0.5 ** gen[None, :]
    mean = best + 0.1
    gens = np.full(n, G)
    if shared_ga:
        best, mean = np.broadcast_to(best[:1], best.shape), np.broadcast_to(mean[:1], best.shape)
    else:
        gens[n // 2] = STOPPED
        best[n // 2, STOPPED:] = np.nan
        mean[n // 2, STOPPED:] = np.nan
    moved = np.zeros(n, bool)
    moved[[3, 4, 5]] = True
    scenario = types.SimpleNamespace(
        name="synthetic-line",
        arm=arm,
        obstacles=tuple(obstacle_list),
        theta0=tuple(theta0),
        deflection=model,
        w0="tip-load",
        delta0=0.01,
        mode=1,
    )
    return record(
        Plan,
        scenario=scenario,
        t=t,
        desired=desired,
        tip=tip,
        theta=theta,
        w_tip=w_tip,
        error=np.linalg.norm(tip - desired, axis=-1),
        joint_step=np.sum((theta - prev) ** 2, -1),
        ga=record(
            STAGES["ga"],
            theta=ga_theta,
            error=np.linalg.norm(fk(ga_theta, w_tip) - desired, axis=-1),
            history_best=best,
            history_mean=mean,
            generations=gens,
        ),
        clearance=record(STAGES["clearance"], moved=moved),
    )


def lines(ax, gid):
    return [ln for ln in ax.get_lines() if ln.get_gid() == gid]


def patches_(ax, gid):
    return [p for p in ax.patches if p.get_gid() == gid]


TRIANGLE = ((0.3, 0.3), (0.4, 0.2), (0.4, 0.4))  # paper-obstacle-2


def all_kinds():
    return (
        obstacles.Circle(center=(0.6, 0.5), radius=0.08, margin=0.02),
        obstacles.Triangle(vertices=TRIANGLE, approximation="centroid"),
        obstacles.Triangle(vertices=((0.0, -0.3), (0.2, -0.3), (0.0, -0.1))),  # circumcircle
        obstacles.Triangle(
            vertices=((-0.3, 0.2), (-0.2, 0.2), (-0.3, 0.3)), approximation="polygon"
        ),
        obstacles.Polygon(vertices=((0.9, 0.0), (1.0, 0.0), (1.0, 0.1), (0.9, 0.1)), margin=0.01),
    )


# ---------------------------------------------------------------------------------------------
# Configuration.


def test_synthetic_plan_is_consistent():
    # Guards the fixture itself: the unperturbed IK reproduces the path (closed form, float64
    # round-off ~1e-16 m), and the perturbed errors span six decades as designed.
    p = make_plan()
    assert type(p) is Plan and {"ga", "clearance"} <= set(STAGES)
    assert isinstance(p.ga, STAGES["ga"]) and isinstance(p.clearance, STAGES["clearance"])
    exact = ik(p.desired, p.w_tip)
    np.testing.assert_allclose(fk(exact, p.w_tip), p.desired, atol=1e-13)
    assert p.error.max() / p.error.min() > 1e5


def test_configuration_draws_arms_path_and_obstacles():
    plan = make_plan(obstacle_list=all_kinds())
    ax = plotting.plot_configuration(plan, instants=10)
    arms = lines(ax, "arm")
    assert len(arms) == 10
    idx = np.round(np.linspace(0, N - 1, 10)).astype(int)
    for j, k in zip(range(10), idx, strict=True):
        xy = arms[j].get_xydata()
        th1 = plan.theta[k, 0]
        np.testing.assert_allclose(xy[0], [0.0, 0.0], atol=1e-15)  # base
        # Elbow and (rigid) tip against the test's own forward kinematics: float64 round-off.
        np.testing.assert_allclose(xy[1], L1 * np.array([np.cos(th1), np.sin(th1)]), atol=1e-12)
        np.testing.assert_allclose(xy[-1], plan.tip[k], atol=1e-12)
        # Rigid link 2: all samples on the segment elbow → tip, evenly spaced (41 stations).
        link2 = xy[2:]
        assert link2.shape == (41, 2)
        np.testing.assert_allclose(
            np.diff(link2, axis=0), np.broadcast_to((xy[-1] - xy[1]) / 40, (40, 2)), atol=1e-12
        )
    np.testing.assert_array_equal(lines(ax, "desired")[0].get_xydata(), plan.desired)
    np.testing.assert_array_equal(lines(ax, "tip")[0].get_xydata(), plan.tip)
    np.testing.assert_array_equal(lines(ax, "start")[0].get_xydata(), plan.desired[:1])
    np.testing.assert_array_equal(lines(ax, "goal")[0].get_xydata(), plan.desired[-1:])
    np.testing.assert_array_equal(lines(ax, "moved")[0].get_xydata(), plan.desired[3:6])
    assert lines(ax, "desired")[0].get_linestyle() == "--"

    # One exact shape per obstacle; dashed circles for the two circle-approximated triangles;
    # a light inflated shape for the two obstacles with a margin.
    assert len(patches_(ax, "obstacle")) == 5
    assert len(patches_(ax, "margin")) == 2
    approx = patches_(ax, "approximation")
    assert len(approx) == 2
    assert all(p.get_linestyle() == "--" and not p.get_fill() for p in approx)
    # Radii against closed forms: centroid + max vertex distance (paper Fig. 9) and the
    # circumradius abc / (4·area); both exact up to float64 round-off.
    v = np.array(TRIANGLE)
    c = v.mean(axis=0)
    np.testing.assert_allclose(approx[0].center, c, atol=1e-15)
    assert approx[0].get_radius() == pytest.approx(np.max(np.linalg.norm(v - c, axis=1)), 1e-12)
    a, b, cc = np.array(((0.0, -0.3), (0.2, -0.3), (0.0, -0.1)))
    sides = [np.linalg.norm(b - a), np.linalg.norm(cc - b), np.linalg.norm(a - cc)]
    area = 0.5 * abs((b - a)[0] * (cc - a)[1] - (b - a)[1] * (cc - a)[0])
    assert approx[1].get_radius() == pytest.approx(np.prod(sides) / (4 * area), rel=1e-12)
    # The circle's margin disk has radius + margin: every outline point at 0.1 m from its centre.
    margin_circle = patches_(ax, "margin")[0].get_xy()
    np.testing.assert_allclose(np.linalg.norm(margin_circle - [0.6, 0.5], axis=1), 0.1, rtol=1e-12)
    # Triangle vertices drawn as given.
    tri = patches_(ax, "obstacle")[1].get_xy()
    np.testing.assert_allclose(tri[:3], v, atol=1e-15)

    assert ax.get_aspect() == 1.0
    assert ax.get_title() == "synthetic-line"
    assert ax.get_xlabel() == "x (m)" and ax.get_ylabel() == "y (m)"
    legend = [t.get_text() for t in ax.get_legend().get_texts()]
    assert not any("×" in s for s in legend)  # exaggeration 1 is not mentioned


@pytest.mark.parametrize("instants", [1, 2, N])
def test_configuration_instants(instants):
    plan = make_plan()
    arms = lines(plotting.plot_configuration(plan, instants=instants), "arm")
    assert len(arms) == instants
    tips = np.array([a.get_xydata()[-1] for a in arms])
    idx = np.round(np.linspace(0, N - 1, instants)).astype(int)
    np.testing.assert_allclose(tips, plan.tip[idx], atol=1e-12)
    assert idx[0] == 0 and (instants == 1 or idx[-1] == N - 1)


def test_configuration_deflected_link_and_exaggeration():
    # Free vibration of the paper's arm: the drawn link-2 tip must reproduce the plan's tip
    # (computed here from tip_deflection, a different code path than deflection_at); the
    # lateral offset of the tip from the undeformed link is w_tip, and ×5 with exaggeration 5.
    plan = make_plan("free")
    assert np.abs(plan.w_tip).max() > 1e-3  # the deflection is visible at this scale
    with jax.disable_jit():
        ax1 = plotting.plot_configuration(plan, instants=7)
    ax5 = plotting.plot_configuration(plan, instants=7, exaggeration=5.0)
    idx = np.round(np.linspace(0, N - 1, 7)).astype(int)
    for ax, factor in ((ax1, 1.0), (ax5, 5.0)):
        for k, arm in zip(idx, lines(ax, "arm"), strict=True):
            xy = arm.get_xydata()
            t = plan.theta[k].sum()
            e, nrm = np.array([np.cos(t), np.sin(t)]), np.array([-np.sin(t), np.cos(t)])
            offset = xy[2:] - xy[1]  # samples relative to the elbow
            along, across = offset @ e, offset @ nrm
            np.testing.assert_allclose(along, np.linspace(0, L2, 41), atol=1e-12)
            # 1e-12 m: float64 sums of three modes of size ~1e-2 m.
            assert across[-1] == pytest.approx(factor * plan.w_tip[k], abs=1e-12)
            assert across[0] == pytest.approx(0.0, abs=1e-12)  # clamped at the elbow
            if factor == 1.0:
                np.testing.assert_allclose(xy[-1], plan.tip[k], atol=1e-12)
    legend = [t.get_text() for t in ax5.get_legend().get_texts()]
    assert any("×5" in s for s in legend)


def test_configuration_bad_arguments():
    plan = make_plan()
    for bad in (0, -1, N + 1):
        with pytest.raises(ValueError, match="instants"):
            plotting.plot_configuration(plan, instants=bad)
    for bad in (2.5, True, "3"):
        with pytest.raises(TypeError, match="instants"):
            plotting.plot_configuration(plan, instants=bad)
    for bad in (-1.0, math.nan, math.inf, True):
        with pytest.raises(ValueError, match="exaggeration"):
            plotting.plot_configuration(plan, exaggeration=bad)
    with pytest.raises(ValueError, match="samples"):
        plotting.plot_configuration(plan, samples=1)
    with pytest.raises(ValueError, match="cmap"):
        plotting.plot_configuration(plan, cmap="no-such-map")
    with pytest.raises(TypeError, match="ax"):
        plotting.plot_configuration(plan, ax="axes")
    with pytest.raises(TypeError, match="'theta'"):
        plotting.plot_configuration(types.SimpleNamespace(t=plan.t))


# ---------------------------------------------------------------------------------------------
# Joint angles, tracking error, convergence.


def test_joint_angles_in_degrees_and_radians():
    plan = make_plan()
    ax = plotting.plot_joint_angles(plan)
    np.testing.assert_array_equal(lines(ax, "theta1")[0].get_xdata(), plan.t)
    # np.degrees is exact to the last ulp; compare with a tolerance of a few ulps of 360°.
    np.testing.assert_allclose(
        lines(ax, "theta1")[0].get_ydata(), plan.theta[:, 0] * 180 / np.pi, rtol=0, atol=1e-12
    )
    np.testing.assert_allclose(
        lines(ax, "theta2")[0].get_ydata(), plan.theta[:, 1] * 180 / np.pi, rtol=0, atol=1e-12
    )
    np.testing.assert_allclose(lines(ax, "initial")[0].get_ydata(), [60.0, 90.0], atol=1e-12)
    assert "deg" in ax.get_ylabel()
    ax = plotting.plot_joint_angles(plan, degrees=False)
    np.testing.assert_array_equal(lines(ax, "theta2")[0].get_ydata(), plan.theta[:, 1])
    assert "rad" in ax.get_ylabel()
    with pytest.raises(TypeError, match="degrees"):
        plotting.plot_joint_angles(plan, degrees="yes")


def test_tracking_error_log_scale_and_ga_stage():
    plan = make_plan()
    fig, ax = plt.subplots()
    assert plotting.plot_tracking_error(plan, ax=ax) is ax
    assert ax.get_yscale() == "log"  # errors span ~6 decades
    np.testing.assert_array_equal(lines(ax, "error")[0].get_ydata(), plan.error)
    np.testing.assert_array_equal(lines(ax, "ga_error")[0].get_ydata(), plan.ga.error)
    # The GA stage (θ off by 1e-2 rad per joint) is worse than the final error everywhere.
    assert np.all(plan.ga.error > plan.error)
    assert f"{plan.error.max():.3g}" in ax.get_title()

    ga = dataclasses.replace(plan.ga, error=np.full(N, 3e-3))
    flat = dataclasses.replace(plan, error=np.full(N, 2e-3), ga=ga)
    assert plotting.plot_tracking_error(flat).get_yscale() == "linear"
    assert plotting.plot_tracking_error(flat, log=True).get_yscale() == "log"
    assert plotting.plot_tracking_error(plan, log=False).get_yscale() == "linear"
    with pytest.raises(TypeError, match="log"):
        plotting.plot_tracking_error(plan, log="auto")
    # Without a GA record the GA-stage line is left out.
    no_ga = plotting.plot_tracking_error(dataclasses.replace(plan, ga=None))
    assert lines(no_ga, "ga_error") == [] and len(lines(no_ga, "error")) == 1


def test_convergence_histories():
    plan = make_plan()
    ax = plotting.plot_convergence(plan)
    assert len(ax.get_lines()) == 6  # best and mean for points 0, N // 2, N - 1
    for k in (0, N // 2, N - 1):
        g = STOPPED if k == N // 2 else G
        best, mean = lines(ax, f"best-{k}")[0], lines(ax, f"mean-{k}")[0]
        np.testing.assert_array_equal(best.get_xdata(), np.arange(1, g + 1))
        np.testing.assert_array_equal(best.get_ydata(), plan.ga.history_best[k, :g])
        np.testing.assert_array_equal(mean.get_ydata(), plan.ga.history_mean[k, :g])
    assert ax.get_yscale() == "log"  # best spans 0.5 .. ~2.6e-4

    ax = plotting.plot_convergence(plan, points=[-1, N - 1, 2])
    assert sorted(ln.get_gid() for ln in ax.get_lines()) == [
        "best-2",
        f"best-{N - 1}",
        "mean-2",
        f"mean-{N - 1}",
    ]
    shared = make_plan(shared_ga=True)  # whole-path: one GA for all points, drawn once
    ax = plotting.plot_convergence(shared, points=(0, 5, 9))
    assert len(ax.get_lines()) == 2
    for bad in ([N], [-N - 1], [1.5], []):
        with pytest.raises(ValueError, match="points"):
            plotting.plot_convergence(plan, points=bad)
    with pytest.raises(TypeError, match="'ga.history_best'"):
        plotting.plot_convergence(dataclasses.replace(plan, ga=None))


# ---------------------------------------------------------------------------------------------
# Pareto.


def brute_force_front(ee, dj):
    m = len(ee)
    return np.array(
        [
            not any(
                (ee[j] <= ee[i] and dj[j] <= dj[i]) and (ee[j] < ee[i] or dj[j] < dj[i])
                for j in range(m)
            )
            for i in range(m)
        ]
    )


def test_pareto_scatter_colour_bar_and_front():
    rng = np.random.default_rng(0)
    c1 = np.linspace(0.0, 1.0, 11).repeat(4)
    dj = rng.uniform(0.5, 5.0, c1.size)
    ee = rng.uniform(1e-4, 1e-2, c1.size)
    ee[7], dj[7] = ee[3], dj[3]  # a duplicate of some member
    ax = plotting.plot_pareto(ee, dj, c1)
    (sc,) = [c for c in ax.collections if c.get_gid() == "members"]
    np.testing.assert_array_equal(sc.get_offsets(), np.stack([dj, ee], axis=1))
    np.testing.assert_array_equal(sc.get_array(), c1)
    assert sc.colorbar is not None and "C1" in sc.colorbar.ax.get_ylabel()
    assert sc.norm.vmin == 0.0 and sc.norm.vmax == 1.0
    expected = brute_force_front(ee, dj)
    np.testing.assert_array_equal(_pareto_mask(ee, dj), expected)
    front = lines(ax, "front")[0]
    drawn = {tuple(p) for p in front.get_xydata()}
    assert {(dj[i], ee[i]) for i in np.flatnonzero(expected)} <= drawn
    assert "Ee" in ax.get_ylabel() and "Dj" in ax.get_xlabel()


def test_pareto_non_finite_and_bad_shapes():
    ax = plotting.plot_pareto([1e-3, np.inf, 2e-3], [1.0, 2.0, 0.5], [0.1, 0.5, 0.9])
    (sc,) = ax.collections
    assert len(sc.get_offsets()) == 2
    assert "1 non-finite" in ax.get_title()
    with pytest.raises(ValueError, match="same length"):
        plotting.plot_pareto([1.0, 2.0], [1.0], [0.5, 0.5])
    with pytest.raises(ValueError, match="ee"):
        plotting.plot_pareto([], [], [])


# ---------------------------------------------------------------------------------------------
# Dynamics: the plan under the coupled model.


@pytest.fixture(scope="module")
def synthetic_sim():
    """The synthetic (rigid-model) plan and its coupled simulation, with the path filled in.

    The arm form of flexgps.simulate knows no path; the synthetic path is linear in t, so linear
    interpolation of the samples is the exact desired path on the fine grid.
    """
    import flexgps

    plan = make_plan()
    sim = flexgps.simulate(plan.scenario.arm, t=plan.t, theta=plan.theta)
    sim = jax.tree_util.tree_map(np.asarray, sim)
    desired = np.stack([np.interp(sim.t, plan.t, c) for c in plan.desired.T], axis=-1)
    sim = sim._replace(desired=desired, error=np.linalg.norm(sim.tip - desired, axis=-1))
    return plan, sim


@pytest.fixture(scope="module")
def small_real_plan():
    """A real paper-line plan (free deflection model) on a tiny GA budget, and its simulation."""
    import flexgps

    plan = flexgps.plan("paper-line", seed=0, generations=20, points=11)
    return plan, flexgps.simulate(plan)


def test_dynamics_artists_hold_the_simulation(synthetic_sim):
    from flexgps.planning import sampled_model_error

    plan, sim = synthetic_sim
    floor = plotting.ERROR_FLOOR
    sampled = sampled_model_error(plan, sim)
    axes = plotting.plot_dynamics(plan, sim)
    assert len(axes) == 3 and all(isinstance(a, Axes) for a in axes)
    ax_err, ax_w, ax_tau = axes
    assert ax_err.get_shared_x_axes().joined(ax_err, ax_tau)  # a new figure shares t
    assert ax_err.get_yscale() == "log"
    coupled = lines(ax_err, "coupled_error")[0]
    np.testing.assert_array_equal(coupled.get_xdata(), sim.t)
    np.testing.assert_array_equal(coupled.get_ydata(), np.maximum(sim.error, floor))
    np.testing.assert_array_equal(
        lines(ax_err, "sampled_error")[0].get_ydata(), np.maximum(sampled, floor)
    )
    # The sample markers sit at the plan's instants, where the time law passes through θ_k:
    # under the planner's (rigid) model the error there is the plan's own error, computed by
    # this test's forward kinematics (float64 round-off of a spline, 1e-12 m).
    samples = lines(ax_err, "samples")[0]
    np.testing.assert_array_equal(samples.get_xdata(), plan.t)
    np.testing.assert_allclose(samples.get_ydata(), np.maximum(plan.error, floor), atol=1e-12)
    np.testing.assert_array_equal(lines(ax_w, "w_tip")[0].get_ydata(), sim.w_tip)
    np.testing.assert_array_equal(lines(ax_w, "planner_w_tip")[0].get_xydata()[:, 0], plan.t)
    np.testing.assert_array_equal(lines(ax_w, "planner_w_tip")[0].get_ydata(), plan.w_tip)
    for j in (0, 1):
        torque = lines(ax_tau, f"torque{j + 1}")[0]
        np.testing.assert_array_equal(torque.get_xdata(), sim.t)
        np.testing.assert_array_equal(torque.get_ydata(), sim.torque[:, j])
    for ax in axes:
        (settle,) = lines(ax, "settle")
        np.testing.assert_array_equal(settle.get_xdata(), [plan.t[-1], plan.t[-1]])
    motion = sim.t <= plan.t[-1]
    assert sim.t[-1] > plan.t[-1] + 1.0  # the default settle time is simulated
    title = ax_err.get_title()
    assert title.startswith("synthetic-line")
    assert f"{sim.error[motion].max():.3g} m coupled" in title
    assert f"{np.abs(sim.w_tip[~motion]).max():.3g} m" in title

    # Given axes and a floor; the precomputed sampled error is drawn as given.
    fig, given = plt.subplots(3, 1)
    out = plotting.plot_dynamics(
        plan, sim, sampled_error=np.zeros_like(sim.t), axes=given, floor=1e-6
    )
    assert list(out) == list(given)
    np.testing.assert_array_equal(lines(given[0], "sampled_error")[0].get_ydata(), 1e-6)
    assert np.all(lines(given[0], "coupled_error")[0].get_ydata() >= 1e-6)
    # A plan without w_tip leaves the planner's deflection out.
    no_w = dataclasses.replace(plan, w_tip=None)
    _, ax_w, _ = plotting.plot_dynamics(no_w, sim, sampled_error=sampled)
    assert lines(ax_w, "planner_w_tip") == [] and len(lines(ax_w, "w_tip")) == 1


def test_dynamics_bad_arguments(synthetic_sim):
    plan, sim = synthetic_sim
    sampled = np.zeros_like(sim.t)
    for bad in (0.0, -1e-9, math.nan, math.inf, True, "1e-9"):
        with pytest.raises(ValueError, match="floor"):
            plotting.plot_dynamics(plan, sim, sampled_error=sampled, floor=bad)
    with pytest.raises(ValueError, match="sampled_error"):
        plotting.plot_dynamics(plan, sim, sampled_error=sampled[:-1])
    with pytest.raises(ValueError, match="without a path"):
        plotting.plot_dynamics(plan, sim._replace(error=None, desired=None))
    with pytest.raises(ValueError, match="sim.torque"):
        plotting.plot_dynamics(plan, sim._replace(torque=sim.torque[:, :1]), sampled_error=sampled)
    with pytest.raises(ValueError, match="sim.w_tip"):
        plotting.plot_dynamics(plan, sim._replace(w_tip=sim.w_tip[None]), sampled_error=sampled)
    short = sim._replace(**{f: getattr(sim, f)[:100] for f in ("t", "error", "w_tip", "torque")})
    with pytest.raises(ValueError, match="not this plan's simulation"):
        plotting.plot_dynamics(plan, short, sampled_error=sampled[:100])
    with pytest.raises(TypeError, match="Simulation"):
        plotting.plot_dynamics(plan, {"t": sim.t}, sampled_error=sampled)
    fig, two = plt.subplots(2, 1)
    for bad in (two, "axes", [two[0], two[1], "ax"]):
        with pytest.raises(TypeError, match="axes"):
            plotting.plot_dynamics(plan, sim, sampled_error=sampled, axes=bad)
    with pytest.raises(TypeError, match="'t'"):
        plotting.plot_dynamics(types.SimpleNamespace(theta=plan.theta), sim)


def test_dynamics_of_a_real_plan(small_real_plan):
    from flexgps.planning import sampled_model_error

    plan, sim = small_real_plan
    ax_err, ax_w, ax_tau = plotting.plot_dynamics(plan)  # simulated and judged here
    floor = plotting.ERROR_FLOOR
    np.testing.assert_array_equal(
        lines(ax_err, "coupled_error")[0].get_ydata(), np.maximum(sim.error, floor)
    )
    np.testing.assert_array_equal(
        lines(ax_err, "sampled_error")[0].get_ydata(),
        np.maximum(sampled_model_error(plan, sim), floor),
    )
    np.testing.assert_array_equal(lines(ax_tau, "torque2")[0].get_ydata(), sim.torque[:, 1])
    np.testing.assert_array_equal(lines(ax_w, "planner_w_tip")[0].get_ydata(), plan.w_tip)
    # The title's figures are the plan's own coupled-model record.
    title = ax_err.get_title()
    assert title.startswith("paper-line\n")
    assert f"{plan.dynamics.max_error_m:.3g} m coupled" in title
    assert f"{plan.dynamics.residual_vibration_m:.3g} m" in title
    assert f"{plan.dynamics.max_error_between_samples_m:.3g} m sampled" in title
    assert "'free'" in lines(ax_err, "sampled_error")[0].get_label()


# ---------------------------------------------------------------------------------------------
# Saving.


def png_size(path: Path) -> tuple[int, int]:
    data = path.read_bytes()
    assert data[:8] == PNG_SIGNATURE
    assert data[12:16] == b"IHDR"
    return struct.unpack(">II", data[16:24])


def test_save_plan_figures_writes_valid_pngs(tmp_path, synthetic_sim, monkeypatch):
    import flexgps.planning

    plan = make_plan(obstacle_list=all_kinds())
    _, sim = synthetic_sim  # the obstacles change no trajectory: the same simulation

    def no_simulation(*args, **kwargs):
        raise AssertionError("save_plan_figures simulated although given the simulation")

    monkeypatch.setattr(flexgps.planning, "simulate", no_simulation)
    before = plt.get_fignums()
    out = tmp_path / "run" / "figs"  # created on demand
    paths = plotting.save_plan_figures(plan, out, simulation=sim)
    assert "dynamics" in plotting.FIGURES
    assert tuple(paths) == plotting.FIGURES
    assert sorted(os.listdir(out)) == sorted(f"{n}.png" for n in plotting.FIGURES)  # no temps
    for name, path in paths.items():
        assert path == out / f"{name}.png"
        assert path.stat().st_size > 5000  # a real drawing, not an empty canvas
        # Pixel size = figure size (in) × dpi 120, exactly: no tight bounding box.
        w_in, h_in = _SIZES[name]
        assert png_size(path) == (round(w_in * 120), round(h_in * 120))
    assert plt.get_fignums() == before  # pyplot's figure list untouched


def test_save_plan_figures_validates_before_writing(tmp_path):
    with pytest.raises(ValueError, match="instants"):
        plotting.save_plan_figures(make_plan(), tmp_path, instants=0)
    assert os.listdir(tmp_path) == []


def test_save_figure_is_atomic(tmp_path, monkeypatch):
    fig, ax = plt.subplots()
    ax.plot([0, 1], [0, 1])
    target = tmp_path / "figure.png"
    assert plotting.save_figure(fig, target) == target
    good = target.read_bytes()
    assert good[:8] == PNG_SIGNATURE

    def failing_savefig(fh, **kwargs):
        fh.write(PNG_SIGNATURE + b"partial")
        raise RuntimeError("disk full")

    monkeypatch.setattr(fig, "savefig", failing_savefig)
    with pytest.raises(RuntimeError, match="disk full"):
        plotting.save_figure(fig, target)
    assert target.read_bytes() == good  # the old file is intact
    with pytest.raises(RuntimeError, match="disk full"):
        plotting.save_figure(fig, tmp_path / "new.png")
    assert sorted(os.listdir(tmp_path)) == ["figure.png"]  # no partial file, no temporaries

    with pytest.raises(ValueError, match="suffix"):
        plotting.save_figure(fig, tmp_path / "figure.xyz")
    with pytest.raises(ValueError, match="dpi"):
        plotting.save_figure(fig, tmp_path / "figure.png", dpi=0)
    with pytest.raises(TypeError, match="Figure"):
        plotting.save_figure(ax, tmp_path / "figure.png")


def test_real_small_plan(tmp_path):
    # A real plan of the paper's second obstacle case on a tiny budget (the figures, not the
    # optimum, are under test). Its goal lies ON the triangle's circumcircle (the default model,
    # DESIGN §1), so no endpoint is reported inside.
    import flexgps

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        plan = flexgps.plan("paper-obstacle-2", generations=5, population_size=20, points=11)
    assert not [w for w in caught if issubclass(w.category, obstacles.EndpointInsideWarning)]
    assert type(plan) is Plan
    ax = plotting.plot_configuration(plan, instants=11)
    assert len(patches_(ax, "obstacle")) == 2  # circle and triangle
    (circle,) = patches_(ax, "approximation")  # the triangle's circumcircle
    np.testing.assert_allclose(circle.center, (0.4, 0.3), atol=1e-15)
    assert circle.get_radius() == pytest.approx(0.1, abs=1e-15)
    assert circle.get_label() == "circumcircle (planner's model)"
    np.testing.assert_array_equal(
        lines(ax, "moved")[0].get_xydata(), plan.desired[plan.clearance.moved]
    )
    assert ax.get_title() == "paper-obstacle-2"
    # The drawn tips (deflection_at at x = L2) equal the plan's tips (tip_deflection): 1e-12 m.
    tips = np.array([a.get_xydata()[-1] for a in lines(ax, "arm")])
    np.testing.assert_allclose(tips, plan.tip, atol=1e-12)
    err = plotting.plot_tracking_error(plan)
    np.testing.assert_array_equal(lines(err, "error")[0].get_ydata(), plan.error)
    np.testing.assert_array_equal(lines(err, "ga_error")[0].get_ydata(), plan.ga.error)
    conv = plotting.plot_convergence(plan)
    g = int(plan.ga.generations[0])
    np.testing.assert_array_equal(lines(conv, "best-0")[0].get_ydata(), plan.ga.history_best[0, :g])
    paths = plotting.save_plan_figures(plan, tmp_path)
    assert all(png_size(p)[0] > 0 for p in paths.values())
    assert sorted(os.listdir(tmp_path)) == sorted(f"{n}.png" for n in plotting.FIGURES)
