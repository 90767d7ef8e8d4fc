"""Input-side Bouc-Wen hysteresis (n = 1), integrated exactly.

``z' = alpha v' - b |v'| z - g v' |z|`` and ``u_eff = k (v - z)``, with ``k``
the normalisation that keeps the full-range loop's span equal to
``u_max - u_min`` (so the free stroke stays beta / wn^2 * u_max).

The model is rate-independent: along a monotone input piece it is the linear
ODE ``dz/dw = s alpha - c z`` in the distance travelled ``w = |v - v0|``, with
``s = sign(dv)`` and ``c = b + s g sign(z)``, which has a closed-form solution
on each side of ``z = 0``. So no substeps and no integration error: the
operator is exact for any step size (tested against a fine Euler integration).
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import ParameterError
from ..linear import Array
from .base import Hysteresis


def _relax(z0: float, w: Array, alpha: float, c: float) -> Array:
    """Solution of dz/dw = alpha - c z from z0 after distance w (c >= 0)."""
    if c > 0.0:
        z_inf = alpha / c
        relaxed: Array = z_inf + (z0 - z_inf) * np.exp(-c * w)
        return relaxed
    ramp: Array = z0 + alpha * w
    return ramp


def zero_crossing(z0: float, alpha: float, c: float) -> float:
    """The input rise that brings z from ``z0 < 0`` to 0 on the branch ``z' = alpha - c z``
    (``c = b - g``; alpha > 0): ``ln((z_inf - z0) / z_inf) / c``, or ``-z0 / alpha`` for
    ``c <= 0`` (scalar; the batch engine's compiled loop uses it too)."""
    if c > 0.0:
        z_inf = alpha / c
        return math.log((z_inf - z0) / z_inf) / c
    return -z0 / alpha


def branch_up(z0: float, w: Array, alpha: float, b: float, g: float) -> Array:
    """z after travelling w >= 0 volts upwards from z0 (exact)."""
    if z0 >= 0.0:
        return _relax(z0, w, alpha, b + g)
    c = b - g  # while z < 0
    if alpha <= 0.0:
        return _relax(z0, w, alpha, c)
    w_zero = zero_crossing(z0, alpha, c)
    below = _relax(z0, np.minimum(w, w_zero), alpha, c)
    above = _relax(0.0, np.maximum(w - w_zero, 0.0), alpha, b + g)
    return np.where(w <= w_zero, below, above)


class BoucWen(Hysteresis):
    """Bouc-Wen operator; see the module docstring for the equations.

    Parameters
    ----------
    alpha
        hysteretic share of the input slope [-]
    b, g
        loop-shape coefficients [1/V], |g| <= b
    u_min, u_max
        the voltage range used for the normalisation [V]
    normalise
        rescale by ``k`` (else ``k = 1``)
    """

    def __init__(self, *, alpha: float, b: float, g: float, u_min: float, u_max: float,
                 normalise: bool = True) -> None:
        self.alpha, self.b, self.g = float(alpha), float(b), float(g)
        self.gain = self.normalisation(u_max - u_min) if normalise else 1.0
        super().__init__()

    def normalisation(self, span: float) -> float:
        """k such that the periodic full-range loop spans ``span`` volts."""
        z = 0.0
        w = np.array([span])
        for _ in range(200):  # fixed point of the periodic major loop: z_top = up(-z_top)
            z_new = float(branch_up(-z, w, self.alpha, self.b, self.g)[0])
            if abs(z_new - z) < 1e-12:
                break
            z = z_new
        if span - 2.0 * z <= 0.0:
            raise ParameterError(
                f"hysteresis.bouc_wen: alpha = {self.alpha!r}, b = {self.b!r} give a loop "
                f"({2 * z:g} V) as wide as the voltage range; reduce alpha or raise b")
        return span / (span - 2.0 * z)

    def _reset_memory(self) -> None:
        self.z = 0.0

    def path_monotone(self, v: Array) -> Array:
        w = v - self.v
        if w[-1] >= 0.0:
            z = branch_up(self.z, w, self.alpha, self.b, self.g)
        else:
            z = -branch_up(-self.z, -w, self.alpha, self.b, self.g)
        self.v, self.z = float(v[-1]), float(z[-1])
        return self.gain * (v - z)
