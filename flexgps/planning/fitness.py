"""Fitness functions of the Generalized Pattern Search planner (paper eqs. 12–15; DESIGN §1).

The default planner is *sequential*: at path point k the genes are (θ1, θ2), the reference is the
previous point's angles θ_{k−1}, and

* GA objective (eq. 12):  F = C1·Ee + C2·Dj,  C2 = 1 − C1,
* Ee (eq. 13 for one point, the PS objective eq. 15): ‖p(θ, w_k) − p_k‖, m,
* Dj (eq. 14 for one step): ‖θ − θ_{k−1}‖², rad² (plain differences, not wrapped: the GA bounds are
  a ±π window around θ_{k−1}, so the difference is unambiguous).

Ee is in m and Dj in rad², so C1 is a weight between unlike units, as in the paper.

All JAX functions are pure, jittable and broadcast over leading dimensions, so one individual
``(2,)`` or a population ``(P, 2)`` needs no vmap and ``jax.jit(point_fitness)`` compiles to one
fused elementwise kernel. Failures are values: NaN (from NaN/inf genes or targets) becomes +inf.

Independent reference implementations (NumPy, pure Python) live in ``benchmarks/references.py``,
outside the shipped package: the tests compare against them and the benchmarks time them.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from flexgps.physics.kinematics import _tip_xy, broadcast_leading

__all__ = [
    "BRANCH_PENALTY",
    "branch_penalty",
    "joint_displacement",
    "nan_to_inf",
    "path_error",
    "path_fitness",
    "point_fitness",
    "tracking_error",
]


def _pair(name: str, a, what: str) -> jax.Array:
    a = jnp.asarray(a)
    if a.ndim < 1 or a.shape[-1] != 2:
        raise ValueError(f"{name} must have shape (..., 2) {what}; got shape {tuple(a.shape)}")
    return a


def nan_to_inf(f) -> jax.Array:
    """Replace NaN by +inf (a failed evaluation ranks last in a minimisation)."""
    return jnp.where(jnp.isnan(f), jnp.inf, f)


def tracking_error(theta, target, w_tip, L1, L2) -> jax.Array:
    """Tip tracking error Ee = ‖p(θ) − p_k‖, m (eq. 13 for one point; the PS objective, eq. 15).

    Args:
      theta: ``(..., 2)`` joint angles, rad.
      target: ``(..., 2)`` desired tip position p_k, m (broadcast with ``theta``).
      w_tip: tip deflection w(L2, t_k), m, broadcastable to ``theta[..., 0]``.
      L1, L2: link lengths, m.

    Returns:
      ``(...)`` error, m; NaN becomes +inf.
    """
    theta = _pair("theta", theta, "(θ1, θ2) in rad")
    target = _pair("target", target, "(x, y) in m")
    t1, t2, w, px, py = broadcast_leading(
        theta[..., 0], theta[..., 1], w_tip, target[..., 0], target[..., 1]
    )
    x, y = _tip_xy(t1, t2, w, L1, L2)
    dx, dy = x - px, y - py
    return nan_to_inf(jnp.sqrt(dx * dx + dy * dy))


def joint_displacement(theta, theta_prev) -> jax.Array:
    """Joint displacement Dj = ‖θ − θ_{k−1}‖² = Σ_j (θ_j − θ_{k−1,j})², rad² (eq. 14, one step).

    Args:
      theta: ``(..., 2)`` joint angles, rad.
      theta_prev: ``(..., 2)`` previous point's angles θ_{k−1}, rad (broadcast with ``theta``).

    Returns:
      ``(...)`` displacement, rad²; NaN becomes +inf.
    """
    theta = _pair("theta", theta, "(θ1, θ2) in rad")
    theta_prev = _pair("theta_prev", theta_prev, "(θ1, θ2) in rad")
    d1 = theta[..., 0] - theta_prev[..., 0]
    d2 = theta[..., 1] - theta_prev[..., 1]
    return nan_to_inf(d1 * d1 + d2 * d2)


def point_fitness(theta, target, theta_prev, w_tip, c1, L1, L2) -> jax.Array:
    """GA objective at one path point, F = C1·Ee + (1 − C1)·Dj (eq. 12 with eqs. 13–14).

    Written with plain broadcasting, so ``theta`` may be one individual ``(2,)`` or a population
    ``(P, 2)``; ``c1`` may be vmapped (a weight sweep).

    Args:
      theta: ``(..., 2)`` genes (θ1, θ2), rad.
      target: ``(2,)`` (or broadcastable ``(..., 2)``) desired tip p_k, m.
      theta_prev: ``(2,)`` (or broadcastable) previous point's angles θ_{k−1}, rad.
      w_tip: tip deflection at t_k, m (scalar or broadcastable to ``theta[..., 0]``).
      c1: weight C1 of the tracking error (C2 = 1 − C1 weights Dj), dimensionless.
      L1, L2: link lengths, m.

    Returns:
      ``(...)`` fitness (to minimise); NaN (e.g. from NaN or inf inputs) becomes +inf.
    """
    theta = _pair("theta", theta, "(θ1, θ2) in rad")
    target = _pair("target", target, "(x, y) in m")
    theta_prev = _pair("theta_prev", theta_prev, "(θ1, θ2) in rad")
    t1, t2, w, px, py, p1, p2 = broadcast_leading(  # explicit broadcasts: fused, free
        theta[..., 0],
        theta[..., 1],
        w_tip,
        target[..., 0],
        target[..., 1],
        theta_prev[..., 0],
        theta_prev[..., 1],
    )
    x, y = _tip_xy(t1, t2, w, L1, L2)
    dx, dy = x - px, y - py
    d1, d2 = t1 - p1, t2 - p2
    f = c1 * jnp.sqrt(dx * dx + dy * dy) + (1 - c1) * (d1 * d1 + d2 * d2)
    return nan_to_inf(f)


def _path_args(thetas, targets):
    thetas = _pair("thetas", thetas, "(θ1, θ2) per path point in rad")
    targets = _pair("targets", targets, "(x, y) per path point in m")
    if thetas.ndim < 2:
        raise ValueError(f"thetas must have shape (..., n, 2); got shape {tuple(thetas.shape)}")
    if targets.ndim < 1 or targets.shape[-2:-1] not in ((thetas.shape[-2],), (1,), ()):
        raise ValueError(
            f"targets must have shape (n, 2) with n = {thetas.shape[-2]} path points "
            f"(from thetas); got shape {tuple(targets.shape)}"
        )
    return thetas, targets


def path_error(thetas, targets, w_tips, L1, L2) -> jax.Array:
    """Whole-path tracking error Σ_k ‖p(θ_k, w_k) − p_k‖, m (eq. 15; eq. 13 over the path).

    Args:
      thetas: ``(..., n, 2)`` angles at the n path points (e.g. ``(P, n, 2)``), rad.
      targets: ``(n, 2)`` desired tip positions, m.
      w_tips: ``(n,)`` tip deflections at the path times, m (or a scalar).
      L1, L2: link lengths, m.

    Returns:
      ``(...)`` summed error, m; NaN becomes +inf.
    """
    thetas, targets = _path_args(thetas, targets)
    return jnp.sum(tracking_error(thetas, targets, w_tips, L1, L2), axis=-1)


def path_fitness(thetas, targets, theta0, w_tips, c1, L1, L2) -> jax.Array:
    """Whole-path GA objective C1·Σ_k Ee_k + (1 − C1)·Σ_k Dj_k (eqs. 12–14, all 2n angles at once).

    Dj_k = ‖θ_k − θ_{k−1}‖² over consecutive points, starting from θ_{−1} = ``theta0``.

    Args:
      thetas: ``(..., n, 2)`` angles at the n path points (e.g. ``(P, n, 2)``), rad.
      targets: ``(n, 2)`` desired tip positions, m.
      theta0: ``(2,)`` initial configuration, rad (or ``(..., 2)`` broadcastable per individual).
      w_tips: ``(n,)`` tip deflections at the path times, m (or a scalar).
      c1: weight C1, dimensionless.
      L1, L2: link lengths, m.

    Returns:
      ``(...)`` fitness; NaN becomes +inf.
    """
    thetas, targets = _path_args(thetas, targets)
    theta0 = _pair("theta0", theta0, "(θ1, θ2) in rad")
    ee = jnp.sum(tracking_error(thetas, targets, w_tips, L1, L2), axis=-1)
    first = jnp.broadcast_to(theta0[..., None, :], thetas.shape[:-2] + (1, 2))
    prev = jnp.concatenate([first.astype(thetas.dtype), thetas[..., :-1, :]], axis=-2)
    d = thetas - prev
    dj = jnp.sum(d * d, axis=(-2, -1))
    return nan_to_inf(c1 * ee + (1 - c1) * dj)


#: The objective's penalty of a configuration on a forbidden elbow branch
#: (:mod:`flexgps.planning.branches`): above any feasible C1·Ee + C2·Dj (Ee ≤ 2.5 m for the
#: paper's arm, Dj ≤ 2π² rad² in the ±π window).
BRANCH_PENALTY = 100.0


def branch_penalty(theta, branch, w_tip, L2) -> jax.Array:
    """:data:`BRANCH_PENALTY` where ``theta`` is off its required elbow branch, else 0.

    Branch 0 ("elbow down") has sin q2 ≥ 0 and branch 1 sin q2 ≤ 0, q2 = θ2 + atan2(w, L2) the
    equivalent rigid link's elbow angle (as :func:`flexgps.physics.kinematics.inverse_kinematics`);
    a configuration with sin q2 = 0 (the straight arm, where the branches meet) is on both.

    Args:
      theta: ``(..., 2)`` joint angles, rad; branch: int, 0, 1 or −1 (either), broadcastable
        to ``theta[..., 0]``; w_tip: m, broadcastable; L2: m.

    Returns:
      ``(...)`` penalty, in the objective's units.
    """
    theta = _pair("theta", theta, "(θ1, θ2) in rad")
    t2, w, b = broadcast_leading(theta[..., 1], w_tip, branch)  # explicit (no rank promotion)
    s = jnp.sin(t2 + jnp.arctan2(w, L2))
    off = ((b == 0) & (s < 0)) | ((b == 1) & (s > 0))
    return jnp.where(off, BRANCH_PENALTY, 0.0).astype(theta.dtype)
