"""The chain API (flexgps.physics.chain, DESIGN §10): Link, Chain, Arm(links=…), validation."""

from __future__ import annotations

import dataclasses
import math

import jax
import numpy as np
import pytest

from flexgps.physics.arm import Arm
from flexgps.physics.chain import MAX_LINKS, Chain, Link

RIGID = Link(0.5)
PAPER_FLEX = Link(0.75, EI=2.4507, rho=0.5)
LAMBDA1 = 1.875104068711961  # first clamped-free root λ1·L


# --- Link -----------------------------------------------------------------------------------


def test_link_is_flexible_exactly_when_it_has_an_ei():
    rigid = Link(0.4)
    assert not rigid.flexible
    assert (rigid.EI, rigid.rho, rigid.modes, rigid.damping) == (None, None, None, None)
    assert rigid.total_mass == 0.0
    assert Link(0.4, mass=0.2).total_mass == 0.2 and not Link(0.4, mass=0.2).flexible
    flex = Link(0.3, EI=2.0, rho=0.6)
    assert flex.flexible
    assert (flex.modes, flex.damping) == (3, 0.01)  # the defaults filled in
    assert math.isclose(flex.total_mass, 0.6 * 0.3, rel_tol=1e-15)  # ρ·L
    # Ints become floats; a per-mode damping tuple is kept per mode.
    link = Link(1, EI=2, rho=1, modes=2, damping=(0.02, 0.03))
    assert isinstance(link.length, float) and isinstance(link.EI, float)
    assert link.damping == (0.02, 0.03)


def test_link_beam_is_the_two_link_arms_link_2():
    flex = Link(0.3, EI=2.0, rho=0.6, modes=4, damping=0.02)
    beam = flex.beam()
    assert beam == Arm(L2=0.3, EI=2.0, rho=0.6, modes=4, damping=0.02)
    with pytest.raises(ValueError, match=r"Link\(length=0.4\) is rigid: it has no modes"):
        Link(0.4).beam()


# --- Chain ----------------------------------------------------------------------------------


def test_chain_properties():
    chain = Chain((Link(0.4), Link(0.35, EI=2.0, rho=0.5, modes=2), Link(0.3),
                   dict(length=0.25, EI=3.0, rho=0.4)))
    assert chain.n == 4
    assert isinstance(chain.links[3], Link)  # a dict of fields becomes a Link
    np.testing.assert_array_equal(chain.lengths, [0.4, 0.35, 0.3, 0.25])
    assert chain.flexible == (1, 3)
    assert math.isclose(chain.reach, 1.3, rel_tol=1e-15)  # Σ L_j, a few ulp
    freqs = chain.natural_frequencies()
    assert sorted(freqs) == [1, 3]
    assert freqs[1].shape == (2,) and freqs[3].shape == (3,)
    # Each flexible link's ω equals the two-link Arm's for the same beam (same code path: exact).
    np.testing.assert_array_equal(
        freqs[1], Arm(L2=0.35, EI=2.0, rho=0.5, modes=2).natural_frequencies()
    )
    np.testing.assert_array_equal(freqs[3], Arm(L2=0.25, EI=3.0, rho=0.4).natural_frequencies())
    # ... and the closed form ω1 = λ1² √(EI/(ρL⁴)) (λ1 to 16 digits: 1e-13 relative).
    assert math.isclose(freqs[1][0], LAMBDA1**2 * math.sqrt(2.0 / (0.5 * 0.35**4)), rel_tol=1e-13)
    assert chain.describe().splitlines() == [
        "link 0: rigid 0.4 m",
        "link 1: flexible 0.35 m, EI 2 N·m², rho 0.5 kg/m, 2 modes",
        "link 2: rigid 0.3 m",
        "link 3: flexible 0.25 m, EI 3 N·m², rho 0.4 kg/m, 3 modes",
    ]


def test_chain_of_max_links_and_list_input():
    chain = Chain([Link(0.1)] * MAX_LINKS)  # a list is accepted, stored as a tuple
    assert chain.n == MAX_LINKS == 16
    assert isinstance(chain.links, tuple)
    assert chain.flexible == ()
    assert chain.natural_frequencies() == {}


def test_arm_links_rigid_flexible_is_the_two_link_arm():
    arm = Arm(links=(RIGID, PAPER_FLEX))
    assert type(arm) is Arm and arm == Arm()
    pair = (Link(0.45, mass=0.3), Link(0.7, EI=3.0, rho=0.6, modes=4, damping=0.02))
    arm = Arm(links=pair, payload_mass=0.1)  # the dynamics-only fields may be given alongside
    assert arm == Arm(L1=0.45, link1_mass=0.3, L2=0.7, EI=3.0, rho=0.6, modes=4, damping=0.02,
                      payload_mass=0.1)
    np.testing.assert_array_equal(
        arm.natural_frequencies(),
        Arm(L2=0.7, EI=3.0, rho=0.6, modes=4, payload_mass=0.1).natural_frequencies(),
    )
    # Round trip: Arm -> Chain -> Arm.
    chain = arm.to_chain()
    assert type(chain) is Chain and chain.links == pair
    assert Arm(links=chain.links, payload_mass=0.1) == arm
    # The Arm's default link-1 mass (None: ρ·L1 = 0.25 kg) is made explicit in the chain, whose
    # rigid links have no density to default from.
    assert Arm().to_chain().links[0].total_mass == 0.25
    assert Arm(links=Arm().to_chain().links) == Arm(link1_mass=0.25)


def test_arm_links_other_chains_are_chains():
    for links in ((Link(0.5), Link(0.6)),  # rigid + rigid
                  (PAPER_FLEX, RIGID),  # flexible first
                  (RIGID, Link(0.4), PAPER_FLEX)):
        got = Arm(links=links)
        assert type(got) is Chain and got == Chain(links)


def test_replace_revalidates_and_pytrees():
    chain = Chain((Link(0.4), Link(0.35, EI=2.0, rho=0.5), Link(0.3)))
    shorter = dataclasses.replace(chain, links=chain.links[:2])
    assert shorter.n == 2 and shorter.links == chain.links[:2]
    with pytest.raises(ValueError, match=r"Chain.links must hold 2..16 links, got 1"):
        dataclasses.replace(chain, links=chain.links[:1])
    stiff = dataclasses.replace(chain.links[1], EI=20.0)
    assert stiff.EI == 20.0 and stiff.rho == 0.5
    with pytest.raises(ValueError, match=r"Link.rho is given but Link.EI is not"):
        dataclasses.replace(chain.links[1], EI=None)  # rigid, with a flexible link's rho
    # A Chain is a hashable static value (one pytree leaf: it is closed over, not traced) ...
    assert jax.tree_util.tree_leaves(chain) == [chain]
    assert hash(chain) == hash(Chain(tuple(chain.links)))
    # ... and the two-link Arm built from links is the registered Arm pytree.
    arm = Arm(links=(RIGID, PAPER_FLEX))
    leaves, tree = jax.tree_util.tree_flatten(arm)
    assert jax.tree_util.tree_unflatten(tree, leaves) == arm
    assert arm.replace(EI=3.0) == Arm(EI=3.0)


# --- validation: one error naming the link and the field -----------------------------------


@pytest.mark.parametrize(
    ("links", "error", "match"),
    [
        ((), ValueError, r"^Chain.links must hold 2..16 links, got 0 \(no links\)$"),
        ((Link(0.5),), ValueError, r"^Chain.links must hold 2..16 links, got 1$"),
        ((Link(0.1),) * (MAX_LINKS + 1), ValueError,
         r"^Chain.links must hold 2..16 links, got 17$"),
        (Link(0.5), TypeError, r"^Chain.links must be a sequence of at least 2 links, got Link"),
        ((Link(0.5), 3), TypeError, r"^Chain.links\[1\] must be a flexgps.Link or a table"),
        ((Link(0.5), {"length": -0.2}), ValueError,
         r"^Chain.links\[1\].length must be a positive finite number \(m\), got -0.2$"),
        ((Link(0.5), {"length": 0.0}), ValueError,
         r"^Chain.links\[1\].length must be a positive finite number \(m\), got 0.0$"),
        (({"length": 0.5, "rho": 0.5}, Link(0.3)), ValueError,
         r"^Chain.links\[0\].rho is given but Chain.links\[0\].EI is not: a link is flexible "
         r"exactly when it has an EI"),
        ((Link(0.5), {"length": 0.5, "modes": 2}), ValueError,
         r"^Chain.links\[1\].modes is given but Chain.links\[1\].EI is not"),
        ((Link(0.5), Link(0.4), {"length": 0.5, "damping": 0.1}), ValueError,
         r"^Chain.links\[2\].damping is given but Chain.links\[2\].EI is not"),
        ((Link(0.5), {"length": 0.5, "EI": 2.0}), ValueError,
         r"^Chain.links\[1\].rho must be a positive finite number \(kg/m\) for a flexible link"),
        ((Link(0.5), {"length": 0.5, "EI": -1.0, "rho": 0.5}), ValueError,
         r"^Chain.links\[1\].EI must be a positive finite number \(N·m²\), got -1.0$"),
        ((Link(0.5), {"length": 0.5, "EI": 1.0, "rho": 0.5, "modes": 0}), ValueError,
         r"^Chain.links\[1\].modes must be an integer in 1..30"),
        ((Link(0.5), {"length": 0.5, "EI": 1.0, "rho": 0.5, "mass": 2.0}), ValueError,
         r"^Chain.links\[1\].mass is given but Chain.links\[1\].EI is too"),
        ((Link(0.5), {"length": 0.5, "stiffness": 2.0}), ValueError,
         r"^Chain.links\[1\] has unknown field 'stiffness'; expected some of \['length'"),
        ((Link(0.5), {"EI": 2.0, "rho": 0.5}), ValueError,
         r"^Chain.links\[1\].length is missing: every link needs a length \(m\)$"),
    ],
)
def test_bad_chains_give_one_clear_error(links, error, match):
    with pytest.raises(error, match=match) as info:
        Chain(links)
    assert "\n" not in str(info.value)  # one line
    with pytest.raises(error, match=match):  # Arm(links=…) says the same
        Arm(links=links)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"length": -1.0}, r"^Link.length must be a positive finite number \(m\), got -1.0$"),
        ({"length": float("nan")}, r"^Link.length must be a positive finite number \(m\)"),
        ({"length": 0.5, "mass": -0.1}, r"^Link.mass must be a finite non-negative number \(kg\)"),
        ({"length": 0.5, "rho": 0.5}, r"^Link.rho is given but Link.EI is not"),
        ({"length": 0.5, "EI": 1.0, "rho": 0.5, "damping": (0.1, 0.2)},
         r"^Link.damping must be a finite non-negative number or a tuple of 3 \(one per mode\)"),
    ],
)
def test_bad_links(kwargs, match):
    with pytest.raises(ValueError, match=match):
        Link(**kwargs)


def test_two_link_fields_with_a_longer_chain():
    three = (RIGID, Link(0.4), PAPER_FLEX)
    with pytest.raises(TypeError, match=r"Arm\(links=…\) of a 3-link chain takes no two-link "
                                        r"fields, got Arm.L1; give each link's fields in its"):
        Arm(L1=0.3, links=three)
    with pytest.raises(TypeError, match=r"3-link chain takes no two-link fields, got Arm.EI"):
        Arm(links=three, rho=0.4, EI=2.0)  # the first in sorted order is named
    with pytest.raises(TypeError, match=r"takes no two-link fields, got a positional field"):
        Arm(0.3, links=three)
    # For the (rigid, flexible) pair, a link field that differs from the links is refused too.
    with pytest.raises(TypeError, match=r"takes the link fields from its links, got Arm.L1 as "
                                        r"well \(0.3\); set it in the flexgps.Link"):
        Arm(L1=0.3, links=(RIGID, PAPER_FLEX))
