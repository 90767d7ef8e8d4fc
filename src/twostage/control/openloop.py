"""Open-loop control: the static inverse of the linear model, as in the paper's Fig. 8-9."""

from __future__ import annotations

from collections.abc import Sequence

from ..errors import Range, check_range
from ..params import RigParams
from .inputs import check_limits, checked_step_inputs


class OpenLoop:
    """Voltage from the reference through the nominal static gain, saturated.

    ``U_k = sat((r_{k+1} - preload) / force_per_volt)``: what the paper applies to
    measure its open-loop hysteresis loops (Fig. 9). No feedback, no memory.

    Parameters
    ----------
    force_per_volt
        static force per volt of the nominal model [N/V]
    preload
        force at 0 V [N]
    u_min, u_max
        saturation limits [V]
    """

    measurement = "state"  #: step() takes the state estimate X_k (twostage.Controller)

    horizon = 1

    def __init__(self, *, force_per_volt: float, preload: float, u_min: float,
                 u_max: float) -> None:
        check_range("force_per_volt", force_per_volt, Range(0.0, None, lo_open=True, unit="N/V"))
        check_range("preload", preload, Range(None, None, unit="N"))
        check_limits(u_min, u_max)
        self.force_per_volt = float(force_per_volt)
        self.preload = float(preload)
        self.u_min, self.u_max = float(u_min), float(u_max)
        self.disturbance: tuple[float, float] | None = None

    @classmethod
    def from_rig(cls, rig: RigParams) -> OpenLoop:
        """The open-loop inverse of a rig's nominal static gain.

        Parameters
        ----------
        rig : RigParams
            The nominal rig.
        """
        return cls(force_per_volt=rig.force_per_volt, preload=rig.load.preload,
                   u_min=rig.piezo.u_min, u_max=rig.piezo.u_max)

    def reset(self) -> None:
        """Nothing to forget."""

    def step(self, x_meas: Sequence[float], r_preview: Sequence[float]) -> float:
        """The voltage for the next reference sample [V]; ``x_meas`` is ignored.

        Parameters
        ----------
        x_meas : sequence of float
            X_k (ignored).
        r_preview : sequence of float
            r_{k+1} [N].
        """
        _, _, r = checked_step_inputs("OpenLoop", x_meas, r_preview, 1)
        u = (float(r[0]) - self.preload) / self.force_per_volt
        return min(max(u, self.u_min), self.u_max)
