"""The minimum-displacement IK oracle of chains (flexgps.physics.chain_ik, DESIGN §10).

n = 2 against the analytic oracle (flexgps.physics.kinematics); n = 3, 4 against the first- and
second-order optimality conditions, with the tip Jacobian taken independently (jax.jacfwd of
chain_kinematics.tip_position, not the solver's analytic one).
"""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from flexgps.physics import chain_ik as cik
from flexgps.physics import chain_kinematics as ck
from flexgps.physics import kinematics
from flexgps.physics.chain import Chain, Link
from flexgps.physics.chain_deflection import end_deflection, make_chain_deflection

# float64 throughout (tests/conftest.py). The solver stops at tip residual ≤ tol·ΣL and
# optimality ≤ tol with tol = 1e-12 (chain_ik.default_tol).
TOL = cik.default_tol(jnp.float64)
assert TOL == 1e-12

_jacobian = jax.jit(jax.vmap(jax.jacfwd(ck.tip_position), in_axes=(0, None, 0, 0)))
_ik = jax.jit(cik.min_displacement_ik)
_ik_analytic = jax.jit(kinematics.inverse_kinematics)


def _problem(rng, lengths, k, w_scale, s_scale, spread=0.4, flex=None):
    """θ_prev, targets reached by θ_prev + U(±spread) (so the solution is local), deflections."""
    n = lengths.size
    theta_prev = rng.uniform(-math.pi, math.pi, (k, n))
    mask = np.ones(n) if flex is None else np.isin(np.arange(n), flex).astype(float)
    w = rng.uniform(-w_scale, w_scale, (k, n)) * mask
    s = rng.uniform(-s_scale, s_scale, (k, n)) * mask
    theta_true = theta_prev + rng.uniform(-spread, spread, (k, n))
    targets = np.asarray(ck.tip_position(theta_true, lengths, w, s))
    return theta_prev, targets, w, s


# --- (a) n = 2: the analytic oracle ---------------------------------------------------------


@pytest.mark.parametrize("case", ["rigid", "link-2-deflected", "both-deflected"])
def test_two_links_equal_the_analytic_oracle_nearest_branch(case):
    L1, L2 = 0.5, 0.75
    lengths = np.array([L1, L2])
    rng = np.random.default_rng({"rigid": 0, "link-2-deflected": 1, "both-deflected": 2}[case])
    k = 40
    theta_prev = rng.uniform(-math.pi, math.pi, (k, 2))
    # Keep the elbow bent (|θ2| ≥ 0.5 rad): away from the outstretched/folded singularity, where
    # both branches merge and "nearest" is ill-posed.
    theta_true = theta_prev + rng.uniform(-0.3, 0.3, (k, 2))
    theta_true[:, 1] = np.sign(theta_true[:, 1]) * np.clip(np.abs(theta_true[:, 1]), 0.5, 2.6)
    theta_prev[:, 1] = theta_true[:, 1] + rng.uniform(-0.3, 0.3, k)
    w = np.zeros((k, 2))
    s = np.zeros((k, 2))
    if case != "rigid":
        w[:, 1] = rng.uniform(-0.05, 0.05, k)
        s[:, 1] = rng.uniform(-0.1, 0.1, k)  # link 2's slope: no effect on the tip
    if case == "both-deflected":
        w[:, 0] = rng.uniform(-0.03, 0.03, k)
        s[:, 0] = rng.uniform(-0.06, 0.06, k)
    targets = np.asarray(ck.tip_position(theta_true, lengths, w, s))
    out = _ik(theta_prev, targets, lengths, w, s)  # jitted: the three cases share a compile
    assert out.theta.shape == (k, 2)
    assert np.all(out.converged)
    np.testing.assert_array_equal(out.optimality, 0.0)  # no null space for n = 2

    # The analytic oracle: link 1 with end (L1, w1) and slope s1 is a rigid link of length
    # Le1 = √(L1² + w1²) at angle θ1 + γ1, γ1 = atan2(w1, L1), and link 2 is then at
    # θ2 + s1 − γ1 relative to it; so θ1 = a1 − γ1 and θ2 = a2 − s1 + γ1 for the (a1, a2) of
    # kinematics.inverse_kinematics(target, w2, Le1, L2).
    if case == "both-deflected":
        sols = np.stack([np.asarray(_ik_analytic(targets[i], w[i, 1], math.hypot(L1, w[i, 0]),
                                                 L2).theta) for i in range(k)])
    else:  # the validated entry point, batched
        sol = kinematics.solve_ik(targets, w[:, 1], L1, L2)
        assert np.all(sol.reachable)
        sols = np.asarray(sol.theta)
    gamma1 = np.arctan2(w[:, 0], L1)[:, None]
    analytic = np.stack([sols[..., 0] - gamma1, sols[..., 1] - s[:, None, 0] + gamma1], axis=-1)
    apart = np.asarray(kinematics.wrap_angle(analytic - theta_prev[:, None]))
    dist = np.linalg.norm(apart, axis=-1)
    nearest = analytic[np.arange(k), np.argmin(dist, axis=-1)]
    # Both are exact solutions in float64; the branches are ≥ 1 rad apart (|θ2| ≥ 0.5), so
    # 1e-10 rad separates "same branch, rounding" (measured ≤ 2e-12) from "other branch".
    err = np.asarray(kinematics.wrap_angle(out.theta - nearest))
    np.testing.assert_allclose(err, 0.0, rtol=0, atol=1e-10)
    # Newton from θ_prev: quadratic, a handful of steps (measured ≤ 6).
    assert int(np.max(out.iterations)) <= 12


# --- (b) n = 3, 4: optimality -----------------------------------------------------------------


def _reproject(theta, target, lengths, w, s):
    """Back onto p(θ) = target by minimum-norm Gauss–Newton steps (independent of the solver)."""
    def body(_, th):
        jac = jax.jacfwd(ck.tip_position)(th, lengths, w, s)
        return th + jnp.linalg.pinv(jac) @ (target - ck.tip_position(th, lengths, w, s))
    return jax.lax.fori_loop(0, 30, body, theta)


_reproject_all = jax.jit(jax.vmap(_reproject, in_axes=(0, 0, None, 0, 0)))

CHAINS = {
    "rigid-3": (np.array([0.4, 0.35, 0.3]), None, 0.0, 0.0),
    "flex-middle-3": (np.array([0.4, 0.35, 0.3]), [1], 0.04, 0.1),
    "rigid-4": (np.array([0.3, 0.5, 0.2, 0.25]), None, 0.0, 0.0),
    "flex-4": (np.array([0.3, 0.5, 0.2, 0.25]), [1, 3], 0.03, 0.08),
}


@pytest.mark.parametrize("case", sorted(CHAINS))
def test_redundant_chains_satisfy_the_optimality_conditions(case):
    lengths, flex, w_scale, s_scale = CHAINS[case]
    n = lengths.size
    rng = np.random.default_rng(10 + n + (flex is not None))
    theta_prev, targets, w, s = _problem(rng, lengths, 24, w_scale, s_scale, flex=flex)
    out = _ik(theta_prev, targets, lengths, w, s)
    assert np.all(out.converged)
    theta = np.asarray(out.theta)
    # Constraint: the tip, evaluated independently, within the stopping tolerance tol·ΣL (plus
    # one ulp of 1 m for evaluating it in another order).
    residual = np.linalg.norm(np.asarray(ck.tip_position(theta, lengths, w, s)) - targets, axis=-1)
    assert np.max(residual) <= TOL * lengths.sum() + 1e-15
    np.testing.assert_allclose(out.residual, residual, rtol=0, atol=1e-15)
    # First order: θ − θ_prev lies in the row space of J (the gradient of ½‖θ − θ_prev‖² is a
    # combination of the constraint gradients), i.e. its null-space projection vanishes. The
    # solver stops at 1e-12 rad; 1e-9 leaves room for J from jacfwd vs the solver's analytic J.
    jac = np.asarray(_jacobian(theta, lengths, w, s))  # (K, 2, n)
    g = theta - theta_prev
    for i in range(len(theta)):
        _, sv, vh = np.linalg.svd(jac[i])
        assert sv[-1] > 1e-3  # regular points: the null space is well defined
        null = vh[2:]
        assert np.linalg.norm(null @ g[i]) <= 1e-9
    # Second order (a local minimum): moving along the self-motion by ±1e-2 rad in each null
    # direction and re-projecting onto the constraint does not decrease ‖θ − θ_prev‖². The
    # increase is ~ε²/2 · (reduced Hessian), measured ≥ 2.6e-5; 1e-13 is rounding of ‖θ − θ_prev‖².
    f0 = np.sum(g * g, axis=-1)
    for direction in range(n - 2):
        z = np.stack([np.linalg.svd(jac[i])[2][2 + direction] for i in range(len(theta))])
        for eps in (1e-2, -1e-2):
            moved = np.asarray(_reproject_all(theta + eps * z, targets, lengths, w, s))
            back = np.linalg.norm(np.asarray(ck.tip_position(moved, lengths, w, s)) - targets,
                                  axis=-1)
            assert np.max(back) < 1e-13  # it is back on the constraint
            f1 = np.sum((moved - theta_prev) ** 2, axis=-1)
            assert np.all(f1 >= f0 - 1e-13), np.min(f1 - f0)
            assert np.min(np.linalg.norm(moved - theta, axis=-1)) > 5e-3  # and it did move
    # Lagrangian-Hessian SQP: quadratic convergence (measured ≤ 8 steps, mean 4.8, from θ_prev).
    assert int(np.max(out.iterations)) <= 15


def test_broadcasting_and_float32():
    lengths = np.array([0.4, 0.35, 0.3])
    theta_prev = np.array([0.2, 0.9, 1.0])
    targets = np.array([[0.5, 0.5], [0.3, 0.6], [-0.2, 0.7]])
    out = cik.min_displacement_ik(theta_prev, targets, lengths)  # one θ_prev, three targets
    assert out.theta.shape == (3, 3) and out.residual.shape == (3,)
    assert np.all(out.converged)
    for i in range(3):  # the broadcast call equals the one-point calls (vmap: same arithmetic)
        one = _ik(theta_prev, targets[i], lengths, np.zeros(3), np.zeros(3))  # zeros: rigid
        np.testing.assert_allclose(out.theta[i], one.theta, rtol=0, atol=1e-14)
    f32 = cik.min_displacement_ik(theta_prev.astype(np.float32), targets.astype(np.float32),
                                  lengths)
    assert f32.theta.dtype == jnp.float32 and np.all(f32.converged)
    # float32 stops at tol = 2e-5 rad (tip 2e-5·ΣL): the float64 answer within a few tol.
    np.testing.assert_allclose(f32.theta, out.theta, rtol=0, atol=1e-4)


@pytest.mark.parametrize(
    ("lengths", "target"),
    [([0.4, 0.35, 0.3], (1.5, 0.2)),  # beyond the outer radius 1.05 m
     ([0.3, 0.5, 0.2, 0.25], (3.0, -1.0)),
     ([1.0, 0.2, 0.3], (0.1, 0.1)),  # inside the hole of radius 0.5 m
     ([1.0, 0.2, 0.3], (0.0, 0.0))],  # at the base, in the hole
)
def test_unreachable_target_gives_the_closest_tip_and_not_converged(lengths, target):
    lengths = np.array(lengths)
    zeros = np.zeros(lengths.size)
    out = _ik(np.array([0.1, 0.2, 0.3, 0.4])[: lengths.size], np.array(target), lengths, zeros,
              zeros)
    assert not bool(out.converged)
    inner, outer = cik.reach_annulus(lengths)
    dist = math.hypot(*target)
    gap = max(dist - outer, inner - dist)
    # The arm outstretched (folded) towards the target: Levenberg–Marquardt at a singular
    # configuration converges slowly (measured 4e-6 .. 1.5e-5 m after the default 100 steps);
    # before the fix this case cycled at a bent arm 0.14 m further than the closest tip.
    assert gap <= float(out.residual) <= gap + 1e-4


# --- (c) the path chain equals a loop of point solves --------------------------------------


def test_min_displacement_chain_equals_a_loop_of_point_solves():
    chain = Chain((Link(0.4), Link(0.35, EI=2.0, rho=0.5), Link(0.3)))
    lengths = chain.lengths
    times = np.linspace(0.0, 1.0, 12)
    model = make_chain_deflection(chain, delta0=0.03)
    end_w, end_s = (np.asarray(a) for a in end_deflection(model, times))
    angle = np.linspace(0.3, 1.6, 12)
    targets = np.stack([0.7 * np.cos(angle), 0.7 * np.sin(angle)], axis=-1)
    theta0 = np.array([0.0, 0.8, 0.9])
    path = cik.min_displacement_chain(theta0, targets, lengths, end_w, end_s)
    assert path.theta.shape == (12, 3) and path.dj.shape == (12,)
    assert np.all(path.converged)
    prev = theta0
    for k in range(12):
        one = _ik(prev, targets[k], lengths, end_w[k], end_s[k])
        # scan and vmap compile the same iteration; 1e-12 rad allows a reordered reduction.
        np.testing.assert_allclose(path.theta[k], one.theta, rtol=0, atol=1e-12)
        assert int(path.iterations[k]) == int(one.iterations)
        np.testing.assert_allclose(path.dj[k], np.sum((np.asarray(one.theta) - prev) ** 2),
                                   rtol=1e-10)
        prev = np.asarray(one.theta)
    # The checked entry point: numpy float64, the same numbers.
    checked = cik.solve_chain_ik(theta0, targets, lengths, end_w, end_s)
    assert isinstance(checked.theta, np.ndarray) and checked.theta.dtype == np.float64
    np.testing.assert_allclose(checked.theta, path.theta, rtol=0, atol=1e-12)


# --- (d) solve_chain_ik errors ----------------------------------------------------------------

L3 = [0.4, 0.35, 0.3]
TH3 = [0.1, 0.2, 0.3]


def test_out_of_reach_names_the_point_and_the_annulus():
    with pytest.raises(ValueError, match=(
        r"^path point 1 at \(1.3, 0.2\) m is out of reach: distance 1.31529 m from the base, "
        r"outside the reachable annulus \[0, 1.05\] m; the closest tip is 0.2\d+ m away; "
        r"2 of 3 points did not converge$"
    )):
        cik.solve_chain_ik(TH3, [[0.5, 0.5], [1.3, 0.2], [2.0, 2.0]], L3)
    # Inside the hole of a long first link, with that point's end deflections in the annulus.
    with pytest.raises(ValueError, match=(
        r"^path point 1 at \(0.1, 0.1\) m is out of reach: distance 0.141421 m from the base, "
        r"outside the reachable annulus \[0.465153, 1.54482\] m \(with that point's end "
        r"deflections\); .*1 of 2 points did not converge$"
    )):
        cik.solve_chain_ik([1.0, 0.2, 0.3], [[0.5, 0.5], [0.1, 0.1]], [1.0, 0.2, 0.3],
                           end_w=[[0, 0, 0], [0.1, 0.1, 0.1]])
    # Reachable but stopped short: it says so (not "out of reach") and names max_iter.
    with pytest.raises(ValueError, match=r"^path point 0 at \(0.5, 0.5\) m is not solved: distance "
                                         r"0.707107 m is inside the reachable annulus \[0, 1.05\] "
                                         r"m but after 1 iterations .* raise max_iter=1\)"):
        cik.solve_chain_ik(TH3, [[0.5, 0.5]], L3, max_iter=1)


@pytest.mark.parametrize(
    ("kwargs", "error", "match"),
    [
        ({"theta0": [0.1, 0.2]}, ValueError,
         r"^theta0 must be a finite array of shape \(3,\) \(rad\); got shape \(2,\)$"),
        ({"theta0": [0.1, 0.2, math.nan]}, ValueError,
         r"^theta0 must be a finite array of shape \(3,\) \(rad\); theta0\[2\] is nan$"),
        ({"targets": [[0.5, math.inf]]}, ValueError,
         r"^targets must be a finite array of shape \(N, 2\) \(m\); targets\[0, 1\] is inf$"),
        ({"targets": [0.5, 0.5]}, ValueError,
         r"^targets must be a finite array of shape \(N, 2\) \(m\); got shape \(2,\)$"),
        ({"targets": np.zeros((0, 2))}, ValueError, r"^targets must hold at least one path point"),
        ({"lengths": [0.4, -0.35, 0.3]}, ValueError,
         r"^lengths must be n >= 2 positive link lengths \(m\)"),
        ({"lengths": [0.4]}, ValueError, r"^lengths must be n >= 2 positive link lengths \(m\)"),
        ({"lengths": [[0.4, 0.3]]}, ValueError, r"^lengths must be a finite array of shape \(N,\)"),
        ({"end_w": [[0.0, 0.0]]}, ValueError,
         r"^end_w must be a finite array of shape \(1, 3\) \(m\); got shape \(1, 2\)$"),
        ({"end_slope": [[0.0, math.nan, 0.0]]}, ValueError,
         r"^end_slope must be a finite array of shape \(1, 3\) \(rad\); end_slope\[0, 1\] is nan$"),
        ({"end_slope": "abc"}, TypeError, r"^end_slope must be a finite array of shape \(1, 3\)"),
        ({"tol": -1.0}, ValueError, r"^tol must be a positive finite number in rad, got -1.0$"),
        ({"max_iter": 0}, ValueError, r"^max_iter must be an integer >= 1, got 0$"),
    ],
)
def test_bad_input_names_the_argument(kwargs, error, match):
    args = {"theta0": TH3, "targets": [[0.5, 0.5]], "lengths": L3} | kwargs
    theta0, targets, lengths = (args.pop(k) for k in ("theta0", "targets", "lengths"))
    with pytest.raises(error, match=match):
        cik.solve_chain_ik(theta0, targets, lengths, **args)


# --- (e) the reach annulus ---------------------------------------------------------------------


def test_reach_annulus_closed_form():
    # [max(0, 2 max L − ΣL), ΣL]: exact sums of short decimals (1e-15 m).
    inner, outer = cik.reach_annulus([0.4, 0.35, 0.3])
    np.testing.assert_allclose([inner, outer], [0.0, 1.05], rtol=0, atol=1e-15)
    inner, outer = cik.reach_annulus([1.0, 0.2, 0.3])
    np.testing.assert_allclose([inner, outer], [0.5, 1.5], rtol=0, atol=1e-15)
    inner, outer = cik.reach_annulus([0.5, 0.75])  # two links: [|L1 − L2|, L1 + L2]
    np.testing.assert_allclose([inner, outer], [0.25, 1.25], rtol=0, atol=1e-15)
    # With end deflections, each link is a rigid segment √(L² + w²), one annulus per row.
    inner, outer = cik.reach_annulus([1.0, 0.2, 0.3], [[0.0, 0.0, 0.0], [0.1, 0.0, 0.0]])
    le = math.hypot(1.0, 0.1)
    np.testing.assert_allclose(inner, [0.5, 2 * le - (le + 0.5)], rtol=0, atol=1e-15)
    np.testing.assert_allclose(outer, [1.5, le + 0.5], rtol=0, atol=1e-15)
    # ... and a deflected two-link chain's annulus is the analytic oracle's [|L1 − Le|, L1 + Le].
    le2 = math.hypot(0.75, 0.05)
    inner, outer = cik.reach_annulus([0.5, 0.75], [0.0, 0.05])
    np.testing.assert_allclose([inner, outer], [le2 - 0.5, 0.5 + le2], rtol=0, atol=1e-15)
