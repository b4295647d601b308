"""The body's far-side rule (issue 13 item 3, :mod:`flexgps.planning.far_side`).

A line across the paper arm's workspace, (1.1, 0.3) → (0.3, 1.1), passes through the far half of
a circle (centre (0.686, 0.686), 0.970 m from the base, radius 60 mm): the push-out and the
detour put the middle samples on the circle's far side, where both elbow branches' link 2 must
reach across it. Walked round the near side instead, every sample has a clear branch. The
depths are confirmed without flexgps's distance code: the two branches by the law of cosines,
link 2 sampled densely against the circle.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

import flexgps
from flexgps.geometry import obstacles as obs
from flexgps.geometry import paths
from flexgps.geometry.obstacles import ObstacleError
from flexgps.planning import branches, coupled, evaluate, problem
from flexgps.planning._desired_path import build_path_detours
from flexgps.planning.scenarios import PathSpec, Scenario, build_path

L1, L2 = 0.5, 0.75
CENTRE, RADIUS = np.array([0.686, 0.686]), 0.06
CIRCLE = obs.Circle(center=tuple(CENTRE), radius=RADIUS)
FAR = Scenario(
    name="far-side",
    path=PathSpec(kind="line", start=(1.1, 0.3), end=(0.3, 1.1), points=31, duration=2.0,
                  timing="smooth"),
    theta0=(0.0, math.radians(60)),
    obstacles=(CIRCLE,),
    deflection="rigid",
    body="branch",
    detour=True,
)
#: 1-Lipschitz signed distance, 20 001 samples of a 0.75 m link: at most h/2 above the exact.
DENSE_TOL = L2 / (2 * 20_000) + 1e-12


def _link2_depth(target, elbow):
    """Signed distance (m) of the rigid link 2 to the circle, by the law of cosines and 20 001
    samples of the segment, for the elbow branch 0 (down, sin θ2 > 0) or 1 (up)."""
    x, y = target
    c2 = (x * x + y * y - L1 * L1 - L2 * L2) / (2 * L1 * L2)
    s2 = (1.0 if elbow == 0 else -1.0) * math.sqrt(max(0.0, 1 - c2 * c2))
    t1 = math.atan2(y, x) - math.atan2(L2 * s2, L1 + L2 * c2)
    e = L1 * np.array([math.cos(t1), math.sin(t1)])
    pts = e + np.linspace(0.0, 1.0, 20_001)[:, None] * (np.asarray(target) - e)
    return float(np.min(np.hypot(*(pts - CENTRE).T)) - RADIUS)


def _radius(xy):
    return np.hypot(*np.asarray(xy).T)


def test_the_far_side_blocks_both_branches_and_the_near_side_does_not():
    """Measured: the detour's right (far) side leaves point 15 with link 2 25.8 mm inside the
    circle on both branches; round the left (near) side both branches clear by 11.7 mm."""
    path, _, detours = build_path_detours(FAR)
    assert detours == [((0,), 15, 15, "right")]
    assert _radius(path.xy[15]) > np.hypot(*CENTRE) + RADIUS  # beyond the circle, seen from 0
    report = problem.prepare(FAR.replace(body="report"))
    np.testing.assert_array_equal(report.targets, path.xy)
    clearance = branches.branch_clearance(report)
    with pytest.raises(ObstacleError, match="no elbow branch keeps the arm clear at path point 15"):
        branches.check(report, clearance)
    for b in range(2):  # independently of flexgps's distance code
        got = clearance[15, b].min()
        assert got == pytest.approx(-0.0258, abs=1e-4)
        assert _link2_depth(path.xy[15], b) == pytest.approx(got, abs=DENSE_TOL)
    near, _, detours = build_path_detours(FAR, sides={0: "left"})
    assert [d[3] for d in detours] == ["left"]
    again = branches.branch_clearance(report._replace(targets=near.xy))
    assert again.min() == pytest.approx(0.0117, abs=1e-4)
    for k in range(31):
        for b in range(2):
            assert _link2_depth(near.xy[k], b) >= again[k, b, 0, 1] - 1e-12
            assert _link2_depth(near.xy[k], b) > 0.01


@pytest.mark.parametrize("detour", [True, False])
def test_prepare_goes_round_the_near_side_and_says_so(detour):
    sc = FAR.replace(detour=detour)
    prep = problem.prepare(sc)
    assert prep.sides == ((0, "left"),)
    np.testing.assert_array_equal(prep.targets, build_path(sc, sides=prep.sides)[0].xy)
    assert prep.warnings == () and len(prep.notes) == 1  # a note: the plan is not at fault
    how = "detour" if detour else "push-out"
    assert prep.notes[0].startswith(
        f"the path goes round obstacle 0 (Circle) on its left, not on the right where the {how} "
        "put it: there no elbow branch kept the arm clear at path point 15 (t = 1 s; elbow-down:"
    )
    moved = np.flatnonzero(prep.targets[:, 0] != build_path(sc.replace(body="report"))[0].xy[:, 0])
    assert moved.size and np.all(_radius(prep.targets[moved]) < np.hypot(*CENTRE))  # near side
    assert branches.branch_clearance(prep).min() > 0.01
    assert obs.chord_clearance(sc.obstacles, prep.targets).min() >= -1e-12
    np.testing.assert_array_equal(prep.branch, np.full(31, branches.ANY))  # both clear


def test_the_plan_keeps_the_body_clear_and_the_judge_follows_the_near_side():
    plan = flexgps.plan(FAR, seed=0, generations=20, population_size=20)
    assert plan.detour_sides == ((0, "left"),)
    (note,) = plan.notes
    assert note.startswith("the path goes round obstacle 0 (Circle) on its left")
    assert not any("goes round" in w for w in plan.warnings)
    assert flexgps.io.results.result_document(plan, 0.0)["notes"] == [note]  # result.json
    assert plan.summary["max_error_m"] <= 1e-5
    prep = problem.prepare(FAR)
    np.testing.assert_array_equal(plan.desired, prep.targets)
    assert evaluate.arm_clearance(prep, plan.theta).min() >= -1e-6
    # The judge's fine desired path: the samples at their instants, their chords between the
    # samples the detour moved (13..17), so the near side; 0.149 m from the far side's.
    sim = plan.simulation
    motion = coupled.in_motion(plan.t, sim.t)
    fine, ft = np.asarray(sim.desired)[motion], np.asarray(sim.t)[motion]
    assert obs.clearance(FAR.obstacles, fine).min() >= -1e-12
    run = (ft >= plan.t[13]) & (ft <= plan.t[17])
    chords = np.stack([np.interp(ft[run], plan.t, c) for c in plan.desired.T], axis=-1)
    np.testing.assert_allclose(fine[run], chords, rtol=0, atol=1e-12)
    at_15 = np.argmin(np.abs(ft - plan.t[15]))
    assert _radius(fine[at_15]) < np.hypot(*CENTRE) - RADIUS  # on the base's side of it
    far = coupled.fine_desired(FAR.replace(body="report"), plan.t, build_path(FAR)[0].xy, sim.t)
    assert np.linalg.norm(sim.desired - far[0], axis=-1).max() > 0.1
    assert plan.dynamics.min_arm_clearance_m > 0.0  # measured 2.1 mm (seed 0)


def test_both_sides_blocked_is_refused_saying_what_the_other_side_gave():
    """A second circle just inside the near side's point 15 blocks both branches there too."""
    second = obs.Circle(center=(0.61, 0.61), radius=0.03)
    sc = FAR.replace(obstacles=(CIRCLE, second))
    with pytest.raises(ObstacleError) as err:
        problem.prepare(sc)
    msg = str(err.value)
    assert msg.startswith("far-side: no elbow branch keeps the arm clear at path point 15 (t = 1 s")
    assert (
        "the other side was tried, round obstacle 0 (Circle) on the path's left, and path point "
        "15 (t = 1 s) is blocked too (elbow-down: link 2" in msg
    )
    assert "inside obstacle 1 (Circle)); move the path or the obstacle" in msg
    assert err.value.index == 15 and err.value.obstacle_index == 0


def test_an_unreachable_other_side_is_refused_with_the_reason():
    """Line x + y = 1 through a circle 0.5 m out, radius 0.25 m: its near side passes 0.22 m
    from the base, inside the arm's inner reach |L1 − L2| = 0.25 m."""
    c = 0.5 / math.sqrt(2)
    sc = FAR.replace(
        path=PathSpec(kind="line", start=(0.9, 0.1), end=(0.1, 0.9), points=31, duration=2.0,
                      timing="smooth"),
        obstacles=(obs.Circle(center=(c, c), radius=0.25),),
    )
    tried = r"the other side was tried, round obstacle 0 \(Circle\) on the path's left, and failed"
    with pytest.raises(ObstacleError, match=tried + r": path point 15 .* is out of reach"):
        problem.prepare(sc)


def test_no_sides_is_todays_detour_bit_for_bit():
    """tests/test_detour_scenario.py's line through a circle: ``sides=None`` changes nothing;
    the other side is routed clear."""
    line = paths.line((0.8, 0.8), (0.3, 0.3), points=41)
    circle = [obs.Circle(center=(0.55, 0.55), radius=0.1)]
    pushed = obs.clear_path(line, circle).path
    plain = obs.follow_boundaries(pushed, circle)
    again = obs.follow_boundaries(pushed, circle, sides=None)
    np.testing.assert_array_equal(again.path.xy, plain.path.xy)
    assert again.detours == plain.detours
    ((members, first, last, side),) = plain.detours
    other = obs.follow_boundaries(pushed, circle, sides={0: {"left": "right"}.get(side, "left")})
    assert other.detours[0][3] != side and other.chord_clearance.min() >= -1e-12
    sc = Scenario(name="through", path=PathSpec(kind="line", start=(0.8, 0.8), end=(0.3, 0.3),
                  points=41), theta0=(1.0, 1.5), obstacles=tuple(circle))
    np.testing.assert_array_equal(build_path(sc)[0].xy, build_path(sc, sides={})[0].xy)


def test_builtins_that_pass_the_check_are_unchanged():
    """elbow-switch passes the branch check: no side is forced; no-clear-branch's blocked point
    lies in no obstacle's run, so its refusal is the one it was (no clause)."""
    prep = problem.prepare("elbow-switch")
    assert prep.sides == () and prep.warnings == () and prep.notes == ()
    with pytest.raises(ObstacleError) as err:
        problem.prepare("no-clear-branch")
    assert "other side" not in str(err.value)


def test_bad_sides_are_refused():
    line = paths.line((0.8, 0.8), (0.3, 0.3), points=11)
    circle = [obs.Circle(center=(0.55, 0.55), radius=0.1)]
    with pytest.raises(ValueError, match="sides maps an obstacle index"):
        obs.follow_boundaries(line, circle, sides={1: "left"})
    with pytest.raises(ValueError, match="sides maps an obstacle index"):
        obs.follow_boundaries(line, circle, sides={0: "up"})
    with pytest.raises(TypeError, match="sides must be a mapping"):
        obs.follow_boundaries(line, circle, sides=["left"])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        # run_side is the side the detour takes: circles off the line's either side
        for centre, side in (((0.57, 0.53), "right"), ((0.53, 0.57), "left")):
            c = [obs.Circle(center=centre, radius=0.1)]
            assert obs.run_side(c, obs.clear_path(line, c).path.xy) == side
            assert [d[3] for d in obs.follow_boundaries(line, c).detours] == [side]
