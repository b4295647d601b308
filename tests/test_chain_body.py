"""The chain's body rule ``Scenario.body = "self-motion"`` (issue 13 item 2,
:mod:`flexgps.planning.chain_body`).

The constraint's violation is checked against an independent reference (numpy forward
kinematics, a closed-form segment–circle distance, densely sampled segments for a triangle);
the planner is run on ``three-link-obstacle-1`` at 21 points, where the paper's rule leaves link
3 inside the circle at t = 5 s and the self-motion does not; and a reach argument shows why the
tip there cannot be exactly on the path with the body clear.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import flexgps
from flexgps.geometry import obstacles as obs
from flexgps.geometry._traced import obstacle_arrays
from flexgps.planning import chain_body, chain_problem
from flexgps.planning.builtins import THREE_LINK
from flexgps.planning.scenarios import ScenarioError

LENGTHS = np.asarray(THREE_LINK.lengths, float)
CIRCLE = obs.Circle(center=(0.3, 0.2), radius=0.12, margin=0.01)
TRIANGLE = obs.Triangle(vertices=((0.55, -0.2), (0.8, -0.1), (0.6, 0.15)), approximation="polygon")


def _joints(theta):
    """Base, joints and tip of the rigid chain, (..., n + 1, 2), by cumulative angles."""
    phi = np.cumsum(theta, axis=-1)
    steps = LENGTHS[:, None] * np.stack([np.cos(phi), np.sin(phi)], axis=-1)  # (..., n, 2)
    zero = np.zeros(theta.shape[:-1] + (1, 2))
    return np.concatenate([zero, np.cumsum(steps, axis=-2)], axis=-2)


def _segment_circle(a, b, center, radius):
    """Closed form: |c − q| − R with q the point of [a, b] nearest c."""
    d, c = b - a, np.asarray(center)
    s = np.clip(np.sum((c - a) * d, axis=-1) / np.sum(d * d, axis=-1), 0.0, 1.0)
    q = a + s[..., None] * d
    return np.linalg.norm(c - q, axis=-1) - radius


def _point_triangle(p, vertices):
    """Signed distance of points (..., 2) to a triangle, by its edges (negative inside)."""
    v = np.asarray(vertices)
    dists, inside = [], np.ones(p.shape[:-1], bool)
    def cross(u, w):
        return u[..., 0] * w[..., 1] - u[..., 1] * w[..., 0]

    area = cross(v[1] - v[0], v[2] - v[0])
    for i in range(3):
        a, e = v[i], v[(i + 1) % 3] - v[i]
        u = np.clip(np.sum((p - a) * e, axis=-1) / np.dot(e, e), 0.0, 1.0)
        dists.append(np.linalg.norm(p - a - u[..., None] * e, axis=-1))
        inside &= np.sign(cross(e, p - a)) == np.sign(area)
    d = np.min(dists, axis=0)
    return np.where(inside, -d, d)


def _reference_violation(theta, samples=20_001):
    """Σ over links and obstacles of max(0, −sd − 1 µm). The circle's segment distance is a
    closed form; the triangle's is sampled at ``samples`` points per link: signed distance is
    1-Lipschitz, so that overestimates it by at most L/(2·(samples − 1)) = 1.9e-5 m."""
    j = _joints(theta)
    total = np.zeros(theta.shape[:-1])
    s = np.linspace(0.0, 1.0, samples)
    for k in range(LENGTHS.size):
        a, b = j[..., k, :], j[..., k + 1, :]
        sd_c = _segment_circle(a, b, CIRCLE.center, CIRCLE.radius + CIRCLE.margin)
        pts = a[..., None, :] + s[:, None] * (b - a)[..., None, :]
        sd_t = np.min(_point_triangle(pts, TRIANGLE.vertices), axis=-1)
        for sd in (sd_c, sd_t):
            total += np.maximum(-sd - chain_body.CLEAR_TOLERANCE, 0.0)
    return total


def test_violation_and_penalty_equal_an_independent_reference():
    rng = np.random.default_rng(3)
    theta = rng.uniform(-math.pi, math.pi, (300, 3))
    with jax.enable_x64(True):
        body = chain_body.ChainBody(
            obstacles=obstacle_arrays((CIRCLE, TRIANGLE), jnp.float64),
            stations=jnp.asarray(np.linspace(0, 1, 9)[None, :] * LENGTHS[:, None]),
            w=jnp.zeros((1, 3, 9)), radii=jnp.zeros(3))
        zeros = jnp.zeros(3)
        got = np.asarray(chain_body.violation(jnp.asarray(theta), jnp.asarray(LENGTHS), body,
                                              jnp.zeros((3, 9)), zeros))
        pen = np.asarray(chain_body.penalty(jnp.asarray(theta), jnp.asarray(LENGTHS), body,
                                            jnp.zeros((3, 9)), zeros))
    ref = _reference_violation(theta)
    inside = ref > 1e-4
    assert inside.sum() > 50 and (~inside).sum() > 50  # both kinds of configuration drawn
    # Three links × the sampled triangle's 1.9e-5 m each; the circle's closed form is exact.
    np.testing.assert_allclose(got, ref, atol=3 * 1.9e-5 + 1e-12)
    assert np.all(pen[got == 0.0] == 0.0)  # clear: no penalty at all
    np.testing.assert_allclose(pen[got > 0], chain_body.BODY_PENALTY
                               + chain_body.BODY_SLOPE * got[got > 0], rtol=1e-12)


@pytest.fixture(scope="module")
def obstacle_plans():
    """three-link-obstacle-1 at 21 points (t = 5 s, the circle's far-side point (0.5, 0.5), is
    point 10) under the paper's rule and the self-motion rule."""
    base = flexgps.load_scenario("three-link-obstacle-1")
    base = base.replace(path=dataclasses.replace(base.path, points=21))
    return {body: flexgps.plan(base.replace(body=body), seed=0) for body in ("report",
                                                                            "self-motion")}


def test_the_self_motion_keeps_every_link_clear_where_the_paper_rule_does_not(obstacle_plans):
    report, bent = obstacle_plans["report"], obstacle_plans["self-motion"]
    assert report.clearance.collisions.tolist() == [10]  # link 3 ~0.5 mm inside at t = 5 s
    assert report.clearance.arm[10] < -1e-4
    assert bent.clearance.collisions.size == 0
    assert np.min(bent.clearance.arm) >= -1e-6  # evaluate.ARM_TOL, 41 stations per link
    assert not any("enter an obstacle at" in w for w in bent.warnings)
    # It pays at t = 5 s only (next test: exact tracking there is impossible with a clear body).
    others = np.delete(bent.error, 10)
    assert np.max(others) < 1.25e-4  # the plans' warning threshold for this chain
    assert 1e-5 < bent.error[10] < 1e-3
    assert any("tracking error exceeds" in w for w in bent.warnings)  # and it says so


def test_no_configuration_reaching_the_far_side_point_keeps_link_3_clear():
    """At the tip target (0.5, 0.5), on the circle (0.5, 0.4) r 0.1, link 3 (0.75 m) ends on the
    boundary; joint 3 must be within the first two links' reach (0.5 m) of the base. Sampling
    every direction of link 3, each reachable one cuts the circle (closed form): so the
    self-motion plan's error there (previous test) is the price of a clear body, not a miss."""
    tip, center, radius = np.array([0.5, 0.5]), np.array([0.5, 0.4]), 0.1
    phi = np.linspace(-math.pi, math.pi, 100_001)
    j3 = tip - 0.75 * np.stack([np.cos(phi), np.sin(phi)], axis=-1)
    reachable = np.linalg.norm(j3, axis=-1) <= 0.5
    assert reachable.sum() > 1000
    sd = _segment_circle(j3[reachable], np.broadcast_to(tip, j3[reachable].shape), center,
                         radius)
    assert np.max(sd) < -1e-4  # every reachable link 3 is over 0.1 mm inside


def test_the_rule_is_compiled_only_when_asked_for():
    s = flexgps.load_scenario("three-link-obstacle-1")
    assert chain_problem.chain_problem_arrays(chain_problem.prepare_chain(s)).body is None
    bent = chain_problem.chain_problem_arrays(
        chain_problem.prepare_chain(s.replace(body="self-motion")))
    assert len(bent.body.obstacles) == 1 and bent.body.w.shape == (51, 3, 9)
    free = s.replace(body="self-motion", obstacles=())
    assert chain_problem.chain_problem_arrays(chain_problem.prepare_chain(free)).body is None


def test_the_rule_names_the_arm_it_is_for(tmp_path):
    with pytest.raises(ValueError, match="two-link arm has no self-motion: use 'branch'"):
        flexgps.load_scenario("paper-obstacle-1").replace(body="self-motion")
    with pytest.raises(ValueError, match="use 'self-motion'"):
        flexgps.load_scenario("three-link-obstacle-1").replace(body="branch")
    text = (Path(__file__).parents[1] / "docs/scenarios/three-link-fast-line.toml").read_text(
        encoding="utf-8")
    path = tmp_path / "case.toml"
    path.write_text(text + '\n[avoidance]\nbody = "self-motion"\n', encoding="utf-8")
    with pytest.raises(ScenarioError, match="with deflection = 'coupled' is not available"):
        flexgps.load_scenario(path)  # that file plans under the coupled model
    text = text.replace('deflection = "coupled"', 'deflection = "rigid"')
    path.write_text(text + '\n[avoidance]\nbody = "self-motion"\n', encoding="utf-8")
    assert flexgps.load_scenario(path).body == "self-motion"
    path.write_text(text + '\n[avoidance]\nbody = "bend"\n', encoding="utf-8")
    with pytest.raises(ScenarioError, match=r"\[avoidance\] body must be one of"):
        flexgps.load_scenario(path)


def test_traced_obstacles_give_the_constant_obstacles_distances():
    """geometry._traced (obstacles as jit inputs) against geometry.body_clearances (constants)."""
    from flexgps.geometry import body_clearances
    from flexgps.geometry._traced import traced_body_clearances

    scene = (CIRCLE, TRIANGLE, obs.Polygon(((0.3, 0.3), (0.4, 0.2), (0.45, 0.4), (0.32, 0.42)),
                                            margin=0.005))
    rng = np.random.default_rng(11)
    parts = (rng.uniform(-0.2, 0.9, (200, 2, 2)), rng.uniform(-0.2, 0.9, (200, 6, 2)))
    ref = body_clearances(scene, parts, radius=(0.0, 0.02))
    with jax.enable_x64(True):
        got = jax.jit(traced_body_clearances)(obstacle_arrays(scene, jnp.float64),
                                              tuple(jnp.asarray(p) for p in parts),
                                              jnp.asarray([0.0, 0.02]))
    assert np.min(ref) < 0 < np.max(ref)
    np.testing.assert_allclose(np.asarray(got), ref, rtol=0, atol=1e-15)
