"""Disturbance estimators for the predictive controllers.

Each estimator turns the measurement X_k (and its own memory) into the state
estimate the prediction starts from and the disturbance it holds (or
extrapolates) over the horizon, in the paper's state-disturbance form ``d``
of eq. (8)-(10): ``X_{k+1} = A X_k + B U_k + d_k``.

- :class:`DelayedEstimate` -- the paper's eq. (23): ``d_{k-1} = X_k - A X_{k-1}
  - B U_{k-1}``, a deadbeat observer; exact for a constant disturbance, noisy
  (it differentiates the measurement) and one sample late;
- :class:`KalmanDisturbance` -- the augmented input-disturbance model of
  Pannocchia & Rawlings (2003): ``[x; x'; w]`` with ``w`` a voltage-like
  disturbance entering with ``B`` (a random walk), observed from the load cell's
  ``x`` only, with the steady-state Kalman gain (discrete Riccati equation,
  ``scipy.linalg.solve_discrete_are``). Offset-free for constant ``w``, and it
  filters the load-cell noise instead of differentiating it.

Both expose ``reset(u_prev)``, ``update(x_meas) -> (x0, x1, d0, d1)`` before the
move and ``commit(u)`` after it.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..errors import ParameterError
from ..linear import Array


class DelayedEstimate:
    """The paper's one-step-delayed disturbance estimate, eq. (23).

    Parameters
    ----------
    A
        (2, 2), B : (2,) the discrete model of eq. (9)
    """

    def __init__(self, A: Array, B: Array) -> None:
        self._a = tuple(float(v) for v in (*np.asarray(A).ravel(), *np.asarray(B)))
        self.reset()

    def reset(self, u_prev: float = 0.0) -> None:
        """No previous sample: the first estimate is zero."""
        self._prev: tuple[float, float] | None = None
        self._u = float(u_prev)

    def update(self, x_meas: Sequence[float]) -> tuple[float, float, float, float]:
        """(x, x', d0, d1): the measured state and d_{k-1} of eq. (23)."""
        x0, x1 = float(x_meas[0]), float(x_meas[1])
        if self._prev is None:
            d0 = d1 = 0.0
        else:
            a00, a01, a10, a11, b0, b1 = self._a
            p0, p1 = self._prev
            d0 = x0 - (a00 * p0 + a01 * p1 + b0 * self._u)
            d1 = x1 - (a10 * p0 + a11 * p1 + b1 * self._u)
        self._prev = (x0, x1)
        return x0, x1, d0, d1

    def commit(self, u: float) -> None:
        """Remember the applied U_k for the next estimate."""
        self._u = float(u)


class KalmanDisturbance:
    """Steady-state Kalman filter on ``[x; x'; w]``, ``w`` an input disturbance [V].

    ``xi_{k+1} = [[A, B], [0, 1]] xi_k + [B; 0] U_k + noise``, measured
    ``y_k = x_k + v_k``. The controller's disturbance is ``d = B w`` (held) and
    its state the filtered ``[x, x']``.

    Parameters
    ----------
    A
        (2, 2), B : (2,) the discrete model of eq. (9)
    sigma_x
        measurement noise of x (load-cell noise / K_F) [m]
    q_w
        standard deviation of the disturbance's change per sample [V]
    q_x
        process noise on x and x' per sample [m, m/s] (model error)
    """

    def __init__(self, A: Array, B: Array, *, sigma_x: float, q_w: float,
                 q_x: tuple[float, float] = (1e-9, 1e-6)) -> None:
        for name, value in (("sigma_x", sigma_x), ("q_w", q_w)):
            if not (np.isfinite(value) and value > 0):
                raise ParameterError(f"{name} = {value!r} is out of range: accepted (0, inf)")
        A, B = np.asarray(A, float), np.asarray(B, float)
        self.Aa = np.block([[A, B[:, None]], [np.zeros((1, 2)), np.ones((1, 1))]])
        self.Ba = np.concatenate([B, [0.0]])
        self.Ca = np.array([[1.0, 0.0, 0.0]])
        Q = np.diag([q_x[0] ** 2, q_x[1] ** 2, q_w**2])
        Rn = np.array([[sigma_x**2]])
        import scipy.linalg  # imported here: it costs 0.1-0.2 s at `import twostage`

        # Filter Riccati equation: the dual of the control one.
        Pp = scipy.linalg.solve_discrete_are(self.Aa.T, self.Ca.T, Q, Rn)
        S = self.Ca @ Pp @ self.Ca.T + Rn
        self.gain = (Pp @ self.Ca.T / S).ravel()  # (3,) measurement-update gain
        self._B = B
        self.reset()

    def reset(self, u_prev: float = 0.0) -> None:
        """At rest, no disturbance; the first measurement initialises x."""
        self._xi: Array | None = None

    def update(self, x_meas: Sequence[float]) -> tuple[float, float, float, float]:
        """(x, x', d0, d1): the filtered state and ``d = B w`` after measuring x."""
        y = float(x_meas[0])
        if self._xi is None:
            self._xi = np.array([y, 0.0, 0.0])
        else:
            self._xi = self._xi + self.gain * (y - self._xi[0])
        w = float(self._xi[2])
        return float(self._xi[0]), float(self._xi[1]), float(self._B[0] * w), \
            float(self._B[1] * w)

    def commit(self, u: float) -> None:
        """Time update with the applied U_k."""
        assert self._xi is not None
        self._xi = self.Aa @ self._xi + self.Ba * u
