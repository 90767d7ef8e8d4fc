"""Test-bench logs: validated, uniformly sampled time series in SI units.

:func:`prepare_log` takes columns already converted to SI (by
:func:`twostage.io.read_log`, the only place that reads files) and checks
them: every column finite, time strictly increasing, enough samples. Jittered
or irregular sampling is resampled onto a uniform grid at the median interval
(linear interpolation) with a :class:`ResampleWarning`.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

from ..errors import DataError
from ..limits import MAX_SAMPLES
from ..linear import Array

MIN_SAMPLES = 50  #: the shortest record a fit accepts
JITTER_TOL = 0.01  #: relative spread of the sampling interval tolerated without resampling
#: The longest interval between two samples, in median intervals, that resampling bridges:
#: a longer one is missing data, and a straight line across it would be invented data.
MAX_GAP = 10.0


class ResampleWarning(UserWarning):
    """A log was resampled onto a uniform grid (its sampling was irregular)."""


@dataclass(frozen=True, kw_only=True, eq=False)
class TestLog:
    """One bench test, uniformly sampled, SI units.

    Parameters
    ----------
    t : ndarray
        (n,) time [s], uniform
    voltage : ndarray
        (n,) voltage on the stack [V]
    force
        (n,) load-cell force [N]
    displacement : ndarray
        (n,) stack displacement [m], or None
    current : ndarray
        (n,) motor current [A], or None
    source
        where it came from (file name)
    resampled
        whether it was resampled
    """

    __test__ = False  # not a pytest class

    t: Array
    voltage: Array
    force: Array
    displacement: Array | None = None
    current: Array | None = None
    source: str = "<data>"
    resampled: bool = False

    @property
    def dt(self) -> float:
        """The sampling interval [s]."""
        return float(self.t[1] - self.t[0])


def prepare_log(columns: dict[str, Array], *, source: str = "<data>") -> TestLog:
    """Validate SI columns ``t``, ``voltage``, ``force`` (and optional ``displacement``,
    ``current``) and resample them if the sampling is irregular.

    Parameters
    ----------
    columns : dict of ndarray
        ``t`` [s], ``voltage`` [V], ``force`` [N], optional ``displacement`` [m] and
        ``current`` [A].
    source : str
        Where they came from (in error messages).
    """
    for name in ("t", "voltage", "force"):
        if name not in columns:
            raise DataError(f"{source}: no {name!r} column")
    t = np.asarray(columns["t"], dtype=float)
    n = len(t)
    if n < MIN_SAMPLES:
        raise DataError(f"{source}: {n} samples; a fit needs at least {MIN_SAMPLES}")
    if n > MAX_SAMPLES:  # whatever the reader (a CSV stops streaming there already)
        raise DataError(f"{source}: {n} samples: accepted up to {MAX_SAMPLES} (split the log, "
                        "or resample it)")
    data: dict[str, Array] = {}
    for name, col in columns.items():
        a = np.asarray(col, dtype=float)
        if a.shape != (n,):
            raise DataError(f"{source}: column {name!r} has {a.shape[0]} values, 't' has {n}")
        bad = np.flatnonzero(~np.isfinite(a))
        if len(bad):
            raise DataError(f"{source}: column {name!r} is NaN or infinite at data row "
                            f"{int(bad[0]) + 1} (of {n})")
        data[name] = a
    dt = np.diff(t)
    back = np.flatnonzero(dt <= 0.0)
    if len(back):
        k = int(back[0]) + 1
        raise DataError(f"{source}: time is not strictly increasing at data row {k + 1} "
                        f"(t = {float(t[k])!r} s after {float(t[k - 1])!r} s)")
    step = float(np.median(dt))
    jitter = float((dt.max() - dt.min()) / step)
    resampled = False
    if jitter > JITTER_TOL:
        k = int(np.argmax(dt))
        if dt[k] > MAX_GAP * step:
            raise DataError(f"{source}: {dt[k]:.6g} s without a sample after data row "
                            f"{k + 1} (t = {float(t[k])!r} s), {dt[k] / step:.3g} times the "
                            f"median interval {step:.3g} s: accepted up to {MAX_GAP:g} times "
                            "(the log has missing samples; cut it there)")
        samples = (t[-1] - t[0]) / step + 1.0  # checked before the grid is allocated
        if samples > MAX_SAMPLES:
            raise DataError(f"{source}: {samples:.3g} samples on a uniform {step:.3g} s grid "
                            f"over its {t[-1] - t[0]:.6g} s: accepted up to "
                            f"{MAX_SAMPLES:.0e} samples (resample or split the log)")
        grid = t[0] + step * np.arange(int(np.floor((t[-1] - t[0]) / step + 1e-9)) + 1)
        warnings.warn(f"{source}: sampling interval varies by {100 * jitter:.1f} % "
                      f"({dt.min():.3g} to {dt.max():.3g} s); resampled onto a uniform "
                      f"{step:.3g} s grid by linear interpolation", ResampleWarning,
                      stacklevel=2)
        data = {name: (grid if name == "t" else np.interp(grid, t, a))
                for name, a in data.items()}
        resampled = True
    return TestLog(t=data["t"], voltage=data["voltage"], force=data["force"],
                   displacement=data.get("displacement"), current=data.get("current"),
                   source=source, resampled=resampled)
