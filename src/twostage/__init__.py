"""twostage: control of two-stage (DC motor + piezo stack) brake and clutch actuators.

Neelakantan et al.'s two-stage actuator and its model predictive control:
rig parameters (:class:`RigParams`), the paper's MPC (:class:`MPC`), plants
with hysteresis and an amplifier limit, a readable closed-loop simulator
(:func:`simulate`), and the whole engagement -- DC motor, self-locking screw,
contact detection and the supervisor (:func:`simulate_engagement`); your own controller
joins them through the :class:`Controller` protocol.
"""

from ._version import __version__
from .control import MPC, ControlLaw, OpenLoop, Supervisor, design_mpc
from .control.plugin import Controller, StateEstimate
from .errors import DataError, ParameterError, ScenarioError, TwostageError
from .linear import ForceModel
from .params import RigParams, dumps_toml, load_toml, loads_toml
from .sim import (
    EngagementResult,
    PowerLoss,
    SimResult,
    references,
    simulate,
    simulate_engagement,
    simulate_engagements,
)

__all__ = [
    "MPC", "ControlLaw", "Controller", "DataError", "EngagementResult", "ForceModel", "OpenLoop",
    "ParameterError", "PowerLoss", "RigParams", "ScenarioError", "SimResult", "StateEstimate",
    "Supervisor", "TwostageError",
    "__version__", "design_mpc", "dumps_toml", "load_toml", "loads_toml", "references",
    "simulate", "simulate_engagement", "simulate_engagements",
]
