"""Tracking metrics, with the names used wherever they are written.

=======================  ==============================================================
``settling_time_s``      time from the step until the force stays within 2 % of the
                         step size around the final reference (step and square
                         references; the last complete rising edge of a square)
``overshoot_pct``        largest excursion past the final reference, % of the step size
``rise_time_s``          10 % to 90 % of the step size (an extension of the paper's
                         "response time")
``steady_state_error_kN`` mean reference - force over the last 10 % of the run (the
                         last full period of a periodic reference)
``rms_error_kN``         RMS of reference - force from ``eval_start`` to the end
``rms_error_pct``        ``rms_error_kN`` as % of the reference's amplitude
``max_error_kN``         largest |reference - force| from ``eval_start`` to the end
``hysteresis_width_pct`` widest vertical gap between the rising and falling branches of
                         force against reference over the last full period, % of the
                         force range in that period (sine references)
=======================  ==============================================================

Metrics that do not apply to a reference are ``None``. Forces are the true
(noise-free) plant force.
"""

from __future__ import annotations

import numpy as np

from ..linear import Array

SETTLING_BAND = 0.02  #: settling band, fraction of the step size

#: The names :func:`tracking_metrics` returns, in order.
METRIC_NAMES = ("settling_time_s", "overshoot_pct", "rise_time_s", "steady_state_error_kN",
                "rms_error_kN", "rms_error_pct", "max_error_kN", "hysteresis_width_pct")


def settling_time(t: Array, y: Array, t_step: float, final: float, size: float,
                  band: float = SETTLING_BAND) -> float | None:
    """Time after ``t_step`` until ``y`` stays within ``band * size`` of ``final`` [s].

    ``None`` when ``y`` is outside the band at the last sample.
    """
    after = t >= t_step - 1e-12
    tt, yy = t[after], y[after]
    outside = np.abs(yy - final) > band * size
    if len(yy) == 0 or outside[-1]:
        return None
    if not outside.any():
        return 0.0
    last = int(np.nonzero(outside)[0][-1])
    return float(tt[last + 1] - t_step)


def overshoot_pct(t: Array, y: Array, t_step: float, initial: float, final: float) -> float:
    """Largest excursion of ``y`` past ``final`` after ``t_step``, % of |final - initial|."""
    size = abs(final - initial)
    direction = 1.0 if final >= initial else -1.0
    yy = y[t >= t_step - 1e-12]
    peak = float(np.max(direction * (yy - final))) if len(yy) else 0.0
    return 100.0 * max(peak, 0.0) / size if size > 0 else 0.0


def rise_time(t: Array, y: Array, t_step: float, initial: float, final: float) -> float | None:
    """Time from 10 % to 90 % of the way from ``initial`` to ``final`` after ``t_step`` [s]."""
    keep = t >= t_step - 1e-12
    tt, yy = t[keep], y[keep]
    size = final - initial
    if size == 0 or len(yy) == 0:
        return None
    progress = (yy - initial) / size
    above10, above90 = np.nonzero(progress >= 0.1)[0], np.nonzero(progress >= 0.9)[0]
    if len(above10) == 0 or len(above90) == 0:
        return None
    return float(tt[above90[0]] - tt[above10[0]])


def hysteresis_width_pct(x: Array, y: Array) -> float | None:
    """Loop width of ``y`` against ``x`` over one cycle, % of the range of ``y``.

    The samples are split into rising (dx > 0) and falling (dx < 0) branches;
    each is interpolated on a common grid of ``x`` and the widest gap between
    them is divided by ``max(y) - min(y)``.
    """
    x, y = np.asarray(x, float), np.asarray(y, float)
    dx = np.diff(x)
    xm, ym = x[1:], y[1:]
    up, down = dx > 0, dx < 0
    if up.sum() < 2 or down.sum() < 2:
        return None
    xu, yu = xm[up], ym[up]
    xd, yd = xm[down], ym[down]
    iu, idn = np.argsort(xu), np.argsort(xd)
    lo = max(xu.min(), xd.min())
    hi = min(xu.max(), xd.max())
    y_range = float(y.max() - y.min())
    if hi <= lo or y_range <= 0:
        return None
    grid = np.linspace(lo, hi, 400)
    gap = np.abs(np.interp(grid, xu[iu], yu[iu]) - np.interp(grid, xd[idn], yd[idn]))
    return 100.0 * float(gap.max()) / y_range


def tracking_metrics(t: Array, r: Array, y: Array, *, kind: str, amplitude: float,
                     eval_start: float, period: float | None,
                     step: tuple[float, float, float, float] | None) -> dict[str, float | None]:
    """All metrics of the module docstring, in kN, % and s.

    Parameters
    ----------
    t, r, y : ndarray
        (n,) time [s], reference [N], force [N]
    kind
        the reference kind (``step``, ``sine``, ``square``, ``ramp``, ``csv``)
    amplitude
        the reference's amplitude [N]
    eval_start
        start of the evaluation window [s]
    period
        the period of a periodic reference [s], else None
    step
        (t_step, initial, final, t_until) of the step the settling metrics use
        (samples from t_step up to, not including, t_until), or None
    """
    e = r - y
    window = t >= eval_start - 1e-12
    if not window.any():
        window = np.ones_like(t, dtype=bool)
    ew = e[window]
    rms = float(np.sqrt(np.mean(ew**2)))
    if period is not None and t[-1] - t[0] >= period:
        tail = t >= t[-1] - period + 1e-12
    else:
        tail = t >= t[-1] - 0.1 * (t[-1] - t[0]) - 1e-12
    out: dict[str, float | None] = {
        "settling_time_s": None,
        "overshoot_pct": None,
        "rise_time_s": None,
        "steady_state_error_kN": float(np.mean(e[tail])) / 1e3,
        "rms_error_kN": rms / 1e3,
        "rms_error_pct": 100.0 * rms / amplitude if amplitude > 0 else None,
        "max_error_kN": float(np.max(np.abs(ew))) / 1e3,
        "hysteresis_width_pct": None,
    }
    if step is not None:
        t_step, initial, final, t_until = step
        keep = t < t_until - 1e-12
        ts, ys = t[keep], y[keep]
        out["settling_time_s"] = settling_time(ts, ys, t_step, final, abs(final - initial))
        out["overshoot_pct"] = overshoot_pct(ts, ys, t_step, initial, final)
        out["rise_time_s"] = rise_time(ts, ys, t_step, initial, final)
    if kind == "sine" and period is not None and t[-1] - t[0] >= period:
        out["hysteresis_width_pct"] = hysteresis_width_pct(r[tail], y[tail])
    return out
