"""From a scenario on a chain of links to the arrays of the compiled chain planner (DESIGN §10).

The chain's counterpart of :mod:`flexgps.planning.problem`: :func:`prepare_chain` builds the path
(the same push-out as the two-link arm), every link's end deflection and slope at the sample
instants (the scenario's sampling model, per flexible link), and solves the minimum-displacement
oracle along the path (:func:`flexgps.physics.chain_ik.solve_chain_ik`), which is also the
reachability check: an unreachable point raises there, naming it and the reach annulus.
"""

from __future__ import annotations

import functools
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from flexgps.physics import chain_deflection, chain_ik
from flexgps.physics.chain import Chain
from flexgps.planning import chain_body
from flexgps.planning._compile import compile_cached
from flexgps.planning.chain_core import ANCHOR_WEIGHT, ChainProblem, chain_plan_arrays
from flexgps.planning.problem import endpoint_messages, float_dtype
from flexgps.planning.scenarios import Scenario, ScenarioError, build_path, sampling_model

__all__ = ["ChainPrepared", "chain_problem_arrays", "compiled_chain_plan", "prepare_chain"]


class ChainPrepared(NamedTuple):
    """What the compiled chain planner needs, built and checked on the host (N points, n links)."""

    scenario: Scenario
    t: np.ndarray  # (N,) s
    targets: np.ndarray  # (N, 2) m, after obstacle avoidance
    end_w: np.ndarray  # (N, n) m, w_j(L_j, t_k) of every link (0 for rigid links)
    end_slope: np.ndarray  # (N, n) rad, w_j'(L_j, t_k)
    avoidance: Any  # geometry AvoidanceResult | None
    warnings: tuple[str, ...]
    deflection: chain_deflection.ChainDeflection
    oracle: chain_ik.ChainIKPath  # the greedy minimum-displacement chain from theta0


def is_chain(scenario: Scenario) -> bool:
    """Whether ``scenario`` plans a chain of links (not the two-link :class:`flexgps.Arm`)."""
    return isinstance(scenario.arm, Chain)


def prepare_chain(scenario: Scenario) -> ChainPrepared:
    """Path, push-out, end deflections at the samples and the oracle of a chain scenario.

    Raises:
      ScenarioError: an option the chain planner does not have (``method = "whole-path"``).
      ValueError: a path point out of the chain's reach (index, coordinates, reach annulus).
    """
    if not is_chain(scenario):
        raise TypeError(
            f"prepare_chain needs a scenario on a Chain, got {type(scenario.arm).__name__}"
        )
    if scenario.planner.method != "sequential":
        raise ScenarioError(
            f"planner method {scenario.planner.method!r} is not available for a chain of "
            f"{scenario.arm.n} links: the chain planner is 'sequential' (per path point)"
        )
    chain = scenario.arm
    path, avoidance = build_path(scenario)
    model = chain_deflection.make_chain_deflection(
        chain, sampling_model(scenario.deflection), scenario.w0, delta0=scenario.delta0,
        mode=scenario.mode,
    )
    with jax.enable_x64(True):
        w, slope = chain_deflection.end_deflection(model, jnp.asarray(path.t, jnp.float64))
        w, slope = np.asarray(w, float), np.asarray(slope, float)
    oracle = chain_ik.solve_chain_ik(scenario.theta0, path.xy, chain.lengths, w, slope)
    return ChainPrepared(
        scenario, np.asarray(path.t, float), np.asarray(path.xy, float), w, slope, avoidance,
        tuple(endpoint_messages(scenario, avoidance)), model, oracle,
    )


def chain_problem_arrays(prep: ChainPrepared, c1=None) -> ChainProblem:
    """The :class:`ChainProblem` of a prepared chain scenario, in JAX's default float dtype.

    ``c1`` overrides the scenario's weight (a scalar, or an array when the caller vmaps).
    """
    s = prep.scenario
    as_f = functools.partial(jnp.asarray, dtype=float_dtype())
    return ChainProblem(
        targets=as_f(prep.targets),
        end_w=as_f(prep.end_w),
        end_slope=as_f(prep.end_slope),
        theta0=as_f(s.theta0),
        c1=as_f(s.c1 if c1 is None else c1),
        lengths=as_f(s.arm.lengths),
        anchor=as_f(ANCHOR_WEIGHT),
        ga_params=jax.tree_util.tree_map(as_f, s.ga_params),
        body=(chain_body.body_arrays(prep, float_dtype())
              if s.body == "self-motion" and s.obstacles else None),
    )


_chain_jit = jax.jit(chain_plan_arrays, static_argnames=("options",))


def compiled_chain_plan(key, problem: ChainProblem, options):
    """The compiled chain planner for these arguments, and its compile time (0.0 if cached)."""
    return compile_cached(_chain_jit, (key, problem), options, eager=chain_plan_arrays)
