"""The configuration figure: the (deflected) arm at several instants over path and obstacles."""

from __future__ import annotations

import math

import numpy as np
from matplotlib.axes import Axes

from flexgps.plotting._common import _SIZES, _array, _axes, _colormap, _get, _positive_int, _title
from flexgps.plotting._obstacles import _draw_obstacles


def _link2_shape(plan, x: np.ndarray, t: np.ndarray) -> np.ndarray:
    """w(x, t) of link 2 (m), shape ``(len(t), len(x))``, from the scenario's deflection model.

    ``"rigid"`` is w ≡ 0 by definition; ``"coupled"`` the coupled simulation's w = φ(x)·η(t);
    anything else is :mod:`flexgps.physics.deflection`.
    """
    s = plan.scenario
    if getattr(s, "deflection", "free") == "rigid":
        return np.zeros((t.size, x.size))
    if s.deflection == "coupled":  # the plan's own model: the coupled simulation's shape
        from flexgps.physics.beam import shapes_np
        from flexgps.planning import simulate

        sim = simulate(plan)
        k = np.clip(np.searchsorted(sim.t, np.asarray(t) - 1e-9), 0, sim.t.shape[0] - 1)
        return np.asarray(sim.eta)[k] @ shapes_np(s.arm.modal_basis(), np.asarray(x)).T
    from flexgps.physics import deflection

    defl = deflection.make_deflection(s.arm, s.deflection, s.w0, delta0=s.delta0, mode=s.mode)
    w = deflection.deflection_at(defl, np.asarray(x)[None, :], np.asarray(t)[:, None])
    return np.broadcast_to(np.asarray(w, dtype=float), (t.size, x.size))


def _arm_polylines(theta: np.ndarray, x: np.ndarray, w: np.ndarray, L1: float) -> np.ndarray:
    """Base, elbow and link-2 samples, ``(k, len(x) + 2, 2)`` m (by ``kinematics.arm_polyline``)."""
    from flexgps.physics import kinematics

    return np.asarray(kinematics.arm_polyline(theta, x, w, L1), dtype=float)


def _draw_contacts(ax: Axes, contacts) -> None:
    """One red cross per contact's deepest point (m); the same point once (tip and link 2)."""
    xy = np.unique(np.array([c.deepest_xy_m for c in contacts or ()], float).reshape(-1, 2), axis=0)
    if xy.shape[0]:
        deepest = max(contacts, key=lambda c: c.depth_m)
        ax.plot(
            xy[:, 0],
            xy[:, 1],
            "x",
            color="red",
            ms=9,
            mew=2.0,
            zorder=5,
            gid="contact",
            label=f"contact, deepest point (coupled; max {1e3 * deepest.depth_m:.3g} mm)",
        )


def plot_configuration(
    plan,
    ax: Axes | None = None,
    instants: int = 10,
    *,
    exaggeration: float = 1.0,
    samples: int = 41,
    cmap: str = "viridis",
) -> Axes:
    """The arm drawn at several instants over the path and obstacles (paper Figs. 2, 5, 10, 13).

    Link 1 is a straight segment base → elbow; link 2 is its deflected shape R(x, t) (paper
    eqs. 1–2) sampled at ``samples`` stations x ∈ [0, L2] with w(x, t) from the scenario's
    deflection model, multiplied by ``exaggeration`` (stated in the legend when ≠ 1). The arms
    are coloured by time (``cmap``, early → late). Also drawn: the desired path (dashed), the
    achieved tip path, start and goal markers, points moved by obstacle avoidance (hollow), and
    the obstacles: circles as disks; triangles and polygons as their exact shape plus, dashed,
    the circle the planner uses when a centroid/circumcircle approximation is active; a margin
    > 0 as a light, inflated shape; and every contact the coupled judge found on its fine grid
    (``plan.dynamics.clearance.contacts``) as a red cross at the deepest point of the part that
    entered the obstacle, none when the plan is clear. Equal aspect, axes in m, title = scenario
    name.

    Args:
      plan: a :class:`flexgps.planning.Plan` (t (n,), desired/tip (n, 2) m, theta (n, 2) rad,
        clearance.moved (n,) bool, scenario with arm, obstacles, deflection model and name).
      ax: axes to draw on; None makes a new figure.
      instants: number of arm drawings, 1 ≤ instants ≤ n, at path points evenly spread from
        the first to the last.
      exaggeration: factor (≥ 0) on w(x, t) for display.
      samples: stations along link 2 (≥ 2).
      cmap: Matplotlib colormap name for the arms.

    Returns:
      The axes. Artists: ``instants`` lines with gid ``"arm"``; lines ``"desired"``, ``"tip"``,
      ``"start"``, ``"goal"``, ``"base"`` (and ``"moved"`` if any point moved, ``"contact"``, one
      line of markers, if the arm enters an obstacle); patches
      ``"obstacle"`` (one per obstacle), ``"approximation"`` and ``"margin"``.

    A plan on a chain of links is drawn by
    :func:`flexgps.plotting.plot_chain_configuration` (the same arguments).

    Raises:
      ValueError/TypeError: bad ``instants``, ``exaggeration``, ``samples``, ``cmap`` or plan.
    """
    from flexgps.physics.chain import Chain

    if isinstance(getattr(getattr(plan, "scenario", None), "arm", None), Chain):
        from flexgps.plotting._chain import plot_chain_configuration

        return plot_chain_configuration(plan, ax, instants, exaggeration=exaggeration,
                                        samples=samples, cmap=cmap)
    t = _array(plan, "t", 1)
    theta = _array(plan, "theta", 2)
    desired = _array(plan, "desired", 2)
    tip = _array(plan, "tip", 2)
    n = t.shape[0]
    instants = _positive_int("instants", instants, 1, n)
    samples = _positive_int("samples", samples, 2)
    if (
        isinstance(exaggeration, bool)
        or not isinstance(exaggeration, (int, float, np.floating, np.integer))
        or not math.isfinite(exaggeration)
        or exaggeration < 0
    ):
        raise ValueError(f"exaggeration must be a finite number >= 0, got {exaggeration!r}")
    colormap = _colormap(cmap)
    scenario = _get(plan, "scenario")
    arm = scenario.arm
    L1, L2 = float(arm.L1), float(arm.L2)
    ax = _axes(ax, _SIZES["configuration"])

    # Obstacles first, so the arm and paths are drawn over them.
    _draw_obstacles(ax, getattr(scenario, "obstacles", ()))

    idx = np.round(np.linspace(0, n - 1, instants)).astype(int)
    x = np.linspace(0.0, L2, samples)
    w = float(exaggeration) * _link2_shape(plan, x, t[idx])
    arms = _arm_polylines(theta[idx], x, w, L1)
    label = f"arm, t = {t[idx[0]]:.3g} → {t[idx[-1]]:.3g} s, dark → light"
    if exaggeration != 1:
        label += f"; deflection ×{exaggeration:g}"
    colors = colormap(np.linspace(0.15, 0.9, instants))
    for j, pts in enumerate(arms):
        ax.plot(
            pts[:, 0],
            pts[:, 1],
            "-",
            color=colors[j],
            lw=1.6,
            alpha=0.9,
            marker="o",
            markevery=[1],
            ms=3,
            gid="arm",
            label=label if j == 0 else None,
        )
    ax.plot([0.0], [0.0], "ks", ms=7, gid="base", label="base")

    ax.plot(
        desired[:, 0], desired[:, 1], "--", color="k", lw=1.2, gid="desired", label="desired path"
    )
    ax.plot(
        tip[:, 0],
        tip[:, 1],
        "-",
        color="tab:red",
        lw=1.2,
        alpha=0.8,
        gid="tip",
        label="achieved tip",
    )
    moved = np.asarray(_get(plan, "clearance.moved", np.zeros(n, bool)), dtype=bool)
    if moved.shape == (n,) and moved.any():
        ax.plot(
            desired[moved, 0],
            desired[moved, 1],
            "o",
            mfc="none",
            mec="tab:purple",
            ms=5,
            gid="moved",
            label="moved by avoidance",
        )
    _draw_contacts(ax, _get(plan, "dynamics.clearance.contacts", ()))
    ax.plot(
        desired[:1, 0], desired[:1, 1], "o", color="tab:green", ms=8, gid="start", label="start"
    )
    ax.plot(
        desired[-1:, 0], desired[-1:, 1], "*", color="tab:orange", ms=12, gid="goal", label="goal"
    )

    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(_title(plan))
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize="small")
    return ax
