"""Prandtl-Ishlinskii hysteresis: a weighted sum of play (backlash) operators.

``u_eff = k sum_i w_i play_{r_i}(v)``, thresholds ``r_i = linspace(0, r_max, n)``,
weights proportional to ``exp(-decay r_i / r_max)`` and summing to one. A play
of threshold r follows ``y = max(v - r, min(v + r, y_prev))``. ``k`` keeps the
full-range loop's span equal to ``u_max - u_min``. Exact and rate-independent.

Rate dependence (optional, ``rate_coefficient = c > 0``, the form of Ang, Khosla &
Riviere, IEEE/ASME Trans. Mechatronics 2007, with thresholds linear in the rate):
the thresholds become ``r_i (1 + c |dv/dt|)``, with ``dv/dt`` the slope of the input
between consecutive points ``spacing`` seconds apart, so loops widen with the input
rate and the operator tends to the rate-independent one as the rate goes to 0. A point
equal to the one before keeps the last rate, so a held input keeps its widened thresholds
until the input moves again (then they follow the new rate and the output may relax into
the narrower band: the model's own behaviour, not creep).
"""

from __future__ import annotations

import numpy as np

from ..linear import Array
from .base import Hysteresis


class PrandtlIshlinskii(Hysteresis):
    """Prandtl-Ishlinskii operator; see the module docstring.

    Parameters
    ----------
    n_plays
        number of play operators
    r_max
        largest threshold [V]
    decay
        weight decay rate [-]
    u_min, u_max
        the voltage range used for the normalisation [V]
    normalise
        rescale by ``k`` (else ``k = 1``)
    rate_coefficient
        c of the rate dependence [s/V] (0: rate-independent)
    spacing
        time between consecutive input points [s] (the rate's denominator)
    """

    def __init__(self, *, n_plays: int, r_max: float, decay: float, u_min: float,
                 u_max: float, normalise: bool = True, rate_coefficient: float = 0.0,
                 spacing: float = 1e-4) -> None:
        self.thresholds = np.linspace(0.0, r_max, n_plays)
        scale = r_max if r_max > 0 else 1.0
        weights = np.exp(-decay * self.thresholds / scale)
        self.weights = weights / weights.sum()
        span = u_max - u_min
        shrunk = float(self.weights @ np.maximum(span - 2.0 * self.thresholds, 0.0))
        self.gain = span / shrunk if normalise else 1.0
        self.rate_coefficient = float(rate_coefficient)
        self.spacing = float(spacing)
        super().__init__()

    def _reset_memory(self) -> None:
        self.plays = np.zeros_like(self.thresholds)
        self._rate = 0.0

    def path_monotone(self, v: Array) -> Array:
        v = np.asarray(v, dtype=float)
        if self.rate_coefficient > 0.0:
            return self._path_rate(v)
        if v[-1] >= self.v:
            y = np.maximum(self.plays[None, :], v[:, None] - self.thresholds[None, :])
        else:
            y = np.minimum(self.plays[None, :], v[:, None] + self.thresholds[None, :])
        self.v = float(v[-1])
        self.plays = y[-1].copy()
        out: Array = self.gain * (y @ self.weights)
        return out

    def _path_rate(self, v: Array) -> Array:
        """Point by point: the thresholds follow the rate of the segment ending at each
        point (a point equal to the previous one keeps the last rate)."""
        out = np.empty_like(v)
        y, prev, rate = self.plays, self.v, self._rate
        for k, vk in enumerate(v.tolist()):
            if vk != prev:
                rate = abs(vk - prev) / self.spacing
            r = self.thresholds * (1.0 + self.rate_coefficient * rate)
            y = np.maximum(vk - r, np.minimum(vk + r, y))
            out[k] = self.gain * float(y @ self.weights)
            prev = vk
        self.v, self.plays, self._rate = prev, y, rate
        return out
