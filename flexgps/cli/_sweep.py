"""``flexgps sweep``: a (grid ×) C1 × seed batch written row by row to ``sweep.csv``, resumable.

The folder holds ``manifest.json`` (what the sweep is, :mod:`flexgps.io.sweep_folder`),
``sweep.csv`` (one trusted row per member, :mod:`flexgps.io.sweep_csv`), the part files of a
distributed run not yet merged (:mod:`flexgps.io.sweep_merge`), and at the end ``sweep.json`` and
``pareto.png``; one sweep writes it at a time (:mod:`flexgps.io.lock`). ``--distributed`` runs
over several processes (:mod:`flexgps.cli._sweep_distributed`).
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

from flexgps.cli._commands import progress


def sweep_setup(args, overrides: dict):
    """``(scenario, c1, seeds, grid)`` from the options and the file's ``[sweep]`` table.

    Command-line values win: ``--c1`` and ``--seeds`` replace the table's, each ``--grid`` field
    replaces or adds to the table's ``grid``.
    """
    from flexgps import planning
    from flexgps.planning import _grid
    from flexgps.planning._sweep import check_c1, check_members, distinct, parse_c1, parse_seeds
    from flexgps.planning.toml import sweep_table

    scenario = planning.load_scenario(args.scenario)
    table = sweep_table(args.scenario)
    if overrides:
        scenario = planning.apply_overrides(scenario, **overrides)
    c1 = args.c1
    if c1 is None:
        c1 = table.get("c1", "0:1:11")
        c1 = parse_c1(c1) if isinstance(c1, str) else check_c1(c1)
    seeds = parse_seeds(args.seeds if args.seeds is not None else table.get("seeds", 4))
    grid = {**table.get("grid", {}), **dict(args.grid or ())}
    grid = _grid.check_grid(scenario, grid)
    check_members(len(c1), len(seeds), scenario.path.points, variants=_grid.count(grid))
    c1, seeds, note = distinct(c1, seeds)
    if note:
        print(f"flexgps: warning: {note}", file=sys.stderr)
    return scenario, c1, seeds, grid


def run_sweep(args, overrides: dict) -> int:
    """``flexgps sweep`` (see :func:`flexgps.cli.build_parser`); ``overrides`` as for ``plan``.

    Holds the folder's lock for the whole run (a second sweep on the same ``--out`` is refused),
    checks a resumed folder's manifest against this sweep, drops and reruns damaged rows, and
    joins the rows a distributed run left in part files.
    """
    from flexgps.io import lock

    if getattr(args, "distributed", False):
        from flexgps.cli._sweep_distributed import run_distributed

        return run_distributed(args, overrides)
    given = [f"--{n.replace('_', '-')}" for n in ("coordinator", "num_processes", "process_id")]
    given = [g for g in given if getattr(args, g[2:].replace("-", "_"), None) is not None]
    if given:
        raise ValueError(f"{', '.join(given)} belong to a --distributed sweep; add --distributed")
    out = Path(args.out)
    scenario, c1, seeds, grid = sweep_setup(args, overrides)
    with lock.folder_lock(out):
        return _run_locked(args, out, scenario, c1, seeds, grid)


def open_folder(args, out: Path, scenario, c1, seeds, grid):
    """Manifest checked (or written), part files merged, ``sweep.csv`` repaired.

    Returns ``(manifest, names, keys, done)``: the columns, every member's key in row order, and
    the members ``sweep.csv`` holds. The caller holds the folder's lock.
    """
    from flexgps.io import sweep_csv, sweep_folder
    from flexgps.planning._sweep import member_key, members

    manifest = sweep_folder.open_sweep(out, scenario, c1, seeds, resume=args.resume, params=grid)
    if line := sweep_folder.version_note(manifest):
        print(f"flexgps: warning: {line}", file=sys.stderr)
    names = sweep_csv.columns(tuple(grid))
    keys = [member_key(m) for m in members(c1, seeds, grid)]
    merged = merge_parts(out, manifest, names, keys)
    for line in merged.notes:
        print(f"flexgps: warning: {line}", file=sys.stderr)
    if merged.added:
        progress(args, f"flexgps: joined {merged.added} rows of an earlier distributed run")
    done = sweep_csv.load(out / "sweep.csv", names=names).members()
    return manifest, names, keys, done


def merge_parts(out: Path, manifest, names, keys):
    """Join the folder's part files into ``sweep.csv`` in member order (``keys``), validated."""
    from flexgps.io import sweep_folder, sweep_merge

    order = {k: i for i, k in enumerate(keys)}
    return sweep_merge.merge(out, sweep_folder.accepts(manifest), names, order)


def _run_locked(args, out: Path, scenario, c1, seeds, grid) -> int:
    from flexgps import planning
    from flexgps.io import sweep_csv

    manifest, _, keys, done = open_folder(args, out, scenario, c1, seeds, grid)
    todo = sum(k not in done for k in keys)
    announce(args, scenario, c1, seeds, grid, len(keys), todo, len(done - set(keys)))
    bar = progress_bar(todo, quiet=args.quiet)

    def on_chunk(partial, done_count: int, _total: int):
        sweep_csv.append(out / "sweep.csv", partial)
        bar.update(done_count - bar.n)

    t0 = time.perf_counter()
    try:
        result = planning.sweep(
            scenario, c1=c1, seeds=seeds, chunk=args.chunk, grid=grid, skip=done, on_chunk=on_chunk
        )
    finally:
        bar.close()
    finish(args, out, scenario, manifest, (c1, seeds, grid), result, time.perf_counter() - t0)
    return 0


def announce(args, scenario, c1, seeds, grid, total, todo, earlier, who="") -> None:
    """The progress line that opens a sweep: its size and what is left to run."""
    axes = "".join(f"{len(v)} {k} × " for k, v in grid.items())
    progress(
        args,
        f"flexgps: sweep {scenario.name}{who}: {axes}{len(c1)} C1 × {len(seeds)} seeds = {total} "
        f"members, {todo} to run"
        + (f" (the folder also holds {earlier} members of earlier grids)" if earlier else ""),
    )


def finish(args, out: Path, scenario, manifest, axes, result, wall: float, processes=1) -> None:
    """Write ``sweep.json`` and ``pareto.png`` from the folder's ``sweep.csv``; print its path."""
    import jax

    from flexgps import io
    from flexgps.io import sweep_csv

    c1, seeds, grid = axes
    csv_path = out / "sweep.csv"
    rows = sweep_csv.read_rows(csv_path, sweep_csv.columns(tuple(grid)))
    io.write_json(
        out / "sweep.json",
        {
            "scenario": scenario.name,
            "hash": manifest["hash"],
            "c1": c1,
            "seeds": seeds,
            **({"grid": grid} if grid else {}),
            "members": int(rows["c1"].shape[0]),
            "chunk": args.chunk,
            "chunks_this_run": result.chunks,
            "compile_time_s": result.compile_time_s,
            "run_time_s": result.run_time_s,
            "wall_time_s": wall,
            "processes": processes,
            "devices": [str(d) for d in jax.devices()],
            "worst_max_error_m": float(np.max(rows["max_error_m"])) if rows["c1"].size else None,
            "options": {"planner": scenario.planner, "ga_params": scenario.ga_params},
            "environment": io.results.environment(),
        },
    )
    if not args.no_figures and rows["c1"].size:
        _pareto_figure(rows, scenario, out / "pareto.png")
    progress(
        args,
        f"flexgps: sweep done in {wall:.1f} s (compile {result.compile_time_s:.1f} s); "
        f"wrote {csv_path}",
    )
    print(csv_path)


def progress_bar(total: int, *, quiet: bool):
    """A tqdm bar over members on stderr (``tqdm.auto``: a widget in Jupyter); off when quiet."""
    from tqdm.auto import tqdm

    return tqdm(total=total, unit="member", disable=quiet, leave=True, dynamic_ncols=True)


def _pareto_figure(rows, scenario, path: Path) -> None:
    """The GA stage's ΣEe against ΣDj; for the coupled planner, whose final plans carry the
    trade-off (the pattern search erases it in the others), the final max error against ΣDj."""
    import matplotlib.pyplot as plt

    from flexgps import plotting
    from flexgps.physics.chain import Chain

    fig, ax = plt.subplots(figsize=(6, 4.5))
    n = rows["c1"].size
    if scenario.deflection == "coupled":
        ee, dj = rows["max_error_m"], rows["total_joint_displacement"]
        plotting.plot_pareto(ee, dj, rows["c1"], ax=ax)
        ax.set_xlabel("ΣDj of the coupled plan (rad²)")
        ax.set_ylabel("max tracking error under the coupled model (m)")
        ax.set_title(f"{scenario.name}: coupled plans, {n} members")
    elif isinstance(scenario.arm, Chain):  # the anchored refinement keeps the GA's choice
        dj = rows["total_joint_displacement"]
        plotting.plot_pareto(rows["ga_error_sum_m"], dj, rows["c1"], ax=ax)
        if np.all(dj > 0) and dj.max() > 20 * dj.min():
            ax.set_xscale("log")
        ax.set_xlabel("ΣDj of the final plan (rad²)")
        ax.set_ylabel("ΣEe of the GA stage (m)")
        ax.set_title(f"{scenario.name}: final ΣDj against the GA's error, {n} members")
    else:
        plotting.plot_pareto(rows["ga_error_sum_m"], rows["ga_dj_sum"], rows["c1"], ax=ax)
        ax.set_title(f"{scenario.name}: GA stage, {n} members")
    plotting.save_figure(fig, path)
    plt.close(fig)
