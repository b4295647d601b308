"""Input shaping (flexgps.planning.shaping): the ZV and ZVD shapers against closed forms, an ODE
solve of the oscillator they are designed for, the convolution by hand, and the coupled model."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.interpolate import CubicSpline

import flexgps
from flexgps.planning import shaping

OMEGA = 13.838  # rad/s, about mode 1 of the paper's link


def _residual_by_ode(s: shaping.Shaper, omega: float, zeta: float) -> float:
    """The residual amplitude of x'' + 2ζωx' + ω²x = ω²u after the shaped unit step u(t) =
    Σ A_i H(t − t_i), over the unshaped step's, each just after its own end, from an ODE solve
    (DOP853, 1e-12) between the impulses (u is constant there); after the last one e = x − 1
    oscillates freely with amplitude √(e² + ((ė + ζωe)/ω_d)²) at that instant."""
    wd = omega * math.sqrt(1.0 - zeta**2)

    def amplitude(amplitudes, times):
        y, u, t0 = np.zeros(2), 0.0, 0.0
        for a, ti in zip(amplitudes, times, strict=True):
            if ti > t0:
                field = lambda t, y, u=u: [y[1], omega**2 * (u - y[0]) - 2 * zeta * omega * y[1]]  # noqa: E731
                y = solve_ivp(field, (t0, ti), y, method="DOP853", rtol=1e-12, atol=1e-14).y[:, -1]
            u, t0 = u + a, ti
        e, ed = y[0] - 1.0, y[1]
        return math.hypot(e, (ed + zeta * omega * e) / wd)

    shaped, plain = amplitude(s.amplitudes, s.times), amplitude([1.0], [0.0])
    return shaped / plain


@pytest.mark.parametrize("zeta", [0.0, 0.01, 0.1])
def test_impulses_sum_to_one_and_delay_is_half_or_one_damped_period(zeta):
    K = math.exp(-zeta * math.pi / math.sqrt(1 - zeta**2))
    period = 2 * math.pi / (OMEGA * math.sqrt(1 - zeta**2))
    zv, zvd = shaping.shaper("zv", OMEGA, zeta), shaping.shaper("ZVD", OMEGA, zeta)
    assert zv.amplitudes.sum() == pytest.approx(1.0, abs=1e-15)
    assert zvd.amplitudes.sum() == pytest.approx(1.0, abs=1e-15)
    np.testing.assert_allclose(zv.amplitudes, np.array([1, K]) / (1 + K), rtol=1e-15)
    np.testing.assert_allclose(zvd.amplitudes, np.array([1, 2 * K, K**2]) / (1 + K) ** 2)
    assert zv.period == zvd.period == pytest.approx(period, rel=1e-15)
    assert zv.delay == pytest.approx(period / 2, rel=1e-15)
    assert zvd.delay == pytest.approx(period, rel=1e-15)
    # ZVD is ZV convolved with itself (Singer & Seering).
    np.testing.assert_allclose(zvd.amplitudes, np.convolve(zv.amplitudes, zv.amplitudes))


def test_mode1_shaper_is_tuned_to_link_2s_first_mode():
    arm = flexgps.Arm(damping=0.03)
    s = shaping.mode1_shaper(arm, "zvd")
    assert s.omega == pytest.approx(float(arm.natural_frequencies()[0]), rel=1e-15)
    assert s.zeta == 0.03 and s.kind == "zvd"


@pytest.mark.parametrize("kind", shaping.KINDS)
@pytest.mark.parametrize("zeta", [0.0, 0.01, 0.05])
def test_a_shaped_step_leaves_no_residual_vibration_of_its_mode(kind, zeta):
    s = shaping.shaper(kind, OMEGA, zeta)
    assert float(shaping.residual_ratio(s, OMEGA)) < 1e-12  # the closed form
    assert _residual_by_ode(s, OMEGA, zeta) < 1e-8  # the ODE: DOP853 at 1e-12
    # ... while an unshaped step rings with the full amplitude.
    one = shaping.Shaper(kind, np.ones(1), np.zeros(1), OMEGA, zeta, s.period)
    assert float(shaping.residual_ratio(one, OMEGA)) == pytest.approx(1.0, rel=1e-12)


def test_zvd_is_robust_to_a_ten_percent_frequency_error_where_zv_is_not():
    zv, zvd = shaping.shaper("zv", OMEGA, 0.01), shaping.shaper("zvd", OMEGA, 0.01)
    for factor in (0.9, 1.1):
        v_zv = _residual_by_ode(zv, factor * OMEGA, 0.01)
        v_zvd = _residual_by_ode(zvd, factor * OMEGA, 0.01)
        # Measured: ZV leaves 15.4 % of the unshaped vibration, ZVD 2.4 % (−10 %; 15.4 % and
        # 2.4 % at +10 %); the closed form gives the same to the solver's accuracy.
        assert v_zv == pytest.approx(float(shaping.residual_ratio(zv, factor * OMEGA)), abs=1e-8)
        assert v_zvd == pytest.approx(float(shaping.residual_ratio(zvd, factor * OMEGA)), abs=1e-8)
        assert 0.14 < v_zv < 0.17 and v_zvd < 0.03 and v_zvd < v_zv / 5


def _samples():
    t = np.linspace(0.0, 2.0, 41)
    tau = t / 2.0
    sigma = 10 * tau**3 - 15 * tau**4 + 6 * tau**5
    theta = np.stack([0.3 + 0.8 * sigma + 0.05 * np.sin(3 * t), 0.9 - 1.2 * sigma], axis=1)
    return t, theta


def test_the_time_law_is_scipys_not_a_knot_cubic_held_at_the_ends():
    t, theta = _samples()
    s = np.array([-0.5, 0.0, 0.013, 0.77, 1.999, 2.0, 2.4])
    ref = CubicSpline(t, theta, bc_type="not-a-knot")(np.clip(s, 0.0, 2.0))
    np.testing.assert_allclose(shaping.time_law(t, theta, s), ref, rtol=0, atol=1e-13)


def test_the_shaped_trajectory_is_the_convolution():
    arm = flexgps.Arm()
    t, theta = _samples()
    out = shaping.shape(t, theta, "zvd", arm=arm)
    s = out.shaper
    assert out.delay == s.delay == pytest.approx(s.period, rel=1e-15)
    assert out.end == pytest.approx(2.0 + s.period, rel=1e-15)
    dt = np.diff(out.t)
    # the simulator's own grid for these samples: 40 intervals of 0.05 s, 25 steps each
    np.testing.assert_allclose(dt, 0.002, rtol=1e-9)
    assert out.t[0] == 0.0 and out.end + 0.006 <= out.t[-1] < out.end + 0.008  # + HOLD
    assert out.theta.shape == (out.t.shape[0], 2)
    # By hand at a few instants: θ_s(τ) = Σ A_i θ(τ − t_i), θ held outside [0, 2].
    spline = CubicSpline(t, theta, bc_type="not-a-knot")

    def theta_at(tau):
        return theta[0] if tau < 0 else theta[-1] if tau > 2.0 else spline(tau)

    for k in (0, 3, 130, 500, 1000, 1100, out.t.shape[0] - 1):
        tau = out.t[k]
        by_hand = sum(a * theta_at(tau - ti) for a, ti in zip(s.amplitudes, s.times, strict=True))
        np.testing.assert_allclose(out.theta[k], by_hand, rtol=0, atol=1e-13)
    np.testing.assert_allclose(out.theta[0], theta[0], atol=1e-15)  # at rest before t_0
    np.testing.assert_allclose(out.theta[-1], theta[-1], atol=1e-15)  # the end, held
    # The simulator's cubic law through the shaped samples is the shaped motion between them
    # too (at the midpoints), but where a copy starts or stops moving (θ̇(t_0), θ̇(t_{n−1}) ≠ 0:
    # a kink) the C² cubic cannot follow the kink: measured 2.1e-8 rad more than 10 ms from the
    # kinks, and 0.16·A_max·|θ̇_end|·dt (2.4e-5 rad) next to them.
    mid = 0.5 * (out.t[1:] + out.t[:-1])
    exact = sum(
        a * shaping.time_law(t, theta, mid - ti)
        for a, ti in zip(s.amplitudes, s.times, strict=True)
    )
    gap = np.max(np.abs(shaping.time_law(out.t, out.theta, mid) - exact), axis=1)
    kinks = np.concatenate([s.times, 2.0 + s.times])
    near = np.min(np.abs(mid[:, None] - kinks[None, :]), axis=1) < 0.01
    end_rate = np.max(np.abs(np.concatenate([spline(0.0, 1), spline(2.0, 1)])))
    assert np.max(gap[~near]) < 1e-7
    assert np.max(gap[near]) < 0.25 * np.max(s.amplitudes) * end_rate * 0.002


def test_zvd_cancels_the_link_vibration_of_a_one_joint_move_in_the_coupled_model():
    """θ2 alone, rest to rest in 2 s: the modal forcing −B_iθ̈ is linear in the joint motion (up
    to the θ̇² stiffening terms), so shaping θ2 shapes the forcing and mode 1's residual goes:
    measured 4.19 mm → 1.6 µm (2600×). Moving θ1 too makes the forcing −A_iL1(θ̈1 cos θ2 +
    θ̇1² sin θ2) nonlinear in θ, which shaping θ(t) does not shape (tests/test_compare.py)."""
    arm = flexgps.Arm()
    t, _ = _samples()
    tau = t / 2.0
    theta = np.stack([np.full_like(t, 0.3), 0.9 + 10 * tau**3 - 15 * tau**4 + 6 * tau**5], axis=1)

    zvd = shaping.mode1_shaper(arm, "zvd")
    one = shaping.Shaper("none", np.ones(1), np.zeros(1), zvd.omega, zvd.zeta, zvd.period)
    plain, shaped = (shaping.shape(t, theta, s, dt=0.002) for s in (one, zvd))
    size = shaped.t.shape[0]  # both on one grid, held at the end: one batched simulation
    held = np.pad(plain.theta, ((0, size - plain.t.shape[0]), (0, 0)), mode="edge")
    sim = flexgps.simulate(arm, t=shaped.t, theta=np.stack([held, shaped.theta]), settle=0.5)
    ts, w = np.asarray(sim.t)[0], np.abs(np.asarray(sim.w_tip))
    after = [(ts > s.end + 1e-9) & (ts <= s.end + 0.5 + 1e-9) for s in (plain, shaped)]
    residual_plain, residual_zvd = (float(np.max(w[i][after[i]])) for i in (0, 1))
    assert residual_plain > 3e-3 and residual_zvd < residual_plain / 1000


@pytest.mark.parametrize(
    ("call", "error", "match"),
    [
        (lambda: shaping.shaper("zvdd", OMEGA), ValueError, "kind"),
        (lambda: shaping.shaper(3, OMEGA), ValueError, "kind"),
        (lambda: shaping.shaper("zv", 0.0), ValueError, "omega"),
        (lambda: shaping.shaper("zv", float("nan")), ValueError, "omega"),
        (lambda: shaping.shaper("zv", OMEGA, 1.0), ValueError, "zeta"),
        (lambda: shaping.shaper("zv", OMEGA, -0.1), ValueError, "zeta"),
        (lambda: shaping.residual_ratio(shaping.shaper("zv", OMEGA), -1.0), ValueError, "omega"),
        (lambda: shaping.shape([0.0, 1.0, 1.0], np.zeros((3, 2)), "zv", dt=0.01), ValueError, "t"),
        (lambda: shaping.shape([0.0, 1.0], np.zeros((3, 2)), "zv", dt=0.01), ValueError, "theta"),
        (lambda: shaping.shape([0.0], np.zeros((1, 2)), "zv", dt=0.01), ValueError, "n >= 2"),
        (
            lambda: shaping.shape([0.0, 1.0], [[0.0, np.nan], [1.0, 1.0]], "zv", dt=0.01),
            ValueError,
            "non-finite",
        ),
        (lambda: shaping.shape([0.0, 1.0], np.zeros((2, 2)), "zv", dt=0.01), TypeError, "arm"),
        (
            lambda: shaping.shape(
                [0.0, 1.0], np.zeros((2, 2)), shaping.shaper("zv", OMEGA), dt=0.0
            ),
            ValueError,
            "dt",
        ),
        (lambda: shaping.shape([0.0, 1.0], np.zeros((2, 2)), 7, dt=0.01), TypeError, "Shaper"),
    ],
)
def test_bad_input_is_refused_naming_the_value(call, error, match):
    with pytest.raises(error, match=match):
        call()
