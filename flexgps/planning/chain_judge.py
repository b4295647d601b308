"""Plans on chains of links judged under the coupled model on a fine grid (DESIGN §9–10).

The chain's counterpart of :mod:`flexgps.planning.coupled`: the plan's samples are joined by the
same not-a-knot time law and driven through the motion-dependent modal equations of every
flexible link (:func:`flexgps.physics.chain_dynamics.simulate_chain`); the desired path on the
same grid is the scenario's path built again with one point per instant
(:func:`flexgps.planning.coupled.fine_desired`). The record is a
:class:`~flexgps.planning.records.DynamicsCheck` with the chain's readings:

- ``max_tip_deflection_m``: the largest end deflection |w_j(L_j)| of any flexible link;
- ``residual_vibration_m``: the tip's largest distance from the goal over the settle time
  (joints held): the link ends' vibration as the tip sees it;
- ``max_link_rate_rad_s`` / ``omega1_rad_s``: the flexible link whose axis turns fastest
  relative to its own first frequency (|Σ_{i≤j} θ̇_i| against ω1 of link j);
- ``peak_torque_Nm`` is empty (the judge does not run the inverse dynamics, see
  ``simulate_chain(torques=True)``);
- ``min_tip_clearance_m`` / ``min_arm_clearance_m`` (over the motion) and ``clearance`` (a
  :class:`~flexgps.planning.records.BodyClearance`, motion and settle, with every contact
  interval naming 'tip' or 'link j') are the exact distances of the tip and of every link to
  every obstacle on the fine grid (:func:`chain_body_clearance`), as the two-link judge's; one
  warning line (:func:`flexgps.planning.coupled.contact_line`) names the first and the deepest
  contact when there is any. The samples' clearance, under the planner's own model, is in the
  plan's ``clearance``.
"""

from __future__ import annotations

import jax
import numpy as np

from flexgps.physics import chain_deflection
from flexgps.physics import chain_kinematics as ck
from flexgps.physics.beam import shapes_np
from flexgps.physics.chain_dynamics import ChainSimulation, simulate_chain
from flexgps.planning import evaluate
from flexgps.planning.coupled import (
    FAR_RATIO,
    RATE_LIMIT,
    clearance_record,
    contact_line,
    fine_desired,
    in_motion,
)
from flexgps.planning.records import DynamicsCheck
from flexgps.planning.scenarios import Scenario, link_radii

__all__ = ["CHUNK", "DEFLECTION_LIMIT", "chain_body_clearance", "judge_chain", "simulate_plan"]

#: As :data:`flexgps.planning.coupled.DEFLECTION_LIMIT`, per flexible link: an end deflection
#: beyond 5 % of the link's length is outside the linear modal model.
DEFLECTION_LIMIT = 0.05


def simulate_plan(scenario: Scenario, t, theta, targets) -> tuple[ChainSimulation, np.ndarray, str]:
    """The coupled simulation of a chain plan and the desired path on its grid, (T, 2) m.

    Returns ``(simulation, desired, note)`` (``note`` as :func:`~.coupled.fine_desired`'s).
    """
    opts = scenario.dynamics
    with jax.enable_x64(True):
        sim = simulate_chain(scenario.arm, np.asarray(t, float), np.asarray(theta, float),
                             dt=opts.dt, settle=opts.settle, jumps=opts.jumps)
    desired, note = fine_desired(scenario, t, targets, sim.t)
    return sim, desired, note


#: Grid instants per block of :func:`chain_body_clearance`: the polygon distance holds a few
#: (instants, segments, candidates, edges) arrays, so blocks bound the peak whatever the grid's
#: length (and one block shape, padded, compiles the jitted kinematics once). Measured
#: (tracemalloc) on three-link-obstacle-2 (5881 instants, circle and triangle): 138 MiB in one
#: block, 48 MiB in blocks of 2048, 13 MiB of 512; 0.59, 0.53 and 0.51 s; the same bits.
CHUNK = 2048


def chain_body_clearance(scenario: Scenario, sim: ChainSimulation,
                         deflection: chain_deflection.ChainDeflection | None = None):
    """Exact per-obstacle distances of the tip and every link on the fine grid, the flexible
    links as they really bend.

    Each flexible link j is the polyline through :data:`flexgps.planning.evaluate.STATIONS`
    points of w_j(x, t) = φ_j(x)·η_j(t) (the simulation's modal coordinates, as
    :func:`~flexgps.physics.chain_deflection.modal_body_deflection`), placed on the deflected
    chain (:func:`~flexgps.physics.chain_kinematics.body_points`: the joints carry the end
    slopes); a rigid link is the segment joint → end. Each link is thickened by the scenario's
    ``link_radius``; obstacles are the exact shapes inflated by their margins. Computed in
    blocks of :data:`CHUNK` instants. ``evaluate.STATIONS`` (41) is also the chain plan's
    sampled clearance's (``chain_plan.STATIONS`` is that constant), so both judge the same
    polylines, and its chord error was measured on the paper's 0.75 m link, the three-link
    chains' flexible link (a shorter link gets a finer step).

    Args:
      scenario: the scenario (on a Chain, n links, M obstacles).
      sim: the judge's simulation (T instants).
      deflection: a model of the chain's links whose mode shapes are used (any deflection
        model: only ``basis`` is read; the plan's ``prep.deflection``); None builds them from
        ``scenario.arm`` (the ``"rigid"`` model: the same bases, no initial shape projected).

    Returns:
      ``(sd (T, M, 1 + n), points (T, M, 1 + n, 2))`` in m, parts tip (the simulation's tip
      point, no radius) then links 1 … n; ``points`` are each part's nearest (deepest) points.
      None without obstacles.
    """
    if not scenario.obstacles:
        return None
    chain = scenario.arm
    if deflection is None:
        deflection = chain_deflection.make_chain_deflection(chain, "rigid", "zero")
    lengths = np.asarray(chain.lengths, float)
    stations = np.linspace(0.0, 1.0, evaluate.STATIONS)[None, :] * lengths[:, None]  # (n, S)
    phis = _mode_shapes(deflection, stations, sim.eta.shape[-1])
    shapes = evaluate.exact_shapes(scenario.obstacles)
    radii = (0.0, *link_radii(scenario))
    sds, near = [], []
    for a in range(0, sim.t.shape[0], CHUNK):
        rows = slice(a, min(a + CHUNK, sim.t.shape[0]))
        size = rows.stop - rows.start
        eta = _padded(sim.eta, rows) if sim.eta.shape[-1] else np.zeros((CHUNK, 0))
        w = np.stack([np.zeros((CHUNK, stations.shape[1])) if phi is None
                      else eta[:, at:at + phi.shape[1]] @ phi.T for at, phi in phis], axis=1)
        with jax.enable_x64(True):  # one block shape: one compile per chain structure
            pts = np.asarray(_body_points(_padded(sim.theta, rows), lengths, stations, w,
                                          _padded(sim.end_slope, rows)))[:size]  # (B, n, S, 2)
        links = tuple(pts[:, j] if phi is not None else pts[:, j, ::pts.shape[2] - 1]
                      for j, (_, phi) in enumerate(phis))
        tip = np.asarray(sim.tip[rows], pts.dtype)[:, None, :]
        sd, points = evaluate.body_distances(shapes, radii, (tip, *links), closest=True)
        sds.append(sd)
        near.append(points)
    return np.concatenate(sds, axis=0), np.concatenate(near, axis=0)


_body_points = jax.jit(ck.body_points)


def _padded(x: np.ndarray, rows: slice) -> np.ndarray:
    """``x[rows]`` (B, k) padded to (CHUNK, k) by repeating its last row."""
    return np.pad(x[rows], ((0, CHUNK - (rows.stop - rows.start)), (0, 0)), mode="edge")


def _mode_shapes(deflection: chain_deflection.ChainDeflection, stations, modes: int):
    """Per link ``(first modal coordinate, φ (S, m) at its stations)``, ``(0, None)`` for a
    rigid link: the coupled model's mass-normalised clamped-free modes, in the simulation's
    order (as :func:`~flexgps.physics.chain_deflection.modal_body_deflection`, in numpy: its
    eager first call costs ~1 s of dispatch compiles)."""
    out, at = [], 0
    for j, d in enumerate(deflection.links):
        if d is None:
            out.append((0, None))
            continue
        phi = shapes_np(d.basis, stations[j])
        out.append((at, phi))
        at += phi.shape[1]
    if at != modes:
        raise ValueError(f"chain_body_clearance: the deflection model has {at} modes, the "
                         f"simulation {modes}")
    return out


def _rates(scenario: Scenario, sim: ChainSimulation) -> tuple[float, float, int | None]:
    """The fastest flexible link relative to its ω1: (rate rad/s, its ω1 rad/s, link index)."""
    chain = scenario.arm
    axis_rate = np.abs(np.cumsum(sim.theta_dot, axis=-1))  # (T, n), slopes' rates left out
    best = (0.0, float("inf"), None)
    for j, omega in chain.natural_frequencies().items():
        rate = float(np.max(axis_rate[:, j]))
        if best[2] is None or rate / float(omega[0]) > best[0] / best[1]:
            best = (rate, float(omega[0]), j)
    return best


def judge_chain(scenario: Scenario, t, theta, targets, model, sampled_max_error: float, *,
                simulated=None, deflection=None):
    """Judge a chain plan: ``(DynamicsCheck, warning lines, (simulation, desired))``.

    Args:
      scenario: the planned scenario (on a Chain); t: (N,) s; theta: (N, n) rad.
      targets: (N, 2) m, the sampled desired path; model: the planner's sampling deflection
        (:class:`~flexgps.physics.chain_deflection.ChainDeflection`), for the error between
        the samples, or None when the planner's model is the coupled one (its tip is the
        simulation's); sampled_max_error: the plan's sampled max error, m (the far-above rule).
      simulated: :func:`simulate_plan`'s ``(simulation, desired, note)`` of this plan, when the
        caller has it already (the coupled planner does).
      deflection: the chain's :class:`~flexgps.physics.chain_deflection.ChainDeflection` whose
        mode shapes draw the links' bodies (the plan's ``prep.deflection``); None: ``model``'s,
        or built from the scenario (:func:`chain_body_clearance`).
    """
    t = np.asarray(t, float)
    with np.errstate(all="ignore"):
        sim, desired, note = (simulate_plan(scenario, t, theta, targets) if simulated is None
                              else simulated)
        motion = in_motion(t, sim.t)
        err = np.linalg.norm(sim.tip - desired, axis=-1)
        if model is None:
            believed = sim.tip
        else:
            with jax.enable_x64(True):
                w, s = chain_deflection.end_deflection(model, sim.t)
                believed = np.asarray(ck.tip_position(sim.theta, scenario.arm.lengths, w, s))
        between = np.linalg.norm(believed - desired, axis=-1)[motion]
        settle = ~motion
        rate, omega1, fastest = _rates(scenario, sim)
        damping = [np.broadcast_to(scenario.arm.links[j].damping, (scenario.arm.links[j].modes,))
                   for j in scenario.arm.flexible]
        em = np.where(np.isfinite(err[motion]), err[motion], np.inf)
        body = chain_body_clearance(scenario, sim, model if deflection is None else deflection)
        fine = None if body is None else clearance_record(
            sim.t, t[-1], body, link_radii(scenario), evaluate.obstacle_margins(scenario))
        record = DynamicsCheck(
            max_error_m=float(np.max(err[motion])),
            rms_error_m=float(np.sqrt(np.mean(err[motion] ** 2))),
            max_error_t_s=float(sim.t[motion][int(np.argmax(em))]),
            max_error_between_samples_m=float(np.max(between)),
            max_tip_deflection_m=float(np.max(np.abs(sim.end_w))),
            residual_vibration_m=(float(np.max(np.linalg.norm(sim.tip[settle] - desired[-1],
                                                              axis=-1)))
                                  if settle.any() else None),
            peak_torque_Nm=(),
            max_link_rate_rad_s=rate,
            omega1_rad_s=omega1,
            damping=tuple(float(z) for d in damping for z in d),
            dt_s=float(sim.t[1] - sim.t[0]),
            settle_s=float(sim.t[-1] - t[-1]),
            jumps=scenario.dynamics.jumps,
            min_tip_clearance_m=None if body is None else float(np.min(body[0][motion, :, 0])),
            min_arm_clearance_m=None if body is None else float(np.min(body[0][motion, :, 1:])),
            clearance=fine,
        )
        lines = _diagnose(scenario, sim, record, sampled_max_error, fastest)
    return record, ([note] if note else []) + lines, (sim, desired)


def _diagnose(scenario, sim, r: DynamicsCheck, sampled: float, fastest) -> list[str]:
    """One line per way the chain plan is not good under the coupled model."""
    opts = scenario.dynamics
    if not np.all(np.isfinite(sim.tip)):
        return ["the coupled simulation diverged (non-finite deflection): the joint motion is "
                f"beyond the model, or the step {r.dt_s:.3g} s too coarse ([dynamics] dt)"]
    lines = []
    if r.max_error_m > max(opts.error_tolerance, FAR_RATIO * sampled):
        lines.append(
            f"under the coupled model the tip leaves the path by up to {r.max_error_m:.3g} m "
            f"(t = {r.max_error_t_s:g} s), {r.max_error_m / sampled:.3g}× the sampled error "
            f"{sampled:.3g} m: the planner's {scenario.deflection!r} deflection model does not "
            "hold for this motion"
        )
    if r.residual_vibration_m is not None and r.residual_vibration_m > opts.error_tolerance:
        lines.append(
            f"after the stop the tip moves by up to {r.residual_vibration_m:.3g} m from the goal "
            f"(residual vibration over the {r.settle_s:g} s settle, joints held)"
        )
    if fastest is not None and r.max_link_rate_rad_s > RATE_LIMIT * r.omega1_rad_s:
        lines.append(
            f"link {fastest + 1} turns at up to {r.max_link_rate_rad_s:.3g} rad/s, above its "
            f"ω1/2 = {RATE_LIMIT * r.omega1_rad_s:.3g} rad/s: outside the coupled model's range"
        )
    lengths = scenario.arm.lengths
    ratio = np.max(np.abs(sim.end_w), axis=0) / lengths
    if np.max(ratio) > DEFLECTION_LIMIT:
        j = int(np.argmax(ratio))
        lines.append(
            f"link {j + 1}'s end deflects by up to {ratio[j] * lengths[j]:.3g} m, over "
            f"{DEFLECTION_LIMIT:.0%} of its length: a large deflection the linear modal model "
            "does not hold"
        )
    if r.clearance is not None and r.clearance.contacts:
        lines.append(contact_line(scenario, r.clearance.contacts))
    return lines
