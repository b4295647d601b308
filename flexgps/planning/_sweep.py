"""Batch sweeps over the weight C1, PRNG seeds and a scenario grid: one vmapped call per chunk.

Every (C1, seed) member of a scenario variant runs the same compiled planner
(:func:`flexgps.planning.plan_arrays`) under ``jax.vmap``; members run in chunks of bounded memory
(the last chunk is padded so that every chunk reuses one executable), sharded across this process's
JAX devices along the member axis. A grid over numeric scenario fields (:mod:`._grid`) is an outer
loop over variants (variants of equal shapes share the executable).
"""

from __future__ import annotations

import functools
import itertools
import reprlib
import time
import warnings
from collections.abc import Mapping
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from flexgps.physics.chain import Chain
from flexgps.planning import _grid, chain_sweep, evaluate, inversion
from flexgps.planning._compile import compile_cached
from flexgps.planning._core import plan_arrays
from flexgps.planning._members import (  # noqa: F401  (re-exported: the sweep's public helpers)
    SWEEP_MEMORY_BYTES,
    c1_key,
    check_c1,
    check_members,
    distinct,
    max_members,
    member_bytes,
    parse_c1,
    parse_seeds,
)
from flexgps.planning.problem import Prepared, Problem, prepare, problem_arrays
from flexgps.planning.scenarios import Scenario, apply_overrides
from flexgps.planning.toml import load_scenario


class SweepResult(NamedTuple):
    """One entry per member (arrays of shape (M,), grid order), plus the scenario and timings."""

    scenario: Scenario
    c1: np.ndarray
    seed: np.ndarray
    ga_error_sum: np.ndarray  # m, Σ_k Ee of the GA's best
    ga_dj_sum: np.ndarray  # rad², Σ_k Dj of the GA's best
    ga_fitness_sum: np.ndarray
    ga_max_error: np.ndarray  # m
    max_error: np.ndarray  # m, final plan
    mean_error: np.ndarray  # m
    total_joint_displacement: np.ndarray  # rad²
    branch: tuple[str, ...]
    branch_flips: np.ndarray
    theta: np.ndarray  # (M, n, 2) rad
    compile_time_s: float
    run_time_s: float
    chunks: int
    grid_fields: tuple[str, ...] = ()  # the scenario fields of a grid sweep (:mod:`._grid`)
    grid_values: np.ndarray | None = None  # (M, len(grid_fields)) their values per member
    #: rad², ΣDj of the minimum-displacement oracle chain per member (chains of links only)
    oracle_total_joint_displacement: np.ndarray | None = None


@functools.partial(jax.jit, static_argnames=("options",))
def _batched(keys, problem: Problem, options):
    """:func:`plan_arrays` vmapped over members (keys and problem.c1 of shape (M,)): (M, n, ...)."""
    axes = Problem(*([None] * len(Problem._fields)))._replace(c1=0)
    return jax.vmap(plan_arrays, in_axes=(0, axes, None))(keys, problem, options)


def _device_sharding(size: int):
    """Shard the member axis over this process's devices (``jax.local_devices()``: under
    ``jax.distributed`` each process plans its own share of members, :mod:`._distributed`)."""
    devices = jax.local_devices()
    if len(devices) < 2 or size % len(devices):
        return None
    mesh = jax.sharding.Mesh(np.array(devices), ("members",))
    return jax.sharding.NamedSharding(mesh, jax.sharding.PartitionSpec("members"))


def members(c1: np.ndarray, seeds: np.ndarray, grid: Mapping | None = None) -> list[tuple]:
    """The members of a grid in a sweep's row order: variant-major, then C1, then seed.

    Each is ``(c1, seed)``, or ``(c1, seed, *values)`` with a scenario ``grid``
    (``{field: values}``, first field slowest).
    """
    pairs = [(float(a), int(s)) for a, s in itertools.product(c1, seeds)]
    if not grid:
        return pairs
    combos = itertools.product(*(np.asarray(v, float) for v in grid.values()))
    return [(*p, *map(float, v)) for v in combos for p in pairs]


def member_key(member) -> tuple:
    """A member as sweep.csv identifies it: C1 and grid values to 12 digits, the seed as int."""
    return (c1_key(member[0]), int(member[1]), *(c1_key(v) for v in member[2:]))


def _coupled_part(prep, c1s, seeds, trace) -> dict[str, Any]:
    """The members' rigid plans inverted through the coupled model in one vmapped call
    (:func:`flexgps.planning.inversion.invert_batch`), then summarised with the coupled
    deflection at the samples (the two-link arm's w(L2, t_k), a chain's end deflections and
    slopes)."""
    s = prep.scenario
    rigid = np.asarray(trace.theta, dtype=float)
    theta, deflection, exits = inversion.invert_batch(s, prep.t, rigid, prep.targets, c1s)
    short = [f"C1 = {c:g}, seed {sd}" for c, sd, e in zip(c1s, seeds, exits, strict=True)]
    short = [m for m, e in zip(short, exits, strict=True) if e != "cost_tolerance"]
    if short:
        warnings.warn(
            f"{s.name}: the coupled inversion stopped short of its tolerance for {len(short)} "
            f"member(s) ({reprlib.repr(short)}): they may not be the coupled optimum",
            UserWarning,
            stacklevel=3,
        )
    if isinstance(s.arm, Chain):
        return chain_sweep.summarise(prep, c1s, seeds, trace, theta=theta, ends=deflection)
    return _summarise(prep, c1s, seeds, trace, theta=theta, w_tips=deflection)


def _summarise(prep: Prepared, c1s, seeds, trace, *, theta=None, w_tips=None) -> dict[str, Any]:
    """Per-member statistics from a batched trace (host side, vectorised over members).

    ``theta`` (M, n, 2) and ``w_tips`` (M, n) replace the trace's angles and the prepared
    deflection (the coupled planner's members).
    """
    s = prep.scenario
    tr = jax.tree_util.tree_map(np.asarray, trace)
    theta = tr.theta.astype(float) if theta is None else theta  # (M, n, 2)
    w = prep.w_tips[None] if w_tips is None else w_tips
    tip = np.asarray(evaluate.tip_position(theta, w, s.arm.L1, s.arm.L2))
    error = np.linalg.norm(tip - prep.targets[None], axis=-1)
    theta0 = np.broadcast_to(np.asarray(s.theta0), theta[:, :1].shape)
    prev = np.concatenate([theta0, theta[:, :-1]], axis=1)
    dj = np.sum((theta - prev) ** 2, axis=-1)
    _, branch, flips = evaluate.oracle_gap(theta, prep.targets, w, s.arm.L1, s.arm.L2)
    branches = [evaluate.branch_label(b) for b in branch]
    return {
        "c1": np.asarray(c1s, float),
        "seed": np.asarray(seeds, np.int64),
        "ga_error_sum": tr.ga_error.sum(axis=1).astype(float),
        "ga_dj_sum": tr.ga_dj.sum(axis=1).astype(float),
        "ga_fitness_sum": (
            tr.ga_fitness.sum(axis=1) if s.planner.method == "sequential" else tr.ga_fitness[:, 0]
        ).astype(float),
        "ga_max_error": tr.ga_error.max(axis=1).astype(float),
        "max_error": error.max(axis=1),
        "mean_error": error.mean(axis=1),
        "total_joint_displacement": dj.sum(axis=1),
        "branch": tuple(branches),
        "branch_flips": np.asarray(flips, np.int64),
        "theta": theta,
    }


def sweep(
    scenario: Scenario | str,
    c1=None,
    seeds=4,
    chunk: int | None = None,
    *,
    grid: Mapping[str, Any] | None = None,
    skip: set[tuple] | None = None,
    on_chunk=None,
    shard: bool | None = None,
    **overrides,
) -> SweepResult:
    """Plan every (variant, C1, seed) member of a grid with one vmapped compiled call per chunk.

    Args:
      scenario: a :class:`Scenario`, built-in name or TOML path.
      c1: (K,) weights in [0, 1] (default ``linspace(0, 1, 11)``).
      seeds: count N (seeds 0..N−1) or a sequence of seeds in [0, 2**32). Repeated C1 values
        or seeds are collapsed (a ``UserWarning`` names them). At most :func:`max_members`
        members (ValueError beyond).
      chunk: members per compiled call (default: all members of a variant, at most 64). Memory
        grows linearly with it (each member holds its GA histories, n × G values).
      grid: ``{field: values}`` over numeric scenario fields (dotted dataclass paths such as
        ``"arm.EI"`` (N m²), ``"arm.payload_mass"`` (kg), ``"path.duration"`` (s)); values a
        sequence or ``"START:STOP:COUNT"``. Each combination is a variant (:mod:`._grid`).
      skip: member keys to leave out (:func:`member_key`: ``(c1_key(c1), seed, *values)``;
        used by resume and by a distributed sweep for the other processes' members).
      on_chunk: callback ``on_chunk(partial: SweepResult, done: int, total: int)`` after each
        chunk (the CLI writes the chunk's rows there).
      shard: split each chunk across ``jax.local_devices()`` along the member axis. None
        (default): when this process has more than one device. The chunk is rounded up to a
        multiple of the count.
      **overrides: as for :func:`flexgps.plan`.

    Returns:
      :class:`SweepResult` of the members that ran (row order: variant-major, C1, then seed).
    """
    if isinstance(scenario, str):
        scenario = load_scenario(scenario)
    if overrides:
        scenario = apply_overrides(scenario, **overrides)
    c1 = check_c1(np.linspace(0.0, 1.0, 11) if c1 is None else c1)
    seeds = parse_seeds(seeds)
    grid = _grid.check_grid(scenario, grid)
    check_members(len(c1), len(seeds), scenario.path.points, variants=_grid.count(grid))
    c1, seeds, note = distinct(c1, seeds)
    if note:
        warnings.warn(note, UserWarning, stacklevel=2)
    if chunk is not None and (
        isinstance(chunk, bool) or not isinstance(chunk, (int, np.integer)) or chunk < 1
    ):
        raise ValueError(f"chunk must be a positive integer, got {chunk!r}")
    ndev = len(jax.local_devices())
    shard = ndev > 1 if shard is None else shard
    timing = {"compile": 0.0, "run": 0.0, "chunks": 0}
    parts: list[dict[str, Any]] = []
    todo_all = [
        (values, variant, [m for m in members(c1, seeds) if _keep((*m, *values), skip)])
        for values, variant in _grid.variants(scenario, grid)
    ]
    total, done = sum(len(t) for *_, t in todo_all), 0
    for values, variant, todo in todo_all:
        if not todo:
            continue
        size = min(len(todo), 64) if chunk is None else int(chunk)
        if shard and size % ndev:
            size = int(np.ceil(size / ndev) * ndev)  # shardable chunk
        for part in _run_variant(variant, values, todo, size, shard, timing):
            parts.append(part)
            done += part["c1"].shape[0]
            if on_chunk is not None:
                on_chunk(_result(scenario, [part], timing, grid), done, total)
    return _result(scenario, parts, timing, grid)


def _keep(member, skip) -> bool:
    return not skip or member_key(member) not in skip


def _run_variant(scenario, values, todo, chunk: int, shard: bool, timing: dict):
    """Yield the summary of each chunk of ``todo`` (``(c1, seed)`` members of one variant)."""
    chain = isinstance(scenario.arm, Chain)
    prep = chain_sweep.prepare(scenario) if chain else prepare(scenario)
    for note in getattr(prep, "notes", ()):  # e.g. the far-side rule moved the path (.far_side)
        warnings.warn(f"{scenario.name}: {note}", UserWarning, stacklevel=3)
    base = chain_sweep.problem_arrays(prep) if chain else problem_arrays(prep)
    batched = chain_sweep.batched if chain else _batched
    options = scenario.planner
    sharding = _device_sharding(chunk) if shard else None
    compiled = None
    for start in range(0, len(todo), chunk):
        block = todo[start : start + chunk]
        padded = block + [block[-1]] * (chunk - len(block))
        c1s = jnp.asarray([m[0] for m in padded], dtype=base.c1.dtype)
        keys = jax.vmap(jax.random.PRNGKey)(jnp.asarray([m[1] for m in padded], dtype=jnp.uint32))
        if sharding is not None:
            c1s, keys = jax.device_put(c1s, sharding), jax.device_put(keys, sharding)
        args = (keys, base._replace(c1=c1s))
        if compiled is None:  # one executable for every chunk (same padded shape)
            compiled, seconds = compile_cached(batched, args, options)
            timing["compile"] += seconds
        t0 = time.perf_counter()
        trace = jax.block_until_ready(compiled(*args))
        timing["run"] += time.perf_counter() - t0
        size = len(block)
        trace = jax.tree_util.tree_map(lambda a, size=size: np.asarray(a)[:size], trace)
        c1_block, seed_block = [m[0] for m in block], [m[1] for m in block]
        if scenario.deflection == "coupled":
            part = _coupled_part(prep, c1_block, seed_block, trace)
        elif chain:
            part = chain_sweep.summarise(prep, c1_block, seed_block, trace)
        else:
            part = _summarise(prep, c1_block, seed_block, trace)
        part["grid_values"] = np.tile(np.asarray(values, float), (size, 1))
        timing["chunks"] += 1
        yield part


def _empty_part(points: int, fields: int, links: int | None = None) -> dict[str, Any]:
    """The per-member fields of a sweep with no members (every member was skipped)."""
    floats = ("c1", "ga_error_sum", "ga_dj_sum", "ga_fitness_sum", "ga_max_error")
    part: dict[str, Any] = {f: np.zeros((0,)) for f in floats}
    part.update(
        seed=np.zeros((0,), np.int64),
        max_error=np.zeros((0,)),
        mean_error=np.zeros((0,)),
        total_joint_displacement=np.zeros((0,)),
        branch=(),
        branch_flips=np.zeros((0,), np.int64),
        theta=np.zeros((0, points, links or 2)),
        grid_values=np.zeros((0, fields)),
    )
    if links is not None:  # a chain of links (:mod:`.chain_sweep`)
        part["oracle_total_joint_displacement"] = np.zeros((0,))
    return part


def _result(scenario, parts, timing: dict, grid: Mapping) -> SweepResult:
    links = scenario.arm.n if isinstance(scenario.arm, Chain) else None
    parts = parts or [_empty_part(scenario.path.points, len(grid), links)]
    merged = {}
    for key in parts[0]:
        if key == "branch":
            merged[key] = tuple(itertools.chain.from_iterable(p[key] for p in parts))
        else:
            merged[key] = np.concatenate([p[key] for p in parts], axis=0)
    return SweepResult(
        scenario=scenario,
        compile_time_s=timing["compile"],
        run_time_s=timing["run"],
        chunks=timing["chunks"],
        grid_fields=tuple(grid),
        **merged,
    )


__all__ = [
    "SweepResult",
    "c1_key",
    "check_c1",
    "check_members",
    "distinct",
    "max_members",
    "member_key",
    "members",
    "parse_c1",
    "parse_seeds",
    "sweep",
]
