"""Minimum-displacement inverse kinematics of a redundant planar chain: the oracle of DESIGN §10.

At path point k (time t_k) the end deflections w_j(L_j) and slopes w_j′(L_j) of the links are known
numbers (:mod:`flexgps.physics.chain_deflection`), so the tip p(θ; w_k, s_k) of
:func:`flexgps.physics.chain_kinematics.tip_position` is a function of θ alone, and the oracle is

    θ_k = argmin ½‖θ − θ_{k−1}‖²  subject to  p(θ; w_k, s_k) = p_k.

**Method**: a null-space SQP (Newton's method on the KKT system, solved in J's row and null
spaces). With J = U diag(σ) Vᵀ the 2 × n tip Jacobian (analytic: ∂p/∂θ_i = perp(tip − joint_i)),
r = p_k − p(θ), g = θ − θ_{k−1}, Z = V[:, 2:] a basis of J's null space (the self-motion) and the
multiplier estimate λ = −(JJᵀ)⁻¹Jg, one step d = v + Z u is

    v = J⁺r                         (minimum-norm restoration of the tip),
    H = I + Σ_i λ_i ∇²p_i,          (∇²p[a, b] = −(tip − joint_{max(a,b)}): the Lagrangian Hessian)
    (ZᵀHZ) u = −Zᵀ(g + Hv)          (Newton along the self-motion),

with the reduced Hessian's eigenvalues floored at ``_HESS_FLOOR`` (so the tangential step always
descends ‖θ − θ_{k−1}‖² along the constraint: the iteration goes to minima, not to saddles or
maxima of the self-motion) and ‖d‖ capped at ``_MAX_STEP`` rad (a trust region keeping it local).
With H replaced by I this is the Gauss–Newton projection θ ← θ_{k−1} + J⁺(r + J(θ − θ_{k−1}));
the Lagrangian Hessian makes the convergence quadratic instead of linear with a rate that grows
with the displacement (measured: 5–8 iterations from θ_{k−1} on random n = 3, 4 targets, where
the projection alone took 20–60 or oscillated). For n = 2 there is no null space and the step is
Newton's method on p(θ) = p_k started at θ_{k−1}: it lands on the elbow branch of the analytic
oracle (:func:`flexgps.physics.kinematics.inverse_kinematics`) nearest θ_{k−1} whenever θ_{k−1}
lies in that branch's basin (tested).

**Stopping**: at θ with ‖r‖ ≤ tol·ΣL (m: the tip motion of a tol-rad turn of the whole arm) and
‖Zᵀ(θ − θ_{k−1})‖ ≤ tol (rad: the first-order optimality residual, the part of θ − θ_{k−1} outside
J's row space). Default tol: 1e-12 in float64 and 2e-5 in float32 (about 2000 and 170 eps: the
rounding floor of the residuals, measured, is ≤ 1e-14 and ≤ 3e-6 for n ≤ 8 away from singular
configurations). The loop also stops when the step falls below tol/100 rad (stationary).

**Singular configurations** (outstretched or folded arm, σ_min(J) → 0): the pseudo-inverse is
damped, σ/(σ² + μ²) with μ² = (1 − (σ_min/ε)²)·μ_max² when σ_min < ε = 1e-2·ΣL (μ_max = 1e-2·ΣL):
near the boundary of the reach the convergence becomes linear and may need more iterations, and at
a singular solution the optimality residual is measured against the row space of the
(rank-deficient) J, so such a point may be flagged not converged even though its tip residual is
small.
**Unreachable targets** (outside the exact annulus of :func:`reach_annulus`): the iteration aims
at the nearest point of the annulus instead and takes the damped restoration step alone
(Levenberg–Marquardt on ‖r‖²; the closest configuration is isolated, so there is no self-motion to
minimise over), so θ goes to the arm outstretched or folded towards the target; ``residual`` is
the distance to the target itself (the distance to the reach, to ~1e-5 m after the default
``max_iter``: the convergence at the singular boundary is slow) and ``converged`` is False.

Everything except :func:`solve_chain_ik` and :func:`reach_annulus` is pure, jittable and
vmappable; :func:`min_displacement_ik` broadcasts over leading axes. Angles are not wrapped.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from flexgps import _checks as checks

__all__ = [
    "ChainIK",
    "ChainIKPath",
    "default_tol",
    "min_displacement_chain",
    "min_displacement_ik",
    "reach_annulus",
    "solve_chain_ik",
]

_HESS_FLOOR = 0.05  # floor of the reduced Hessian's eigenvalues (the objective's own is 1)
_MAX_STEP = 0.5  # rad, trust-region cap on ‖d‖
_SING = 1e-2  # damping threshold ε and strength μ_max, × ΣL (m)
MAX_ITER = 100


class ChainIK(NamedTuple):
    """Minimum-displacement IK of a chain at one or a batch of points (leading shape ``...``).

    Attributes:
      theta: ``(..., n)`` joint angles, rad (not wrapped: the local solution next to θ_prev).
      residual: ``(...)`` tip error ‖p(θ) − target‖, m.
      optimality: ``(...)`` ‖Zᵀ(θ − θ_prev)‖, rad: the component of θ − θ_prev outside the row
        space of the tip Jacobian J(θ) (0 at a first-order optimum; 0 for n = 2).
      iterations: ``(...)`` int32 steps taken.
      converged: ``(...)`` bool, both residuals within tolerance.
    """

    theta: jax.Array
    residual: jax.Array
    optimality: jax.Array
    iterations: jax.Array
    converged: jax.Array


class ChainIKPath(NamedTuple):
    """The greedy minimum-displacement chain over a path of N points.

    Attributes:
      theta: ``(N, n)`` rad; dj: ``(N,)`` Dj_k = ‖θ_k − θ_{k−1}‖², rad² (θ_{−1} = theta0);
      residual: ``(N,)`` m; optimality: ``(N,)`` rad; iterations: ``(N,)``; converged: ``(N,)``.
    """

    theta: jax.Array
    dj: jax.Array
    residual: jax.Array
    optimality: jax.Array
    iterations: jax.Array
    converged: jax.Array


def default_tol(dtype) -> float:
    """The stopping tolerance tol (rad; the tip's is tol·ΣL m) for a float dtype."""
    return 1e-12 if jnp.dtype(dtype) == jnp.float64 else 2e-5


def _geometry(theta, lengths, w, s):
    """Tip (2,), q = tip − joint_m per joint (n, 2), Jacobian (2, n): one point, analytic.

    ∂tip/∂θ_m = perp(q_m), perp(x, y) = (−y, x). The analytic Jacobian is the one used: it shares
    the sines and cosines with the tip and costs nothing extra, where ``jax.jacfwd`` of
    ``chain_kinematics.tip_position`` pushes n tangents through it (measured on CPU, n = 3,
    float64, one jitted IK solve: 20 µs analytic against 28 µs with jacfwd).
    """
    carried = jnp.concatenate([jnp.zeros_like(s[:1]), s[:-1]])
    phi = jnp.cumsum(theta + carried)
    c, si = jnp.cos(phi), jnp.sin(phi)
    steps = jnp.stack([lengths * c - w * si, lengths * si + w * c], axis=-1)  # (n, 2)
    q = jnp.cumsum(steps[::-1], axis=0)[::-1]  # Σ_{j ≥ m} step_j, free of cancellation
    jac = jnp.stack([-q[:, 1], q[:, 0]], axis=0)
    return q[0], q, jac


def _solve_one(theta_prev, target, lengths, w, s, tol, max_iter):
    """One point: the null-space SQP from θ = θ_prev (all arguments unbatched)."""
    n = lengths.shape[0]
    dtype = theta_prev.dtype
    reach = jnp.sum(lengths)
    eps_s = _SING * reach
    idx = jnp.arange(n)
    maxidx = jnp.maximum(idx[:, None], idx[None, :])
    eye = jnp.eye(n, dtype=dtype)
    tol_p, tol_step = tol * reach, tol / 100
    aim, reachable = _into_annulus(target, lengths, w)

    def measure(theta):
        tip, q, jac = _geometry(theta, lengths, w, s)
        r = aim - tip
        g = theta - theta_prev
        u_, sv, vh = jnp.linalg.svd(jac, full_matrices=True)
        z = vh[2:].T  # (n, n − 2) null-space basis (empty for n = 2)
        opt = jnp.sqrt(jnp.sum(jnp.square(z.T @ g)))
        return r, g, q, u_, sv, vh, z, jnp.sqrt(jnp.sum(r * r)), opt

    def step(theta):
        r, g, q, u_, sv, vh, z, res, opt = measure(theta)
        mu2 = jnp.where(sv[1] < eps_s, (1 - jnp.square(sv[1] / eps_s)) * eps_s * eps_s, 0.0)
        sinv = sv / (sv * sv + mu2)
        vr = vh[:2].T  # (n, 2) row-space basis
        v = vr @ (sinv * (u_.T @ r))
        if n > 2:
            lam = -(u_ @ (sinv * (vr.T @ g)))
            c = q @ lam  # (n,): λ·(tip − joint_m)
            h = eye - c[maxidx]
            ev, evec = jnp.linalg.eigh(z.T @ h @ z)
            rhs = evec.T @ (z.T @ (g + h @ v))
            d = v - z @ (evec @ (rhs / jnp.maximum(ev, _HESS_FLOOR)))
            d = jnp.where(reachable, d, v)  # out of reach: the closest tip is isolated, no
            # self-motion is left to minimise over, and the tangential pull biases the LM step
        else:
            d = v
        nd = jnp.sqrt(jnp.sum(d * d))
        d = d * jnp.minimum(1.0, _MAX_STEP / jnp.maximum(nd, jnp.finfo(dtype).tiny))
        return d, nd, res, opt

    def cond(state):
        _, it, done = state
        return (~done) & (it < max_iter)

    def body(state):
        theta, it, _ = state
        d, nd, res, opt = step(theta)
        ok = (res <= tol_p) & (opt <= tol)
        stalled = nd <= tol_step
        moved = ~(ok | stalled)
        theta = jnp.where(moved, theta + d, theta)
        return theta, it + moved.astype(jnp.int32), ~moved

    theta, it, _ = jax.lax.while_loop(
        cond, body, (theta_prev, jnp.zeros((), jnp.int32), jnp.zeros((), bool))
    )
    *_, opt = measure(theta)
    miss = target - _geometry(theta, lengths, w, s)[0]  # against the target itself
    res = jnp.sqrt(jnp.sum(miss * miss))
    return ChainIK(theta, res, opt, it, (res <= tol_p) & (opt <= tol))


def _into_annulus(target, lengths, w):
    """The nearest point of the reachable annulus (:func:`reach_annulus`) to ``target``: the
    target itself when reachable (scaled by r/r = 1 exactly), else on the boundary circle.

    An unreachable target has no point with r = 0, and aiming at it makes the restoration step
    v = J⁺r fight the tangential step: measured on (0.4, 0.35, 0.3) m and target (1.5, 0.2) m, a
    period-2 cycle at a bent arm 0.603 m from the target, where the closest tip is 0.463 m away.
    Aimed at the annulus, the iteration goes to the outstretched (or folded) arm as documented.
    """
    le = jnp.sqrt(lengths * lengths + w * w)
    outer = jnp.sum(le)
    inner = jnp.maximum(2 * jnp.max(le) - outer, 0.0)
    dist = jnp.sqrt(jnp.sum(target * target))
    safe = jnp.where(dist > 0, dist, 1.0)
    scaled = target * (jnp.clip(dist, inner, outer) / safe)
    at_base = jnp.stack([inner, jnp.zeros_like(inner)])  # any direction is as near
    return jnp.where(dist > 0, scaled, at_base), (dist >= inner) & (dist <= outer)


def _prepare(theta_prev, target, lengths, end_w, end_slope, tol):
    theta_prev = jnp.asarray(theta_prev)
    target = jnp.asarray(target)
    lengths = jnp.asarray(lengths)
    if lengths.ndim != 1 or lengths.shape[0] < 2:
        raise ValueError(f"lengths must have shape (n,) with n >= 2 (m); got {lengths.shape}")
    n = lengths.shape[0]
    if theta_prev.ndim < 1 or theta_prev.shape[-1] != n:
        raise ValueError(f"theta_prev must have shape (..., {n}) (rad); got {theta_prev.shape}")
    if target.ndim < 1 or target.shape[-1] != 2:
        raise ValueError(f"target must have shape (..., 2) (x, y) in m; got {target.shape}")
    dtype = jnp.result_type(theta_prev, target, 1.0)
    ends = []
    for name, a in (("end_w", end_w), ("end_slope", end_slope)):
        a = jnp.zeros((n,), dtype) if a is None else jnp.asarray(a, dtype)
        if a.ndim < 1 or a.shape[-1] != n:
            raise ValueError(f"{name} must have shape (..., {n}) (one per link); got {a.shape}")
        ends.append(a)
    tol = default_tol(dtype) if tol is None else tol
    return (theta_prev.astype(dtype), target.astype(dtype), lengths.astype(dtype), *ends,
            jnp.asarray(tol, dtype))


def min_displacement_ik(theta_prev, target, lengths, end_w=None, end_slope=None, *, tol=None,
                        max_iter=MAX_ITER) -> ChainIK:
    """θ = argmin ‖θ − θ_prev‖² subject to p(θ; end_w, end_slope) = target (module docstring).

    Pure and jittable; batched over the broadcast leading shape ``...`` of the arguments (a vmap).
    The dtype is that of ``theta_prev`` and ``target`` (lengths and deflections are cast to it).

    Args:
      theta_prev: ``(..., n)`` previous joint angles θ_{k−1}, rad (also the starting point).
      target: ``(..., 2)`` desired tip, m.
      lengths: ``(n,)`` link lengths, m.
      end_w: ``(..., n)`` end deflections w_j(L_j), m; ``None`` is rigid.
      end_slope: ``(..., n)`` end slopes w_j′(L_j), rad; ``None`` is rigid.
      tol: stopping tolerance, rad (tip: tol·ΣL m); default :func:`default_tol` of the dtype.
      max_iter: most SQP steps per point.

    Returns:
      :class:`ChainIK` with leading shape ``...``.
    """
    theta_prev, target, lengths, w, s, tol = _prepare(theta_prev, target, lengths, end_w,
                                                      end_slope, tol)
    n = lengths.shape[0]
    batch = jnp.broadcast_shapes(theta_prev.shape[:-1], target.shape[:-1], w.shape[:-1],
                                 s.shape[:-1])
    args = [jnp.broadcast_to(a, batch + a.shape[-1:]).reshape((-1, a.shape[-1]))
            for a in (theta_prev, target, w, s)]
    out = jax.vmap(lambda a, b, c, d: _solve_one(a, b, lengths, c, d, tol, max_iter))(*args)
    return ChainIK(out.theta.reshape(batch + (n,)),
                   *(x.reshape(batch) for x in out[1:]))


def min_displacement_chain(theta0, targets, lengths, end_w=None, end_slope=None, *, tol=None,
                           max_iter=MAX_ITER) -> ChainIKPath:
    """The greedy minimum-displacement chain over a path: one ``lax.scan``, θ_{−1} = ``theta0``.

    θ_k = :func:`min_displacement_ik` (θ_{k−1}, p_k, w_k, s_k): the oracle that the planner's ΣDj is
    compared with. A point that does not converge still passes on its (closest) θ_k.

    Args:
      theta0: ``(n,)`` initial configuration, rad.
      targets: ``(N, 2)`` path points, m.
      lengths: ``(n,)`` link lengths, m.
      end_w, end_slope: ``(N, n)`` end deflections (m) and slopes (rad) at each point's time;
        ``None`` is rigid.
      tol, max_iter: as in :func:`min_displacement_ik`.

    Returns:
      :class:`ChainIKPath`.
    """
    theta0, targets, lengths, w, s, tol = _prepare(theta0, targets, lengths, end_w, end_slope,
                                                   tol)
    n = lengths.shape[0]
    if theta0.shape != (n,) or targets.ndim != 2:
        raise ValueError(f"theta0 must have shape ({n},) and targets (N, 2); got "
                         f"{theta0.shape} and {targets.shape}")
    big_n = targets.shape[0]
    w, s = (jnp.broadcast_to(a, (big_n, n)) for a in (w, s))

    def point(prev, xs):
        p, wk, sk = xs
        sol = _solve_one(prev, p, lengths, wk, sk, tol, max_iter)
        dj = jnp.sum(jnp.square(sol.theta - prev))
        return sol.theta, (sol.theta, dj, sol.residual, sol.optimality, sol.iterations,
                           sol.converged)

    _, out = jax.lax.scan(point, theta0, (targets, w, s))
    return ChainIKPath(*out)


_chain_jit = jax.jit(min_displacement_chain, static_argnames=("max_iter",))


def reach_annulus(lengths, end_w=None) -> tuple[np.ndarray, np.ndarray]:
    """The reachable annulus [max(0, 2·max Le − ΣLe), ΣLe] of a chain, m (numpy, host side).

    A deflected link is a rigid segment of length Le_j = √(L_j² + w_j(L_j)²) turned by a constant
    angle (its end slope and atan2(w, L) only shift the next joint angles), so with known end
    deflections the annulus is exact too; ``end_w`` ``(..., n)`` gives one annulus per row.

    Returns:
      ``(inner, outer)`` radii, m, of shape ``end_w.shape[:-1]`` (scalars for a rigid chain).
    """
    le = np.asarray(lengths, dtype=np.float64)
    if end_w is not None:
        le = np.hypot(le, np.asarray(end_w, dtype=np.float64))
    outer = np.sum(le, axis=-1)
    return np.maximum(0.0, 2 * np.max(le, axis=-1) - outer), outer


def _finite(value, name: str, shape: tuple, unit: str) -> np.ndarray:
    text = f"a finite array of shape {shape} ({unit})".replace("None", "N")
    try:
        a = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise TypeError(f"{name} must be {text}, got {checks.show(value)}") from None
    if a.ndim != len(shape) or any(want is not None and got != want
                                   for got, want in zip(a.shape, shape, strict=True)):
        raise ValueError(f"{name} must be {text}; got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        bad = np.argwhere(~np.isfinite(a))[0]
        where = f"{name}[{', '.join(str(int(i)) for i in bad)}]"
        raise ValueError(f"{name} must be {text}; {where} is {float(a[tuple(bad)])!r}")
    return a


def solve_chain_ik(theta0, targets, lengths, end_w=None, end_slope=None, *, tol=None,
                   max_iter=MAX_ITER) -> ChainIKPath:
    """Checked :func:`min_displacement_chain` for user input: numpy float64 in and out.

    Raises:
      TypeError/ValueError: before anything is traced, naming the argument, its shape or its first
        non-finite entry, if ``lengths`` is not ``(n,)`` positive finite (n ≥ 2), ``theta0`` not
        ``(n,)``, ``targets`` not ``(N, 2)`` (N ≥ 1), ``end_w``/``end_slope`` not ``(N, n)`` finite.
      ValueError: if a point does not converge: one line naming the first such point (index and
        coordinates), its distance from the base and the chain's reach annulus (exact, with that
        point's end deflections), saying whether it is out of reach or (inside the annulus) the
        solver stopped short (near a singular configuration, or ``max_iter`` too small), and how
        many points failed.
    """
    le = _finite(lengths, "lengths", (None,), "m")
    if le.shape[0] < 2 or not np.all(le > 0):
        raise ValueError(f"lengths must be n >= 2 positive link lengths (m), got {checks.show(le)}")
    n = le.shape[0]
    th0 = _finite(theta0, "theta0", (n,), "rad")
    tg = _finite(targets, "targets", (None, 2), "m")
    big_n = tg.shape[0]
    if big_n == 0:
        raise ValueError("targets must hold at least one path point (N >= 1), got shape (0, 2)")
    w = np.zeros((big_n, n)) if end_w is None else _finite(end_w, "end_w", (big_n, n), "m")
    s = (np.zeros((big_n, n)) if end_slope is None
         else _finite(end_slope, "end_slope", (big_n, n), "rad"))
    if tol is not None:
        tol = checks.real(tol, "tol", positive=True, unit="rad")
    max_iter = checks.integer(max_iter, "max_iter", minimum=1)
    with jax.enable_x64(True):
        out = _chain_jit(th0, tg, le, w, s, tol=tol, max_iter=max_iter)
        out = ChainIKPath(*(np.asarray(a) for a in out))
    bad = np.flatnonzero(~out.converged)
    if bad.size:
        k = int(bad[0])
        x, y = tg[k]
        dist = float(np.hypot(x, y))
        inner, outer = reach_annulus(le, w[k])
        defl = " (with that point's end deflections)" if np.any(w[k]) else ""
        if dist > outer or dist < inner:
            why = (f"out of reach: distance {dist:.6g} m from the base, outside the reachable "
                   f"annulus [{inner:.6g}, {outer:.6g}] m{defl}; the closest tip is "
                   f"{out.residual[k]:.3g} m away")
        else:
            why = (f"not solved: distance {dist:.6g} m is inside the reachable annulus "
                   f"[{inner:.6g}, {outer:.6g}] m{defl} but after {int(out.iterations[k])} "
                   f"iterations the tip residual is {out.residual[k]:.3g} m and the optimality "
                   f"residual {out.optimality[k]:.3g} rad (near a singular configuration, or "
                   f"raise max_iter={max_iter})")
        raise ValueError(f"path point {k} at ({x:.6g}, {y:.6g}) m is {why}; {bad.size} of "
                         f"{big_n} points did not converge")
    return out
