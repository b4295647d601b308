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


def clearance_block(plan) -> dict[str, Any] | None:
    """The ``clearance`` block: the tip and the body per obstacle, and every contact.

    From the coupled judge's fine grid (:class:`flexgps.planning.records.BodyClearance`: exact
    segment/polyline distances, motion and settle), with the smallest body clearance at the
    samples under the planner's own deflection model beside it; None without obstacles. One
    row per obstacle: ``tip_m``, ``link1_m`` … ``link{n}_m`` (the two-link arm's ``link1_m``,
    ``link2_m``; a chain's every link), ``body_m``, ``samples_body_m``. Signed distances in m
    (< 0 inside), times in s. Two-link plans and chain plans alike.
    """
    from flexgps.planning.coupled import describe_obstacle

    s, sampled = plan.scenario, plan.clearance.body
    fine = None if plan.dynamics is None else plan.dynamics.clearance
    if not s.obstacles or fine is None:
        return None
    rows = []
    for m, obstacle in enumerate(s.obstacles):
        rows.append(
            {
                "index": m,
                "shape": describe_obstacle(obstacle),
                "margin_m": obstacle.margin,
                "tip_m": fine.tip_m[m],
                **{f"link{j + 1}_m": link[m] for j, link in enumerate(fine.links_m)},
                "body_m": fine.body_m[m],
                "samples_body_m": None if sampled is None else float(np.min(sampled[:, m, :])),
            }
        )
    return {
        "model": "coupled",
        "clear": not fine.contacts,
        "dt_s": plan.dynamics.dt_s,
        "span_s": fine.span_s,
        "motion_end_s": fine.motion_end_s,
        "link_radius_m": fine.link_radius_m,
        "stations": fine.stations,
        "obstacles": rows,
        "contacts": [
            {k: v for k, v in to_jsonable(c).items() if k != "type"} for c in fine.contacts
        ],
    }


def _dynamics(plan) -> Any:
    """The ``dynamics`` block: the judge's record without its clearance (its own block)."""
    dynamics = to_jsonable(plan.dynamics)
    if isinstance(dynamics, dict):
        dynamics.pop("clearance", None)
    return dynamics


def result_document(plan, wall_time_s: float | None = None) -> dict[str, Any]:
    """Everything a reader needs to judge a plan: scenario, options, seed, summary, diagnostics,
    the coupled model's judgement (``dynamics``: ``flexgps.planning.records.DynamicsCheck``)
    and the whole arm's clearance per obstacle with its contacts (``clearance``,
    :func:`clearance_block`; None without obstacles)."""
    s = plan.scenario
    summary = dict(plan.summary)
    if wall_time_s is not None:
        summary["wall_time_s"] = float(wall_time_s)
    from flexgps.planning.chain_plan import ChainPlan

    if isinstance(plan, ChainPlan):
        return chain_document(plan, summary)
    return to_jsonable(
        {
            **_header(plan, summary),
            "dynamics": _dynamics(plan),
            "clearance": clearance_block(plan),
            "inversion": plan.inversion,
            "oracle": {
                "gap_rad": plan.oracle.gap,
                "branch": plan.oracle.branch,
                "branch_flips": plan.oracle.flips,
            },
            "definition": _definition(s),
            "options": {"planner": s.planner, "ga_params": s.ga_params, "dynamics": s.dynamics},
            "environment": environment(),
        }
    )


def _header(plan, summary: dict[str, Any]) -> dict[str, Any]:
    """The opening keys of every ``result.json``: scenario, description, seed, summary, warnings
    (what is not good), notes (what the user should know of a good plan)."""
    s = plan.scenario
    return {
        "scenario": s.name,
        "description": s.description,
        "seed": plan.seed,
        "summary": summary,
        "warnings": list(plan.warnings),
        "notes": list(getattr(plan, "notes", ())),
    }


def _definition(s) -> dict[str, Any]:
    return {
        "arm": s.arm,
        "path": s.path,
        "theta0_rad": s.theta0,
        "c1": s.c1,
        "c2": 1.0 - s.c1,
        "obstacles": list(s.obstacles),
        "link_radius_m": s.link_radius,
        "deflection": {"model": s.deflection, "w0": s.w0, "delta0": s.delta0, "mode": s.mode},
        "avoidance": {"intermediate": s.intermediate, "max_iterations": s.avoidance_iterations},
    }


def chain_document(plan, summary: dict[str, Any]) -> dict[str, Any]:
    """``result.json`` of a plan on a chain of links
    (:class:`~flexgps.planning.chain_plan.ChainPlan`).

    As :func:`result_document`, with the minimum-displacement oracle (``oracle``: its ΣDj, the
    plan's ratio to it, per point the local least Dj, the plan's gap in Dj and in θ);
    ``dynamics`` is the coupled judge's record (:mod:`flexgps.planning.chain_judge`) and
    ``clearance`` its fine-grid block (:func:`clearance_block`, a ``link{j}_m`` per link).
    """
    s, o = plan.scenario, plan.oracle
    return to_jsonable(
        {
            **_header(plan, summary),
            "dynamics": _dynamics(plan),
            "inversion": plan.inversion,
            "clearance": clearance_block(plan),
            "oracle": {
                "total_joint_displacement": o.total_dj,
                "ratio": summary["oracle_ratio"],
                "dj": o.dj,
                "local_dj": o.local_dj,
                "dj_gap": o.dj_gap,
                "gap_rad": o.gap,
                "converged": o.converged,
            },
            "definition": _definition(s),
            "options": {"planner": s.planner, "ga_params": s.ga_params, "dynamics": s.dynamics},
            "environment": environment(),
        }
    )
