"""A scenario's ``detour`` option (issue 13 item 3): the planner's path and the judge's fine path.

With ``[avoidance] detour = true`` (the default; the paper's cases turn it off) the sampled
path handed to the planner keeps every chord out of the obstacles
(:func:`flexgps.geometry.obstacles.follow_boundaries`, tested on its own in test_detour.py),
and the coupled judge's fine-grid desired path is consistent with it: the samples themselves
at the sample instants, their chords between the samples the detour moved.
"""

from __future__ import annotations

import math
import textwrap

import numpy as np
import pytest

import flexgps
from flexgps.geometry import obstacles as obs
from flexgps.planning import coupled
from flexgps.planning.scenarios import PathSpec, Scenario, ScenarioError, build_path

# Rounding of the support-line construction on O(1) m coordinates (test_detour.py: TOL).
TOL = 1e-12

THROUGH = Scenario(
    name="through-circle",
    path=PathSpec(kind="line", start=(0.8, 0.8), end=(0.3, 0.3), points=41),
    theta0=(math.radians(60), math.radians(90)),
    obstacles=(obs.Circle(center=(0.55, 0.55), radius=0.1),),
    detour=False,  # the paper's push-out; each test turns the detour on where it asks for it
)


def test_the_push_out_path_cuts_through_and_the_detour_does_not():
    pushed, avoid = build_path(THROUGH)
    # The paper's push-out (detour = false): the points collapse onto the entry and exit and the
    # chord between them crosses the circle, 100 mm deep at its middle; measured −29.3 mm as the
    # worst chord's signed distance to the circle (its clearance, not its depth).
    assert obs.chord_clearance(THROUGH.obstacles, pushed.xy).min() < -0.02
    path, detour = build_path(THROUGH.replace(detour=True))
    assert obs.chord_clearance(THROUGH.obstacles, path.xy).min() >= -TOL
    assert detour.clearance.min() >= -TOL
    np.testing.assert_array_equal(path.t, pushed.t)
    np.testing.assert_array_equal(path.xy[[0, -1]], pushed.xy[[0, -1]])
    changed = np.any(path.xy != pushed.xy, axis=-1)
    assert changed.any() and not (changed & ~detour.moved).any()


def test_the_judges_fine_path_is_the_samples_chords_where_the_detour_moved_them():
    sc = THROUGH.replace(detour=True)
    path, _ = build_path(sc)
    pushed, _ = build_path(THROUGH)
    t, targets = path.t, path.xy
    sim_t = np.linspace(t[0], t[-1], 40 * (t.shape[0] - 1) + 1)
    desired, note = coupled.fine_desired(sc, t, targets, sim_t)
    assert note == ""
    at = np.arange(0, sim_t.shape[0], 40)
    np.testing.assert_allclose(desired[at], targets, rtol=0, atol=1e-12)  # on the samples
    # Every fine point is clear: the chords of the detour, the pushed-out path elsewhere.
    assert obs.clearance(sc.obstacles, desired).min() >= -TOL
    # Without the detour the fine path is the pushed-out one, not the samples' chords.
    plain, _ = coupled.fine_desired(THROUGH, t, pushed.xy, sim_t)
    moved = np.any(targets != pushed.xy, axis=-1)
    k = int(np.flatnonzero(moved)[0])
    mid = at[k] + 20
    np.testing.assert_allclose(desired[mid], 0.5 * (targets[k] + targets[k + 1]), atol=1e-12)
    assert np.linalg.norm(plain[mid] - desired[mid]) > 1e-3


def test_the_toml_key_and_its_errors(tmp_path):
    text = textwrap.dedent("""
        [path]
        kind = "line"
        start = [0.8, 0.8]
        end = [0.3, 0.3]
        [initial]
        theta_deg = [60, 90]
        [[obstacles]]
        kind = "circle"
        center = [0.55, 0.55]
        radius = 0.1
        [avoidance]
        detour = DETOUR
    """)
    path = tmp_path / "case.toml"
    path.write_text(text.replace("DETOUR", "true"), encoding="utf-8")
    assert flexgps.load_scenario(path).detour is True
    path.write_text(text.replace("detour = DETOUR", ""), encoding="utf-8")
    assert flexgps.load_scenario(path).detour is True  # the default
    for name in ("paper-obstacle-1", "paper-obstacle-2", "fast-obstacle", "three-link-obstacle-1",
                 "three-link-obstacle-2"):
        assert flexgps.load_scenario(name).detour is False, name  # the paper's push-out
    path.write_text(text.replace("DETOUR", "1"), encoding="utf-8")
    with pytest.raises(ScenarioError, match=r"\[avoidance\] detour must be a bool"):
        flexgps.load_scenario(path)
