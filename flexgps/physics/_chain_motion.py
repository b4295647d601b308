"""The equations and the traced simulation of a chain under prescribed joint motion (DESIGN §9–10).

Generalised coordinates q = (θ_1..θ_n, η): the joint angles (prescribed: stiff servos) and the
modal coordinates of every flexible link (base first, each link's mass-normalised clamped-free
modes). The model's kinetic energy is T of :mod:`flexgps.physics._chain_energy` (the quadrature
of ½ρ|Ṙ|² over every link kept to second order in (η, η̇), as the two-link model); with
V = ½Σω²η² and Rayleigh damping 2ζω the modal rows of Lagrange's equations

    M_ηη(θ) η̈ + M_ηθ θ̈ + c_η(q, q̇) + Kη + Dη̇ = 0

are affine in z = (η, η̇, η̈) with coefficients set by the joint motion (θ, θ̇, θ̈) alone: they
are the value and the Jacobian at z = 0 of the exact rows (``_chain_energy``: one jvp/vjp of
the point masses, not nested autodiff of T), so η̈ = a(t) + A(t)η + B(t)η̇ (:func:`modal_rows`).

The joint motion is the two-link simulator's not-a-knot C² time law through the samples
(:mod:`flexgps.physics._timelaw`), the integration its classical RK4 on the same grid, from rest
(undeformed or ``eta0``) with the same momentum-conserving velocity jumps at the start and the
stop (the modal momenta ∂T/∂η̇ continuous), the joints held for the settle time. The coefficients
are evaluated vectorised over blocks of steps (the scan then carries only matrix–vector
products); a block of the settle phase reuses the held coefficients. The torques are the joint
rows (inverse dynamics) on the output grid. For the (rigid, flexible) chain this is the two-link
model of :mod:`flexgps.physics.dynamics` (tests: equal to rounding).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import jax
import jax.numpy as jnp
import jax.scipy.linalg as jsl
from jax.custom_derivatives import SymbolicZero

from flexgps.physics import _chain_energy as energy
from flexgps.physics import _timelaw
from flexgps.physics.chain_kinematics import joint_positions

__all__ = [
    "BLOCK",
    "ChainTrajectory",
    "chain_trajectory",
    "generalized_forces",
    "modal_mass",
    "modal_rows",
]

#: Steps per block of vectorised coefficient evaluation (static).
BLOCK = 64


# ----------------------------------------------------------------------------------------------
# The equations of the model's T
# ----------------------------------------------------------------------------------------------


def _scaled(model, q, eps):
    """q with its modal part scaled by ``eps`` (a scalar)."""
    n = model.n
    return jnp.concatenate([q[:n], eps * q[n:]])


def generalized_forces(model, q, qd, qdd):
    """d/dt ∂T/∂q̇ − ∂T/∂q + ∂V/∂q + Dq̇ of the model's T (n + M,): the joint torques (N·m),
    then the modal residuals (√kg·m/s²), at q, q̇, q̈ (n + M,) each.

    With g(ε) the exact rows at (θ, εη) etc., the joint rows are g(0) + g′(0) + ½g″(0) and the
    modal rows g(0) + g′(0) (the model's rows are those Taylor polynomials, ``_chain_energy``).
    """
    n = model.n

    def g(eps):
        return energy.inertial_forces(model, *(_scaled(model, v, eps) for v in (q, qd, qdd)))

    def g1(eps):
        return jax.jvp(g, (eps,), (jnp.ones((), q.dtype),))

    zero, one = jnp.zeros((), q.dtype), jnp.ones((), q.dtype)
    (f0, f1), (_, f2) = jax.jvp(g1, (zero,), (one,))
    elastic = energy.stiffness(model, q.dtype) * q[n:] + energy.damping(model, q.dtype) * qd[n:]
    return jnp.concatenate([f0[:n] + f1[:n] + 0.5 * f2[:n], f0[n:] + f1[n:] + elastic])


def modal_mass(model, theta):
    """M_ηη(θ) = ∂²T/∂η̇² = Σ μ_k J_ηkᵀ J_ηk (M, M) at θ (n,), rad (independent of η in the
    model): the identity (mass-normalised modes) plus what the later links add as they are
    carried by a link's deflection and end slope."""
    n = model.n
    q = jnp.concatenate([theta, jnp.zeros((model.modes,), theta.dtype)])
    jac = jax.jacfwd(lambda e: energy.points(model, jnp.concatenate([theta, e])))(q[n:])
    mu = energy.masses(model).astype(theta.dtype)
    return jnp.einsum("p,pci,pcj->ij", mu, jac, jac)


def modal_rows(model, th, thd, thdd, elastic=1.0):
    """(a (M,), A (M, M), B (M, M)) with η̈ = a + Aη + Bη̇ under the joint motion (θ, θ̇, θ̈), each
    (n,) in rad, rad/s, rad/s²: the modal rows' value and Jacobian at z = 0 (exact: affine).

    ``elastic`` scales K and D (1: the equations of motion). With 0, θ̇ = 0 and θ̈ = Δθ̇ it gives
    the velocity jump of a prescribed joint-rate jump Δθ̇: at rest the rows' inertial part is
    ∂T/∂η̇(θ, η; (Δθ̇, 0)), so Δη̇ = a + Aη keeps the modal momenta continuous.
    """
    n, m = model.n, model.modes

    def residual(z):
        eta, eta_d, eta_dd = z[:m], z[m:2 * m], z[2 * m:]
        q = jnp.concatenate([th, eta])
        qd, qdd = jnp.concatenate([thd, eta_d]), jnp.concatenate([thdd, eta_dd])
        f = energy.inertial_forces(model, q, qd, qdd)[n:]
        k, d = energy.stiffness(model, th.dtype), energy.damping(model, th.dtype)
        return f + elastic * (k * eta + d * eta_d)

    zero = jnp.zeros((3 * m,), th.dtype)
    f, jac = residual(zero), jax.jacfwd(residual)(zero)
    chol = jsl.cho_factor(jac[:, 2 * m:])  # M_ηη: a kinetic energy is positive definite
    a, A, B = (-jsl.cho_solve(chol, v) for v in (f, jac[:, :m], jac[:, m:2 * m]))
    return a, A, B


@jax.custom_jvp
def _rows(model, th, thd, thdd, elastic):
    return modal_rows(model, th, thd, thdd, elastic)


def _rows_jvp(primals, tangents):
    """The rows' JVP through their Jacobian in the 3n joint inputs (θ, θ̇, θ̈), contracted with
    the tangents. Under ``jax.jacfwd`` of a whole trajectory in its P joint samples (P ≫ 3n:
    117 for a 3-link plan of 41 samples) the Jacobian depends on the primals only, so ``vmap``
    evaluates it once per node, 3n tangents, instead of carrying P tangents through the
    energy's nested derivatives: measured 13.5 s → 1.0 s for that Jacobian (2 CPU cores,
    float32). Exact (the same derivative). The model's arrays and ``elastic`` are constants of
    the simulation: a tangent in them is refused rather than dropped."""
    model, th, thd, thdd, elastic = primals
    t_model, *t_joint, t_el = tangents
    if not all(isinstance(t, SymbolicZero) for t in jax.tree.leaves(
            (t_model, t_el), is_leaf=lambda x: isinstance(x, SymbolicZero))):
        raise NotImplementedError("the chain's modal rows are differentiable in the joint "
                                  "motion only, not in the model's arrays or `elastic`")
    joint = (th, thd, thdd)
    t_joint = [jnp.zeros_like(p) if isinstance(t, SymbolicZero) else t
               for p, t in zip(joint, t_joint, strict=True)]

    def rows(*motion):
        return modal_rows(model, *motion, elastic)

    out = rows(*joint)
    jac = jax.jacfwd(rows, argnums=(0, 1, 2))(*joint)  # per output, (∂/∂θ, ∂/∂θ̇, ∂/∂θ̈)
    t_out = tuple(sum(jnp.tensordot(j, t, axes=1) for j, t in zip(jo, t_joint, strict=True))
                  for jo in jac)
    return out, t_out


_rows.defjvp(_rows_jvp, symbolic_zeros=True)


# ----------------------------------------------------------------------------------------------
# The traced simulation
# ----------------------------------------------------------------------------------------------


class ChainTrajectory(NamedTuple):
    """One simulated motion on the fine grid (T = steps + 1 instants, n joints, M modes), jnp.

    Attributes:
      t: (T,) s.   theta, theta_dot, theta_ddot: (T, n) rad, rad/s, rad/s² (the time law, held
      after the motion).   eta, eta_dot, eta_ddot: (T, M) every flexible link's modal coordinates
      (base first), √kg·m, and their rates.   end_w, end_slope: (T, n) w_j(L_j) (m) and w_j′(L_j)
      (rad), 0 for rigid links.   joints: (T, n + 1, 2) base, joints, tip (chain kinematics, the
      foreshortening neglected), m.   tip: (T, 2) m.   torque: (T, n) N·m or None (the finite
      parts: the velocity jumps' impulses are not included).
    """

    t: jax.Array
    theta: jax.Array
    theta_dot: jax.Array
    theta_ddot: jax.Array
    eta: jax.Array
    eta_dot: jax.Array
    eta_ddot: jax.Array
    end_w: jax.Array
    end_slope: jax.Array
    joints: jax.Array
    tip: jax.Array
    torque: jax.Array | None


def _rk4(c3, dt, y):
    """One RK4 step of η̈ = a + Aη + Bη̇; c3 the (a, A, B) at the step's start, middle, end."""

    def slope(y, idx):
        a, A, B = (v[idx] for v in c3)
        return y[1], a + A @ y[0] + B @ y[1]

    def trial(h, k):
        return tuple(u + h * v for u, v in zip(y, k, strict=True))

    k1 = slope(y, 0)
    k2 = slope(trial(0.5 * dt, k1), 1)
    k3 = slope(trial(0.5 * dt, k2), 1)
    k4 = slope(trial(dt, k3), 2)
    return tuple(v + dt / 6.0 * (a + 2.0 * b + 2.0 * c + d)
                 for v, a, b, c, d in zip(y, k1, k2, k3, k4, strict=True))


def _integrate(model, sp, eta0, dt, n_motion, *, steps: int, jumps: bool, block: int):
    """(η, η̇, η̈) (steps + 1, M) each at the grid instants t_0 + j·dt.

    Every moving block evaluates the rows at its 2K + 1 RK4 nodes and at up to three more
    (the held joints; the start and stop jumps, ``elastic=0``), all in one vmapped call: one copy
    of the equations in the compiled program. The extra rows ride in the carry to the settle
    blocks (the first block always moves: n_motion >= 1).
    """
    n, m, dtype = model.n, model.modes, eta0.dtype
    t0, th_end = sp.t[0], sp.y[-1]
    zero = jnp.zeros((n,), dtype)
    K = max(1, min(block, steps))
    nb = math.ceil(steps / K)
    rate0, rate1 = (_timelaw.evaluate(sp, s)[1] for s in (t0, sp.t[-1]))
    extra = [(th_end, zero, zero, 1.0)]  # the held joints
    if jumps:
        extra += [(sp.y[0], zero, rate0, 0.0), (th_end, zero, -rate1, 0.0)]
    ex_th, ex_thd, ex_thdd, ex_el = (jnp.stack([jnp.asarray(e[i], dtype) for e in extra])
                                     for i in range(4))
    rows = jax.vmap(lambda th, thd, thdd, el: _rows(model, th, thd, thdd, el))

    def run_block(carry, b):
        y, ex = carry
        base = b * K

        def moving():
            s = t0 + (base + 0.5 * jnp.arange(2 * K + 1, dtype=dtype)) * dt
            th, thd, thdd = jax.vmap(lambda si: _timelaw.evaluate(sp, si))(s)
            el = jnp.ones((2 * K + 1,), dtype)
            out = rows(*(jnp.concatenate([u, v]) for u, v in
                         zip((th, thd, thdd, el), (ex_th, ex_thd, ex_thdd, ex_el), strict=True)))
            return tuple(v[:2 * K + 1] for v in out), tuple(v[2 * K + 1:] for v in out)

        def settling():
            held = tuple(jnp.broadcast_to(v[:1], (2 * K + 1,) + v.shape[1:]) for v in ex)
            return held, ex

        coefs, ex = jax.lax.cond(base < n_motion, moving, settling)

        def step(y, k):
            i = base + k
            eta, eta_d = y
            if jumps:  # the start (from rest) and the stop (to the hold; if there is one)
                for row, at in ((1, i == 0), (2, (i == n_motion) & (n_motion < steps))):
                    jump = ex[0][row] + ex[1][row] @ eta
                    eta_d = eta_d + jnp.where(at, jump, jnp.zeros_like(jump))
            y = (eta, eta_d)
            c3 = tuple(jnp.where(i < n_motion, jax.lax.dynamic_slice_in_dim(v, 2 * k, 3), h[:1])
                       for v, h in zip(coefs, ex, strict=True))
            acc = c3[0][0] + c3[1][0] @ eta + c3[2][0] @ eta_d  # η̈ at the step's start
            eta, eta_d = _rk4(c3, dt, y)
            end = c3[0][2] + c3[1][2] @ eta + c3[2][2] @ eta_d  # η̈ at its end (the last row)
            return (eta, eta_d), (y[0], y[1], acc, end)

        y, out = jax.lax.scan(step, y, jnp.arange(K))
        return (y, ex), out

    ex0 = (jnp.zeros((len(extra), m), dtype),) + 2 * (jnp.zeros((len(extra), m, m), dtype),)
    (last, _), (eta, eta_d, acc, end) = jax.lax.scan(
        run_block, ((eta0, jnp.zeros_like(eta0)), ex0), jnp.arange(nb))
    flat = lambda v: v.reshape((nb * K,) + v.shape[2:])  # noqa: E731
    # nb·K >= steps: the state at instant `steps` is the start of step `steps` when the last block
    # runs past the grid, else the final carry; η̈ there is the end of step steps − 1 (its rows)
    return (jnp.concatenate([flat(eta), last[0][None]])[:steps + 1],
            jnp.concatenate([flat(eta_d), last[1][None]])[:steps + 1],
            jnp.concatenate([flat(acc)[:steps], flat(end)[steps - 1:steps]]))


def _deflections(model, eta):
    """(end_w, end_slope) (T, n) of the modal coordinates (T, M): 0 for the rigid links."""
    cols_w, cols_s, at = [], [], 0
    zero = jnp.zeros(eta.shape[:-1], eta.dtype)
    for tab in model.links:
        if isinstance(tab, energy.RigidLink):
            cols_w.append(zero)
            cols_s.append(zero)
            continue
        k = tab.omega.shape[0]
        cols_w.append(eta[:, at:at + k] @ tab.end)
        cols_s.append(eta[:, at:at + k] @ tab.slope)
        at += k
    return jnp.stack(cols_w, axis=-1), jnp.stack(cols_s, axis=-1)


def chain_trajectory(model, g: _timelaw.Grid, theta, *, eta0=None, steps: int | None = None,
                     jumps: bool = True, torques: bool = False, block: int = BLOCK):
    """The pure simulation of one trajectory's joint samples ``theta`` (k, n), rad, on grid ``g``.

    Traceable (jit, vmap over a population: ``jax.vmap(lambda th: chain_trajectory(model, g,
    th, steps=S))``), differentiable in ``theta``. ``model``: ``chain_dynamics.chain_model`` (the
    arrays may be traced; its structure is static). ``g``'s fields may be traced except the number
    of steps: ``steps`` (static; default ``g.steps``). ``eta0`` (M,) √kg·m defaults to 0
    (undeformed). ``torques=True`` adds the inverse dynamics (else ``torque`` is None).
    Returns a :class:`ChainTrajectory` in the dtype of ``theta``.
    """
    theta = jnp.asarray(theta)
    dtype = theta.dtype
    model = jax.tree.map(lambda a: jnp.asarray(a, dtype), model)
    steps = g.steps if steps is None else int(steps)
    n, m = model.n, model.modes
    eta0 = jnp.zeros((m,), dtype) if eta0 is None else jnp.asarray(eta0, dtype)
    knots = jnp.asarray(g.knots, dtype)
    sp = _timelaw.spline(knots, theta, jax.tree.map(lambda a: jnp.asarray(a, dtype), g.law))
    dt, n_motion = jnp.asarray(g.step, dtype), jnp.asarray(g.n_motion)

    j = jnp.arange(steps + 1)
    t = knots[0] + dt * j.astype(dtype)
    moving = jnp.where(j < steps, j < n_motion, steps <= n_motion)[:, None]
    th, thd, thdd = jax.vmap(lambda s: _timelaw.evaluate(sp, s))(t)
    th = jnp.where(moving, th, theta[-1][None])
    thd, thdd = (jnp.where(moving, v, jnp.zeros_like(v)) for v in (thd, thdd))
    if m:
        eta, eta_d, eta_dd = _integrate(model, sp, eta0, dt, n_motion, steps=steps, jumps=jumps,
                                        block=block)
    else:  # a rigid chain: nothing to integrate
        eta = eta_d = eta_dd = jnp.zeros((steps + 1, 0), dtype)

    tau = None
    if torques:
        def joint_rows(x):
            q, qd = jnp.concatenate([x[0], x[3]]), jnp.concatenate([x[1], x[4]])
            return generalized_forces(model, q, qd, jnp.concatenate([x[2], x[5]]))[:n]

        tau = jax.lax.map(joint_rows, (th, thd, thdd, eta, eta_d, eta_dd), batch_size=block)
    end_w, end_slope = _deflections(model, eta)
    lengths = model.lengths  # (n,): joint_positions broadcasts no rank, so map over the instants
    joints = jax.vmap(lambda a, w, s: joint_positions(a, lengths, w, s))(th, end_w, end_slope)
    return ChainTrajectory(t, th, thd, thdd, eta, eta_d, eta_dd, end_w, end_slope, joints,
                           joints[:, -1, :], tau)
