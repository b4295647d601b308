"""Section ``simulator``: the coupled model's cost per simulated second, one and many trajectories.

float64 (the judge of every plan runs in the CLI's float64). The joint samples are the exact
rigid inverse kinematics of paper-line (51 samples over 10 s), the batch the same samples
perturbed per member; ``flexgps.physics.simulate`` with its default step (ω_max·dt = 0.5: 2.04 ms
on the 0.2 s sample grid) and a 2 s settle, so a call integrates 12 s per trajectory. Times:

* compile time of the first call per batch size (the scan is traced once per grid length);
* the warm call (``block_until_ready``), median and spread over repeats;
* ``ms_per_trajectory_second`` = warm call / (members × simulated seconds), and
  ``batch_over_single`` = per-trajectory time at the batch size / at batch 1 (same process).
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from benchmarks.config import Config
from benchmarks.timing import measure

SCENARIO = "paper-line"
SETTLE_S = 2.0


def _samples():
    import flexgps
    from flexgps.physics import kinematics

    sc = flexgps.load_scenario(SCENARIO)
    path, _ = flexgps.planning.build_path(sc)
    sol = kinematics.solve_ik(path.xy, np.zeros(path.t.shape), sc.arm.L1, sc.arm.L2)
    branches = np.asarray(sol.theta)
    pick = int(np.argmin(np.linalg.norm(branches[0] - np.asarray(sc.theta0), axis=-1)))
    return sc.arm, np.asarray(path.t), np.unwrap(branches[:, pick, :], axis=0)


def run(cfg: Config) -> dict[str, Any]:
    import jax

    from flexgps.physics import dynamics

    out: dict[str, Any] = {
        "description": __doc__.strip().splitlines()[0],
        "scenario": SCENARIO,
        "dtype": "float64",
        "settle_s": SETTLE_S,
        "rows": [],
    }
    with jax.enable_x64(True):
        arm, t, theta = _samples()
        rng = np.random.default_rng(0)
        simulated_s = float(t[-1] - t[0]) + SETTLE_S
        single = None
        for members in cfg.simulator_batches:
            batch = (
                theta
                if members == 1
                else theta + 1e-3 * rng.standard_normal((members,) + theta.shape)
            )

            def call(batch=batch):
                return jax.block_until_ready(dynamics.simulate(arm, t, batch, settle=SETTLE_S))

            t0 = time.perf_counter()
            sim = call()
            first = time.perf_counter() - t0
            warm = measure(call, repeats=cfg.repeats, min_time_s=cfg.min_time_s)
            first_run = warm["median_s"]
            per = warm["median_s"] / (members * simulated_s)
            if members == 1:
                single = per
            out["rows"].append(
                {
                    "members": members,
                    "steps": int(np.shape(sim.t)[-1] - 1),
                    "dt_s": float(
                        np.asarray(sim.t)[..., 1].ravel()[0] - np.asarray(sim.t)[..., 0].ravel()[0]
                    ),
                    "simulated_s": simulated_s,
                    "compile_s": max(first - first_run, 0.0),
                    "warm": warm,
                    "ms_per_trajectory_second": per * 1e3,
                    "batch_over_single": None if single is None else per / single,
                    "finite": bool(np.all(np.isfinite(np.asarray(sim.w_tip)))),
                }
            )
    return out
