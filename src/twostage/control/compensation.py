"""Inverse Prandtl-Ishlinskii feedforward, identified from the rig's open-loop data.

1. :func:`identification_run` drives the rig open loop with a slow, decaying
   triangle of voltage (quasi-static: 0.5 Hz, far below the 177 Hz resonance,
   far below the slew limit), recording the voltage on the stack and the load
   cell: the data a user would log on a test bench.
2. :func:`identify_pi` fits ``(F - preload) / force_per_volt = sum_i a_i play_{r_i}(v)``
   to that data by non-negative least squares (``scipy.optimize.nnls``) over
   play thresholds ``r_i = linspace(0, r_max, n)``: it never looks at the
   simulator's hysteresis model or its parameters.
3. :class:`InversePI` is the analytic inverse (Kuhnen): a play operator with
   thresholds ``r'_i = sum_{j<=i} a_j (r_i - r_j)`` and weights ``b_0 = 1/a_0``,
   ``b_i = -a_i / (S_i S_{i-1})``, ``S_i = sum_{j<=i} a_j``.
4. :class:`Compensated` wraps a controller: the controller commands the
   "linearised" voltage ``v``, and the stack gets ``u = PI^-1(v)``, clipped to the rails.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.optimize

from ..errors import DataError
from ..linear import Array
from ..params import RigParams


def play_outputs(v: Array, thresholds: Array) -> Array:
    """Play operators ``y = max(v - r, min(v + r, y_prev))`` from 0 along ``v``: (M, n)."""
    y = np.zeros(len(thresholds))
    out = np.empty((len(v), len(thresholds)))
    for k, vk in enumerate(np.asarray(v, dtype=float)):
        y = np.maximum(vk - thresholds, np.minimum(vk + thresholds, y))
        out[k] = y
    return out


@dataclass(frozen=True, kw_only=True)
class PIModel:
    """An identified Prandtl-Ishlinskii operator ``y = sum_i a_i play_{r_i}(v)`` [V -> V]."""

    thresholds: Array
    weights: Array
    rms_residual: float  #: fit residual, in volts of the linear model
    preload: float  #: the force at the identification's start, given or fitted [N]

    def response(self, v: Array) -> Array:
        """The operator's output along ``v`` from the initial state [V]."""
        return play_outputs(v, self.thresholds) @ self.weights


def identification_run(rig: RigParams, *, cycles: int = 6, freq: float = 0.5) -> dict[str, Array]:
    """Open-loop quasi-static triangle on the rig: ``{"t", "voltage", "force"}``.

    The amplitude decays linearly over ``cycles`` periods from the full range
    ``[u_min, u_max]`` around its middle, so the data holds nested reversals.
    """
    from ..plant.piezo import HystereticPlant

    plant = HystereticPlant(rig)
    dt = rig.controller.dt
    n = int(round(cycles / freq / dt))
    t = np.arange(n) * dt
    mid = 0.5 * (rig.piezo.u_min + rig.piezo.u_max)
    half = 0.5 * (rig.piezo.u_max - rig.piezo.u_min)
    phase = (t * freq) % 1.0
    tri = 1.0 - 4.0 * np.abs(phase - 0.5)  # -1 .. 1, starting at -1
    amp = half * (1.0 - 0.8 * t / t[-1])
    command = np.concatenate([np.linspace(0.0, mid - amp[0], 200), mid + amp * tri])
    rng = np.random.default_rng(rig.simulation.seed)
    v, f = [], []
    for u in command:
        v.append(plant.voltage)
        f.append(plant.force + rng.standard_normal() * rig.sensor.noise_std)
        plant.advance(float(u))
    return {"t": np.arange(len(command)) * dt, "voltage": np.array(v), "force": np.array(f)}


def identify_pi(voltage: Array, force: Array, *, preload: float | None, force_per_volt: float,
                n_plays: int = 12, r_max: float = 300.0) -> PIModel:
    """Fit a Prandtl-Ishlinskii operator to quasi-static open-loop data (NNLS).

    ``(F - preload) / force_per_volt = sum_i a_i play_{r_i}(v)``; ``preload = None`` fits it
    too (a constant column, so nothing but the data and ``force_per_volt`` -- the model's
    scale, the controller's nominal value -- is needed)."""
    voltage, force = np.asarray(voltage, float), np.asarray(force, float)
    if voltage.shape != force.shape or voltage.ndim != 1 or len(voltage) < 10 * n_plays:
        raise DataError(f"identify_pi needs two equal 1-D series of at least {10 * n_plays} "
                        f"samples; got {voltage.shape} and {force.shape}")
    if not (np.isfinite(voltage).all() and np.isfinite(force).all()):
        raise DataError("identify_pi: the data contain NaN or infinite values")
    thresholds = np.linspace(0.0, r_max, n_plays)
    X = play_outputs(voltage, thresholds)
    if preload is None:  # the constant column carries the preload (in volts of the model)
        y = force / force_per_volt
        X = np.column_stack([X, np.ones(len(y))])
    else:
        y = (force - preload) / force_per_volt
    solution, _ = scipy.optimize.nnls(X, y)
    weights = solution[:n_plays]
    if weights[0] <= 0.0:
        raise DataError("identify_pi: the fitted play of threshold 0 has no weight; the data "
                        "do not excite the operator")
    rms = float(np.sqrt(np.mean((X @ solution - y) ** 2)))
    fitted = float(solution[-1] * force_per_volt) if preload is None else float(preload)
    return PIModel(thresholds=thresholds, weights=weights, rms_residual=rms, preload=fitted)


class InversePI:
    """The analytic inverse of a :class:`PIModel` (a play operator of its own)."""

    def __init__(self, model: PIModel) -> None:
        a, r = model.weights, model.thresholds
        S = np.cumsum(a)
        self.thresholds = np.array([np.sum(a[:i + 1] * (r[i] - r[:i + 1]))
                                    for i in range(len(a))])
        b = np.empty_like(a)
        b[0] = 1.0 / a[0]
        b[1:] = -a[1:] / (S[1:] * S[:-1])
        self.weights = b
        self.reset()

    def reset(self) -> None:
        """Plays at 0 (the state the identification started from)."""
        self._y = np.zeros_like(self.thresholds)

    def __call__(self, v: float) -> float:
        """The input that makes the identified operator output ``v`` [V]."""
        self._y = np.maximum(v - self.thresholds, np.minimum(v + self.thresholds, self._y))
        return float(self._y @ self.weights)


class Compensated:
    """A controller whose output goes through an inverse hysteresis model.

    Parameters
    ----------
    inner
        a controller with ``horizon``, ``reset`` and ``step`` (it commands ``v``)
    inverse
        the inverse operator, ``u = inverse(v)``
    u_min, u_max
        rails of the stack voltage [V]
    """

    measurement = "state"  #: step() takes the state estimate X_k (twostage.Controller)

    def __init__(self, inner: Any, inverse: InversePI, *, u_min: float, u_max: float) -> None:
        self.inner, self.inverse = inner, inverse
        self.horizon = inner.horizon
        self.u_min, self.u_max = u_min, u_max

    @classmethod
    def from_rig(cls, rig: RigParams, inner: Any, model: PIModel | None = None) -> Compensated:
        """Wrap ``inner`` with the inverse of ``model`` (default: identified on ``rig``)."""
        if model is None:
            data = identification_run(rig)
            model = identify_pi(data["voltage"], data["force"], preload=None,
                                force_per_volt=rig.force_per_volt)
        return cls(inner, InversePI(model), u_min=rig.piezo.u_min, u_max=rig.piezo.u_max)

    @property
    def disturbance(self) -> tuple[float, float] | None:
        """The inner controller's disturbance estimate."""
        return getattr(self.inner, "disturbance", None)

    def reset(self) -> None:
        """Reset the inner controller and the inverse operator."""
        self.inner.reset()
        self.inverse.reset()

    def step(self, x_meas: Sequence[float], r_preview: Sequence[float]) -> float:
        """The inner controller's ``v``, through the inverse, clipped [V]."""
        v = self.inner.step(x_meas, r_preview)
        return min(max(self.inverse(v), self.u_min), self.u_max)
