"""Forward kinematics of chains (flexgps.physics.chain_kinematics) against an independent
homogeneous-transform implementation, and the per-link deflections (chain_deflection)."""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from flexgps.physics import chain_deflection as cd
from flexgps.physics import chain_kinematics as ck
from flexgps.physics import deflection, kinematics
from flexgps.physics.chain import Chain, Link

# The tests run in float64 (tests/conftest.py enables x64). Angle sums of |θ| ≤ nπ and links
# ≤ 1 m give a few ulp of 1 m (~1e-15) between two orders of evaluation; 1e-12 m is the bound.
ATOL = 1e-12


def _rot(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _trans(x, y):
    return np.array([[1.0, 0.0, x], [0.0, 1.0, y], [0.0, 0.0, 1.0]])


def reference_frames(theta, lengths, end_w, end_slope):
    """Plain loop over links: frame j = frame_{j−1} · Rot(θ_j); the link's end is
    (L_j, w_j) in it; the next frame starts there, turned by the end slope w_j′."""
    frame = np.eye(3)
    frames, joints = [], [frame[:2, 2].copy()]
    for th, L, w, s in zip(theta, lengths, end_w, end_slope, strict=True):
        frame = frame @ _rot(th)
        frames.append(frame)
        frame = frame @ _trans(L, w) @ _rot(s)
        joints.append(frame[:2, 2].copy())
    return frames, np.array(joints)


def reference_joints(theta, lengths, end_w, end_slope):
    """(..., n + 1, 2) by looping over the leading axes too."""
    theta = np.asarray(theta)
    lead = theta.shape[:-1]
    w = np.broadcast_to(end_w, theta.shape)
    s = np.broadcast_to(end_slope, theta.shape)
    out = np.empty(lead + (theta.shape[-1] + 1, 2))
    for idx in np.ndindex(*lead):
        out[idx] = reference_frames(theta[idx], lengths, w[idx], s[idx])[1]
    return out


CASES = {
    "rigid-3": (np.array([0.4, 0.35, 0.3]), np.zeros(3), np.zeros(3)),
    "flex-middle-3": (np.array([0.4, 0.35, 0.3]), np.array([0.0, 0.03, 0.0]),
                      np.array([0.0, 0.08, 0.0])),
    "rigid-4": (np.array([0.3, 0.5, 0.2, 0.25]), np.zeros(4), np.zeros(4)),
    "flex-4": (np.array([0.3, 0.5, 0.2, 0.25]), np.array([0.02, -0.04, 0.0, 0.015]),
               np.array([0.05, -0.1, 0.0, 0.03])),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_joints_and_tip_match_homogeneous_transforms(case):
    lengths, w, s = CASES[case]
    n = lengths.size
    rng = np.random.default_rng(n + int(np.any(w)))
    theta = rng.uniform(-math.pi, math.pi, (7, n))
    ref = reference_joints(theta, lengths, w, s)
    joints = ck.joint_positions(theta, lengths, w, s)  # (7, n) angles, (n,) deflections
    assert joints.shape == (7, n + 1, 2)
    np.testing.assert_allclose(joints, ref, rtol=0, atol=ATOL)
    np.testing.assert_array_equal(joints[:, 0], 0.0)  # the base
    tip = ck.tip_position(theta, lengths, w, s)
    assert tip.shape == (7, 2)
    np.testing.assert_allclose(tip, ref[:, -1], rtol=0, atol=ATOL)
    # absolute angles: link j's frame angle in the reference
    for k in range(3):
        frames = reference_frames(theta[k], lengths, w, s)[0]
        phi = np.array([math.atan2(f[1, 0], f[0, 0]) for f in frames])
        got = np.asarray(kinematics.wrap_angle(ck.absolute_angles(theta[k], lengths, s) - phi))
        np.testing.assert_allclose(got, 0.0, rtol=0, atol=ATOL)


def test_flexible_middle_link_slope_turns_the_following_links():
    lengths = np.array([0.4, 0.35, 0.3, 0.2])
    theta = np.array([0.3, -0.7, 1.1, 0.4])
    w = np.array([0.0, 0.02, 0.0, 0.0])
    slope = np.array([0.0, 0.09, 0.0, 0.0])
    bent = ck.joint_positions(theta, lengths, w, slope)
    # The slope of link 1 is the same as turning joint 2 (index 2) by it: links 2, 3 rotate about
    # joint 2, and links 0, 1 do not move (the same sums in another order: 1e-15 m).
    turned = ck.joint_positions(theta + np.array([0.0, 0.0, 0.09, 0.0]), lengths, w, None)
    np.testing.assert_allclose(bent, turned, rtol=0, atol=1e-15)
    flat = ck.joint_positions(theta, lengths, w, None)
    np.testing.assert_array_equal(bent[:3], flat[:3])
    assert np.linalg.norm(bent[-1] - flat[-1]) > 0.04  # ≈ 0.09 rad × 0.5 m, so it does turn them
    # The last link's slope moves nothing (no link after it).
    last = ck.tip_position(theta, lengths, w, np.array([0.0, 0.09, 0.0, 0.5]))
    np.testing.assert_array_equal(last, ck.tip_position(theta, lengths, w, slope))


def test_two_link_chain_is_the_two_link_arm():
    rng = np.random.default_rng(2)
    theta = rng.uniform(-2 * math.pi, 2 * math.pi, (50, 2))
    w2 = rng.uniform(-0.05, 0.05, 50)
    slope = rng.uniform(-0.1, 0.1, 50)
    lengths = np.array([0.5, 0.75])
    end_w = np.stack([np.zeros(50), w2], axis=-1)
    end_s = np.stack([np.zeros(50), slope], axis=-1)  # link 2's slope never enters the tip
    got = ck.tip_position(theta, lengths, end_w, end_s)
    want = kinematics.tip_position(theta, w2, 0.5, 0.75)
    np.testing.assert_allclose(got, want, rtol=0, atol=ATOL)
    np.testing.assert_allclose(ck.joint_positions(theta, lengths, end_w, end_s)[:, 1],
                               kinematics.elbow_position(theta, 0.5), rtol=0, atol=ATOL)


def test_body_points_close_the_chain_and_match_the_reference():
    chain = Chain((Link(0.4), Link(0.35, EI=2.0, rho=0.5), Link(0.3, EI=1.0, rho=0.3)))
    lengths = chain.lengths
    stations = np.stack([np.linspace(0.0, L, 6) for L in lengths])  # (3, 6)
    model = cd.make_chain_deflection(chain, delta0=0.03)
    t = np.array([0.0, 0.13, 0.41])
    w = np.asarray(cd.body_deflection(model, stations, t))  # (3 times, 3 links, 6 stations)
    end_w, end_s = (np.asarray(a) for a in cd.end_deflection(model, t))
    rng = np.random.default_rng(5)
    theta = rng.uniform(-math.pi, math.pi, (3, 3))
    pts = ck.body_points(theta, lengths, stations, w, end_s)
    assert pts.shape == (3, 3, 6, 2)
    joints = ck.joint_positions(theta, lengths, end_w, end_s)
    assert joints.shape == (3, 4, 2)
    # The last station of the last link is the tip; the first station of link j is joint j (the
    # same sums: ulps).
    np.testing.assert_allclose(pts[:, -1, -1], ck.tip_position(theta, lengths, end_w, end_s),
                               rtol=0, atol=ATOL)
    np.testing.assert_allclose(pts[:, :, 0], joints[:, :-1], rtol=0, atol=ATOL)
    np.testing.assert_allclose(pts[:, :, -1], joints[:, 1:], rtol=0, atol=ATOL)
    # Every station against the reference frames: frame_j · (x, w_j(x), 1).
    for k in range(3):
        frames = reference_frames(theta[k], lengths, end_w[k], end_s[k])[0]
        for j, frame in enumerate(frames):
            local = np.stack([stations[j], w[k, j], np.ones(6)])
            np.testing.assert_allclose(pts[k, j], (frame @ local)[:2].T, rtol=0, atol=ATOL)


def test_batching_over_leading_axes():
    lengths = np.array([0.4, 0.35, 0.3])
    rng = np.random.default_rng(9)
    theta = rng.uniform(-math.pi, math.pi, (2, 5, 3))
    w = rng.uniform(-0.03, 0.03, (5, 3))  # broadcast against theta's (2, 5)
    s = rng.uniform(-0.05, 0.05, (2, 1, 3))
    joints = ck.joint_positions(theta, lengths, w, s)
    assert joints.shape == (2, 5, 4, 2)
    np.testing.assert_allclose(joints, reference_joints(theta, lengths, w, s), rtol=0, atol=ATOL)
    # One configuration against a batch of deflections gets the deflections' leading shape.
    tip = ck.tip_position(theta[0, 0], lengths, w, None)
    assert tip.shape == (5, 2)
    np.testing.assert_allclose(tip, reference_joints(np.broadcast_to(theta[0, 0], (5, 3)),
                                                     lengths, w, 0.0)[:, -1], rtol=0, atol=ATOL)
    # Body points: shared (n, S) deflections against a batch of angles.
    stations = np.stack([np.linspace(0.0, L, 4) for L in lengths])
    pts = ck.body_points(theta, lengths, stations, np.zeros((3, 4)))
    assert pts.shape == (2, 5, 3, 4, 2)
    np.testing.assert_allclose(pts[..., -1, -1, :], ck.tip_position(theta, lengths),
                               rtol=0, atol=ATOL)
    # jit and vmap agree with the broadcast call (same float64 arithmetic: ulps).
    vm = jax.vmap(lambda th: ck.tip_position(th, lengths, w[0], s[0, 0]))(theta[0])
    np.testing.assert_allclose(vm, jax.jit(ck.tip_position)(theta[0], lengths, w[0], s[0, 0]),
                               rtol=0, atol=1e-15)


def test_shape_errors_name_the_argument():
    with pytest.raises(ValueError, match=r"theta must have shape \(\.\.\., 3\) \(one angle per "
                                         r"link, rad\); got \(2,\)"):
        ck.tip_position(jnp.zeros(2), jnp.ones(3))
    with pytest.raises(ValueError, match=r"lengths must have shape \(n,\) with n >= 2; got \(1,\)"):
        ck.joint_positions(jnp.zeros(1), jnp.ones(1))


# --- chain_deflection -------------------------------------------------------------------------


def test_chain_deflection_is_each_links_two_link_deflection():
    chain = Chain((Link(0.4, EI=3.0, rho=0.6), Link(0.35, EI=2.0, rho=0.5, modes=4),
                   Link(0.3, EI=1.2, rho=0.3, modes=2)))
    model = cd.make_chain_deflection(chain, delta0=0.02)
    t = np.linspace(0.0, 1.3, 9)
    end_w, end_s = cd.end_deflection(model, t)
    assert end_w.shape == end_s.shape == (9, 3)
    stations = np.stack([np.linspace(0.0, L, 5) for L in chain.lengths])
    body = cd.body_deflection(model, stations, t)
    assert body.shape == (9, 3, 5)
    for j, link in enumerate(chain.links):
        ref = deflection.make_deflection(link.beam(), delta0=0.02)
        np.testing.assert_array_equal(model.links[j].eta0, ref.eta0)  # the same code path
        np.testing.assert_array_equal(model.links[j].omega, link.beam().natural_frequencies())
        # Same sum of the same products: 1e-15 of the 0.02 m amplitude.
        np.testing.assert_allclose(end_w[:, j], deflection.tip_deflection(ref, t),
                                   rtol=0, atol=1e-15)
        np.testing.assert_allclose(body[:, j], deflection.deflection_at(ref, stations[j][:, None],
                                                                        t).T, rtol=0, atol=1e-15)
        # End slope against the autodiff of the beam's w(x, t) at x = L: the analytic φ′ and the
        # derivative of φ agree to rounding of cosh(λL) ~ 3e4 for mode 4: 1e-12 rad.
        slope = jax.vmap(jax.grad(lambda x, tk, d=ref: deflection.deflection_at(d, x, tk)),
                         in_axes=(None, 0))(link.length, jnp.asarray(t))
        np.testing.assert_allclose(end_s[:, j], slope, rtol=0, atol=1e-12)
    # The initial shape is the tip load δ0 (x/L)²(3 − x/L)/2: 2 to 4 modes resolve it to 0.5 %,
    # its slope 3δ0/(2L) to 3 % (measured 1.4, 0.8, 3.0 %: the series of w′ converges slower).
    np.testing.assert_allclose(end_w[0], 0.02, rtol=1e-2)
    np.testing.assert_allclose(end_s[0], 1.5 * 0.02 / chain.lengths, rtol=0.05)


def test_a_rigid_links_deflection_is_exactly_zero():
    chain = Chain((Link(0.4), Link(0.35, EI=2.0, rho=0.5), Link(0.3)))
    model = cd.make_chain_deflection(chain)
    assert model.links[0] is None and model.links[2] is None and model.slope_tip[0] is None
    t = np.linspace(0.0, 2.0, 11).reshape(1, 11)  # any shape of times
    end_w, end_s = (np.asarray(a) for a in cd.end_deflection(model, t))
    assert end_w.shape == (1, 11, 3)
    for a in (end_w, end_s):
        assert np.all(a[..., [0, 2]] == 0.0)
        assert np.any(a[..., 1] != 0)  # the flexible one moves
    stations = np.stack([np.linspace(0.0, L, 4) for L in chain.lengths])
    body = np.asarray(cd.body_deflection(model, stations, t))
    assert body.shape == (1, 11, 3, 4)
    assert np.all(body[..., [0, 2], :] == 0.0)
    # The "rigid" model is zero everywhere.
    rigid = cd.make_chain_deflection(chain, "rigid")
    assert all(np.all(np.asarray(a) == 0.0) for a in cd.end_deflection(rigid, t))
    with pytest.raises(TypeError, match=r"make_chain_deflection: chain must be a Chain, got Arm"):
        cd.make_chain_deflection(chain.links[1].beam())
