"""Closed-loop simulation: references, the force-phase loop, whole engagements, results."""

from . import references
from .engage import EngagementResult, SensorFault, simulate_engagement
from .loop import make_plant, simulate
from .result import SimResult

__all__ = ["EngagementResult", "SensorFault", "SimResult", "make_plant", "references",
           "simulate", "simulate_engagement"]
