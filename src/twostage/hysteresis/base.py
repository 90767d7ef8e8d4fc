"""What every input-side hysteresis operator provides.

An operator maps the voltage the stack sees, ``v`` [V], to an effective
voltage ``u_eff`` [V] that drives the linear dynamics of eq. (8) through
``beta``. Operators are evaluated exactly along monotone pieces of the input:
:meth:`Hysteresis.path_monotone` takes the points of one monotone piece (the
plant's fast path: the amplifier's output moves monotonically within a sample),
:meth:`Hysteresis.path` and :meth:`Hysteresis.response` any sequence (split into
monotone pieces).
"""

from __future__ import annotations

import numpy as np

from ..linear import Array


class Hysteresis:
    """Base class: memory of the last input; subclasses add their own state."""

    def __init__(self) -> None:
        self.v = 0.0
        self.reset()

    def reset(self) -> None:
        """Back to the defined initial state: input 0 V, no remanence."""
        self.v = 0.0
        self._reset_memory()

    def _reset_memory(self) -> None:
        raise NotImplementedError

    def path_monotone(self, v: Array) -> Array:
        """Outputs at the points of a monotone input path starting at the current input.

        Parameters
        ----------
        v
            (M,) inputs [V], non-decreasing from the current input or non-increasing;
            not checked (:meth:`path` checks)

        Returns
        -------
        (M,) effective voltages [V]; the memory moves to ``v[-1]``.
        """
        raise NotImplementedError

    def path(self, v: Array) -> Array:
        """Outputs at the points of any input path from the current input [V]: a monotone
        path in one piece, any other split into monotone pieces (:meth:`response`)."""
        v = np.asarray(v, dtype=float)
        steps = np.diff(v, prepend=self.v)
        if (steps > 0.0).any() and (steps < 0.0).any():
            return self.response(v)
        return self.path_monotone(v)

    def response(self, v: Array) -> Array:
        """Outputs for any input sequence, split into monotone pieces [V]."""
        v = np.asarray(v, dtype=float)
        out = np.empty_like(v)
        start = 0
        n = len(v)
        while start < n:
            direction = np.sign(v[start] - self.v)
            stop = start + 1
            while stop < n:
                step = np.sign(v[stop] - v[stop - 1])
                if direction == 0:
                    direction = step
                elif step != 0 and step != direction:
                    break
                stop += 1
            out[start:stop] = self.path_monotone(v[start:stop])
            start = stop
        return out


class NoHysteresis(Hysteresis):
    """The identity: ``u_eff = v``."""

    def _reset_memory(self) -> None:
        pass

    def path_monotone(self, v: Array) -> Array:
        v = np.asarray(v, dtype=float)
        self.v = float(v[-1])
        return v.copy()
