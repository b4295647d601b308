"""``flexgps sweep``: a C1 × seed batch written row by row to ``sweep.csv``, resumable.

The folder holds ``manifest.json`` (what the sweep is, :mod:`flexgps.io.sweep_folder`),
``sweep.csv`` (one trusted row per member, :mod:`flexgps.io.sweep_csv`), and at the end
``sweep.json`` and ``pareto.png``; one sweep writes it at a time (:mod:`flexgps.io.lock`).
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

from flexgps.cli._commands import progress


def run_sweep(args, overrides: dict) -> int:
    """``flexgps sweep`` (see :func:`flexgps.cli.build_parser`); ``overrides`` as for ``plan``.

    Holds the folder's lock for the whole run (a second sweep on the same ``--out`` is refused),
    checks a resumed folder's manifest against this sweep, drops and reruns damaged rows.
    """
    from flexgps import planning
    from flexgps.io import lock
    from flexgps.planning._sweep import check_members, distinct, parse_seeds

    out = Path(args.out)
    scenario = planning.load_scenario(args.scenario)
    if overrides:
        scenario = planning.apply_overrides(scenario, **overrides)
    c1 = np.linspace(0.0, 1.0, 11) if args.c1 is None else args.c1
    seeds = parse_seeds(args.seeds)
    check_members(len(c1), len(seeds), scenario.path.points)  # before any member is listed
    c1, seeds, note = distinct(c1, seeds)
    if note:
        print(f"flexgps: warning: {note}", file=sys.stderr)
    with lock.folder_lock(out):
        return _run_locked(args, out, scenario, c1, seeds)


def _run_locked(args, out: Path, scenario, c1, seeds) -> int:
    import jax

    from flexgps import io, planning
    from flexgps.io import sweep_csv, sweep_folder
    from flexgps.planning._sweep import c1_key, members

    csv_path = out / "sweep.csv"
    manifest = sweep_folder.open_sweep(out, scenario, c1, seeds, resume=args.resume)
    if line := sweep_folder.version_note(manifest):
        print(f"flexgps: warning: {line}", file=sys.stderr)
    table = sweep_csv.load(csv_path, accept=sweep_folder.accepts(manifest))
    if line := sweep_csv.damage_note(csv_path, table):
        print(f"flexgps: warning: {line}", file=sys.stderr)
    if table.needs_repair or not csv_path.exists():
        sweep_csv.rewrite(csv_path, table)  # trusted rows only, atomically: appends never glue
    done = table.members()
    grid = {(c1_key(a), s) for a, s in members(c1, seeds)}
    total, todo = len(grid), len(grid - done)
    earlier = len(done - grid)
    progress(
        args,
        f"flexgps: sweep {scenario.name}: {len(c1)} C1 × {len(seeds)} seeds = {total} "
        f"members, {todo} to run"
        + (f" (the folder also holds {earlier} members of earlier grids)" if earlier else ""),
    )
    bar = progress_bar(todo, quiet=args.quiet)

    def on_chunk(partial, done_count: int, _total: int):
        sweep_csv.append(csv_path, partial)
        bar.update(done_count - bar.n)

    t0 = time.perf_counter()
    try:
        result = planning.sweep(
            scenario, c1=c1, seeds=seeds, chunk=args.chunk, skip=done, on_chunk=on_chunk
        )
    finally:
        bar.close()
    wall = time.perf_counter() - t0
    rows = sweep_csv.read_rows(csv_path)
    io.write_json(
        out / "sweep.json",
        {
            "scenario": scenario.name,
            "hash": manifest["hash"],
            "c1": c1,
            "seeds": seeds,
            "members": int(rows["c1"].shape[0]),
            "chunk": args.chunk,
            "chunks_this_run": result.chunks,
            "compile_time_s": result.compile_time_s,
            "run_time_s": result.run_time_s,
            "wall_time_s": wall,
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
    return 0


def progress_bar(total: int, *, quiet: bool):
    """A tqdm bar over members on stderr (``tqdm.auto``: a widget in Jupyter); off when quiet."""
    from tqdm.auto import tqdm

    return tqdm(total=total, unit="member", disable=quiet, leave=True, dynamic_ncols=True)


def _pareto_figure(rows, scenario, path: Path) -> None:
    """The GA stage's ΣEe against ΣDj; for the coupled planner, whose final plans carry the
    trade-off (the pattern search erases it in the others), the final max error against ΣDj."""
    import matplotlib.pyplot as plt

    from flexgps import plotting

    fig, ax = plt.subplots(figsize=(6, 4.5))
    n = rows["c1"].size
    if scenario.deflection == "coupled":
        ee, dj = rows["max_error_m"], rows["total_joint_displacement"]
        plotting.plot_pareto(ee, dj, rows["c1"], ax=ax)
        ax.set_xlabel("ΣDj of the coupled plan (rad²)")
        ax.set_ylabel("max tracking error under the coupled model (m)")
        ax.set_title(f"{scenario.name}: coupled plans, {n} members")
    else:
        plotting.plot_pareto(rows["ga_error_sum_m"], rows["ga_dj_sum"], rows["c1"], ax=ax)
        ax.set_title(f"{scenario.name}: GA stage, {n} members")
    plotting.save_figure(fig, path)
    plt.close(fig)
