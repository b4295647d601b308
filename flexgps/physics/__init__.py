"""Physics of the arm: modal analysis, the arm's parameters, deflection models, kinematics and the
coupled rigid–flexible dynamics (:func:`simulate`).

Knows nothing of optimisers or planning.
"""

from flexgps.physics import beam, deflection, dynamics, kinematics
from flexgps.physics.arm import Arm
from flexgps.physics.chain import Chain, Link
from flexgps.physics.dynamics import Simulation, simulate

__all__ = [
    "Arm", "Chain", "Link", "Simulation", "beam", "deflection", "dynamics", "kinematics",
    "simulate",
]
