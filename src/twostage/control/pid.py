"""A PID baseline with static feedforward, a filtered derivative and anti-windup.

``U_k = sat(u_ff + Kp e_k + I_k + D_k)`` with ``e = r_{k+1} - F_k`` [N] (the next
reference sample, the same one-sample preview the paper's MPC gets for its
first move), ``u_ff = (r_{k+1} - preload) / force_per_volt`` the nominal static
inverse, ``D`` the derivative of the *measurement* (no derivative kick) through a
first-order filter of time constant ``tf``, and back-calculation anti-windup:
the integrator is corrected by ``(U_sat - U) / Kp`` each step so it never winds up
while the voltage is saturated. ``docs/controllers.md`` gives the tuning
(:func:`twostage.experiments.compare.pid_gains` documents the search).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from ..errors import ParameterError, Range, check_range
from ..params import RigParams
from .inputs import check_limits, checked_step_inputs

#: Gains found by ``python scripts/tune_baselines.py`` on the training set only
#: (:mod:`twostage.experiments.training`, docs/controllers.md): proportional [V/N],
#: integral time [s], derivative time [s].
DEFAULT_GAINS = (0.7, 0.016, 0.0)


class PID:
    """Discrete PID on the clamp force; see the module docstring.

    Parameters
    ----------
    kp
        proportional gain [V/N]
    ti
        integral time [s] (inf: no integral action)
    td
        derivative time [s]
    tf
        derivative filter time constant [s]
    dt
        sample time [s]
    force_per_volt, preload
        nominal static model for the feedforward and to
        turn the measured state back into a force [N/V], [N]
    force_per_displacement
        K_F [N/m]
    u_min, u_max
        saturation [V]
    feedforward
        add the static inverse of the reference
    anti_windup
        back-calculation (off only to show what it prevents)
    """

    measurement = "state"  #: step() takes the state estimate X_k (twostage.Controller)

    horizon = 1

    def __init__(self, *, kp: float, ti: float, td: float, tf: float, dt: float,
                 force_per_volt: float, preload: float, force_per_displacement: float,
                 u_min: float, u_max: float, feedforward: bool = True,
                 anti_windup: bool = True) -> None:
        for name, value, lo in (("kp", kp, 0.0), ("ti", ti, 0.0), ("td", td, -1e-300),
                                ("tf", tf, -1e-300)):
            if not value > lo or math.isnan(value):
                raise ParameterError(f"{name} = {value!r} is out of range: accepted "
                                     f"{'(0, inf]' if lo == 0.0 else '[0, inf)'}")
        check_range("dt", dt, Range(0.0, None, lo_open=True, unit="s"))
        for name, value in (("force_per_volt", force_per_volt),
                            ("force_per_displacement", force_per_displacement)):
            check_range(name, value, Range(0.0, None, lo_open=True))
        check_range("preload", preload, Range(None, None, unit="N"))
        check_limits(u_min, u_max)
        self.kp, self.ti, self.td, self.tf, self.dt = kp, ti, td, tf, dt
        self.fpv, self.preload, self.kf = force_per_volt, preload, force_per_displacement
        self.u_min, self.u_max = u_min, u_max
        self.feedforward, self.anti_windup = feedforward, anti_windup
        self.disturbance: tuple[float, float] | None = None
        self.reset()

    @classmethod
    def from_rig(cls, rig: RigParams, *, gains: tuple[float, float, float] | None = None,
                 feedforward: bool = True, anti_windup: bool = True) -> PID:
        """The baseline PID for a rig's nominal model with (kp, ti, td) ``gains``.

        Parameters
        ----------
        rig : RigParams
            The nominal rig.
        gains : tuple of float, optional
            (kp [V/N], ti [s], td [s]); default :data:`DEFAULT_GAINS`.
        feedforward : bool
            Add the static inverse of the nominal gain.
        anti_windup : bool
            Back-calculation anti-windup.
        """
        kp, ti, td = gains or DEFAULT_GAINS
        return cls(kp=kp, ti=ti, td=td, tf=max(td / 5.0, rig.controller.dt),
                   dt=rig.controller.dt, force_per_volt=rig.force_per_volt,
                   preload=rig.load.preload, force_per_displacement=rig.force_per_displacement,
                   u_min=rig.piezo.u_min, u_max=rig.piezo.u_max, feedforward=feedforward,
                   anti_windup=anti_windup)

    def reset(self, *, u_prev: float | None = None,
              x_prev: tuple[float, float] | None = None) -> None:
        """Derivative filter to zero; the integrator at ``u_prev`` [V] (default 0): a
        bumpless start from a stack already at ``u_prev`` with the reference at the
        measured force (the supervisor's hand-over). ``x_prev`` (X_{k-1}) seeds the
        derivative's last measurement.

        Parameters
        ----------
        u_prev : float, optional
            The stack's voltage [V] the integrator takes over.
        x_prev : tuple of float, optional
            X_{k-1} [m, m/s]: seeds the derivative's last measurement.
        """
        self._i = 0.0 if u_prev is None else float(u_prev)
        self._d = 0.0
        self._f_prev: float | None = None if x_prev is None else \
            self.preload + self.kf * float(x_prev[0])

    def step(self, x_meas: Sequence[float], r_preview: Sequence[float]) -> float:
        """The voltage for the next sample [V].

        Parameters
        ----------
        x_meas : sequence of float
            X_k [m, m/s].
        r_preview : sequence of float
            r_{k+1} [N] (one sample).
        """
        x0, _, rs = checked_step_inputs("PID", x_meas, r_preview, 1)
        force = self.preload + self.kf * x0
        r = float(rs[0])
        e = r - force
        if self._f_prev is not None and self.td > 0:
            a = self.tf / (self.tf + self.dt)
            self._d = a * self._d - (1.0 - a) * self.kp * self.td * (force - self._f_prev) / self.dt
        self._f_prev = force
        ff = (r - self.preload) / self.fpv if self.feedforward else 0.0
        u = ff + self.kp * e + self._i + self._d
        u_sat = min(max(u, self.u_min), self.u_max)
        if math.isfinite(self.ti):
            # integrate, then back-calculate so the integrator tracks the saturated output
            self._i += self.kp * self.dt / self.ti * e + (
                (u_sat - u) if self.anti_windup else 0.0)
        return u_sat
