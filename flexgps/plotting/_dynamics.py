"""The plan under the coupled rigid–flexible model: tip errors, tip deflection and joint torques."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from matplotlib.axes import Axes

from flexgps.plotting._common import _SIZES, _array, _get, _stacked_axes, _title

#: Default floor (m) of the log error axis: errors below it (zeros included) are drawn on it.
ERROR_FLOOR = 1e-9


def _field(sim, name: str) -> np.ndarray | None:
    if not hasattr(sim, name):
        raise TypeError(
            f"sim has no attribute {name!r}: expected a flexgps.physics.Simulation from "
            f"flexgps.simulate(plan), got {type(sim).__name__}"
        )
    value = getattr(sim, name)
    return None if value is None else np.asarray(value, dtype=float)


def _simulation(plan, sim, t: np.ndarray):
    """The checked (t, error, w_tip, torque) of ``sim``, or of ``flexgps.simulate(plan)``."""
    if sim is None:
        from flexgps.planning import simulate

        sim = simulate(plan)
    sim_t = _field(sim, "t")
    if sim_t is None or sim_t.ndim != 1 or sim_t.shape[0] < 2:
        shape = None if sim_t is None else sim_t.shape
        raise ValueError(f"sim.t must be 1-D with at least 2 instants, got shape {shape}")
    size = sim_t.shape[0]
    error = _field(sim, "error")
    if error is None:
        raise ValueError(
            "sim has no error: it was simulated without a path (flexgps.simulate(arm, ...)); "
            "pass flexgps.simulate(plan)"
        )
    w_tip, torque = _field(sim, "w_tip"), _field(sim, "torque")
    for name, value, shape in (
        ("error", error, (size,)),
        ("w_tip", w_tip, (size,)),
        ("torque", torque, (size, 2)),
    ):
        if value is None or value.shape != shape:
            got = None if value is None else value.shape
            raise ValueError(
                f"sim.{name} must have shape {shape} (one simulation of a two-joint plan), "
                f"got {got}"
            )
    tol = 1e-9 * max(1.0, abs(float(t[-1])))
    if sim_t[0] > t[0] + tol or sim_t[-1] < t[-1] - tol:
        raise ValueError(
            f"sim covers t ∈ [{sim_t[0]:g}, {sim_t[-1]:g}] s but the plan's samples span "
            f"[{t[0]:g}, {t[-1]:g}] s: sim is not this plan's simulation"
        )
    return sim, sim_t, error, w_tip, torque


def plot_dynamics(
    plan,
    sim=None,
    *,
    sampled_error=None,
    axes: Sequence[Axes] | None = None,
    floor: float = ERROR_FLOOR,
) -> tuple[Axes, Axes, Axes]:
    """The plan judged under the coupled model (DESIGN §9): three stacked panels against t.

    (a) The tip error on the simulation's fine grid under the planner's own deflection model
    (what the planner believes, between and at its samples) and under the coupled model (what
    the arm does), log y axis; the sample instants are marked on the first. (b) The tip
    deflection w(L2, t) under the coupled model, with the planner's w at its samples.
    (c) The joint torques τ1, τ2 of the inverse dynamics. A vertical line on each panel marks
    the end of the motion (t = plan.t[-1]); after it the joints are held (the settle time).

    Args:
      plan: a :class:`flexgps.planning.Plan` (t (n,) s, w_tip (n,) m, scenario).
      sim: :func:`flexgps.simulate` of ``plan`` (a :class:`~flexgps.physics.Simulation` with
        t (T,) s, error (T,) m, w_tip (T,) m, torque (T, 2) N·m); None simulates it here.
      sampled_error: (T,) m, the error under the planner's model on ``sim``'s grid; None
        computes :func:`flexgps.planning.sampled_model_error` of ``plan`` and ``sim``.
      axes: three Axes to draw on, top to bottom (a tuple, list or array); None makes a new
        figure with a shared t axis.
      floor: errors below ``floor`` (m, > 0), zeros included, are drawn at ``floor``.

    Returns:
      The three axes. Lines with gid ``"sampled_error"`` and ``"coupled_error"`` (y data =
      max(error, floor) on sim.t), ``"samples"`` (at plan.t, on the sampled curve), ``"w_tip"``
      (sim.w_tip), ``"planner_w_tip"`` (plan.w_tip at plan.t, when the plan has it),
      ``"torque1"`` and ``"torque2"`` (sim.torque[:, j]), and ``"settle"`` on each panel.
    """
    if (
        isinstance(floor, bool)
        or not isinstance(floor, (int, float))
        or not math.isfinite(floor)
        or floor <= 0
    ):
        raise ValueError(f"floor must be a positive finite number (m), got {floor!r}")
    t = _array(plan, "t", 1)
    if t.shape[0] < 2:
        raise ValueError(f"plan.t must have at least 2 samples, got {t.shape[0]}")
    planner_w = _get(plan, "w_tip", None)
    if planner_w is not None:
        planner_w = np.asarray(planner_w, dtype=float)
        if planner_w.shape != t.shape:
            raise ValueError(f"plan.w_tip must have shape {t.shape}, got {planner_w.shape}")
    sim, sim_t, coupled, w_tip, torque = _simulation(plan, sim, t)
    if sampled_error is None:
        from flexgps.planning import sampled_model_error

        sampled_error = sampled_model_error(plan, sim)
    sampled = np.asarray(sampled_error, dtype=float)
    if sampled.shape != sim_t.shape:
        raise ValueError(
            f"sampled_error must have shape {sim_t.shape} (one value per sim.t), "
            f"got {sampled.shape}"
        )
    ax_err, ax_w, ax_tau = _stacked_axes(axes, 3, _SIZES["dynamics"])
    floor = float(floor)

    t_end = float(t[-1])
    motion = sim_t <= t_end + 1e-9 * max(1.0, abs(t_end))
    sampled_max = float(np.nanmax(sampled[motion]))
    coupled_max = float(np.nanmax(coupled[motion]))
    ax_err.plot(
        sim_t,
        np.maximum(sampled, floor),
        "-",
        lw=1.0,
        color="tab:blue",
        gid="sampled_error",
        label=f"planner's own model ('{_deflection(plan)}'), max {sampled_max:.3g} m",
    )
    at_samples = np.maximum(np.interp(t, sim_t, sampled), floor)
    ax_err.plot(
        t, at_samples, "o", ms=3, color="tab:blue", gid="samples", label="at the plan's samples"
    )
    ax_err.plot(
        sim_t,
        np.maximum(coupled, floor),
        "-",
        lw=1.2,
        color="tab:red",
        gid="coupled_error",
        label=f"coupled model, max {coupled_max:.3g} m",
    )
    ax_err.set_yscale("log")
    ax_err.set_ylabel("tip error (m)")
    ax_err.grid(True, which="both", alpha=0.3)

    ax_w.plot(sim_t, w_tip, "-", lw=1.0, color="tab:red", gid="w_tip", label="coupled model")
    if planner_w is not None:
        ax_w.plot(
            t,
            planner_w,
            "o",
            ms=3,
            color="tab:blue",
            gid="planner_w_tip",
            label="planner's model, at its samples",
        )
    ax_w.set_ylabel("tip deflection w(L2, t) (m)")
    ax_w.grid(True, alpha=0.3)

    ax_tau.plot(sim_t, torque[:, 0], "-", lw=1.0, color="tab:green", gid="torque1", label="τ1")
    ax_tau.plot(sim_t, torque[:, 1], "-", lw=1.0, color="tab:purple", gid="torque2", label="τ2")
    ax_tau.set_ylabel("joint torque (N·m)")
    ax_tau.set_xlabel("t (s)")
    ax_tau.grid(True, alpha=0.3)

    for ax in (ax_err, ax_w, ax_tau):
        label = "end of motion (then the joints hold)" if ax is ax_err else None
        ax.axvline(t_end, color="0.3", ls=":", lw=1.0, gid="settle", label=label)
        ax.legend(loc="best", fontsize="small")
    settle = ~motion
    residual = f"; after it |w| ≤ {np.nanmax(np.abs(w_tip[settle])):.3g} m" if settle.any() else ""
    stats = f"motion: max error {coupled_max:.3g} m coupled, {sampled_max:.3g} m sampled{residual}"
    ax_err.set_title(f"{_title(plan)}\n{stats}".strip(), fontsize="medium")
    return ax_err, ax_w, ax_tau


def _deflection(plan) -> str:
    return str(getattr(getattr(plan, "scenario", None), "deflection", "") or "?")
