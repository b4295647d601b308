"""Section ``explorer``: one update of ``flexgps.explore``'s Explorer on paper-line, warm.

float64 (as in a notebook). An update is what a slider change does (``Explorer.update``):
``flexgps.plan`` (the compiled planner, then the coupled judge's simulation), ``flexgps.simulate``
again with the sampled-model error for the figure, and the redraw of the figure's artists. The
first update compiles the planner and the simulator; then ``explorer_updates`` warm updates, each
changing C1, EI (softer), ρ, the payload or the duration on the explorer's base grid, are timed
(total and parts) with the retraces counted (0 expected: ``flexgps.planning._core.TRACES`` and
``flexgps.physics.dynamics.TRACES``). Apart: the figure's rendering to PNG (what a notebook then
shows), updates with the obstacle on, and a stiffer arm on the doubled grid (compiled once).
"""

from __future__ import annotations

import io
import itertools
import time
from typing import Any

from benchmarks.config import Config
from benchmarks.timing import summary

SCENARIO = "paper-line"

#: The warm updates, cycled: each changes one control and the next changes it back.
CHANGES = (
    {"c1": 0.5},
    {"c1": 0.3},
    {"EI": 2.0},
    {"EI": 2.4507},
    {"rho": 0.7},
    {"rho": 0.5},
    {"payload": 0.1},
    {"payload": 0.0},
    {"duration": 8.0},
    {"duration": 10.0},
)


def _traces() -> tuple[int, int]:
    from flexgps.physics import dynamics
    from flexgps.planning import _core

    return sum(_core.TRACES.values()), sum(dynamics.TRACES.values())


def _timed_updates(ex, changes, count: int) -> tuple[list[dict], float]:
    out = []
    for change in itertools.islice(itertools.cycle(changes), count):
        out.append(ex.update(**change).seconds)
    return out, sum(s["total"] for s in out)


def _parts(rows: list[dict]) -> dict[str, Any]:
    return {k: summary([r[k] for r in rows]) for k in ("plan", "simulate", "draw", "total")}


def _render(ex, repeats: int) -> dict[str, Any]:
    samples = []
    for _ in range(repeats):
        buf = io.BytesIO()
        t0 = time.perf_counter()
        ex.figure.savefig(buf, format="png", dpi=72)
        samples.append(time.perf_counter() - t0)
    return summary(samples)


def run(cfg: Config) -> dict[str, Any]:
    import jax

    from flexgps import plotting

    out: dict[str, Any] = {
        "description": __doc__.strip().splitlines()[0],
        "scenario": SCENARIO,
        "dtype": "float64",
        "overrides": dict(cfg.explorer_overrides),
    }
    with jax.enable_x64(True):
        ex = plotting.Explorer(SCENARIO, seed=0, **cfg.explorer_overrides)
        sc = ex.base
        k, settle = ex.steps(sc.arm, sc.path.duration)
        out.update(
            points=sc.path.points,
            generations=sc.planner.ga.generations,
            population=sc.planner.ga.population_size,
            steps=(sc.path.points - 1) * k + settle,
        )
        t0 = time.perf_counter()
        ex.update()
        out["first_update_s"] = time.perf_counter() - t0
        ex.update(**CHANGES[0])  # one more warm-up (first draws, first host-side caches)
        ex.update(**CHANGES[1])
        before = _traces()
        rows, _ = _timed_updates(ex, CHANGES, cfg.explorer_updates)
        after = _traces()
        parts = _parts(rows)
        out["update"] = parts.pop("total")
        out["parts"] = parts
        out["retraces"] = {"planner": after[0] - before[0], "simulator": after[1] - before[1]}
        out["render_png"] = _render(ex, cfg.repeats)
        moves = ({"obstacle": True}, {"obstacle_x": 0.6}, {"obstacle_x": 0.55})
        obstacle_rows, _ = _timed_updates(ex, moves, 3)
        out["update_with_obstacle"] = summary([r["total"] for r in obstacle_rows])
        ex.update(obstacle=False)
        stiff = {"EI": 2.0 * sc.arm.EI}
        sk, ss = ex.steps(sc.arm.replace(EI=stiff["EI"]), sc.path.duration)
        t0 = time.perf_counter()
        ex.update(**stiff)
        first = time.perf_counter() - t0
        warm, _ = _timed_updates(ex, (stiff,), 2)
        out["stiffer_arm"] = {
            "EI": stiff["EI"],
            "steps": (sc.path.points - 1) * sk + ss,
            "first_update_s": first,
            "update": summary([r["total"] for r in warm]),
        }
    return out
