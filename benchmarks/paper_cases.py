"""The README's tables and figures of the paper's four cases and the C1 × seed sweep, regenerated.

    python -m benchmarks.paper_cases [--figures docs/figures] [--sweep results/sweep/sweep.csv]

Plans the four built-in cases with the paper's settings (seed 0, float64, like the CLI) and prints
the README's table of them as Markdown; with ``--figures`` writes the README's PNGs there; with
``--sweep`` summarises a ``flexgps sweep paper-line --c1 0:1:11 --seeds 4`` result into the
README's weights table (means over seeds per C1, the worst seed's final max error).
"""

from __future__ import annotations

import argparse
import warnings
from pathlib import Path

import numpy as np

CASES = ("paper-line", "paper-circle", "paper-obstacle-1", "paper-obstacle-2")
#: The README's figures: (scenario, figure) pairs.
FIGURES = (
    ("paper-line", "configuration"),
    ("paper-line", "joint_angles"),
    ("paper-line", "tracking_error"),
    ("paper-circle", "configuration"),
    ("paper-circle", "joint_angles"),
    ("paper-obstacle-1", "configuration"),
    ("paper-obstacle-2", "configuration"),
    ("paper-obstacle-2", "tracking_error"),
)


def case_table(plans) -> list[str]:
    rows = [
        "| scenario | max error (m) | mean error (m) | total Dj (rad²) | oracle gap (rad) "
        "| elbow branch | GA generations | arm collisions | planning time (s) |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for name, p in plans.items():
        s = p.summary
        collisions = s.get("arm_collision_instants", "—")
        rows.append(
            f"| `{name}` | {s['max_error_m']:.1e} | {s['mean_error_m']:.1e} "
            f"| {s['total_joint_displacement']:.3f} | {s['oracle_max_gap_rad']:.1e} "
            f"| {s['oracle_branch']} | {int(np.min(p.ga.generations))}–"
            f"{int(np.max(p.ga.generations))} | {collisions} | {s['run_time_s']:.2f} |"
        )
    return rows


def sweep_table(csv_path: Path) -> list[str]:
    from flexgps.io import sweep_csv

    r = sweep_csv.read_rows(csv_path)
    rows = [
        "| C1 | GA ΣEe (m) | GA ΣDj (rad²) | final max error (m), worst seed | final ΣDj (rad²) "
        "| elbow branch |",
        "|---|---|---|---|---|---|",
    ]
    for c1 in np.unique(r["c1"]):
        m = r["c1"] == c1
        branches = set(r["branch"][m])
        branch = branches.pop() if len(branches) == 1 else "mixed"
        rows.append(
            f"| {c1:.1f} | {r['ga_error_sum_m'][m].mean():.3f} | {r['ga_dj_sum'][m].mean():.3g} "
            f"| {r['max_error_m'][m].max():.1e} | {r['total_joint_displacement'][m].mean():.4g} "
            f"| {branch} |"
        )
    return rows


def dynamics_table(plans, rigid, smooth) -> list[str]:
    """The four cases judged under the coupled model (DESIGN §9; ζ = 0.01, 2 s settle).

    ``plans``: the paper's plans; ``rigid``: the same cases planned with the rigid model;
    ``smooth``: rigid and timed rest-to-rest. Errors in mm, over the motion; residual = peak
    |w(L2)| over the settle time with the joints held.
    """

    def mm(value) -> str:
        return f"{1e3 * value:.3g}"

    rows = [
        "| scenario | sampled error (mm) | coupled error (mm) | residual (mm) "
        "| rigid plan: coupled (mm) | residual (mm) | rigid + smooth timing: coupled (mm) "
        "| residual (mm) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for name, p in plans.items():
        d, r, m = p.dynamics, rigid[name].dynamics, smooth[name].dynamics
        rows.append(
            f"| `{name}` | {mm(p.summary['max_error_m'])} | {mm(d.max_error_m)} "
            f"| {mm(d.residual_vibration_m)} | {mm(r.max_error_m)} | {mm(r.residual_vibration_m)} "
            f"| {mm(m.max_error_m)} | {mm(m.residual_vibration_m)} |"
        )
    return rows


COUPLED_CASES = (
    "fast-line",
    "fast-circle",
    "fast-obstacle",
    "paper-line",
    "paper-circle",
    "paper-obstacle-1",
    "paper-obstacle-2",
)


def coupled_table() -> list[str]:
    """Rigid vs coupled plans under the coupled judge; plan() wall time once compiled."""
    import time

    import flexgps

    def mm(value) -> str:
        return f"{1e3 * value:.3g}"

    rows = [
        "| scenario | rigid plan: coupled error / residual (mm) "
        "| coupled plan: coupled error / residual (mm) | ratio | step kept α "
        "| plan() warm, rigid → coupled (s) |",
        "|---|---|---|---|---|---|",
    ]
    for name in COUPLED_CASES:
        plans, walls = {}, {}
        for d in ("rigid", "coupled"):
            flexgps.plan(name, seed=0, deflection=d)  # compile
            t0 = time.perf_counter()
            plans[d] = flexgps.plan(name, seed=0, deflection=d)
            walls[d] = time.perf_counter() - t0
        r, c = plans["rigid"].dynamics, plans["coupled"].dynamics
        rows.append(
            f"| `{name}` | {mm(r.max_error_m)} / {mm(r.residual_vibration_m)} "
            f"| {mm(c.max_error_m)} / {mm(c.residual_vibration_m)} "
            f"| {c.max_error_m / r.max_error_m:.2g} | {plans['coupled'].inversion.step_fraction:g} "
            f"| {walls['rigid']:.2g} → {walls['coupled']:.2g} |"
        )
    return rows


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.paper_cases", description=__doc__)
    parser.add_argument("--figures", type=Path, help="write the README's PNGs to this folder")
    parser.add_argument("--sweep", type=Path, help="a paper-line sweep.csv to summarise")
    parser.add_argument(
        "--dynamics",
        action="store_true",
        help="also the four cases under the coupled model, planned free, rigid and rigid + "
        "smooth timing (DESIGN §9)",
    )
    parser.add_argument(
        "--coupled",
        action="store_true",
        help="only the rigid vs coupled planner table (fast and paper cases; issue 11)",
    )
    args = parser.parse_args(argv)

    import jax

    jax.config.update("jax_enable_x64", True)
    import flexgps

    if args.coupled:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", flexgps.PlanWarning)
            print("\n".join(coupled_table()))
        return 0
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", flexgps.geometry.obstacles.EndpointInsideWarning)
        warnings.simplefilter("ignore", flexgps.PlanWarning)  # printed below, one line each
        plans = {name: flexgps.plan(name, seed=0) for name in CASES}
    print("\n".join(case_table(plans)))
    for name, p in plans.items():
        for w in p.warnings:
            print(f"- {name}: {w}")
    if args.figures is not None:
        import shutil
        import tempfile

        from flexgps import plotting

        with tempfile.TemporaryDirectory() as tmp:  # the CLI's figures, the README's selection
            for name in {n for n, _ in FIGURES}:
                plotting.save_plan_figures(plans[name], Path(tmp) / name)
            args.figures.mkdir(parents=True, exist_ok=True)
            for name, figure in FIGURES:
                shutil.copyfile(
                    Path(tmp) / name / f"{figure}.png", args.figures / f"{name}-{figure}.png"
                )
        print(f"wrote {len(FIGURES)} figures to {args.figures}")
    if args.sweep is not None:
        print()
        print("\n".join(sweep_table(args.sweep)))
    if args.dynamics:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", flexgps.geometry.obstacles.EndpointInsideWarning)
            warnings.simplefilter("ignore", flexgps.PlanWarning)  # the table says it
            rigid = {name: flexgps.plan(name, seed=0, deflection="rigid") for name in CASES}
            smooth = {
                name: flexgps.plan(name, seed=0, deflection="rigid", timing="smooth")
                for name in CASES
            }
        print()
        print("\n".join(dynamics_table(plans, rigid, smooth)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
