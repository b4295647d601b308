"""Deflections of a chain's flexible links in time: the paper's models, per link (DESIGN §10).

Each flexible link j is the paper's clamped-free beam with its own modes; under the ``"free"``
model (the paper's eq. 11) it vibrates freely from the same initial shape w_0 as the two-link
arm's link 2 (default: the static tip-load shape with end deflection δ0), and under ``"rigid"``
w ≡ 0. As in the paper, these deflections do not depend on the motion, so at a path time t_k the
tip is a function of the joint angles alone and the planner's fitness stays a closed form. The
motion-dependent (coupled) model is the judge of the two-link arm (DESIGN §9); for chains it is
not yet built.

Each link's model is :func:`flexgps.physics.deflection.make_deflection` of that link as a beam
(:meth:`flexgps.physics.chain.Link.beam`): one implementation of the modes and of the initial-shape
projection serves both arms.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from flexgps.physics import deflection
from flexgps.physics.beam import shapes, shapes_np
from flexgps.physics.chain import Chain

__all__ = [
    "ChainDeflection",
    "body_deflection",
    "end_deflection",
    "make_chain_deflection",
    "modal_body_deflection",
]


class ChainDeflection(NamedTuple):
    """The free-vibration models of a chain's links (``None`` for a rigid link).

    Attributes:
      links: per link, a :class:`~flexgps.physics.deflection.Deflection` or ``None``.
      slope_tip: per link, (m,) φ̂_i′(L_j) in 1/(√kg·m), or ``None`` for a rigid link.
    """

    links: tuple[deflection.Deflection | None, ...]
    slope_tip: tuple[np.ndarray | None, ...]


def make_chain_deflection(
    chain: Chain,
    model: str = "free",
    w0: str | Callable[[np.ndarray], np.ndarray] = "tip-load",
    *,
    delta0: float = 0.01,
    mode: int = 1,
) -> ChainDeflection:
    """Each flexible link's model, as :func:`~flexgps.physics.deflection.make_deflection` builds
    it for the two-link arm's link 2 (same arguments, applied to every flexible link)."""
    if not isinstance(chain, Chain):
        raise TypeError(f"make_chain_deflection: chain must be a Chain, got {type(chain).__name__}")
    links, slopes = [], []
    for link in chain.links:
        if not link.flexible:
            links.append(None)
            slopes.append(None)
            continue
        d = deflection.make_deflection(link.beam(), model, w0, delta0=delta0, mode=mode)
        links.append(d)
        slopes.append(shapes_np(d.basis, np.array(float(d.basis.length)), 1))
    return ChainDeflection(tuple(links), tuple(slopes))


def _per_mode(values, t: jax.Array) -> jax.Array:
    """``(m,)`` per-mode values as ``(1, …, 1, m)`` against ``t[..., None]``: the broadcast
    written out (implicit rank promotion is an error under ``jax_numpy_rank_promotion='raise'``)."""
    return jnp.asarray(values, t.dtype).reshape((1,) * t.ndim + (-1,))


def _modal(amplitudes, d: deflection.Deflection, t: jax.Array) -> jax.Array:
    amp = _per_mode(amplitudes, t) * _per_mode(d.eta0, t)
    return jnp.sum(amp * jnp.cos(t[..., None] * _per_mode(d.omega, t)), axis=-1)


def end_deflection(model: ChainDeflection, t) -> tuple[jax.Array, jax.Array]:
    """End deflections w_j(L_j, t) and end slopes w_j′(L_j, t) of every link (eqs. 8, 11).

    Args:
      model: from :func:`make_chain_deflection`.
      t: times, s, any shape.

    Returns:
      ``(w, slope)``, each ``t.shape + (n,)``: m and rad; zeros for rigid links.
    """
    t = jnp.asarray(t)
    t = t.astype(jnp.result_type(t, 1.0))
    w, s = [], []
    for d, slope in zip(model.links, model.slope_tip, strict=True):
        if d is None:
            w.append(jnp.zeros_like(t))
            s.append(jnp.zeros_like(t))
        else:
            w.append(_modal(d.phi_tip, d, t))
            s.append(_modal(slope, d, t))
    return jnp.stack(w, axis=-1), jnp.stack(s, axis=-1)


def body_deflection(model: ChainDeflection, stations, t) -> jax.Array:
    """w_j(x, t) at each link's stations, m.

    Args:
      model: from :func:`make_chain_deflection`.
      stations: ``(n, S)`` stations along each link, m.
      t: times, s, shape ``(...)``.

    Returns:
      ``(..., n, S)`` deflections (zeros for rigid links).
    """
    t = jnp.asarray(t)
    t = t.astype(jnp.result_type(t, 1.0))
    stations = jnp.asarray(stations, t.dtype)
    rows = []
    for j, d in enumerate(model.links):
        if d is None:
            rows.append(jnp.zeros(t.shape + stations.shape[1:], t.dtype))
            continue
        phi = shapes(d.basis, stations[j]).astype(t.dtype)  # (S, m)
        eta = _per_mode(d.eta0, t) * jnp.cos(t[..., None] * _per_mode(d.omega, t))
        rows.append(jnp.einsum("sm,...m->...s", phi, eta))
    return jnp.stack(rows, axis=-2)


def modal_body_deflection(model: ChainDeflection, stations, eta) -> jax.Array:
    """w_j(x) = Σ_i φ̂_ji(x) η_ji at each link's stations for given modal coordinates, m: the
    coupled model's bodies (:mod:`flexgps.physics.chain_dynamics` uses the same
    mass-normalised clamped-free modes, in the same order).

    Args:
      model: from :func:`make_chain_deflection` (its modes' shapes only are used).
      stations: ``(n, S)`` stations along each link, m.
      eta: ``(..., M)`` every flexible link's modal coordinates, base first, √kg·m (a
        ``ChainSimulation``'s ``eta``).

    Returns:
      ``(..., n, S)`` deflections (zeros for rigid links).
    """
    eta = jnp.asarray(eta)
    stations = jnp.asarray(stations, eta.dtype)
    rows, at = [], 0
    for j, d in enumerate(model.links):
        if d is None:
            rows.append(jnp.zeros(eta.shape[:-1] + stations.shape[1:], eta.dtype))
            continue
        phi = shapes(d.basis, stations[j]).astype(eta.dtype)  # (S, m)
        k = phi.shape[-1]
        rows.append(jnp.einsum("sm,...m->...s", phi, eta[..., at:at + k]))
        at += k
    if at != eta.shape[-1]:
        raise ValueError(f"modal_body_deflection: eta must hold the chain's {at} modes (last "
                         f"axis), got shape {eta.shape}")
    return jnp.stack(rows, axis=-2)
