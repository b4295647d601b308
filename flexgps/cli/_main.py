"""The ``flexgps`` command line: the parser, JAX set-up, and one-line errors.

``flexgps scenarios`` lists the built-in scenarios (``--schema`` documents every TOML key);
``flexgps run NAME|FILE.toml [--out DIR] [--seed N]`` plans and writes result.json,
trajectory.csv and the figures; ``flexgps sweep`` runs a batch over C1 and seeds;
``flexgps animate DIR|NAME|FILE.toml`` writes a GIF (or MP4) of the arm's motion.

Bad input exits with status 2 and one line on stderr that names the problem (``--debug`` shows the
traceback). Progress goes to stderr; stdout carries only the requested output.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from flexgps import _checks as checks
from flexgps.cli._animate import add_parser as add_animate_parser
from flexgps.cli._animate import add_run_options as add_animate_run_options
from flexgps.cli._commands import cmd_run, cmd_scenarios, cmd_sweep
from flexgps.cli._compare import add_parser as add_compare_parser

EXIT_BAD_INPUT = 2
#: ``flexgps run --strict``: the plan was written, but it is not good (see its warnings).
EXIT_NOT_GOOD = 3


def configure_jax(precision: str, cache: bool) -> None:
    """Float precision and JAX's persistent compilation cache (a second CLI start reuses it)."""
    import jax

    jax.config.update("jax_enable_x64", precision == "float64")
    if cache:
        cache_dir = os.environ.get("FLEXGPS_CACHE_DIR") or str(
            Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "flexgps" / "jax"
        )
        jax.config.update("jax_compilation_cache_dir", cache_dir)
        jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.0)
        jax.config.update("jax_persistent_cache_min_entry_size_bytes", -1)


def _c1_list(text: str):
    from flexgps.planning._sweep import parse_c1

    try:
        return parse_c1(text)
    except ValueError as err:
        raise argparse.ArgumentTypeError(str(err)) from None


def _grid_arg(text: str):
    from flexgps.planning._grid import parse_arg

    try:
        return parse_arg(text)
    except ValueError as err:
        raise argparse.ArgumentTypeError(str(err)) from None


def _positive_seconds(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        value = float("nan")
    if not 0 < value <= 86400:
        raise argparse.ArgumentTypeError(f"must be seconds in (0, 86400], got {text!r}")
    return value


class _UsageError(Exception):
    """An argparse error, reported as the CLI's one line (exit status 2) instead of usage."""


class _Parser(argparse.ArgumentParser):
    def error(self, message):
        raise _UsageError(f"{message} (see {self.prog} --help)")


#: Bounds of the integer options (each also checked again, with the others, by the scenario:
#: points × generations and population × genes; see flexgps.planning.scenarios.check_sizes).
SEED_ARG = checks.integer_arg(0, 2**32 - 1)
CHUNK_ARG = checks.integer_arg(1, 10**6)
CPU_DEVICES_ARG = checks.integer_arg(1, 4096)


def build_parser(*, one_line: bool = False) -> argparse.ArgumentParser:
    """The parser; ``one_line``: a usage error raises (one line, for :func:`main`), no usage."""
    # Imported here, not at module level: they load JAX, and main() must be running (to turn a
    # Ctrl-C into one line) while JAX loads.
    from flexgps.geometry.paths import MAX_POINTS
    from flexgps.optim.ga import MAX_GENERATIONS, MAX_POPULATION

    generations_arg = checks.integer_arg(1, MAX_GENERATIONS)
    population_arg = checks.integer_arg(1, MAX_POPULATION)
    points_arg = checks.integer_arg(2, MAX_POINTS)
    cls = _Parser if one_line else argparse.ArgumentParser
    parser = cls(
        prog="flexgps",
        description="Optimal trajectories for a rigid-flexible two-link arm (GA + pattern search).",
    )
    parser.add_argument("--debug", action="store_true", help="show tracebacks on errors")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=cls)

    p = sub.add_parser("scenarios", help="list the built-in scenarios")
    p.add_argument("--schema", action="store_true", help="document every TOML key instead")
    p.set_defaults(func=cmd_scenarios)

    def common(p):
        p.add_argument("scenario", help="built-in scenario name or a .toml file")
        p.add_argument("--generations", type=generations_arg, help="override GA generations")
        p.add_argument("--population", type=population_arg, help="override GA population size")
        p.add_argument("--method", choices=("sequential", "whole-path"), help="planner method")
        p.add_argument("--points", type=points_arg, help="override the number of path points")
        p.add_argument("--precision", choices=("float64", "float32"), default="float64")
        p.add_argument(
            "--no-cache", action="store_true", help="disable the persistent compilation cache"
        )
        p.add_argument("-q", "--quiet", action="store_true", help="no progress on stderr")

    p = sub.add_parser("run", help="plan one scenario and write results and figures")
    common(p)
    p.add_argument("--out", default="results", help="output directory (default: results)")
    p.add_argument("--seed", type=SEED_ARG, default=0, help="PRNG seed (default 0)")
    p.add_argument("--c1", type=float, help="override the weight C1 (C2 = 1 − C1)")
    p.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    p.add_argument(
        "--strict",
        action="store_true",
        help=f"exit with status {EXIT_NOT_GOOD} when the plan is not good (any warning), "
        "after writing its files",
    )
    add_animate_run_options(p)
    p.set_defaults(func=cmd_run)

    p = sub.add_parser("sweep", help="plan a batch over C1 values and seeds")
    common(p)
    p.add_argument(
        "--c1",
        type=_c1_list,
        default=None,
        help="START:STOP:COUNT (e.g. 0:1:11) or a comma list (default 0:1:11)",
    )
    p.add_argument(
        "--seeds", default=None, help="number of seeds N (0..N-1) or a comma list (default 4)"
    )
    p.add_argument(
        "--grid",
        type=_grid_arg,
        action="append",
        metavar="FIELD=VALUES",
        help="also sweep a numeric scenario field, e.g. arm.EI=2:3:3 or path.duration=5,10 "
        "(repeatable; a TOML [sweep] table may hold c1, seeds and grid)",
    )
    p.add_argument("--chunk", type=CHUNK_ARG, default=None, help="members per compiled call")
    p.add_argument("--out", default="results/sweep", help="output directory")
    p.add_argument("--resume", action="store_true", help="complete only the missing members")
    p.add_argument("--no-figures", action="store_true", help="skip the Pareto figure")
    p.add_argument(
        "--cpu-devices",
        type=CPU_DEVICES_ARG,
        default=None,
        help="split the CPU into N JAX devices and shard members across them "
        "(default: the number of usable cores; 1 disables)",
    )
    add_distributed_options(p)
    p.set_defaults(func=cmd_sweep)

    add_compare_parser(sub, common, SEED_ARG)
    add_animate_parser(sub, common, SEED_ARG)
    return parser


def add_distributed_options(p) -> None:
    """``--distributed`` and the ``jax.distributed.initialize`` arguments of ``flexgps sweep``."""
    g = p.add_argument_group(
        "distributed (jax.distributed; the coordinator is unauthenticated: trusted networks only)"
    )
    g.add_argument(
        "--distributed",
        action="store_true",
        help="run over several processes/hosts; without the three options below, detect the "
        "cluster (Slurm, Open MPI)",
    )
    g.add_argument("--coordinator", metavar="HOST:PORT", help="process 0's address and port")
    g.add_argument("--num-processes", type=checks.integer_arg(1, 65536), help="processes N")
    g.add_argument("--process-id", type=checks.integer_arg(0, 65535), help="this process, 0..N-1")
    g.add_argument(
        "--timeout",
        type=_positive_seconds,
        default=60.0,
        help="seconds to wait for the coordinator and the other processes (default 60)",
    )


def _usable_cores() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


def configure_cpu_devices(count: int | None) -> None:
    """Expose the host CPU as ``count`` JAX devices (before JAX's first computation).

    One XLA CPU device runs a sweep's small kernels mostly on one core; with one device per core
    the sweep's members are sharded and both cores work (measured: 1.6-1.8x on 2 cores).
    """
    count = _usable_cores() if count is None else count
    if count < 1:
        raise ValueError(f"--cpu-devices must be a positive integer, got {count}")
    flags = os.environ.get("XLA_FLAGS", "")
    if count > 1 and "xla_force_host_platform_device_count" not in flags:
        os.environ["XLA_FLAGS"] = f"{flags} --xla_force_host_platform_device_count={count}".strip()


def main(argv=None) -> int:
    """Run the command line; returns the exit status (2: bad input, one line on stderr)."""
    args = None
    try:
        try:
            args = build_parser(one_line=True).parse_args(argv)
        except _UsageError as err:
            print(f"flexgps: error: {err}", file=sys.stderr)
            return EXIT_BAD_INPUT
        if args.command == "sweep":
            configure_cpu_devices(args.cpu_devices)
        if hasattr(args, "precision"):
            configure_jax(args.precision, cache=not args.no_cache)
        return int(args.func(args) or 0)
    except KeyboardInterrupt:
        print("flexgps: interrupted", file=sys.stderr)
        return 130
    except (ValueError, TypeError, OSError) as err:
        if args is not None and args.debug:
            raise
        message = str(err) or type(err).__name__
        if isinstance(err, FileNotFoundError) and err.filename:
            message = f"file not found: {err.filename}"
        print(f"flexgps: error: {message.splitlines()[0] if message else message}", file=sys.stderr)
        return EXIT_BAD_INPUT


if __name__ == "__main__":
    sys.exit(main())
