"""The body rule ``Scenario.body = "branch"`` (issue 13 item 2, :mod:`flexgps.planning.branches`).

The two-link planner keeps the arm's body clear at the samples by choosing the elbow branch.
The branches' clearance is checked against an independent reference (the law of cosines for the
IK, links sampled densely for the distances); the built-ins ``elbow-switch`` (must take the
other branch) and ``no-clear-branch`` (refused) and a polygon beside a waypoint path are planned.
"""

from __future__ import annotations

import dataclasses
import math
import textwrap

import numpy as np
import pytest

import flexgps
from flexgps.geometry import obstacles as obs
from flexgps.geometry.obstacles import ObstacleError
from flexgps.planning import branches, evaluate, fitness, problem
from flexgps.planning.scenarios import PathSpec, Scenario, ScenarioError

L1, L2 = 0.5, 0.75


def _ik(target, elbow):
    """Both branches of the rigid two-link IK by the law of cosines (independent of flexgps)."""
    x, y = target
    c2 = (x * x + y * y - L1 * L1 - L2 * L2) / (2 * L1 * L2)
    s2 = (1.0 if elbow == 0 else -1.0) * math.sqrt(max(0.0, 1 - c2 * c2))
    t2 = math.atan2(s2, c2)
    t1 = math.atan2(y, x) - math.atan2(L2 * s2, L1 + L2 * c2)
    return t1, t2


def _dense_body_clearance(obstacle, theta, samples=20_001):
    """Min signed distance of the rigid arm's two links, each sampled at ``samples`` points, to
    ``obstacle``. ``signed_distance`` is 1-Lipschitz, so this exceeds the exact segment distance
    by at most half the spacing: L2/(2·(samples − 1)) = 1.9e-5 m."""
    t1, t2 = theta
    elbow = L1 * np.array([math.cos(t1), math.sin(t1)])
    tip = elbow + L2 * np.array([math.cos(t1 + t2), math.sin(t1 + t2)])
    s = np.linspace(0.0, 1.0, samples)[:, None]
    pts = np.concatenate([s * elbow, elbow + s * (tip - elbow)])
    return float(np.min(obs.signed_distance(obstacle, pts)))


DENSE_TOL = 0.75 / (2 * 20_000) + 1e-12


def test_the_penalty_marks_the_wrong_branch_only():
    theta = np.array([[0.3, 0.8], [0.3, -0.8], [0.3, 0.0]])
    for branch, expected in ((0, [0, 100, 0]), (1, [100, 0, 0]), (branches.ANY, [0, 0, 0])):
        got = np.asarray(fitness.branch_penalty(theta, branch, 0.0, L2))
        np.testing.assert_array_equal(got, expected)
    # The branch is that of q2 = θ2 + atan2(w, L2): a deflected tip shifts the boundary.
    w = 0.05
    near = np.array([-0.5 * math.atan2(w, L2), 0.0])  # θ2 just above −γ: sin q2 > 0
    assert float(fitness.branch_penalty(near, 1, w, L2)) == fitness.BRANCH_PENALTY


def test_required_branches_prefers_one_branch_for_the_whole_path():
    def clearance(clear0, clear1):
        c = np.where(np.stack([clear0, clear1], axis=1), 0.1, -0.1)
        return c[:, :, None, None]  # (n, 2, 1 obstacle, 1 link)

    yes, no = np.ones(4, bool), np.array([True, False, True, True])
    np.testing.assert_array_equal(branches.required_branches(clearance(no, yes), 4), [1] * 4)
    np.testing.assert_array_equal(branches.required_branches(clearance(yes, no), 4), [0] * 4)
    # Neither branch clear everywhere: per point, the only clear one, else either.
    mixed = branches.required_branches(clearance(no, np.array([1, 1, 0, 1], bool)), 4)
    np.testing.assert_array_equal(mixed, [branches.ANY, 1, 0, branches.ANY])
    np.testing.assert_array_equal(branches.required_branches(None, 3), [branches.ANY] * 3)


RIGID = Scenario(
    name="elbow-rigid",
    path=PathSpec(kind="line", start=(0.8, 0.8), end=(0.3, 0.3), points=21),
    theta0=(math.radians(60), math.radians(90)),
    obstacles=(obs.Circle(center=(0.42, -0.25), radius=0.06),),
    deflection="rigid",
    body="branch",
)


def test_branch_clearance_equals_an_independent_reference():
    prep = problem.prepare(RIGID)
    got = branches.branch_clearance(prep)  # (n, 2, 1, 2)
    assert got.shape == (21, 2, 1, 2)
    for k in range(21):
        for b in range(2):
            ref = _dense_body_clearance(RIGID.obstacles[0], _ik(prep.targets[k], b))
            assert got[k, b].min() == pytest.approx(ref, abs=DENSE_TOL), (k, b)
    # The case's point: elbow-down hits the circle at some samples, elbow-up at none.
    worst = got.min(axis=(2, 3))
    assert worst[:, 0].min() < -0.05 and worst[:, 1].min() > 0.3
    np.testing.assert_array_equal(prep.branch, np.ones(21))


def _sin_q2(plan):
    return np.sin(plan.theta[:, 1] + np.arctan2(plan.w_tip, plan.scenario.arm.L2))


def test_the_planner_takes_the_clear_branch_sequential_whole_path_and_sweep():
    report = flexgps.plan(RIGID.replace(body="report"), seed=0)
    assert evaluate.arm_clearance(problem.prepare(RIGID), report.theta).min() < -0.05
    plan = flexgps.plan(RIGID, seed=0)
    assert np.all(_sin_q2(plan) < 0)  # elbow-up at every sample
    assert plan.summary["max_error_m"] <= 1e-5
    assert evaluate.arm_clearance(problem.prepare(RIGID), plan.theta).min() > 0.3
    whole = flexgps.plan(RIGID.replace(path=dataclasses.replace(RIGID.path, points=6)), seed=0,
                         method="whole-path")
    assert np.all(_sin_q2(whole) < 0)
    res = flexgps.sweep(RIGID, c1=[0.3, 0.9], seeds=[0])
    q2 = res.theta[..., 1]  # w ≡ 0 ('rigid')
    assert np.all(np.sin(q2) < 0)
    np.testing.assert_allclose(res.theta[res.c1 == 0.3][0], plan.theta, atol=1e-9)


def test_the_builtin_elbow_switch_is_clear_everywhere_and_the_paper_rule_is_not():
    """Under the coupled model, on the fine grid (measured, seed 0: the 'report' plan's links
    60 mm inside the circle; the built-in's arm 0.43 m clear, its tip 0.16 mm off the path)."""
    plan = flexgps.plan("elbow-switch", seed=0)
    assert plan.warnings == () and plan.summary["ok"]
    assert plan.dynamics.min_arm_clearance_m > 0.1
    assert np.all(_sin_q2(plan) < 0)
    report = flexgps.plan("elbow-switch", seed=0, body="report")
    assert report.dynamics.min_arm_clearance_m < -0.05
    assert any("arm enters an obstacle" in w for w in report.warnings)


def test_no_clear_branch_is_refused_naming_the_point_and_the_obstacle():
    with pytest.raises(ObstacleError) as err:
        flexgps.plan("no-clear-branch", seed=0)
    msg = str(err.value)
    assert "no elbow branch keeps the arm clear at path point 23 (t = 1.15 s" in msg
    assert "elbow-down: link 2" in msg and "elbow-up: link 2" in msg and "obstacle 0" in msg
    assert err.value.index == 23 and err.value.obstacle_index == 0
    # Independently: at that point both branches of the rigid arm cross the circle. The
    # built-in plans under the coupled model, whose samples' model is rigid (w ≡ 0).
    sc = flexgps.load_scenario("no-clear-branch")
    target = problem.prepare(sc.replace(body="report")).targets[23]
    for b in range(2):
        assert _dense_body_clearance(sc.obstacles[0], _ik(target, b)) < -0.01


def test_a_polygon_beside_a_waypoint_path_is_cleared_or_refused_with_evidence():
    """Our version of the issue's case: a square under a waypoint path's bend, its top 1.9 mm
    below the continuous path (3.5 mm from the nearest sample), on the base's side. Either the
    plan clears the body at every sample, or the refusal names a point where, independently,
    both branches enter the square."""
    top = 0.6904
    square = obs.Polygon(vertices=((0.50, 0.61), (0.58, 0.61), (0.58, top), (0.50, top)))
    path = PathSpec(kind="waypoints", waypoints=((0.9, 0.55), (0.6, 0.7), (0.3, 0.6)), points=31)
    sc = Scenario(name="square", path=path, theta0=(math.radians(30), math.radians(60)),
                  obstacles=(square,), deflection="rigid", body="branch")
    xy = problem.prepare(sc.replace(body="report")).targets
    assert 0 < float(np.min(obs.signed_distance(square, xy))) < 0.01  # the path passes it
    try:
        plan = flexgps.plan(sc, seed=0)
    except ObstacleError as err:
        k = err.index
        assert f"path point {k} " in str(err) and "obstacle 0 (Polygon)" in str(err)
        for b in range(2):
            assert _dense_body_clearance(square, _ik(xy[k], b)) < -DENSE_TOL
    else:
        clear = evaluate.arm_clearance(problem.prepare(sc), plan.theta)
        assert clear.min() >= -branches.CLEAR_TOLERANCE


def test_the_toml_key_chains_and_bad_values(tmp_path):
    text = textwrap.dedent("""
        [path]
        kind = "line"
        start = [0.8, 0.8]
        end = [0.3, 0.3]
        [initial]
        theta_deg = [60, 90]
        [avoidance]
        body = BODY
    """)
    path = tmp_path / "case.toml"
    path.write_text(text.replace("BODY", '"branch"'), encoding="utf-8")
    assert flexgps.load_scenario(path).body == "branch"
    assert flexgps.load_scenario("paper-obstacle-2").body == "report"  # the paper's rule
    path.write_text(text.replace("BODY", '"links"'), encoding="utf-8")
    with pytest.raises(ScenarioError, match=r"\[avoidance\] body must be one of"):
        flexgps.load_scenario(path)
    with pytest.raises(ValueError, match="chooses the two-link arm's elbow branch"):
        flexgps.load_scenario("three-link-obstacle-1").replace(body="branch")
