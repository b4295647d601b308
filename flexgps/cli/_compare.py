"""``flexgps compare``: the planning models and the input-shaped rigid plan under the coupled model.

Writes ``comparison.csv`` (one row per method), ``comparison.json`` (the same, with the shapers,
warnings, notes and versions) and ``comparison.png``, each atomically, and prints the table.
Imports are lazy (start-up time: the CLI turns a Ctrl-C into one line while JAX loads).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from flexgps.cli._commands import _overrides, check_output_folder, progress

#: The methods of ``flexgps.planning.comparison.METHODS`` (repeated here: no JAX at start-up;
#: tests/test_compare.py checks that the two agree).
METHODS = ("free", "rigid", "coupled", "rigid+zv", "rigid+zvd")

#: The printed table: (column of comparison.csv, header, scale, format).
_TABLE = (
    ("max_error_m", "timed max (mm)", 1e3, "{:.3g}"),
    ("rms_error_m", "timed rms (mm)", 1e3, "{:.3g}"),
    ("max_geometric_error_m", "geometric max (mm)", 1e3, "{:.3g}"),
    ("residual_vibration_m", "residual (mm)", 1e3, "{:.3g}"),
    ("delay_s", "delay (s)", 1.0, "{:.3g}"),
    ("peak_torque1_Nm", "τ1 peak (N·m)", 1.0, "{:.3g}"),
    ("peak_torque2_Nm", "τ2 peak (N·m)", 1.0, "{:.3g}"),
    ("planning_time_s", "planning (s)", 1.0, "{:.3g}"),
)


def _methods(text: str) -> tuple[str, ...]:
    names = tuple(m.strip() for m in text.split(",") if m.strip())
    unknown = [m for m in names if m not in METHODS]
    if not names or unknown:
        raise argparse.ArgumentTypeError(
            f"--only {text!r}: expected a comma list of {', '.join(METHODS)}"
        )
    return names


def add_parser(sub, common, seed_arg) -> None:
    """Register ``compare`` on the subparsers ``sub``; ``common`` adds the shared options."""
    p = sub.add_parser(
        "compare",
        help="plan with each deflection model, input-shape the rigid plan, judge all",
    )
    common(p)
    p.add_argument("--out", default="results/compare", help="output directory")
    p.add_argument("--seed", type=seed_arg, default=0, help="PRNG seed (default 0)")
    p.add_argument(
        "--only",
        type=_methods,
        default=METHODS,
        help=f"comma list of the methods to compare (default: all of {','.join(METHODS)})",
    )
    p.set_defaults(func=cmd_compare)


def table(columns: dict) -> str:
    """The comparison as aligned text, one line per method (lengths in mm)."""
    head = ["method", *(h for _, h, _, _ in _TABLE)]
    rows = [head]
    for i, method in enumerate(columns["method"]):
        cells = [method]
        for name, _, scale, fmt in _TABLE:
            value = columns[name][i]
            cells.append("—" if value is None else fmt.format(value * scale))
        rows.append(cells)
    widths = [max(len(r[j]) for r in rows) for j in range(len(head))]
    return "\n".join("  ".join(c.rjust(w) for c, w in zip(r, widths, strict=True)) for r in rows)


def cmd_compare(args) -> int:
    from flexgps import io, planning, plotting
    from flexgps.planning import comparison

    scenario = planning.load_scenario(args.scenario)
    overrides = _overrides(args, c1=False)
    sc = planning.apply_overrides(scenario, **overrides) if overrides else scenario
    comparison.check_two_link(sc)
    out = Path(args.out)
    check_output_folder(out)  # before planning, not after it
    progress(args, f"flexgps: comparing {', '.join(args.only)} on {sc.name}, seed {args.seed}")
    t0 = time.perf_counter()
    result = comparison.compare(sc, seed=args.seed, methods=args.only)
    wall = time.perf_counter() - t0
    for note in result.notes:  # shown even with --quiet: they concern the result
        print(f"flexgps: warning: {note}", file=sys.stderr)
    figure = plotting.comparison_figure(result)  # drawn first: a failure writes nothing
    columns = result.columns()
    document = {**result.summary(), "wall_time_s": wall, "environment": io.results.environment()}
    files = [
        io.write_csv(out / "comparison.csv", columns),
        io.write_json(out / "comparison.json", document),
        plotting.save_figure(figure, out / "comparison.png"),
    ]
    figure.clear()
    progress(args, f"flexgps: wrote {', '.join(p.name for p in files)} to {out} in {wall:.1f} s")
    print(table(columns))
    return 0
