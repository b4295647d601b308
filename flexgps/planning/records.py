"""The per-stage records of a :class:`~flexgps.Plan`: GA, pattern search, oracle, clearance,
and the coupled model's judgement.

Each stage of the planner reports into one record, so a new stage adds one field to ``Plan``.
Per-point arrays have leading axis n (path points); angles in rad, lengths in m.
"""

from __future__ import annotations

import dataclasses

import numpy as np


@dataclasses.dataclass(frozen=True)
class GAStage:
    """The GA's best per point, before the pattern search (paper eqs. 12–14).

    Attributes:
      theta: (n, 2) rad, the GA's best angles.
      error: (n,) m, their tracking error Ee.
      dj: (n,) rad², their joint displacement Dj from θ_{k−1} of the *final* plan's previous point.
      fitness: (n,) C1·Ee + C2·Dj of the GA's best (the whole path's, repeated, for whole-path).
      history_best: (n, G) best fitness per generation; history_mean: (n, G) mean fitness.
      generations: (n,) generations run; exit: (n,) the GA's exit reason per point.
    """

    theta: np.ndarray
    error: np.ndarray
    dj: np.ndarray
    fitness: np.ndarray
    history_best: np.ndarray
    history_mean: np.ndarray
    generations: np.ndarray
    exit: tuple[str, ...]


@dataclasses.dataclass(frozen=True)
class PatternSearchStage:
    """The pattern search's refinement per point (paper eq. 15).

    Attributes:
      iterations: (n,) polls run; evaluations: (n,) objective evaluations.
      exit: (n,) exit reason per point ('not_run' without the hybrid stage).
      improved: (n,) bool, the pattern search's result was kept (it lowered Ee).
    """

    iterations: np.ndarray
    evaluations: np.ndarray
    exit: tuple[str, ...]
    improved: np.ndarray


@dataclasses.dataclass(frozen=True)
class OracleCheck:
    """The plan against the exact two-link IK (DESIGN §2).

    Attributes:
      gap: (n,) rad, joint-space distance of θ_k to the nearest exact IK branch.
      branch: (n,) int, that branch (index into ``kinematics.BRANCH_NAMES``).
      flips: how many times the branch changes along the path.
    """

    gap: np.ndarray
    branch: np.ndarray
    flips: int


@dataclasses.dataclass(frozen=True)
class Clearance:
    """Obstacle clearances (m, min signed distance to all inflated obstacles; < 0 inside).

    Attributes:
      moved: (n,) bool, path points moved by the paper's push-out.
      path: (n,) the desired path's clearance; None without obstacles.
      tip: (n,) the achieved tip's; None without obstacles.
      arm: (n,) the whole arm's (both links, link 2 deflected); None without obstacles.
      collisions: interior instants k where the arm is inside an obstacle itself (beyond its
        margin, by more than 1 µm; :func:`flexgps.planning.evaluate.collision_depth`).
      body: (n, M, 2) per obstacle (M, the scenario's order) and link (link 1, link 2): the
        exact signed distance of the link's segment / deflected polyline minus its
        ``link_radius`` (:func:`flexgps.geometry.body_clearances`); ``arm`` is its minimum over
        the last two axes. None without obstacles.
    """

    moved: np.ndarray
    path: np.ndarray | None
    tip: np.ndarray | None
    arm: np.ndarray | None
    collisions: np.ndarray
    body: np.ndarray | None = None


def part_names(links: int) -> tuple[str, ...]:
    """The parts a contact names for an arm of ``links`` links: 'tip', 'link 1', …, 'link n'."""
    return ("tip", *(f"link {j + 1}" for j in range(links)))


#: The parts of the two-link arm, in the order of :attr:`BodyClearance.parts`.
PARTS = part_names(2)


@dataclasses.dataclass(frozen=True)
class Contact:
    """One interval of the judge's fine grid in which a part of the arm is inside an obstacle.

    Attributes:
      obstacle: index into ``scenario.obstacles``.
      part: 'tip' or 'link j' (j = 1 … n, :func:`part_names`; the two-link arm's :data:`PARTS`).
      start_s, end_s: the first and last grid instants inside the obstacle itself (deeper
        than 1 µm past its margin), s.
      depth_m: the deepest penetration of the obstacle itself in the interval, m (> 0; link
        radius included, margin not: a part in the margin band is no contact).
      deepest_t_s: when it is deepest, s; deepest_xy_m: (x, y) of that deepest point of the
        part (its centre line), m.
    """

    obstacle: int
    part: str
    start_s: float
    end_s: float
    depth_m: float
    deepest_t_s: float
    deepest_xy_m: tuple[float, float]


@dataclasses.dataclass(frozen=True)
class BodyClearance:
    """The tip and the whole body per obstacle on the coupled judge's fine grid (DESIGN §11).

    Exact geometry (:mod:`flexgps.geometry._body`): a rigid link is the segment from its joint
    to its end, a flexible link the polyline through ``stations`` points of its deflected curve
    w(x, t) = φ(x)·η(t), each thickened by its ``link_radius``; obstacles as they are (a
    triangle as its polygon), inflated by their margins. Over the whole grid, the motion and
    the settle (joints held, the links still vibrating): the arm is there in both. Per-obstacle
    tuples are in the scenario's obstacle order; signed distances in m, < 0 inside. The
    two-link arm has n = 2 links (link 1 rigid, link 2 flexible), a chain n >= 2.

    Attributes:
      tip_m: smallest signed distance of the tip point (no radius) per obstacle (M,).
      links_m: per link j = 1 … n, its smallest signed distance per obstacle: n tuples of M.
      body_m: the minimum over the links per obstacle (M,).
      link_radius_m: (n,) each link's half-thickness used, m.
      stations: vertices of a flexible link's polyline.
      span_s: (first, last) grid instant, s; motion_end_s: the end of the motion t_{n−1}, s.
      contacts: every interval of contact with an obstacle itself (:class:`Contact`), by
        start time; () when clear. A clearance between −margin and 0 is the margin used up,
        not a contact.
    """

    tip_m: tuple[float, ...]
    links_m: tuple[tuple[float, ...], ...]
    body_m: tuple[float, ...]
    link_radius_m: tuple[float, ...]
    stations: int
    span_s: tuple[float, float]
    motion_end_s: float
    contacts: tuple[Contact, ...]

    @property
    def link1_m(self) -> tuple[float, ...]:
        """Link 1's smallest signed distance per obstacle (M,), m (``links_m[0]``)."""
        return self.links_m[0]

    @property
    def link2_m(self) -> tuple[float, ...]:
        """Link 2's smallest signed distance per obstacle (M,), m (``links_m[1]``)."""
        return self.links_m[1]

    @property
    def parts(self) -> tuple[str, ...]:
        """The parts in the judge's order: 'tip', 'link 1', …, 'link n' (:func:`part_names`)."""
        return part_names(len(self.links_m))


@dataclasses.dataclass(frozen=True)
class DynamicsCheck:
    """The plan under the coupled rigid–flexible model on the fine grid (DESIGN §9).

    Errors are over the motion [t_0, t_{n−1}]; the settle phase (joints held) gives the
    residual vibration. Clearances (m, < 0 inside) are against the exact obstacle shapes
    (:func:`flexgps.planning.evaluate.exact_shapes`), over the motion.

    Attributes:
      max_error_m, rms_error_m: the coupled tip's distance to the desired path, m.
      max_error_t_s: where the coupled error peaks, s.
      max_error_between_samples_m: the error on the same grid under the planner's own
        deflection model (the time law's θ(t) with its w(L2, t)), m: what the samples miss.
      max_tip_deflection_m: peak |w(L2)| under the coupled model, motion and settle, m.
      residual_vibration_m: peak |w(L2)| during the settle time, m (None without one).
      peak_torque_Nm: (τ1, τ2) peak |torque| per joint, N·m (finite parts, jumps excluded).
      max_link_rate_rad_s: peak |θ̇1 + θ̇2|, rad/s; omega1_rad_s: ω1 of link 2, rad/s.
      damping: the modal ζ used, one per mode; dt_s: the grid step, s; settle_s: the settle
        time, s; jumps: whether the velocity jumps at the start and the stop were applied.
      min_tip_clearance_m, min_arm_clearance_m: the tip's and the whole arm's (every link, the
        flexible ones as they really bend) smallest clearance on the grid over the motion, m;
        None without obstacles.
      clearance: per obstacle and part, motion and settle, with the contacts
        (:class:`BodyClearance`); None without obstacles.
    """

    max_error_m: float
    rms_error_m: float
    max_error_t_s: float
    max_error_between_samples_m: float
    max_tip_deflection_m: float
    residual_vibration_m: float | None
    peak_torque_Nm: tuple[float, ...]
    max_link_rate_rad_s: float
    omega1_rad_s: float
    damping: tuple[float, ...]
    dt_s: float
    settle_s: float
    jumps: bool
    min_tip_clearance_m: float | None
    min_arm_clearance_m: float | None
    clearance: BodyClearance | None = None


@dataclasses.dataclass(frozen=True)
class InversionStage:
    """The coupled planner's whole-trajectory inversion (:mod:`flexgps.planning.inversion`).

    Attributes:
      iterations: accepted Levenberg–Marquardt steps; rejected: damped steps retried.
      exit: why it stopped ('cost_tolerance' is convergence; 'max_iterations', 'no_descent',
        'non_finite' are not).
      cost0, cost: the objective J at the rigid start plan (1 by construction, unless C1 = 0
        or 1 changes the terms) and at the result; history: (max_iterations + 1,) J per step.
      start_max_error_m: the rigid start plan's coupled error over the motion, m;
        start_residual_vibration_m: its residual vibration, m (None without a settle).
      step_fraction: the fraction α of the solver's step kept by the acceptance step (1: all
        of it; 0: the start plan, when every fraction raised its largest error during the
        motion or after it; see :func:`flexgps.planning.inversion._accept`).
      time_s: wall time of the inversion (compile included on a first call), s.
    """

    iterations: int
    rejected: int
    exit: str
    cost0: float
    cost: float
    history: np.ndarray
    start_max_error_m: float
    start_residual_vibration_m: float | None
    step_fraction: float = 1.0
    time_s: float = 0.0
