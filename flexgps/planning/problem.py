"""From a scenario to the arrays of the compiled planner, checked at the Python boundary.

:func:`prepare` builds the path, pushes it out of obstacles, computes the tip deflection at the
sample instants and checks that every point is reachable (the analytic IK oracle, DESIGN §2);
:func:`problem_arrays` turns that into the :class:`Problem` pytree the compiled core takes.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from flexgps.optim import ga
from flexgps.physics import deflection, kinematics
from flexgps.planning import branches, far_side
from flexgps.planning._desired_path import build_path_detours
from flexgps.planning.scenarios import Scenario, sampling_model
from flexgps.planning.toml import load_scenario


class Prepared(NamedTuple):
    """What the compiled planner needs, built and checked at the Python boundary (host side)."""

    scenario: Scenario
    t: np.ndarray  # (n,) s
    targets: np.ndarray  # (n, 2) m, after obstacle avoidance
    w_tips: np.ndarray  # (n,) m, w(L2, t_k)
    avoidance: Any  # geometry AvoidanceResult | None
    warnings: tuple[str, ...]
    deflection: deflection.Deflection
    branch: np.ndarray | None = None  # (n,) int, the elbow branch each point must take
    #: ``(obstacle index, "left" | "right")`` pairs whose detour side the far-side rule forced
    #: (:mod:`flexgps.planning.far_side`; ``build_path(scenario, sides=...)`` rebuilds it).
    sides: tuple = ()
    #: Lines about the plan that are no fault of it (the far-side rule's detour): ``Plan.notes``.
    notes: tuple[str, ...] = ()


class Problem(NamedTuple):
    """The numeric inputs of :func:`flexgps.planning.plan_arrays` (a pytree; vmap over any leaf).

    A sweep maps over ``c1`` (and the key, passed separately); every other leaf is shared.
    """

    targets: jax.Array  # (n, 2) m, desired tip positions p_k
    w_tips: jax.Array  # (n,) m, tip deflection w(L2, t_k)
    theta0: jax.Array  # (2,) rad, the "previous" angles of point 0
    c1: jax.Array  # () weight of Ee (C2 = 1 − C1), paper eq. 12
    L1: jax.Array  # () m
    L2: jax.Array  # () m
    ga_params: ga.GAParams  # numeric GA hyper-parameters
    branch: jax.Array  # (n,) int32, the elbow branch each point must take (−1: either)


def endpoint_messages(scenario: Scenario, avoidance) -> list[str]:
    """One line per path endpoint inside an obstacle (endpoints are given, never moved)."""
    if avoidance is None:
        return []
    return [
        f"the path {which} lies inside obstacle {index} "
        f"({type(scenario.obstacles[index]).__name__}); endpoints are never moved"
        for which, index in avoidance.endpoint_inside
    ]


def prepare(scenario: Scenario | str) -> Prepared:
    """Build the path, push it out of obstacles, compute w(L2, t_k) and check reachability.

    With ``body = "branch"``, a path on which some point has no clear elbow branch is tried
    round the other side of that point's obstacle (:mod:`flexgps.planning.far_side`).

    Raises:
      ScenarioError: bad scenario; ValueError: an unreachable path point (its index and
      coordinates) or obstacles that cannot be cleared; ObstacleError: ``body = "branch"`` and
      a point where neither elbow branch keeps the body clear, on either side.
    """
    if isinstance(scenario, str):
        scenario = load_scenario(scenario)
    if not isinstance(scenario, Scenario):
        raise TypeError(f"expected a Scenario or a scenario name, got {type(scenario).__name__}")
    path, avoidance, detours = build_path_detours(scenario)
    messages = endpoint_messages(scenario, avoidance)
    arm = scenario.arm
    defl = deflection.make_deflection(
        arm,
        sampling_model(scenario.deflection),
        scenario.w0,
        delta0=scenario.delta0,
        mode=scenario.mode,
    )
    w_tips = np.asarray(deflection.tip_deflection(defl, jnp.asarray(path.t)), dtype=float)
    kinematics.solve_ik(path.xy, w_tips, arm.L1, arm.L2)  # raises on an unreachable point
    prep = Prepared(
        scenario, np.asarray(path.t), np.asarray(path.xy), w_tips, avoidance, tuple(messages), defl
    )
    if scenario.body != "branch":
        return prep._replace(branch=branches.required_branches(None, path.t.shape[0]))
    clearance = branches.branch_clearance(prep)
    prep, clearance = far_side.resolve(prep, clearance, detours)  # the other side, or raises
    branches.check(prep, clearance)  # resolve leaves a clear branch at every point
    between = branches.between_clearance(prep)  # along the time law, between the samples
    return prep._replace(branch=branches.required_branches(clearance, path.t.shape[0], between))


def float_dtype():
    """JAX's default float dtype (float64 with ``jax_enable_x64``, else float32)."""
    return jnp.float64 if jax.config.jax_enable_x64 else jnp.float32


def problem_arrays(prep: Prepared, c1=None) -> Problem:
    """The :class:`Problem` of a prepared scenario, in JAX's default float dtype.

    ``c1`` overrides the scenario's weight (a scalar, or an array when the caller vmaps).
    """
    s = prep.scenario
    dtype = float_dtype()

    def as_f(a):
        return jnp.asarray(a, dtype=dtype)

    return Problem(
        targets=as_f(prep.targets),
        w_tips=as_f(prep.w_tips),
        theta0=as_f(s.theta0),
        c1=as_f(s.c1 if c1 is None else c1),
        L1=as_f(s.arm.L1),
        L2=as_f(s.arm.L2),
        ga_params=jax.tree_util.tree_map(as_f, s.ga_params),
        branch=jnp.asarray(prep.branch, jnp.int32),
    )
