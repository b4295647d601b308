"""The remedies for a flexible link compared under the coupled model (issue 11).

One scenario, five joint trajectories, each judged by the same coupled simulation
(:func:`flexgps.simulate`, DESIGN §9) and held for the scenario's settle time after its own end:

- ``free``: the paper's plan against its free vibration;
- ``rigid``: the plan that ignores the deflection;
- ``coupled``: the plan against the motion-driven deflection (:mod:`flexgps.planning.inversion`);
- ``rigid+zv``, ``rigid+zvd``: the rigid plan's joint trajectory input-shaped for mode 1 of
  link 2 (:mod:`flexgps.planning.shaping`), the practitioner's remedy; it moves later and longer.

Per method, over its own motion [t_0, its end]: the *timed* tip error (against the desired path
at the same instants, the path held at its end after t_{n−1}: a shaped move that lags is off by
its lag), the *geometric* tip error (the tip's distance to the path curve, timing ignored; the
curve is the scenario's path built with :data:`GEOMETRIC_POINTS` points and joined linearly),
the residual vibration (peak |w(L2)| over the settle time after its own end), the shaper's
delay, the peak joint torques (motion and settle) and the wall time to produce it. Everything
is measured on this call.
"""

from __future__ import annotations

import dataclasses
import os
import time
import warnings
from collections.abc import Sequence
from typing import Any

import numpy as np

from flexgps.geometry.obstacles import EndpointInsideWarning
from flexgps.physics import Simulation, dynamics, kinematics
from flexgps.physics.chain import Chain
from flexgps.planning import coupled, shaping
from flexgps.planning._plan import Plan, PlanWarning, check_seed, plan
from flexgps.planning.scenarios import Scenario, build_path
from flexgps.planning.simulation import simulate
from flexgps.planning.toml import load_scenario

__all__ = ["COLUMNS", "GEOMETRIC_POINTS", "METHODS", "Comparison", "MethodResult", "check_two_link",
           "compare"]

#: The compared methods, in table order: three planning models, then the rigid plan shaped.
METHODS = ("free", "rigid", "coupled", "rigid+zv", "rigid+zvd")
_SHAPED = {"rigid+zv": "zv", "rigid+zvd": "zvd"}

#: Points of the path curve that the geometric error is measured against (joined linearly):
#: 4001 points keep the chord's sagitta below 1 µm for the paper's circle even at 2 s.
GEOMETRIC_POINTS = 4001
_CHUNK = 128  # tip instants per block of the point-to-polyline distance

#: The columns of ``comparison.csv``, one row per method.
COLUMNS = (
    "method",
    "max_error_m",
    "rms_error_m",
    "max_geometric_error_m",
    "rms_geometric_error_m",
    "max_rigid_geometric_error_m",
    "residual_vibration_m",
    "delay_s",
    "end_s",
    "peak_torque1_Nm",
    "peak_torque2_Nm",
    "planning_time_s",
    "warnings",
)


@dataclasses.dataclass(frozen=True)
class MethodResult:
    """One method under the coupled model. Lengths m, time s, torques N·m.

    Attributes:
      method: one of :data:`METHODS`.
      max_error_m, rms_error_m: the timed tip error over [t_0, end] (the path at the same
        instants, held at its end after t_{n−1}).
      max_geometric_error_m, rms_geometric_error_m: the tip's distance to the path curve over
        [t_0, end], timing ignored.
      max_rigid_geometric_error_m: the same for the rigid-body tip of the joint motion (w ≡ 0):
        how far the joint motion itself leaves the curve (shaping in joint space bends a
        Cartesian path), apart from the link's deflection.
      residual_vibration_m: peak |w(L2)| over (end, end + settle], joints held (None: no settle).
      delay_s: how much later than the plan the motion ends (the shaper's delay; 0 for plans).
      end_s: the end of this method's motion, t_{n−1} + delay.
      peak_torque_Nm: (τ1, τ2) peak |torque| over the whole simulation (finite parts).
      planning_time_s: wall time of ``flexgps.plan`` (compilation and its own judgement
        included); for a shaped one, the rigid plan's plus the shaping.
      warnings: the plan's warnings (none for a shaped one: its rigid plan's are in that row).
      t: (T,) the simulation's grid; error, geometric_error: (T,) m, the two errors on it;
        w_tip: (T,) m, the tip deflection.
    """

    method: str
    max_error_m: float
    rms_error_m: float
    max_geometric_error_m: float
    rms_geometric_error_m: float
    max_rigid_geometric_error_m: float
    residual_vibration_m: float | None
    delay_s: float
    end_s: float
    peak_torque_Nm: tuple[float, float]
    planning_time_s: float
    warnings: tuple[str, ...]
    t: np.ndarray = dataclasses.field(repr=False)
    error: np.ndarray = dataclasses.field(repr=False)
    geometric_error: np.ndarray = dataclasses.field(repr=False)
    w_tip: np.ndarray = dataclasses.field(repr=False)

    def row(self) -> dict[str, Any]:
        """The method's row of :data:`COLUMNS`."""
        tau = self.peak_torque_Nm
        return {
            "method": self.method,
            "max_error_m": self.max_error_m,
            "rms_error_m": self.rms_error_m,
            "max_geometric_error_m": self.max_geometric_error_m,
            "rms_geometric_error_m": self.rms_geometric_error_m,
            "max_rigid_geometric_error_m": self.max_rigid_geometric_error_m,
            "residual_vibration_m": self.residual_vibration_m,
            "delay_s": self.delay_s,
            "end_s": self.end_s,
            "peak_torque1_Nm": tau[0],
            "peak_torque2_Nm": tau[1],
            "planning_time_s": self.planning_time_s,
            "warnings": len(self.warnings),
        }


@dataclasses.dataclass(frozen=True)
class Comparison:
    """:func:`compare`'s result.

    Attributes:
      scenario: the scenario compared (each plan replaces its ``deflection``); seed: the seed.
      results: one :class:`MethodResult` per method compared, in :data:`METHODS` order.
      plans: the plans made, by deflection model (``"free"``, ``"rigid"``, ``"coupled"``).
      shapers: the :class:`~flexgps.planning.shaping.Shaper` of each shaped method.
      notes: one line per thing to know (a method skipped, a fallback of the desired path).
    """

    scenario: Scenario
    seed: int
    results: tuple[MethodResult, ...]
    plans: dict[str, Plan]
    shapers: dict[str, shaping.Shaper]
    notes: tuple[str, ...]

    def __getitem__(self, method: str) -> MethodResult:
        for r in self.results:
            if r.method == method:
                return r
        raise KeyError(f"no method {method!r} in this comparison ({', '.join(self.methods)})")

    @property
    def methods(self) -> tuple[str, ...]:
        return tuple(r.method for r in self.results)

    def columns(self) -> dict[str, list]:
        """``comparison.csv``: :data:`COLUMNS`, one entry per method."""
        rows = [r.row() for r in self.results]
        return {name: [row[name] for row in rows] for name in COLUMNS}

    def summary(self) -> dict[str, Any]:
        """``comparison.json``: the scenario, the shapers, every row, the warnings and notes."""
        arm = self.scenario.arm
        return {
            "scenario": self.scenario.name,
            "seed": self.seed,
            "duration_s": self.scenario.path.duration,
            "timing": self.scenario.path.timing,
            "settle_s": self.scenario.dynamics.settle,
            "omega1_rad_s": float(np.asarray(arm.natural_frequencies())[0]),
            "shapers": {
                m: {
                    "kind": s.kind,
                    "omega_rad_s": s.omega,
                    "zeta": s.zeta,
                    "damped_period_s": s.period,
                    "amplitudes": s.amplitudes.tolist(),
                    "times_s": s.times.tolist(),
                }
                for m, s in self.shapers.items()
            },
            "methods": [{**r.row(), "warnings": list(r.warnings)} for r in self.results],
            "notes": list(self.notes),
        }


def _methods(methods) -> tuple[str, ...]:
    if isinstance(methods, str) or not isinstance(methods, Sequence) or not methods:
        raise TypeError(f"compare: methods must be a non-empty sequence of {METHODS}")
    for m in methods:
        if m not in METHODS:
            raise ValueError(f"compare: unknown method {m!r}; expected one of {METHODS}")
    return tuple(m for m in METHODS if m in methods)


def _polyline_distance(points: np.ndarray, curve: np.ndarray) -> np.ndarray:
    """(T,) the distance (m) of each point (T, 2) to the polyline through ``curve`` (S, 2).

    Per segment a + u·d, u = clip((p − a)·d / |d|², 0, 1); the smallest |p − a − u·d| over the
    segments, in blocks of :data:`_CHUNK` points (x and y apart: no (T, S, 2) temporaries).
    """
    ax, ay = curve[:-1, 0], curve[:-1, 1]
    dx, dy = np.diff(curve[:, 0]), np.diff(curve[:, 1])
    length2 = np.maximum(dx * dx + dy * dy, np.finfo(float).tiny)
    out = np.empty(points.shape[0])
    for start in range(0, points.shape[0], _CHUNK):
        px = points[start : start + _CHUNK, 0, None] - ax[None, :]  # (B, S−1)
        py = points[start : start + _CHUNK, 1, None] - ay[None, :]
        u = np.clip((px * dx + py * dy) / length2, 0.0, 1.0)
        px -= u * dx
        py -= u * dy
        out[start : start + _CHUNK] = np.sqrt(np.min(px * px + py * py, axis=1))
    return out


def _curve(
    scenario: Scenario, fallback: np.ndarray, fallback_of: str, sides=()
) -> tuple[np.ndarray, str]:
    """The path curve (S, 2) m, densely, round the obstacles on the plan's forced ``sides``
    (``Plan.detour_sides``); where it cannot be built, ``fallback`` and a note."""
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", EndpointInsideWarning)
            path, _ = build_path(scenario, points=GEOMETRIC_POINTS, sides=sides)
        return np.asarray(path.xy, dtype=float), ""
    except ValueError as err:  # ObstacleError is a ValueError
        note = f"the geometric error is against the {fallback_of} plan's fine-grid path ({err})"
        return fallback, note


def _result(method: str, base: Plan, sim, desired, curve, *, end, delay, wall) -> MethodResult:
    """Measure one simulation (its own motion [t_0, end], then the settle) against the path."""
    arm, settle = base.scenario.arm, base.scenario.dynamics.settle
    t = np.asarray(sim.t, dtype=float)
    tip, w_tip = np.asarray(sim.tip, dtype=float), np.asarray(sim.w_tip, dtype=float)
    tol = 1e-9 * max(1.0, abs(end))
    motion = t <= end + tol
    after = (t > end + tol) & (t <= end + settle + tol)
    error = np.linalg.norm(tip - np.asarray(desired, dtype=float), axis=1)
    geometric = _polyline_distance(tip, curve)
    theta = np.asarray(sim.theta, dtype=float)[motion]
    body = kinematics.tip_position(theta, np.zeros(theta.shape[0]), arm.L1, arm.L2)
    torque = np.max(np.abs(np.asarray(sim.torque, dtype=float)), axis=0)
    return MethodResult(
        method=method,
        max_error_m=float(np.max(error[motion])),
        rms_error_m=float(np.sqrt(np.mean(error[motion] ** 2))),
        max_geometric_error_m=float(np.max(geometric[motion])),
        rms_geometric_error_m=float(np.sqrt(np.mean(geometric[motion] ** 2))),
        max_rigid_geometric_error_m=float(np.max(_polyline_distance(np.asarray(body), curve))),
        residual_vibration_m=float(np.max(np.abs(w_tip[after]))) if after.any() else None,
        delay_s=float(delay),
        end_s=float(end),
        peak_torque_Nm=(float(torque[0]), float(torque[1])),
        planning_time_s=float(wall),
        warnings=tuple(base.warnings),
        t=t,
        error=error,
        geometric_error=geometric,
        w_tip=w_tip,
    )


def _shaped(methods, base: Plan, curve, wall: float) -> dict[str, tuple]:
    """The rigid plan ``base`` shaped by each method and simulated in one batch (held at the
    end to the longest one's grid: one compiled simulation): ``{method: (row, shaper, note)}``."""
    scenario = base.scenario
    opts = scenario.dynamics
    # the plan's own grid (float64, as the simulator sets it): the same instants, extended
    step = dynamics.grid(scenario.arm, base.t, dt=opts.dt, settle=0.0).step
    shaped, spent = {}, {}
    for method in methods:
        t0 = time.perf_counter()
        shaped[method] = shaping.shape(
            base.t, base.theta, _SHAPED[method], arm=scenario.arm, dt=step
        )
        spent[method] = wall + time.perf_counter() - t0
    size = max(s.t.shape[0] for s in shaped.values())
    grid = base.t[0] + step * np.arange(size)  # the longest one's grid
    held = [
        np.pad(s.theta, ((0, size - s.t.shape[0]), (0, 0)), mode="edge") for s in shaped.values()
    ]
    batch = simulate(
        scenario.arm, t=grid, theta=np.stack(held), dt=opts.dt, settle=opts.settle, jumps=opts.jumps
    )
    out = {}
    for i, (method, s) in enumerate(shaped.items()):
        one = Simulation(*(None if f is None else np.asarray(f)[i] for f in batch))
        one = one._replace(t=base.t[0] + step * np.arange(one.t.shape[0]))  # float64 instants
        desired, note = coupled.fine_desired(scenario, base.t, base.desired, one.t)
        if one.theta.dtype != np.float64:
            f32 = "simulated in float32: a shaped move's fine samples lose precision (use float64)"
            note = f"{note}; {f32}" if note else f32
        row = _result(
            method, base, one, desired, curve, end=s.end, delay=s.delay, wall=spent[method]
        )
        row = dataclasses.replace(row, warnings=())  # the rigid plan's are in its own row
        out[method] = (row, s.shaper, f"{method}: {note}" if note else "")
    return out


def _plan(scenario: Scenario, deflection: str, seed: int):
    """``(plan, wall time)``, or ``(None, note)`` where this scenario refuses the model."""
    try:
        sc = scenario.replace(deflection=deflection)
    except ValueError as err:
        return None, f"{deflection}: skipped, the scenario refuses it ({err})"
    t0 = time.perf_counter()
    with warnings.catch_warnings():  # each plan's warnings are kept in its row
        warnings.simplefilter("ignore", PlanWarning)
        warnings.simplefilter("ignore", EndpointInsideWarning)
        made = plan(sc, seed=seed)
    return made, time.perf_counter() - t0


def check_two_link(scenario: Scenario) -> None:
    """Raise ValueError, naming the scenario, unless its arm is the paper's two-link arm: the
    input shapers and the comparison's columns (w(L2, t), the elbow branch) are the two-link
    arm's."""
    if isinstance(scenario.arm, Chain):
        raise ValueError(
            f"compare: scenario {scenario.name!r} is a chain of {scenario.arm.n} links; the "
            "comparison of deflection models and input shapers takes the paper's two-link arm "
            "(plan a chain under each model with flexgps.plan(scenario, deflection=...))"
        )


def compare(
    scenario: Scenario | str | os.PathLike, seed: int = 0, *, methods: Sequence[str] = METHODS
) -> Comparison:
    """Plan ``scenario`` with each deflection model, shape the rigid plan, judge all (module doc).

    Args:
      scenario: a :class:`Scenario`, a built-in name or a TOML path; its own ``deflection`` is
        replaced by each method's, everything else (arm, path, GA budget, dynamics) is kept.
      seed: the planners' PRNG seed (the same for every plan).
      methods: which of :data:`METHODS` to compare (default all); the shaped ones plan the rigid
        one whether or not it is listed.

    Returns:
      :class:`Comparison` (its ``columns()`` and ``summary()`` are ``flexgps compare``'s files).
    """
    seed = check_seed(seed)
    if isinstance(scenario, (str, os.PathLike)):
        scenario = load_scenario(scenario)
    elif not isinstance(scenario, Scenario):
        raise TypeError(
            f"compare: scenario must be a Scenario, a name or a .toml path, got "
            f"{type(scenario).__name__}"
        )
    check_two_link(scenario)
    methods = _methods(methods)
    plans: dict[str, Plan] = {}
    walls: dict[str, float] = {}
    notes: list[str] = []
    needed = {"rigid" if m in _SHAPED else m for m in methods}
    for model in (m for m in METHODS if m in needed):
        made, info = _plan(scenario, model, seed)
        if made is None:
            notes.append(info)
        else:
            plans[model], walls[model] = made, info
    sims = {model: simulate(made) for model, made in plans.items()}
    curve = np.zeros((2, 2))
    if plans:
        first = next(iter(plans))
        fine = np.asarray(sims[first].desired)[
            np.asarray(sims[first].t) <= plans[first].t[-1] + 1e-9
        ]
        curve, note = _curve(scenario, fine, first, plans[first].detour_sides)
        notes += [note] if note else []
    rows, shapers = {}, {}
    shaped = [m for m in methods if m in _SHAPED]
    if shaped and "rigid" in plans:
        made = _shaped(shaped, plans["rigid"], curve, walls["rigid"])
        for method, (row, shaper, note) in made.items():
            rows[method], shapers[method] = row, shaper
            notes += [note] if note else []
    for model in plans:
        if model in methods:
            base, sim, wall = plans[model], sims[model], walls[model]
            end = float(base.t[-1])
            rows[model] = _result(
                model, base, sim, sim.desired, curve, end=end, delay=0.0, wall=wall
            )
    results = tuple(rows[m] for m in methods if m in rows)
    return Comparison(scenario, seed, results, plans, shapers, tuple(notes))
