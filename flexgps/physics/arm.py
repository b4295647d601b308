"""The arm's physical parameters as a frozen, pytree-registered dataclass (DESIGN §2)."""

from __future__ import annotations

import dataclasses
import functools

import jax
import numpy as np

from flexgps import _checks as checks
from flexgps.physics.beam import MAX_MODES, ModalBasis, modal_basis
from flexgps.physics.chain import Chain, Link, two_link_fields

__all__ = ["Arm"]

# field -> (unit, allow zero)
_NUMERIC = {
    "L1": ("m", False),
    "L2": ("m", False),
    "EI": ("N·m²", False),
    "rho": ("kg/m", False),
    "payload_mass": ("kg", True),
    "payload_inertia": ("kg·m²", True),
    "hub_mass": ("kg", True),
}

#: Pytree data fields that are not plain numbers: a per-mode tuple, an optional number, a pair.
_STRUCTURED = ["damping", "link1_mass", "hub_inertia"]

#: Bound on the payload ratios m_p/(ρL2) and J_p/(ρL2³): the frequency equation's roots are
#: found up to ~1e20 (measured); beyond 1e6 the payload is a wall, not a payload.
MAX_PAYLOAD_RATIO = 1e6


def _concrete(value):
    """``value`` as a numpy array if it is a concrete number/array, else ``None``.

    Tracers (inside jit/vmap/grad) and non-numeric placeholders (``None``, sentinel objects that
    JAX puts in the leaves when it unflattens axis specs) are not validated.
    """
    if isinstance(value, jax.core.Tracer) or value is None:
        return None
    if isinstance(value, (bool, str, bytes, dict, list, tuple, int, float, np.generic)):
        return value  # numbers and obvious non-numbers: judged by checks.real_array
    try:
        arr = np.asarray(value)
    except Exception:  # noqa: BLE001 - anything that is not array-like is not ours to judge
        return None
    if arr.dtype == object:
        return None
    return value


def _check_numeric(name: str, value):
    """The field's value (a Python int as a float), checked when concrete."""
    if _concrete(value) is None:
        return value
    unit, allow_zero = _NUMERIC[name]
    expected = (
        f"a finite non-negative number ({unit})"
        if allow_zero
        else f"a positive finite number ({unit})"
    )
    checks.real_array(
        value,
        f"Arm.{name}",
        minimum=0.0 if allow_zero else None,
        positive=not allow_zero,
        expected=expected,
    )
    if isinstance(value, int) and not isinstance(value, bool):
        return float(value)
    return value


def _check_payload(arm) -> None:
    values = [_concrete(getattr(arm, k)) for k in ("payload_mass", "payload_inertia", "rho", "L2")]
    if any(v is None for v in values):
        return
    mp, jp, rho, L2 = (np.asarray(v, dtype=np.float64) for v in values)
    with np.errstate(all="ignore"):  # an overflowing ratio is a ratio over the bound
        ratios = (mp / (rho * L2), jp / (rho * L2**3))
    for name, ratio, load, formula in (
        ("payload_mass", ratios[0], mp, "payload_mass / (rho · L2)"),
        ("payload_inertia", ratios[1], jp, "payload_inertia / (rho · L2³)"),
    ):  # 0/0 (no payload on a link whose ρ·L2 underflows) is no payload; any other NaN is over
        if np.any((ratio > MAX_PAYLOAD_RATIO) | (np.isnan(ratio) & (load != 0))):
            value = getattr(arm, name)
            raise ValueError(
                f"Arm.{name} must keep {formula} <= {MAX_PAYLOAD_RATIO:g}, got {value!r} "
                f"(ratio {float(np.max(ratio)):.3g})"
            )


def _each(item, name: str, expected: str, whole) -> None:
    """One entry of a tuple field checked (finite, >= 0); the message shows the whole value."""
    try:
        checks.real_array(item, name, minimum=0.0, expected=expected)
    except (TypeError, ValueError) as err:
        raise type(err)(f"{name} must be {expected}, got {checks.show(whole)}") from None


def _check_damping(value, modes: int):
    """ζ: a number (every mode) or a tuple/list of one per mode; each finite and >= 0."""
    expected = f"a finite non-negative number or a tuple of {modes} (one per mode)"
    per_mode = isinstance(value, (tuple, list))
    if per_mode and len(value) != modes:
        raise ValueError(
            f"Arm.damping must be {expected}, got {checks.show(value)} ({len(value)} values)"
        )
    items = list(value) if per_mode else [value]
    out = []
    for item in items:
        if _concrete(item) is not None:
            _each(item, "Arm.damping", expected, value)
            if isinstance(item, int) and not isinstance(item, bool):
                item = float(item)
        out.append(item)
    return tuple(out) if per_mode else out[0]


def _check_link1_mass(value):
    if value is None or _concrete(value) is None:
        return value
    checks.real_array(
        value, "Arm.link1_mass", minimum=0.0, expected="None or a finite non-negative number (kg)"
    )
    return float(value) if isinstance(value, int) and not isinstance(value, bool) else value


def _check_hub_inertia(value):
    expected = "a pair of finite non-negative numbers (J_h1, J_h2) in kg·m²"
    if not isinstance(value, (tuple, list)):
        raise TypeError(f"Arm.hub_inertia must be {expected}, got {checks.show(value)}")
    if len(value) != 2:
        raise ValueError(f"Arm.hub_inertia must be {expected}, got {checks.show(value)}")
    out = []
    for item in value:
        if _concrete(item) is not None:
            _each(item, "Arm.hub_inertia", expected, value)
            if isinstance(item, int) and not isinstance(item, bool):
                item = float(item)
        out.append(item)
    return tuple(out)


def _check_modes(value) -> None:
    checks.integer(
        value, "Arm.modes", minimum=1, maximum=MAX_MODES, expected=f"an integer in 1..{MAX_MODES}"
    )


def _scalar(name: str, value) -> float:
    if isinstance(value, jax.core.Tracer):
        raise TypeError(
            f"Arm.{name} is a traced value; the modal analysis runs at Python level, so call "
            "Arm.modal_basis()/natural_frequencies()/make_deflection() outside jit/vmap"
        )
    arr = np.asarray(value, dtype=np.float64)
    if arr.ndim != 0:
        raise ValueError(
            f"Arm.{name} must be a scalar for the modal analysis, got shape {arr.shape}"
        )
    return float(arr)


@functools.lru_cache(maxsize=128)
def _cached_basis(L2: float, EI: float, rho: float, modes: int, mp: float, jp: float) -> ModalBasis:
    """The modal basis; float64 overflow (an arm of 1e100 m, ρ near 1e308) is a ValueError that
    names the values, not a RuntimeWarning or an OverflowError deep in the root finder."""
    try:
        with np.errstate(over="raise", divide="raise", invalid="raise"):
            return modal_basis(L2, EI, rho, modes, mp, jp)
    except (ArithmeticError, FloatingPointError) as err:
        raise ValueError(
            f"Arm: the modes of link 2 cannot be computed in float64 for L2 = {L2!r} m, "
            f"EI = {EI!r} N·m², rho = {rho!r} kg/m, payload ({mp!r} kg, {jp!r} kg·m²): {err}"
        ) from None


@functools.partial(
    jax.tree_util.register_dataclass,
    data_fields=list(_NUMERIC) + _STRUCTURED,
    meta_fields=["modes"],
)
@dataclasses.dataclass(frozen=True)
class Arm:
    """A planar rigid-flexible two-link arm: rigid link 1, flexible Euler–Bernoulli link 2.

    Defaults are the paper's arm (§5): ω_1..3 = 13.8385, 86.7243, 242.8304 rad/s.

    Attributes:
      L1: rigid link length, m.
      L2: flexible link length, m.
      EI: flexible link bending stiffness, N·m².
      rho: flexible link mass per length, kg/m.
      modes: number of retained modes m, 1..30 (static pytree metadata: changing it retraces).
      payload_mass: tip payload mass m_p, kg (0: clamped-free).
      payload_inertia: tip payload rotary inertia J_p, kg·m².
      damping: modal damping ratio ζ of link 2 (DESIGN §9), one number or one per mode (0.01).
      link1_mass: mass of the rigid link 1 (uniform rod), kg; default (None) ρ·L1.
      hub_mass: mass m_h2 of the hub (actuator) at joint 2, carried by link 1, kg.
      hub_inertia: rotary inertias (J_h1, J_h2) of the hubs at joints 1 and 2, kg·m².

    The damping default ζ = 0.01 is the light end of the 0.5–5 % structural damping of bare
    metal links and the low end of DESIGN §9's range (0.01–0.05): it is the conservative choice,
    since a lighter damping reports the larger residual vibration. The dynamics fields are used by
    :func:`flexgps.physics.dynamics.simulate` only (they do not change the modes).

    The numeric fields are pytree data, so an ``Arm`` can be passed to ``jax.jit`` and
    ``jax.vmap`` (e.g. a stacked batch of arms with ``in_axes=0``; to batch a single field, close
    over the arm and use ``arm.replace(EI=EI)`` inside the mapped function). Concrete values are
    validated at construction (``ValueError``/``TypeError`` naming the field); traced values are
    not.
    """

    L1: float = 0.5
    L2: float = 0.75
    EI: float = 2.4507
    rho: float = 0.5
    modes: int = 3
    payload_mass: float = 0.0
    payload_inertia: float = 0.0
    damping: float | tuple[float, ...] = 0.01
    link1_mass: float | None = None
    hub_mass: float = 0.0
    hub_inertia: tuple[float, float] = (0.0, 0.0)
    links: dataclasses.InitVar[tuple | None] = None

    def __new__(cls, *args, links=None, **kwargs):
        # Arm(links=…): the paper's (rigid, flexible) pair is this class; any other chain is a
        # Chain (then __init__ is not called: the result is not an Arm).
        if links is not None and two_link_fields(links) is None:
            if args or kwargs:
                given = [f"Arm.{k}" for k in sorted(kwargs)] or ["a positional field"]
                raise TypeError(
                    f"Arm(links=…) of a {len(links)}-link chain takes no two-link fields, got "
                    f"{given[0]}; give each link's fields in its flexgps.Link"
                )
            return Chain(tuple(links))
        return super().__new__(cls)

    def __post_init__(self, links=None):
        if links is not None:
            self._from_links(links)
        for name in _NUMERIC:
            object.__setattr__(self, name, _check_numeric(name, getattr(self, name)))
        _check_modes(self.modes)
        _check_payload(self)
        object.__setattr__(self, "damping", _check_damping(self.damping, self.modes))
        object.__setattr__(self, "link1_mass", _check_link1_mass(self.link1_mass))
        object.__setattr__(self, "hub_inertia", _check_hub_inertia(self.hub_inertia))

    def _from_links(self, links) -> None:
        fields = two_link_fields(links)
        defaults = {f.name: f.default for f in dataclasses.fields(self)}
        for name, value in fields.items():
            if getattr(self, name) != defaults[name]:
                raise TypeError(
                    f"Arm(links=…) takes the link fields from its links, got Arm.{name} as well "
                    f"({getattr(self, name)!r}); set it in the flexgps.Link"
                )
            object.__setattr__(self, name, value)

    def to_chain(self) -> Chain:
        """The arm as a :class:`Chain` of (rigid link 1, flexible link 2), for code that takes
        any chain; ``Arm(links=arm.to_chain().links) == arm`` up to the dynamics-only fields and
        the default ``link1_mass`` (None: ρ·L1), which the chain's rigid link holds explicitly."""
        return Chain((
            Link(length=self.L1, mass=self.rho * self.L1 if self.link1_mass is None
                 else self.link1_mass),
            Link(length=self.L2, EI=self.EI, rho=self.rho, modes=self.modes, damping=self.damping),
        ))

    @classmethod
    def paper(cls) -> Arm:
        """The paper's arm: L1 = 0.5 m, L2 = 0.75 m, EI = 2.4507 N·m², ρ = 0.5 kg/m, 3 modes."""
        return cls()

    def replace(self, **changes) -> Arm:
        """A copy with some fields changed (``dataclasses.replace``; validated)."""
        return dataclasses.replace(self, **changes)

    def modal_basis(self) -> ModalBasis:
        """Modal basis of link 2 (cached per parameter values; Python level, not under jit)."""
        return _cached_basis(
            _scalar("L2", self.L2),
            _scalar("EI", self.EI),
            _scalar("rho", self.rho),
            int(self.modes),
            _scalar("payload_mass", self.payload_mass),
            _scalar("payload_inertia", self.payload_inertia),
        )

    def natural_frequencies(self) -> np.ndarray:
        """ω_i = λ_i² √(EI/(ρL2⁴)), (modes,) float64, rad/s."""
        return np.array(self.modal_basis().omega)

