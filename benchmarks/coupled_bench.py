"""Section ``coupled``: the coupled planner's cost against the rigid planner's, and the simulator
per GA generation.

float64, ``fast-line`` (the paper's arm, a 2 s rest-to-rest line, 41 samples, 1 s settle):

* ``flexgps.plan`` with ``deflection = "rigid"`` and ``"coupled"`` in the same process, each
  once to compile and then timed warm (the coupled plan is the rigid plan, then the
  whole-trajectory inversion, then the judge; the rigid plan's judge runs too);
  ``coupled_over_rigid`` = warm coupled / warm rigid (issue 11's target: ≤ 10);
* the coupled simulator on the same grid for a population of trajectories in one vmapped call:
  what a GA generation would pay to score its population under the coupled model
  (``per_generation_s`` at population ``cfg.coupled_population``).
"""

from __future__ import annotations

import time
import warnings
from typing import Any

import numpy as np

from benchmarks.config import Config
from benchmarks.timing import measure

SCENARIO = "fast-line"


def _plan_times(cfg: Config) -> dict[str, Any]:
    import flexgps

    out: dict[str, Any] = {}
    plans = {}
    for deflection in ("rigid", "coupled"):

        def call(deflection=deflection):
            with warnings.catch_warnings():  # the rigid plan warns: it is off the path
                warnings.simplefilter("ignore", flexgps.PlanWarning)
                return flexgps.plan(
                    SCENARIO, seed=0, deflection=deflection, **cfg.planner_overrides
                )

        t0 = time.perf_counter()
        plans[deflection] = call()
        first = time.perf_counter() - t0
        warm = measure(call, repeats=cfg.planner_repeats, min_time_s=0.0, number=1)
        out[deflection] = {"first_s": first, "warm": warm}
    rigid, coupled = plans["rigid"].dynamics, plans["coupled"].dynamics
    warm = {d: out[d]["warm"]["median_s"] for d in ("rigid", "coupled")}
    out["coupled_over_rigid"] = warm["coupled"] / warm["rigid"]
    out["max_error_m"] = {"rigid": rigid.max_error_m, "coupled": coupled.max_error_m}
    out["residual_vibration_m"] = {
        "rigid": rigid.residual_vibration_m,
        "coupled": coupled.residual_vibration_m,
    }
    stage = plans["coupled"].inversion
    out["inversion"] = {
        "iterations": stage.iterations,
        "exit": stage.exit,
        "step_fraction": stage.step_fraction,
        "time_s": stage.time_s,
    }
    out["theta"] = plans["coupled"].theta  # for the simulator population below
    out["t"] = plans["coupled"].t
    return out


def run(cfg: Config) -> dict[str, Any]:
    import jax

    import flexgps
    from flexgps.physics import dynamics

    with jax.enable_x64(True):
        out: dict[str, Any] = {
            "description": __doc__.strip().splitlines()[0],
            "scenario": SCENARIO,
            "dtype": "float64",
            "overrides": dict(cfg.planner_overrides),
        }
        times = _plan_times(cfg)
        theta, t = times.pop("theta"), times.pop("t")
        out.update(times)
        sc = flexgps.load_scenario(SCENARIO)
        population = cfg.coupled_population
        rng = np.random.default_rng(0)
        batch = theta + 1e-3 * rng.standard_normal((population,) + theta.shape)
        settle = sc.dynamics.settle

        def simulate():
            return jax.block_until_ready(dynamics.simulate(sc.arm, t, batch, settle=settle))

        t0 = time.perf_counter()
        sim = simulate()
        first = time.perf_counter() - t0
        warm = measure(simulate, repeats=cfg.repeats, min_time_s=cfg.min_time_s)
        out["generation"] = {
            "population": population,
            "steps": int(np.shape(sim.t)[-1] - 1),
            "compile_s": max(first - warm["median_s"], 0.0),
            "warm": warm,
            "per_generation_s": warm["median_s"],
            "finite": bool(np.all(np.isfinite(np.asarray(sim.w_tip)))),
        }
    return out
