"""Issue 13's "done when": no built-in plan touches an obstacle on the coupled judge's fine grid.

Every built-in with obstacles is one of: tested clear on the fine grid (here, and elbow-switch in
tests/test_branches.py, three-link-bend in tests/test_chain_lookahead.py), refused with the
point and the obstacle (no-clear-branch, tests/test_branches.py), or one of the paper's
reproductions (:data:`flexgps.planning.builtins.PAPER_REPRODUCTIONS`), whose free-vibration plans
the judge finds in the obstacles and which say so (tests/test_body_geometry.py's paper-obstacle-2,
and below). A contact is a touch of the obstacle itself; a clearance between −margin and 0 is
the safety margin used up (:func:`flexgps.planning.evaluate.obstacle_margins`).
"""

import numpy as np
import pytest

import flexgps
from flexgps.geometry import obstacles as obs
from flexgps.planning import builtins, coupled, evaluate

#: Built-ins with obstacles whose plans are tested clear on the fine grid, and where.
CLEAR = {
    "paper-obstacle-1-coupled": "here",
    "paper-obstacle-2-coupled": "here",
    "fast-obstacle": "here",
    "elbow-switch": "tests/test_branches.py",
    "three-link-bend": "tests/test_chain_lookahead.py",
}
REFUSED = {"no-clear-branch": "tests/test_branches.py"}


def test_every_builtin_with_obstacles_is_tested_clear_refused_or_a_paper_reproduction():
    with_obstacles = {n for n in builtins.builtin_names() if builtins.BUILTIN[n].obstacles}
    assert with_obstacles == set(CLEAR) | set(REFUSED) | set(builtins.PAPER_REPRODUCTIONS)
    for name in builtins.PAPER_REPRODUCTIONS:  # the paper's model, margin and push-out
        sc = builtins.BUILTIN[name]
        assert sc.deflection == "free" and sc.detour is False, name
        assert all(ob.margin == 0.0 for ob in sc.obstacles), name
    for name in CLEAR:
        assert name not in builtins.PAPER_REPRODUCTIONS


@pytest.fixture(scope="module")
def fast_obstacle():
    """fast-obstacle (5 mm margin) and the same plan with the paper's margin of 0 (seed 0)."""
    sc = flexgps.load_scenario("fast-obstacle")
    (circle,) = sc.obstacles
    bare = sc.replace(obstacles=(obs.Circle(circle.center, circle.radius),))
    with pytest.warns(flexgps.PlanWarning):  # both trade sampled error at the corners
        plans = {"margin": flexgps.plan(sc, seed=0), "bare": flexgps.plan(bare, seed=0)}
    return plans


def _tip_to_circles(plan) -> np.ndarray:
    """(T,) m: the simulated tip's least distance to the circles themselves on the fine grid
    (numpy, closed form; a scenario's other shapes are left out)."""
    sim = flexgps.simulate(plan)
    d = [np.hypot(*(sim.tip - np.asarray(c.center)).T) - c.radius
         for c in plan.scenario.obstacles if isinstance(c, obs.Circle)]
    return np.min(d, axis=0)


def test_fast_obstacle_keeps_the_arm_off_its_circle_on_the_fine_grid(fast_obstacle):
    """Measured (seed 0, float64): the coupled plan's tip and link 2 come 2.26 mm into the 5 mm
    margin at the push-out's corners and stay 2.74 mm clear of the circle."""
    plan = fast_obstacle["margin"]
    margin = plan.scenario.obstacles[0].margin
    fine = plan.dynamics.clearance
    assert fine.contacts == () and plan.summary["collision_count"] == 0
    assert plan.clearance.collisions.size == 0
    assert not any("obstacle" in w for w in plan.warnings)  # only the corners' sampled error
    assert -margin < min(fine.body_m) <= min(fine.tip_m) + 1e-12
    # Independently of the judge's geometry: the simulated tip against the circle, closed form.
    physical = _tip_to_circles(plan)
    assert physical.min() > 1e-3
    assert min(fine.tip_m) == pytest.approx(physical.min() - margin, abs=1e-12)


def test_with_the_papers_margin_of_zero_fast_obstacle_touches_its_circle(fast_obstacle):
    """The before: the path on the circle itself, the coupled motion 1.6 mm into it."""
    plan = fast_obstacle["bare"]
    fine = plan.dynamics.clearance
    assert fine.contacts and min(fine.tip_m) < -1e-3
    assert _tip_to_circles(plan).min() == pytest.approx(min(fine.tip_m), abs=1e-12)
    (line,) = [w for w in plan.warnings if "the arm enters an obstacle" in w]
    assert line.startswith("under the coupled model the arm enters an obstacle")


def test_a_coupled_plan_is_judged_at_its_samples_as_it_bends(fast_obstacle):
    """Its joints are off the rigid IK on purpose: the samples' body is the simulation's (the
    rigid reading of the same joints put link 2 8.96 mm into the circle's margin band)."""
    plan = fast_obstacle["margin"]
    sim = flexgps.simulate(plan)
    body = coupled.body_clearance(plan.scenario, sim)[0][:, :, 1:]  # (T, M, links)
    at = np.array([int(np.argmin(np.abs(sim.t - t))) for t in plan.t])
    np.testing.assert_allclose(plan.clearance.body, body[at], atol=1e-12)


@pytest.fixture(scope="module")
def coupled_paper():
    """The paper's obstacle cases planned under the coupled model (seed 0)."""
    names = [n for n in builtins.BUILTIN if n.endswith("-coupled")]
    # case 2's goal lies in the triangle's margin: said once as the path is built, once per plan
    with pytest.warns(obs.EndpointInsideWarning), pytest.warns(flexgps.PlanWarning):
        return {n: flexgps.plan(n, seed=0) for n in names}


def test_the_papers_obstacle_cases_planned_under_the_coupled_model_touch_nothing(coupled_paper):
    """The same arm, path, obstacles, weights, GA and 10 s as paper-obstacle-1/-2, whose plans
    (the paper's free-vibration model) the judge finds 42–100 mm inside the obstacles: with the
    coupled model, a rest-to-rest timing and a 5 mm margin no part of the arm touches any obstacle
    on the fine grid. Measured (seed 0, float64): the coupled error 2.0 and 4.9 mm; case 1's tip
    and link 2 come 0.61 and 0.78 mm into the margin, case 2's tip ends on the triangle's vertex
    (5.0 mm into the margin, 0.4 nm outside the triangle itself)."""
    assert set(coupled_paper) == {"paper-obstacle-1-coupled", "paper-obstacle-2-coupled"}
    for name, plan in coupled_paper.items():
        sc, fine = plan.scenario, plan.dynamics.clearance
        margin = builtins.COUPLED_PAPER_MARGIN
        assert sc.deflection == "coupled" and sc.path.timing == "smooth", name
        assert all(ob.margin == margin for ob in sc.obstacles), name
        assert fine.contacts == () and plan.summary["collision_count"] == 0, name
        assert plan.clearance.collisions.size == 0, name
        # every part in the margin at most, never in an obstacle (a contact is > 1 µm past it)
        assert min(fine.body_m) >= -margin - 1e-6 and min(fine.tip_m) >= -margin - 1e-6, name
        # the coupled error is what the margin is for: it uses less than the margin
        assert plan.summary["coupled_max_error_m"] < margin, name
        # independently of the judge's geometry: the simulated tip against the circle
        assert _tip_to_circles(plan).min() > 1e-4, name
    one, two = coupled_paper["paper-obstacle-1-coupled"], coupled_paper["paper-obstacle-2-coupled"]
    assert one.warnings == ()  # a good plan: on the path, nothing touched, no ringing
    assert any("the path goal lies inside obstacle 1" in w for w in two.warnings)
    assert not any("enters an obstacle" in w for w in two.warnings)


def test_contacts_are_touches_of_the_obstacle_itself_not_of_its_margin():
    t = np.arange(5.0)
    sd = np.array([0.0, -0.003, -0.006, -0.004, 0.01])[:, None, None]  # one obstacle, one part
    points = np.zeros((5, 1, 1, 2))
    assert [(c.start_s, c.end_s) for c in coupled.contacts(t, sd, points, parts=("tip",))] == [
        (1.0, 3.0)
    ]
    (c,) = coupled.contacts(t, sd, points, parts=("tip",), margins=np.array([0.005]))
    assert (c.start_s, c.end_s, c.deepest_t_s) == (2.0, 2.0, 2.0)
    assert c.depth_m == pytest.approx(0.001, abs=1e-15)  # from the obstacle, not the margin
    body = sd[:, :, :]  # (n, M, links)
    depth = evaluate.collision_depth(body, [0.005])
    np.testing.assert_allclose(depth, [-0.005, -0.002, 0.001, -0.001, -0.015], atol=1e-15)
    assert evaluate.collision_instants(depth).tolist() == [2]
