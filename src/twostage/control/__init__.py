"""Controllers (``reset()`` and ``step(x_meas, r_preview) -> u``) and the engagement supervisor."""

from .mpc import MPC, MPCDesign, NonFiniteInput, design_mpc
from .openloop import OpenLoop
from .supervisor import Fault, Supervisor, Transition

__all__ = ["MPC", "MPCDesign", "NonFiniteInput", "OpenLoop", "Fault", "Supervisor",
           "Transition", "design_mpc"]
