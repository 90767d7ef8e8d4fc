"""Prandtl-Ishlinskii hysteresis: a weighted sum of play (backlash) operators.

``u_eff = k sum_i w_i play_{r_i}(v)``, thresholds ``r_i = linspace(0, r_max, n)``,
weights proportional to ``exp(-decay r_i / r_max)`` and summing to one. A play
of threshold r follows ``y = max(v - r, min(v + r, y_prev))``. ``k`` keeps the
full-range loop's span equal to ``u_max - u_min``. Exact and rate-independent.
"""

from __future__ import annotations

import numpy as np

from ..linear import Array
from .base import Hysteresis


class PrandtlIshlinskii(Hysteresis):
    """Prandtl-Ishlinskii operator; see the module docstring.

    Parameters
    ----------
    n_plays : number of play operators
    r_max : largest threshold [V]
    decay : weight decay rate [-]
    u_min, u_max : the voltage range used for the normalisation [V]
    normalise : rescale by ``k`` (else ``k = 1``)
    """

    def __init__(self, *, n_plays: int, r_max: float, decay: float, u_min: float,
                 u_max: float, normalise: bool = True) -> None:
        self.thresholds = np.linspace(0.0, r_max, n_plays)
        scale = r_max if r_max > 0 else 1.0
        weights = np.exp(-decay * self.thresholds / scale)
        self.weights = weights / weights.sum()
        span = u_max - u_min
        shrunk = float(self.weights @ np.maximum(span - 2.0 * self.thresholds, 0.0))
        self.gain = span / shrunk if normalise else 1.0
        super().__init__()

    def _reset_memory(self) -> None:
        self.plays = np.zeros_like(self.thresholds)

    def path(self, v: Array) -> Array:
        v = np.asarray(v, dtype=float)
        if v[-1] >= self.v:
            y = np.maximum(self.plays[None, :], v[:, None] - self.thresholds[None, :])
        else:
            y = np.minimum(self.plays[None, :], v[:, None] + self.thresholds[None, :])
        self.v = float(v[-1])
        self.plays = y[-1].copy()
        out: Array = self.gain * (y @ self.weights)
        return out
