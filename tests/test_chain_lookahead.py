"""The look-ahead of the three-link self-motion rule (:mod:`flexgps.planning.chain_lookahead`) and
the built-in ``three-link-bend``, where the arm bends round a circle its straight plan crosses.

The candidates are checked against the chain's own forward kinematics (with end deflections and
slopes), the dynamic programme against brute force over every path of a small grid, and the
built-in against the paper's rule and the coupled judge's fine grid.
"""

from __future__ import annotations

import dataclasses
import itertools
import time

import jax
import numpy as np
import pytest

import flexgps
from flexgps.geometry import obstacles as obs
from flexgps.physics import chain_kinematics as ck
from flexgps.planning import chain_body, chain_problem
from flexgps.planning import chain_lookahead as la


def test_every_candidate_puts_the_tip_exactly_on_its_target_with_deflections():
    rng = np.random.default_rng(5)
    targets = rng.uniform(-0.6, 0.9, (7, 2))
    lengths = np.array([0.25, 0.25, 0.75])
    w = np.zeros((7, 3))
    w[:, 2] = rng.uniform(-0.03, 0.03, 7)  # a flexible last link's end deflection, m
    s = np.zeros((7, 3))
    s[:, 2] = rng.uniform(-0.06, 0.06, 7)  # its end slope, rad: turns nothing after it
    w[:, 1], s[:, 1] = 0.01, 0.02  # a deflected middle link too
    cand = la.candidates(targets, lengths, w, s, grid=90)
    ok = np.isfinite(cand).all(axis=-1)
    assert ok.sum() > 200
    with jax.enable_x64(True):
        tip = np.asarray(ck.tip_position(np.nan_to_num(cand), lengths, w[:, None], s[:, None]))
    np.testing.assert_allclose(tip[ok], np.broadcast_to(targets[:, None], tip.shape)[ok],
                               atol=1e-12)
    # Per θ1, the two elbow signs are two different configurations of links 2–3.
    assert np.all(np.abs(cand[:, :90, 2] - cand[:, 90:, 2])[ok[:, :90] & ok[:, 90:]] > 0)


def _small_prep():
    s = flexgps.load_scenario("three-link-line").replace(
        obstacles=(obs.Circle(center=(0.36, -0.2), radius=0.05),), body="self-motion",
        deflection="rigid")
    return chain_problem.prepare_chain(
        s.replace(path=dataclasses.replace(s.path, points=4, duration=1.0)))


def test_the_dynamic_programme_equals_brute_force_over_every_path():
    prep, grid = _small_prep(), 12
    stations, w = chain_body.station_deflection(prep)
    # The recursion alone (no between-sample rounds): on this coarse grid its steps of ~1 rad
    # sweep links through the circle between samples, which the rounds then forbid (below).
    found = _first_path(prep, stations, w, grid)
    assert found.unclear >= 1
    cand = la.candidates(prep.targets, prep.scenario.arm.lengths, prep.end_w, prep.end_slope,
                         grid)
    v = la._violation(prep, cand, stations, w)
    keep = [np.flatnonzero(np.isfinite(v[k])) for k in range(4)]
    theta0 = np.asarray(prep.scenario.theta0)
    best = np.inf
    for path in itertools.product(*keep):  # every path through the reachable candidates
        th = cand[np.arange(4), list(path)]
        steps = np.diff(np.concatenate([theta0[None], th]), axis=0)
        steps = (steps + np.pi) % (2 * np.pi) - np.pi
        cost = np.sum(steps**2) + la.DEPTH_COST * np.sum(v[np.arange(4), list(path)])
        best = min(best, cost)
    got = np.sum(found.dj) + la.DEPTH_COST * np.sum(found.violation)
    assert got == pytest.approx(best, rel=1e-12, abs=1e-12)


@pytest.fixture(scope="module")
def bend_plans():
    s = flexgps.load_scenario("three-link-bend")
    return {body: flexgps.plan(s.replace(body=body), seed=0) for body in ("report",
                                                                            "self-motion")}


def test_three_link_bend_goes_round_the_circle_its_straight_plan_crosses(bend_plans):
    straight, bent = bend_plans["report"], bend_plans["self-motion"]
    assert straight.clearance.collisions.size >= 10  # measured: 13 samples, ~47 mm deep
    assert np.min(straight.clearance.arm) < -0.03
    assert bent.clearance.collisions.size == 0 and np.min(bent.clearance.arm) > 1e-3
    assert np.max(bent.error) < 1e-5
    fine = bent.dynamics.clearance
    assert fine.contacts == () and min(fine.body_m) > 1e-3  # the fine grid: clear too
    assert bent.dynamics.max_error_m < 1e-3  # 20 s: the rigid plan holds under the coupled model
    assert bent.warnings == ()  # a good plan says nothing
    assert bent.summary["collision_count"] == 0 and straight.summary["collision_count"] > 0
    assert bent.summary["fine_body_clearance_m"] == min(fine.body_m)
    # It bends: the middle joint goes another way than the straight plan's.
    assert np.max(np.abs(bent.theta - straight.theta)) > 0.3


def test_self_motion_with_the_coupled_planner_is_refused_in_one_line():
    with pytest.raises(ValueError, match="the coupled inversion moves the self-motion"):
        flexgps.load_scenario("three-link-bend").replace(deflection="coupled")


def test_the_configuration_figure_draws_a_chain_and_marks_its_contacts(bend_plans):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    for body, marked in (("report", True), ("self-motion", False)):
        ax = flexgps.plotting.plot_configuration(bend_plans[body], instants=4)
        assert len([a for a in ax.lines if a.get_gid() == "arm"]) == 4  # the chain's drawing
        contact = [a for a in ax.lines if a.get_gid() == "contact"]
        assert bool(contact) == marked
        if marked:  # at the deepest contact's point
            deepest = max(bend_plans[body].dynamics.clearance.contacts, key=lambda c: c.depth_m)
            assert any(np.allclose(xy, deepest.deepest_xy_m) for xy in contact[0].get_xydata())
        plt.close(ax.figure)


# --- Between the samples (issue 13 item 2): the chosen transitions are checked and cleared. ---


def _rigid_links(theta, lengths):
    """(..., 4, 2) joints and tip of a rigid chain, plain numpy (θj relative to link j−1)."""
    phi = np.cumsum(theta, axis=-1)
    steps = lengths[:, None] * np.stack([np.cos(phi), np.sin(phi)], axis=-1)
    return np.concatenate([np.zeros(steps.shape[:-2] + (1, 2)), np.cumsum(steps, axis=-2)], -2)


def _circle_depth(joints, center, radius):
    """(...) m, the deepest any link (segment joints[j] → joints[j+1]) goes inside the circle
    (≤ 0: clear), by the closed-form point–segment distance."""
    a, b = joints[..., :-1, :], joints[..., 1:, :]
    ab, ac = b - a, np.asarray(center) - a
    t = np.clip(np.sum(ac * ab, -1) / np.sum(ab * ab, -1), 0.0, 1.0)
    d = np.linalg.norm(a + t[..., None] * ab - np.asarray(center), axis=-1)
    return np.max(radius - d, axis=-1)


def _dense_depth(theta, lengths, center, radius, sub=200):
    """(N − 1,) m, each transition's deepest point at ``sub`` steps of its joint-space line."""
    d = np.diff(theta, axis=0)
    s = np.arange(sub + 1)[:, None, None] / sub
    th = theta[None, :-1] + s * d[None]  # (sub + 1, N − 1, 3)
    return np.max(_circle_depth(_rigid_links(th, lengths), center, radius), axis=0)


#: A circle under three-link-bend's middle links where its look-ahead's first path sweeps the
#: joint of links 2 and 3 through it between two samples that are both clear (measured: 1.55 mm
#: deep at t = 9.6–10 s, the samples 0.29 mm clear).
SWEPT = obs.Circle(center=(0.355, -0.193), radius=0.06)


@pytest.fixture(scope="module")
def swept():
    prep = chain_problem.prepare_chain(
        flexgps.load_scenario("three-link-bend").replace(obstacles=(SWEPT,)))
    stations, w = chain_body.station_deflection(prep)
    assert np.all(prep.end_w == 0.0) and np.all(w == 0.0)  # rigid: the numpy check is exact
    before = _first_path(prep, stations, w)
    return prep, before, la.clear_path(prep, stations, w)


def _first_path(prep, stations, w, grid=la.GRID):
    """The look-ahead without the between-sample rounds: today's path."""
    saved = la.MAX_ROUNDS
    la.MAX_ROUNDS = 1
    try:
        return la.clear_path(prep, stations, w, grid)
    finally:
        la.MAX_ROUNDS = saved


def test_a_link_swept_through_an_obstacle_between_clear_samples_is_found_and_cleared(swept):
    prep, before, after = swept
    lengths, c, r = np.asarray(prep.scenario.arm.lengths), SWEPT.center, SWEPT.radius
    # Today's path: every sample clear, one transition inside, by plain numpy.
    at_samples = _circle_depth(_rigid_links(before.theta, lengths), c, r)
    assert np.max(at_samples) < 0.0
    deep = _dense_depth(before.theta, lengths, c, r)
    assert np.max(deep) > 1e-3  # measured 1.55 mm, links 2 and 3 at their joint
    assert before.unclear == int(np.sum(before.between > 0)) >= 1  # and it says so
    assert set(np.flatnonzero(deep > 1e-6)) == set(np.flatnonzero(before.between > 0))
    # The look-ahead: clear at the samples, at its check points and on a dense numpy grid.
    assert after.unclear == 0 and np.all(after.between == 0.0) and after.rounds >= 2
    assert np.max(_circle_depth(_rigid_links(after.theta, lengths), c, r)) < 0.0
    assert np.max(_dense_depth(after.theta, lengths, c, r)) < -1e-3  # measured −1.58 mm
    tip = _rigid_links(after.theta, lengths)[:, -1]
    np.testing.assert_allclose(tip, prep.targets, atol=1e-12)  # it still tracks exactly
    # It pays for it in joint steps only, a little (measured +0.0037 rad²).
    assert np.sum(before.dj) < np.sum(after.dj) < np.sum(before.dj) + 0.05


def _brute(here, first, depth, allowed):
    """(path, cost) of the least cost over every path (allowed[k]: (C_{k−1}, C_k) bools)."""
    total = first
    for k in range(1, len(here)):
        d = here[k][None, :, :] - here[k - 1][:, None, :]
        step = np.sum(((d + np.pi) % (2 * np.pi) - np.pi) ** 2, axis=-1)
        step = np.where(allowed[k], step + la.DEPTH_COST * depth[k][None, :], np.inf)
        total = total[..., None] + step.reshape((1,) * (k - 1) + step.shape)
    return np.unravel_index(np.argmin(total), total.shape), np.min(total)


def test_viterbi_with_forbidden_transitions_equals_brute_force_over_every_path():
    rng = np.random.default_rng(3)
    sizes = (4, 5, 3, 6, 4)
    here = [rng.uniform(-np.pi, np.pi, (c, 3)) for c in sizes]
    depth = [np.where(rng.uniform(size=c) < 0.7, 0.0, rng.uniform(0, 1e-4, c)) for c in sizes]
    first = np.sum(here[0] ** 2, axis=-1) + la.DEPTH_COST * depth[0]
    free = [None] + [np.ones((sizes[k - 1], sizes[k]), bool) for k in range(1, 5)]
    pick, memo = la.viterbi(here, first, depth)
    assert tuple(pick) == _brute(here, first, depth, free)[0] and memo[2] == set()
    allowed = [None] + [rng.uniform(size=a.shape) < 0.6 for a in free[1:]]
    allowed[3][:] = False  # none left into sample 3: that stretch keeps every transition
    forbidden = {k: np.nonzero(~allowed[k]) for k in range(1, 5)}
    want, cost = _brute(here, first, depth, allowed[:3] + free[3:4] + allowed[4:])
    assert np.isfinite(cost) and want != tuple(pick)
    fresh, out = la.viterbi(here, first, depth, forbidden)
    assert tuple(fresh) == want and out[2] == {3}
    again, out = la.viterbi(here, first, depth, forbidden, memo, start=1)  # from the memo
    assert tuple(again) == want and out[2] == {3}
    # One more pair forbidden into sample 2: restarting there equals the run from scratch.
    allowed[2][want[1], want[2]] = False
    forbidden[2] = np.nonzero(~allowed[2])
    later, _ = la.viterbi(here, first, depth, forbidden, out, start=2)
    assert tuple(later) == tuple(la.viterbi(here, first, depth, forbidden)[0])
    assert tuple(later) == _brute(here, first, depth, allowed[:3] + free[3:4] + allowed[4:])[0]


def test_the_cleared_look_ahead_is_the_least_cost_path_whose_transitions_are_clear(monkeypatch):
    """The whole loop (lazy checks, screened neighbours, restarts) against brute force over
    every path of a coarse grid on which the first path's transitions sweep through."""
    monkeypatch.setattr(la, "CHECK_STEP", 0.02)  # coarse check points: every pair checked fast
    s = flexgps.load_scenario("three-link-bend").replace(
        obstacles=(obs.Circle(center=(0.2, -0.2), radius=0.04),))
    prep = chain_problem.prepare_chain(s.replace(path=dataclasses.replace(s.path, points=4)))
    stations, w = chain_body.station_deflection(prep)
    grid = 12
    found, before = la.clear_path(prep, stations, w, grid), _first_path(prep, stations, w, grid)
    assert before.unclear >= 1 and found.unclear == 0 and 2 < found.rounds < la.MAX_ROUNDS
    cand = la.candidates(prep.targets, s.arm.lengths, prep.end_w, prep.end_slope, grid)
    v = la._violation(prep, cand, stations, w)
    keep = [np.flatnonzero(np.isfinite(v[k])) for k in range(4)]
    here, depth = [cand[k, keep[k]] for k in range(4)], [v[k, keep[k]] for k in range(4)]
    first = np.sum(la._wrap(here[0] - np.asarray(s.theta0)) ** 2, -1) + la.DEPTH_COST * depth[0]
    allowed = [None]
    for k in range(1, 4):  # every pair's depth at its check points
        i, j = np.meshgrid(np.arange(len(here[k - 1])), np.arange(len(here[k])), indexing="ij")
        u = la.between(prep, stations, w, np.full(i.size, k - 1), here[k - 1][i.ravel()],
                       here[k][j.ravel()]).reshape(i.shape)
        clear_ends = (depth[k - 1][:, None] == 0.0) & (depth[k][None, :] == 0.0)
        allowed.append(~clear_ends | (u == 0.0))
    _, best = _brute(here, first, depth, allowed)
    got = np.sum(found.dj) + la.DEPTH_COST * np.sum(found.violation)
    assert got == pytest.approx(best, rel=1e-12, abs=1e-12)
    assert got > np.sum(before.dj) + la.DEPTH_COST * np.sum(before.violation)


def test_where_the_rounds_run_out_the_stretch_keeps_todays_path_and_says_so(swept, monkeypatch):
    prep, before, _ = swept
    stations, w = chain_body.station_deflection(prep)
    monkeypatch.setattr(la, "MAX_ROUNDS", 1)
    assert la.clear_path(prep, stations, w).unclear == before.unclear  # no round: today's
    monkeypatch.setattr(la, "MAX_ROUNDS", 2)
    monkeypatch.setattr(la, "SCREEN", 0)  # one pair forbidden a round: not enough here
    out = la.clear_path(prep, stations, w)
    assert out.unclear >= 1 and out.rounds == 3  # two rounds and the stretch's re-run
    np.testing.assert_array_equal(out.theta, before.theta)  # today's path, flagged
    np.testing.assert_array_equal(out.between, before.between)


def test_three_link_bend_is_clear_between_its_samples_at_a_small_cost():
    """Its first path is clear between the samples: the result is today's, bitwise, and the
    check costs a few per cent of the look-ahead (measured 25–40 ms of 0.9–1.4 s, warm)."""
    prep = chain_problem.prepare_chain(flexgps.load_scenario("three-link-bend"))
    stations, w = chain_body.station_deflection(prep)
    la.clear_path(prep, stations, w)  # warm
    t = time.perf_counter()
    found = la.clear_path(prep, stations, w)
    whole = time.perf_counter() - t
    assert found.rounds == 1 and found.unclear == 0 and np.all(found.between == 0.0)
    k = np.arange(found.theta.shape[0] - 1)
    t = time.perf_counter()
    la.between(prep, stations, w, k, found.theta[:-1], found.theta[1:])
    check = time.perf_counter() - t
    print(f"clear_path {whole:.3f} s, of which the between-sample check {check:.3f} s")
    assert check < 0.25 * whole
    assert np.sum(found.dj) == pytest.approx(0.1980, abs=5e-4)  # the look-ahead's own ΣDj
