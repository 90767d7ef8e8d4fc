"""The run's settings: the plant kind, the substeps, the seed."""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from .schema import _Section, _spec


@dataclass(frozen=True, kw_only=True)
class SimulationParams(_Section):
    """How the plant is simulated."""

    section: ClassVar[str] = "simulation"
    plant: str = _spec("hysteretic", "", None, None,
                       "'hysteretic' (amplifier, hysteresis, noise) or "
                       "'linear' (exact ZOH of eq. 8)",
                       choices=("hysteretic", "linear"))
    substeps: int = _spec(10, "", 1, 10000, "integration substeps per control sample")
    motor_substeps: int = _spec(20, "", 1, 10000,
                                "motor integration substeps per control sample")
    seed: int = _spec(0, "", 0, 2**63 - 1, "seed of the sensor noise generators")
