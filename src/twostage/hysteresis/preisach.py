"""The discrete Preisach operator the paper names: a triangular grid of relays.

Each relay (hysteron) ``R_{alpha, beta}`` with ``alpha > beta`` switches to +1 when the
input reaches ``alpha`` and to -1 when it falls to ``beta``, and keeps its state in
between. With ``n = n_levels`` and ``d = (u_max - u_min) / n``: ``alpha_i = u_min +
(i + 1) d``, ``beta_j = u_min + j d``, ``0 <= j <= i < n`` (``n (n + 1) / 2`` relays), with
weights ``mu = exp(-(alpha - beta)^2 / (2 (width span)^2))`` normalised to sum to one.

``P[v] = sum mu s`` lies in [-1, 1]; the operator is
``u_eff = (1 - share) v + share (mid + span / 2 P[v] - c0)``, ``mid`` and ``span`` those of
``[u_min, u_max]``, so the full-range loop runs from u_min to u_max, and ``c0`` makes
``u_eff = 0`` in the initial state: the input came up from u_min to 0 V (relays with
``alpha <= 0`` up). It has the Preisach model's wiping-out and congruency properties:
minor loops close (tested). The hysteretic part is a staircase of ``n`` steps per
major branch; the reversible part ``(1 - share) v`` keeps the operator strictly
increasing along any monotone input.
"""

from __future__ import annotations

import numpy as np

from ..linear import Array
from .base import Hysteresis


class Preisach(Hysteresis):
    """Discrete Preisach operator; see the module docstring.

    Parameters
    ----------
    n_levels
        switching levels over [u_min, u_max]
    share
        hysteretic share [-]
    width
        weight spread across ``alpha - beta``, as a fraction of the span [-]
    u_min, u_max
        the input range [V]
    """

    def __init__(self, *, n_levels: int, share: float, width: float, u_min: float,
                 u_max: float) -> None:
        span = u_max - u_min
        d = span / n_levels
        i, j = np.tril_indices(n_levels)
        self.alpha = u_min + (i + 1) * d
        self.beta = u_min + j * d
        mu = np.exp(-((self.alpha - self.beta) ** 2) / (2.0 * (width * span) ** 2))
        self.mu = mu / mu.sum()
        self.share = float(share)
        self.mid, self.half = 0.5 * (u_min + u_max), 0.5 * span
        initial = np.where(self.alpha <= 0.0, 1.0, -1.0)
        self.c0 = self.mid + self.half * float(self.mu @ initial)
        self._initial = initial
        super().__init__()

    def _reset_memory(self) -> None:
        self.states = self._initial.copy()

    def path_monotone(self, v: Array) -> Array:
        v = np.asarray(v, dtype=float)
        if v[-1] >= self.v:
            s = np.where(v[:, None] >= self.alpha[None, :], 1.0, self.states[None, :])
        else:
            s = np.where(v[:, None] <= self.beta[None, :], -1.0, self.states[None, :])
        self.v = float(v[-1])
        self.states = s[-1].copy()
        out: Array = (1.0 - self.share) * v + self.share * (
            self.mid + self.half * (s @ self.mu) - self.c0)
        return out
