"""Scenarios of chains of links: ``Scenario.arm`` a Chain, ``[[arm.links]]`` in TOML (DESIGN §10).

Everything here is checked at the Python boundary (no compilation): each test runs in ms.
"""

from __future__ import annotations

import dataclasses
import math
import re
import textwrap
from pathlib import Path

import pytest

import flexgps
from flexgps import cli
from flexgps.optim import ga
from flexgps.physics.chain import Chain, Link
from flexgps.physics.dynamics import step_size
from flexgps.planning import toml
from flexgps.planning.builtins import BUILTIN
from flexgps.planning.options import DynamicsOptions, PlannerOptions
from flexgps.planning.scenarios import (
    PathSpec,
    Scenario,
    ScenarioError,
    check_simulation_size,
    check_sizes,
    link_radii,
)
from flexgps.planning.toml import load_scenario

PATH = "[path]\nkind = 'line'\nstart = [0.8, 0.8]\nend = [0.3, 0.3]\n"
INIT2 = "[initial]\ntheta_deg = [60, 90]\n"
INIT3 = "[initial]\ntheta_deg = [60, 30, 20]\n"
RIGID = "[[arm.links]]\nlength = 0.4\n"
FLEX = "[[arm.links]]\nlength = 0.5\nEI = 2.0\nrho = 0.5\n"
FLEX2 = FLEX + "modes = 2\n"
THREE = RIGID + RIGID + FLEX
LINE = PathSpec(kind="line", start=(0.8, 0.8), end=(0.3, 0.3))
CHAIN = Chain((Link(0.4), Link(0.35), Link(0.5, EI=2.4507, rho=0.5)))
SHORTHAND_REFUSED = (
    "belongs to the two-link shorthand ([arm] L1, L2, EI, rho, modes, damping, link1_mass) and "
    "cannot be given with [[arm.links]]: set each link's length, EI, rho, modes, mass and "
    "damping in its [[arm.links]] table"
)
COUNT = "[[arm.links]] must hold 2..16 links (one table per link, base first), got "
NOT_FLEXIBLE = "is given but EI is not: a link is flexible exactly when it has an EI (N·m²); "
DYNAMICS_ONLY = (
    "is a setting of the two-link arm's dynamics only (a rigid link, then a flexible one); "
    "these 3 [[arm.links]] tables make a chain, which takes none: drop "
)


def write(tmp_path, text, name="case.toml"):
    path = tmp_path / name
    path.write_text(textwrap.dedent(text), encoding="utf-8")
    return path


def load(tmp_path, text):
    return load_scenario(write(tmp_path, text))


def message(tmp_path, text) -> str:
    """The one-line ScenarioError of loading ``text``, without the file's name."""
    file = write(tmp_path, text)
    with pytest.raises(ScenarioError) as info:
        load_scenario(file)
    out = str(info.value)
    assert "\n" not in out and out.startswith(f"{file}: ")
    return out[len(f"{file}: ") :]


# --- two links: the very same Arm as the shorthand ---------------------------------------------


def test_two_links_rigid_then_flexible_are_the_arm_shorthand(tmp_path):
    links = "[[arm.links]]\nlength = 0.5\n[[arm.links]]\nlength = 0.75\nEI = 2.4507\nrho = 0.5\n"
    a = load(tmp_path, PATH + INIT2 + links)
    b = load(tmp_path, PATH + INIT2 + "[arm]\nL1 = 0.5\nL2 = 0.75\nEI = 2.4507\nrho = 0.5\n")
    assert type(a.arm) is flexgps.Arm and a.arm == b.arm == flexgps.Arm()
    assert a == b  # the whole scenario, as a dataclass
    assert a.theta0 == (math.radians(60), math.radians(90)) and link_radii(a) == (0.0, 0.0)


def test_two_links_carry_every_field_and_the_dynamics_keys(tmp_path):
    common = "payload_mass = 0.1\nhub_mass = 0.2\nhub_inertia = [0.01, 0.002]\n"
    common += "link_radius = [0.01, 0.02]\n"
    links = (
        "[arm]\n" + common + "[[arm.links]]\nlength = 0.45\nmass = 0.3\n"
        "[[arm.links]]\nlength = 0.7\nEI = 3\nrho = 0.6\nmodes = 4\n"
        "damping = [0.02, 0.03, 0.04, 0.05]\n"
    )
    shorthand = (
        "[arm]\n" + common + "L1 = 0.45\nlink1_mass = 0.3\nL2 = 0.7\nEI = 3.0\nrho = 0.6\n"
        "modes = 4\ndamping = [0.02, 0.03, 0.04, 0.05]\n"
    )
    a, b = load(tmp_path, PATH + INIT2 + links), load(tmp_path, PATH + INIT2 + shorthand)
    assert type(a.arm) is flexgps.Arm and a == b
    assert a.arm.link1_mass == 0.3 and a.arm.modes == 4 and a.arm.payload_mass == 0.1
    assert a.arm.damping == (0.02, 0.03, 0.04, 0.05) and a.arm.hub_inertia == (0.01, 0.002)


# --- three links: a Chain ----------------------------------------------------------------------


def test_a_three_link_file_loads_a_chain(tmp_path):
    text = """
    [arm]
    deflection = "rigid"
    link_radius = [0.01, 0.02, 0.03]
    [[arm.links]]
    length = 0.4
    [[arm.links]]
    length = 0.3
    mass = 0.2
    [[arm.links]]
    length = 0.5
    EI = 2
    rho = 0.5
    modes = 2
    damping = [0.01, 0.02]
    """
    sc = load(tmp_path, PATH + INIT3 + textwrap.dedent(text))
    assert isinstance(sc.arm, Chain) and sc.arm == flexgps.Arm(links=sc.arm.links)
    assert sc.arm.links == (
        Link(length=0.4),
        Link(length=0.3, mass=0.2),
        Link(length=0.5, EI=2.0, rho=0.5, modes=2, damping=(0.01, 0.02)),
    )
    assert sc.arm.flexible == (2,) and sc.deflection == "rigid"
    assert sc.theta0 == pytest.approx(tuple(math.radians(a) for a in (60, 30, 20)))
    assert sc.link_radius == (0.01, 0.02, 0.03) and link_radii(sc) == (0.01, 0.02, 0.03)
    one = load(tmp_path, PATH + INIT3 + "[arm]\nlink_radius = 0.02\n" + THREE)
    assert one.link_radius == 0.02 and link_radii(one) == (0.02, 0.02, 0.02)
    rad = load(tmp_path, PATH + "[initial]\ntheta_rad = [0.1, 0.2, 0.3]\n" + THREE)
    assert rad.theta0 == (0.1, 0.2, 0.3) and link_radii(rad) == (0.0, 0.0, 0.0)
    # an inline array of tables is the same TOML as [[arm.links]]
    inline = "[arm]\nlinks = [{length = 0.4}, {length = 0.4}, {length = 0.5, EI = 2, rho = 0.5}]\n"
    assert load(tmp_path, PATH + "[initial]\ntheta_rad = [0.1, 0.2, 0.3]\n" + inline) == rad


def test_two_links_of_another_kind_are_a_chain(tmp_path):
    sc = load(tmp_path, PATH + INIT2 + FLEX + FLEX)
    assert isinstance(sc.arm, Chain) and sc.arm.flexible == (0, 1)
    assert type(load(tmp_path, PATH + INIT2 + FLEX + RIGID).arm) is Chain  # flexible at the base


def test_the_docs_three_link_example_loads(tmp_path):
    text = (Path(__file__).parents[1] / "docs" / "scenarios.md").read_text(encoding="utf-8")
    block = re.search(r"### A three-link example.*?```toml\n(.*?)```", text, re.S).group(1)
    sc = load(tmp_path, block)
    assert sc.arm == Chain((Link(0.25), Link(0.25), Link(0.75, EI=2.4507, rho=0.5, modes=3)))
    assert sc == BUILTIN["three-link-line"]  # the page says it is the built-in as a file
    # its flexible link is the paper's link 2, so the same modes as the paper's arm
    assert sc.arm.natural_frequencies()[2] == pytest.approx(flexgps.Arm().natural_frequencies())


# --- one line per bad case, naming the link and the value --------------------------------------


@pytest.mark.parametrize(
    "text, want",
    [
        (PATH + INIT3 + "[arm]\nlinks = []\n", COUNT + "none"),
        (PATH + INIT3 + RIGID, COUNT + "1"),
        (
            PATH + INIT3 + RIGID + "[[arm.links]]\nlength = -0.3\n" + FLEX,
            "[[arm.links]][1].length must be a positive finite number (m), got -0.3",
        ),
        (
            PATH + INIT3 + RIGID + RIGID + "[[arm.links]]\nlength = 0.5\nEI = -1.0\nrho = 0.5\n",
            "[[arm.links]][2].EI must be a positive finite number (N·m²), got -1.0",
        ),
        (
            PATH + INIT3 + RIGID + RIGID + "[[arm.links]]\nlength = 0.5\nEI = 2.0\n",
            "[[arm.links]][2].rho is missing: a flexible link (EI = 2.0 N·m²) needs its "
            "mass per length rho (kg/m); leave EI out for a rigid link",
        ),
        (
            PATH + INIT3 + RIGID + RIGID + "[[arm.links]]\nlength = 0.5\nEI = 2.0\nrho = 0\n",
            "[[arm.links]][2].rho must be a positive finite number (kg/m), got 0.0",
        ),
        (
            PATH + INIT3 + RIGID + RIGID + "[[arm.links]]\nlength = 0.5\nrho = 2.0\n",
            "[[arm.links]][2].rho " + NOT_FLEXIBLE + "give EI and rho, or drop rho",
        ),
        (
            PATH + INIT3 + RIGID + "[[arm.links]]\nlength = 0.3\nmodes = 2\n" + FLEX,
            "[[arm.links]][1].modes " + NOT_FLEXIBLE + "give EI and rho, or drop modes",
        ),
        (
            PATH + INIT3 + RIGID + RIGID + FLEX + "modes = 0\n",
            "[[arm.links]][2].modes must be an integer in 1..30, got 0",
        ),
        (
            PATH + INIT3 + RIGID + RIGID + FLEX + "modes = 2.5\n",
            "[[arm.links]][2].modes must be an integer, got 2.5",
        ),
        (
            PATH + INIT3 + RIGID + RIGID + FLEX + "EI_ = 1\n",
            "unknown key 'EI_' in [[arm.links]][2]; expected one of: length, mass, EI, rho, "
            "modes, damping",
        ),
        (
            PATH + INIT3 + RIGID + "[[arm.links]]\nEI = 1.0\nrho = 1.0\n" + FLEX,
            "[[arm.links]][1].length is missing: every link needs a length (m)",
        ),
        (
            PATH + INIT3 + RIGID + "[[arm.links]]\nlength = 'long'\n" + FLEX,
            "[[arm.links]][1].length must be a number, got 'long'",
        ),
        (
            PATH + INIT3 + "[arm]\nlinks = [1, 2]\n",
            "[[arm.links]][0] must be a table of length, mass, EI, rho, modes, damping, got 1",
        ),
        (
            PATH + INIT3 + "[arm.links]\nlength = 1.0\n",
            "[arm] links must be an array of tables: write one [[arm.links]] table per link, "
            "got {'length': 1.0}",
        ),
        (PATH + INIT3 + "[arm]\nEI = 3.0\n" + THREE, "[arm] EI " + SHORTHAND_REFUSED),
        (PATH + INIT2 + "[arm]\nL1 = 0.5\n" + RIGID + FLEX, "[arm] L1 " + SHORTHAND_REFUSED),
        (
            PATH + INIT3 + "[arm]\npayload_mass = 0.1\n" + THREE,
            "[arm] payload_mass " + DYNAMICS_ONLY + "payload_mass",
        ),
        (
            PATH + INIT3 + "[arm]\nhub_inertia = [0.0, 0.1]\n" + THREE,
            "[arm] hub_inertia " + DYNAMICS_ONLY + "hub_inertia",
        ),
        (
            PATH + INIT2 + THREE,
            "[initial] theta_deg must be n = 3 angles (θ1 … θ3) in deg, got [60, 90] (2 values)",
        ),
        (
            PATH + "[initial]\ntheta_rad = 1.0\n" + THREE,
            "[initial] theta_rad must be n = 3 angles (θ1 … θ3) in rad, got 1.0",
        ),
        (
            PATH + THREE,
            "[initial] needs exactly one of theta_deg = [θ1 … θ3] or theta_rad (one angle per "
            "[[arm.links]] table)",
        ),
        (
            PATH + INIT3 + "[arm]\nlink_radius = [0.01, 0.02]\n" + THREE,
            "[arm] link_radius must be a number >= 0 in m, or one per link (3 values, base "
            "first), got (0.01, 0.02)",
        ),
        (
            PATH + INIT3 + "[arm]\nw0 = 'mode'\nmode = 3\n" + RIGID + FLEX + "modes = 4\n" + FLEX2,
            "[arm] mode must be an integer in [1, 2] (a mode of every flexible link: "
            "[[arm.links]][2] retains 2), got 3",
        ),
        (
            PATH + INIT3 + "[arm]\nw0 = 'mode'\n" + RIGID + RIGID + RIGID,
            "[arm] w0 'mode' needs a flexible link, but every link of the chain is rigid: use "
            "'zero' or 'tip-load'",
        ),
    ],
)
def test_bad_chain_files_are_one_line_naming_the_value(tmp_path, text, want):
    assert message(tmp_path, text) == want


def test_seventeen_links_are_refused_and_other_arm_keys_still_named(tmp_path):
    text = PATH + "[initial]\ntheta_deg = [" + ", ".join(["1"] * 17) + "]\n" + RIGID * 16 + FLEX
    assert message(tmp_path, text) == COUNT + "17"
    assert message(tmp_path, PATH + INIT3 + "[arm]\ncolour = 1\n" + THREE).startswith(
        "unknown key 'colour' in [arm]; expected one of: L1, L2, EI"
    )


# --- Scenario in Python ------------------------------------------------------------------------


@pytest.mark.parametrize(
    "changes, want",
    [
        (
            dict(theta0=(1.0, 2.0)),
            "Scenario.theta0 must be n = 3 angles (θ1 … θ3) in rad, got (1.0, 2.0) (2 values)",
        ),
        (
            dict(theta0=(1.0, math.nan, 2.0)),
            "Scenario.theta0 must be n = 3 angles (θ1 … θ3) in rad, got (1.0, nan, 2.0)",
        ),
        (
            dict(link_radius=(0.01, 0.02, -0.03)),
            "Scenario.link_radius must be a number >= 0 in m, or one per link (3 values, base "
            "first), got (0.01, 0.02, -0.03)",
        ),
        (
            dict(w0="mode", mode=4),
            "Scenario.mode must be an integer in [1, 3] (a mode of every flexible link: "
            "Scenario.arm.links[2] retains 3), got 4",
        ),
    ],
)
def test_a_chain_scenario_checks_its_per_link_fields(changes, want):
    base = Scenario("c", LINE, (0.1, 0.2, 0.3), arm=CHAIN)
    with pytest.raises(ValueError) as info:
        base.replace(**changes)
    assert str(info.value) == want


def test_a_chain_scenario_in_python():
    sc = Scenario("c", LINE, [0.1, 0.2, 0.3], arm=CHAIN, link_radius=[0.0, 0.01, 0.02])
    assert sc.theta0 == (0.1, 0.2, 0.3) and sc.link_radius == (0.0, 0.01, 0.02)
    assert sc.replace(w0="mode", mode=3).mode == 3
    assert sc.replace(deflection="rigid").deflection == "rigid"
    # the two-link arm keeps its pair and its messages
    paper = Scenario("p", LINE, (1.0, 1.0))
    assert link_radii(paper.replace(link_radius=0.01)) == (0.01, 0.01)
    with pytest.raises(ScenarioError, match=r"or one per link \[link 1, link 2\], got"):
        paper.replace(link_radius=[0.1, 0.2, 0.3])
    with pytest.raises(ValueError, match=r"Scenario.theta0 must be a pair of finite numbers"):
        paper.replace(theta0=(1.0, 2.0, 3.0))
    with pytest.raises(ScenarioError, match="n = 3 angles"):  # a chain needs its n angles
        paper.replace(arm=CHAIN)
    with pytest.raises(TypeError, match=r"Scenario.arm must be a flexgps.Arm .*got str"):
        paper.replace(arm="arm")


def test_sizes_count_n_genes_a_point():
    planner = PlannerOptions(method="whole-path", ga=ga.GAOptions(population_size=70_000))
    path = dataclasses.replace(LINE, points=51)
    check_sizes(path, planner)  # 70 000 × 102 genes = 7.1e6 values: two links fit
    with pytest.raises(ValueError, match=r"population_size × genes = 1\.07e7 .*genes = 3 × points"):
        check_sizes(path, planner, 3)  # 70 000 × 153
    with pytest.raises(ValueError, match=r"genes = 3 × points \(whole-path\)"):
        Scenario("c", path, (0.1, 0.2, 0.3), arm=CHAIN, planner=planner)
    sequential = PlannerOptions(ga=ga.GAOptions(population_size=3_000_000))
    check_sizes(path, sequential, 3)  # 9e6
    with pytest.raises(ValueError, match=r"1\.2e7 population values .*genes = 4 \(sequential\)"):
        check_sizes(path, sequential, 4)


def test_the_simulation_step_is_the_smallest_over_the_flexible_links():
    dynamics = DynamicsOptions()
    path = dataclasses.replace(LINE, duration=5.0)

    def steps(dt, p=path):
        return math.ceil(p.duration / dt) + math.ceil(dynamics.settle / dt)

    # a chain whose one flexible link is the paper's link 2: the paper arm's step
    paper_tip = Chain((Link(0.3), Link(0.2), Link(0.75, EI=2.4507, rho=0.5)))
    assert check_simulation_size(paper_tip, path, dynamics) == steps(step_size(flexgps.Arm()))
    stiff = Link(0.3, EI=20.0, rho=0.5, modes=4)
    two = Chain((CHAIN.links[2], Link(0.4), stiff))
    dt, soft = step_size(stiff.beam()), step_size(CHAIN.links[2].beam())
    assert dt < soft  # the stiff link sets the step
    assert check_simulation_size(two, path, dynamics) == steps(dt) > steps(soft)
    with pytest.raises(ScenarioError, match=r"ω_max·dt = 0\.5 of the chain's flexible links"):
        check_simulation_size(two, dataclasses.replace(path, duration=20.0), dynamics)
    # a chain of rigid links: the path's sample step is the only bound
    rigid = Chain((Link(0.5), Link(0.4), Link(0.3)))
    assert check_simulation_size(rigid, path, dynamics) == steps(path.duration / 50)
    fine = dataclasses.replace(path, points=300_000)
    with pytest.raises(ScenarioError, match=r"the path's sample step \(the chain has no flex"):
        check_simulation_size(rigid, fine, dynamics)


# --- the schema --------------------------------------------------------------------------------


def test_the_schema_documents_the_link_tables(capsys):
    keys = toml.schema()["arm.links"]
    assert list(keys) == [f.name for f in dataclasses.fields(Link)]
    assert set(keys) == {"length", "EI", "rho", "modes", "mass", "damping"}
    assert "links" not in toml.schema()["arm"]  # [arm]'s own keys are unchanged
    assert cli.main(["scenarios", "--schema"]) == 0
    text = capsys.readouterr().out
    assert text.strip() == "\n".join(toml.schema_lines()).strip()
    section = text.split("\n[[arm.links]]\n")[1].split("\n[path]")[0]
    for name, unit in [("length", "m"), ("EI", "N·m²"), ("rho", "kg/m"), ("mass", "kg")]:
        assert re.search(rf"^  {name} .*{re.escape(unit)}", section, re.M), name
    assert "a link with EI is flexible" in section and "[[arm.links]][i] counts from 0" in section
    assert "default 3" in section and "default 0.01" in section  # modes, damping
