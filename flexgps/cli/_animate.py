"""``flexgps animate DIR|NAME|FILE.toml``: the arm's motion as a GIF (or an MP4 with ffmpeg).

A folder is a ``flexgps run`` output folder (``result.json``, ``trajectory.csv``,
``dynamics.csv``), animated from its files without re-planning; a scenario (a built-in name or a
TOML file) is planned first. Each frame shows both links (link 2 bent by its deflection under the
coupled model at that instant), the desired path, the tip's trace, the obstacles and the time.
Imports are lazy (start-up time: the CLI turns a Ctrl-C into one line while JAX loads).
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from flexgps import _checks as checks
from flexgps.cli._commands import _overrides, progress

#: The planning options that make no sense for a run folder (it is not re-planned).
_PLANNING = ("generations", "population", "method", "points", "c1")


def _number(name: str, **bounds):
    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be a number, got {text!r}") from None
        try:
            return checks.real(value, name, **bounds)
        except ValueError as err:
            raise argparse.ArgumentTypeError(str(err)) from None

    parse.__name__ = "number"
    return parse


SPEED_ARG = _number("--speed", positive=True)
FPS_ARG = _number("--fps", positive=True)
EXAGGERATION_ARG = _number("--exaggeration", minimum=0.0)
DPI_ARG = _number("--dpi", positive=True, maximum=1000.0)


def add_run_options(p) -> None:
    """``run --animate [--speed X]``: write ``animation.gif`` beside the figures."""
    p.add_argument(
        "--animate", action="store_true", help="also write animation.gif (the coupled motion)"
    )
    p.add_argument(
        "--speed",
        type=SPEED_ARG,
        default=None,
        help="with --animate: simulated seconds per second of animation (default 1)",
    )


def check_run_options(args) -> None:
    """``run --speed`` without ``--animate`` is a mistake, not something to ignore."""
    if args.speed is not None and not args.animate:
        raise ValueError("--speed applies to the animation: add --animate")


def add_parser(sub, common, seed_arg) -> None:
    """Register ``animate`` on the subparsers ``sub``; ``common`` adds the shared options."""
    p = sub.add_parser(
        "animate",
        help="animate a run folder, or plan a scenario and animate it (GIF, or MP4 with ffmpeg)",
        description="Animate the arm's motion under the coupled model. SCENARIO is a flexgps "
        "run output folder (animated from its files, not re-planned), a built-in scenario name "
        "or a .toml file (planned first).",
    )
    common(p)
    p.add_argument(
        "--out",
        default=None,
        help="FILE.gif or FILE.mp4 (MP4 needs ffmpeg); default DIR/animation.gif for a run "
        "folder, results/animation.gif for a scenario",
    )
    p.add_argument(
        "--speed",
        type=SPEED_ARG,
        default=1.0,
        help="simulated seconds per second of animation (default 1)",
    )
    p.add_argument("--fps", type=FPS_ARG, default=10.0, help="frames per second (default 10)")
    p.add_argument(
        "--exaggeration",
        type=EXAGGERATION_ARG,
        default=1.0,
        help="factor on link 2's drawn deflection, stated in the title (default 1)",
    )
    p.add_argument("--dpi", type=DPI_ARG, default=80.0, help="resolution (default 80)")
    p.add_argument("--seed", type=seed_arg, default=None, help="PRNG seed of the plan (default 0)")
    p.add_argument("--c1", type=float, help="override the weight C1 (C2 = 1 − C1)")
    p.set_defaults(func=cmd_animate)


def _options(args) -> dict:
    return dict(
        speed=1.0 if args.speed is None else args.speed,
        fps=getattr(args, "fps", 10.0),
        exaggeration=getattr(args, "exaggeration", 1.0),
        dpi=getattr(args, "dpi", 80.0),
    )


def cmd_animate(args) -> int:
    from flexgps.plotting._animation import check_output
    from flexgps.plotting._motion import is_run_folder

    folder = is_run_folder(args.scenario)
    if args.out is None:
        out = Path(args.scenario if folder else "results") / "animation.gif"
    else:
        out = Path(args.out)
    check_output(out)  # the suffix, and ffmpeg for .mp4: before any work
    if folder:
        given = [f"--{n}" for n in (*_PLANNING, "seed") if getattr(args, n, None) is not None]
        if given:
            raise ValueError(
                f"{' '.join(given)}: a run folder is animated as it was planned; "
                "these options apply when SCENARIO is a name or a .toml file"
            )
        source, simulation = args.scenario, None
        progress(args, f"flexgps: animating the run folder {args.scenario}")
    else:
        source, simulation = _plan(args)
    return _write(args, source, simulation, out)


def _plan(args):
    import warnings

    from flexgps import planning
    from flexgps.geometry.obstacles import EndpointInsideWarning

    scenario = planning.load_scenario(args.scenario)
    overrides = _overrides(args)
    sc = planning.apply_overrides(scenario, **overrides) if overrides else scenario
    from flexgps.physics.chain import Chain

    if isinstance(sc.arm, Chain):  # refused before planning, as `flexgps run --animate` does
        raise ValueError(
            f"animate draws the two-link arm only; {sc.name} is a chain of {sc.arm.n} links "
            "(flexgps run writes its motion to dynamics.csv and dynamics.png)"
        )
    seed = 0 if args.seed is None else args.seed
    progress(args, f"flexgps: planning {sc.name} ({sc.path.points} points), seed {seed}")
    with warnings.catch_warnings():  # the plan's warnings belong to `flexgps run`
        warnings.simplefilter("ignore", EndpointInsideWarning)
        warnings.simplefilter("ignore", planning.PlanWarning)
        result = planning.plan(sc, seed=seed)
    if result.warnings:
        progress(
            args,
            f"flexgps: the plan has {len(result.warnings)} warning(s) (flexgps run lists them)",
        )
    return result, planning.simulate(result)


def _write(args, source, simulation, out: Path) -> int:
    from flexgps.plotting import save_animation

    t0 = time.perf_counter()
    path = save_animation(source, out, simulation=simulation, **_options(args))
    progress(args, f"flexgps: wrote {path} in {time.perf_counter() - t0:.1f} s")
    print(path)
    return 0


def write_run_animation(args, plan, simulation, out: Path) -> Path:
    """``run --animate``: ``out/animation.gif`` of the plan just written (its simulation)."""
    from flexgps.plotting import save_animation

    return save_animation(plan, out / "animation.gif", simulation=simulation, **_options(args))
