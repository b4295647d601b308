"""The arm of a scenario file: ``[arm]``'s two-link shorthand or ``[[arm.links]]``, and the
``[initial]`` angles, one per joint of that arm.

An arm of any chain of links is an array of ``[[arm.links]]`` tables, base first (the fields of
:class:`~flexgps.physics.chain.Link`; a link with ``EI`` is flexible). It replaces the two-link
shorthand ``[arm] L1, L2, EI, rho, modes, damping, link1_mass``: a rigid link then a flexible
one give the very same :class:`~flexgps.Arm`, any other chain a
:class:`~flexgps.physics.chain.Chain`. Messages index the tables from 0, in file order, as
``[[obstacles]]`` and ``Chain.links[i]`` do:
``[[arm.links]][2].EI must be a positive finite number (N·m²), got -1.0``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

from flexgps import _checks as checks
from flexgps.physics.arm import Arm
from flexgps.physics.chain import MAX_LINKS, Chain, Link, two_link_fields
from flexgps.planning._errors import ScenarioError
from flexgps.planning._schema import schema
from flexgps.planning._toml_values import build, pair, read_table
from flexgps.planning.scenarios import angles

__all__ = ["LINKS", "arm_from_tables", "as_file_names", "theta0"]

#: How messages name the link tables: ``[[arm.links]][i]`` is the i-th (from 0, file order).
LINKS = "[[arm.links]]"

#: The [arm] keys of the two-link shorthand: with [[arm.links]], each link sets its own.
_SHORTHAND = ("L1", "L2", "EI", "rho", "modes", "damping", "link1_mass")


def as_file_names(message: str) -> str:
    """``message`` with Python's names of the links (``Scenario.arm.links[2]``,
    ``Chain.links[2]``) as the file's (``[[arm.links]][2]``)."""
    for python in ("Scenario.arm.links[", "Chain.links["):
        message = message.replace(python, f"{LINKS}[")
    return message


def _link(entry, index: int) -> Link:
    """One [[arm.links]] table as a :class:`Link`, errors naming the link and the key."""
    label = f"{LINKS}[{index}]"
    keys = schema()["arm.links"]
    if not isinstance(entry, Mapping):
        raise ScenarioError(
            f"{label} must be a table of {', '.join(keys)}, got {checks.show(entry)}"
        )
    fields = read_table(entry, "arm.links", label=label)
    if fields.get("length") is None:
        raise ScenarioError(f"{label}.length is missing: every link needs a length (m)")
    if fields.get("EI") is not None and fields.get("rho") is None:
        raise ScenarioError(
            f"{label}.rho is missing: a flexible link (EI = {fields['EI']!r} N·m²) needs its "
            "mass per length rho (kg/m); leave EI out for a rigid link"
        )
    try:
        return Link(**fields)
    except (TypeError, ValueError) as err:
        message = str(err)
    # "Link.rho is given but Link.EI is not" -> "[[arm.links]][2].rho is given but EI is not"
    message = message.replace("Link.", f"{label}.", 1).replace("Link.", "")
    message = message.replace("or a tuple of", "or a list of")  # damping, in TOML's terms
    raise ScenarioError(message) from None


def _chain_arm(raw_links, arm_f: Mapping, names: Mapping[str, str], prefixes) -> Arm | Chain:
    """``Arm(links=…)`` from the [[arm.links]] tables and the other [arm] keys ``arm_f``."""
    if not isinstance(raw_links, list):
        raise ScenarioError(
            f"[arm] links must be an array of tables: write one {LINKS} table per link, "
            f"got {checks.show(raw_links)}"
        )
    shorthand = [field for field in arm_f if field in _SHORTHAND]
    if shorthand:
        key = names.get(shorthand[0], shorthand[0])
        raise ScenarioError(
            f"[arm] {key} belongs to the two-link shorthand ([arm] {', '.join(_SHORTHAND)}) and "
            f"cannot be given with {LINKS}: set each link's length, EI, rho, modes, mass "
            f"and damping in its {LINKS} table"
        )
    if not 2 <= len(raw_links) <= MAX_LINKS:
        raise ScenarioError(
            f"{LINKS} must hold 2..{MAX_LINKS} links (one table per link, base first), "
            f"got {len(raw_links) or 'none'}"
        )
    links = tuple(_link(entry, i) for i, entry in enumerate(raw_links))
    if arm_f and two_link_fields(links) is None:
        key = names.get(next(iter(arm_f)), next(iter(arm_f)))
        raise ScenarioError(
            f"[arm] {key} is a setting of the two-link arm's dynamics only (a rigid link, "
            f"then a flexible one); these {len(links)} {LINKS} tables make a chain, which "
            f"takes none: drop {key}"
        )
    try:
        return build("arm", lambda: Arm(links=links, **arm_f), prefixes)
    except ScenarioError as err:
        raise ScenarioError(as_file_names(str(err))) from None


def arm_from_tables(
    arm_table: Mapping, arm_f: dict, names: Mapping[str, str], prefixes
) -> Arm | Chain:
    """The arm of ``[arm]``: ``arm_f`` its keys read as :class:`~flexgps.Arm` fields (all but
    ``links``), ``names`` their keys as written, ``prefixes`` the Arm messages' renaming."""
    if "links" in arm_table:
        return _chain_arm(arm_table["links"], arm_f, names, prefixes)
    return build("arm", lambda: Arm(**arm_f), prefixes)


def theta0(init: Mapping, arm: Arm | Chain) -> tuple[float, ...]:
    """[initial] as angles in rad: θ1, θ2 for the two-link arm, θ1 … θn for a chain of n links.

    ``theta_deg`` in degrees or ``theta_rad`` in radians, exactly one of them.
    """
    for key in init:
        if key not in ("theta_deg", "theta_rad"):
            raise ScenarioError(
                f"unknown key {key!r} in [initial]; expected one of: theta_deg, theta_rad"
            )
    n = arm.n if isinstance(arm, Chain) else None
    if ("theta_deg" in init) == ("theta_rad" in init):
        if n is None:
            raise ScenarioError("[initial] needs exactly one of theta_deg = [θ1, θ2] or theta_rad")
        joints = "θ1, θ2" if n == 2 else f"θ1 … θ{n}"
        raise ScenarioError(
            f"[initial] needs exactly one of theta_deg = [{joints}] or theta_rad (one angle per "
            f"{LINKS} table)"
        )
    if n is None:
        if "theta_deg" in init:
            return tuple(math.radians(a) for a in pair(init["theta_deg"], "[initial] theta_deg"))
        return pair(init["theta_rad"], "[initial] theta_rad")
    if "theta_deg" in init:
        deg = angles(init["theta_deg"], n, "[initial] theta_deg", unit="deg")
        return tuple(math.radians(a) for a in deg)
    return angles(init["theta_rad"], n, "[initial] theta_rad", unit="rad")
