"""Closed-loop simulation: references, the force-phase loop, whole engagements, results."""

from . import references
from .engage import (
    EngagementResult,
    PowerLoss,
    SensorFault,
    simulate_engagement,
    simulate_engagements,
)
from .loop import make_plant, simulate
from .result import SimResult

__all__ = ["EngagementResult", "PowerLoss", "SensorFault", "SimResult", "make_plant",
           "references", "simulate", "simulate_engagement", "simulate_engagements"]
