"""The sweep's members on a chain of links: one vmapped compiled call per chunk (DESIGN §10).

:func:`flexgps.sweep` dispatches a scenario on a :class:`~flexgps.physics.chain.Chain` here: the
chain planner (:func:`flexgps.planning.chain_core.chain_plan_arrays`) vmapped over the members'
keys and weights, and the members summarised as the two-link sweep's are, with the
minimum-displacement oracle's ΣDj beside each (the same for every member of a variant: it
depends on the path and θ0 only).
"""

from __future__ import annotations

import functools
from typing import Any

import jax
import numpy as np

from flexgps.physics import chain_kinematics as ck
from flexgps.planning.chain_core import ChainProblem, chain_plan_arrays
from flexgps.planning.chain_problem import ChainPrepared, chain_problem_arrays, prepare_chain

__all__ = ["NO_BRANCH", "batched", "prepare", "problem_arrays", "summarise"]

#: The sweep's ``branch`` of a chain's member: a chain has no elbow branches to name.
NO_BRANCH = "none"

prepare = prepare_chain
problem_arrays = chain_problem_arrays


@functools.partial(jax.jit, static_argnames=("options",))
def batched(keys, problem: ChainProblem, options):
    """:func:`chain_plan_arrays` vmapped over members (keys and ``problem.c1`` of shape (M,))."""
    axes = ChainProblem(*([None] * len(ChainProblem._fields)))._replace(c1=0)
    return jax.vmap(chain_plan_arrays, in_axes=(0, axes, None))(keys, problem, options)


def summarise(prep: ChainPrepared, c1s, seeds, trace, *, theta=None, ends=None
              ) -> dict[str, Any]:
    """Per-member statistics of a batched chain trace (host side), the sweep's fields.

    ``theta`` is (M, N, n); ``branch`` is :data:`NO_BRANCH` and ``branch_flips`` 0 for every
    member; ``oracle_total_joint_displacement`` (M,) is the oracle chain's ΣDj, rad².

    ``theta`` (M, N, n) rad and ``ends`` (every link's end deflection and slope (M, N, n) each,
    m and rad) replace the trace's angles and the prepared deflection: the coupled planner's
    members (:func:`flexgps.planning.inversion.invert_batch`).
    """
    s = prep.scenario
    tr = jax.tree_util.tree_map(np.asarray, trace)
    theta = tr.theta.astype(float) if theta is None else theta  # (M, N, n)
    end_w, end_slope = (prep.end_w, prep.end_slope) if ends is None else ends
    with jax.enable_x64(True):
        tip = np.asarray(ck.tip_position(theta, s.arm.lengths, end_w, end_slope))
    error = np.linalg.norm(tip - prep.targets[None], axis=-1)
    theta0 = np.broadcast_to(np.asarray(s.theta0), theta[:, :1].shape)
    dj = np.sum((theta - np.concatenate([theta0, theta[:, :-1]], axis=1)) ** 2, axis=-1)
    members = theta.shape[0]
    return {
        "c1": np.asarray(c1s, float),
        "seed": np.asarray(seeds, np.int64),
        "ga_error_sum": tr.ga_error.sum(axis=1).astype(float),
        "ga_dj_sum": tr.ga_dj.sum(axis=1).astype(float),
        "ga_fitness_sum": tr.ga_fitness.sum(axis=1).astype(float),
        "ga_max_error": tr.ga_error.max(axis=1).astype(float),
        "max_error": error.max(axis=1),
        "mean_error": error.mean(axis=1),
        "total_joint_displacement": dj.sum(axis=1),
        "branch": (NO_BRANCH,) * members,
        "branch_flips": np.zeros((members,), np.int64),
        "theta": theta,
        "oracle_total_joint_displacement": np.full((members,), float(np.sum(prep.oracle.dj))),
    }
