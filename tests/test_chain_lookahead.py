"""The look-ahead of the three-link self-motion rule (:mod:`flexgps.planning.chain_lookahead`) and
the built-in ``three-link-bend``, where the arm bends round a circle its straight plan crosses.

The candidates are checked against the chain's own forward kinematics (with end deflections and
slopes), the dynamic programme against brute force over every path of a small grid, and the
built-in against the paper's rule and the coupled judge's fine grid.
"""

from __future__ import annotations

import dataclasses
import itertools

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
    found = la.clear_path(prep, stations, w, grid=grid)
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
