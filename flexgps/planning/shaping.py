"""Input shaping, the practitioner's remedy for a flexible link: a plan convolved with impulses.

A zero-vibration (ZV) or zero-vibration-and-derivative (ZVD) shaper (Singer & Seering 1990) is a
short train of impulses, amplitudes A_i at times t_i, tuned to one mode (ω, ζ) of the link:

    K = exp(−ζπ / √(1 − ζ²)),   T_d = 2π / (ω√(1 − ζ²))   (the damped period),
    ZV:  A = [1, K] / (1 + K)             at t = [0, T_d/2],
    ZVD: A = [1, 2K, K²] / (1 + K)²       at t = [0, T_d/2, T_d].

The amplitudes sum to 1 (the shaped move ends where the unshaped one does). Convolving a
command u(t) with the train, u_s(t) = Σ_i A_i u(t − t_i), leaves no residual vibration of a
linear oscillator with exactly that ω and ζ (ZV), and in addition a zero derivative of the
residual with respect to ω (ZVD: robust to a frequency error), at the price of a delay of
T_d/2 (ZV) or T_d (ZVD). Here the command is the plan's joint trajectory θ(t), the not-a-knot
cubic time law through its samples (:mod:`flexgps.physics._timelaw`, the simulator's own law),
held at θ_0 before t_0 and at θ_{n−1} after t_{n−1}; the shaper is tuned to mode 1 of link 2.
The shaped motion lags the timed path: the tip follows the same curve, late.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from flexgps import _checks as checks
from flexgps.physics import _timelaw, dynamics

__all__ = [
    "HOLD",
    "KINDS",
    "Shaped",
    "Shaper",
    "mode1_shaper",
    "residual_ratio",
    "shape",
    "shaper",
    "time_law",
]

#: The shapers, by name (lower case).
KINDS = ("zv", "zvd")

#: Samples of the held end appended after the shaped motion's end: the last copy's stop (a kink
#: where θ̇(t_{n−1}) ≠ 0) then lies inside the grid, not in the end pieces that the not-a-knot
#: condition joins into one cubic, and the law through the samples ends at rest.
HOLD = 3


class Shaper(NamedTuple):
    """An impulse train tuned to one mode.

    Attributes:
      kind: ``"zv"`` or ``"zvd"``.
      amplitudes: (k,) A_i, summing to 1 (k = 2 for ZV, 3 for ZVD).
      times: (k,) t_i, s, from 0 to the delay.
      omega: the mode's undamped natural frequency ω, rad/s.
      zeta: its damping ratio ζ in [0, 1).
      period: the damped period T_d = 2π / (ω√(1 − ζ²)), s.
    """

    kind: str
    amplitudes: np.ndarray
    times: np.ndarray
    omega: float
    zeta: float
    period: float

    @property
    def delay(self) -> float:
        """The last impulse's time, s: T_d/2 (ZV) or T_d (ZVD), how much later the move ends."""
        return float(self.times[-1])


class Shaped(NamedTuple):
    """A shaped joint trajectory, sampled on a fine uniform grid.

    Attributes:
      t: (N,) s, ``t_0 + k·dt``, k = 0..N−1, from the plan's first sample to :data:`HOLD`
        instants after the first one at or after ``t_{n−1} + delay`` (when the last impulse's
        copy has stopped).
      theta: (N, d) rad, θ_s(t) = Σ_i A_i θ(t − t_i) at those instants.
      delay: the shaper's delay, s (T_d/2 for ZV, T_d for ZVD).
      end: ``t_{n−1} + delay``, s: the shaped motion is over (the joints hold θ_{n−1}).
      shaper: the :class:`Shaper` used.
    """

    t: np.ndarray
    theta: np.ndarray
    delay: float
    end: float
    shaper: Shaper


def shaper(kind: str, omega: float, zeta: float = 0.0) -> Shaper:
    """The ZV or ZVD shaper of a mode (ω rad/s > 0, ζ in [0, 1)); see the module docstring."""
    kind = checks.choice(kind.lower() if isinstance(kind, str) else kind, "shaper kind", KINDS)
    omega = checks.real(omega, "shaper omega", positive=True, unit="rad/s")
    zeta = checks.real(zeta, "shaper zeta", minimum=0.0)
    if zeta >= 1.0:
        raise ValueError(f"shaper zeta must be in [0, 1) (an underdamped mode), got {zeta!r}")
    root = math.sqrt(1.0 - zeta * zeta)
    K = math.exp(-zeta * math.pi / root)
    period = 2.0 * math.pi / (omega * root)
    if kind == "zv":
        amplitudes = np.array([1.0, K]) / (1.0 + K)
        times = np.array([0.0, 0.5 * period])
    else:
        amplitudes = np.array([1.0, 2.0 * K, K * K]) / (1.0 + K) ** 2
        times = np.array([0.0, 0.5 * period, period])
    return Shaper(kind, amplitudes, times, omega, zeta, period)


def mode1_shaper(arm, kind: str = "zvd") -> Shaper:
    """The shaper tuned to mode 1 of link 2: ω1 = ``arm.natural_frequencies()[0]``, ζ of mode 1."""
    omega = float(np.asarray(arm.natural_frequencies())[0])
    zeta = float(np.broadcast_to(np.asarray(arm.damping, dtype=float), (arm.modes,))[0])
    return shaper(kind, omega, zeta)


def residual_ratio(s: Shaper, omega, zeta: float | None = None):
    """Residual vibration of a linear oscillator (ω, ζ) after the shaped step, over the unshaped.

    Each measured after its own end (the shaped step after its last impulse t_k, the unshaped
    after its step at 0), as :mod:`flexgps.planning.comparison` measures each method after its
    own end (Singer & Seering's percentage vibration, as a fraction):

        V = e^{−ζω t_k} √(C² + S²),
        C = Σ_i A_i e^{ζω t_i} cos(ω_d t_i),  S = Σ_i A_i e^{ζω t_i} sin(ω_d t_i),

    ω_d = ω√(1 − ζ²). ``omega`` (rad/s) may be an array (a sensitivity curve); ``zeta`` defaults
    to the shaper's. Returns V, shaped like ``omega``: 0 at the design mode, 1 for no shaping.
    """
    zeta = s.zeta if zeta is None else checks.real(zeta, "residual_ratio zeta", minimum=0.0)
    if zeta >= 1.0:
        raise ValueError(f"residual_ratio zeta must be in [0, 1), got {zeta!r}")
    w = np.asarray(omega, dtype=float)[..., None]
    if not np.all(np.isfinite(w)) or np.any(w <= 0):
        raise ValueError(f"residual_ratio omega must be positive and finite (rad/s), got {omega!r}")
    grow = s.amplitudes * np.exp(zeta * w * s.times)
    phase = w * math.sqrt(1.0 - zeta * zeta) * s.times
    c, v = np.sum(grow * np.cos(phase), axis=-1), np.sum(grow * np.sin(phase), axis=-1)
    return np.exp(-zeta * w[..., 0] * s.delay) * np.hypot(c, v)


def _samples(t, theta) -> tuple[np.ndarray, np.ndarray]:
    t = np.asarray(t, dtype=np.float64)
    theta = np.asarray(theta, dtype=np.float64)
    if t.ndim != 1 or t.shape[0] < 2:
        raise ValueError(f"shape: t must be (n,) sample times with n >= 2, got shape {t.shape}")
    if theta.ndim != 2 or theta.shape[0] != t.shape[0]:
        raise ValueError(
            f"shape: theta must have shape (n, d) with n = {t.shape[0]} (one row per sample "
            f"time), got {theta.shape}"
        )
    if not np.all(np.isfinite(t)) or np.any(np.diff(t) <= 0):
        raise ValueError("shape: the sample times t must be finite and strictly increasing")
    if not np.all(np.isfinite(theta)):
        raise ValueError("shape: theta has non-finite values")
    return t, theta


def time_law(t, theta, s) -> np.ndarray:
    """θ at the instants s (S,): (S, d), the not-a-knot cubic through (t (n,), θ (n, d)).

    Held at θ_0 before t_0 and at θ_{n−1} after t_{n−1}; the simulator's time law
    (:mod:`flexgps.physics._timelaw`), evaluated in numpy float64.
    """
    t, theta = _samples(t, theta)
    s = np.asarray(s, dtype=np.float64)
    M = _timelaw.not_a_knot_matrix(t) @ theta
    k = np.clip(np.searchsorted(t, s, side="right") - 1, 0, t.shape[0] - 2)
    h = (t[k + 1] - t[k])[:, None]
    a, b = (t[k + 1] - s)[:, None], (s - t[k])[:, None]
    y0, y1, m0, m1 = theta[k], theta[k + 1], M[k], M[k + 1]
    value = (m0 * a**3 + m1 * b**3) / (6.0 * h) + (y0 / h - m0 * h / 6.0) * a
    value = value + (y1 / h - m1 * h / 6.0) * b
    value = np.where((s < t[0])[:, None], theta[0], value)
    return np.where((s > t[-1])[:, None], theta[-1], value)


def shape(t, theta, s: Shaper | str = "zvd", *, arm=None, dt: float | None = None) -> Shaped:
    """Convolve joint samples with a shaper: θ_s(τ) = Σ_i A_i θ(τ − t_i) on a fine uniform grid.

    Args:
      t: (n,) sample times, s, strictly increasing, n >= 2.
      theta: (n, d) joint samples, rad (d = 2 for the arm), joined by the not-a-knot cubic law
        and held at θ_0 before t_0 and at θ_{n−1} after t_{n−1}.
      s: a :class:`Shaper`, or ``"zv"`` / ``"zvd"`` for :func:`mode1_shaper` of ``arm``.
      arm: the :class:`~flexgps.Arm` (needed for a shaper given by name, or for the default dt).
      dt: the grid step, s (> 0). Default: the simulator's grid step for these samples
        (ω_max·dt <= 0.5 with every sample on the grid, :func:`flexgps.physics.simulate`), so the
        simulator's cubic law through the shaped samples reproduces the shaped motion and its
        motion grid is the plan's.

    Returns:
      :class:`Shaped`: t (N,) s, theta (N, d) rad, the delay and the shaped motion's end.
    """
    t, theta = _samples(t, theta)
    if isinstance(s, str):
        if arm is None:
            raise TypeError(f"shape: a shaper given by name ({s!r}) needs the arm (arm=...)")
        s = mode1_shaper(arm, s)
    elif not isinstance(s, Shaper):
        raise TypeError(f"shape: s must be a Shaper or 'zv' / 'zvd', got {type(s).__name__}")
    if dt is None:
        if arm is None:
            raise TypeError("shape: the default grid step needs the arm (arm=...), or pass dt")
        dt = dynamics.grid(arm, t, settle=0.0).step
    dt = checks.real(dt, "shape: dt", positive=True, unit="s")
    end = float(t[-1]) + s.delay
    count = math.ceil((end - t[0]) / dt * (1.0 - 1e-12)) + 1 + HOLD
    grid = t[0] + dt * np.arange(count, dtype=np.float64)
    lagged = grid[:, None] - s.times[None, :]  # (N, k)
    copies = time_law(t, theta, lagged.ravel()).reshape(count, s.times.shape[0], -1)
    shaped = np.einsum("i,nid->nd", s.amplitudes, copies)
    return Shaped(grid, shaped, s.delay, end, s)
