"""Writing figures: atomic saves, and the PNGs of one plan drawn outside pyplot."""

from __future__ import annotations

import os
from pathlib import Path

from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from flexgps.plotting._arm import plot_configuration
from flexgps.plotting._chain import (
    is_chain_plan,
    plot_chain_configuration,
    plot_chain_dynamics,
    plot_chain_joint_angles,
)
from flexgps.plotting._common import _SIZES
from flexgps.plotting._dynamics import plot_dynamics
from flexgps.plotting._series import plot_convergence, plot_joint_angles, plot_tracking_error

#: The figures written by :func:`save_plan_figures`, in order (file name = name + ".png").
FIGURES = ("configuration", "joint_angles", "tracking_error", "convergence", "dynamics")


def _atomic_binary(path: Path):
    """A binary file handle that replaces ``path`` only when closed without error."""
    from flexgps import io

    return io.atomic_open(path, "wb")


def save_figure(fig: Figure, path: str | os.PathLike, *, dpi: float = 120) -> Path:
    """Save ``fig`` to ``path`` atomically; the format comes from the suffix (``.png``, ...).

    The image is written to a temporary file in the same directory and moved over ``path``
    with :func:`os.replace`: a reader never sees a half-written file, and a failure leaves
    ``path`` as it was (no partial file, no temporary left behind). Parent directories are
    created. The figure is not closed.

    Returns:
      ``path`` as a :class:`pathlib.Path`.

    Raises:
      ValueError: unsupported suffix or bad ``dpi``; anything ``savefig`` raises, after cleanup.
    """
    if not isinstance(fig, Figure):
        raise TypeError(f"fig must be a matplotlib Figure, got {type(fig).__name__}")
    path = Path(path)
    fmt = path.suffix[1:].lower()
    supported = fig.canvas.get_supported_filetypes()
    if fmt not in supported:
        raise ValueError(
            f"cannot save a figure as {path.name!r}: the suffix must be one of "
            f"{', '.join('.' + s for s in sorted(supported))}"
        )
    if isinstance(dpi, bool) or not isinstance(dpi, (int, float)) or not 0 < dpi < 10_000:
        raise ValueError(f"dpi must be a positive number, got {dpi!r}")
    with _atomic_binary(path) as fh:
        fig.savefig(fh, format=fmt, dpi=dpi)
    return path


def _new_figure(size: tuple[float, float], rows: int = 1) -> tuple[Figure, Axes]:
    """A figure on the Agg canvas, with one Axes or (``rows`` > 1) an array of stacked Axes."""
    fig = Figure(figsize=size, layout="constrained")
    FigureCanvasAgg(fig)
    return fig, fig.add_subplot() if rows == 1 else fig.subplots(rows, 1, sharex=True)


def save_plan_figures(
    plan,
    out_dir: str | os.PathLike,
    *,
    dpi: float = 120,
    instants: int = 10,
    exaggeration: float = 1.0,
    simulation=None,
) -> dict[str, Path]:
    """Write the PNGs of one plan into ``out_dir`` (created if needed), each atomically.

    Files: ``configuration.png`` (:func:`plot_configuration`), ``joint_angles.png``,
    ``tracking_error.png``, ``convergence.png`` and ``dynamics.png`` (:func:`plot_dynamics`,
    three stacked panels). Figures are drawn on the Agg canvas, outside pyplot, and released
    when done. All are drawn before any file is written, so a bad argument writes nothing.

    Args:
      plan: a :class:`flexgps.planning.Plan`.
      out_dir: output directory.
      dpi: resolution of the PNGs.
      instants, exaggeration: passed to :func:`plot_configuration`.
      simulation: ``flexgps.simulate(plan)`` when already computed (the CLI writes it to
        ``dynamics.csv`` too); None simulates the plan here.

    Returns:
      ``{"configuration": Path, "joint_angles": Path, "tracking_error": Path,
      "convergence": Path, "dynamics": Path}``; for a chain of links
      (:class:`~flexgps.planning.chain_plan.ChainPlan`) the same five, drawn by
      :func:`~flexgps.plotting._chain.plot_chain_configuration`,
      :func:`~flexgps.plotting._chain.plot_chain_joint_angles` and
      :func:`~flexgps.plotting._chain.plot_chain_dynamics`.
    """
    out = Path(out_dir)
    if is_chain_plan(plan):  # a chain of links: every link drawn, its own judge's simulation
        drawers = {
            "configuration": lambda ax: plot_chain_configuration(
                plan, ax, instants, exaggeration=exaggeration
            ),
            "joint_angles": lambda ax: plot_chain_joint_angles(plan, ax),
            "tracking_error": lambda ax: plot_tracking_error(plan, ax),
            "convergence": lambda ax: plot_convergence(plan, ax),
            "dynamics": lambda axes: plot_chain_dynamics(plan, axes),
        }
        return _write(drawers, out, dpi)
    drawers = {
        "configuration": lambda ax: plot_configuration(
            plan, ax, instants, exaggeration=exaggeration
        ),
        "joint_angles": lambda ax: plot_joint_angles(plan, ax),
        "tracking_error": lambda ax: plot_tracking_error(plan, ax),
        "convergence": lambda ax: plot_convergence(plan, ax),
        "dynamics": lambda axes: plot_dynamics(plan, simulation, axes=axes),
    }
    return _write(drawers, out, dpi)


def _write(drawers: dict, out: Path, dpi: float) -> dict[str, Path]:
    # Draw everything first, so bad arguments fail before any file is written (the dynamics
    # figure, which may simulate, last).
    figures = {}
    for name in (f for f in FIGURES if f in drawers):
        fig, ax = _new_figure(_SIZES[name], rows=3 if name == "dynamics" else 1)
        drawers[name](ax)
        figures[name] = fig
    out.mkdir(parents=True, exist_ok=True)
    paths = {}
    for name, fig in figures.items():
        paths[name] = save_figure(fig, out / f"{name}.png", dpi=dpi)
        fig.clear()
    return paths
