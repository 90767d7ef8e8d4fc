"""Compensating a known I/O delay: predict the state at which a new command takes effect.

With the nominal rig's ``timing.io_delay`` rounded to ``m`` whole samples, the command
computed at sample k acts from ``k + m``; the commands ``U_{k-m} .. U_{k-1}`` are still in
flight. :class:`DelayCompensated` is a Smith predictor on the state: a copy of the nominal
model of eq. (9), ``M_{k+1} = A M_k + B U_{k-m}``, runs beside the plant on the commands the
plant really holds, and the state handed to the inner controller is

    X^_{k+m} = X_k + (M^_{k+m} - M_k),
    M^_{k+m} = A (... (A M_k + B U_{k-m}) ...) + B U_{k-1}   (the model over the flight),

with the reference preview from ``k + m + 1`` on (the inner controller is unchanged). The
measured state enters with gain 1 and the model only through what the commands in flight
will still change, so:

- on the exact linear plant ``M_k = X_k`` and the compensated delayed loop is the undelayed
  loop, ``m`` samples later (tested);
- at rest the prediction is the measurement itself, whatever the model's error (no offset:
  the inner controller's eq. (23) estimate removes the mismatch as without delay);
- the one-step residual ``X_k - A X_{k-1} - B U`` (noisy: the velocity is a backward
  difference of the load cell; and sensitive to a true delay other than ``m``) is not fed
  back. An earlier form that added it to every predicted step limit-cycled against the
  constrained MPC's slew bound and left a steady-state error (``python
  scripts/delay_bias.py``: -77 N on the brake's step at one sample of delay; this form
  within a few newtons, as without the predictor).

The model is the piezo stack's, stable (Table 1: both poles inside the unit circle), as a
Smith predictor needs. A fractional part of the delay is not predicted.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Sequence
from typing import Any

import numpy as np

from ..linear import ForceModel
from ..params import RigParams


class DelayCompensated:
    """``inner`` fed with the state predicted ``delay`` samples ahead (a Smith predictor).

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
        every command in flight is that voltage. The model copy starts at the first state
        measured (``x_prev`` is the previous sample's, which the inner controller uses)."""
        if u_prev is None and x_prev is None:
            self.inner.reset()
        else:
            self.inner.reset(u_prev=u_prev, x_prev=x_prev)
        held = 0.0 if u_prev is None else float(u_prev)
        self._flight: deque[float] = deque([held] * self.delay)
        self._model: Any = None  # M_k, set from the first measurement

    def step(self, x_meas: Sequence[float], r_preview: Sequence[float]) -> float:
        """The inner controller's command for the predicted state [V]."""
        if self.delay == 0:
            return float(self.inner.step(x_meas, r_preview))
        x = np.array([float(x_meas[0]), float(x_meas[1])])
        if self._model is None:
            self._model = x
        ahead = self._model
        for u in self._flight:
            ahead = self.A @ ahead + self.B * u
        predicted = x + (ahead - self._model)
        u_new = float(self.inner.step((float(predicted[0]), float(predicted[1])),
                                      list(r_preview)[self.delay:]))
        held = self._flight.popleft()  # what the plant holds over [k, k+1)
        self._model = self.A @ self._model + self.B * held
        self._flight.append(u_new)
        return u_new
