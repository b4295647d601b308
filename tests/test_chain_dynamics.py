"""The coupled simulator of chains (flexgps.physics.chain_dynamics, DESIGN §9–10).

(a) the paper's (rigid, flexible) chain against the two-link simulator; (b) a 3-link chain with a
flexible middle link: its T's energy is conserved with the joints held and ζ = 0, and a moving
simulation equals an independent solve (SciPy's not-a-knot spline, a separate finer RK4 and
``expm`` on Lagrange's equations of the exact T by classical autodiff, linearised in the
deflection as the model);
(c) a rigid chain: no deflection, the chain kinematics' tip, rigid-rod torques; (d) bad input.
Tolerances are stated and justified where they are asserted.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scipy.interpolate import CubicSpline
from scipy.linalg import expm

from flexgps.physics import _chain_energy, chain_dynamics, dynamics
from flexgps.physics.arm import Arm
from flexgps.physics.chain import Chain, Link
from flexgps.physics.chain_kinematics import tip_position


def _min_jerk(s):
    return 10 * s**3 - 15 * s**4 + 6 * s**5


def _peak_err(a, b):
    return float(np.max(np.abs(np.asarray(a) - np.asarray(b))))


# ----------------------------------------------------------------------------------------------
# (a) the paper's chain is the two-link model


def test_paper_chain_equals_the_two_link_simulator():
    """Same grid, the same modal rows integrated by the same RK4: they differ by rounding and by
    the quadrature of the tables (both converged to ~1e-15 relative), which a stable RK4 does
    not amplify (N·ε ≈ 2000 · 2.2e-16 relative). Measured: w 1.4e-16 m of a 4.4 mm peak,
    torque 4e-15 N·m of 0.27. Bounds: 1e-12 m (1e-9 of the peak) and 1e-10 of the peak torque.
    ``to_chain`` makes the Arm's default link-1 mass ρ·L1 explicit; the default arm is used."""
    arm = Arm()
    t = np.linspace(0.0, 1.2, 61)
    s = _min_jerk(t / 1.2)
    theta = np.stack([0.5 - 0.6 * s, 1.0 * s], -1)
    ref = dynamics.simulate(arm, t, theta, settle=0.5)
    sim = chain_dynamics.simulate_chain(arm.to_chain(), t, theta, settle=0.5, torques=True)
    assert sim.t.shape == ref.t.shape and sim.flexible == (1,)
    assert sim.t[sim.stop] == pytest.approx(1.2)
    np.testing.assert_allclose(sim.t, ref.t, rtol=0, atol=1e-14)
    np.testing.assert_allclose(sim.theta, ref.theta, rtol=0, atol=1e-14)
    assert _peak_err(sim.end_w[:, 1], ref.w_tip) <= 1e-12
    assert float(np.max(np.abs(ref.w_tip))) > 3e-3  # the move bends the link
    assert _peak_err(sim.eta, ref.eta) <= 1e-12
    assert _peak_err(sim.link_eta(1), ref.eta) <= 1e-12
    assert _peak_err(sim.tip, ref.tip) <= 1e-12
    assert _peak_err(sim.torque, ref.torque) <= 1e-10 * float(np.max(np.abs(ref.torque)))
    assert np.all(sim.end_w[:, 0] == 0) and np.all(sim.end_slope[:, 0] == 0)
    np.testing.assert_allclose(sim.joints[:, -1], sim.tip, rtol=0, atol=0)


# ----------------------------------------------------------------------------------------------
# (b) three links, flexible middle link: energy and an independent solve

CHAIN3 = Chain((
    Link(0.25, mass=0.2),
    Link(0.5, EI=2.0, rho=0.5, modes=2, damping=0.0),
    Link(0.75, EI=2.4507, rho=0.5, modes=2, damping=0.0),
))
T3 = np.linspace(0.0, 1.0, 21)
SETTLE3 = 2.0
OMEGA_DT3 = 0.05  # fine enough that RK4's own error is below the asserted tolerances
ETA0 = np.array([2e-3, -5e-4, 1.5e-3, 3e-4])  # √kg·m: ~8 mm and ~6 mm at the links' ends


def _theta3(t):
    """A small move with non-zero start and stop rates (the velocity jumps act), rad."""
    a, b = np.array([0.08, -0.12, 0.1]), np.array([0.01, 0.02, -0.016])
    return 0.2 + a * t[:, None] + b * np.sin(2 * np.pi * t[:, None])


@pytest.fixture(scope="module")
def sim3():
    """One batched run: [0] joints held at θ(0) from ETA0, [1] the move from rest, undeformed."""
    theta = np.stack([np.tile(_theta3(T3)[:1], (T3.shape[0], 1)), _theta3(T3)])
    eta0 = np.stack([ETA0, np.zeros(4)])
    dt = chain_dynamics.step_size(CHAIN3, OMEGA_DT3)
    return chain_dynamics.simulate_chain(CHAIN3, T3, theta, dt=dt, settle=SETTLE3, eta0=eta0)


def _rk4_energy_factor(h):
    return (1 - h**2 / 2 + h**4 / 24) ** 2 + (h - h**3 / 6) ** 2


def test_held_joints_conserve_the_energy_of_T(sim3):
    """ζ = 0, joints held, η0 ≠ 0: T (the model's, :func:`_chain_energy.kinetic`: the nested-jvp
    truncation, not the simulator's path) + V is constant up to RK4's energy factor: each
    normal mode loses 1 − |R(iω dt)|² per step, so over N steps |E/E0 − 1| <= 1 − |R(iω_max
    dt)|^{2N} with ω_max the coupled system's highest frequency (183 rad/s, h = 0.052: 2.8e-6
    over 10 620 steps, 3 s: 2.3 periods of the lowest, 4.8 rad/s; measured 4.4e-7). The modes
    of the middle link are coupled to the last link's through M_ηη (checked non-zero)."""
    model = jax.tree.map(jnp.asarray, chain_dynamics.chain_model(CHAIN3))
    theta, eta, eta_d = sim3.theta[0], sim3.eta[0], sim3.eta_dot[0]
    assert np.all(sim3.theta_dot[0] == 0)
    q = np.concatenate([theta, eta], axis=1)[::10]
    qd = np.concatenate([np.zeros_like(theta), eta_d], axis=1)[::10]
    energy = jax.jit(jax.vmap(lambda a, b: _chain_energy.kinetic(model, a, b)
                              + _chain_energy.potential(model, a)))(q, qd)
    energy = np.asarray(energy)
    mass = np.asarray(chain_dynamics.modal_mass(model, jnp.asarray(theta[0])))
    assert np.max(np.abs(mass[:2, 2:])) > 0.05  # the middle link carries the last one
    stiff = np.asarray(_chain_energy.stiffness(model, jnp.float64))
    omega_max = np.sqrt(np.max(np.linalg.eigvals(np.linalg.solve(mass, np.diag(stiff))).real))
    omega_max, dt = float(omega_max), float(sim3.t[0, 1] - sim3.t[0, 0])
    steps = sim3.t.shape[1] - 1
    bound = 1 - _rk4_energy_factor(omega_max * dt) ** steps
    drift = np.max(np.abs(energy / energy[0] - 1))
    assert drift <= bound + 1e-12, (drift, bound)
    assert drift <= 2e-6
    assert energy[0] > 1e-5 and np.ptp(sim3.end_w[0][:, 1]) > 5e-3  # it does vibrate
    assert np.all(sim3.end_w[0][:, 0] == 0)


CHUNK = 2048  # nodes per call of the reference rows (one compiled shape)


def _reference(model):
    """(rows, jump), jitted. rows: (θ, θ̇, θ̈) (N, n) ↦ (M_ηη, r0, R) with the modal rows
    r0 + R(η, η̇) + M_ηη η̈ = 0, Lagrange's equations of the exact T by classical autodiff
    (grad, jvp) linearised at η = η̇ = η̈ = 0. jump: Δη̇ of a joint-rate jump Δθ̇ with ∂T/∂η̇
    continuous, p_η(θ, η; (Δθ̇, 0)) linearised in η, given M_ηη(θ)."""
    n, m = model.n, model.modes
    t_exact = _chain_energy.kinetic_exact
    k2 = _chain_energy.stiffness(model, jnp.float64)
    damp = _chain_energy.damping(model, jnp.float64)

    def residual(th, thd, thdd, z):
        q, qd = jnp.concatenate([th, z[:m]]), jnp.concatenate([thd, z[m:2 * m]])
        qdd = jnp.concatenate([thdd, z[2 * m:]])
        dp = jax.jvp(lambda a, b: jax.grad(t_exact, 2)(model, a, b), (q, qd), (qd, qdd))[1]
        f = dp - jax.grad(t_exact, 1)(model, q, qd)
        return f[n:] + k2 * z[:m] + damp * z[m:2 * m]

    def one(th, thd, thdd):
        zero = jnp.zeros((3 * m,))
        jac = jax.jacfwd(lambda z: residual(th, thd, thdd, z))(zero)
        return jac[:, 2 * m:], residual(th, thd, thdd, zero), jac[:, :2 * m]

    batch = jax.jit(jax.vmap(one))

    def rows(th, thd, thdd):
        size = th.shape[0]
        pad = -size % CHUNK
        args = [np.concatenate([v, np.repeat(v[-1:], pad, axis=0)]) for v in (th, thd, thdd)]
        parts = [batch(*(jnp.asarray(v[i:i + CHUNK]) for v in args))
                 for i in range(0, size + pad, CHUNK)]
        return tuple(np.concatenate([np.asarray(p[k]) for p in parts])[:size] for k in range(3))

    @jax.jit
    def jump(th, delta, eta, mass):
        def p(e):
            q, v = jnp.concatenate([th, e]), jnp.concatenate([delta, jnp.zeros((m,))])
            return jax.grad(t_exact, 2)(model, q, v)[n:]
        p0, p1 = jax.jvp(p, (jnp.zeros((m,)),), (eta,))
        return -jnp.linalg.solve(mass, p0 + p1)

    return rows, jump


def test_moving_chain_equals_an_independent_solve(sim3):
    """The move (jumps at the start and the stop, 0.3 s of the hold) against the reference rows
    on SciPy's not-a-knot spline, integrated by a separate RK4 on the same grid and the hold
    exactly (``expm``: constant coefficients). During the move it is the same discretisation
    of the same equations: what remains is rounding (N·ε ≈ 3540 · 2.2e-16 relative; measured
    5e-15 of the peak η, bound 1e-11). Over the hold it is RK4's error against the exact flow,
    phase ~h⁵/120 per step (measured 5e-8 of the peak η, 3e-9 of the middle link's peak end
    deflection (2 cm); bound 3e-7). (In development the simulator also converged at order 4 to
    DOP853 at rtol 1e-11: 3.0e-7 of the peak η at this step, 1.9e-8 at half of it.)"""
    model = jax.tree.map(jnp.asarray, chain_dynamics.chain_model(CHAIN3))
    m = model.modes
    rows, jump = _reference(model)
    spline = CubicSpline(T3, _theta3(T3), bc_type="not-a-knot")
    sim_t = sim3.t[1]
    stop, hold = sim3.stop, int(round(0.3 / (sim_t[1] - sim_t[0])))
    assert sim_t[stop] == pytest.approx(T3[-1])

    sub = 1
    h, n_ref = (sim_t[1] - sim_t[0]) / sub, sub * stop
    nodes = 0.5 * h * np.arange(2 * n_ref + 1)  # each step's start, middle, end
    th_end, zero = _theta3(T3)[-1], np.zeros(3)
    joint = [np.concatenate([spline(nodes, d), held[None]])
             for d, held in enumerate((th_end, zero, zero))]  # + the hold
    mass, r0, lin = rows(*joint)
    sol = -np.linalg.solve(mass, np.concatenate([r0[..., None], lin], axis=-1))
    a, lin = sol[..., 0], sol[..., 1:]  # η̈ = a + L(η, η̇) at each node
    y = np.concatenate([np.zeros(m), np.asarray(jump(joint[0][0], spline(0.0, 1), np.zeros(m),
                                                     mass[0]))])

    def slope(j, y):
        return np.concatenate([y[m:], a[j] + lin[j] @ y])

    out = [y]
    for i in range(n_ref):
        k1 = slope(2 * i, y)
        k2 = slope(2 * i + 1, y + 0.5 * h * k1)
        k3 = slope(2 * i + 1, y + 0.5 * h * k2)
        y = y + h / 6 * (k1 + 2 * k2 + 2 * k3 + slope(2 * i + 2, y + h * k3))
        if (i + 1) % sub == 0:
            out.append(y)
    y = y + np.concatenate([np.zeros(m), np.asarray(jump(th_end, -spline(T3[-1], 1), y[:m],
                                                         mass[-1]))])
    assert np.max(np.abs(a[-1])) < 1e-12  # held: no forcing
    field = np.block([[np.zeros((m, m)), np.eye(m)], [lin[-1]]])
    out += [expm(field * (sim_t[stop + j] - sim_t[stop])) @ y for j in range(1, hold + 1)]
    eta_ref = np.stack(out)[:, :m]
    eta = sim3.eta[1][: stop + hold + 1]
    w_ref = eta_ref[:, :2] @ np.asarray(model.links[1].end)
    w = sim3.end_w[1][: stop + hold + 1, 1]
    peak, peak_w = float(np.max(np.abs(eta_ref))), float(np.max(np.abs(w_ref)))
    assert peak > 1e-3 and peak_w > 1e-2
    move = slice(0, stop + 1)
    assert _peak_err(eta[move], eta_ref[move]) <= 1e-11 * peak
    assert _peak_err(w[move], w_ref[move]) <= 1e-11 * peak_w
    assert _peak_err(eta, eta_ref) <= 3e-7 * peak
    assert _peak_err(w, w_ref) <= 3e-7 * peak_w


# ----------------------------------------------------------------------------------------------
# (c) a rigid chain


def _rod_torques(masses, lengths, th, thd, thdd):
    """Lagrange's equations of uniform rods (centre velocity and mL²/12 about it), by autodiff."""
    masses, lengths = jnp.asarray(masses), jnp.asarray(lengths)

    def kinetic(q, qd):
        phi, rate = jnp.cumsum(q), jnp.cumsum(qd)
        de = jnp.stack([-jnp.sin(phi), jnp.cos(phi)], -1) * rate[:, None]  # d/dt e(φ_j)
        joints = jnp.cumsum(lengths[:, None] * de, axis=0) - lengths[:, None] * de
        centre = joints + 0.5 * lengths[:, None] * de
        return 0.5 * jnp.sum(masses * jnp.sum(centre**2, -1)) + jnp.sum(
            masses * lengths**2 / 24.0 * rate**2)

    def forces(q, qd, qdd):
        dp = jax.jvp(lambda a, b: jax.grad(kinetic, 1)(a, b), (q, qd), (qd, qdd))[1]
        return dp - jax.grad(kinetic, 0)(q, qd)

    return np.asarray(jax.vmap(forces)(jnp.asarray(th), jnp.asarray(thd), jnp.asarray(thdd)))


def test_rigid_chain_has_no_deflection_and_the_kinematic_tip():
    """Exact to rounding: no modes (M = 0), the tip is the chain kinematics of the time law,
    which passes through the samples (1e-12 m); the torques are rigid rods' (the two-point
    Gauss rule is exact for a rod: 1e-10 of the peak)."""
    chain = Chain((Link(0.4, mass=0.3), Link(0.3, mass=0.2), Link(0.2, mass=0.1)))
    t = np.linspace(0.0, 1.0, 11)
    theta = np.stack([0.3 + np.sin(t), -0.5 * t**2, 0.2 + t], -1)
    sim = chain_dynamics.simulate_chain(chain, t, theta, settle=0.1, torques=True)
    assert sim.eta.shape == (sim.t.shape[0], 0) and sim.flexible == ()
    assert np.all(sim.end_w == 0) and np.all(sim.end_slope == 0)
    assert sim.t[1] - sim.t[0] == pytest.approx(chain_dynamics.RIGID_DT)
    at = np.searchsorted(sim.t, t - 1e-9)
    lengths = jnp.asarray(chain.lengths)
    tip = np.asarray(jax.vmap(lambda th: tip_position(th, lengths))(jnp.asarray(theta)))
    np.testing.assert_allclose(sim.tip[at], tip, rtol=0, atol=1e-12)
    np.testing.assert_allclose(sim.theta[at], theta, rtol=0, atol=1e-12)
    assert np.all(sim.tip[sim.stop:] == sim.tip[-1])  # held
    ref = _rod_torques([0.3, 0.2, 0.1], chain.lengths, sim.theta, sim.theta_dot, sim.theta_ddot)
    assert _peak_err(sim.torque, ref) <= 1e-10 * float(np.max(np.abs(ref)))


# ----------------------------------------------------------------------------------------------
# (d) bad input: one clear error, before anything is traced

_K = T3.shape[0]
_GOOD = np.zeros((_K, 3))
_NAN = _GOOD.copy()
_NAN[3, 1] = np.nan
_BAD = [
    (dict(chain=Arm()), TypeError, r"chain must be a flexgps Chain .*got Arm\("),
    (dict(chain=CHAIN3.links), TypeError, r"chain must be a flexgps Chain"),
    (dict(theta=np.zeros((_K, 2))), ValueError, r"theta must be .*k = 21 .*n = 3 .*\(21, 2\)"),
    (dict(theta=np.zeros((3, _K))), ValueError, r"theta must be .*got shape \(3, 21\)"),
    (dict(theta=np.zeros((2, 2, _K, 3))), ValueError, r"theta must be .*\(2, 2, 21, 3\)"),
    (dict(theta=_NAN), ValueError, r"theta\[3, 1\] must be finite \(rad\), got nan"),
    (dict(theta="abc"), TypeError, r"theta must be a real array .*'abc'"),
    (dict(theta=[[0.0, 1.0], [2.0]]), TypeError, r"theta must be a real array"),
    (dict(t=np.where(T3 == T3[2], np.inf, T3)), ValueError,
     r"t\[2\] must be finite \(s\), got inf"),
    (dict(t=T3[::-1]), ValueError, r"t must be strictly increasing, got t\[0\] = 1.0"),
    (dict(t=[0.0]), ValueError, r"t must be a \(k,\) array of k >= 2"),
    (dict(dt=1e-8), ValueError, r"steps exceeds MAX_STEPS = 5000000"),
    (dict(dt=-1.0), ValueError, r"dt must be .*positive"),
    (dict(settle=np.nan), ValueError, r"settle must be"),
    (dict(eta0=np.zeros(3)), ValueError, r"eta0 must be a finite array of shape \(4,\)"),
    (dict(eta0=np.full(4, np.inf)), ValueError, r"eta0 must be a finite array"),
    (dict(jumps="yes"), TypeError, r"jumps must be a bool"),
]


@pytest.mark.parametrize(("change", "error", "match"), _BAD)
def test_bad_input_is_one_clear_error_before_tracing(monkeypatch, change, error, match):
    def traced(*args, **kwargs):
        raise AssertionError("simulate_chain traced before validating")

    monkeypatch.setattr(chain_dynamics, "_run", traced)
    monkeypatch.setattr(chain_dynamics, "_run_batch", traced)
    args = dict(chain=CHAIN3, t=T3, theta=_GOOD)
    args.update(change)
    rest = {k: v for k, v in args.items() if k not in ("chain", "t", "theta")}
    with pytest.raises(error, match=match):
        chain_dynamics.simulate_chain(args["chain"], args["t"], args["theta"], **rest)


def test_step_size_and_grid():
    """The default step resolves every flexible link's highest mode (ω_max·dt = 0.5)."""
    omega = max(float(np.max(w)) for w in CHAIN3.natural_frequencies().values())
    assert chain_dynamics.step_size(CHAIN3) == pytest.approx(0.5 / omega, rel=1e-12)
    g = chain_dynamics.chain_grid(CHAIN3, T3, settle=0.25)
    assert g.step <= 0.5 / omega and g.n_motion % (T3.shape[0] - 1) == 0
    assert g.n_settle == int(np.ceil(0.25 / g.step - 1e-9))
