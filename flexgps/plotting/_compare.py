"""The remedies compared under the coupled model: tip errors and tip deflection per method."""

from __future__ import annotations

import math
from collections.abc import Sequence

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from flexgps.plotting._common import _stacked_axes
from flexgps.plotting._dynamics import ERROR_FLOOR

#: Figure size (in) of :func:`comparison_figure`.
SIZE = (7.5, 7.0)

#: A fixed colour per method (others cycle through the default colours).
COLOURS = {
    "free": "tab:gray",
    "rigid": "tab:blue",
    "coupled": "tab:green",
    "rigid+zv": "tab:orange",
    "rigid+zvd": "tab:red",
}

_FIELDS = ("method", "t", "error", "geometric_error", "w_tip", "end_s", "delay_s")


def _rows(comparison) -> tuple:
    rows = getattr(comparison, "results", None)
    if rows is None or not isinstance(rows, Sequence) or not rows:
        raise TypeError(
            "comparison must be a flexgps.planning.comparison.Comparison with results, got "
            f"{type(comparison).__name__}"
        )
    for r in rows:
        missing = [f for f in _FIELDS if not hasattr(r, f)]
        if missing:
            raise TypeError(f"comparison result {r!r:.60} has no {', '.join(missing)}")
        size = np.shape(r.t)
        if len(size) != 1 or size[0] < 2:
            raise ValueError(f"{r.method}: t must be 1-D with at least 2 instants, got {size}")
        for name in ("error", "geometric_error", "w_tip"):
            if np.shape(getattr(r, name)) != size:
                raise ValueError(
                    f"{r.method}: {name} must have shape {size} (one per t), "
                    f"got {np.shape(getattr(r, name))}"
                )
    return tuple(rows)


def plot_comparison(
    comparison, *, axes: Sequence[Axes] | None = None, floor: float = ERROR_FLOOR
) -> tuple[Axes, Axes]:
    """Each method under the coupled model (:func:`flexgps.planning.comparison.compare`).

    (a) The timed tip error (solid: against the path at the same instants) and the geometric
    one (dashed: the distance to the path curve, timing ignored) over each method's own motion
    [t_0, end], log y. (b) The tip
    deflection |w(L2, t)|, log y: after each method's own end (dotted vertical line, t_{n−1} +
    the shaper's delay) it is the residual vibration, joints held.

    Args:
      comparison: a :class:`~flexgps.planning.comparison.Comparison` (its ``results``: per
        method t (T,) s, error and geometric_error (T,) m, w_tip (T,) m, end_s, delay_s).
      axes: two Axes to draw on, top to bottom; None makes a new figure with a shared t axis.
      floor: values below ``floor`` (m, > 0), zeros included, are drawn at ``floor``.

    Returns:
      The two axes. Lines with gid ``"error:<method>"`` and ``"geometric_error:<method>"``
      (y = max(value, floor) at the method's t <= end_s), ``"w_tip:<method>"`` (max(|w|, floor)
      on all of its t) and ``"end:<method>"`` (at end_s).
    """
    if (
        isinstance(floor, bool)
        or not isinstance(floor, (int, float))
        or not math.isfinite(floor)
        or floor <= 0
    ):
        raise ValueError(f"floor must be a positive finite number (m), got {floor!r}")
    rows = _rows(comparison)
    ax_err, ax_w = _stacked_axes(axes, 2, SIZE)
    cycle = iter(plt.rcParams["axes.prop_cycle"].by_key()["color"])
    for r in rows:
        colour = COLOURS.get(r.method) or next(cycle)
        t = np.asarray(r.t, dtype=float)
        m, end = r.method, float(r.end_s)
        motion = t <= end + 1e-9 * max(1.0, abs(end))
        worst = float(np.max(np.asarray(r.error, dtype=float)[motion]))
        lag = f", delay {r.delay_s:.3g} s" if r.delay_s else ""
        ax_err.plot(
            t[motion],
            np.maximum(np.asarray(r.error, dtype=float)[motion], floor),
            "-",
            lw=1.1,
            color=colour,
            gid=f"error:{m}",
            label=f"{m}: timed, max {worst:.3g} m{lag}",
        )
        ax_err.plot(
            t[motion],
            np.maximum(np.asarray(r.geometric_error, dtype=float)[motion], floor),
            "--",
            lw=0.9,
            color=colour,
            gid=f"geometric_error:{m}",
            label=f"{m}: geometric",
        )
        ax_w.plot(
            t,
            np.maximum(np.abs(np.asarray(r.w_tip, dtype=float)), floor),
            "-",
            lw=1.0,
            color=colour,
            gid=f"w_tip:{m}",
            label=m,
        )
        ax_w.axvline(r.end_s, color=colour, ls=":", lw=1.0, gid=f"end:{m}")
    ax_err.set_yscale("log")
    ax_err.set_ylabel("tip error (m)")
    ax_err.grid(True, which="both", alpha=0.3)
    ax_err.legend(loc="best", fontsize="x-small", ncol=2)
    ax_w.set_yscale("log")
    ax_w.set_ylabel("|w(L2, t)| (m); dotted: end of the motion")
    ax_w.set_xlabel("t (s)")
    ax_w.grid(True, which="both", alpha=0.3)
    ax_w.legend(loc="best", fontsize="x-small")
    name = str(getattr(getattr(comparison, "scenario", None), "name", "") or "")
    ax_err.set_title(f"{name}: under the coupled model".strip(": "), fontsize="medium")
    return ax_err, ax_w


def comparison_figure(comparison, *, floor: float = ERROR_FLOOR) -> Figure:
    """:func:`plot_comparison` on a new figure on the Agg canvas (outside pyplot), for saving
    with :func:`flexgps.plotting.save_figure` (``comparison.png``)."""
    fig = Figure(figsize=SIZE, layout="constrained")
    FigureCanvasAgg(fig)
    plot_comparison(comparison, axes=fig.subplots(2, 1, sharex=True), floor=floor)
    return fig
