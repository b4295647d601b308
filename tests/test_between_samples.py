"""The branch rule between the samples (issue 13 item 2, :func:`flexgps.planning.branches.
between_clearance`): a thin pole that elbow-down's link 1 sweeps through between two samples of
fast-line, clear of it at every sample. The branches' motion along the time law is checked
against an independent reference: SciPy's not-a-knot spline through the law-of-cosines IK, link
1 sampled densely against the pole's closed form."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.interpolate import CubicSpline

import flexgps
from flexgps.geometry import obstacles as obs
from flexgps.planning import branches, problem

L1, L2 = 0.5, 0.75

#: The pole: on the bisector of elbow-down's link 1 at samples 21 and 22 of fast-line (θ1 −26.0°
#: and −29.2°, measured), 0.35 m from the base; its radius 5 mm leaves link 1 ~4.5 mm clear at
#: both samples, while between them link 1 passes through its centre (and link 2 later, between
#: samples 30 and 31, clear of it by 0.26 mm at sample 31).
K = 21
BISECTOR = math.radians(-27.591)
POLE = obs.Circle(center=(0.35 * math.cos(BISECTOR), 0.35 * math.sin(BISECTOR)), radius=0.005)
SCENE = flexgps.load_scenario("fast-line").replace(
    deflection="rigid", obstacles=(POLE,), body="branch"
)


def _ik(xy, elbow):
    """(n, 2) rad: the rigid two-link IK by the law of cosines, unwrapped (independent)."""
    x, y = np.asarray(xy).T
    c2 = (x * x + y * y - L1 * L1 - L2 * L2) / (2 * L1 * L2)
    s2 = (1.0 if elbow == 0 else -1.0) * np.sqrt(np.clip(1 - c2 * c2, 0.0, None))
    t2 = np.arctan2(s2, c2)
    t1 = np.arctan2(y, x) - np.arctan2(L2 * s2, L1 + L2 * c2)
    return np.unwrap(np.stack([t1, t2], axis=-1), axis=0)


def _link1_to_pole(theta1, samples=2001) -> np.ndarray:
    """(...,) m: link 1 (base → elbow, sampled densely) to the pole, closed form (|p − c| − r)."""
    s = np.linspace(0.0, L1, samples)
    pts = s[:, None] * np.stack([np.cos(theta1), np.sin(theta1)], axis=-1)[..., None, :]
    return np.min(np.hypot(*(pts - np.asarray(POLE.center)).T), axis=0).T - POLE.radius


@pytest.fixture(scope="module")
def prep():
    return problem.prepare(SCENE)


def test_link_1_sweeps_the_pole_between_two_samples_clear_of_it(prep):
    at = branches.branch_clearance(prep)  # (n, 2, M, 2)
    assert at.min() > 0.0  # every sample clear, both branches (measured: 0.26 mm, link 2)
    assert at[:, :, :, 0].min() > 0.004  # link 1 by 4.5 mm
    between = branches.between_clearance(prep)  # (n − 1, 2, M, 2)
    assert between.shape == (prep.t.shape[0] - 1, 2, 1, 2)
    down = between[:, 0, 0, 0]  # elbow-down, link 1
    assert down[K] < -0.004 and np.all(np.delete(down, K) > 0.0)
    assert between[30, 0, 0, 1] < -0.004  # its link 2 sweeps it later, too (measured −4.9 mm)
    assert between[:, 1].min() > 0.1  # elbow-up is far from it
    # Independently: SciPy's not-a-knot spline through the IK, 2001 instants in the interval.
    theta = _ik(prep.targets, 0)
    law = CubicSpline(prep.t, theta, bc_type="not-a-knot")
    dense = np.linspace(prep.t[K], prep.t[K + 1], 2001)[1:-1]
    true = _link1_to_pole(law(dense)[:, 0]).min()
    assert true < -0.004
    # flexgps measures at instants no point moves more than SWEEP_STEP apart, so it finds the
    # crossing no shallower than the true depth less that step (measured: 4.84 against 5.00 mm).
    assert true - 1e-9 <= down[K] <= true + branches.SWEEP_STEP


def test_the_rule_takes_the_branch_that_is_clear_between_the_samples_too(prep):
    at = branches.branch_clearance(prep)
    n = prep.t.shape[0]
    np.testing.assert_array_equal(branches.required_branches(at, n), np.full(n, branches.ANY))
    between = branches.between_clearance(prep)
    np.testing.assert_array_equal(branches.required_branches(at, n, between), np.ones(n))
    np.testing.assert_array_equal(prep.branch, np.ones(n))  # prepare uses it: elbow-up


def test_the_plan_takes_elbow_up_and_its_arm_misses_the_pole_on_the_fine_grid():
    plan = flexgps.plan(SCENE, seed=0, generations=30, population_size=30)
    assert np.all(np.sin(plan.theta[:, 1]) < 0)  # elbow-up at every sample
    assert plan.dynamics.clearance.contacts == ()
    assert min(plan.dynamics.clearance.body_m) > 0.1
    # The paper's rule keeps elbow-down (fast-line's branch), and link 1 hits the pole in the
    # interval the between-samples measure named.
    report = flexgps.plan(SCENE.replace(body="report"), seed=0, generations=30,
                          population_size=30)
    assert np.all(np.sin(report.theta[:, 1]) > 0)
    hits = [c for c in report.dynamics.clearance.contacts if c.part == "link 1"]
    assert hits and all(plan.t[K] <= c.deepest_t_s <= plan.t[K + 1] for c in hits)
