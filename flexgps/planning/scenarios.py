"""Scenarios: the arm, the tip path, obstacles, weights and optimiser options of one planning job.

The built-in scenarios are in :mod:`flexgps.planning.builtins`. Anything else is a TOML file
(:mod:`flexgps.planning.toml`, its schema built from these fields).
"""

from __future__ import annotations

import dataclasses
import functools
from typing import Any

import numpy as np

from flexgps import _checks as checks
from flexgps.geometry import paths
from flexgps.optim import ga
from flexgps.physics.arm import Arm
from flexgps.physics.chain import Chain
from flexgps.physics.deflection import W0_SHAPES
from flexgps.planning._desired_path import build_path as build_path  # re-exported
from flexgps.planning._errors import ScenarioError
from flexgps.planning._sizes import check_simulation_size, check_sizes  # the size bounds
from flexgps.planning.options import DynamicsOptions, PlannerOptions

#: The planner's deflection models: the paper's free vibration, none, or the coupled model
#: (a rigid plan inverted through the motion-driven dynamics, :mod:`flexgps.planning.inversion`).
PLANNING_MODELS = ("free", "rigid", "coupled")

#: How the planner treats the arm's body and the obstacles: the paper's (report it), the two-link
#: arm's elbow branch (:mod:`flexgps.planning.branches`), a chain's self-motion
#: (:mod:`flexgps.planning.chain_body`).
BODY_RULES = ("report", "branch", "self-motion")


def sampling_model(deflection: str) -> str:
    """The deflection model of the per-point GA + pattern search: the coupled planner's start
    is the rigid plan."""
    return "rigid" if deflection == "coupled" else deflection


@dataclasses.dataclass(frozen=True)
class PathSpec:
    """How to build the desired tip path (DESIGN §4). Units: m, s, degrees where named ``_deg``.

    With obstacles, a line is the paper's start/goal pipeline (intermediate points, spline,
    radial push-out); other kinds are pushed out as given.

    Attributes:
      kind: 'line' (start → end), 'circle' or 'waypoints' (a cubic spline through them).
      start: line start [x, y], m.
      end: line end [x, y], m.
      center: circle centre [x, y], m.
      radius: circle radius, m.
      start_angle_deg: circle start angle, deg.
      turns: circle turns.
      clockwise: circle direction (a boolean).
      waypoints: [[x, y], ...] joined by a not-a-knot cubic spline, m.
      points: number of path points n, sampled uniformly in time.
      duration: travel time T, s.
      timing: where the samples lie along the path: 'uniform' (the paper's equal steps; the tip
        starts and stops at full speed) or 'smooth' (a rest-to-rest quintic time scaling of the
        same path, zero speed and acceleration at both ends; DESIGN §9).
    """

    kind: str = "line"
    start: tuple[float, float] | None = None
    end: tuple[float, float] | None = None
    center: tuple[float, float] | None = None
    radius: float | None = None
    start_angle_deg: float = 0.0
    turns: float = 1.0
    clockwise: bool = False
    waypoints: tuple[tuple[float, float], ...] | None = None
    points: int = 51
    duration: float = 10.0
    timing: str = "uniform"

    def __post_init__(self):
        required = {
            "line": ("start", "end"),
            "circle": ("center", "radius"),
            "waypoints": ("waypoints",),
        }
        checks.choice(self.kind, "PathSpec.kind", tuple(required))
        for name in required[self.kind]:
            if getattr(self, name) is None:
                raise ScenarioError(f"PathSpec.{name} must be given for kind {self.kind!r}")
        put = functools.partial(object.__setattr__, self)
        for name in ("start", "end", "center"):
            if getattr(self, name) is not None:
                put(name, checks.pair(getattr(self, name), f"PathSpec.{name}"))
        if self.radius is not None:
            put("radius", checks.real(self.radius, "PathSpec.radius", positive=True, unit="m"))
        put("start_angle_deg", checks.real(self.start_angle_deg, "PathSpec.start_angle_deg"))
        put("turns", checks.real(self.turns, "PathSpec.turns", positive=True))
        put("clockwise", checks.boolean(self.clockwise, "PathSpec.clockwise"))
        if self.waypoints is not None:
            put("waypoints", _waypoints(self.waypoints))
        put("points", paths._check_points(self.points, "PathSpec.points"))
        put("duration", checks.real(self.duration, "PathSpec.duration", positive=True, unit="s"))
        checks.choice(self.timing, "PathSpec.timing", paths.TIMINGS)


def _waypoints(value) -> tuple[tuple[float, float], ...]:
    text = "a list of at least two [x, y] pairs in m"
    if isinstance(value, (str, bytes)) or not hasattr(value, "__len__") or len(value) < 2:
        raise ScenarioError(f"PathSpec.waypoints must be {text}, got {checks.show(value)}")
    return tuple(checks.pair(p, f"PathSpec.waypoints[{i}]") for i, p in enumerate(value))


@dataclasses.dataclass(frozen=True)
class Scenario:
    """One planning job. Angles in rad, lengths in m, time in s.

    Attributes:
      name: identifier used in outputs.
      path: the desired tip path (:class:`PathSpec`).
      theta0: (θ1, θ2) initial configuration, rad: the reference of Dj at the first point; a
        chain of n links: (θ1, …, θn), one angle per joint.
      arm: the manipulator: the two-link :class:`flexgps.Arm`, or a chain of n links
        (:class:`flexgps.physics.chain.Chain`, from ``flexgps.Arm(links=…)``).
      c1: weight of the tracking error Ee in [0, 1] (paper eq. 12); C2 = 1 − C1.
      obstacles: circles, triangles, polygons (:mod:`flexgps.geometry`).
      link_radius: half-thickness of the links for the whole-arm clearance, m (>= 0): one
        number for every link or one per link ([link 1, link 2]; a chain: n values, base
        first); it adds to every obstacle's margin for the body (not for the tip or its path).
        The planner uses it under ``body`` 'branch' and 'self-motion'; otherwise it is reported.
      deflection: 'free' (the paper's free vibration from w0, default), 'rigid' (w ≡ 0) or
        'coupled' (the rigid plan, then inverted through the motion-driven model so the tip
        stays on the path when the link really bends; :mod:`flexgps.planning.inversion`; any
        arm, a chain of links too).
      w0: initial shape of the free vibration: 'tip-load' (default), 'zero' or 'mode'.
      delta0: tip value of the initial shape, m.
      mode: the mode (1-based) used by w0 = 'mode' (a chain: of every flexible link, at most
        the fewest modes among them).
      intermediate: intermediate points between start and goal in the obstacle pipeline.
      avoidance_iterations: bound on the push-out re-checks.
      body: 'report' (the paper's: only the tip is kept out of obstacles, the body's clearance
        is reported) or 'branch' (the two-link planner also keeps the body clear at the
        samples by choosing the elbow branch, :mod:`flexgps.planning.branches`; an error
        names the point where no branch can) or 'self-motion' (a chain of links keeps every
        link clear at the samples by its self-motion: a feasibility penalty in the GA and the
        pattern search, :mod:`flexgps.planning.chain_body`).
      detour: after the push-out, walk the runs of samples whose straight chords still cut an
        obstacle round its inflated boundary, same times, every chord outside it
        (:func:`flexgps.geometry.obstacles.follow_boundaries`); on by default (issue 13: the
        path handed to the planner does not cut an obstacle between its points); the paper's
        cases and their three-link versions turn it off, keeping the paper's push-out.
      planner: the planner's static options (:class:`flexgps.planning.PlannerOptions`).
      ga_params: numeric GA hyper-parameters (:class:`flexgps.ga.GAParams`).
      dynamics: how the plan is judged under the coupled model
        (:class:`flexgps.planning.DynamicsOptions`: settle time, step, tolerance).
      description: free text.
    """

    name: str
    path: PathSpec
    theta0: tuple[float, ...]
    arm: Arm | Chain = dataclasses.field(default_factory=Arm)
    c1: float = 0.3
    obstacles: tuple[Any, ...] = ()
    deflection: str = "free"
    w0: str = "tip-load"
    delta0: float = 0.01
    mode: int = 1
    intermediate: int = 5
    avoidance_iterations: int = 50
    planner: PlannerOptions = dataclasses.field(default_factory=PlannerOptions)
    ga_params: ga.GAParams = dataclasses.field(default_factory=ga.GAParams)
    dynamics: DynamicsOptions = dataclasses.field(default_factory=DynamicsOptions)
    description: str = ""
    link_radius: float | tuple[float, ...] = 0.0
    detour: bool = True
    body: str = "report"

    def __post_init__(self):
        put = functools.partial(object.__setattr__, self)
        if not isinstance(self.name, str):
            raise TypeError(f"Scenario.name must be a string, got {checks.show(self.name)}")
        c1 = checks.real(self.c1, "Scenario.c1", expected="a number in [0, 1] (C2 = 1 − C1)")
        if not 0.0 <= c1 <= 1.0:
            raise ScenarioError(f"Scenario.c1 must be a number in [0, 1] (C2 = 1 − C1), got {c1!r}")
        put("c1", c1)
        chain, n = isinstance(self.arm, Chain), _n_links(self.arm)
        if chain:
            put("theta0", angles(self.theta0, n, "Scenario.theta0", unit="rad"))
        else:
            put("theta0", checks.pair(self.theta0, "Scenario.theta0", unit="rad"))
        if not isinstance(self.path, PathSpec):
            raise TypeError(
                f"Scenario.path must be a flexgps.PathSpec, got {type(self.path).__name__}"
            )
        if not isinstance(self.arm, (Arm, Chain)):
            raise TypeError(
                "Scenario.arm must be a flexgps.Arm (or a chain of links, flexgps.Arm(links=…)), "
                f"got {type(self.arm).__name__}"
            )
        for name in () if chain else ("L1", "L2", "EI", "rho", "payload_mass", "payload_inertia"):
            if np.ndim(getattr(self.arm, name)) != 0:
                raise ScenarioError(
                    f"Scenario.arm.{name} must be a single number for planning, got "
                    f"{checks.show(getattr(self.arm, name))}"
                )
        put("link_radius", _link_radius(self.link_radius, n))
        checks.choice(self.deflection, "Scenario.deflection", PLANNING_MODELS)
        put("delta0", checks.real(self.delta0, "Scenario.delta0", unit="m"))
        if not callable(self.w0):
            checks.choice(self.w0, "Scenario.w0", W0_SHAPES)
        if self.w0 == "mode" and chain:
            _check_chain_mode(self.mode, self.arm)
        elif self.w0 == "mode":
            checks.integer(self.mode, "Scenario.mode", minimum=1, maximum=self.arm.modes)
        put("intermediate", checks.integer(self.intermediate, "Scenario.intermediate", minimum=1))
        put(
            "avoidance_iterations",
            checks.integer(self.avoidance_iterations, "Scenario.avoidance_iterations", minimum=1),
        )
        put("detour", checks.boolean(self.detour, "Scenario.detour"))
        checks.choice(self.body, "Scenario.body", BODY_RULES)
        if self.body == "branch" and chain:
            raise ValueError(
                f"Scenario.body = 'branch' chooses the two-link arm's elbow branch; this arm is "
                f"a chain of {self.arm.n} links: use 'self-motion' (or 'report')"
            )
        if self.body == "self-motion" and not chain:
            raise ValueError(
                "Scenario.body = 'self-motion' bends a chain of links round obstacles; the "
                "two-link arm has no self-motion: use 'branch' (or 'report')"
            )
        if self.body == "self-motion" and self.deflection == "coupled":
            raise ValueError(
                "Scenario.body = 'self-motion' with deflection = 'coupled' is not available: "
                "the coupled inversion moves the self-motion without the obstacles (measured, "
                "46 mm into a circle); plan with deflection 'rigid' or 'free', or body 'report'"
            )
        if not isinstance(self.planner, PlannerOptions):
            raise TypeError(
                f"Scenario.planner must be a PlannerOptions, got {type(self.planner).__name__}"
            )
        if not isinstance(self.ga_params, ga.GAParams):
            raise TypeError(
                f"Scenario.ga_params must be a flexgps.ga.GAParams, got "
                f"{type(self.ga_params).__name__}"
            )
        ga.check_params(self.ga_params)
        if not isinstance(self.dynamics, DynamicsOptions):
            raise TypeError(
                "Scenario.dynamics must be a flexgps.planning.DynamicsOptions, got "
                f"{type(self.dynamics).__name__}"
            )
        check_sizes(self.path, self.planner, n)
        check_simulation_size(self.arm, self.path, self.dynamics)

    def replace(self, **changes) -> Scenario:
        """A copy with some fields changed (validated again)."""
        return dataclasses.replace(self, **changes)


def _n_links(arm) -> int:
    """The arm's number of links (and joints, and genes a point): 2 for the two-link Arm."""
    return arm.n if isinstance(arm, Chain) else 2


def angles(value, n: int, name: str, *, unit: str = "rad") -> tuple[float, ...]:
    """``value`` as n finite angles (a list, tuple or ``(n,)`` array), one per joint.

    Raises ScenarioError (a ValueError) naming ``name`` and the count expected:
    ``Scenario.theta0 must be n = 3 angles (θ1 … θ3) in rad, got (1.0, 2.0) (2 values)``.
    """
    text = f"n = {n} angles ({'θ1, θ2' if n == 2 else f'θ1 … θ{n}'}) in {unit}"
    if isinstance(value, (str, bytes, dict)) or not hasattr(value, "__len__"):
        raise ScenarioError(f"{name} must be {text}, got {checks.show(value)}")
    items = list(np.asarray(value).tolist()) if isinstance(value, np.ndarray) else list(value)
    if len(items) != n:
        raise ScenarioError(
            f"{name} must be {text}, got {checks.show(value)} ({len(items)} values)"
        )
    try:
        return tuple(checks.real(v, name) for v in items)
    except (TypeError, ValueError):
        raise ScenarioError(f"{name} must be {text}, got {checks.show(value)}") from None


def _check_chain_mode(mode, arm: Chain) -> None:
    """``Scenario.mode`` for w0 = 'mode' on a chain: a mode every flexible link retains."""
    if not arm.flexible:
        raise ScenarioError(
            "Scenario.w0 'mode' needs a flexible link, but every link of the chain is rigid: "
            "use 'zero' or 'tip-load'"
        )
    fewest = min(arm.flexible, key=lambda i: arm.links[i].modes)
    top = arm.links[fewest].modes
    checks.integer(
        mode,
        "Scenario.mode",
        minimum=1,
        maximum=top,
        expected=f"an integer in [1, {top}] (a mode of every flexible link: "
        f"Scenario.arm.links[{fewest}] retains {top})",
    )


def _link_radius(value, n: int) -> float | tuple[float, ...]:
    """``Scenario.link_radius`` checked: a float, or n floats (one per link), m."""
    text = "a number >= 0 in m, or one per link " + (
        "[link 1, link 2]" if n == 2 else f"({n} values, base first)"
    )
    many = isinstance(value, (list, tuple, np.ndarray))
    try:
        if many and len(value) != n:
            raise ValueError(f"{len(value)} values for {n} links")
        items = [checks.real(v, "link_radius", minimum=0.0) for v in (value if many else [value])]
    except (TypeError, ValueError):
        raise ScenarioError(
            f"Scenario.link_radius must be {text}, got {checks.show(value)}"
        ) from None
    return tuple(items) if many else items[0]


def link_radii(scenario: Scenario) -> tuple[float, ...]:
    """One half-thickness per link in m of ``scenario.link_radius`` (one number: every link):
    (link 1, link 2) for the two-link arm, n values for a chain of n links."""
    r = scenario.link_radius
    n = _n_links(scenario.arm)
    return (float(r),) * n if np.ndim(r) == 0 else tuple(float(x) for x in r)


#: Overrides accepted by :func:`apply_overrides` besides the :class:`Scenario` fields, and the
#: record each one changes.
SHORTCUTS = {
    "method": "planner",
    "window": "planner",
    "hybrid": "planner",
    "ga": "planner",
    "pattern_search": "planner",
    "generations": "ga",
    "population_size": "ga",
    "points": "path",
    "duration": "path",
    "timing": "path",
}


def apply_overrides(scenario: Scenario, **overrides) -> Scenario:
    """A copy of ``scenario`` with fields or shortcuts changed (validated again).

    Accepts any :class:`Scenario` field (``c1``, ``theta0``, ``arm``, ``obstacles``, ...) and the
    shortcuts of :data:`SHORTCUTS`: ``method``, ``window``, ``hybrid`` (planner),
    ``ga``/``pattern_search`` (option objects), ``generations``, ``population_size`` (GA),
    ``points``, ``duration``, ``timing`` (path).

    Raises:
      TypeError: an unknown override or a value of the wrong type; ScenarioError: a bad value.
    """
    fields = {f.name for f in dataclasses.fields(Scenario)}
    changes: dict[str, Any] = {}
    grouped: dict[str, dict[str, Any]] = {"planner": {}, "ga": {}, "path": {}}
    for key, value in overrides.items():
        if key in fields:
            changes[key] = value
        elif key in SHORTCUTS:
            grouped[SHORTCUTS[key]][key] = value
        else:
            raise TypeError(
                f"unknown plan override {key!r}; expected a Scenario field "
                f"({', '.join(sorted(fields))}) or one of {', '.join(SHORTCUTS)}"
            )
    try:
        planner = changes.get("planner", scenario.planner)
        if grouped["ga"]:
            base_ga = grouped["planner"].get("ga", planner.ga)
            grouped["planner"]["ga"] = dataclasses.replace(base_ga, **grouped["ga"])
        if grouped["planner"]:
            changes["planner"] = dataclasses.replace(planner, **grouped["planner"])
        if grouped["path"]:
            path = changes.get("path", scenario.path)
            changes["path"] = dataclasses.replace(path, **grouped["path"])
        return dataclasses.replace(scenario, **changes) if changes else scenario
    except ScenarioError:
        raise
    except ValueError as err:
        raise ScenarioError(str(err)) from None
