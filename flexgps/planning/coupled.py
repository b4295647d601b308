"""Every plan judged under the coupled rigid–flexible model on a fine time grid (DESIGN §9).

The planner sees the arm only at the n sample instants and through a deflection model that does
not depend on the motion (the paper's free vibration, or rigid). Here the plan's samples are
joined by the not-a-knot cubic time law and driven through the motion-dependent modal equations
(:func:`flexgps.physics.simulate`); the desired path on the same fine grid is the path's own
continuous form (the scenario's path built again with one point per grid instant, obstacle
push-out included), so both the error between the samples and the error under the true
deflection are measured, not interpolated.

Figures (the ``dynamics`` block of ``result.json``, :class:`~.records.DynamicsCheck`):
the coupled error over the motion [t_0, t_{n−1}] (max, RMS and where), the error between the
samples under the planner's own deflection model, the tip deflection, the residual vibration
(peak |w(L2)| over the settle time, joints held), the peak joint torques, the fastest link-2
rate against ω1, and the fine-grid tip and whole-arm clearances against the exact obstacle
shapes: exact segment/polyline distances per obstacle and part, and every interval of contact
(:class:`~.records.BodyClearance`), which one warning line names when there is any.
"""

from __future__ import annotations

import dataclasses
import warnings

import jax
import jax.numpy as jnp
import numpy as np

from flexgps.geometry import obstacles
from flexgps.physics import Simulation, deflection, dynamics, kinematics
from flexgps.physics import simulate as simulate_samples
from flexgps.physics.beam import shapes_np
from flexgps.planning import evaluate
from flexgps.planning.records import PARTS, BodyClearance, Contact, DynamicsCheck, part_names
from flexgps.planning.scenarios import Scenario, build_path, link_radii

#: Far above: the coupled error warns when it exceeds both the scenario's ``error_tolerance``
#: and this multiple of the sampled error (the sampled figure then misreports the plan).
FAR_RATIO = 10.0

#: The modal equations keep the centrifugal softening −θ̇²η and the axial stiffening (+1.19θ̇²
#: for mode 1) to first order; above θ̇ = ω1/2 those terms shift ω1² by more than 25 %, so the
#: linear modal model is outside the range it was checked in (DESIGN §9).
RATE_LIMIT = 0.5

#: The model linearises the deflection (foreshortening to second order only): beyond a tip
#: deflection of 5 % of L2 it is a large-deflection problem (DESIGN §9).
DEFLECTION_LIMIT = 0.05


def fine_desired(scenario: Scenario, t, targets, sim_t) -> tuple[np.ndarray, str]:
    """The desired tip path at the simulation's instants, (T, 2) m, and a note ('' if exact).

    The motion instants of the grid are ``t_0 + j·(t_{n−1} − t_0)/N`` (every sample on the grid,
    :func:`flexgps.physics.dynamics.simulate`), so the path built with N + 1 points is the same
    continuous path at exactly those instants; the settle phase holds the path's end. Where the
    fine push-out cannot clear a point, the sampled ``targets`` (n, 2) are joined linearly
    instead and the note says so.

    With ``scenario.detour`` the samples walk round the obstacles on chords that stay out of
    them (:func:`flexgps.geometry.obstacles.follow_boundaries`); a detour of the fine path
    would walk round at its own timing, so between samples the detour moved the desired path
    is their chord instead (the pushed-out fine path elsewhere). So it is wherever ``targets``
    differ from the scenario's pushed-out samples, with or without ``scenario.detour``: a side
    forced by the body's far-side rule (:mod:`flexgps.planning.far_side`) is followed too.
    """
    t, sim_t = np.asarray(t, dtype=float), np.asarray(sim_t, dtype=float)
    motion = int(np.count_nonzero(in_motion(t, sim_t)))
    note = ""
    detour = bool(scenario.obstacles)  # the samples' chords wherever a detour moved them
    try:
        with warnings.catch_warnings():  # the coarse path's checks already reported these
            warnings.simplefilter("ignore", obstacles.EndpointInsideWarning)
            pushed = dataclasses.replace(scenario, detour=False) if detour else scenario
            path, _ = build_path(pushed, points=motion)
            if detour:
                coarse, _ = build_path(pushed)
        xy = np.asarray(path.xy, dtype=float)
        if not np.allclose(path.t + t[0], sim_t[:motion], rtol=0.0, atol=1e-9):
            raise ValueError("the fine path's instants are not the grid's")
        if detour:
            xy = _detour_chords(t, np.asarray(targets, float), coarse.xy, sim_t[:motion], xy)
    except ValueError as err:  # ObstacleError is a ValueError
        targets = np.asarray(targets, dtype=float)
        xy = np.stack([np.interp(sim_t[:motion], t, c) for c in targets.T], axis=-1)
        note = f"the fine-grid desired path joins the samples linearly ({err})"
    held = np.broadcast_to(xy[-1], (sim_t.shape[0] - motion, 2))
    return np.concatenate([xy, held], axis=0), note


def _detour_chords(t, targets, pushed, fine_t, xy):
    """``xy`` (T, 2) with its instants between samples that the detour moved (``targets`` (n, 2)
    differing from the pushed-out ``pushed``) on the samples' chords, joined linearly in time."""
    moved = np.any(targets != pushed, axis=-1)
    span = moved[:-1] | moved[1:]  # (n − 1,) the intervals next to a moved sample
    k = np.clip(np.searchsorted(t, fine_t, side="right") - 1, 0, t.shape[0] - 2)
    chord = np.stack([np.interp(fine_t, t, c) for c in targets.T], axis=-1)
    return np.where(span[k][:, None], chord, xy)


def in_motion(t: np.ndarray, sim_t: np.ndarray) -> np.ndarray:
    """(T,) bool, the grid instants of the motion [t_0, t_{n−1}] (the rest is the settle)."""
    return sim_t <= t[-1] + 1e-9 * max(1.0, abs(float(t[-1])))


def simulate(scenario: Scenario, t, theta, targets, **overrides) -> tuple[Simulation, str]:
    """The coupled simulation of joint samples (n, 2) at ``t`` with the desired path filled in
    (``targets`` (n, 2): the sampled path, the fallback of :func:`fine_desired`); and its note.

    ``overrides`` (``dt``, ``settle``, ``jumps``, ``eta0``) replace the scenario's
    :class:`~flexgps.planning.DynamicsOptions` for this call.
    """
    opts = scenario.dynamics
    options = {"dt": opts.dt, "settle": opts.settle, "jumps": opts.jumps, **overrides}
    sim = simulate_samples(scenario.arm, t, theta, **options)
    g = dynamics.grid(scenario.arm, t, dt=options["dt"], settle=options["settle"])
    # The grid's float64 instants: a float32 simulation's own t drifts by ~1e-6 s over 10 s.
    sim = jax.tree_util.tree_map(np.asarray, sim)._replace(t=g.instants())
    desired, note = fine_desired(scenario, t, targets, sim.t)
    with np.errstate(all="ignore"):  # a diverged simulation is reported by the judge
        error = np.linalg.norm(sim.tip - desired, axis=-1)
    return sim._replace(desired=desired, error=error), note


def planner_model_tip(scenario: Scenario, sim: Simulation) -> np.ndarray:
    """(T, 2) the tip the planner believes in at the fine instants: the time law's θ(t) with the
    planner's own deflection model (free vibration or rigid) at the same instants, m. The
    coupled planner's own model is the coupled one: its tip is the simulation's."""
    if scenario.deflection == "coupled":
        return np.asarray(sim.tip)
    arm = scenario.arm
    defl = deflection.make_deflection(
        arm, scenario.deflection, scenario.w0, delta0=scenario.delta0, mode=scenario.mode
    )
    w = deflection.tip_deflection(defl, jnp.asarray(sim.t))
    return np.asarray(evaluate.tip_position(sim.theta, w, arm.L1, arm.L2))


@jax.jit
def _links(theta, eta, phi, x, L1):
    """Link 1 (T, 2, 2): base, elbow; link 2 (T, S, 2) deflected by w(x, t) = φ(x)·η(t), m."""
    link2 = kinematics.link_points(theta, x, eta @ phi.T, L1)
    elbow = kinematics.elbow_position(theta, L1)
    link1 = jnp.stack([jnp.zeros_like(elbow), elbow], axis=-2)
    return link1, link2.astype(link1.dtype)


def body_clearance(scenario: Scenario, sim: Simulation):
    """Exact per-obstacle distances on the fine grid, link 2 as it really bends.

    Returns ``(sd (T, M, 3), points (T, M, 3, 2))`` in m for the parts tip (the simulation's
    tip point, no radius), link 1 (segment base → elbow) and link 2 (the polyline through
    ``evaluate.STATIONS`` points of w(x, t) = φ(x)·η(t)), each link thickened by the
    scenario's ``link_radius``, against the exact obstacle shapes; ``points`` are each part's
    nearest (deepest) points. None without obstacles.
    """
    if not scenario.obstacles:
        return None
    arm = scenario.arm
    x = np.linspace(0.0, arm.L2, evaluate.STATIONS)
    phi = shapes_np(arm.modal_basis(), x)
    link1, link2 = _links(sim.theta, sim.eta, phi, x, arm.L1)
    tip = np.asarray(sim.tip)[:, None, :].astype(link1.dtype)
    r1, r2 = link_radii(scenario)
    shapes = evaluate.exact_shapes(scenario.obstacles)
    return evaluate.body_distances(shapes, (0.0, r1, r2), (tip, link1, link2), True)


def arm_clearance(scenario: Scenario, sim: Simulation) -> np.ndarray | None:
    """(T,) the whole arm's clearance (m) on the fine grid: both links, exact (the minimum of
    :func:`body_clearance` over obstacles and links)."""
    body = body_clearance(scenario, sim)
    return None if body is None else body[0][:, :, 1:].min(axis=(1, 2))


def contacts(t, sd, points, tol: float = evaluate.ARM_TOL, *,
             parts: tuple[str, ...] = PARTS, margins=None) -> tuple[Contact, ...]:
    """The intervals of ``t`` (T,) s in which a part is deeper than ``tol`` (m) in an obstacle.

    Args:
      t: (T,) grid instants, s; sd: (T, M, P) signed distances to the inflated obstacles, m,
        parts in the order of ``parts``; points: (T, M, P, 2) the parts' deepest points, m.
      parts: the P part names (default the two-link arm's :data:`~.records.PARTS`; a chain's
        :func:`~.records.part_names`).
      margins: (M,) the obstacles' margins, m (default 0): a contact is a touch of the obstacle
        itself, sd < −(margin + tol), and its depth is measured from the obstacle, not from the
        margin's edge (:func:`flexgps.planning.evaluate.obstacle_margins`).

    Returns:
      One :class:`~.records.Contact` per maximal run of consecutive inside instants, by start
      time (then obstacle, then part).
    """
    out = []
    sd = np.asarray(sd)
    if margins is not None:  # distances to the obstacles themselves
        sd = sd + np.asarray(margins, dtype=sd.dtype)[None, :, None]
    inside = sd < -tol  # NaN (a diverged simulation) counts as outside
    if inside.shape[2] != len(parts):
        raise ValueError(f"contacts: sd has {inside.shape[2]} parts, {len(parts)} names given")
    for m in range(inside.shape[1]):
        for p in range(inside.shape[2]):
            edges = np.diff(np.concatenate([[0], inside[:, m, p].astype(np.int8), [0]]))
            starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1) - 1
            for a, b in zip(starts, ends, strict=True):
                k = a + int(np.argmin(sd[a : b + 1, m, p]))
                out.append(
                    Contact(
                        obstacle=m,
                        part=parts[p],
                        start_s=float(t[a]),
                        end_s=float(t[b]),
                        depth_m=float(-sd[k, m, p]),
                        deepest_t_s=float(t[k]),
                        deepest_xy_m=(float(points[k, m, p, 0]), float(points[k, m, p, 1])),
                    )
                )
    return tuple(sorted(out, key=lambda c: (c.start_s, c.obstacle, parts.index(c.part))))


def clearance_record(grid_t, motion_end: float, body, link_radius,
                     margins=None) -> BodyClearance:
    """The :class:`~.records.BodyClearance` of a fine grid's distances, any number of links.

    Args:
      grid_t: (T,) grid instants, s; motion_end: the end of the motion t_{n−1}, s.
      body: ``(sd (T, M, 1 + n), points (T, M, 1 + n, 2))`` in m, parts tip then links 1 … n
        (:func:`body_clearance`, :func:`flexgps.planning.chain_judge.chain_body_clearance`).
      link_radius: (n,) the links' half-thickness, m.
      margins: (M,) the obstacles' margins, m (default 0): contacts are touches of the
        obstacles themselves (:func:`contacts`); the clearances stay to the inflated shapes.
    """
    sd, points = body
    lows = np.min(sd, axis=0)  # (M, 1 + n)
    n = lows.shape[1] - 1
    return BodyClearance(
        tip_m=tuple(float(v) for v in lows[:, 0]),
        links_m=tuple(tuple(float(v) for v in lows[:, 1 + j]) for j in range(n)),
        body_m=tuple(float(v) for v in np.min(lows[:, 1:], axis=1)),
        link_radius_m=tuple(float(r) for r in link_radius),
        stations=evaluate.STATIONS,
        span_s=(float(grid_t[0]), float(grid_t[-1])),
        motion_end_s=float(motion_end),
        contacts=contacts(grid_t, sd, points, parts=part_names(n), margins=margins),
    )


def check(scenario: Scenario, t, theta, targets, sampled_max_error: float):
    """Judge joint samples under the coupled model: ``(DynamicsCheck, warning lines)``.

    Args:
      scenario: the planned scenario (its arm, path, obstacles, deflection model, dynamics).
      t: (n,) sample times, s; theta: (n, 2) the plan's joint angles, rad.
      targets: (n, 2) the sampled desired path, m (after obstacle avoidance).
      sampled_max_error: the plan's sampled max tracking error, m (the far-above rule).
    """
    record, lines, _ = judge(scenario, t, theta, targets, sampled_max_error)
    return record, lines


def judge(scenario: Scenario, t, theta, targets, sampled_max_error: float, *, simulated=None):
    """:func:`check` and the simulation it judged: ``(DynamicsCheck, lines, Simulation)``.

    ``simulated``: :func:`simulate`'s ``(Simulation, note)`` of these same samples, when the
    caller has it already (the coupled planner reads its samples' deflection from it), so that
    the motion is not simulated twice.
    """
    t = np.asarray(t, dtype=float)
    with np.errstate(all="ignore"):  # a diverged simulation is reported, not raised
        sim, note = simulate(scenario, t, theta, targets) if simulated is None else simulated
        record, lines = _judge(scenario, t, sim, note, sampled_max_error)
    return record, lines, sim


def _judge(scenario: Scenario, t, sim: Simulation, note: str, sampled_max_error: float):
    opts, arm = scenario.dynamics, scenario.arm
    motion = in_motion(t, sim.t)
    settle = ~motion
    err = sim.error[motion]
    believed = planner_model_tip(scenario, sim)[motion] - sim.desired[motion]
    believed = np.linalg.norm(believed, axis=1)
    rate = np.abs(sim.theta_dot[:, 0] + sim.theta_dot[:, 1])
    omega1 = float(np.min(arm.natural_frequencies()))
    tip_clear = arm_clear = body_record = None
    body = body_clearance(scenario, sim)
    if body is not None:
        tip_clear = body[0][:, :, 0].min(axis=1)
        arm_clear = body[0][:, :, 1:].min(axis=(1, 2))
        body_record = clearance_record(sim.t, t[-1], body, link_radii(scenario),
                                       evaluate.obstacle_margins(scenario))
    worst = int(np.nanargmax(np.where(np.isfinite(err), err, np.inf)))
    record = DynamicsCheck(
        max_error_m=float(np.max(err)),
        rms_error_m=float(np.sqrt(np.mean(err**2))),
        max_error_t_s=float(sim.t[motion][worst]),
        max_error_between_samples_m=float(np.max(believed)),
        max_tip_deflection_m=float(np.max(np.abs(sim.w_tip))),
        residual_vibration_m=float(np.max(np.abs(sim.w_tip[settle]))) if settle.any() else None,
        peak_torque_Nm=tuple(float(v) for v in np.max(np.abs(sim.torque), axis=0)),
        max_link_rate_rad_s=float(np.max(rate)),
        omega1_rad_s=omega1,
        damping=tuple(float(z) for z in np.broadcast_to(arm.damping, (arm.modes,))),
        dt_s=float(sim.t[1] - sim.t[0]),
        settle_s=float(sim.t[-1] - t[-1]),
        jumps=opts.jumps,
        min_tip_clearance_m=None if tip_clear is None else float(np.min(tip_clear[motion])),
        min_arm_clearance_m=None if arm_clear is None else float(np.min(arm_clear[motion])),
        clearance=body_record,
    )
    lines = _diagnose(scenario, t, sim, record, sampled_max_error)
    return record, ([note] if note else []) + lines


def _diagnose(scenario, t, sim, r: DynamicsCheck, sampled: float) -> list[str]:
    """One line per way the plan is not good under the coupled model."""
    opts = scenario.dynamics
    if not np.all(np.isfinite(sim.eta)):
        return [
            "the coupled simulation diverged (non-finite deflection): the joint motion is "
            f"beyond the model, or the step {r.dt_s:.3g} s too coarse for the arm's modes "
            "([dynamics] dt)"
        ]
    lines = []
    far = max(opts.error_tolerance, FAR_RATIO * sampled)
    if r.max_error_m > far:
        lines.append(
            f"under the coupled model (ζ = {r.damping[0]:g}) the tip leaves the path by up to "
            f"{r.max_error_m:.3g} m (t = {r.max_error_t_s:g} s), {r.max_error_m / sampled:.3g}× "
            f"the sampled error {sampled:.3g} m: the planner's {scenario.deflection!r} "
            "deflection model does not hold for this motion"
        )
    if r.residual_vibration_m is not None and r.residual_vibration_m > opts.error_tolerance:
        lines.append(
            f"after the stop the tip vibrates by up to {r.residual_vibration_m:.3g} m (residual "
            f"vibration over the {r.settle_s:g} s settle, joints held, ζ = {r.damping[0]:g})"
        )
    if r.max_link_rate_rad_s > RATE_LIMIT * r.omega1_rad_s:
        lines.append(
            f"link 2 turns at up to {r.max_link_rate_rad_s:.3g} rad/s, above ω1/2 = "
            f"{RATE_LIMIT * r.omega1_rad_s:.3g} rad/s: outside the coupled model's valid range"
        )
    if r.max_tip_deflection_m > DEFLECTION_LIMIT * scenario.arm.L2:
        lines.append(
            f"the tip deflects by up to {r.max_tip_deflection_m:.3g} m, over "
            f"{DEFLECTION_LIMIT:.0%} of L2: a large deflection the linear modal model does not hold"
        )
    if r.clearance is not None and r.clearance.contacts:
        lines.append(contact_line(scenario, r.clearance.contacts))
    return lines


def describe_obstacle(obstacle) -> str:
    """A short name of an obstacle for a message: ``circle (0.6, 0.5) r 0.08 m``."""
    if isinstance(obstacle, obstacles.Circle):
        cx, cy = obstacle.center
        return f"circle ({cx:g}, {cy:g}) r {obstacle.radius:g} m"
    kind = "triangle" if isinstance(obstacle, obstacles.Triangle) else "polygon"
    return kind + " " + ", ".join(f"({x:g}, {y:g})" for x, y in obstacle.vertices)


def contact_line(scenario: Scenario, found: tuple[Contact, ...]) -> str:
    """The one line that says a plan collides: the first contact, its obstacle, the deepest."""
    first, deep = found[0], max(found, key=lambda c: c.depth_m)
    named = describe_obstacle(scenario.obstacles[first.obstacle])
    where = "" if deep is first else f" its {deep.part} in obstacle {deep.obstacle}"
    return (
        f"under the coupled model the arm enters an obstacle: first its {first.part} enters "
        f"obstacle {first.obstacle} ({named}) at t = {first.start_s:.4g} s; deepest{where} "
        f"by {deep.depth_m:.3g} m at t = {deep.deepest_t_s:.4g} s ({len(found)} contact "
        "interval(s) on the fine grid)"
    )


__all__ = [
    "DEFLECTION_LIMIT",
    "FAR_RATIO",
    "RATE_LIMIT",
    "arm_clearance",
    "body_clearance",
    "check",
    "clearance_record",
    "contact_line",
    "contacts",
    "fine_desired",
    "in_motion",
    "judge",
    "planner_model_tip",
    "simulate",
]
