"""Ahead-of-time compilation of the planner, cached per options and argument signature.

One executable serves every plan (and every sweep chunk) of the same shapes, dtypes and
shardings; the first call reports its compile time, later ones 0.0.
"""

from __future__ import annotations

import functools
import time
from typing import Any

import jax
import jax.numpy as jnp

from flexgps.planning._core import plan_arrays
from flexgps.planning.options import PlannerOptions

_plan_jit = jax.jit(plan_arrays, static_argnames=("options",))
_COMPILED: dict[Any, Any] = {}


def compile_cached(jitted, args: tuple, options: PlannerOptions, *, eager=None):
    """AOT-compile ``jitted(*args, options=options)`` once per abstract signature.

    Executables are cached per (function, options, shapes/dtypes/shardings of ``args``): a
    second plan or sweep of the same shape reuses one (no retrace, no recompile). Returns
    ``(callable, seconds)``, seconds 0.0 on a cache hit. Under ``jax.disable_jit()`` it returns
    ``eager`` (the pure function, run op by op) instead.
    """
    if jax.config.jax_disable_jit and eager is not None:
        return functools.partial(eager, options=options), 0.0
    leaves, treedef = jax.tree_util.tree_flatten(args)
    signature = tuple(
        (jnp.shape(a), jnp.result_type(a), getattr(a, "sharding", None)) for a in leaves
    )
    cache_key = (jitted, options, treedef, signature)
    hit = _COMPILED.get(cache_key)
    if hit is not None:
        return hit, 0.0
    t0 = time.perf_counter()
    compiled = jitted.lower(*args, options=options).compile()
    seconds = time.perf_counter() - t0
    _COMPILED[cache_key] = compiled
    return compiled, seconds


def clear_compiled() -> None:
    """Drop every cached executable of :func:`compile_cached` (with ``jax.clear_caches()``, the
    memory of a long session that planned many shapes; the next plan of a shape recompiles)."""
    _COMPILED.clear()


def compiled_plan(key, problem, options: PlannerOptions):
    """The compiled single-plan core for these arguments, and its compile time (0.0 if cached)."""
    return compile_cached(_plan_jit, (key, problem), options, eager=plan_arrays)
