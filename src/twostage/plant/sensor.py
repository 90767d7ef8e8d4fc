"""The measurement the controller gets: the load-cell chain, then the state X_k.

The paper's estimate (eq. 23) needs the whole state X_k = [x, x']. The rig
measures force only (load cell, Gaussian noise ``noise_std`` per sample), so
by default ``x = (F_meas - preload) / K_F`` and ``x'`` is its backward
difference; ``full`` hands over the true state with the load-cell noise on
``x`` only (an ideal state sensor).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from ..params import RigParams


class StateSensor:
    """Turns the measured force (and the true state) into the controller's X_k.

    Parameters
    ----------
    mode
        ``"difference"`` or ``"full"``
    force_per_displacement
        K_F [N/m]
    preload
        force at x = 0 [N]
    dt
        sample time [s]
    """

    def __init__(self, *, mode: str, force_per_displacement: float, preload: float,
                 dt: float) -> None:
        self.mode = mode
        self._kf, self._preload, self._dt = force_per_displacement, preload, dt
        self.reset()

    def reset(self) -> None:
        """Forget the previous sample (the first velocity estimate is 0)."""
        self._prev: float | None = None

    def measure(self, force_meas: float, true_state: tuple[float, float]) -> tuple[float, float]:
        """X_k = (x [m], x' [m/s]) from the measured force [N] and the true state."""
        x = (force_meas - self._preload) / self._kf
        if self.mode == "full":
            return x, true_state[1]
        xdot = 0.0 if self._prev is None else (x - self._prev) / self._dt
        self._prev = x
        return x, xdot


class LoadCell:
    """The load-cell chain: the true force through the cell's and its amplifier's bandwidth,
    the noise, a drifting zero, and the ADC.

    ``y_k = a y_{k-1} + (1 - a) F_k`` with the matched pole ``a = exp(-2 pi f_c T)`` (a
    first-order low-pass of cut-off ``f_c``, ``bandwidth = 0``: none), then the reading
    ``y_k + n_k + offset + drift t_k``, quantised to ``2 adc_range / 2^adc_bits`` and clipped to
    ``[-adc_range, adc_range]`` (``adc_bits = 0``: no ADC). The noise ``n_k`` is the
    electronics' at the ADC, so its level does not depend on the filter. The filter starts
    settled at the first force.

    Parameters
    ----------
    bandwidth
        f_c [Hz] (0: no filter)
    dt
        sample time T [s]
    adc_bits, adc_range
        resolution (0: none) and range [N]
    offset_drift
        zero drift [N/s]
    offset
        zero offset [N]
    """

    def __init__(self, *, bandwidth: float, dt: float, adc_bits: int = 0,
                 adc_range: float = 20e3, offset_drift: float = 0.0,
                 offset: float = 0.0) -> None:
        self.pole = math.exp(-2.0 * math.pi * bandwidth * dt) if bandwidth > 0 else 0.0
        self.lsb = 2.0 * adc_range / 2**adc_bits if adc_bits > 0 else 0.0
        self.adc_range = float(adc_range)
        self.drift_per_sample = float(offset_drift) * dt
        self.offset = float(offset)
        self.ideal = self.pole == 0.0 and self.lsb == 0.0 and self.drift_per_sample == 0.0 \
            and self.offset == 0.0
        self.reset()

    @classmethod
    def from_rig(cls, rig: RigParams) -> LoadCell:
        """The chain of ``rig.sensor``."""
        s = rig.sensor
        return cls(bandwidth=s.bandwidth, dt=rig.controller.dt, adc_bits=s.adc_bits,
                   adc_range=s.adc_range, offset_drift=s.offset_drift, offset=s.offset)

    def reset(self) -> None:
        """Before the first sample: the filter settles on the first force it reads."""
        self._y: float | None = None
        self._k = 0

    def read(self, force: float, noise: float = 0.0) -> float:
        """The reading [N] at this sample for the true ``force`` and the ``noise`` [N]."""
        if self.ideal:
            return force + noise
        y = force if self._y is None else self.pole * self._y + (1.0 - self.pole) * force
        self._y = y
        reading = y + noise + self.offset + self.drift_per_sample * self._k
        self._k += 1
        if self.lsb > 0.0:
            reading = min(max(round(reading / self.lsb) * self.lsb, -self.adc_range),
                          self.adc_range)
        return reading
