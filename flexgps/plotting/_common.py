"""Shared helpers of the figures: reading a plan, validating arguments, axes and log scales."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import matplotlib
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes

#: Default figure size (in) per figure of :func:`~flexgps.plotting.save_plan_figures`.
_SIZES = {
    "configuration": (6.4, 6.4),
    "joint_angles": (7.0, 4.2),
    "tracking_error": (7.0, 4.2),
    "convergence": (7.0, 4.2),
    "dynamics": (7.0, 8.4),
}

#: A y axis goes logarithmic (``log=None``) when its positive values span at least this ratio.
LOG_RATIO = 100.0

_MISSING = object()


def _get(plan, name: str, default: Any = _MISSING) -> Any:
    """``plan.<name>``, ``name`` dotted for a stage record (``"ga.history_best"``).

    A missing attribute (or a None record on the way) returns ``default`` when one is given and
    raises TypeError otherwise.
    """
    value = plan
    for part in name.split("."):
        if not hasattr(value, part):
            if default is not _MISSING:
                return default
            raise TypeError(
                f"plan has no attribute {name!r}: expected a flexgps.planning.Plan, "
                f"got {type(plan).__name__}"
            )
        value = getattr(value, part)
    return value


def _array(plan, name: str, ndim: int) -> np.ndarray:
    a = np.asarray(_get(plan, name), dtype=float)
    if a.ndim != ndim:
        raise ValueError(f"plan.{name} must be {ndim}-D, got shape {a.shape}")
    return a


def _positive_int(name: str, value, low: int = 1, high: int | None = None) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise TypeError(f"{name} must be an integer, got {value!r}")
    if value < low or (high is not None and value > high):
        bound = f"in [{low}, {high}]" if high is not None else f">= {low}"
        raise ValueError(f"{name} must be an integer {bound}, got {value!r}")
    return int(value)


def _colormap(cmap: str):
    try:
        return matplotlib.colormaps[cmap]
    except KeyError:
        raise ValueError(f"cmap must be a Matplotlib colormap name, got {cmap!r}") from None


def _axes(ax: Axes | None, size: tuple[float, float]) -> Axes:
    if ax is None:
        _, ax = plt.subplots(figsize=size, layout="constrained")
    elif not isinstance(ax, Axes):
        raise TypeError(f"ax must be a matplotlib Axes or None, got {type(ax).__name__}")
    return ax


def _stacked_axes(axes, count: int, size: tuple[float, float]) -> tuple[Axes, ...]:
    """``count`` axes stacked on a shared time axis: new ones when ``axes`` is None, else the
    given ones checked (a sequence or array of exactly ``count`` Matplotlib Axes)."""
    if axes is None:
        _, made = plt.subplots(count, 1, sharex=True, figsize=size, layout="constrained")
        return tuple(made)
    if isinstance(axes, np.ndarray):
        axes = list(axes.ravel())
    if (
        isinstance(axes, (str, bytes))
        or not isinstance(axes, Sequence)
        or len(axes) != count
        or not all(isinstance(a, Axes) for a in axes)
    ):
        words = {2: "two", 3: "three"}.get(count, str(count))
        raise TypeError(f"axes must be {words} matplotlib Axes or None, got {axes!r}")
    return tuple(axes)


def _use_log(values: Sequence[np.ndarray], log: bool | None) -> bool:
    if log is not None:
        if not isinstance(log, bool):
            raise TypeError(f"log must be True, False or None (automatic), got {log!r}")
        return log
    v = np.concatenate([np.ravel(a) for a in values]) if values else np.zeros(0)
    pos = v[np.isfinite(v) & (v > 0)]
    return pos.size > 0 and float(pos.max()) >= LOG_RATIO * float(pos.min())


def _title(plan) -> str:
    scenario = getattr(plan, "scenario", None)
    return str(getattr(scenario, "name", "") or "")
