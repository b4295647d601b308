"""flexgps's coupled model against an independent nonlinear flexible multibody code (Exudyn).

What is compared. A fast rest-to-rest move of the paper's arm (DESIGN §9): both joints follow the
minimum-jerk law s(τ) = 10τ³ − 15τ⁴ + 6τ⁵ over T = 1.2 s (θ1 = a1·s, θ2 = a2·s), then hold for
0.3 s; ζ = 0 in both codes, horizontal plane, no gravity. The joints are prescribed (stiff
servos), so the comparison is of the flexible link's response only: the tip deflection w(t)
along link 2's left normal n(θ) = (−sin θ, cos θ), θ = θ1 + θ2, over the move and the settle.

flexgps: 4 clamped-free assumed modes of an inextensible Euler–Bernoulli link, equations of
motion to second order in the modal coordinates (with the geometric stiffness of the axial force
from the foreshortening, centrifugal and base-acceleration parts: flexgps.physics._energy), RK4
at dt = 0.5 ms, the joint samples (61 over the move) joined by the not-a-knot cubic law.

Exudyn (1.13, an independent C++ engine): link 2 as 16 planar ANCF cable elements
(``ObjectANCFCable2D``: absolute nodal coordinates, exact nonlinear kinematics, large
displacements and rotations, Euler–Bernoulli bending EI with no rotary inertia like flexgps,
axial stiffness EA = 1e5·EI/L2² ≈ 4.4e5 N as the inextensible limit). The clamp is prescribed
exactly: the first node's four coordinates (position L1(cos θ1, sin θ1) and slope (cos θ, sin θ))
follow the analytic law by ``ObjectConnectorCoordinate`` with an offset user function. Implicit
generalized-α with spectral radius 1 (no numerical damping), 3000 fixed steps (dt = 0.5 ms;
Newton failure is an error, no step adaptation). Measured in the clamp's rotating frame:
w = (p_tip − p_J2)·n(θ), the same quantity as flexgps's w_tip = Σφ̂_i(L2)η_i (the foreshortening
moves the tip along the link, not along n).

Measured (relative to max|w| of the Exudyn run, on this machine), reference 32 elements,
dt = 0.25 ms, EA = 1e5·EI/L2²:

    Exudyn, full move (a1, a2) = (0.5, 1.0) rad, peak 59.6 mm (w/L2 = 8 %):
      16 vs 32 elements (dt 0.25 ms) 3e-6;   dt 0.5 vs 0.25 ms (16 el.) 2.7e-5;
      EA 1e5 vs 1e6 ·EI/L2² 2.8e-5 (1e4: 1.0e-4; 1e3: 1.1e-3);
      8 elements at EA 1e5 (dt 0.5 ms) are 1e-4 off (membrane locking), hence 16.
    Exudyn, quarter move (0.125, 0.25) rad, peak 15.3 mm: the same or smaller (≤ 2.7e-5).
    flexgps's own numerics: dt/2 1e-5, 6 modes 1.8e-5, 121 samples 2e-5.

    flexgps − Exudyn:  full 2.93e-3,  half 8.4e-4,  quarter 2.0e-4  (peaks 59.6, 30.1, 15.3 mm),
    i.e. ≈ 0.5·(w_peak/L2)² in all three (0.46, 0.52, 0.50): the difference grows as the square
    of the amplitude, the third-order geometric terms that flexgps drops (a linear-order error
    would be a constant fraction). The linear model without the axial stiffening (DESIGN §9's
    η̈ + (ω² − θ̇²)η = …, integrated separately with SciPy) is 5.1e-2 (full) and 3.3e-3 (quarter)
    off; with the stiffening that same SciPy model is 2.6e-5 from flexgps.

DESIGN §9 states 0.02–0.12 %: that is the quarter-to-half-amplitude range here; the full move of
this test (θ2 by 1 rad in 1.2 s) is 0.29 %.

Tolerance: max|w_flexgps − w_Exudyn| <= (0.6·(w_peak/L2)² + 1e-4)·max|w_Exudyn|, i.e. the
measured nonlinearity law with its coefficient raised from 0.46–0.52 to 0.6, plus 1e-4 for the
numerics of both codes (measured ≤ 2.7e-5 + 2.8e-5 + 2e-5, about 1.5× that). It is 3.9e-3 for
the full move (measured 2.9e-3) and 3.5e-4 for the quarter move (measured 2.0e-4): both well
below the unstiffened model's 5.1e-2 and 3.3e-3.
"""

from __future__ import annotations

import contextlib
import math

import exudyn as exu
import numpy as np
import pytest
from exudyn.itemInterface import (
    MarkerNodeCoordinate,
    NodePoint2DSlope1,
    NodePointGround,
    ObjectANCFCable2D,
    ObjectConnectorCoordinate,
    SensorNode,
)

from flexgps.physics import dynamics
from flexgps.physics.arm import Arm

ARM = Arm(modes=4, damping=0.0)
L1, L2, EI, RHO = ARM.L1, ARM.L2, ARM.EI, ARM.rho
DURATION, SETTLE = 1.2, 0.3
SAMPLES = 61  # joint samples over the move (the spline reproduces the quintic to ~2e-5 in w)
DT = 5e-4  # both codes: flexgps's RK4 step (ω4·dt = 0.24) and Exudyn's step, on one grid
ELEMENTS = 16
AXIAL = 1e5 * EI / L2**2  # EA, N: the inextensible limit (module docstring)

#: Amplitudes (a1, a2) in rad: the full move and a quarter of it.
MOVES = {"full": (0.5, 1.0), "quarter": (0.125, 0.25)}

#: The tolerance law (module docstring): the measured 0.46–0.52·(w_peak/L2)² + both codes' numerics.
NONLINEAR, NUMERICS = 0.6, 1e-4


def _min_jerk(t):
    """s(t/T) of the quintic rest-to-rest law, 0 before and 1 after the move (numpy)."""
    tau = np.clip(np.asarray(t, dtype=np.float64) / DURATION, 0.0, 1.0)
    return tau**3 * (10.0 - 15.0 * tau + 6.0 * tau**2)


def _flexgps(move):
    """(t, w_tip) of flexgps on its fine grid (dt = DT)."""
    a1, a2 = move
    t = np.linspace(0.0, DURATION, SAMPLES)
    s = _min_jerk(t)
    theta = np.stack([a1 * s, a2 * s], axis=-1)
    sim = dynamics.simulate(ARM, t, theta, dt=DT, settle=SETTLE, jumps=True)
    return np.asarray(sim.t), np.asarray(sim.w_tip)


def _exudyn(move):
    """(t, w) of the ANCF link with its clamp prescribed, every step (module docstring)."""
    a1, a2 = move

    def clamp(t):
        """Displacements of the clamp node's (x, y, ∂x/∂s, ∂y/∂s) from the reference (θ = 0)."""
        tau = min(max(t / DURATION, 0.0), 1.0)
        s = tau**3 * (10.0 - 15.0 * tau + 6.0 * tau**2)
        th1, th = a1 * s, (a1 + a2) * s
        return (
            L1 * math.cos(th1) - L1,
            L1 * math.sin(th1),
            math.cos(th) - 1.0,
            math.sin(th),
        )

    system = exu.SystemContainer()
    mbs = system.AddSystem()
    h = L2 / ELEMENTS
    nodes = [
        mbs.AddNode(NodePoint2DSlope1(referenceCoordinates=[L1 + i * h, 0.0, 1.0, 0.0]))
        for i in range(ELEMENTS + 1)
    ]
    for i in range(ELEMENTS):
        mbs.AddObject(
            ObjectANCFCable2D(
                length=h,
                massPerLength=RHO,
                bendingStiffness=EI,
                axialStiffness=AXIAL,
                nodeNumbers=[nodes[i], nodes[i + 1]],
            )
        )
    ground = mbs.AddNode(NodePointGround(referenceCoordinates=[0.0, 0.0, 0.0]))
    fixed = mbs.AddMarker(MarkerNodeCoordinate(nodeNumber=ground, coordinate=0))
    for k in range(4):  # q_k(clamp node) − 0 = clamp(t)[k]
        marker = mbs.AddMarker(MarkerNodeCoordinate(nodeNumber=nodes[0], coordinate=k))
        mbs.AddObject(
            ObjectConnectorCoordinate(
                markerNumbers=[fixed, marker],
                offsetUserFunction=lambda _mbs, t, _item, _offset, k=k: clamp(t)[k],
            )
        )
    sensor = mbs.AddSensor(
        SensorNode(
            nodeNumber=nodes[-1],
            outputVariableType=exu.OutputVariableType.Position,
            storeInternal=True,
            writeToFile=False,
        )
    )
    mbs.Assemble()

    settings = exu.SimulationSettings()
    settings.timeIntegration.endTime = DURATION + SETTLE
    settings.timeIntegration.numberOfSteps = round((DURATION + SETTLE) / DT)
    settings.timeIntegration.generalizedAlpha.spectralRadius = 1.0
    settings.timeIntegration.adaptiveStep = False  # fixed steps; a Newton failure raises
    # Newton's residual tolerance, N: 1e-9 is below what the stiff axial terms allow (the solve
    # fails), 1e-8 changes w by 3e-9 of its peak; 1e-7 keeps a decade from failure
    settings.timeIntegration.newton.absoluteTolerance = 1e-7
    settings.timeIntegration.verboseMode = 0
    settings.solution.file.write = False
    settings.solution.sensors.writePeriod = 0.0  # every step
    settings.show.computationTime = False
    settings.show.statistics = False
    mbs.SolveDynamic(settings)

    data = np.asarray(mbs.GetSensorStoredData(sensor))
    t, tip = data[:, 0], data[:, 1:3]
    s = _min_jerk(t)
    th1, th = a1 * s, (a1 + a2) * s
    joint2 = np.stack([L1 * np.cos(th1), L1 * np.sin(th1)], axis=-1)
    normal = np.stack([-np.sin(th), np.cos(th)], axis=-1)
    return t, np.sum((tip - joint2) * normal, axis=-1)


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """{move: (t, w_flexgps, w_exudyn)} on the common grid; Exudyn silent, writing no files."""
    workdir = tmp_path_factory.mktemp("exudyn")
    console = exu.config.printToConsole
    exu.config.printToConsole = False
    try:
        with contextlib.chdir(workdir):
            out = {}
            for name, move in MOVES.items():
                t_f, w_f = _flexgps(move)
                t_e, w_e = _exudyn(move)
                np.testing.assert_allclose(t_e, t_f, rtol=0.0, atol=1e-9)  # one grid
                out[name] = (t_f, w_f, w_e)
    finally:
        exu.config.printToConsole = console
    assert not any(workdir.iterdir()), "Exudyn wrote files"
    return out


@pytest.mark.parametrize("name", list(MOVES))
def test_tip_deflection_matches_exudyn(runs, name):
    _, w_f, w_e = runs[name]
    peak = np.max(np.abs(w_e))
    assert 0.01 < peak < 0.07  # a few cm: the regime the tolerance law was measured in
    tol = NONLINEAR * (peak / L2) ** 2 + NUMERICS
    error = np.max(np.abs(w_f - w_e)) / peak
    assert error <= tol, f"{name}: max|Δw| = {error:.3e} of the peak > {tol:.3e}"


@pytest.mark.parametrize("name", list(MOVES))
def test_peak_instants_match_exudyn(runs, name):
    """Both lobes (lag while accelerating, w < 0; overshoot while braking, w > 0) peak at the same
    instant to 2 ms (0.4 % of mode 1's 454 ms period; measured: within one 0.5 ms step)."""
    t, w_f, w_e = runs[name]
    for pick in (np.argmin, np.argmax):
        assert abs(t[pick(w_f)] - t[pick(w_e)]) <= 2e-3
    assert t[np.argmin(w_e)] < DURATION / 2 < t[np.argmax(w_e)]
    assert w_e.min() < 0.0 < w_e.max()


def test_difference_grows_as_the_square_of_the_amplitude(runs):
    """Four times the amplitude, sixteen times the relative difference in an exact-to-second-order
    model (measured 14); an error of linear order would keep the ratio near 1."""
    ratio = []
    for name in ("full", "quarter"):
        _, w_f, w_e = runs[name]
        ratio.append(np.max(np.abs(w_f - w_e)) / np.max(np.abs(w_e)))
    assert ratio[0] / ratio[1] > 8.0
