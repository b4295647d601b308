"""A live explorer for Jupyter: sliders for the arm, the weight, the duration and an obstacle.

:func:`explore` shows sliders for C1, EI, ρ, the payload, the duration and one circular
obstacle's position and radius (with a switch); each change re-plans with the compiled planner
and redraws the configuration, the joint angles and the tip errors (at and between the samples,
and under the coupled model). The work is :meth:`Explorer.update`, a plain method that needs no
browser: it builds the scenario of the values, calls :func:`flexgps.plan` and
:func:`flexgps.simulate`, and redraws :attr:`Explorer.figure`.

No recompilation. The planner's program depends only on shapes and the static options, which no
slider changes. The coupled simulator (DESIGN §9) compiles once per number of RK4 steps, and EI,
ρ, the payload and the duration change the step the highest mode needs; so the explorer fixes the
step count itself: with K steps per sample interval, dt = duration / ((n − 1) K), and the settle
time scales with the duration (settle · duration / the scenario's duration). K is the scenario's
own (``grid="base"``: the first values reproduce ``flexgps.plan(scenario)`` exactly) and doubles,
compiling once, the first time a stiffer arm or a longer duration needs a finer step;
``grid="stiffest"`` starts at the K of the stiffest corner of the slider ranges at the longest
duration, so nothing ever compiles again, and every update pays for that grid.

The sliders (:mod:`._widgets`) need ipywidgets (``pip install 'flexgps[explore]'``).
"""

from __future__ import annotations

import itertools
import math
import time
import warnings
from typing import Any, NamedTuple

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from flexgps import _checks as checks
from flexgps.plotting._arm import plot_configuration
from flexgps.plotting._dynamics import ERROR_FLOOR
from flexgps.plotting._series import plot_joint_angles

#: Grid policies of the coupled simulator (see the module docstring).
GRIDS = ("base", "stiffest")


class Slider(NamedTuple):
    """One numeric control: ``name`` (the :meth:`Explorer.update` keyword), label, range, value."""

    name: str
    label: str
    low: float
    high: float
    value: float
    step: float


class ExplorerUpdate(NamedTuple):
    """What one :meth:`Explorer.update` computed.

    Attributes:
      values: every control's value (C1, EI N·m², ρ kg/m, payload kg, duration s, obstacle on/off,
        its centre m and radius m).
      scenario: the scenario planned (with the explorer's simulation grid).
      plan: ``flexgps.plan(scenario, seed=seed)``.
      simulation: ``flexgps.simulate(plan)``, the coupled model on the fine grid (T instants).
      sampled_error: (T,) m, the tip error under the planner's own model on that grid.
      seconds: wall time of ``plan``, ``simulate`` (with the sampled error), ``draw``, ``total``.
    """

    values: dict[str, Any]
    scenario: Any
    plan: Any
    simulation: Any
    sampled_error: np.ndarray
    seconds: dict[str, float]


def _range(ranges: dict, name: str, default: tuple[float, float], value: float):
    low, high = ranges.pop(name, default)
    low = checks.real(low, f"ranges[{name!r}] low")
    high = checks.real(high, f"ranges[{name!r}] high")
    if not low < high or not low <= value <= high:
        raise ValueError(
            f"ranges[{name!r}] must be (low, high) with low < high around the scenario's "
            f"{value:g}, got ({low:g}, {high:g})"
        )
    return low, high


class Explorer:
    """Re-plans a scenario for changed values of a few controls (see the module docstring).

    Args:
      scenario: a :class:`flexgps.Scenario`, a built-in name or a TOML path.
      seed: the PRNG seed of every plan.
      ranges: ``{name: (low, high)}`` replacing a control's default range (names as in
        :attr:`sliders`).
      grid: ``"base"`` or ``"stiffest"``, the simulation grid policy (module docstring).
      **overrides: applied to the scenario first (``generations=50``, ...; see
        :func:`flexgps.planning.apply_overrides`).

    Attributes:
      base: the scenario the controls start from; sliders: the numeric controls by name;
      values: the current values; figure: the figure every update redraws (Agg canvas).
    """

    def __init__(self, scenario, *, seed: int = 0, ranges=None, grid: str = "base", **overrides):
        from flexgps import planning
        from flexgps.geometry.obstacles import Circle

        if not isinstance(scenario, planning.Scenario):
            scenario = planning.load_scenario(scenario)
        self.base = planning.apply_overrides(scenario, **overrides) if overrides else scenario
        self.seed = checks.integer(seed, "seed", minimum=0, maximum=2**32 - 1)
        self.grid = checks.choice(grid, "grid", GRIDS)
        s, arm = self.base, self.base.arm
        path, _ = planning.build_path(s)
        self._circle = next((i for i, o in enumerate(s.obstacles) if isinstance(o, Circle)), None)
        if self._circle is None:
            centre, radius, on = path.xy[path.xy.shape[0] // 2], 0.05, False
        else:
            o = s.obstacles[self._circle]
            centre, radius, on = np.asarray(o.center, float), float(o.radius), True
        lo = np.minimum(path.xy.min(axis=0), centre - radius) - 0.2
        hi = np.maximum(path.xy.max(axis=0), centre + radius) + 0.2
        d0, p0 = float(s.path.duration), float(arm.payload_mass)
        spec = [
            ("c1", "C1", (0.0, 1.0), s.c1),
            ("EI", "EI (N·m²)", (0.5 * arm.EI, 2.0 * arm.EI), arm.EI),
            ("rho", "ρ (kg/m)", (0.5 * arm.rho, 2.0 * arm.rho), arm.rho),
            ("payload", "payload (kg)", (0.0, max(0.2, 2.0 * p0)), p0),
            ("duration", "duration (s)", (0.5 * d0, 2.0 * d0), d0),
            ("obstacle_x", "obstacle x (m)", (lo[0], hi[0]), centre[0]),
            ("obstacle_y", "obstacle y (m)", (lo[1], hi[1]), centre[1]),
            ("obstacle_radius", "obstacle radius (m)", (0.01, max(0.2, 2 * radius)), radius),
        ]
        ranges = dict(ranges or {})
        self.sliders = {}
        for name, label, default, value in spec:
            low, high = _range(ranges, name, default, float(value))
            step = 0.05 if name == "c1" else float(f"{(high - low) / 50:.2g}")
            self.sliders[name] = Slider(name, label, low, high, float(value), step)
        if ranges:
            raise TypeError(f"ranges has unknown controls {sorted(ranges)}; known: {self.names}")
        self.values: dict[str, Any] = {n: c.value for n, c in self.sliders.items()}
        self.values["obstacle"] = on
        self._intervals = s.path.points - 1
        self._k0 = self._needed(arm, d0)
        if self.grid == "stiffest":
            corners = itertools.product(*(self.sliders[n][2:4] for n in ("EI", "rho", "payload")))
            arms = [arm.replace(EI=e, rho=r, payload_mass=p) for e, r, p in corners]
            self._k0 = max(self._needed(a, self.sliders["duration"].high) for a in arms)
        self.figure = Figure(figsize=(12.0, 6.0), layout="constrained")
        FigureCanvasAgg(self.figure)
        self.last: ExplorerUpdate | None = None

    @property
    def names(self) -> list[str]:
        """The keywords :meth:`update` takes."""
        return [*self.sliders, "obstacle"]

    def _needed(self, arm, duration: float) -> int:
        """RK4 steps per sample interval that resolve ``arm``'s highest mode (DESIGN §9)."""
        from flexgps.physics.dynamics import step_size

        dt = self.base.dynamics.dt or step_size(arm)
        return max(1, math.ceil(duration / self._intervals / dt * (1 - 1e-12)))

    def steps(self, arm, duration: float) -> tuple[int, int]:
        """(K, S): RK4 steps per sample interval and in the settle phase, for these values."""
        k = self._k0
        while k < self._needed(arm, duration):
            k *= 2
        d0 = float(self.base.path.duration)
        # As flexgps.physics.dynamics.simulate rounds the settle up to whole steps.
        return k, math.ceil(self.base.dynamics.settle * self._intervals * k / d0 * (1 - 1e-12))

    def _checked(self, values: dict) -> dict[str, Any]:
        unknown = sorted(set(values) - set(self.names))
        if unknown:
            raise TypeError(f"unknown explorer control(s) {unknown}; known: {self.names}")
        out = {**self.values}
        for name, value in values.items():
            if name == "obstacle":
                out[name] = checks.boolean(value, "obstacle")
                continue
            c = self.sliders[name]
            v = checks.real(value, name)
            if not c.low - 1e-12 * abs(c.high - c.low) <= v <= c.high + 1e-12 * abs(c.high - c.low):
                raise ValueError(
                    f"{name} = {v:g} is outside the explorer's range [{c.low:g}, {c.high:g}] "
                    f"(explore(..., ranges={{{name!r}: (low, high)}}) changes it)"
                )
            out[name] = v
        return out

    def scenario_for(self, **values) -> Any:
        """The scenario of the current values changed by ``values`` (nothing is planned)."""
        from flexgps import planning
        from flexgps.geometry.obstacles import Circle

        v = self._checked(values)
        s = self.base
        arm = s.arm.replace(EI=v["EI"], rho=v["rho"], payload_mass=v["payload"])
        shapes = list(s.obstacles)
        if self._circle is not None:
            margin = shapes[self._circle].margin
            del shapes[self._circle]
        else:
            margin = 0.0
        if v["obstacle"]:
            circle = Circle((v["obstacle_x"], v["obstacle_y"]), v["obstacle_radius"], margin)
            shapes.insert(len(shapes) if self._circle is None else self._circle, circle)
        k, settle_steps = self.steps(arm, v["duration"])
        dt = v["duration"] / (self._intervals * k)
        dynamics = planning.DynamicsOptions(
            settle=settle_steps * dt,
            dt=dt,
            jumps=s.dynamics.jumps,
            error_tolerance=s.dynamics.error_tolerance,
        )
        return planning.apply_overrides(
            s, c1=v["c1"], arm=arm, duration=v["duration"], obstacles=tuple(shapes),
            dynamics=dynamics,
        )  # fmt: skip

    def update(self, **values) -> ExplorerUpdate:
        """Re-plan with ``values`` changed (the others as they were) and redraw :attr:`figure`.

        Args:
          **values: any of :attr:`names`: ``c1``, ``EI`` (N·m²), ``rho`` (kg/m), ``payload``
            (kg), ``duration`` (s), ``obstacle`` (bool), ``obstacle_x``, ``obstacle_y``,
            ``obstacle_radius`` (m), each within its slider's range.

        Returns:
          :class:`ExplorerUpdate`. Warnings about the plan are in ``plan.warnings`` (not issued).

        Raises:
          TypeError/ValueError: an unknown control or a value out of range; ScenarioError or
          ValueError from planning (an unreachable point, obstacles that cannot be cleared).
          The values stay as they were.
        """
        from flexgps import planning
        from flexgps.geometry.obstacles import EndpointInsideWarning

        t0 = time.perf_counter()
        checked = self._checked(values)
        scenario = self.scenario_for(**checked)
        with warnings.catch_warnings():  # in plan.warnings, shown in the status line
            warnings.simplefilter("ignore", planning.PlanWarning)
            warnings.simplefilter("ignore", EndpointInsideWarning)
            plan = planning.plan(scenario, seed=self.seed)
        t1 = time.perf_counter()
        sim = planning.simulate(plan)
        sampled = planning.sampled_model_error(plan, sim)
        t2 = time.perf_counter()
        self._draw(plan, sim, sampled, checked)
        t3 = time.perf_counter()
        seconds = {"plan": t1 - t0, "simulate": t2 - t1, "draw": t3 - t2, "total": t3 - t0}
        self.values = checked
        self.last = ExplorerUpdate(checked, scenario, plan, sim, sampled, seconds)
        return self.last

    def _draw(self, plan, sim, sampled, v) -> None:
        fig = self.figure
        fig.clear()
        obstacle = (
            f", obstacle r = {v['obstacle_radius']:.3g} m at "
            f"({v['obstacle_x']:.3g}, {v['obstacle_y']:.3g}) m"
            if v["obstacle"]
            else ""
        )
        fig.suptitle(
            f"C1 = {v['c1']:.3g}, EI = {v['EI']:.3g} N·m², ρ = {v['rho']:.3g} kg/m, payload "
            f"{v['payload']:.3g} kg, duration {v['duration']:.3g} s{obstacle}",
            fontsize="medium",
        )
        grid = fig.add_gridspec(2, 2, width_ratios=(1.0, 1.15))
        plot_configuration(plan, fig.add_subplot(grid[:, 0]), instants=6)
        plot_joint_angles(plan, fig.add_subplot(grid[0, 1]))
        _plot_errors(fig.add_subplot(grid[1, 1]), plan, sim, sampled)

    def status(self) -> str:
        """One line about the last update (empty before the first)."""
        u = self.last
        if u is None:
            return ""
        p, d = u.plan, u.plan.dynamics
        residual = (
            "" if d.residual_vibration_m is None else f", residual {d.residual_vibration_m:.2g} m"
        )
        warned = f"; {len(p.warnings)} warning(s): {p.warnings[0]}" if p.warnings else ""
        return (
            f"{u.scenario.name}: updated in {u.seconds['total']:.2f} s (plan "
            f"{u.seconds['plan']:.2f} s); max error {p.summary['max_error_m']:.2g} m at the "
            f"samples, {d.max_error_m:.2g} m coupled{residual}{warned}"
        )

    def __repr__(self) -> str:
        return f"Explorer({self.base.name!r}, seed={self.seed}, grid={self.grid!r})"


def _plot_errors(ax, plan, sim, sampled) -> None:
    """Tip errors (log axis): at the samples, between them (planner's model), coupled model."""
    t_end = float(plan.t[-1])
    motion = sim.t <= t_end + 1e-9 * max(1.0, t_end)
    ax.plot(
        sim.t, np.maximum(sampled, ERROR_FLOOR), "-", lw=1.0, color="tab:blue",
        gid="sampled_error",
        label=f"planner's model between samples, max {np.max(sampled[motion]):.2g} m",
    )  # fmt: skip
    ax.plot(
        plan.t, np.maximum(plan.error, ERROR_FLOOR), "o", ms=3, color="tab:blue", gid="error",
        label=f"at the samples, max {np.max(plan.error):.2g} m",
    )  # fmt: skip
    ax.plot(
        sim.t, np.maximum(sim.error, ERROR_FLOOR), "-", lw=1.2, color="tab:red",
        gid="coupled_error", label=f"coupled model, max {np.max(sim.error[motion]):.2g} m",
    )  # fmt: skip
    ax.axvline(t_end, color="0.3", ls=":", lw=1.0, gid="settle", label="end of motion")
    ax.set_yscale("log")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("tip error (m)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(loc="best", fontsize="x-small")
