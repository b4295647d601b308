"""The kinetic energy of a chain of rigid and flexible links (DESIGN §9–10), by quadrature.

Coordinates q = (θ_1..θ_n, η) with η the modal coordinates of the flexible links, base first.
Link j's points (the chain convention of :mod:`flexgps.physics.chain_kinematics`, plus the axial
foreshortening of an inextensible link) are

    R_j(x) = J_j + (x + u_j(x)) e(φ_j) + w_j(x) n(φ_j),   w_j = φ̂_j(x)·η_j,
    u_j(x) = −½ η_jᵀ C_j(x) η_j,   C_j(x) = ∫_0^x φ̂_j′ φ̂_j′ᵀ dξ,
    φ_j = Σ_{i≤j} θ_i + Σ_{i<j} w_i′(L_i),   J_{j+1} = R_j(L_j),

(u_j = w_j = 0 for a rigid link). T_exact = Σ_j ½∫ρ_j|Ṙ_j|² dx: Gauss–Legendre nodes on each
flexible link (μ_k = ρ w_k) and, for a rigid link (a uniform rod of its ``total_mass``), its
two-point Gauss rule with m/2 at each node, exact for a rod (|Ṙ|² is quadratic in x): the
rotational and translational energy together. Ṙ is a jvp of the point positions along q̇.

The model keeps T to second order in the modal coordinates, as the two-link model does
(:mod:`flexgps.physics._energy`): :func:`kinetic` is the Taylor polynomial of degree 2 in ε of
T_exact(θ, θ̇, εη, εη̇) at ε = 1, computed by nested jvps. The terms it drops are of third and
higher order in (η, η̇) (u̇², uẇ, u̇w and the η-dependence of the later links' foreshortening
products); they are no more accurate than u itself, which is a second-order expansion. Kept,
the modal rows are affine in (η, η̇, η̈) with coefficients that depend on the joint motion
only, and the modal mass ∂²T/∂η̇² depends on θ alone.

Since T − T_exact = O(|(η, η̇)|³), the model's modal rows are exactly the first-order Taylor
polynomial in z = (η, η̇, η̈) of T_exact's, and its joint rows the second-order one (each
derivative in Lagrange's equations lowers the order by at most one, and the rows of T are
polynomials of those degrees). The simulator therefore derives them from T_exact by the cheap
point-mass identity (:func:`inertial_forces`, :func:`momentum`) and Taylor coefficients in z;
:func:`kinetic` is the model's T itself (energy checks, tests).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from flexgps.physics.beam import gauss_legendre, shapes_np

__all__ = [
    "ChainModel",
    "FlexLink",
    "RigidLink",
    "inertial_forces",
    "kinetic",
    "kinetic_exact",
    "model",
    "momentum",
    "points",
]


class RigidLink(NamedTuple):
    """A rigid link as its two-point rod rule: x (2,) m, mu (2,) kg (m/2 each); L () m."""

    L: np.ndarray
    x: np.ndarray
    mu: np.ndarray


class FlexLink(NamedTuple):
    """A flexible link's quadrature tables (nq nodes, m modes).

    Attributes:
      L: () m.   x: (nq,) nodes, m.   mu: (nq,) ρ·weights, kg.
      phi: (nq, m) φ̂_i(x_k), 1/√kg.   C: (nq, m, m) ∫_0^{x_k} φ̂′φ̂′ᵀ, 1/(kg·m).
      end: (m,) φ̂_i(L).   slope: (m,) φ̂_i′(L), 1/(√kg·m).   C_end: (m, m) ∫_0^L φ̂′φ̂′ᵀ.
      omega: (m,) ω_i, rad/s.   zeta: (m,) ζ_i.
    """

    L: np.ndarray
    x: np.ndarray
    mu: np.ndarray
    phi: np.ndarray
    C: np.ndarray
    end: np.ndarray
    slope: np.ndarray
    C_end: np.ndarray
    omega: np.ndarray
    zeta: np.ndarray


class ChainModel(NamedTuple):
    """The chain's tables: ``links`` per link a :class:`RigidLink` or :class:`FlexLink` (the
    tuple's structure, i.e. which links bend and how many modes each keeps, is static)."""

    links: tuple

    @property
    def n(self) -> int:
        return len(self.links)

    @property
    def sizes(self) -> tuple[int, ...]:
        """Modes of each flexible link, base first."""
        return tuple(int(k.omega.shape[0]) for k in self.links if isinstance(k, FlexLink))

    @property
    def modes(self) -> int:
        return sum(self.sizes)

    @property
    def lengths(self):
        return jnp.stack([jnp.asarray(k.L) for k in self.links])

    def flex(self) -> tuple[FlexLink, ...]:
        return tuple(k for k in self.links if isinstance(k, FlexLink))


def nodes(modes_lam: float) -> int:
    """Gauss nodes on a flexible link: products of modes oscillate with up to 2λ_m over L (λ_m
    over the half-length Gauss works on), resolved to rounding by λ_m + 24 nodes."""
    return int(math.ceil(modes_lam)) + 24


def model(chain) -> ChainModel:
    """The :class:`ChainModel` of a concrete :class:`~flexgps.physics.chain.Chain` (numpy
    float64; Python level)."""
    links = []
    for link in chain.links:
        L = float(link.length)
        if not link.flexible:
            half = 0.5 * L / math.sqrt(3.0)
            m = float(link.total_mass)
            links.append(RigidLink(np.float64(L), np.array([0.5 * L - half, 0.5 * L + half]),
                                   np.array([0.5 * m, 0.5 * m])))
            continue
        basis = link.modal_basis()
        nq = nodes(float(np.max(basis.lam)))
        xq, wq = gauss_legendre(nq, 0.0, L)
        inner = []
        for xk in xq:  # C(x_k) by a nested rule on [0, x_k]
            xi, wi = gauss_legendre(nq, 0.0, float(xk))
            d = shapes_np(basis, xi, 1)
            inner.append((d * wi[:, None]).T @ d)
        d1 = shapes_np(basis, xq, 1)
        m = basis.modes
        links.append(FlexLink(
            L=np.float64(L), x=xq, mu=float(basis.rho) * wq, phi=shapes_np(basis, xq),
            C=np.array(inner), end=shapes_np(basis, np.array(L)),
            slope=shapes_np(basis, np.array(L), 1), C_end=(d1 * wq[:, None]).T @ d1,
            omega=np.asarray(basis.omega, dtype=np.float64),
            zeta=np.broadcast_to(np.asarray(link.damping, dtype=np.float64), (m,)).copy(),
        ))
    return ChainModel(tuple(links))


def split(model: ChainModel, eta) -> tuple:
    """η (M,) as one (m_j,) piece per flexible link."""
    out, at = [], 0
    for m in model.sizes:
        out.append(eta[at:at + m])
        at += m
    return tuple(out)


def points(model: ChainModel, q):
    """(P, 2) positions of every mass point (rigid rods' nodes, flexible links' nodes), and the
    (n,) end deflections and (n,) end slopes (0 for rigid links), at q = (θ (n,), η (M,))."""
    n = model.n
    theta, etas = q[:n], split(model, q[n:])
    joint = jnp.zeros((2,), q.dtype)
    phi, carried, k = jnp.zeros((), q.dtype), jnp.zeros((), q.dtype), 0
    out = []
    for j, tab in enumerate(model.links):
        phi = phi + theta[j] + carried
        e = jnp.stack([jnp.cos(phi), jnp.sin(phi)])
        nrm = jnp.stack([-jnp.sin(phi), jnp.cos(phi)])
        if isinstance(tab, RigidLink):
            out.append(joint[None, :] + tab.x[:, None] * e[None, :])
            joint = joint + tab.L * e
            carried = jnp.zeros((), q.dtype)
            continue
        eta = etas[k]
        k += 1
        w = tab.phi @ eta
        u = -0.5 * (jnp.einsum("kij,j->ki", tab.C, eta) @ eta)
        out.append(joint[None, :] + (tab.x + u)[:, None] * e[None, :] + w[:, None] * nrm[None, :])
        u_end = -0.5 * (eta @ (tab.C_end @ eta))
        joint = joint + (tab.L + u_end) * e + (tab.end @ eta) * nrm
        carried = tab.slope @ eta
    return jnp.concatenate(out, axis=0)


def masses(model: ChainModel):
    """(P,) the point masses of :func:`points`, kg."""
    return jnp.concatenate([jnp.asarray(tab.mu) for tab in model.links])


def kinetic_exact(model: ChainModel, q, qd):
    """½Σμ|Ṙ|² (J) with the kinematics above kept whole (all orders in η)."""
    _, vel = jax.jvp(lambda qq: points(model, qq), (q,), (qd,))
    mu = masses(model).astype(q.dtype)
    return 0.5 * jnp.sum(mu * jnp.sum(vel * vel, axis=-1))


def momentum(model: ChainModel, q, qd):
    """∂T_exact/∂q̇ = Σ μ_k J_kᵀ Ṙ_k (n + M,), J_k = ∂R_k/∂q: one jvp and one vjp of the points."""
    _, pull = jax.vjp(lambda qq: points(model, qq), q)
    _, vel = jax.jvp(lambda qq: points(model, qq), (q,), (qd,))
    return pull(masses(model).astype(q.dtype)[:, None] * vel)[0]


def inertial_forces(model: ChainModel, q, qd, qdd):
    """d/dt ∂T_exact/∂q̇ − ∂T_exact/∂q = Σ μ_k J_kᵀ R̈_k (n + M,): joint rows N·m, modal √kg·m/s².

    The point-mass identity (∂Ṙ/∂q = J̇, so the J̇ᵀṘ terms cancel): R̈ = J q̈ + J̇ q̇ is a jvp of
    the velocities along (q̇, q̈), and Jᵀ one vjp of the points. Far cheaper to compile than
    Lagrange's equations by nested autodiff of T (measured 5 s against 40 s for the modal rows).
    """
    pts = lambda qq: points(model, qq)  # noqa: E731
    _, pull = jax.vjp(pts, q)
    _, acc = jax.jvp(lambda qq, vv: jax.jvp(pts, (qq,), (vv,))[1], (q, qd), (qd, qdd))
    return pull(masses(model).astype(q.dtype)[:, None] * acc)[0]


def kinetic(model: ChainModel, q, qd):
    """The model's T(q, q̇) (J): :func:`kinetic_exact` to second order in (η, η̇)."""
    n = model.n

    def scaled(eps):
        scale = jnp.concatenate([jnp.ones((n,), q.dtype), jnp.broadcast_to(eps, q[n:].shape)])
        return kinetic_exact(model, q * scale, qd * scale)

    def first(eps):
        return jax.jvp(scaled, (eps,), (jnp.ones((), q.dtype),))

    zero, one = jnp.zeros((), q.dtype), jnp.ones((), q.dtype)
    (t0, t1), (_, t2) = jax.jvp(first, (zero,), (one,))
    return t0 + t1 + 0.5 * t2


def potential(model: ChainModel, q):
    """V = ½Σ ω_i² η_i² over every flexible link's modes (J); the plane is horizontal."""
    k2 = stiffness(model, q.dtype)
    eta = q[model.n:]
    return 0.5 * jnp.sum(k2 * eta * eta)


def damping(model: ChainModel, dtype):
    """(M,) 2ζ_iω_i, 1/s (Rayleigh: the modal damping forces are 2ζωη̇)."""
    return jnp.concatenate([jnp.zeros((0,), dtype)] + [
        2.0 * jnp.asarray(t.zeta, dtype) * jnp.asarray(t.omega, dtype) for t in model.flex()])


def stiffness(model: ChainModel, dtype):
    """(M,) ω_i², 1/s²."""
    return jnp.concatenate([jnp.zeros((0,), dtype)]
                           + [jnp.asarray(t.omega, dtype) ** 2 for t in model.flex()])
