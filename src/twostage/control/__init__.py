"""Controllers (``reset()`` and ``step(x_meas, r_preview) -> u``) and the engagement supervisor."""

from .law import ControlLaw, MPCDesign, design_mpc
from .mpc import MPC, NonFiniteInput
from .openloop import OpenLoop
from .supervisor import Fault, Supervisor, Transition

__all__ = ["MPC", "ControlLaw", "MPCDesign", "NonFiniteInput", "OpenLoop", "Fault",
           "Supervisor", "Transition", "design_mpc"]
