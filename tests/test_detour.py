"""Detours along inflated boundaries (issue 13 item 3): chords that stay out of the obstacles.

The push-out keeps every sample clear but lets the chords between samples cut through; here the
detoured path must keep every chord out, at the same times, with the endpoints fixed. Chord
clearances are checked against an independent dense sampling of each segment.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

from flexgps.geometry import obstacles as obs
from flexgps.geometry import paths

# The detour puts every chord on a support line of the inflated obstacle, so in exact arithmetic
# its clearance is >= 0; in float64 on O(1) m coordinates the intersection of two support lines
# and the exact segment distance each carry a few ulp of 1 m (~1e-16 m; measured worst -7e-17 m
# here), so -1e-12 m bounds the rounding with four orders of magnitude to spare.
TOL = 1e-12

CENTRE = (0.3, 0.5)


def through_centre(points=41):
    """The 41-point line x = 0.3 m, y 0.1 → 0.9 m, straight through a circle's centre."""
    return paths.line((0.3, 0.1), (0.3, 0.9), points=points)


def angles_about(xy, centre):
    return np.unwrap(np.arctan2(xy[:, 1] - centre[1], xy[:, 0] - centre[0]))


def dense_chord_clearance(obstacles, xy, samples=20_001):
    """Min over ``samples`` evenly spaced points of each chord of the point signed distance."""
    s = np.linspace(0.0, 1.0, samples)[None, :, None]
    pts = xy[:-1, None, :] + s * (xy[1:, None, :] - xy[:-1, None, :])  # (n - 1, samples, 2)
    return np.min([obs.signed_distance(ob, pts).min(axis=1) for ob in obstacles], axis=0)


def assert_contiguous(moved):
    idx = np.flatnonzero(moved)
    assert idx.size and np.array_equal(idx, np.arange(idx[0], idx[-1] + 1)), idx


# ---------------------------------------------------------------------------------------------
# A line through the middle of a circle: the push-out's collapse, and the detour.


def test_line_through_centre_push_out_cuts_in_and_detour_does_not():
    path, circle = through_centre(), [obs.Circle(CENTRE, 0.1)]
    pushed = obs.clear_path(path, circle)
    before = obs.chord_clearance(circle, pushed.path.xy)
    # every sample on or outside the boundary, but one chord crosses tens of mm deep (29 mm)
    assert pushed.clearance.min() >= -TOL
    assert before.min() < -0.02

    out = obs.follow_boundaries(path, circle)
    assert out.chord_clearance.min() >= -TOL
    assert out.clearance.min() >= -TOL
    assert np.array_equal(out.path.t, path.t)
    assert out.path.xy.shape == path.xy.shape and out.path.kind == path.kind
    assert np.array_equal(out.path.xy[[0, -1]], path.xy[[0, -1]])
    assert_contiguous(out.moved)
    assert np.array_equal(out.path.moved, out.moved)
    assert np.array_equal(out.moved, np.any(out.path.xy != path.xy, axis=1))
    [(members, first, last, side)] = out.detours
    assert members == (0,) and np.array_equal(np.flatnonzero(out.moved), np.arange(first, last + 1))
    # No sample at the centre: a tie, and the push-out's left normal (-x for a line going +y)
    # decides. The points walk round clockwise, in order, between the bracketing samples.
    assert side == "left" and np.all(out.path.xy[first : last + 1, 0] < 0.3)
    phi = angles_about(out.path.xy[first - 1 : last + 2], CENTRE)
    assert np.all(np.diff(phi) < 0.0)
    # Offset curve: R / cos(Δφ/2) > R for the inner points (measured 1.2 % out), the first and
    # last on the tangents at the brackets (2.8 %); the rule's bound for a turn of π/2 between
    # contacts is R / cos(π/4) = 1.41 R, and 5 % leaves room for the measured values.
    r = np.hypot(*(out.path.xy[first : last + 1] - CENTRE).T)
    assert np.all(r >= 0.1 - TOL) and np.all(r < 1.05 * 0.1)
    assert np.ptp(r[1:-1]) < 1e-12  # the inner points: evenly spaced contacts, one radius


def test_line_through_centre_with_a_sample_at_the_centre_and_margin():
    # 81 points: sample 40 sits exactly at the centre and the push-out moves it along the left
    # normal, so the left side wins the vote outright; a margin inflates the radius.
    path, circle = through_centre(81), [obs.Circle(CENTRE, 0.08, margin=0.02)]
    assert np.allclose(path.xy[40], CENTRE, atol=1e-15)
    out = obs.follow_boundaries(path, circle)
    assert out.chord_clearance.min() >= -TOL and out.clearance.min() >= -TOL
    assert [d[3] for d in out.detours] == ["left"]
    assert_contiguous(out.moved)


@pytest.mark.parametrize("dx", [0.03, -0.03])
def test_off_centre_line_detours_on_the_push_out_side(dx):
    # The circle's centre 30 mm to the right (+x) of the upward line: the push-out moves the
    # points left (-x), and the detour stays on that side; mirrored for dx < 0.
    centre = (0.3 + dx, 0.5)
    path, circle = through_centre(), [obs.Circle(centre, 0.1)]
    pushed = obs.clear_path(path, circle)
    side = np.sign(pushed.path.xy[pushed.moved, 0] - 0.3)
    assert np.all(side == -np.sign(dx))
    out = obs.follow_boundaries(path, circle)
    assert [d[3] for d in out.detours] == (["left"] if dx > 0 else ["right"])
    assert np.all(np.sign(out.path.xy[out.moved, 0] - 0.3) == -np.sign(dx))
    assert out.chord_clearance.min() >= -TOL


# ---------------------------------------------------------------------------------------------
# Polygons: corners with margins, and exact chord clearance against a dense reference.

SQUARE = obs.Polygon(((0.35, 0.45), (0.5, 0.45), (0.5, 0.6), (0.35, 0.6)), margin=0.02)
TRIANGLE = obs.Triangle(((0.3, 0.3), (0.4, 0.2), (0.4, 0.4)), margin=0.01, approximation="polygon")


@pytest.mark.parametrize(
    "obstacle, start, goal",
    [
        (SQUARE, (0.2, 0.6), (0.5, 0.3)),  # x + y = 0.8 through the corner (0.35, 0.45)
        (TRIANGLE, (0.25, 0.05), (0.45, 0.25)),  # across the corner (0.4, 0.2)
        (obs.Triangle(TRIANGLE.vertices, margin=0.01), (0.25, 0.25), (0.55, 0.27)),  # its circle
    ],
)
def test_line_crossing_a_corner(obstacle, start, goal):
    path = paths.line(start, goal, points=16)
    before = obs.chord_clearance([obstacle], obs.clear_path(path, [obstacle]).path.xy)
    assert before.min() < -3e-3  # after the push-out a chord still cuts in, by 3.3-13 mm
    out = obs.follow_boundaries(path, [obstacle])
    assert out.chord_clearance.min() >= -TOL and out.clearance.min() >= -TOL
    assert np.array_equal(out.path.t, path.t)
    assert np.array_equal(out.path.xy[[0, -1]], path.xy[[0, -1]])
    assert_contiguous(out.moved)


def test_corner_cut_between_samples_with_no_sample_inside():
    # A coarse line whose samples all miss the margin-0 square while the chord from (0.34, 0.48)
    # to (0.38, 0.44) cuts its corner (0.35, 0.45) by 10 mm: the push-out moves nothing; the
    # detour widens the run (no point between) to a point on each side and moves those.
    square = obs.Polygon(((0.35, 0.45), (0.5, 0.45), (0.5, 0.6), (0.35, 0.6)))
    path = paths.line((0.22, 0.6), (0.5, 0.32), points=8)
    assert obs.clearance([square], path.xy).min() > 0.0
    assert obs.chord_clearance([square], path.xy).min() == pytest.approx(-0.01, abs=1e-12)
    assert not obs.clear_path(path, [square]).moved.any()
    out = obs.follow_boundaries(path, [square])
    assert out.chord_clearance.min() >= -TOL
    assert_contiguous(out.moved)


def test_chord_clearance_matches_dense_sampling():
    # Signed distance is 1-Lipschitz, so the min over samples h = L / 20 000 apart exceeds the
    # exact segment min by at most h / 2 (and never falls below it), plus rounding (1e-15 m).
    cases = [
        ([obs.Circle(CENTRE, 0.1)], through_centre()),
        ([SQUARE], paths.line((0.2, 0.6), (0.5, 0.3), points=31)),
        ([TRIANGLE, obs.Circle((0.6, 0.5), 0.08)], paths.line((0.7, 0.7), (0.3, 0.25), points=51)),
    ]
    for obstacles, path in cases:
        for xy in (obs.clear_path(path, obstacles).path.xy, path.xy):
            exact = obs.chord_clearance(obstacles, xy)
            dense = dense_chord_clearance(obstacles, xy)
            half_step = 0.5 * np.hypot(*np.diff(xy, axis=0).T) / 20_000
            assert np.all(dense >= exact - 1e-15)
            assert np.all(dense <= exact + half_step + 1e-15)
            assert exact.min() < 0.0  # both signs are exercised


def test_detoured_chords_against_dense_sampling():
    path, obstacles = paths.line((0.75, 0.65), (0.25, 0.25), points=51), [TRIANGLE, SQUARE]
    out = obs.follow_boundaries(path, obstacles)
    half_step = 0.5 * np.hypot(*np.diff(out.path.xy, axis=0).T) / 20_000
    dense = dense_chord_clearance(obstacles, out.path.xy)
    assert np.all(dense >= -TOL)
    assert np.all(np.abs(dense - out.chord_clearance) <= half_step + 1e-15)


def test_curved_path_through_a_circle():
    path = paths.circle((0.3, 0.7), 0.2, start_angle_deg=180.0, points=51)
    circle = [obs.Circle((0.5, 0.7), 0.06)]  # the path runs through its middle
    out = obs.follow_boundaries(path, circle)
    assert obs.chord_clearance(circle, obs.clear_path(path, circle).path.xy).min() < -0.01
    assert out.chord_clearance.min() >= -TOL and out.path.kind == "circle"
    assert np.array_equal(out.path.t, path.t)
    assert_contiguous(out.moved)


# ---------------------------------------------------------------------------------------------
# Unchanged paths, several obstacles, endpoints inside, errors.


def test_path_clear_of_obstacles_is_unchanged_bit_for_bit():
    path = through_centre()
    for obstacles in ([], [obs.Circle((0.8, 0.5), 0.1)], [SQUARE, obs.Circle((0.1, 0.1), 0.05)]):
        out = obs.follow_boundaries(path, obstacles)
        assert np.array_equal(out.path.xy, path.xy) and np.array_equal(out.path.t, path.t)
        assert np.array_equal(out.path.moved, path.moved) and not out.moved.any()
        assert out.detours == [] and out.sweeps == 0 and out.path.kind == path.kind
    assert np.all(np.isinf(obs.follow_boundaries(path, []).chord_clearance))


def test_detour_entering_a_second_obstacle_goes_round_both():
    # The clockwise detour round the big circle (radius 0.1, points at ~0.101 m) passes through
    # the small one beside it (x 0.14..0.20 m); routed round the small one alone it would cut
    # back into the big one, so the run goes round the hull of both.
    obstacles = [obs.Circle(CENTRE, 0.1), obs.Circle((0.17, 0.5), 0.03)]
    out = obs.follow_boundaries(through_centre(), obstacles)
    assert out.chord_clearance.min() >= -TOL and out.clearance.min() >= -TOL
    assert out.detours[0][0] == (0,) and out.detours[-1][0] == (0, 1)
    assert np.array_equal(out.path.xy[[0, -1]], through_centre().xy[[0, -1]])
    dense = dense_chord_clearance(obstacles, out.path.xy)
    assert dense.min() >= -TOL


def test_goal_in_the_notch_between_two_obstacles_raises_a_clear_error():
    # The two circles touch at (0.2, 0.5); the goal sits in the notch above, outside both but
    # inside the hull a detour must go round: no detour fits, and the error says where.
    obstacles = [obs.Circle(CENTRE, 0.1), obs.Circle((0.17, 0.5), 0.03)]
    path = paths.line((0.3, 0.1), (0.199, 0.515), points=41)
    assert obs.clearance(obstacles, path.xy[-1]) > 0.0
    with pytest.raises(obs.ObstacleError, match="around obstacle.s. 0 Circle.* 1 Circle") as info:
        obs.follow_boundaries(path, obstacles)
    err = info.value
    assert 0 < err.index < 40 and err.obstacle_index == 0
    assert f"point {err.index} at {tuple(err.xy.tolist())}" in str(err)


def test_endpoint_inside_an_obstacle_is_reported_and_left():
    path, circle = through_centre(), [obs.Circle((0.3, 0.15), 0.1)]  # holds the start
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        out = obs.follow_boundaries(path, circle)
    assert any(issubclass(w.category, obs.EndpointInsideWarning) for w in caught)
    assert np.array_equal(out.path.xy[0], path.xy[0])
    assert out.chord_clearance[0] < 0.0  # the chord from the start cannot be cleared
    assert out.chord_clearance[1:].min() >= -TOL


def test_too_few_points_raises_obstacle_error_naming_the_point():
    # Both ends on the circle (radius 0.4 about the line's middle): a half-turn, which one
    # interior point cannot make (the tangents at the ends are parallel).
    path, circle = paths.line((0.3, 0.1), (0.3, 0.9), points=3), [obs.Circle(CENTRE, 0.4)]
    with pytest.raises(obs.ObstacleError, match=r"path points 1\.\.1") as info:
        obs.follow_boundaries(path, circle)
    err = info.value
    assert err.index == 1 and err.obstacle_index == 0 and err.obstacle == circle[0]
    # the interior point, pushed from the centre along the left normal onto the circle
    assert np.allclose(err.xy, (-0.1, 0.5), atol=1e-12)
    assert "Circle(center=(0.3, 0.5)" in str(err)
    assert f"point 1 at {tuple(err.xy.tolist())}" in str(err)


def test_one_point_can_round_a_circle_at_the_tangents_apex():
    # Three points, the ends 0.1 m off a 0.3 m circle: the one interior point goes where the
    # tangents from the two ends meet, 0.454 m left of the centre (0.4 tan(asin(3/4))).
    path, circle = paths.line((0.3, 0.1), (0.3, 0.9), points=3), [obs.Circle(CENTRE, 0.3)]
    out = obs.follow_boundaries(path, circle)
    assert out.chord_clearance.min() >= -TOL
    assert np.allclose(out.path.xy[1], (0.3 - 0.4 * math.tan(math.asin(0.75)), 0.5), atol=1e-12)
    assert np.allclose(out.chord_clearance, 0.0, atol=1e-12)  # both chords tangent


@pytest.mark.parametrize(
    "call, error, pattern",
    [
        (lambda: obs.follow_boundaries("path", []), TypeError, "got str"),
        (lambda: obs.follow_boundaries(np.zeros((5, 2)), []), TypeError, "got ndarray"),
        (
            lambda: obs.follow_boundaries(paths.Path(np.zeros(4), np.zeros((4, 3)), None), []),
            ValueError,
            r"path\.xy must have shape \(n >= 2, 2\), got shape \(4, 3\)",
        ),
        (
            lambda: obs.follow_boundaries(paths.Path(np.zeros(3), np.zeros((4, 2)), None), []),
            ValueError,
            r"path\.t must have shape \(4,\), got shape \(3,\)",
        ),
        (lambda: obs.follow_boundaries(through_centre(), [3.0]), TypeError, r"obstacles\[0\]"),
        (
            lambda: obs.follow_boundaries(through_centre(), [], max_sweeps=0),
            ValueError,
            "max_sweeps must be an integer >= 1, got 0",
        ),
        (lambda: obs.chord_clearance([SQUARE], np.zeros((5, 3))), ValueError, r"\(5, 3\)"),
        (lambda: obs.chord_clearance([SQUARE], np.zeros((1, 2))), ValueError, r"\(1, 2\)"),
        (lambda: obs.chord_clearance([SQUARE], [[0.0, math.nan], [1.0, 1.0]]), ValueError, "nan"),
        (lambda: obs.chord_clearance([SQUARE], "xy"), TypeError, "'xy'"),
        (lambda: obs.chord_clearance("square", np.zeros((2, 2))), TypeError, "'square'"),
    ],
)
def test_bad_input_names_the_value(call, error, pattern):
    with pytest.raises(error, match=pattern):
        call()
