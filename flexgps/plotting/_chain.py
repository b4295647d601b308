"""Figures of a plan on a chain of links: every link drawn (flexible ones bent), all joints."""

from __future__ import annotations

import math

import numpy as np
from matplotlib.axes import Axes

from flexgps.plotting._common import (
    _SIZES,
    _array,
    _axes,
    _colormap,
    _positive_int,
    _stacked_axes,
    _title,
)
from flexgps.plotting._obstacles import _draw_obstacles

_MARKERS = ("o", "s", "^", "v", "D", "P", "X", "*")


def is_chain_plan(plan) -> bool:
    """Whether ``plan`` is a :class:`flexgps.planning.chain_plan.ChainPlan` (n joints)."""
    from flexgps.physics.chain import Chain

    return isinstance(getattr(getattr(plan, "scenario", None), "arm", None), Chain)


def chain_polylines(plan, index: np.ndarray, samples: int, exaggeration: float) -> np.ndarray:
    """Every link's deflected curve at path points ``index``: ``(k, n, samples, 2)`` m.

    Stations x ∈ [0, L_j] per link; w_j(x, t_k) from the plan's sampling model (the free
    vibration or rigid), times ``exaggeration``; the chain closes at each link's deflected end
    turned by its end slope (:func:`flexgps.physics.chain_kinematics.body_points`).
    """
    import jax

    from flexgps.physics import chain_deflection
    from flexgps.physics import chain_kinematics as ck
    from flexgps.planning.scenarios import sampling_model

    s = plan.scenario
    lengths = s.arm.lengths
    stations = np.linspace(0.0, 1.0, samples)[None, :] * lengths[:, None]
    model = chain_deflection.make_chain_deflection(
        s.arm, sampling_model(s.deflection), s.w0, delta0=s.delta0, mode=s.mode
    )
    t = np.asarray(plan.t, float)[index]
    with jax.enable_x64(True):
        w = exaggeration * np.asarray(chain_deflection.body_deflection(model, stations, t))
        slope = exaggeration * np.asarray(plan.end_slope, float)[index]
        pts = ck.body_points(np.asarray(plan.theta, float)[index], lengths, stations, w, slope)
    return np.asarray(pts, float)


def plot_chain_configuration(
    plan,
    ax: Axes | None = None,
    instants: int = 10,
    *,
    exaggeration: float = 1.0,
    samples: int = 41,
    cmap: str = "viridis",
) -> Axes:
    """A chain of links drawn at several instants over the path and obstacles.

    Each drawing is the whole chain from the base: rigid links straight, flexible links their
    deflected curves (``samples`` stations each, w × ``exaggeration``), joints as dots; coloured
    by time (``cmap``, dark → light). Also drawn: the desired path (dashed), the achieved tip,
    start and goal, the obstacles, and the minimum-displacement oracle's arm at the last instant
    (grey, dotted) for comparison, and every contact the coupled judge found on its fine grid
    as a red cross at the deepest point of the part that entered the obstacle (none when clear).

    Args:
      plan: a :class:`flexgps.planning.chain_plan.ChainPlan` (t (N,), theta (N, n) rad, desired
        and tip (N, 2) m, end_slope (N, n), scenario on a Chain).
      ax: axes to draw on; None makes a new figure.
      instants: arm drawings, 1 ≤ instants ≤ N, at path points evenly spread.
      exaggeration: factor (≥ 0) on the deflections for display.
      samples: stations per link (≥ 2).
      cmap: Matplotlib colormap name.

    Returns:
      The axes; lines with gid ``"arm"`` (one per instant), ``"joints"``, ``"desired"``,
      ``"tip"``, ``"start"``, ``"goal"``, ``"oracle"`` (and ``"contact"`` if the arm enters an
      obstacle).
    """
    t = _array(plan, "t", 1)
    desired, tip = _array(plan, "desired", 2), _array(plan, "tip", 2)
    n = t.shape[0]
    instants = _positive_int("instants", instants, 1, n)
    samples = _positive_int("samples", samples, 2)
    if (isinstance(exaggeration, bool) or not isinstance(exaggeration, (int, float))
            or not math.isfinite(exaggeration) or exaggeration < 0):
        raise ValueError(f"exaggeration must be a finite number >= 0, got {exaggeration!r}")
    colormap = _colormap(cmap)
    ax = _axes(ax, _SIZES["configuration"])
    _draw_obstacles(ax, getattr(plan.scenario, "obstacles", ()))
    idx = np.round(np.linspace(0, n - 1, instants)).astype(int)
    arms = chain_polylines(plan, idx, samples, float(exaggeration))  # (k, links, S, 2)
    colors = colormap(np.linspace(0.15, 0.9, instants))
    label = f"arm ({arms.shape[1]} links), t = {t[idx[0]]:.3g} → {t[idx[-1]]:.3g} s, dark → light"
    if exaggeration != 1:
        label += f"; deflection ×{exaggeration:g}"
    for j, links in enumerate(arms):
        pts = np.concatenate([np.zeros((1, 2)), links.reshape(-1, 2)], axis=0)
        ax.plot(pts[:, 0], pts[:, 1], "-", color=colors[j], lw=1.6, gid="arm",
                label=label if j == 0 else None)
    joints = arms[:, :-1, -1, :].reshape(-1, 2)
    ax.plot(joints[:, 0], joints[:, 1], "o", ms=3, color="0.25", gid="joints", label="joints")
    oracle = np.asarray(plan.oracle.theta, float)
    from flexgps.physics import chain_kinematics as ck

    last = np.asarray(ck.joint_positions(oracle[-1], plan.scenario.arm.lengths,
                                         plan.end_w[-1], plan.end_slope[-1]))
    ax.plot(last[:, 0], last[:, 1], ":", color="0.5", lw=1.2, gid="oracle",
            label="minimum-displacement oracle, last instant (straight chords)")
    ax.plot(desired[:, 0], desired[:, 1], "--", color="k", lw=1.0, gid="desired", label="desired")
    ax.plot(tip[:, 0], tip[:, 1], ".", color="tab:red", ms=3, gid="tip", label="tip")
    ax.plot(*desired[0], "g^", ms=8, gid="start", label="start")
    ax.plot(*desired[-1], "rv", ms=8, gid="goal", label="goal")
    ax.plot(0.0, 0.0, "ks", ms=7, gid="base")
    from flexgps.plotting._arm import _draw_contacts

    dynamics = getattr(plan, "dynamics", None)
    _draw_contacts(ax, getattr(getattr(dynamics, "clearance", None), "contacts", ()))
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(_title(plan))
    ax.legend(loc="best", fontsize="small")
    return ax


def plot_chain_joint_angles(plan, ax: Axes | None = None, degrees: bool = True) -> Axes:
    """θ1 … θn against time (deg by default), with the oracle chain's dotted beside each.

    Returns the axes; lines with gid ``"theta1"`` … ``"thetaN"`` and ``"oracle1"`` … .
    """
    t = _array(plan, "t", 1)
    theta = _array(plan, "theta", 2)
    conv = np.degrees if degrees else (lambda a: a)
    ax = _axes(ax, _SIZES["joint_angles"])
    oracle = np.asarray(plan.oracle.theta, float)
    for j in range(theta.shape[1]):
        color = f"C{j % 10}"
        ax.plot(t, conv(theta[:, j]), "-", marker=_MARKERS[j % len(_MARKERS)], ms=3, color=color,
                gid=f"theta{j + 1}", label=f"θ{j + 1}")
        ax.plot(t, conv(oracle[:, j]), ":", color=color, gid=f"oracle{j + 1}",
                label="oracle" if j == 0 else None)
    ax.set_xlabel("t (s)")
    ax.set_ylabel("joint angle (deg)" if degrees else "joint angle (rad)")
    ax.set_title(_title(plan))
    ax.legend(loc="best", fontsize="small")
    return ax


def plot_chain_dynamics(plan, axes=None, *, floor: float = 1e-9) -> tuple[Axes, ...]:
    """A chain plan under the coupled model (its judge's fine grid), on three stacked axes.

    1. the tip's distance to the path (log, m), coupled (solid) and at the samples under the
       planner's model (dots), the settle time shaded;
    2. every flexible link's end deflection w_j(L_j, t) (m), coupled;
    3. the joint angles θ_j(t) of the time law (deg).

    Args:
      plan: a :class:`flexgps.planning.chain_plan.ChainPlan` (with its ``simulation``).
      axes: three axes to draw on; None makes a new figure.
      floor: errors below it (m) are drawn on it.

    Returns:
      The axes; lines with gid ``"coupled_error"``, ``"error"``, ``"w{j}"`` (1-based links),
      ``"theta{j}"``.
    """
    if getattr(plan, "simulation", None) is None:
        raise ValueError("plan has no simulation: plot_chain_dynamics needs a ChainPlan judged "
                         "under the coupled model (flexgps.plan of a chain scenario)")
    sim, desired = plan.simulation
    ax1, ax2, ax3 = _stacked_axes(axes, 3, _SIZES["dynamics"])
    err = np.maximum(np.linalg.norm(np.asarray(sim.tip) - desired, axis=-1), floor)
    stop = float(plan.t[-1])
    for ax in (ax1, ax2, ax3):
        if sim.t[-1] > stop:
            ax.axvspan(stop, float(sim.t[-1]), color="0.92", zorder=0)
    ax1.semilogy(sim.t, err, "-", color="tab:red", lw=1.0, gid="coupled_error",
                 label="coupled model")
    ax1.semilogy(plan.t, np.maximum(plan.error, floor), ".", color="k", ms=4, gid="error",
                 label="samples, planner's model")
    ax1.set_ylabel("tip error (m)")
    ax1.legend(loc="best", fontsize="small")
    for j in plan.scenario.arm.flexible:
        ax2.plot(sim.t, sim.end_w[:, j], "-", lw=1.0, color=f"C{j % 10}", gid=f"w{j + 1}",
                 label=f"link {j + 1}")
    ax2.set_ylabel("end deflection (m)")
    if plan.scenario.arm.flexible:
        ax2.legend(loc="best", fontsize="small")
    for j in range(plan.links):
        ax3.plot(sim.t, np.degrees(sim.theta[:, j]), "-", color=f"C{j % 10}",
                 gid=f"theta{j + 1}", label=f"θ{j + 1}")
    ax3.set_ylabel("joint angle (deg)")
    ax3.set_xlabel("t (s)  (shaded: settle, joints held)")
    ax3.legend(loc="best", fontsize="small")
    ax1.set_title(_title(plan) + ": under the coupled model")
    return ax1, ax2, ax3
