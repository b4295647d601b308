"""Figures like the paper's: arm configurations, joint angles, tracking error, convergence, Pareto.

One function per figure (paper Figs. 2–7 and 10–15; DESIGN §7), and :func:`plot_dynamics`, the
plan under the coupled rigid–flexible model (DESIGN §9) on three stacked axes. Each draws on
Matplotlib ``Axes`` (a new figure through :func:`matplotlib.pyplot.subplots` when ``ax`` is None)
and returns them, so figures compose and tests can inspect the artists. Every artist that carries
data has a ``gid`` (``"arm"``, ``"desired"``, ``"tip"``, ``"obstacle"``, ``"approximation"``,
``"margin"``, ``"theta1"``, ``"error"``, ``"ga_error"``, ``"coupled_error"``, ...) so it can be
found without relying on draw order.
:func:`save_plan_figures` writes one plan's PNGs on the Agg canvas, outside pyplot;
:func:`save_figure` writes any figure atomically.

:func:`animate` / :func:`save_animation` show the arm's motion under the coupled model (a plan,
or a ``flexgps run`` folder read without re-planning) as an inline animation, a GIF or an MP4;
:func:`explore` puts sliders around a re-planning :class:`Explorer` in Jupyter.

The plan argument is a :class:`flexgps.planning.Plan` (or anything with the same attributes).
Units: lengths m, angles rad (degrees where the axis says so), time s. Importing this package
imports Matplotlib; nothing else in flexgps does.
"""

from flexgps.plotting._animation import ArmAnimation, animate, save_animation
from flexgps.plotting._arm import plot_configuration
from flexgps.plotting._common import LOG_RATIO
from flexgps.plotting._compare import comparison_figure, plot_comparison
from flexgps.plotting._dynamics import ERROR_FLOOR, plot_dynamics
from flexgps.plotting._explorer import Explorer, ExplorerUpdate
from flexgps.plotting._motion import Motion, from_simulation
from flexgps.plotting._pareto import plot_pareto
from flexgps.plotting._save import FIGURES, save_figure, save_plan_figures
from flexgps.plotting._series import plot_convergence, plot_joint_angles, plot_tracking_error
from flexgps.plotting._widgets import explore

__all__ = [
    "ERROR_FLOOR",
    "FIGURES",
    "LOG_RATIO",
    "ArmAnimation",
    "Explorer",
    "ExplorerUpdate",
    "Motion",
    "from_simulation",
    "animate",
    "explore",
    "comparison_figure",
    "plot_comparison",
    "plot_configuration",
    "plot_convergence",
    "plot_dynamics",
    "plot_joint_angles",
    "plot_pareto",
    "plot_tracking_error",
    "save_animation",
    "save_figure",
    "save_plan_figures",
]
