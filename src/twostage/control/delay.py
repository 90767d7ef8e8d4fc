"""Compensating a known I/O delay: predict the state at which a new command takes effect.

With the nominal rig's ``timing.io_delay`` rounded to ``m`` whole samples, the command
computed at sample k acts from ``k + m``; the commands ``U_{k-m} .. U_{k-1}`` are still in
flight. :class:`DelayCompensated` predicts, with the nominal model of eq. (9),

    X^_{k+m} = A (... (A X_k + B U_{k-m} + d) ...) + B U_{k-1} + d,
    d = X_k - A X_{k-1} - B U_{k-1-m}   (eq. 23 with the command the plant really held),

and hands ``X^_{k+m}`` and the reference preview from ``k + m + 1`` on to the inner
controller (a Smith-predictor-like compensation; the inner controller is unchanged). On
the exact linear plant the compensated delayed loop is the undelayed loop, ``m`` samples
later (tested). A fractional part of the delay is not predicted.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Sequence
from typing import Any

import numpy as np

from ..linear import ForceModel
from ..params import RigParams


class DelayCompensated:
    """``inner`` fed with the state predicted ``delay`` samples ahead.

    Parameters
    ----------
    inner
        a controller with ``horizon``, ``reset()`` and ``step(x_meas, r_preview)``
    model
        the nominal :class:`~twostage.linear.ForceModel` (A, B of eq. 9)
    delay
        whole samples to predict over (0: ``inner`` itself)
    """

    measurement = "state"  #: step() takes the state estimate X_k (twostage.Controller)

    def __init__(self, inner: Any, model: ForceModel, delay: int) -> None:
        self.inner = inner
        self.A, self.B = model.A, model.B
        self.delay = int(delay)
        self.horizon = inner.horizon + self.delay  # the preview it needs
        self.reset()

    @classmethod
    def from_rig(cls, rig: RigParams, inner: Any) -> DelayCompensated:
        """Wrap ``inner`` for the nominal ``rig.timing.io_delay``, rounded to whole samples."""
        return cls(inner, ForceModel.from_rig(rig), int(round(rig.timing.io_delay)))

    @property
    def disturbance(self) -> tuple[float, float] | None:
        """The inner controller's disturbance estimate."""
        return getattr(self.inner, "disturbance", None)

    def reset(self, *, u_prev: float | None = None,
              x_prev: tuple[float, float] | None = None) -> None:
        """Reset the inner controller (at ``u_prev`` [V] and ``x_prev`` when given, for
        inner controllers that take them); the plant holds ``u_prev`` (default 0 V), and
        every command in flight is that voltage."""
        if u_prev is None and x_prev is None:
            self.inner.reset()
        else:
            self.inner.reset(u_prev=u_prev, x_prev=x_prev)
        held = 0.0 if u_prev is None else float(u_prev)
        self._flight: deque[float] = deque([held] * self.delay)
        self._x_prev: Any = None if x_prev is None else np.array([float(v) for v in x_prev])
        self._held_prev = held

    def step(self, x_meas: Sequence[float], r_preview: Sequence[float]) -> float:
        """The inner controller's command for the predicted state [V]."""
        if self.delay == 0:
            return float(self.inner.step(x_meas, r_preview))
        x = np.array([float(x_meas[0]), float(x_meas[1])])
        d = np.zeros(2) if self._x_prev is None else \
            x - self.A @ self._x_prev - self.B * self._held_prev
        predicted = x
        for u in self._flight:
            predicted = self.A @ predicted + self.B * u + d
        u_new = float(self.inner.step((float(predicted[0]), float(predicted[1])),
                                      list(r_preview)[self.delay:]))
        self._held_prev = self._flight.popleft()  # what the plant holds over [k, k+1)
        self._flight.append(u_new)
        self._x_prev = x
        return u_new
