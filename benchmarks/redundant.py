"""The redundant arms' numbers (issue 12, DESIGN §10): per case, the weight sweep, the elites.

    python -m benchmarks.redundant [--seeds 2] [--sweep results/sweep3/sweep.csv]
                                   [--elites] [--figures docs/figures] [--json PATH]

Plans the four redundant built-ins (``three-link-*``, ``four-link-line``) with the paper's planner
and prints per case the final error, ΣDj against the minimum-displacement oracle and the planning
time next to the two-link case on the same path, measured in this process. ``--sweep`` turns a
``flexgps sweep three-link-line --c1 0:1:11 --seeds 4`` result into the README's weights table
(means over seeds per C1, the worst seed's final error, ΣDj as a multiple of the oracle's).
``--elites`` measures what the pattern search over the GA's k best buys (``ps_starts`` 1, 4, 16)
on paper-line and three-link-line, with the paper's literal Ee-only hybrid beside the anchored
refinement. ``--json`` writes everything measured, atomically.
"""

from __future__ import annotations

import argparse
import dataclasses
import time
import warnings
from pathlib import Path

import numpy as np

#: (redundant case, the two-link case on the same path and obstacles).
CASES = (
    ("three-link-line", "paper-line"),
    ("three-link-obstacle-1", "paper-obstacle-1"),
    ("three-link-obstacle-2", "paper-obstacle-2"),
    ("four-link-line", "paper-line"),
)
ELITE_STARTS = (1, 4, 16)
ELITE_C1 = (0.1, 0.3, 0.9)


def _plan(scenario, seed=0, **overrides):
    import flexgps

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return flexgps.plan(scenario, seed=seed, **overrides)


def cases(seeds: int) -> list[dict]:
    """Per redundant case and seed: errors, ΣDj, the oracle's, and both planning times."""
    rows = []
    for name, two_link in CASES:
        for seed in range(seeds):
            p, q = _plan(name, seed), _plan(two_link, seed)  # both warm after the first seed
            m = p.summary
            rows.append({
                "scenario": name, "seed": seed, "links": m["links"],
                "max_error_m": m["max_error_m"], "ga_max_error_m": m["ga_max_error_m"],
                "total_joint_displacement": m["total_joint_displacement"],
                "oracle_total_joint_displacement": m["oracle_total_joint_displacement"],
                "oracle_ratio": m["oracle_ratio"],
                "arm_collision_instants": m.get("arm_collision_instants"),
                "warnings": list(p.warnings), "run_time_s": m["run_time_s"],
                "two_link": two_link, "two_link_run_time_s": q.summary["run_time_s"],
            })
    return rows


def case_table(rows) -> list[str]:
    out = ["| scenario | links | seed | max error (m) | ΣDj (rad²) | oracle ΣDj | × oracle "
           "| link collisions at samples | time (s) | two-link time (s) |",
           "|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        out.append(
            f"| {r['scenario']} | {r['links']} | {r['seed']} | {r['max_error_m']:.1e} "
            f"| {r['total_joint_displacement']:.3g} | {r['oracle_total_joint_displacement']:.3g} "
            f"| {r['oracle_ratio']:.2f} | {r['arm_collision_instants'] or 0} "
            f"| {r['run_time_s']:.3f} | {r['two_link_run_time_s']:.3f} ({r['two_link']}) |"
        )
    return out


def sweep_table(csv_path: Path, oracle: float) -> list[str]:
    """The README's weights table of a three-link sweep.csv."""
    cols = _columns(csv_path)
    c1 = cols["c1"]
    out = ["| C1 | GA ΣEe (m) | GA ΣDj (rad²) | final max error (m), worst seed "
           "| final ΣDj (rad²), min–max | × oracle |", "|---|---|---|---|---|---|"]
    for c in np.unique(c1):
        m = c1 == c
        dj = cols["total_joint_displacement"][m]
        ga_ee, ga_dj = cols["ga_error_sum_m"][m].mean(), cols["ga_dj_sum"][m].mean()
        out.append(
            f"| {c:.1f} | {ga_ee:.3f} | {ga_dj:.3g} | {cols['max_error_m'][m].max():.1e} "
            f"| {dj.mean():.3g} ({dj.min():.3g}–{dj.max():.3g}) | {dj.mean() / oracle:.2f} |"
        )
    return out


def _columns(csv_path: Path) -> dict[str, np.ndarray]:
    import csv

    with open(csv_path, newline="") as fh:
        rows = list(csv.DictReader(fh))
    keys = ("c1", "ga_error_sum_m", "ga_dj_sum", "max_error_m", "total_joint_displacement")
    return {k: np.array([float(r[k]) for r in rows]) for k in keys}


def elites(seeds: int) -> list[dict]:
    """ps_starts × refinement × C1 on paper-line and three-link-line: ratio, error, time."""
    import flexgps

    rows = []
    for name in ("paper-line", "three-link-line"):
        base = flexgps.load_scenario(name)
        chain = name != "paper-line"
        for refinement in ("anchored", "paper") if chain else ("paper",):
            for k in ELITE_STARTS:
                planner = dataclasses.replace(base.planner, ps_starts=k, refinement=refinement)
                for c1 in ELITE_C1:
                    for seed in range(seeds):
                        p = _plan(base.replace(c1=c1, planner=planner), seed)
                        m = p.summary
                        rows.append({
                            "scenario": name, "refinement": refinement, "ps_starts": k,
                            "c1": c1, "seed": seed, "max_error_m": m["max_error_m"],
                            "total_joint_displacement": m["total_joint_displacement"],
                            "oracle_ratio": m.get("oracle_ratio"),
                            "run_time_s": m["run_time_s"],
                        })
    return rows


def elite_table(rows) -> list[str]:
    out = ["| scenario | refinement | ps_starts | C1 | ΣDj (rad²), mean | × oracle, min–max "
           "| max error (m), worst seed | time (s), mean |", "|---|---|---|---|---|---|---|---|"]
    keys = sorted({(r["scenario"], r["refinement"], r["ps_starts"], r["c1"]) for r in rows},
                  key=lambda k: (k[0], k[1], k[2], k[3]))
    for key in keys:
        g = [r for r in rows if (r["scenario"], r["refinement"], r["ps_starts"], r["c1"]) == key]
        dj = np.array([r["total_joint_displacement"] for r in g])
        ratio = np.array([r["oracle_ratio"] or np.nan for r in g], float)
        err = max(r["max_error_m"] for r in g)
        t = np.mean([r["run_time_s"] for r in g])
        rr = "—" if np.all(np.isnan(ratio)) else f"{np.nanmin(ratio):.2f}–{np.nanmax(ratio):.2f}"
        out.append(f"| {key[0]} | {key[1]} | {key[2]} | {key[3]:g} | {dj.mean():.3g} | {rr} "
                   f"| {err:.1e} | {t:.3f} |")
    return out


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.redundant", description=__doc__)
    parser.add_argument("--seeds", type=int, default=2, help="seeds 0..N-1 per case (default 2)")
    parser.add_argument("--sweep", type=Path, help="a three-link-line sweep.csv to tabulate")
    parser.add_argument("--elites", action="store_true", help="measure ps_starts 1/4/16")
    parser.add_argument("--figures", type=Path, help="write three-link-line-configuration.png")
    parser.add_argument("--json", type=Path, help="write the measurements here (atomically)")
    args = parser.parse_args(argv)
    if args.seeds < 1:
        parser.error(f"--seeds must be a positive integer, got {args.seeds}")
    t0 = time.perf_counter()
    doc: dict = {"cases": cases(args.seeds)}
    print("\n".join(case_table(doc["cases"])))
    if args.sweep is not None:
        oracle = next(r["oracle_total_joint_displacement"] for r in doc["cases"]
                      if r["scenario"] == "three-link-line")
        print("\n" + "\n".join(sweep_table(args.sweep, oracle)))
    if args.elites:
        doc["elites"] = elites(args.seeds)
        print("\n" + "\n".join(elite_table(doc["elites"])))
    if args.figures is not None:
        import matplotlib.pyplot as plt

        from flexgps import plotting
        from flexgps.plotting._chain import plot_chain_configuration

        fig, ax = plt.subplots(figsize=(6.4, 6.4))
        plot_chain_configuration(_plan("three-link-line"), ax)
        target = plotting.save_figure(fig, args.figures / "three-link-line-configuration.png")
        plt.close(fig)
        print(f"wrote {target}")
    doc["wall_time_s"] = time.perf_counter() - t0
    if args.json is not None:
        from flexgps import io

        io.write_json(args.json, doc)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
