"""Batch sweeps over the weight C1 and PRNG seeds: one compiled, vmapped call per chunk.

Every (C1, seed) member runs the same compiled planner (:func:`flexgps.planning.plan_arrays`)
under ``jax.vmap``; members run in chunks of bounded memory (the last chunk is padded so that
every chunk reuses one executable), sharded across JAX devices along the member axis.
"""

from __future__ import annotations

import collections
import functools
import itertools
import reprlib
import time
import warnings
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from flexgps.planning import evaluate, inversion
from flexgps.planning._compile import compile_cached
from flexgps.planning._core import plan_arrays
from flexgps.planning._plan import check_seed
from flexgps.planning.problem import Prepared, Problem, prepare, problem_arrays
from flexgps.planning.scenarios import Scenario, apply_overrides
from flexgps.planning.toml import load_scenario

#: Host memory a sweep may keep for its members, bytes (see :func:`check_members`).
SWEEP_MEMORY_BYTES = 16 * 2**30


def member_bytes(points: int) -> int:
    """Host bytes a sweep keeps per member of ``points`` path points: ``16·n + 2048``.

    θ (n × 2 float64 = 16·n bytes) and ten statistics stay in the :class:`SweepResult` until the
    end; the member grid, the resume set and the parsed sweep.csv row add about 2 kB of Python
    objects. (A member's GA histories, 2·n·G values, live only while its chunk runs; ``chunk``
    bounds them.)
    """
    return 16 * int(points) + 2048


def max_members(points: int) -> int:
    """The most members a sweep accepts: ``SWEEP_MEMORY_BYTES // member_bytes(points)``."""
    return SWEEP_MEMORY_BYTES // member_bytes(points)


def check_members(n_c1: int, n_seeds: int, points: int) -> int:
    """``n_c1 × n_seeds`` members if they fit :func:`max_members`, else one-line ValueError."""
    total, limit = int(n_c1) * int(n_seeds), max_members(points)
    if total > limit:
        raise ValueError(
            f"a sweep of {n_c1} C1 × {n_seeds} seeds = {total:.3g} members is too large: at most "
            f"{limit} members of {points} points fit the {SWEEP_MEMORY_BYTES / 2**30:g} GiB a "
            "sweep may hold (16·n + 2048 bytes a member); split it into several sweeps"
        )
    return total


def _check_count(name: str, count: int) -> None:
    """A count that no sweep could hold is refused before anything of its size is allocated."""
    if count > max_members(1):
        raise ValueError(
            f"{name} count {count} exceeds the {max_members(1)} members any sweep may hold "
            f"({SWEEP_MEMORY_BYTES / 2**30:g} GiB at 16·n + 2048 bytes a member)"
        )


def parse_c1(text: str) -> np.ndarray:
    """``"START:STOP:COUNT"`` (inclusive linspace) or a comma list of C1 values in [0, 1]."""
    text = str(text).strip()
    try:
        if ":" in text:
            parts = text.split(":")
            if len(parts) != 3:
                raise ValueError
            start, stop, count = float(parts[0]), float(parts[1]), int(parts[2])
            if count < 1:
                raise ValueError
        else:
            values = np.array([float(v) for v in text.split(",") if v.strip()])
    except ValueError:
        raise ValueError(
            f"--c1 must be START:STOP:COUNT (e.g. 0:1:11) or a comma list, got {text!r}"
        ) from None
    if ":" in text:
        _check_count("--c1", count)
        values = np.linspace(start, stop, count)
    return check_c1(values)


def check_c1(values) -> np.ndarray:
    values = np.atleast_1d(np.asarray(values, dtype=float))
    if values.ndim != 1 or values.size == 0:
        raise ValueError(f"c1 must be a non-empty 1-D list of weights, got shape {values.shape}")
    bad = np.flatnonzero(~((values >= 0.0) & (values <= 1.0)))
    if bad.size:
        raise ValueError(f"C1 values must lie in [0, 1]; c1[{bad[0]}] = {values[bad[0]]!r}")
    return values


def parse_seeds(seeds) -> np.ndarray:
    """An int N (seeds 0..N−1), a comma list / sequence of ints in [0, 2**32) (as ``plan``)."""
    if isinstance(seeds, str):
        text = seeds.strip()
        try:
            seeds = int(text) if "," not in text else [int(s) for s in text.split(",") if s.strip()]
        except ValueError:
            raise ValueError(
                f"seeds must be a count N or a comma list of ints, got {text!r}"
            ) from None
    if isinstance(seeds, (int, np.integer)) and not isinstance(seeds, bool):
        if not 1 <= seeds <= 2**32:
            raise ValueError(f"seeds must be a count in [1, 2**32] (seeds 0..N-1), got {seeds}")
        _check_count("seeds", int(seeds))
        return np.arange(int(seeds))
    arr = np.atleast_1d(np.asarray(seeds))
    if arr.ndim != 1 or arr.size == 0 or arr.dtype.kind not in "iuO":
        raise ValueError(
            f"seeds must be a count N or a non-empty list of integers, got {reprlib.repr(seeds)}"
        )
    if arr.dtype.kind == "O":  # ints beyond int64/uint64, or mixed types
        bad = [i for i, s in enumerate(arr.tolist()) if not _is_seed(s)]
    else:
        bad = np.flatnonzero((arr < 0) | (arr >= 2**32)).tolist()
    if bad:
        value = arr[bad[0]]
        value = int(value) if isinstance(value, np.integer) else value
        try:
            check_seed(value)
        except ValueError as err:
            raise ValueError(f"{err} (seeds[{bad[0]}])") from None
    return arr.astype(np.int64)


def _is_seed(value) -> bool:
    try:
        check_seed(value)
    except ValueError:
        return False
    return True


def c1_key(c1) -> float:
    """A C1 value as sweep.csv writes it (12 significant digits): equal keys are one member."""
    return float(f"{float(c1):.12g}")


def distinct(c1: np.ndarray, seeds: np.ndarray) -> tuple[np.ndarray, np.ndarray, str | None]:
    """The grid without repeated C1 values (equal :func:`c1_key`) or seeds, first kept.

    Returns ``(c1, seeds, note)``: ``note`` is a one-line message naming the repeats, or None.
    """
    keys = [c1_key(v) for v in c1]
    _, first_c1 = np.unique(keys, return_index=True)
    _, first_seed = np.unique(seeds, return_index=True)
    if first_c1.size == len(c1) and first_seed.size == len(seeds):
        return c1, seeds, None
    c1_d, seeds_d = c1[np.sort(first_c1)], seeds[np.sort(first_seed)]
    repeats = []
    for name, values, uniq in (("C1", keys, c1_d), ("seed", list(seeds), seeds_d)):
        if len(values) != len(uniq):
            counts = collections.Counter(values)
            twice = [v for v in dict.fromkeys(values) if counts[v] > 1]
            shown = ", ".join(f"{v:.12g}" for v in twice[:5]) + (" …" if len(twice) > 5 else "")
            repeats.append(f"{name} {shown}")
    note = (
        f"duplicated members collapsed ({' and '.join(repeats)} listed more than once): "
        f"{len(c1_d) * len(seeds_d)} distinct members of {len(c1) * len(seeds)} listed"
    )
    return c1_d, seeds_d, note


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


@functools.partial(jax.jit, static_argnames=("options",))
def _batched(keys, problem: Problem, options):
    """:func:`plan_arrays` vmapped over members (keys and problem.c1 of shape (M,)): (M, n, ...)."""
    axes = Problem(*([None] * len(Problem._fields)))._replace(c1=0)
    return jax.vmap(plan_arrays, in_axes=(0, axes, None))(keys, problem, options)


def _device_sharding(size: int):
    devices = jax.devices()
    if len(devices) < 2 or size % len(devices):
        return None
    mesh = jax.sharding.Mesh(np.array(devices), ("members",))
    return jax.sharding.NamedSharding(mesh, jax.sharding.PartitionSpec("members"))


def members(c1: np.ndarray, seeds: np.ndarray) -> list[tuple[float, int]]:
    """The (C1, seed) members of a grid, C1-major (the order of a sweep's rows)."""
    return [(float(a), int(s)) for a, s in itertools.product(c1, seeds)]


def _coupled_part(prep: Prepared, c1s, seeds, trace) -> dict[str, Any]:
    """The members' rigid plans inverted through the coupled model in one vmapped call
    (:func:`flexgps.planning.inversion.invert_batch`), then summarised with the coupled w(t_k)."""
    s = prep.scenario
    rigid = np.asarray(trace.theta, dtype=float)
    theta, w_tips, exits = inversion.invert_batch(s, prep.t, rigid, prep.targets, c1s)
    short = [f"C1 = {c:g}, seed {sd}" for c, sd, e in zip(c1s, seeds, exits, strict=True)]
    short = [m for m, e in zip(short, exits, strict=True) if e != "cost_tolerance"]
    if short:
        warnings.warn(
            f"{s.name}: the coupled inversion stopped short of its tolerance for {len(short)} "
            f"member(s) ({reprlib.repr(short)}): they may not be the coupled optimum",
            UserWarning,
            stacklevel=3,
        )
    return _summarise(prep, c1s, seeds, trace, theta=theta, w_tips=w_tips)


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
    skip: set[tuple[float, int]] | None = None,
    on_chunk=None,
    shard: bool | None = None,
    **overrides,
) -> SweepResult:
    """Plan every (C1, seed) member of a grid with one vmapped compiled call per chunk.

    Args:
      scenario: a :class:`Scenario`, built-in name or TOML path.
      c1: (K,) weights in [0, 1] (default ``linspace(0, 1, 11)``).
      seeds: count N (seeds 0..N−1) or a sequence of seeds in [0, 2**32). Repeated C1 values
        or seeds are collapsed (a ``UserWarning`` names them). At most :func:`max_members`
        members (ValueError beyond).
      chunk: members per compiled call (default: all members, at most 64). Memory grows
        linearly with it (each member holds its GA histories, n × G values).
      skip: members ``(c1_key(c1), seed)`` to leave out (used by resume).
      on_chunk: callback ``on_chunk(partial: SweepResult, done: int, total: int)`` after each
        chunk (the CLI appends the chunk's rows to sweep.csv there).
      shard: split each chunk across ``jax.devices()`` along the member axis. None (default):
        when more than one device exists. The chunk is rounded up to a multiple of the count.
      **overrides: as for :func:`flexgps.plan`.

    Returns:
      :class:`SweepResult` of the members that ran (grid order: C1-major, then seed).
    """
    if isinstance(scenario, str):
        scenario = load_scenario(scenario)
    if overrides:
        scenario = apply_overrides(scenario, **overrides)
    c1 = check_c1(np.linspace(0.0, 1.0, 11) if c1 is None else c1)
    seeds = parse_seeds(seeds)
    check_members(len(c1), len(seeds), scenario.path.points)
    c1, seeds, note = distinct(c1, seeds)
    if note:
        warnings.warn(note, UserWarning, stacklevel=2)
    todo = members(c1, seeds)
    if skip:
        todo = [m for m in todo if (c1_key(m[0]), m[1]) not in skip]
    if chunk is None:
        chunk = min(len(todo), 64) if todo else 1
    if isinstance(chunk, bool) or not isinstance(chunk, (int, np.integer)) or chunk < 1:
        raise ValueError(f"chunk must be a positive integer, got {chunk!r}")
    ndev = len(jax.devices())
    if shard is None:
        shard = ndev > 1
    if shard and chunk % ndev:
        chunk = int(np.ceil(chunk / ndev) * ndev)  # shardable chunk
    prep = prepare(scenario)
    base = problem_arrays(prep)
    options = scenario.planner
    sharding = _device_sharding(chunk) if shard else None
    compiled = None
    compile_s = run_s = 0.0
    parts: list[dict[str, Any]] = []
    n_chunks = 0
    for start in range(0, len(todo), chunk):
        block = todo[start : start + chunk]
        pad = chunk - len(block)
        padded = block + [block[-1]] * pad
        c1s = jnp.asarray([m[0] for m in padded], dtype=base.c1.dtype)
        keys = jax.vmap(jax.random.PRNGKey)(jnp.asarray([m[1] for m in padded], dtype=jnp.uint32))
        if sharding is not None:
            c1s, keys = jax.device_put(c1s, sharding), jax.device_put(keys, sharding)
        args = (keys, base._replace(c1=c1s))
        if compiled is None:  # one executable for every chunk (same padded shape)
            compiled, compile_s = compile_cached(_batched, args, options)
        t0 = time.perf_counter()
        trace = jax.block_until_ready(compiled(*args))
        run_s += time.perf_counter() - t0
        size = len(block)
        trace = jax.tree_util.tree_map(lambda a, size=size: np.asarray(a)[:size], trace)
        c1_block, seed_block = [m[0] for m in block], [m[1] for m in block]
        if scenario.deflection == "coupled":
            part = _coupled_part(prep, c1_block, seed_block, trace)
        else:
            part = _summarise(prep, c1_block, seed_block, trace)
        parts.append(part)
        n_chunks += 1
        if on_chunk is not None:
            on_chunk(
                _result(scenario, [part], compile_s, run_s, n_chunks, prep.t.shape[0]),
                start + len(block),
                len(todo),
            )
    return _result(scenario, parts, compile_s, run_s, n_chunks, prep.t.shape[0])


def _empty_part(points: int) -> dict[str, Any]:
    """The per-member fields of a sweep with no members (every member was skipped)."""
    part: dict[str, Any] = {f: np.zeros((0,)) for f in SweepResult._fields[1:-3]}
    part.update(
        seed=np.zeros((0,), np.int64),
        branch=(),
        branch_flips=np.zeros((0,), np.int64),
        theta=np.zeros((0, points, 2)),
    )
    return part


def _result(scenario, parts, compile_s, run_s, n_chunks, points: int) -> SweepResult:
    parts = parts or [_empty_part(points)]
    merged = {}
    for key in parts[0]:
        if key == "branch":
            merged[key] = tuple(itertools.chain.from_iterable(p[key] for p in parts))
        else:
            merged[key] = np.concatenate([p[key] for p in parts], axis=0)
    return SweepResult(
        scenario=scenario, compile_time_s=compile_s, run_time_s=run_s, chunks=n_chunks, **merged
    )


__all__ = [
    "SweepResult",
    "c1_key",
    "check_c1",
    "check_members",
    "distinct",
    "max_members",
    "members",
    "parse_c1",
    "parse_seeds",
    "sweep",
]
