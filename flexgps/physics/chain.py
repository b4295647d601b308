"""Arms as chains of links: any sequence of rigid and flexible links (DESIGN §10).

A :class:`Link` is rigid (a length and a mass) or flexible (an Euler–Bernoulli beam: a length,
EI, ρ, retained modes and their damping); a link is flexible exactly when it has an ``EI``. A
:class:`Chain` of n ≥ 2 links has n revolute joints: joint j turns link j relative to the end of
link j−1, and link j is clamped to link j−1's *deflected* end, turned by its end slope w′(L)
(see :mod:`flexgps.physics.chain_kinematics`).

The paper's arm (rigid link 1, flexible link 2) is :class:`~flexgps.physics.arm.Arm`;
``Arm(links=(Link(length=0.5), Link(length=0.75, EI=2.4507, rho=0.5)))`` builds exactly that
``Arm`` (the two-link code path, bit for bit), and any other chain builds a :class:`Chain`.

Validation happens at construction, at the Python boundary, and every message names the link
and the field: ``Chain.links[2].EI must be a positive finite number (N·m²), got -1.0``.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from flexgps import _checks as checks
from flexgps.physics.beam import MAX_MODES, ModalBasis

__all__ = ["Chain", "Link", "MAX_LINKS"]

#: Bound on the number of links: every joint is a gene of the GA, and the minimum-displacement
#: oracle solves an n × n system per point; 16 joints is far beyond any planar arm.
MAX_LINKS = 16

_FLEX_ONLY = ("EI", "rho", "modes", "damping")


def _real(value, name: str, *, positive: bool, unit: str) -> float:
    expected = f"a positive finite number ({unit})" if positive else (
        f"a finite non-negative number ({unit})"
    )
    checks.real_array(value, name, minimum=None if positive else 0.0, positive=positive,
                      expected=expected)
    arr = np.asarray(value, dtype=np.float64)
    if arr.ndim:
        raise ValueError(f"{name} must be {expected}, got {checks.show(value)} (not a scalar)")
    return float(arr)


@dataclasses.dataclass(frozen=True)
class Link:
    """One link of a planar chain.

    Attributes:
      length: undeformed length L, m.
      mass: total mass of a rigid link, kg; default (None) is 0 (a rigid link's mass matters only
        to the dynamics). A flexible link's mass is ρ·L: giving ``mass`` with ``EI`` is an error.
      EI: bending stiffness, N·m²; ``None`` (default) makes the link rigid.
      rho: mass per length of a flexible link, kg/m (required with ``EI``).
      modes: retained vibration modes of a flexible link, 1..30 (default 3).
      damping: modal damping ratio ζ of a flexible link, one number or one per mode (0.01).
    """

    length: float
    mass: float | None = None
    EI: float | None = None
    rho: float | None = None
    modes: int | None = None
    damping: float | tuple[float, ...] | None = None

    def __post_init__(self):
        self._validate("Link")

    # -- validation (a chain re-runs it with the link's place in the name) -------------------
    def _validate(self, where: str) -> None:
        set_ = object.__setattr__
        set_(self, "length", _real(self.length, f"{where}.length", positive=True, unit="m"))
        if self.mass is not None:
            set_(self, "mass", _real(self.mass, f"{where}.mass", positive=False, unit="kg"))
        if self.EI is None:
            given = [name for name in _FLEX_ONLY if getattr(self, name) is not None]
            if given:
                raise ValueError(
                    f"{where}.{given[0]} is given but {where}.EI is not: a link is flexible "
                    f"exactly when it has an EI (N·m²); give EI and rho, or drop {given[0]}"
                )
            return
        set_(self, "EI", _real(self.EI, f"{where}.EI", positive=True, unit="N·m²"))
        if self.mass is not None:  # the dynamics and Arm(links=…) take ρ·L: refuse, not ignore
            raise ValueError(
                f"{where}.mass is given but {where}.EI is too: a flexible link's mass is "
                f"rho·length (kg), set by rho (kg/m); drop mass (it is for rigid links)"
            )
        if self.rho is None:
            raise ValueError(
                f"{where}.rho must be a positive finite number (kg/m) for a flexible link "
                f"(EI = {self.EI!r}), got None"
            )
        set_(self, "rho", _real(self.rho, f"{where}.rho", positive=True, unit="kg/m"))
        modes = 3 if self.modes is None else self.modes
        checks.integer(modes, f"{where}.modes", minimum=1, maximum=MAX_MODES,
                       expected=f"an integer in 1..{MAX_MODES}")
        set_(self, "modes", int(modes))
        set_(self, "damping", _damping(self.damping, self.modes, f"{where}.damping"))

    @property
    def flexible(self) -> bool:
        """Whether the link is an Euler–Bernoulli beam (it has an ``EI``)."""
        return self.EI is not None

    @property
    def total_mass(self) -> float:
        """The link's mass, kg (``mass``, or ρ·L for a flexible link without one, else 0)."""
        if self.mass is not None:
            return self.mass
        return self.rho * self.length if self.flexible else 0.0

    def beam(self):
        """The flexible link as the paper's beam: an :class:`~flexgps.physics.arm.Arm` whose
        link 2 is this link (its modes, deflection models and damping are the two-link ones)."""
        if not self.flexible:
            raise ValueError(f"Link(length={self.length!r}) is rigid: it has no modes")
        from flexgps.physics.arm import Arm  # arm imports this module

        return Arm(L2=self.length, EI=self.EI, rho=self.rho, modes=self.modes,
                   damping=self.damping)

    def modal_basis(self) -> ModalBasis:
        """The clamped-free modal basis of a flexible link (cached; Python level)."""
        return self.beam().modal_basis()


def _damping(value, modes: int, name: str):
    if value is None:
        return 0.01
    expected = f"a finite non-negative number or a tuple of {modes} (one per mode)"
    if isinstance(value, (tuple, list)):
        if len(value) != modes:
            raise ValueError(f"{name} must be {expected}, got {checks.show(value)}")
        return tuple(_real(v, name, positive=False, unit="1") for v in value)
    return _real(value, name, positive=False, unit="1")


def _as_link(item: Any, where: str) -> Link:
    """``item`` (a Link or a dict of its fields) as a Link, errors naming ``where``."""
    if isinstance(item, dict):
        names = [f.name for f in dataclasses.fields(Link)]
        unknown = sorted(set(item) - set(names))
        if unknown:
            raise ValueError(f"{where} has unknown field {unknown[0]!r}; expected some of {names}")
        if "length" not in item:
            raise ValueError(f"{where}.length is missing: every link needs a length (m)")
        fields = item
    elif isinstance(item, Link):
        fields = {f.name: getattr(item, f.name) for f in dataclasses.fields(Link)}
    else:
        raise TypeError(
            f"{where} must be a flexgps.Link or a table of its fields, got {checks.show(item)}"
        )
    try:
        return Link(**fields)
    except (TypeError, ValueError) as err:
        raise type(err)(str(err).replace("Link.", f"{where}.")) from None


@dataclasses.dataclass(frozen=True)
class Chain:
    """A planar serial chain of n ≥ 2 rigid and flexible links (DESIGN §10).

    Joint angles θ = (θ1, …, θn) in rad: θ1 from the base x axis, θj relative to the end of link
    j−1 (its deflected end tangent). Build one with ``flexgps.Arm(links=…)`` or directly.

    Attributes:
      links: the links, base first (tuples of :class:`Link`, or of dicts of their fields).
    """

    links: tuple[Link, ...]

    def __post_init__(self):
        links = self.links
        if isinstance(links, (Link, dict)) or not isinstance(links, (tuple, list)):
            raise TypeError(
                f"Chain.links must be a sequence of at least 2 links, got {checks.show(links)}"
            )
        if not 2 <= len(links) <= MAX_LINKS:
            raise ValueError(
                f"Chain.links must hold 2..{MAX_LINKS} links, got {len(links)}"
                + (" (no links)" if not links else "")
            )
        links = tuple(_as_link(item, f"Chain.links[{i}]") for i, item in enumerate(links))
        object.__setattr__(self, "links", links)

    @property
    def n(self) -> int:
        """Number of links (and joints)."""
        return len(self.links)

    @property
    def lengths(self) -> np.ndarray:
        """(n,) undeformed link lengths, m."""
        return np.array([link.length for link in self.links])

    @property
    def flexible(self) -> tuple[int, ...]:
        """Indices of the flexible links."""
        return tuple(i for i, link in enumerate(self.links) if link.flexible)

    @property
    def reach(self) -> float:
        """Σ L_j, m: the undeformed chain's outer reach."""
        return float(np.sum(self.lengths))

    def natural_frequencies(self) -> dict[int, np.ndarray]:
        """Clamped-free ω of each flexible link, rad/s, keyed by link index."""
        return {i: np.array(self.links[i].modal_basis().omega) for i in self.flexible}

    def describe(self) -> str:
        """One line per link: ``link 0: rigid 0.4 m`` / ``link 2: flexible 0.3 m, EI …``."""
        out = []
        for i, link in enumerate(self.links):
            if link.flexible:
                out.append(f"link {i}: flexible {link.length:g} m, EI {link.EI:g} N·m², "
                           f"rho {link.rho:g} kg/m, {link.modes} modes")
            else:
                out.append(f"link {i}: rigid {link.length:g} m")
        return "\n".join(out)


def two_link_fields(links) -> dict | None:
    """The :class:`~flexgps.physics.arm.Arm` fields of a (rigid, flexible) pair, else ``None``.

    Used by ``Arm(links=…)``: the paper's chain is the two-link ``Arm``, so both spellings run the
    same code and give the same results bit for bit.
    """
    chain = Chain(links)  # Chain checks the kind (tuple(links) would fail unclearly on a Link)
    if chain.n != 2 or chain.links[0].flexible or not chain.links[1].flexible:
        return None
    rigid, flex = chain.links
    return dict(L1=rigid.length, link1_mass=rigid.mass, L2=flex.length, EI=flex.EI,
                rho=flex.rho, modes=flex.modes, damping=flex.damping)
