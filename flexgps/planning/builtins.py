"""The built-in scenarios: the paper's four cases (DESIGN §5) and the fast ones (issue 11).

``paper-line``, ``paper-circle``, ``paper-obstacle-1``, ``paper-obstacle-2`` are the paper's, with
its planner settings; ``fast-line``, ``fast-circle``, ``fast-obstacle`` move the paper's arm along
the same paths fast enough that the link's bending matters, and plan under the coupled model;
``three-link-line``, ``three-link-obstacle-1``, ``three-link-obstacle-2``, ``four-link-line`` plan
the paper's line and obstacle cases on redundant chains of links (issue 12), and
``three-link-fast-line`` plans fast-line's motion on three links under the coupled model, and
``three-link-bend`` bends three links round a circle by their self-motion (issue 13);
``elbow-switch`` and ``no-clear-branch`` keep the arm's body clear by its elbow branch
(issue 13): the first must take the other branch, the second has none clear and is refused.
"""

from __future__ import annotations

import dataclasses
import math

from flexgps.geometry import obstacles
from flexgps.optim import ga
from flexgps.physics.chain import Chain, Link
from flexgps.planning.options import DynamicsOptions, PlannerOptions
from flexgps.planning.scenarios import PathSpec, Scenario

#: The paper's planner: "The termination criterion applied here is the number of generation"
#: (§4), so its scenarios run all 200 generations (MATLAB's stall and tolerance tests off).
PAPER_PLANNER = PlannerOptions(ga=ga.GAOptions(max_stall_generations=None))


def _paper(name, path, theta0_deg, obstacle_list=(), description=""):
    return Scenario(
        name=name,
        path=path,
        theta0=tuple(math.radians(a) for a in theta0_deg),
        obstacles=tuple(obstacle_list),
        planner=PAPER_PLANNER,
        description=description,
        detour=False,  # the paper's push-out (§6), whose chords may cut the obstacle
    )


def _builtins() -> dict[str, Scenario]:
    return {
        "paper-line": _paper(
            "paper-line",
            PathSpec(kind="line", start=(0.8, 0.8), end=(0.3, 0.3)),
            (60.0, 90.0),
            description="Paper §5, Figs. 2–4: straight line (0.8, 0.8) → (0.3, 0.3) m in 10 s.",
        ),
        "paper-circle": _paper(
            "paper-circle",
            PathSpec(kind="circle", center=(0.3, 0.7), radius=0.2),
            (60.0, -90.0),
            description="Paper §5, Figs. 5–7: circle centre (0.3, 0.7) m, radius 0.2 m, one turn.",
        ),
        "paper-obstacle-1": _paper(
            "paper-obstacle-1",
            PathSpec(kind="line", start=(0.7, 0.7), end=(0.3, 0.3)),
            (60.0, -90.0),
            [obstacles.Circle(center=(0.5, 0.4), radius=0.1)],
            description="Paper §6, Figs. 10–12: (0.7, 0.7) → (0.3, 0.3) m around a circle.",
        ),
        "paper-obstacle-2": _paper(
            "paper-obstacle-2",
            PathSpec(kind="line", start=(0.7, 0.7), end=(0.3, 0.3)),
            (60.0, -90.0),
            [
                obstacles.Circle(center=(0.6, 0.5), radius=0.08),
                obstacles.Triangle(vertices=((0.3, 0.3), (0.4, 0.2), (0.4, 0.4))),
            ],
            description="Paper §6, Figs. 13–15: around a circle and a triangle (goal on a vertex).",
        ),
    }


#: The safety margin of the coupled paper cases' obstacles, m: their coupled plans leave the
#: path by up to 2.0 and 4.9 mm (measured, seed 0, float64), which it keeps off the obstacles.
COUPLED_PAPER_MARGIN = 0.005


def _coupled_paper_builtins(paper: dict[str, Scenario]) -> dict[str, Scenario]:
    """The paper's obstacle cases planned as flexgps plans against its judge (issue 13).

    The paper's arm, path, obstacles, weights, GA and 10 s; a rest-to-rest timing, the coupled
    model and a :data:`COUPLED_PAPER_MARGIN` round every obstacle. The paper's own
    plans (``paper-obstacle-1``, ``-2``) ring by 0.28 m under the coupled model and enter the
    obstacles; these keep the whole arm off them on the fine grid (tests/test_builtin_clearance.py).
    paper-obstacle-2's goal is the triangle's vertex, inside the inflated triangle: that plan
    says so, and its tip ends on the corner, within the margin.
    """
    # The detour where it measured better (seed 0, float64; coupled max error / sampled max):
    # case 1 keeps the push-out (2.0 / 0.61 mm; the detour 3.2 / 3.2 mm); case 2 detours (4.9 /
    # 2.8 mm; the push-out 4.9 / 3.9 mm and an inversion that kept its rigid start).
    out = {}
    for case, detour in (("paper-obstacle-1", False), ("paper-obstacle-2", True)):
        sc, name = paper[case], f"{case}-coupled"
        out[name] = sc.replace(
            name=name,
            path=dataclasses.replace(sc.path, timing="smooth"),
            obstacles=tuple(
                dataclasses.replace(ob, margin=COUPLED_PAPER_MARGIN) for ob in sc.obstacles
            ),
            deflection="coupled",
            detour=detour,
            description=f"{case} in its 10 s, rest to rest, planned under the coupled model, "
            f"with a {COUPLED_PAPER_MARGIN * 1e3:g} mm safety margin round its obstacles.",
        )
    return out


#: The fast cases (issue 11): the paper's arm and paths, rest-to-rest smooth timing, durations
#: chosen so the rigid plan's coupled tip error is at least 5 mm (measured, seed 0: fast-line
#: 2 s → 6.1 mm, fast-circle 5 s → 7.5 mm, fast-obstacle 3 s → 42 mm, 48 mm with its margin),
#: planned with the coupled model, tracking first (C1 = 0.9), 1 s of settle.
FAST_DYNAMICS = DynamicsOptions(settle=1.0)


def _fast(name, path, theta0_deg, obstacle_list=(), description="", **fields):
    return Scenario(
        name=name,
        path=path,
        theta0=tuple(math.radians(a) for a in theta0_deg),
        obstacles=tuple(obstacle_list),
        c1=0.9,
        deflection="coupled",
        planner=PAPER_PLANNER,
        dynamics=FAST_DYNAMICS,
        description=description,
        **fields,
    )


def _fast_builtins() -> dict[str, Scenario]:
    line = dict(start=(0.8, 0.8), end=(0.3, 0.3))
    return {
        "fast-line": _fast(
            "fast-line",
            PathSpec(kind="line", **line, points=41, duration=2.0, timing="smooth"),
            (60.0, 90.0),
            description="The paper's line in 2 s, rest to rest, planned under the coupled model.",
        ),
        "fast-circle": _fast(
            "fast-circle",
            PathSpec(
                kind="circle",
                center=(0.3, 0.7),
                radius=0.2,
                points=51,
                duration=5.0,
                timing="smooth",
            ),
            (60.0, -90.0),
            description="The paper's circle in 5 s, rest to rest, planned under the coupled model.",
        ),
        "fast-obstacle": _fast(
            "fast-obstacle",
            PathSpec(
                kind="line",
                start=(0.7, 0.7),
                end=(0.3, 0.3),
                points=41,
                duration=3.0,
                timing="smooth",
            ),
            (60.0, -90.0),
            # A 5 mm safety margin (the paper's R = radius + safety distance): the coupled plan
            # leaves the path by 3.3 mm at the push-out's corners, so with the paper's margin of
            # 0 its tip and link 2 touched the circle by 1.6 mm on the fine grid; with 5 mm they
            # stay 2.7 mm clear of it (seed 0, float64). The margin is what that error uses up.
            [obstacles.Circle(center=(0.5, 0.4), radius=0.1, margin=0.005)],
            description="paper-obstacle-1 in 3 s, rest to rest, planned under the coupled "
            "model, with a 5 mm safety margin round the circle.",
            # paper-obstacle-1's push-out: the detour measured worse here (seed 0, float64, margin
            # 0: coupled error 3.19 → 4.84 mm; margin 5 mm: 3.28 → 3.73 mm).
            detour=False,
        ),
        # The body rule (issue 13, :mod:`flexgps.planning.branches`) on fast-line. A circle under
        # the elbow-down branch that fast-line takes (its links cross it from t = 1.01 s, 60 mm
        # deep, measured): the planner must take the elbow-up branch, clear everywhere.
        "elbow-switch": _fast(
            "elbow-switch",
            PathSpec(kind="line", **line, points=41, duration=2.0, timing="smooth"),
            (60.0, 90.0),
            [obstacles.Circle(center=(0.42, -0.25), radius=0.06)],
            description="fast-line with a circle under its elbow: the arm takes the other "
            "elbow branch to keep its body clear.",
            body="branch",
        ),
        # A circle 80 mm on the base's side of the path at (0.5, 0.5): the tip passes it, but
        # both elbow branches' link 2 cross it there, so no plan keeps the body clear (the
        # planner's one-line refusal is the point of this case).
        "no-clear-branch": _fast(
            "no-clear-branch",
            PathSpec(kind="line", **line, points=41, duration=2.0, timing="smooth"),
            (60.0, 90.0),
            [obstacles.Circle(center=(0.4434, 0.4434), radius=0.05)],
            description="fast-line with a circle beside the path that both elbow branches "
            "hit: refused, naming the point and the obstacle.",
            body="branch",
        ),
    }


#: The redundant cases (issue 12, DESIGN §10): the paper's arm with its rigid link 1 split into
#: two rigid links of 0.25 m (three links), and also its flexible link 2 split into two flexible
#: links of 0.375 m (four links), the paper's EI = 2.4507 N·m² and ρ = 0.5 kg/m. The same reach
#: (1.25 m), the same flexible beam and the same paths and planner make them comparable with the
#: paper's cases; the extra joints are the self-motion that C2·Dj chooses along.
_PAPER_BEAM = {"EI": 2.4507, "rho": 0.5}
THREE_LINK = Chain((Link(0.25), Link(0.25), Link(0.75, **_PAPER_BEAM)))
FOUR_LINK = Chain((Link(0.25), Link(0.25), Link(0.375, **_PAPER_BEAM), Link(0.375, **_PAPER_BEAM)))

#: θ0 of the redundant cases, deg: the arm starts on the path. The paper's θ0 is not its paths'
#: start; with a self-motion that matters: measured on three-link-line with θ0 = (60°, 0, 90°) and
#: C1 = 0.3, the GA's best stays 0.88 m off the first point (moving there costs more Dj than the
#: error saves) and that one step is 87 % of the minimum-displacement chain's ΣDj. These are the
#: minimum-displacement IK from the paper's configuration (θ2 = 0 inserted) to the start point at
#: t = 0 (tip-load deflection), rounded to 0.01°: the tip starts ≤ 5e-5 m from the path (tested).
_START_DEG = {
    "three-link-line": (28.73, -27.2, 61.53),
    "three-link-obstacle": (84.95, 15.08, -84.95),
    "four-link-line": (28.62, -26.34, 64.88, -12.15),
}


def _redundant(name, arm, path, start, obstacle_list=(), description="", **fields):
    return Scenario(
        name=name,
        path=path,
        theta0=tuple(math.radians(a) for a in _START_DEG[start]),
        arm=arm,
        obstacles=tuple(obstacle_list),
        planner=PAPER_PLANNER,
        description=description,
        **fields,
    )


def _redundant_builtins() -> dict[str, Scenario]:
    line = PathSpec(kind="line", start=(0.8, 0.8), end=(0.3, 0.3))
    obstacle_line = PathSpec(kind="line", start=(0.7, 0.7), end=(0.3, 0.3))
    paper = _builtins()
    return {
        "three-link-line": _redundant(
            "three-link-line", THREE_LINK, line, "three-link-line",
            description="paper-line on three links (0.25 + 0.25 m rigid, 0.75 m flexible).",
        ),
        "three-link-obstacle-1": _redundant(
            "three-link-obstacle-1", THREE_LINK, obstacle_line, "three-link-obstacle",
            paper["paper-obstacle-1"].obstacles, detour=False,
            description="paper-obstacle-1 on three links (0.25 + 0.25 m rigid, 0.75 m flexible).",
        ),
        "three-link-obstacle-2": _redundant(
            "three-link-obstacle-2", THREE_LINK, obstacle_line, "three-link-obstacle",
            paper["paper-obstacle-2"].obstacles, detour=False,
            description="paper-obstacle-2 on three links (0.25 + 0.25 m rigid, 0.75 m flexible).",
        ),
        "four-link-line": _redundant(
            "four-link-line", FOUR_LINK, line, "four-link-line",
            description="paper-line on four links (0.25 + 0.25 m rigid, 0.375 + 0.375 m flexible).",
        ),
        # A circle under the middle links of three-link-line's straight-arm plan (which crosses
        # it ~47 mm deep at 13 samples, measured): the self-motion rule's look-ahead bends the
        # arm round it. 20 s, rest to rest, so the rigid plan's coupled error stays < 1 mm.
        "three-link-bend": _redundant(
            "three-link-bend", THREE_LINK,
            dataclasses.replace(line, duration=20.0, timing="smooth"), "three-link-line",
            [obstacles.Circle(center=(0.26, -0.4), radius=0.05)], deflection="rigid",
            body="self-motion",
            description="three-link-line (20 s, rest to rest) with a circle under its middle "
            "links: the arm bends round it by its self-motion.",
        ),
        # fast-line's motion (2 s, smooth, 1 s settle, C1 = 0.9) on three links, planned under
        # the coupled model: measured, seed 0, the rigid plan's coupled tip error 62 mm.
        "three-link-fast-line": _redundant(
            "three-link-fast-line", THREE_LINK,
            dataclasses.replace(line, points=41, duration=2.0, timing="smooth"),
            "three-link-line", c1=0.9, deflection="coupled", dynamics=FAST_DYNAMICS,
            description="fast-line (2 s, rest to rest) on three links, planned under the "
            "coupled model.",
        ),
    }


_PAPER = _builtins()
BUILTIN = {
    **_PAPER,
    **_coupled_paper_builtins(_PAPER),
    **_fast_builtins(),
    **_redundant_builtins(),
}

#: The built-ins with obstacles that reproduce the paper's obstacle cases (§6), on its arm and on
#: chains: the paper's free-vibration model, its timing and its push-out onto the obstacles'
#: boundaries with no safety margin (paper-obstacle-2's goal on the triangle's vertex). The judge
#: shakes their plans by 0.28 m, so their bodies enter the obstacles on the fine grid, and each
#: plan says so in one line; no geometric rule keeps such a motion off them, and a path on a
#: boundary with a margin of 0 leaves no room for any error. Every other built-in with obstacles
#: keeps the whole arm clear of them on the fine grid, or is refused (``no-clear-branch``):
#: tested in tests/test_builtin_clearance.py. The same cases planned under the coupled model with a
#: margin, ``paper-obstacle-1-coupled`` and ``-2-coupled``, touch nothing.
PAPER_REPRODUCTIONS = ("paper-obstacle-1", "paper-obstacle-2", "three-link-obstacle-1",
                       "three-link-obstacle-2")


def builtin_names() -> tuple[str, ...]:
    """Names of the built-in scenarios."""
    return tuple(BUILTIN)


__all__ = [
    "BUILTIN",
    "COUPLED_PAPER_MARGIN",
    "FAST_DYNAMICS",
    "FOUR_LINK",
    "PAPER_PLANNER",
    "PAPER_REPRODUCTIONS",
    "THREE_LINK",
    "builtin_names",
]
