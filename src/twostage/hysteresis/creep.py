"""Logarithmic creep of a piezo stack, realised by a chain of relaxation elements.

Stack makers give creep as ``x(t) = x(t0) (1 + gamma log10(t / t0))`` after a voltage
step: 1-2 % of the step per decade of time. A logarithm has no finite state, so the
operator sums first-order relaxations with time constants one decade apart,
``tau_i = tau_min 10^i``, i = 0 .. decades - 1, all of weight ``gamma``:

    u_out = w + gamma sum_i y_i,    tau_i y_i' = w - y_i,

``w`` the hysteresis operator's output. After a step of ``w`` at t = 0,
``u_out(t) = w (1 + gamma sum_i (1 - exp(-t / tau_i)))``, whose slope per decade of t,
``gamma ln(10) sum_i (t / tau_i) exp(-t / tau_i)``, averages exactly ``gamma`` over a
decade (the integral of ``ln(10) 10^y exp(-10^y)`` over all y is 1) and ripples by
about +-8 % around it, between ``tau_min`` and ``tau_min 10^(decades - 1)``; beyond the
slowest element creep stops, at ``w (1 + gamma decades)``. Each element is integrated
exactly for an input linear between the points (first-order hold), as the plant
integrates eq. (8).
"""

from __future__ import annotations

import numpy as np

from ..linear import Array

#: Steps per matrix product of :meth:`Creep.path` (a sample's substeps fit in one).
_PIECE = 64


class Creep:
    """The creep operator; see the module docstring.

    Parameters
    ----------
    gamma
        creep per decade [-]
    tau_min
        fastest time constant [s]
    decades
        number of elements
    spacing
        time between consecutive points of :meth:`path` [s]
    """

    def __init__(self, *, gamma: float, tau_min: float, decades: int, spacing: float) -> None:
        self.gamma = float(gamma)
        self.tau = tau_min * 10.0 ** np.arange(decades)
        h = float(spacing)
        self.spacing = h
        e = np.exp(-h / self.tau)
        a = 1.0 - e
        self._e, self._a, self._c = e, a, (h - self.tau * a) / h
        self._cache: dict[int, Array] = {}
        self.reset()

    def _step_map(self, n: int) -> Array:
        """The ``(n + D, D + n + 1)`` matrix taking ``[y; w_0..w_n]`` (the D elements and a
        piece of n steps) to ``[u_out_1 - w_1 .. u_out_n - w_n; y_n]``, cached by ``n``.

        The recursion ``y_(k+1) = e y_k + a w_k + c (w_(k+1) - w_k)`` unrolled: element d at
        step k is ``e^k y + sum_(m<k) e^(k-1-m) ((a - c) w_m + c w_(m+1))``, and
        ``u_out_k = w_k + gamma sum_d y_(d,k)``.
        """
        if n not in self._cache:
            D = len(self.tau)
            k = np.arange(1, n + 1)
            powers = self._e[:, None] ** k[None, :]                       # (D, n): e^k
            lag = k[:, None] - 1 - np.arange(n)[None, :]                   # (n, n): k-1-m
            lower = np.where(lag[None] >= 0, self._e[:, None, None] ** np.maximum(lag, 0)[None],
                             0.0)                                           # (D, n, n)
            drive = np.zeros((D, n, n + 1))                                 # (D, n, n + 1)
            drive[:, :, :-1] += (self._a - self._c)[:, None, None] * lower
            drive[:, :, 1:] += self._c[:, None, None] * lower
            out = np.zeros((n + D, D + n + 1))
            out[:n, :D] = self.gamma * powers.T
            out[:n, D:] = self.gamma * drive.sum(axis=0)
            out[n:, :D] = np.diag(powers[:, -1])
            out[n:, D:] = drive[:, -1, :]
            self._cache[n] = out
        return self._cache[n]

    def reset(self) -> None:
        """No creep history: every element at 0."""
        self.y = np.zeros_like(self.tau)

    def path(self, w: Array) -> Array:
        """Outputs at points ``spacing`` apart, ``w[0]`` at the current time [V].

        ``w[0]`` must equal the last point of the previous call (the input is continuous);
        the elements move to the last point. The recursion is one matrix product per
        piece of at most :data:`_PIECE` steps (:meth:`_step_map`; a sample's substeps are
        one piece).
        """
        w = np.asarray(w, dtype=float)
        out = np.empty_like(w)
        out[0] = w[0] + self.gamma * float(self.y.sum())
        D = len(self.tau)
        for start in range(0, len(w) - 1, _PIECE):
            piece = w[start:start + _PIECE + 1]
            n = len(piece) - 1
            z = self._step_map(n) @ np.concatenate((self.y, piece))
            out[start + 1:start + 1 + n] = piece[1:] + z[:n]
            self.y = z[n:n + D]
        return out
