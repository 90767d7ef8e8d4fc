"""High-voltage amplifier: output rails and a slew-rate limit.

A linear piezo amplifier with peak output current ``I_max`` charges the
stack capacitance ``C`` at most at ``dv/dt = I_max / C``; that is its
large-signal slew-rate limit (``docs/parameters.md`` derives the default
0.2 A into 5 uF = 4e4 V/s). Its small-signal bandwidth (tens of kHz) is far
above the 1 kHz control rate and is not modelled. Within a control sample
the commanded voltage is held, so the output moves monotonically towards it.
"""

from __future__ import annotations

import math

import numpy as np

from ..linear import Array


class Amplifier:
    """Slew-rate-limited amplifier between rails ``[u_min, u_max]``.

    Parameters
    ----------
    slew_rate
        output slew-rate limit [V/s]; ``inf`` for an ideal amplifier
    u_min, u_max
        output rails [V]
    """

    def __init__(self, *, slew_rate: float, u_min: float, u_max: float) -> None:
        self.slew_rate = float(slew_rate)
        self.u_min, self.u_max = float(u_min), float(u_max)
        self.v = 0.0
        self._times: Array | None = None
        self._reach: Array = np.zeros(0)

    def reset(self, v: float = 0.0) -> None:
        """Output back to ``v`` [V]."""
        self.v = float(v)

    def path(self, u_cmd: float, times: Array) -> Array:
        """Output voltage at ``times`` in [0, dt] after the command ``u_cmd`` [V].

        ``v(t) = v0 + sign(u - v0) min(slew_rate t, |u - v0|)``, with ``u`` clipped
        to the rails; an ideal amplifier (infinite slew rate) jumps to the command
        at 0+. The memory moves to the output at ``times[-1]``.
        """
        target = min(max(u_cmd, self.u_min), self.u_max)
        delta = target - self.v
        if times is not self._times:  # the distances reachable at each time, cached
            self._times = times
            self._reach = self.slew_rate * times if math.isfinite(self.slew_rate) else \
                np.full(times.shape, math.inf)
        if delta >= 0.0:
            out = self.v + np.minimum(self._reach, delta)
        else:
            out = self.v - np.minimum(self._reach, -delta)
        self.v = float(out[-1])
        return out
