"""The result of a closed-loop run: time series (time-first arrays) and metrics."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    import pandas as pd
    from matplotlib.figure import Figure

from ..linear import Array
from .metrics import tracking_metrics
from .references import Reference, Square, Step


@dataclass(frozen=True, kw_only=True, eq=False)
class SimResult:
    """Time series of one run, logged at the control samples.

    Parameters
    ----------
    t : ndarray
        (n,) sample times [s]
    reference : ndarray
        (n,) reference force [N]
    force : ndarray
        (n,) true clamping force [N]
    force_measured
        (n,) load-cell reading [N]
    voltage : ndarray
        (n,) commanded voltage U_k [V]
    voltage_applied
        (n,) voltage on the stack at the sample (amplifier output) [V]
    disturbance
        (n, 2) the controller's estimate d_{k-1} of eq. (23) [m, m/s]
        (zeros for controllers without one)
    ref
        the reference that was tracked
    controller
        name of the controller
    info
        free-form facts about the run (controller settings, plant kind)
    displacement
        (n,) the state x of eq. (8) [m] (what a displacement sensor on the
        stack would read), when logged
    """

    t: Array
    reference: Array
    force: Array
    force_measured: Array
    voltage: Array
    voltage_applied: Array
    disturbance: Array
    ref: Reference
    controller: str
    info: dict[str, Any] = field(default_factory=dict)
    displacement: Array | None = None

    def step_window(self) -> tuple[float, float, float, float] | None:
        """(t_step, initial, final, t_until) for the settling metrics, or None."""
        t_end = float(self.t[-1]) + 1e-9
        if isinstance(self.ref, Step):
            return (self.ref.t_step, self.ref.initial, self.ref.final, np.inf)
        if isinstance(self.ref, Square):
            half = 0.5 / self.ref.freq
            rises = np.arange(half, t_end, 2 * half)
            complete = rises[rises + half <= t_end + 1e-9]
            if len(complete):
                t_e = float(complete[-1])
                return (t_e, self.ref.low, self.ref.high, t_e + half)
        return None

    def metrics(self) -> dict[str, float | None]:
        """The metrics of :mod:`twostage.sim.metrics` for this run."""
        return tracking_metrics(self.t, self.reference, self.force, kind=self.ref.kind,
                                amplitude=self.ref.amplitude, eval_start=self.ref.eval_start,
                                period=self.ref.period, step=self.step_window())

    def columns(self) -> dict[str, Array]:
        """The time series as named columns, units in the names (the CSV layout)."""
        return {
            "t_s": self.t,
            "reference_kN": self.reference / 1e3,
            "force_kN": self.force / 1e3,
            "force_measured_kN": self.force_measured / 1e3,
            "voltage_V": self.voltage,
            "voltage_applied_V": self.voltage_applied,
            "disturbance_x_m": self.disturbance[:, 0],
            "disturbance_xdot_m_per_s": self.disturbance[:, 1],
            **({} if self.displacement is None else {"displacement_m": self.displacement}),
        }

    def to_dataframe(self) -> pd.DataFrame:
        """The time series as a ``pandas.DataFrame`` indexed by ``t_s``, with the CSV's
        column names (units in the names); the controller, the reference's kind and the
        metrics in ``df.attrs``. Needs pandas (``pip install 'twostage-actuator[pandas]'``).

        Returns
        -------
        pandas.DataFrame
            One row per sample.
        """
        from .tables import dataframe

        return dataframe(self.columns(), {"controller": self.controller,
                                          "reference": self.ref.kind,
                                          "metrics": self.metrics(), **self.info_plain()})

    def info_plain(self) -> dict[str, Any]:
        """The scalar facts of ``info`` (plant, duration, delay)."""
        return {k: v for k, v in self.info.items() if isinstance(v, (str, int, float, bool))}

    def _repr_html_(self) -> str:
        """The notebook summary: controller, reference, samples and metrics."""
        from .tables import html_summary

        facts = {"controller": self.controller, "reference": self.ref.kind,
                 "samples": len(self.t), "duration [s]": float(self.t[-1] - self.t[0])
                 + (float(self.t[1] - self.t[0]) if len(self.t) > 1 else 0.0),
                 **self.info_plain()}
        return html_summary("SimResult", facts, self.metrics())

    def plot(self, *, ax: Any = None) -> Figure:
        """Force, reference and voltage against time (a matplotlib Figure).

        Parameters
        ----------
        ax : matplotlib Axes or sequence of them, optional
            Draw on these instead of a new figure (as :func:`twostage.plotting.result_overview`).

        Returns
        -------
        matplotlib.figure.Figure
            The figure (the axes' own when ``ax`` is given).
        """
        from ..plotting import result_overview

        return result_overview(self, ax=ax)
