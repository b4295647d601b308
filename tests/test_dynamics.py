"""The coupled rigid–flexible model and the simulator (flexgps.physics.dynamics, DESIGN §9).

Closed forms (quasi-static deflections, rigid two-link torques, the hand-derived mass matrix and
velocity terms, the kinetic energy by quadrature of ½ρ|Ṙ|²), the integrator's own error law
(energy factor |R(iωdt)|² per step, order 4) and an independent SciPy reference, each with its
tolerance stated where it is asserted.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.interpolate import CubicSpline

from flexgps.physics import dynamics
from flexgps.physics.arm import Arm
from flexgps.physics.beam import gauss_legendre, shapes_np

RHO, L1, L2, EI = 0.5, 0.5, 0.75, 2.4507
LOADED = dict(payload_mass=0.1, payload_inertia=1e-3, link1_mass=0.4, hub_mass=0.2)
LOADED_ARM = Arm(modes=4, hub_inertia=(0.01, 0.002), **LOADED)


def _min_jerk(s):
    return 10 * s**3 - 15 * s**4 + 6 * s**5


# ----------------------------------------------------------------------------------------------
# The model


def test_quasi_static_modal_sums_with_four_modes():
    """η_i = F_i/ω_i², w = Σφ̂_i(L2)η_i, against the cantilever's static deflections."""
    for arm in (Arm(modes=4), LOADED_ARM):
        c = dynamics.coefficients(arm)
        mp, jp = arm.payload_mass, arm.payload_inertia
        # distributed load ρxα, tip force m_pL2α, tip moment J_pα (per rad/s² at joint 2)
        rotation = 11 * RHO * L2**5 / (120 * EI) + mp * L2**4 / (3 * EI) + jp * L2**2 / (2 * EI)
        # uniform load ρa, tip force m_pa (per m/s² of transverse base acceleration)
        base = RHO * L2**4 / (8 * EI) + mp * L2**3 / (3 * EI)
        np.testing.assert_allclose(np.sum(c.tip * c.B / c.omega**2), rotation, rtol=5e-3)
        np.testing.assert_allclose(np.sum(c.tip * c.A / c.omega**2), base, rtol=5e-3)
    assert 11 * RHO * L2**5 / (120 * EI) == pytest.approx(4.438e-3, rel=1e-4)
    assert RHO * L2**4 / (8 * EI) == pytest.approx(8.069e-3, rel=1e-4)
    # the Southwell coefficient of mode 1 of a uniform clamped link (DESIGN §9: ≈ 1.19)
    assert dynamics.coefficients(Arm()).H2[0, 0] == pytest.approx(1.1933, abs=1e-4)


def test_autodiff_equals_closed_form_at_random_states():
    rng = np.random.default_rng(3)
    c = jax.tree.map(jnp.asarray, dynamics.coefficients(LOADED_ARM))
    closed = jax.jit(dynamics.closed_form)
    auto = jax.jit(lambda c, q, qd: (dynamics.mass_matrix(c, q), dynamics.velocity_terms(c, q, qd)))
    forces_of = jax.jit(dynamics.generalized_forces)
    for _ in range(5):
        q, qd, qdd = (jnp.asarray(rng.normal(size=6)) for _ in range(3))
        mass, vel = closed(c, q, qd)
        auto_mass, auto_vel = auto(c, q, qd)
        assert float(jnp.max(jnp.abs(auto_mass - mass))) <= 1e-10 * float(jnp.max(jnp.abs(mass)))
        assert float(jnp.max(jnp.abs(auto_vel - vel))) <= 1e-10 * float(jnp.max(jnp.abs(vel)))
        forces = forces_of(c, q, qd, qdd)
        elastic = jnp.concatenate(
            [jnp.zeros(2), c.omega**2 * q[2:] + 2 * c.zeta * c.omega * qd[2:]]
        )
        np.testing.assert_allclose(forces, mass @ qdd + vel + elastic, rtol=1e-10, atol=1e-12)
        assert np.allclose(mass, mass.T, rtol=0, atol=1e-14)


def test_kinetic_energy_is_the_integral_of_half_rho_v_squared():
    """T of the model = ½∫ρ|Ṙ|² + payload + hubs with R = L1e(θ1) + (x+u)e(θ) + wn(θ), to
    second order in η: at deflections of size ε the difference is O(ε³) (< 1e-9 J at ε = 1e-3,
    where a wrong second-order coefficient would show as ~1e-6 J)."""
    arm = LOADED_ARM
    basis, c = arm.modal_basis(), dynamics.coefficients(arm)
    jh1, jh2 = arm.hub_inertia
    xq, wq = gauss_legendre(160, 0.0, L2)
    d1 = shapes_np(basis, xq, 1)
    # C(x_k) = ∫_0^{x_k} φ̂′φ̂′ᵀ by a nested rule, u(x_k) = −½ηᵀC(x_k)η
    inner = []
    for xk in xq:
        xi, wi = gauss_legendre(80, 0.0, xk)
        di = shapes_np(basis, xi, 1)
        inner.append((di * wi[:, None]).T @ di)
    inner = np.array(inner)
    tip_inner = (d1 * wq[:, None]).T @ d1
    phi, phi_tip, slope_tip = shapes_np(basis, xq), c.tip, shapes_np(basis, np.array(L2), 1)

    def quadrature(q, qd):
        th1, th, eta = q[0], q[0] + q[1], q[2:]
        w1, w, eta_d = qd[0], qd[0] + qd[1], qd[2:]
        e, n = np.array([np.cos(th), np.sin(th)]), np.array([-np.sin(th), np.cos(th)])
        v_joint = L1 * w1 * np.array([-np.sin(th1), np.cos(th1)])

        def velocity(x, wx, wdx, u, ud):
            return (
                v_joint[:, None]
                + (x + u) * w * n[:, None]
                + ud * e[:, None]
                + (wdx * n[:, None] - wx * w * e[:, None])
            )

        u = -0.5 * np.einsum("i,kij,j->k", eta, inner, eta)
        ud = -np.einsum("i,kij,j->k", eta, inner, eta_d)
        v = velocity(xq, phi @ eta, phi @ eta_d, u, ud)
        u_tip, ud_tip = -0.5 * eta @ tip_inner @ eta, -(eta @ tip_inner @ eta_d)
        v_tip = velocity(L2, phi_tip @ eta, phi_tip @ eta_d, u_tip, ud_tip)
        link1 = 0.5 * (arm.link1_mass * L1**2 / 3 + jh1) * w1**2
        hub2 = 0.5 * arm.hub_mass * (v_joint @ v_joint) + 0.5 * jh2 * w**2
        payload = 0.5 * arm.payload_mass * float(v_tip[:, 0] @ v_tip[:, 0])
        payload += 0.5 * arm.payload_inertia * (w + slope_tip @ eta_d) ** 2
        return 0.5 * RHO * np.sum(wq * np.sum(v * v, axis=0)) + link1 + hub2 + payload

    rng = np.random.default_rng(5)
    cj = jax.tree.map(jnp.asarray, c)
    q0, qd0 = rng.normal(size=6), rng.normal(size=6)
    diffs = []
    for eps in (2e-3, 1e-3):
        q, qd = q0.copy(), qd0.copy()
        q[2:] *= eps
        qd[2:] *= eps
        model = float(dynamics.kinetic(cj, jnp.asarray(q), jnp.asarray(qd)))
        diffs.append(abs(model - quadrature(q, qd)))
    # measured 3.9e-7 and 4.6e-8 (ratio 8.4: third order); a missing H2 term would be ~1e-5
    assert diffs[1] < 1e-7
    assert 6.0 < diffs[0] / diffs[1] < 10.0


# ----------------------------------------------------------------------------------------------
# The simulator against closed forms


def test_quasi_static_joint2_acceleration_through_the_simulator():
    """θ2 = ½αt² (the spline reproduces it exactly), ζ = 1: w(L2) → −11ρL⁵α/(120EI).

    Sign: w is along link 2's left normal, so a positive (counter-clockwise) acceleration bends
    the tip back, w < 0. θ̇ <= 0.2 rad/s keeps the centrifugal terms below 1e-4 relative.
    """
    alpha = 0.1
    t = np.linspace(0.0, 2.0, 5)
    theta = np.stack([np.full_like(t, 0.3), 0.5 * alpha * t**2], axis=-1)
    sim = dynamics.simulate(Arm(modes=4, damping=1.0), t, theta, settle=0.0)
    np.testing.assert_allclose(sim.theta_ddot[-1], [0.0, alpha], atol=1e-12)
    expected = -11 * RHO * L2**5 / (120 * EI) * alpha
    assert float(sim.w_tip[-1]) == pytest.approx(expected, rel=5e-3)
    assert float(sim.w_tip[-1]) == pytest.approx(expected, rel=5e-4)  # measured 1e-4


def test_quasi_static_base_acceleration_through_the_simulator():
    """θ1 = ½αt², θ2 = −θ1: link 2 keeps its direction while joint 2 accelerates across it."""
    alpha = 0.02
    t = np.linspace(0.0, 2.0, 5)
    th1 = 0.5 * alpha * t**2
    sim = dynamics.simulate(Arm(modes=4, damping=1.0), t, np.stack([th1, -th1], -1), settle=0.0)
    th1, th2 = np.asarray(sim.theta[-1])
    rate, accel = np.asarray(sim.theta_dot[-1, 0]), np.asarray(sim.theta_ddot[-1, 0])
    across = L1 * (accel * np.cos(th2) + rate**2 * np.sin(th2))  # p̈_J2 · n(θ)
    expected = -RHO * L2**4 / (8 * EI) * across
    assert float(sim.w_tip[-1]) == pytest.approx(expected, rel=5e-3)


def _rk4_energy_factor(h):
    """|R(ih)|² of classical RK4 on y″ = −ω²y, h = ω·dt: the energy factor of one step."""
    return (1 - h**2 / 2 + h**4 / 24) ** 2 + (h - h**3 / 6) ** 2


def _modal_energy(sim, omega):
    eta, eta_d = np.asarray(sim.eta), np.asarray(sim.eta_dot)
    return 0.5 * (eta_d**2 + omega**2 * eta**2)  # (T, m), per mode


T_MOVE = np.linspace(0.0, 1.0, 11)


def test_undamped_modal_energy_is_conserved_after_the_stop():
    """ζ = 0, joints held: each mode's energy changes only by RK4's factor |R(iω_i dt)|² per step
    (1e-9 relative); the total stays within the stated bound 1 − |R(iω_max dt)|^{2N}."""
    arm = Arm(damping=0.0)
    omega = arm.natural_frequencies()
    theta = np.stack([0.4 * _min_jerk(T_MOVE), -0.8 * _min_jerk(T_MOVE)], -1)
    sim = dynamics.simulate(arm, T_MOVE, theta, settle=1.0)
    dt = float(sim.t[1] - sim.t[0])
    stop = int(np.argmin(np.abs(np.asarray(sim.t) - 1.0)))
    energy = _modal_energy(sim, omega)[stop:]
    k = np.arange(energy.shape[0])[:, None]
    predicted = energy[0] * _rk4_energy_factor(omega * dt) ** k
    np.testing.assert_allclose(energy, predicted, rtol=1e-9, atol=1e-12 * energy[0].sum())
    total = energy.sum(axis=1)
    bound = 1 - _rk4_energy_factor(omega.max() * dt) ** (energy.shape[0] - 1)
    assert np.max(np.abs(total / total[0] - 1)) <= bound
    assert total[0] > 1e-6  # the move did excite the link


def test_damped_envelope_decays_at_zeta_omega1():
    zeta = (0.02, 0.05, 0.05)
    arm = Arm(damping=zeta)
    omega1 = arm.natural_frequencies()[0]
    theta = np.tile([0.4, -0.8], (T_MOVE.shape[0], 1))  # held: same program as the test above
    sim = dynamics.simulate(arm, T_MOVE, theta, settle=1.0, eta0=[0.01, 0.0, 0.0])
    eta1, t = np.asarray(sim.eta[:, 0]), np.asarray(sim.t)
    peaks = np.flatnonzero((eta1[1:-1] > eta1[:-2]) & (eta1[1:-1] >= eta1[2:])) + 1
    assert len(peaks) >= 4
    slope = np.polyfit(t[peaks], np.log(eta1[peaks]), 1)[0]
    assert slope == pytest.approx(-zeta[0] * omega1, rel=1e-2)


def test_a_very_stiff_link_gives_the_rigid_two_link_torques():
    """EI × 1e6, heavy damping: the torques are the rigid arm's, with the model's M2, S, I2, J1
    (a uniform rod of mass m1 for link 1, the payload and the hubs as point masses/inertias)."""
    arm = Arm(EI=EI * 1e6, modes=1, damping=1.0, hub_inertia=(0.01, 0.002), **LOADED)
    t = np.linspace(0.0, 0.3, 7)
    s = t / 0.3
    theta = np.stack([0.3 + 0.5 * s**2, 0.2 - 0.4 * s**3], -1)
    sim = dynamics.simulate(arm, t, theta, settle=0.0)
    mp, jp, (jh1, jh2) = arm.payload_mass, arm.payload_inertia, arm.hub_inertia
    J1 = arm.link1_mass * L1**2 / 3 + jh1
    M2 = RHO * L2 + arm.hub_mass + mp
    S = RHO * L2**2 / 2 + mp * L2
    I2 = RHO * L2**3 / 3 + mp * L2**2 + jp + jh2
    (q1, q2), (v1, v2), (a1, a2) = (np.asarray(x).T for x in sim[1:4])
    c2, s2 = np.cos(q2), np.sin(q2)
    tau1 = (J1 + M2 * L1**2 + I2 + 2 * L1 * S * c2) * a1 + (I2 + L1 * S * c2) * a2
    tau1 -= L1 * S * s2 * (2 * v1 * v2 + v2**2)
    tau2 = (I2 + L1 * S * c2) * a1 + I2 * a2 + L1 * S * s2 * v1**2
    late = np.asarray(sim.t) > 0.02  # after the (critically damped) start transient
    rigid = np.stack([tau1, tau2], -1)[late]
    err = np.max(np.abs(np.asarray(sim.torque)[late] - rigid))
    assert err <= 1e-4 * np.max(np.abs(rigid))


# ----------------------------------------------------------------------------------------------
# The integrator


def test_rk4_converges_at_order_four():
    """A single cubic per joint (4 samples), 2 modes, dt = 1/150, 1/300, 1/600 s: the
    differences of successive solutions (max over the common grid) shrink 16-fold (measured
    15.6). The error at one instant is a poor gauge: its leading term can be near a zero."""
    arm = Arm(modes=2)
    t = np.linspace(0.0, 1.0, 4)
    theta = np.stack([0.2 + 0.3 * t + 0.4 * t**2, -0.5 * t + 0.9 * t**3], -1)
    w = {
        k: np.asarray(dynamics.simulate(arm, t, theta, dt=(1 + 1e-7) / (150 * k), settle=0.0).w_tip)
        for k in (1, 2, 4)
    }
    assert [len(w[k]) for k in (1, 2, 4)] == [151, 301, 601]
    d1 = np.max(np.abs(w[1] - w[2][::2]))
    d2 = np.max(np.abs(w[2][::2] - w[4][::4]))
    assert 14.0 < d1 / d2 < 18.0, d1 / d2


def _reference(arm, t, theta, settle, t_eval):
    """The modal ODE of DESIGN §9 (closed form, with the stiffening) by SciPy DOP853."""
    c = dynamics.coefficients(arm)
    spline = CubicSpline(t, theta, bc_type="not-a-knot")
    K, D = c.omega**2, 2 * c.zeta * c.omega
    end = theta[-1]

    def rates(s, moving):
        if moving:
            return spline(s), spline(s, 1), spline(s, 2)
        return end, np.zeros(2), np.zeros(2)

    def rhs(s, y, moving):
        (q1, q2), (v1, v2), (a1, a2) = rates(s, moving)
        eta, eta_d = y[: arm.modes], y[arm.modes :]
        w = v1 + v2
        along = L1 * (a1 * np.sin(q2) - v1**2 * np.cos(q2))  # p̈_J2 · e(θ)
        stiffness = np.diag(K) - w**2 * c.G + w**2 * c.H2 - along * c.H1
        force = -c.B * (a1 + a2) - L1 * c.A * (a1 * np.cos(q2) + v1**2 * np.sin(q2))
        return np.concatenate([eta_d, force - D * eta_d - stiffness @ eta])

    def jump(y, theta_now, delta):  # modal momenta continuous: η̇ += −(u + B)Δθ̇1 − BΔθ̇2
        eta = y[: arm.modes]
        q2 = theta_now[1]
        u = L1 * (np.cos(q2) * c.A - np.sin(q2) * c.H1 @ eta)
        y = y.copy()
        y[arm.modes :] -= (u + c.B) * delta[0] + c.B * delta[1]
        return y

    opts = dict(method="DOP853", rtol=1e-11, atol=1e-13)
    y0 = jump(np.zeros(2 * arm.modes), theta[0], spline(t[0], 1))
    moving = t_eval <= t[-1]
    first = solve_ivp(rhs, (t[0], t[-1]), y0, t_eval=t_eval[moving], args=(True,), **opts)
    y1 = jump(first.y[:, -1], end, -spline(t[-1], 1))
    second = solve_ivp(
        rhs, (t[-1], t[-1] + settle), y1, t_eval=t_eval[~moving], args=(False,), **opts
    )
    eta = np.concatenate([first.y, second.y], axis=1)[: arm.modes].T
    return eta @ c.tip


def test_against_scipy_on_a_fast_move():
    """1.2 s minimum-jerk move of joint 2 by 1 rad (61 samples), 0.5 s settle, 3 modes, ζ = 0.01:
    the RK4 grid (ω_max·dt = 0.5) agrees with DOP853 (rtol 1e-11) to 2e-4 of the peak deflection
    (measured 6e-6: the phase error h⁵/120 per step of mode 3, which carries little of w)."""
    arm = Arm()
    t = np.linspace(0.0, 1.2, 61)
    theta = np.stack([np.full_like(t, 0.5), 1.0 * _min_jerk(t / 1.2)], -1)
    sim = dynamics.simulate(arm, t, theta, settle=0.5)
    times = np.asarray(sim.t)
    ref = _reference(arm, t, theta, 0.5, times)
    err = np.max(np.abs(np.asarray(sim.w_tip) - ref))
    peak = np.max(np.abs(ref))
    assert peak > 0.02  # a fast move: ~30 mm
    assert err <= 2e-4 * peak, (err, peak)


# ----------------------------------------------------------------------------------------------
# Batching, tracing, dtypes


def test_batch_equals_loop_and_no_retrace():
    arm = Arm(modes=2)
    t = np.linspace(0.0, 0.5, 11)
    base = np.stack([0.3 * _min_jerk(t / 0.5), -0.6 * _min_jerk(t / 0.5)], -1)
    thetas = np.stack([base, 1.3 * base, base[::-1]])
    batch = dynamics.simulate(arm, t, thetas, settle=0.2)
    assert batch.w_tip.shape == (3, batch.t.shape[-1])
    for i in range(3):
        one = dynamics.simulate(arm, t, thetas[i], settle=0.2)
        for a, b in zip(batch, one, strict=True):
            if b is None:  # desired and error: the physics knows no path
                assert a is None
                continue
            np.testing.assert_allclose(a[i], b, rtol=1e-10, atol=1e-12 * float(np.max(np.abs(b))))
    mapped = jax.vmap(lambda th: dynamics.simulate(arm, t, th, settle=0.2).w_tip)(thetas)
    np.testing.assert_allclose(mapped, batch.w_tip, rtol=1e-10, atol=1e-15)
    before = sum(dynamics.TRACES.values())
    dynamics.simulate(arm, t, 0.9 * thetas[0], settle=0.2)  # new values, same shapes
    dynamics.simulate(arm.replace(damping=0.05, hub_mass=0.3), t, thetas[1], settle=0.2)
    dynamics.simulate(arm, t, thetas * 1.1, settle=0.2)
    assert sum(dynamics.TRACES.values()) == before


def test_eager_equals_compiled():
    # Under jax.disable_jit the scans run as Python loops (~1 s an RK4 step): 3 steps here.
    arm = Arm(modes=2)
    t = np.linspace(0.0, 0.03, 4)
    theta = np.stack([0.1 * t, -0.5 * t**2], -1)
    compiled = dynamics.simulate(arm, t, theta, settle=0.0, dt=0.01)
    with jax.disable_jit():
        eager = dynamics.simulate(arm, t, theta, settle=0.0, dt=0.01)
    assert eager.t.shape == (4,)
    for a, b in zip(eager, compiled, strict=True):
        if b is not None:  # the same operations, fused differently: round-off of the field
            scale = max(1.0, float(np.max(np.abs(np.asarray(b)))))
            np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-14 * scale)


def test_float32_follows_the_input_dtype():
    arm = Arm(modes=2)
    t = np.linspace(0.0, 0.5, 11)
    theta = np.stack([0.3 * _min_jerk(t / 0.5), -0.6 * _min_jerk(t / 0.5)], -1)
    ref = dynamics.simulate(arm, t, theta, settle=0.2)
    single = dynamics.simulate(arm, t, theta.astype(np.float32), settle=0.2)
    assert single.w_tip.dtype == jnp.float32 and single.torque.dtype == jnp.float32
    peak = float(jnp.max(jnp.abs(ref.w_tip)))
    assert float(jnp.max(jnp.abs(single.w_tip - ref.w_tip))) <= 1e-4 * peak


def test_grid_and_arguments():
    arm = Arm(modes=2)
    t = np.linspace(0.0, 0.5, 11)
    theta = np.zeros((11, 2))
    sim = dynamics.simulate(arm, t, theta, settle=0.2)
    dt = float(sim.t[1] - sim.t[0])
    assert dt <= dynamics.step_size(arm) and arm.natural_frequencies().max() * dt <= 0.5
    knots = np.rint(t / dt)
    np.testing.assert_allclose(knots * dt, t, atol=1e-12)  # uniform samples: knots on the grid
    assert float(sim.t[-1]) >= 0.7 - 1e-12
    np.testing.assert_array_equal(sim.w_tip, 0.0)  # at rest, undeformed, held: nothing moves
    with pytest.raises(ValueError, match=r"theta must have shape \(n, 2\)"):
        dynamics.simulate(arm, t, np.zeros((10, 2)))
    with pytest.raises(ValueError, match="at least 2 samples"):
        dynamics.simulate(arm, t[:1], np.zeros((1, 2)))
    with pytest.raises(ValueError, match="strictly increasing"):
        dynamics.simulate(arm, t[::-1], theta)
    with pytest.raises(ValueError, match=r"eta0 must have shape \(\.\.\., 2\)"):
        dynamics.simulate(arm, t, theta, eta0=[0.0, 0.0, 0.0])
    with pytest.raises(ValueError, match="simulate: settle"):
        dynamics.simulate(arm, t, theta, settle=-1.0)


def test_simulate_a_plan_at_the_top_level():
    import flexgps

    plan = flexgps.plan("paper-line", seed=0, generations=5, points=6)
    via_plan = flexgps.simulate(plan, settle=0.5)
    via_arm = flexgps.simulate(plan.scenario.arm, t=plan.t, theta=plan.theta, settle=0.5)
    np.testing.assert_array_equal(np.asarray(via_plan.w_tip), np.asarray(via_arm.w_tip))
    assert via_plan.t[-1] == pytest.approx(plan.t[-1] + 0.5, abs=1e-9)
    with pytest.raises(TypeError, match="a flexgps.Plan or a flexgps.Arm"):
        flexgps.simulate("paper-line")


def test_the_time_law_is_linear_in_n_and_equals_the_dense_reference():
    from flexgps.physics import _timelaw

    rng = np.random.default_rng(1)
    for n in (2, 3, 4, 5, 9, 51):
        t = np.cumsum(rng.uniform(0.1, 1.0, n))
        y = rng.normal(size=(n, 2))
        law = jax.tree.map(jnp.asarray, _timelaw.system(t))
        got = _timelaw.second_derivatives(jnp.asarray(t), jnp.asarray(y), law)
        dense = _timelaw.not_a_knot_matrix(t) @ y
        np.testing.assert_allclose(got, dense, rtol=1e-12, atol=1e-12 * np.abs(dense).max())
        if n >= 4:  # and SciPy's not-a-knot spline, independently
            ref = CubicSpline(t, y, bc_type="not-a-knot")(t, 2)
            np.testing.assert_allclose(got, ref, rtol=1e-10, atol=1e-10 * np.abs(ref).max())
    # 2e5 knots: O(n) memory (a dense R would need 320 GB)
    t = np.linspace(0.0, 10.0, 200_001)
    y = np.stack([np.sin(t), t**3], -1)
    law = jax.tree.map(jnp.asarray, _timelaw.system(t))
    got = np.asarray(_timelaw.second_derivatives(jnp.asarray(t), jnp.asarray(y), law))
    # A cubic is reproduced, up to the round-off of second differences at h = 5e-5 s:
    # ε·|y|/h² = 2.2e-16 · 1e3 / 2.5e-9 ≈ 1e-4 (rad/s², on values up to 60).
    np.testing.assert_allclose(got[:, 1], 6 * t, atol=1e-3)
    np.testing.assert_allclose(got[1:-1, 0], -np.sin(t[1:-1]), atol=1e-5)
