"""Model predictive sliding mode control (MPSMC), the paper's proposed future work.

After Xu & Li (IEEE TCST 2012, model predictive discrete-time sliding mode
control of a piezo stage), with the paper's one-step-delayed disturbance
estimate (eq. 23):

- **surface**: ``s = e + e' / c`` with ``e = F_ref - F`` [kN]; on ``s = 0`` the error
  decays as ``exp(-c t)``, so ``c`` is chosen from the wanted settling time,
  ``c = 4 / t_s`` (2 % in ``t_s``): the eigenvalue the paper could not relate to
  lambda;
- **reaching law, optimised MPC-style**: instead of a switching term
  (``-eta sign(s)``, which chatters), the moves minimise
  ``sum_j s_{k+j}^2 + lam_s sum_j dU_{k+j}^2`` over the horizon: eq. (19) with the
  output ``s`` (``C_s = K_F/1000 [1, 1/c]`` per state) and the reference's own
  ``s_ref = C_s X_ref``, solved in closed form as eq. (21). The result is smooth:
  no sign function, so no chattering (``tests/test_controllers.py`` checks the
  voltage for period-2 oscillation).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import numpy as np

from ..errors import ParameterError
from ..linear import ForceModel
from ..params import RigParams
from .estimators import DelayedEstimate
from .inputs import checked_step_inputs
from .law import design_mpc


class MPSMC:
    """Discrete sliding mode control with an MPC-optimised reaching law.

    Parameters
    ----------
    model
        the nominal discrete model (A, B, C in kN, offset, dt)
    settling_time
        wanted settling time on the surface, ``t_s = 4 / c`` [s]
    lam
        weight of dU in the reaching cost [kN^2/V^2]
    horizon
        N
    u_min, u_max
        saturation [V]
    force_per_displacement
        K_F [N/m], to turn the reference into X_ref
    slew_rate
        the move is limited to ``slew_rate dt`` [V/s] (the amplifier's limit), so
        the disturbance estimate does not absorb -- and wind up on -- moves the
        amplifier cannot make; None: no limit
    """

    measurement = "state"  #: step() takes the state estimate X_k (twostage.Controller)

    def __init__(self, model: ForceModel, *, settling_time: float, lam: float, horizon: int,
                 u_min: float, u_max: float, force_per_displacement: float,
                 slew_rate: float | None = None) -> None:
        if not (settling_time > 2 * model.dt and np.isfinite(settling_time)):
            raise ParameterError(f"settling_time = {settling_time!r} is out of range: accepted "
                                 f"({2 * model.dt:g}, inf) s")
        self.model, self.horizon, self.lam = model, int(horizon), float(lam)
        self.c = 4.0 / settling_time
        self.u_min, self.u_max = u_min, u_max
        self._du_max = np.inf if slew_rate is None else float(slew_rate) * model.dt
        self.kf = force_per_displacement
        Cs = (self.kf / 1e3) * np.array([1.0, 1.0 / self.c])  # kN per state
        # The paper's law (eq. 19-23) with the surface s as its output.
        law = design_mpc(dataclasses.replace(model, C=Cs, y_offset=0.0), horizon=self.horizon,
                         lam=lam, u_min=u_min, u_max=u_max)
        g = law.gain
        # s_ref = C_s X_ref with X_ref = [(r - preload), d/dt (r - preload)] / K_F, the
        # derivative by np.gradient's differences: a linear map of r, folded into g.
        D = np.gradient(np.eye(self.horizon), model.dt, axis=0)
        g_r = g @ (Cs[0] * np.eye(self.horizon) + Cs[1] * D) / self.kf
        self._g_r = [float(v) for v in g_r]
        self._g_0 = float(g_r.sum() * model.y_offset * 1e3)
        self._k = [float(v) for v in (*law.k_z, *law.k_d)]
        self.estimator = DelayedEstimate(model.A, model.B)
        self.reset()

    @classmethod
    def from_rig(cls, rig: RigParams, *, settling_time: float = 0.003, lam: float = 1e-5,
                 horizon: int | None = None, slew: bool = True) -> MPSMC:
        """MPSMC for a rig's nominal model (defaults tuned on the training set by
        ``scripts/tune_baselines.py``, ``docs/controllers.md``);
        ``slew`` limits the move to the amplifier's slew rate.

        Parameters
        ----------
        rig : RigParams
            The nominal rig.
        settling_time : float
            The sliding surface's settling time [s].
        lam : float
            Lambda of the reaching law [kN^2/V^2].
        horizon : int, optional
            N; default ``rig.controller.horizon``.
        slew : bool
            Limit the move to the amplifier's slew rate.
        """
        return cls(ForceModel.from_rig(rig), settling_time=settling_time, lam=lam,
                   horizon=rig.controller.horizon if horizon is None else horizon,
                   u_min=rig.piezo.u_min, u_max=rig.piezo.u_max,
                   force_per_displacement=rig.force_per_displacement,
                   slew_rate=rig.slew_rate if slew and rig.amplifier.enabled else None)

    def reset(self, *, u_prev: float | None = None,
              x_prev: tuple[float, float] | None = None) -> None:
        """U_{k-1} = ``u_prev`` (default 0), no disturbance estimate.

        Parameters
        ----------
        u_prev : float, optional
            U_{k-1} [V].
        x_prev : tuple of float, optional
            Unused (the interface the supervisor calls).
        """
        self._u = 0.0 if u_prev is None else float(u_prev)
        self.estimator.reset(self._u)
        self._d = (0.0, 0.0)

    @property
    def disturbance(self) -> tuple[float, float]:
        """The estimate d_{k-1} of eq. (23) used by the last step [m, m/s]."""
        return self._d

    def step(self, x_meas: Sequence[float], r_preview: Sequence[float]) -> float:
        """One step: d (eq. 23), the first move of eq. (21) on the surface's cost, saturated [V].

        Parameters
        ----------
        x_meas : sequence of float
            X_k [m, m/s].
        r_preview : sequence of float
            The reference for samples k+1 .. k+N [N].
        """
        xm0, xm1, rs = checked_step_inputs("MPSMC", x_meas, r_preview, self.horizon)
        x0, x1, d0, d1 = self.estimator.update((xm0, xm1))
        self._d = (d0, d1)
        kz0, kz1, kz2, kd0, kd1 = self._k
        du = (sum(g * r for g, r in zip(self._g_r, rs)) - self._g_0
              - (kz0 * x0 + kz1 * x1 + kz2 * self._u + kd0 * d0 + kd1 * d1))
        du = min(max(du, -self._du_max), self._du_max)
        u = min(max(self._u + du, self.u_min), self.u_max)
        self._u = u
        self.estimator.commit(u)
        return u
