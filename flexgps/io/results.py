"""The ``result.json`` document of a plan (DESIGN §7)."""

from __future__ import annotations

import platform
from typing import Any

import jax
import numpy as np

from flexgps import __version__
from flexgps.io.files import to_jsonable


def environment() -> dict[str, Any]:
    """Versions and machine facts recorded with every result."""
    return {
        "flexgps": __version__,
        "python": platform.python_version(),
        "jax": jax.__version__,
        "numpy": np.__version__,
        "backend": jax.default_backend(),
        "x64": bool(jax.config.jax_enable_x64),
        "machine": platform.machine(),
    }


def result_document(plan, wall_time_s: float | None = None) -> dict[str, Any]:
    """Everything a reader needs to judge a plan: scenario, options, seed, summary, diagnostics,
    and the coupled model's judgement (``dynamics``: ``flexgps.planning.records.DynamicsCheck``)."""
    s = plan.scenario
    summary = dict(plan.summary)
    if wall_time_s is not None:
        summary["wall_time_s"] = float(wall_time_s)
    return to_jsonable(
        {
            "scenario": s.name,
            "description": s.description,
            "seed": plan.seed,
            "summary": summary,
            "warnings": list(plan.warnings),
            "dynamics": plan.dynamics,
            "inversion": plan.inversion,
            "oracle": {
                "gap_rad": plan.oracle.gap,
                "branch": plan.oracle.branch,
                "branch_flips": plan.oracle.flips,
            },
            "definition": {
                "arm": s.arm,
                "path": s.path,
                "theta0_rad": s.theta0,
                "c1": s.c1,
                "c2": 1.0 - s.c1,
                "obstacles": list(s.obstacles),
                "deflection": {
                    "model": s.deflection,
                    "w0": s.w0,
                    "delta0": s.delta0,
                    "mode": s.mode,
                },
                "avoidance": {
                    "intermediate": s.intermediate,
                    "max_iterations": s.avoidance_iterations,
                },
            },
            "options": {"planner": s.planner, "ga_params": s.ga_params, "dynamics": s.dynamics},
            "environment": environment(),
        }
    )
