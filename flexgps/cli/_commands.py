"""The ``scenarios``, ``run`` and ``sweep`` commands (imports are lazy: start-up time)."""

from __future__ import annotations

import sys
import time
import warnings
from pathlib import Path


def progress(args, message: str) -> None:
    """A progress line on stderr, unless ``--quiet``."""
    if not getattr(args, "quiet", False):
        print(message, file=sys.stderr, flush=True)


def _overrides(args, *, c1: bool = True) -> dict:
    """Plan overrides from the common options (and ``--c1`` for ``run``)."""
    out = {}
    if c1 and args.c1 is not None:
        out["c1"] = args.c1
    if args.generations is not None:
        out["generations"] = args.generations
    if args.population is not None:
        out["population_size"] = args.population
    if args.method is not None:
        out["method"] = args.method
    if args.points is not None:
        out["points"] = args.points
    return out


def check_output_folder(out: Path) -> None:
    """Create ``out`` (and parents) and prove it writable, else a one-line ValueError naming it."""
    import tempfile

    try:
        out.mkdir(parents=True, exist_ok=True)
    except FileExistsError:
        raise ValueError(f"--out {out}: exists and is not a folder") from None
    except OSError as err:
        raise ValueError(f"--out {out}: cannot create the folder ({err.strerror})") from None
    if not out.is_dir():
        raise ValueError(f"--out {out}: exists and is not a folder")
    try:
        with tempfile.TemporaryFile(dir=out, prefix=".flexgps-probe-"):
            pass
    except OSError as err:
        raise ValueError(f"--out {out}: the folder is not writable ({err.strerror})") from None


def cmd_scenarios(args) -> int:
    from flexgps.planning import builtins, toml

    if args.schema:
        print("\n".join(toml.schema_lines()))
        return 0
    for name, sc in builtins.BUILTIN.items():
        print(f"{name:<18} {sc.description}")
    return 0


def cmd_run(args) -> int:
    from flexgps import io, planning
    from flexgps.cli._animate import check_run_options
    from flexgps.geometry.obstacles import EndpointInsideWarning
    from flexgps.physics.chain import Chain
    from flexgps.planning import chain_plan

    check_run_options(args)
    scenario = planning.load_scenario(args.scenario)
    seed = args.seed
    overrides = _overrides(args)
    sc = planning.apply_overrides(scenario, **overrides) if overrides else scenario
    if args.animate and isinstance(sc.arm, Chain):
        raise ValueError(
            f"--animate draws the two-link arm only; {sc.name} is a chain of {sc.arm.n} links "
            "(its motion is in dynamics.csv and dynamics.png)"
        )
    check_output_folder(Path(args.out))  # before planning, not after it
    g = sc.planner.ga
    progress(
        args,
        f"flexgps: planning {sc.name}: {sc.path.points} points, GA population "
        f"{g.population_size} × {g.generations} generations + pattern search, seed {seed}",
    )
    t0 = time.perf_counter()
    with warnings.catch_warnings():  # reported below, once, as one line each
        warnings.simplefilter("ignore", EndpointInsideWarning)
        warnings.simplefilter("ignore", planning.PlanWarning)
        result = planning.plan(sc, seed=seed)
    chain = isinstance(result, chain_plan.ChainPlan)  # a chain of links
    progress(
        args,
        f"flexgps: compiled in {result.compile_time_s:.2f} s, "
        f"planned in {result.run_time_s:.3f} s; "
        f"max error {result.summary['max_error_m']:.3e} m at the samples"
        + f", {result.dynamics.max_error_m:.3e} m under the coupled model"
        + (
            f"; ΣDj {result.summary['total_joint_displacement']:.4g} rad² "
            f"({result.summary['oracle_ratio']:.3g}× the minimum-displacement oracle's)"
            if chain
            else ""
        ),
    )
    for message in result.warnings:  # shown even with --quiet: they concern the result
        print(f"flexgps: warning: {message}", file=sys.stderr)
    for message in getattr(result, "notes", ()):
        print(f"flexgps: note: {message}", file=sys.stderr)
    out = Path(args.out)
    files = {
        "result.json": io.write_json(
            out / "result.json", io.results.result_document(result, time.perf_counter() - t0)
        ),
        "trajectory.csv": io.write_csv(out / "trajectory.csv", result.trajectory_columns()),
    }
    if chain:  # the chain judge's own simulation
        simulation = None
        columns = chain_plan.simulation_columns(result)
    else:
        simulation = planning.simulate(result)  # the fine grid of the coupled judge
        columns = planning.simulation_columns(simulation)
    files["dynamics.csv"] = io.write_csv(out / "dynamics.csv", columns)
    if not args.no_figures:
        from flexgps import plotting  # matplotlib costs ~0.7 s of start-up: only when drawing

        drawn = plotting.save_plan_figures(result, out, simulation=simulation)
        files.update({f"{k}.png": v for k, v in drawn.items()})
    if args.animate:
        from flexgps.cli._animate import write_run_animation

        files["animation.gif"] = write_run_animation(args, result, simulation, out)
    progress(args, f"flexgps: wrote {', '.join(sorted(files))} to {out}")
    print(out / "result.json")
    if args.strict and result.warnings:
        from flexgps.cli._main import EXIT_NOT_GOOD

        return EXIT_NOT_GOOD
    return 0


def cmd_sweep(args) -> int:
    from flexgps.cli._sweep import run_sweep

    return run_sweep(args, _overrides(args, c1=False))
