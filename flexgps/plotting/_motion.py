"""What an animation shows: the arm's motion on the coupled grid, from a plan or a run folder.

A :class:`Motion` holds, per instant of the coupled simulation's fine grid (DESIGN §9), the joint
angles, link 2's deflected shape w(x, t) = Σ φ̂_i(x) η_i(t) at stations along it, the tip and the
desired path. :func:`from_plan` simulates a plan (or takes its simulation); :func:`from_folder`
reads a ``flexgps run`` output folder (``result.json``, ``trajectory.csv``, ``dynamics.csv``)
without re-planning: ``dynamics.csv`` records w(L2, t) but not the modal coordinates, so the
plan's samples in ``trajectory.csv`` are driven through the same simulator again (deterministic),
and the result is checked against ``dynamics.csv`` before it is used.
"""

from __future__ import annotations

import csv
import dataclasses
import json
import os
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

#: Stations along link 2 at which its deflected shape is drawn.
STATIONS = 41

#: Files of a ``flexgps run`` folder that an animation reads.
RUN_FILES = ("result.json", "trajectory.csv", "dynamics.csv")


class Motion(NamedTuple):
    """The arm's motion on a fine grid of T instants (lengths m, angles rad, time s).

    Attributes:
      name: the scenario's name.
      t: (T,) instants, s, uniform: the motion, then the settle phase with the joints held.
      theta: (T, 2) joint angles (θ1, θ2), rad (θ2 relative to link 1).
      x: (Nx,) stations along link 2, m, from 0 (elbow) to L2 (tip).
      w: (T, Nx) link 2's deflection w(x, t) under the coupled model, m.
      tip: (T, 2) the tip under the coupled model, m.
      desired: (T, 2) the desired tip path at the same instants (its end during the settle), m.
      samples: (n, 2) the desired path at the plan's samples, m.
      t_end: the end of the motion, s (after it the joints hold).
      L1, L2: link lengths, m.
      obstacles: the scenario's obstacles (:mod:`flexgps.geometry.obstacles` shapes).
    """

    name: str
    t: np.ndarray
    theta: np.ndarray
    x: np.ndarray
    w: np.ndarray
    tip: np.ndarray
    desired: np.ndarray
    samples: np.ndarray
    t_end: float
    L1: float
    L2: float
    obstacles: tuple


def _shapes(arm, x: np.ndarray, eta: np.ndarray) -> np.ndarray:
    """(T, Nx) w(x, t) = φ̂(x) · η(t) of link 2, m, for modal coordinates ``eta`` (T, m)."""
    from flexgps.physics.beam import shapes_np

    phi = shapes_np(arm.modal_basis(), x)  # (Nx, m)
    return np.asarray(eta, dtype=float) @ phi.T


def from_plan(plan, simulation=None, *, stations: int = STATIONS) -> Motion:
    """The motion of ``plan`` under the coupled model.

    Args:
      plan: a :class:`flexgps.planning.Plan`.
      simulation: ``flexgps.simulate(plan)`` when already computed; None simulates it here.
      stations: points along link 2 (≥ 2).
    """
    from flexgps import planning

    if not isinstance(plan, planning.Plan):
        raise TypeError(
            f"expected a flexgps.Plan or a flexgps run folder, got {type(plan).__name__}"
        )
    sim = planning.simulate(plan) if simulation is None else simulation
    if sim.desired is None or np.ndim(sim.t) != 1:
        raise ValueError("simulation must be one flexgps.simulate(plan) result (with its path)")
    arm = plan.scenario.arm
    x = np.linspace(0.0, float(arm.L2), stations)
    return Motion(
        name=plan.scenario.name,
        t=np.asarray(sim.t, dtype=float),
        theta=np.asarray(sim.theta, dtype=float),
        x=x,
        w=_shapes(arm, x, sim.eta),
        tip=np.asarray(sim.tip, dtype=float),
        desired=np.asarray(sim.desired, dtype=float),
        samples=np.asarray(plan.desired, dtype=float),
        t_end=float(plan.t[-1]),
        L1=float(arm.L1),
        L2=float(arm.L2),
        obstacles=tuple(plan.scenario.obstacles),
    )


def from_simulation(arm, simulation, *, name: str = "", stations: int = STATIONS) -> Motion:
    """The motion of one :class:`~flexgps.physics.Simulation` of ``arm`` (any joint samples).

    Without a path (``flexgps.simulate(arm, t=..., theta=...)``) the desired path is the tip's
    own trace, and the settle is not marked (the simulation does not record where it starts).
    """
    sim = simulation
    if not hasattr(sim, "eta") or np.ndim(sim.t) != 1:
        raise ValueError("simulation must be one flexgps.physics.Simulation (not a batch)")
    x = np.linspace(0.0, float(arm.L2), stations)
    tip = np.asarray(sim.tip, dtype=float)
    desired = tip if sim.desired is None else np.asarray(sim.desired, dtype=float)
    return Motion(
        name=name,
        t=np.asarray(sim.t, dtype=float),
        theta=np.asarray(sim.theta, dtype=float),
        x=x,
        w=_shapes(arm, x, sim.eta),
        tip=tip,
        desired=desired,
        samples=desired[:0],
        t_end=float(np.asarray(sim.t)[-1]),
        L1=float(arm.L1),
        L2=float(arm.L2),
        obstacles=(),
    )


# ----------------------------------------------------------------------------------------------
# A run folder
# ----------------------------------------------------------------------------------------------


def is_run_folder(path: str | os.PathLike) -> bool:
    """True when ``path`` is a folder (a ``flexgps run`` output folder is then expected)."""
    return Path(path).is_dir()


def _read_csv(path: Path, columns: tuple[str, ...]) -> dict[str, np.ndarray]:
    """The named float columns of a CSV file written by :func:`flexgps.io.write_csv`."""
    try:
        with open(path, encoding="utf-8", newline="") as fh:
            rows = list(csv.reader(fh))
    except UnicodeDecodeError:
        raise ValueError(f"{path}: not a CSV text file") from None
    if not rows:
        raise ValueError(f"{path}: empty file")
    header, body = rows[0], rows[1:]
    missing = [c for c in columns if c not in header]
    if missing:
        raise ValueError(f"{path}: no column {', '.join(missing)} (header: {', '.join(header)})")
    out = {}
    for name in columns:
        j = header.index(name)
        try:
            out[name] = np.array([float(r[j]) for r in body], dtype=float)
        except (ValueError, IndexError):
            raise ValueError(
                f"{path}: column {name!r} has a missing or non-numeric value"
            ) from None
    if len(body) < 2:
        raise ValueError(f"{path}: needs at least 2 rows, has {len(body)}")
    return out


def _tuples(value: Any) -> Any:
    """JSON lists back to the tuples of the dataclasses (nested: vertices)."""
    return tuple(_tuples(v) for v in value) if isinstance(value, list) else value


def _record(cls, doc: Any, where: str):
    """``cls(**fields)`` from the ``{"type": ..., field: value}`` form of :func:`io.to_jsonable`."""
    if not isinstance(doc, dict) or doc.get("type") != cls.__name__:
        raise ValueError(f"{where} must be a {cls.__name__} record, got {str(doc)[:80]}")
    names = {f.name for f in dataclasses.fields(cls)}
    fields = {k: _tuples(v) for k, v in doc.items() if k != "type"}
    unknown = sorted(set(fields) - names)
    if unknown:
        raise ValueError(f"{where} has fields this flexgps does not know: {', '.join(unknown)}")
    return cls(**fields)


def _obstacle(doc: Any, where: str):
    from flexgps.geometry import obstacles

    kinds = {c.__name__: c for c in (obstacles.Circle, obstacles.Triangle, obstacles.Polygon)}
    kind = doc.get("type") if isinstance(doc, dict) else None
    if kind not in kinds:
        raise ValueError(f"{where} must be one of {', '.join(kinds)}, got {str(doc)[:80]}")
    return _record(kinds[kind], doc, where)


def _result(folder: Path) -> dict[str, Any]:
    path = folder / "result.json"
    try:
        with open(path, encoding="utf-8") as fh:
            doc = json.load(fh)
        definition, options = doc["definition"], doc["options"]
        return {
            "name": str(doc["scenario"]),
            "arm": definition["arm"],
            "obstacles": definition.get("obstacles") or [],
            "dynamics": options["dynamics"],
        }
    except (json.JSONDecodeError, UnicodeDecodeError) as err:
        raise ValueError(f"{path}: not a JSON document ({err})") from None
    except (KeyError, TypeError) as err:
        raise ValueError(f"{path}: not a flexgps result (missing {err})") from None


def from_folder(folder: str | os.PathLike, *, stations: int = STATIONS) -> Motion:
    """The motion recorded in a ``flexgps run`` output folder, without re-planning.

    Reads the arm, obstacles and :class:`~flexgps.planning.DynamicsOptions` from ``result.json``,
    the plan's samples (t, θ, desired path) from ``trajectory.csv`` and the fine grid (t, θ, w_tip,
    tip, desired) from ``dynamics.csv``; simulates the samples again for the modal coordinates
    (dynamics.csv has w at the tip only), and checks that this reproduces ``dynamics.csv``.

    Raises:
      ValueError: not a run folder (a file missing), a damaged file, or files that do not belong
        together (the message names the folder and the file).
    """
    from flexgps.physics import Arm, simulate
    from flexgps.planning import DynamicsOptions

    folder = Path(folder)
    for name in RUN_FILES:
        if not (folder / name).is_file():
            raise ValueError(
                f"{folder} is not a flexgps run folder: it has no {name} "
                f"(flexgps run NAME --out {folder} writes one)"
            )
    doc = _result(folder)
    arm = _record(Arm, doc["arm"], f"{folder / 'result.json'}: definition.arm")
    opts = _record(DynamicsOptions, doc["dynamics"], f"{folder / 'result.json'}: options.dynamics")
    shapes = tuple(
        _obstacle(o, f"{folder / 'result.json'}: obstacle {i}")
        for i, o in enumerate(doc["obstacles"])
    )
    samples = _read_csv(
        folder / "trajectory.csv", ("t", "theta1", "theta2", "desired_x", "desired_y")
    )
    fine = _read_csv(
        folder / "dynamics.csv",
        ("t", "theta1", "theta2", "w_tip", "tip_x", "tip_y", "desired_x", "desired_y"),
    )
    t = samples["t"]
    theta = np.stack([samples["theta1"], samples["theta2"]], axis=-1)
    sim = simulate(arm, t, theta, dt=opts.dt, settle=opts.settle, jumps=opts.jumps)
    sim_t, eta = np.asarray(sim.t, dtype=float), np.asarray(sim.eta, dtype=float)
    w_tip = np.asarray(sim.w_tip, dtype=float)
    scale = max(1.0, float(np.max(np.abs(sim_t))))
    if sim_t.shape != fine["t"].shape or not np.allclose(sim_t, fine["t"], atol=1e-9 * scale):
        raise ValueError(
            f"{folder / 'dynamics.csv'}: its {fine['t'].size} instants are not the grid of "
            f"trajectory.csv's samples under options.dynamics ({sim_t.size} instants)"
        )
    gap = float(np.max(np.abs(w_tip - fine["w_tip"])))
    tolerance = max(1e-6, 1e-3 * float(np.max(np.abs(fine["w_tip"]))))
    if not gap <= tolerance:
        raise ValueError(
            f"{folder / 'dynamics.csv'}: w_tip differs by up to {gap:.3g} m from a simulation of "
            "trajectory.csv's samples: the files do not belong together"
        )
    x = np.linspace(0.0, float(arm.L2), stations)
    return Motion(
        name=doc["name"],
        t=fine["t"],
        theta=np.stack([fine["theta1"], fine["theta2"]], axis=-1),
        x=x,
        w=_shapes(arm, x, eta),
        tip=np.stack([fine["tip_x"], fine["tip_y"]], axis=-1),
        desired=np.stack([fine["desired_x"], fine["desired_y"]], axis=-1),
        samples=np.stack([samples["desired_x"], samples["desired_y"]], axis=-1),
        t_end=float(t[-1]),
        L1=float(arm.L1),
        L2=float(arm.L2),
        obstacles=shapes,
    )


def motion(source, simulation=None, *, stations: int = STATIONS) -> Motion:
    """A :class:`Motion` from a plan, a run folder (a path), or a Motion (returned as is)."""
    if isinstance(source, Motion):
        return source
    if isinstance(source, (str, os.PathLike)):
        if simulation is not None:
            raise TypeError("simulation= goes with a plan, not with a run folder")
        if not is_run_folder(source):
            raise ValueError(
                f"{source}: no such folder (expected a flexgps run output folder; to animate "
                "a scenario, plan it first: flexgps.animate(flexgps.plan(name)))"
            )
        return from_folder(source, stations=stations)
    return from_plan(source, simulation, stations=stations)
