"""Coupled rigid–flexible dynamics of any chain of links under prescribed joint motion (DESIGN §10).

The judge of n-link plans, as :func:`flexgps.physics.dynamics.simulate` is of two-link ones:
:func:`simulate_chain` joins planned joint samples by the same not-a-knot C² time law, integrates
every flexible link's modal coordinates under the motion-dependent (coupled) model by the same
fixed-step RK4 (ω_max·dt <= 0.5 over every link's modes), with the same velocity jumps at the
start and the stop, then holds the joints for a settle time; it returns the joint motion, the
modal coordinates, every link's end deflection and slope, the joints, the tip (and on request
the torques) on the fine grid (:class:`ChainSimulation`). The model and the traced simulation
are in :mod:`flexgps.physics._chain_motion` (re-exported here), the energy in
:mod:`flexgps.physics._chain_energy`. For the paper's (rigid, flexible) chain it reproduces the
two-link simulator to rounding (tests).

Validation happens here, before anything is traced: every failure is one line naming the value
and what was expected. The compiled program depends on the chain's structure (which links bend,
how many modes), the number of steps and ``jumps``/``torques``: chains of the same structure
and grids of the same length reuse it.

Cost, measured on a 2-core CPU (shared, load ~4), float64, 3 links (rigid 0.25 m, flexible
0.5 m and 0.75 m, 3 modes each), 5 s + 2 s settle at the default step (1.01 ms, 6930 steps):
first call 9.6 s (compile), a second call 1.5 s; with ``torques=True`` 23 s and 1.7 s.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from flexgps import _checks as checks
from flexgps.physics import _chain_energy as energy
from flexgps.physics import _timelaw
from flexgps.physics._chain_motion import (
    ChainTrajectory,
    chain_trajectory,
    generalized_forces,
    modal_mass,
    modal_rows,
)
from flexgps.physics.chain import Chain
from flexgps.physics.dynamics import OMEGA_DT

__all__ = [
    "ChainSimulation",
    "ChainTrajectory",
    "MAX_STEPS",
    "RIGID_DT",
    "chain_grid",
    "chain_model",
    "chain_trajectory",
    "generalized_forces",
    "modal_mass",
    "modal_rows",
    "simulate_chain",
    "step_size",
]

#: Bound on the fine grid of one simulation (steps); 10 s at dt = 2 µs.
MAX_STEPS = 5_000_000
#: Bound on the values a (batched) simulation returns (steps × trajectories × values per instant).
MAX_VALUES = 200_000_000
#: Default step of a chain without flexible links (no mode to resolve), s.
RIGID_DT = 1e-3


class ChainSimulation(NamedTuple):
    """A simulated chain motion on the fine grid, numpy in theta's dtype (float64 under x64).

    T = steps + 1 instants, n links, M modes in all; every field but ``stop``, ``flexible`` and
    ``modes`` has a leading (P,) axis when a population was simulated.

    Attributes:
      t: (T,) s: the motion (t[0] .. t_samples[-1]), then the settle phase, joints held.
      theta, theta_dot, theta_ddot: (T, n) joint angles (rad), rates, accelerations (time law).
      eta, eta_dot, eta_ddot: (T, M) every flexible link's modal coordinates, base first
        (√kg·m), and their rates; link ``flexible[i]`` has ``modes[i]`` of them
        (:meth:`link_eta`).
      end_w, end_slope: (T, n) each link's end deflection w_j(L_j) (m, along its left normal)
        and end slope w_j′(L_j) (rad); 0 for rigid links.
      joints: (T, n + 1, 2) base, joints 2..n and tip, m (chain kinematics, foreshortening
        neglected, as the two-link simulator's tip).
      tip: (T, 2) the tip (x, y), m (= ``joints[..., -1, :]``).
      torque: (T, n) joint torques of the inverse dynamics, N·m (finite parts: the velocity
        jumps' impulses are not included), or None with ``torques=False``.
      stop: grid index of the last sample (``t[stop]`` = t_samples[-1]); residual vibration is
        what follows it.
      flexible: indices of the flexible links.   modes: modes of each, in that order.
    """

    t: np.ndarray
    theta: np.ndarray
    theta_dot: np.ndarray
    theta_ddot: np.ndarray
    eta: np.ndarray
    eta_dot: np.ndarray
    eta_ddot: np.ndarray
    end_w: np.ndarray
    end_slope: np.ndarray
    joints: np.ndarray
    tip: np.ndarray
    torque: np.ndarray | None
    stop: int
    flexible: tuple[int, ...]
    modes: tuple[int, ...]

    def link_eta(self, link: int) -> np.ndarray:
        """(…, T, m_j) the modal coordinates of flexible link ``link`` (a chain index)."""
        if link not in self.flexible:
            raise ValueError(f"link must be one of the flexible links {self.flexible}, "
                             f"got {link!r}")
        i = self.flexible.index(link)
        start = sum(self.modes[:i])
        return self.eta[..., start:start + self.modes[i]]


def _chain(chain, where: str) -> Chain:
    if not isinstance(chain, Chain):
        raise TypeError(f"{where}: chain must be a flexgps Chain (an Arm has Arm.to_chain()), "
                        f"got {checks.show(chain)}")
    return chain


def step_size(chain: Chain, omega_dt: float = OMEGA_DT) -> float:
    """The largest RK4 step with ω_max·dt <= ``omega_dt`` over every flexible link's clamped-free
    modes, s; :data:`RIGID_DT` for a chain without flexible links.

    The coupled modes (of M_ηη(θ)⁻¹K, joints held) differ from the links' own, either way:
    measured 447–457 rad/s against the links' 494 for the 3-link chain of the module docstring,
    183 against 176 with 2 modes per link (ω·dt = 0.52 at the default: as accurate; RK4 is
    stable up to 2.8)."""
    chain = _chain(chain, "step_size")
    omega_dt = checks.real(omega_dt, "step_size: omega_dt", positive=True)
    freqs = chain.natural_frequencies()
    if not freqs:
        return RIGID_DT
    return float(omega_dt / max(float(np.max(w)) for w in freqs.values()))


def chain_model(chain: Chain) -> energy.ChainModel:
    """The chain's quadrature tables and modes (numpy float64 pytree; Python level)."""
    return energy.model(_chain(chain, "chain_model"))


def chain_grid(chain: Chain, t, *, dt=None, settle: float = 2.0) -> _timelaw.Grid:
    """The checked fine grid of :func:`simulate_chain` (arguments as there)."""
    chain = _chain(chain, "simulate_chain")
    try:
        knots = None if isinstance(t, (str, bytes)) else np.asarray(t, dtype=np.float64)
    except (TypeError, ValueError):
        knots = None
    if knots is None or knots.ndim != 1 or knots.shape[0] < 2:
        raise ValueError(f"simulate_chain: t must be a (k,) array of k >= 2 sample times (s), "
                         f"got {checks.show(t)}")
    bad = np.flatnonzero(~np.isfinite(knots))
    if bad.size:
        raise ValueError(f"simulate_chain: t[{bad[0]}] must be finite (s), "
                         f"got {float(knots[bad[0]])!r}")
    drop = np.flatnonzero(np.diff(knots) <= 0)
    if drop.size:
        i = int(drop[0])
        raise ValueError(f"simulate_chain: t must be strictly increasing, got t[{i}] = "
                         f"{float(knots[i])!r} and t[{i + 1}] = {float(knots[i + 1])!r}")
    settle = checks.real(settle, "simulate_chain: settle", minimum=0.0, unit="s")
    dt_max = step_size(chain) if dt is None else checks.real(dt, "simulate_chain: dt",
                                                             positive=True, unit="s")
    duration = float(knots[-1] - knots[0])
    if (duration + settle) / dt_max > MAX_STEPS:  # before grid_steps sizes anything
        raise ValueError(
            f"simulate_chain: (t[-1] - t[0] + settle)/dt = ({duration:g} + {settle:g}) s / "
            f"{dt_max:.3g} s = {(duration + settle) / dt_max:.3g} steps exceeds MAX_STEPS = "
            f"{MAX_STEPS}; raise dt or shorten the motion"
        )
    n_motion, step = _timelaw.grid_steps(knots, dt_max)
    n_settle = math.ceil(settle / step * (1.0 - 1e-12)) if settle > 0 else 0
    if n_motion + n_settle > MAX_STEPS:
        raise ValueError(
            f"simulate_chain: (t[-1] - t[0] + settle)/dt = {n_motion + n_settle} steps exceeds "
            f"MAX_STEPS = {MAX_STEPS} (dt = {step:.3g} s); raise dt or shorten the motion"
        )
    return _timelaw.Grid(knots, _timelaw.system(knots), step, n_motion, n_settle)


def _theta(theta, k: int, n: int) -> np.ndarray:
    expected = (f"a real array of shape (k, n) or (P, k, n) with k = {k} samples and n = {n} "
                "joints (rad)")
    try:
        arr = None if isinstance(theta, (str, bytes)) else np.asarray(theta)
    except (TypeError, ValueError):
        arr = None
    if arr is None or arr.dtype.kind not in "fiu":
        raise TypeError(f"simulate_chain: theta must be {expected}, got {checks.show(theta)}")
    if arr.ndim not in (2, 3) or arr.shape[-2:] != (k, n):
        raise ValueError(f"simulate_chain: theta must be {expected}, got shape {arr.shape}")
    arr = arr.astype(np.result_type(arr, np.float32) if arr.dtype.kind == "f" else np.float64)
    if not np.all(np.isfinite(arr)):
        bad = tuple(int(i) for i in np.argwhere(~np.isfinite(arr))[0])
        raise ValueError(f"simulate_chain: theta{list(bad)} must be finite (rad), "
                         f"got {float(arr[bad])!r}")
    return arr


def _eta0(eta0, m: int, lead: tuple) -> np.ndarray:
    expected = f"a finite array of shape ({m},) or {lead + (m,)} (the chain's {m} modes, √kg·m)"
    if eta0 is None:
        return np.zeros(lead + (m,))
    try:
        arr = None if isinstance(eta0, (str, bytes)) else np.asarray(eta0, dtype=np.float64)
    except (TypeError, ValueError):
        arr = None
    if arr is None or arr.shape not in ((m,), lead + (m,)) or not np.all(np.isfinite(arr)):
        raise ValueError(f"simulate_chain: eta0 must be {expected}, got {checks.show(eta0)}")
    return np.broadcast_to(arr, lead + (m,))


def _core(model, g, theta, eta0, steps, jumps, torques):
    return chain_trajectory(model, g, theta, eta0=eta0, steps=steps, jumps=jumps, torques=torques)


_STATIC = ("steps", "jumps", "torques")
_run = jax.jit(_core, static_argnames=_STATIC)
_run_batch = jax.jit(jax.vmap(_core, in_axes=(None, None, 0, 0, None, None, None)),
                     static_argnames=_STATIC)


def simulate_chain(chain: Chain, t, theta, *, dt=None, settle: float = 2.0, eta0=None,
                   jumps: bool = True, torques: bool = False) -> ChainSimulation:
    """Simulate planned joint samples of a chain under the coupled model (DESIGN §9–10).

    Args:
      chain: a :class:`~flexgps.physics.chain.Chain` (rigid and flexible links; an ``Arm`` is
        ``arm.to_chain()``). A rigid link's mass is its ``total_mass`` (0 unless given): it
        enters the torques only.
      t: (k,) sample times, s, finite, strictly increasing, k >= 2.
      theta: (k, n) joint samples, rad, or (P, k, n) for a population (vmapped).
      dt: largest RK4 step, s; default :func:`step_size` (ω_max·dt = 0.5). The grid step is
        ``duration / steps`` <= dt, every sample on the grid when the samples are uniform.
      settle: time the joints are held after the last sample, s (rounded up to whole steps).
      eta0: initial modal coordinates (M,) or (P, M), √kg·m, every flexible link's modes base
        first; default 0 (undeformed). η̇ = 0 before the start (then the velocity jump).
      jumps: the momentum-conserving velocity jumps at the start and the stop (as
        :func:`flexgps.physics.dynamics.simulate`).
      torques: also compute the joint torques (the inverse dynamics; off by default: a judge
        of tip paths needs no torques, and they more than double the compile time).

    Returns:
      A :class:`ChainSimulation` (numpy, in theta's float dtype: float64 under x64).

    Raises:
      TypeError / ValueError, before anything is traced: not a Chain, bad t, theta of another
      shape than (k, n) or (P, k, n), non-finite values, a grid beyond :data:`MAX_STEPS` steps.
    """
    chain = _chain(chain, "simulate_chain")
    g = chain_grid(chain, t, dt=dt, settle=settle)
    k, n = g.knots.shape[0], chain.n
    theta = _theta(theta, k, n)
    model = chain_model(chain)
    m, lead = model.modes, theta.shape[:-2]
    eta0 = _eta0(eta0, m, lead)
    jumps = checks.boolean(jumps, "simulate_chain: jumps")
    torques = checks.boolean(torques, "simulate_chain: torques")
    checks.size_bound([("steps", g.steps + 1), ("trajectories", int(np.prod(lead))),
                       ("values per instant", 8 * n + 3 * m + 5)], MAX_VALUES,
                      "simulated values", hint="simulate fewer trajectories at once")
    dtype = jnp.result_type(jnp.asarray(theta))
    cast = lambda a: jnp.asarray(a, dtype)  # noqa: E731
    grid = _timelaw.Grid(cast(g.knots), jax.tree.map(cast, g.law), cast(g.step),
                         jnp.asarray(g.n_motion), g.n_settle)
    run = _run_batch if lead else _run
    out = run(jax.tree.map(cast, model), grid, cast(theta), cast(eta0), g.steps, jumps, torques)
    out = ChainTrajectory(*(None if v is None else np.asarray(v) for v in out))
    return ChainSimulation(*out, stop=int(g.n_motion), flexible=chain.flexible,
                           modes=model.sizes)
