"""Forward kinematics of a planar chain of rigid and flexible links (DESIGN §10).

Conventions (the paper's eqs. 1–2, chained):

* ``theta = (θ1, …, θn)`` in rad; θ1 is link 1's angle from the base x axis and θj (j ≥ 2) is
  link j's angle *relative to the end tangent of link j−1*;
* link j has undeformed length L_j and, when flexible, transverse deflection w_j(x) (m) at station
  x ∈ [0, L_j], positive towards its left normal; its end deflection is w_j(L_j) and its end slope
  w_j′(L_j) (rad, small); a rigid link has w ≡ 0;
* link j's undeformed axis has the absolute angle
  φ_j = Σ_{i≤j} θ_i + Σ_{i<j} w_i′(L_i),
  and its points are R_j(x) = J_j + x e(φ_j) + w_j(x) n(φ_j) with J_1 = 0 and
  J_{j+1} = R_j(L_j), e(a) = (cos a, sin a), n(a) = (−sin a, cos a).

For n = 2 with a rigid link 1 this is eqs. (1)–(2) exactly (link 2's slope never enters the tip).
Every function is pure, jittable and broadcasts over leading dimensions: ``theta`` may be one
configuration ``(n,)`` or a population ``(P, n)``; deflections broadcast against it.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

__all__ = ["absolute_angles", "body_points", "joint_positions", "tip_position"]


def _theta(theta, lengths) -> tuple[jax.Array, jax.Array]:
    theta = jnp.asarray(theta)
    lengths = jnp.asarray(lengths)
    if lengths.ndim != 1 or lengths.shape[0] < 2:
        raise ValueError(f"lengths must have shape (n,) with n >= 2; got {tuple(lengths.shape)}")
    n = lengths.shape[0]
    if theta.ndim < 1 or theta.shape[-1] != n:
        raise ValueError(
            f"theta must have shape (..., {n}) (one angle per link, rad); got {tuple(theta.shape)}"
        )
    return theta, lengths


def _ends(theta, end_w, end_slope):
    """The end deflections and slopes broadcast to theta's shape (zeros for ``None``)."""
    zero = jnp.zeros((), theta.dtype)
    w = zero if end_w is None else jnp.asarray(end_w)
    s = zero if end_slope is None else jnp.asarray(end_slope)
    shape = jnp.broadcast_shapes(theta.shape, jnp.shape(w), jnp.shape(s))
    if shape != theta.shape:  # deflections may add leading axes the angles lack
        theta = jnp.broadcast_to(theta, shape)
    return theta, jnp.broadcast_to(w, shape), jnp.broadcast_to(s, shape)


def _per_link(lengths, like) -> jax.Array:
    """``(n,)`` lengths broadcast to ``like``'s ``(..., n)`` shape, explicitly (rank promotion
    is an error under ``jax_numpy_rank_promotion='raise'``)."""
    return jnp.broadcast_to(lengths, like.shape)


def absolute_angles(theta, lengths, end_slope=None) -> jax.Array:
    """φ_j = Σ_{i≤j} θ_i + Σ_{i<j} w_i′(L_i): each link's undeformed axis angle, rad.

    Args:
      theta: ``(..., n)`` joint angles, rad.
      lengths: ``(n,)`` link lengths, m (only its size is used).
      end_slope: ``(..., n)`` end slopes w_j′(L_j), rad (0 for rigid links); ``None`` is rigid.

    Returns:
      ``(..., n)`` angles, rad.
    """
    theta, lengths = _theta(theta, lengths)
    theta, _, s = _ends(theta, None, end_slope)
    carried = jnp.concatenate([jnp.zeros_like(s[..., :1]), s[..., :-1]], axis=-1)
    return jnp.cumsum(theta + carried, axis=-1)


def joint_positions(theta, lengths, end_w=None, end_slope=None) -> jax.Array:
    """Base, joints and tip: J_1 = 0, J_{j+1} = J_j + L_j e(φ_j) + w_j(L_j) n(φ_j), m.

    Args:
      theta: ``(..., n)`` joint angles, rad.
      lengths: ``(n,)`` link lengths, m.
      end_w: ``(..., n)`` end deflections w_j(L_j), m (0 for rigid links); ``None`` is rigid.
      end_slope: ``(..., n)`` end slopes w_j′(L_j), rad; ``None`` is rigid.

    Returns:
      ``(..., n + 1, 2)`` points (x, y): the base, joints 2..n, the tip.
    """
    theta, lengths = _theta(theta, lengths)
    theta, w, s = _ends(theta, end_w, end_slope)
    phi = absolute_angles(theta, lengths, s)
    c, si = jnp.cos(phi), jnp.sin(phi)
    lb = _per_link(lengths, c)
    steps = jnp.stack([lb * c - w * si, lb * si + w * c], axis=-1)
    base = jnp.zeros_like(steps[..., :1, :])
    return jnp.concatenate([base, jnp.cumsum(steps, axis=-2)], axis=-2)


def tip_position(theta, lengths, end_w=None, end_slope=None) -> jax.Array:
    """The end effector J_{n+1}, ``(..., 2)`` m (the fitness's hot path; see
    :func:`joint_positions` for the arguments)."""
    theta, lengths = _theta(theta, lengths)
    theta, w, s = _ends(theta, end_w, end_slope)
    phi = absolute_angles(theta, lengths, s)
    c, si = jnp.cos(phi), jnp.sin(phi)
    lb = _per_link(lengths, c)
    x = jnp.sum(lb * c - w * si, axis=-1)
    y = jnp.sum(lb * si + w * c, axis=-1)
    return jnp.stack([x, y], axis=-1)


def body_points(theta, lengths, stations, w, end_slope=None) -> jax.Array:
    """Points of every (deflected) link at given stations, m.

    Args:
      theta: ``(..., n)`` joint angles, rad.
      lengths: ``(n,)`` link lengths, m.
      stations: ``(n, S)`` stations x along each link, m, from 0 (its joint) to L_j (its end):
        the last station of each link must be L_j for the chain to close.
      w: ``(..., n, S)`` deflections w_j(x) at those stations, m (zeros for rigid links).
      end_slope: ``(..., n)`` end slopes w_j′(L_j), rad; ``None`` is rigid.

    Returns:
      ``(..., n, S, 2)`` points; ``[..., j, -1, :]`` is joint j+1 (the tip for j = n−1).
    """
    theta, lengths = _theta(theta, lengths)
    stations = jnp.asarray(stations)
    w = jnp.asarray(w)
    end_w = w[..., :, -1]
    theta, ew, s = _ends(theta, end_w, end_slope)
    shape = ew.shape + w.shape[-1:]  # (..., n, S): every operand written out to it
    w = jnp.broadcast_to(w, shape)
    stations = jnp.broadcast_to(stations, shape)
    joints = joint_positions(theta, lengths, ew, s)[..., :-1, :]  # (..., n, 2)
    phi = absolute_angles(theta, lengths, s)[..., None]  # (..., n, 1)
    c, si = jnp.cos(phi), jnp.sin(phi)
    px = joints[..., 0:1] + stations * c - w * si
    py = joints[..., 1:2] + stations * si + w * c
    return jnp.stack([px, py], axis=-1)
