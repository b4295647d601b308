"""The chain judge's fine-grid body clearance (flexgps.planning.chain_judge, issue 13 item 4).

One short three-link motion (THREE_LINK: rigid 0.25 m, rigid 0.25 m, flexible 0.75 m; 11
samples over 1 s, 0.3 s settle) judged directly, without the planner. References are
independent of the code under test: a rigid link's distance to a circle in closed form from the
simulation's own joints, the flexible link's deflected curve built by hand in numpy from its
clamped-free modes and the simulation's modal coordinates, sampled densely. The two-link judge
is checked against the chain judge on the paper's pair, and the two documents' row keys.
"""

from __future__ import annotations

import dataclasses
import json
import types

import numpy as np
import pytest

from flexgps.geometry import obstacles
from flexgps.io.results import clearance_block, result_document
from flexgps.physics import chain_kinematics as ck
from flexgps.physics.beam import shapes_np
from flexgps.planning import builtins, coupled, evaluate, records
from flexgps.planning.chain_judge import chain_body_clearance, judge_chain
from flexgps.planning.chain_plan import ChainOracle, ChainPlan
from flexgps.planning.coupled import in_motion
from flexgps.planning.records import Clearance, GAStage, PatternSearchStage

CHAIN = builtins.THREE_LINK


def _min_jerk(s):
    return 10 * s**3 - 15 * s**4 + 6 * s**5


T = np.linspace(0.0, 1.0, 11)
THETA = np.stack([0.5 - 0.4 * _min_jerk(T), 0.3 * _min_jerk(T), 1.0 - 0.8 * _min_jerk(T)], -1)
#: Link 2 sweeps through circle 0 and link 3 through circle 1 mid-motion (neither at the start
#: or the end); circle 2 is far from the arm.
CIRCLES = (
    obstacles.Circle(center=(0.351, 0.128), radius=0.015),
    obstacles.Circle(center=(0.65, 0.51), radius=0.03),
    obstacles.Circle(center=(-0.5, -0.5), radius=0.1),
)


def _scenario(obstacle_list, **fields):
    base = builtins.BUILTIN["three-link-line"]
    return base.replace(path=dataclasses.replace(base.path, points=11, duration=1.0),
                        theta0=tuple(THETA[0]), obstacles=tuple(obstacle_list),
                        dynamics=dataclasses.replace(base.dynamics, settle=0.3), **fields)


@pytest.fixture(scope="module")
def judged():
    """(scenario, record, lines, (simulation, desired)) of the motion against CIRCLES."""
    sc = _scenario(CIRCLES)
    targets = np.asarray(ck.tip_position(THETA, CHAIN.lengths))
    record, lines, simulated = judge_chain(sc, T, THETA, targets, None, 1e-6)
    return sc, record, lines, simulated


def _segment_to_circle(a, b, circle):
    """(T,) closed-form signed distance of segments a → b (T, 2) to a circle, m."""
    c, d = np.asarray(circle.center), b - a
    s = np.clip(np.sum((c - a) * d, -1) / np.sum(d * d, -1), 0.0, 1.0)
    return np.linalg.norm(c - (a + s[:, None] * d), axis=-1) - circle.radius


def _flexible_curve(sim, x):
    """(T, X, 2) link 3's deflected curve at stations x (m), by hand: w = φ(x)·η(t) with the
    link's clamped-free modes, on the axis φ3 = θ1 + θ2 + θ3 (links 1, 2 are rigid: no end
    slope carried) from joint 3, offset along its left normal."""
    phi = shapes_np(CHAIN.links[2].modal_basis(), x)  # (X, m)
    w = sim.link_eta(2) @ phi.T  # (T, X)
    axis = np.sum(sim.theta, axis=-1)[:, None]
    e = np.stack([np.cos(axis), np.sin(axis)], -1)
    normal = np.stack([-np.sin(axis), np.cos(axis)], -1)
    return sim.joints[:, 2, None, :] + x[None, :, None] * e + w[..., None] * normal


def _runs(t, inside):
    """[(start_s, end_s)] of the maximal runs of True in ``inside`` (T,)."""
    edges = np.diff(np.concatenate([[0], inside.astype(np.int8), [0]]))
    return [(float(t[a]), float(t[b - 1]))
            for a, b in zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1), strict=True)]


def test_rigid_links_are_their_segments_and_their_contacts_the_runs_inside(judged):
    """Links 1 and 2 against the closed form from the simulation's joints, every instant: the
    same formula in the same float64, measured equal (difference 0); bound 1e-12 m."""
    sc, record, lines, (sim, _) = judged
    sd, _ = chain_body_clearance(sc, sim)
    assert sd.shape == (sim.t.shape[0], 3, 4)  # (T, obstacles, tip + 3 links)
    fine = record.clearance
    for m, circle in enumerate(CIRCLES):
        tip = np.linalg.norm(sim.tip - circle.center, axis=-1) - circle.radius
        np.testing.assert_allclose(sd[:, m, 0], tip, rtol=0, atol=1e-12)
        for j in (0, 1):
            ref = _segment_to_circle(sim.joints[:, j], sim.joints[:, j + 1], circle)
            np.testing.assert_allclose(sd[:, m, 1 + j], ref, rtol=0, atol=1e-12)
            assert fine.links_m[j][m] == pytest.approx(ref.min(), abs=1e-12)
    # Link 2 crosses circle 0: one contact, exactly the run of instants the reference has inside.
    ref = _segment_to_circle(sim.joints[:, 1], sim.joints[:, 2], CIRCLES[0])
    runs = _runs(sim.t, ref < -evaluate.ARM_TOL)
    found = [(c.start_s, c.end_s) for c in fine.contacts if c.part == "link 2"]
    assert len(runs) == 1 and found == runs
    assert 0.0 < runs[0][0] < runs[0][1] < 1.0  # mid-motion
    (c,) = [c for c in fine.contacts if c.part == "link 2"]
    assert c.obstacle == 0 and c.depth_m == pytest.approx(-ref.min(), abs=1e-12)
    assert fine.parts == ("tip", "link 1", "link 2", "link 3")
    assert {c.part for c in fine.contacts} <= set(fine.parts)
    # The record's minima: the whole grid per obstacle; over the motion for the two figures.
    assert fine.body_m == tuple(min(link[m] for link in fine.links_m) for m in range(3))
    motion = in_motion(T, sim.t)
    assert record.min_tip_clearance_m == pytest.approx(sd[motion][:, :, 0].min(), abs=0)
    assert record.min_arm_clearance_m == pytest.approx(sd[motion][:, :, 1:].min(), abs=0)
    assert fine.span_s == (0.0, pytest.approx(1.3)) and fine.motion_end_s == 1.0
    assert fine.stations == evaluate.STATIONS and fine.link_radius_m == (0.0, 0.0, 0.0)
    (line,) = [w for w in lines if "the arm enters an obstacle" in w]
    assert line == coupled.contact_line(sc, fine.contacts)
    assert line.startswith("under the coupled model the arm enters an obstacle: first its link 2 "
                           "enters obstacle 0 (circle (0.351, 0.128) r 0.015 m)")


def _to_curve(curve, circle):
    """(T,) signed distance (m) of the dense polyline through ``curve`` (T, X, 2) to a circle
    (closed form per segment)."""
    a, b = curve[:, :-1].reshape(-1, 2), curve[:, 1:].reshape(-1, 2)
    return _segment_to_circle(a, b, circle).reshape(curve.shape[0], -1).min(axis=-1)


def test_the_flexible_link_is_its_deflected_curve(judged):
    """Link 3 against its curve built by hand through 4001 points (the reference's own chord
    error κh'²/8 ~ 1e-9 m). The judge's polyline of 41 stations (h = 18.75 mm) is off the
    curve by at most κh²/8 with κ the curve's largest curvature (measured here: 0.29 1/m, so
    1.3e-5 m; the largest difference measured, 5.3e-6 m, deep in circle 1). Bound: that
    κh²/8 + 1e-9 m (mode shapes in the wrong order or a missing slope would be off by
    centimetres: the link bends by up to 46 mm). The curve's end is the simulation's tip:
    measured 2.2e-16 m; bound 1e-12 m."""
    sc, record, _, (sim, _) = judged
    assert float(np.max(np.abs(sim.end_w[:, 2]))) > 0.02  # it does bend
    sd, _ = chain_body_clearance(sc, sim)
    x = np.linspace(0.0, CHAIN.lengths[2], 4001)
    curve = _flexible_curve(sim, x)
    np.testing.assert_allclose(curve[:, -1], sim.tip, rtol=0, atol=1e-12)
    bend = (curve[:, 2:] - 2 * curve[:, 1:-1] + curve[:, :-2]) / (x[1] - x[0]) ** 2
    kappa = float(np.max(np.linalg.norm(bend, axis=-1)))
    bound = kappa * (CHAIN.lengths[2] / (evaluate.STATIONS - 1)) ** 2 / 8 + 1e-9
    assert bound < 1e-4
    refs = [_to_curve(curve, circle) for circle in CIRCLES]
    for m in range(len(CIRCLES)):
        np.testing.assert_allclose(sd[:, m, 3], refs[m], rtol=0, atol=bound)
    # Link 3 crosses circle 1: its contact brackets every instant clearly inside and no
    # instant clearly outside (by more than the bound either side).
    (c,) = [c for c in record.clearance.contacts if c.part == "link 3"]
    assert c.obstacle == 1
    within = (sim.t >= c.start_s) & (sim.t <= c.end_s)
    ref = refs[1]
    assert np.any(ref < -bound) and np.all(within[ref < -bound])
    assert not np.any(within[ref > bound]) and 0.0 < c.start_s < c.end_s < 1.0
    assert c.depth_m == pytest.approx(-ref.min(), abs=bound)


def test_a_clear_motion_has_no_contact_and_link_radius_adds_to_the_distance(judged):
    sc, _, _, simulated = judged
    sim = simulated[0]
    clear = _scenario(CIRCLES[2:])
    record, lines, _ = judge_chain(clear, T, THETA, None, None, 1e-6,
                                   simulated=(*simulated, ""))
    fine = record.clearance
    assert fine.contacts == () and min(fine.body_m) > 0.5 and record.min_arm_clearance_m > 0.5
    assert not [w for w in lines if "obstacle" in w]
    thick = _scenario(CIRCLES[2:], link_radius=(0.01, 0.02, 0.03))
    t_record, _, _ = judge_chain(thick, T, THETA, None, None, 1e-6, simulated=(*simulated, ""))
    t_fine = t_record.clearance
    assert t_fine.link_radius_m == (0.01, 0.02, 0.03) and t_fine.tip_m == fine.tip_m
    for j, r in enumerate((0.01, 0.02, 0.03)):
        assert t_fine.links_m[j][0] == pytest.approx(fine.links_m[j][0] - r, abs=1e-15)
    # Without obstacles: no record, no figures.
    none, _, _ = judge_chain(_scenario(()), T, THETA, None, None, 1e-6, simulated=(*simulated, ""))
    assert none.clearance is None and none.min_arm_clearance_m is None
    assert chain_body_clearance(_scenario(()), sim) is None


def test_the_two_link_judge_is_the_chain_judge_on_the_papers_pair():
    """The two-link judge and the chain judge of one motion of the paper's (rigid, flexible)
    pair: the chain simulator reproduces the two-link one to ~1e-16 m (test_chain_dynamics),
    and both bodies are the same polylines, so the records agree to rounding (measured
    1.1e-16 m, the contacts' intervals equal; bound 1e-9 m).
    The two-link record keeps its link1_m / link2_m and PARTS."""
    sc = _paper_pair()
    theta = np.stack([0.9 - 0.5 * _min_jerk(T), 1.2 - 0.6 * _min_jerk(T)], -1)
    targets = np.asarray(evaluate.tip_position(theta, np.zeros(11), sc.arm.L1, sc.arm.L2))
    two, lines, _ = coupled.judge(sc, T, theta, targets, 1e-6)
    chain, chain_lines, _ = judge_chain(sc.replace(arm=sc.arm.to_chain()), T, theta, targets,
                                        None, 1e-6)
    a, b = two.clearance, chain.clearance
    assert a.parts == records.PARTS == ("tip", "link 1", "link 2")
    assert (a.link1_m, a.link2_m) == a.links_m and len(a.links_m) == 2
    for field in ("tip_m", "link1_m", "link2_m", "body_m"):
        np.testing.assert_allclose(getattr(b, field), getattr(a, field), rtol=0, atol=1e-9)
    key = lambda c: (c.obstacle, c.part, c.start_s, c.end_s)  # noqa: E731
    assert [key(c) for c in b.contacts] == [key(c) for c in a.contacts]
    assert {c.part for c in a.contacts} == {"link 1", "link 2"}  # each crosses its circle
    assert two.min_arm_clearance_m == pytest.approx(chain.min_arm_clearance_m, abs=1e-9)
    assert [w for w in lines if "enters" in w] and [w for w in chain_lines if "enters" in w]
    # The two-link document's rows keep their keys, in their order.
    plan = types.SimpleNamespace(scenario=sc, dynamics=two,
                                 clearance=types.SimpleNamespace(body=None))
    row = clearance_block(plan)["obstacles"][0]
    assert list(row) == ["index", "shape", "margin_m", "tip_m", "link1_m", "link2_m", "body_m",
                         "samples_body_m"]
    assert (row["link1_m"], row["link2_m"]) == (a.link1_m[0], a.link2_m[0])


def _paper_pair():
    """paper-line's arm (L1 = 0.5 m rigid, L2 = 0.75 m flexible) over 1 s, 0.3 s settle, a
    circle in the way of each link mid-motion."""
    base = builtins.BUILTIN["paper-line"]
    return base.replace(path=dataclasses.replace(base.path, points=11, duration=1.0),
                        obstacles=(obstacles.Circle(center=(0.199, 0.151), radius=0.01),
                                   obstacles.Circle(center=(0.406, 0.678), radius=0.03)),
                        dynamics=dataclasses.replace(base.dynamics, settle=0.3))


def test_a_chain_plans_result_json_has_every_links_row(judged):
    sc, record, lines, simulated = judged
    n, k, m = 11, 3, len(CIRCLES)
    zeros, names = np.zeros(n), ("mesh_tolerance",) * n
    plan = ChainPlan(
        scenario=sc, seed=0, t=T, desired=np.zeros((n, 2)), tip=np.zeros((n, 2)), theta=THETA,
        end_w=np.zeros((n, k)), end_slope=np.zeros((n, k)), error=zeros, joint_step=zeros + 1e-3,
        ga=GAStage(THETA, zeros, zeros, zeros, np.zeros((n, 1)), np.zeros((n, 1)),
                   np.ones(n, int), names),
        pattern_search=PatternSearchStage(np.zeros(n, int), np.zeros(n, int), names,
                                          np.zeros(n, bool)),
        oracle=ChainOracle(THETA, zeros + 1e-3, zeros, zeros, zeros, np.ones(n, bool)),
        clearance=Clearance(moved=np.zeros(n, bool), path=zeros + 0.1, tip=zeros + 0.1,
                            arm=zeros + 0.25, collisions=np.zeros(0, int),
                            body=np.full((n, m, k), 0.25)),
        warnings=tuple(lines), compile_time_s=0.0, run_time_s=0.0, dynamics=record,
        simulation=simulated[:2],
    )
    doc = json.loads(json.dumps(result_document(plan)))
    block, fine = doc["clearance"], record.clearance
    assert "clearance" not in doc["dynamics"] and block["clear"] is False
    rows = block["obstacles"]
    assert list(rows[0]) == ["index", "shape", "margin_m", "tip_m", "link1_m", "link2_m",
                             "link3_m", "body_m", "samples_body_m"]
    assert [r["link3_m"] for r in rows] == list(fine.links_m[2])
    assert [r["body_m"] for r in rows] == list(fine.body_m)
    assert all(r["samples_body_m"] == 0.25 for r in rows)
    assert [c["part"] for c in block["contacts"]] == [c.part for c in fine.contacts]
    assert doc["dynamics"]["min_arm_clearance_m"] == record.min_arm_clearance_m
