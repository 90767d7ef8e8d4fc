"""Reference force signals [N] for the scenarios of ``twostage simulate``.

Each reference is a frozen dataclass, callable on an array of times [s], with
the facts the metrics need: ``amplitude`` (the size metrics are relative to),
``period`` (periodic references) and ``eval_start`` (when metrics start).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..errors import Range, ScenarioError, check_range
from ..linear import Array


def _positive(name: str, value: float) -> None:
    check_range(name, value, Range(0.0, None, lo_open=True), ScenarioError)


def _finite(name: str, value: float) -> None:
    if not np.isfinite(value):
        raise ScenarioError(f"{name} = {value!r}: expected a finite number")


class _Periodic:
    """Period and evaluation start of a reference with a ``freq`` [Hz]."""

    freq: float

    @property
    def period(self) -> float | None:
        return 1.0 / self.freq

    @property
    def eval_start(self) -> float:
        """After the first period (the transient from rest)."""
        return 1.0 / self.freq


class _Aperiodic:
    """No period: the metrics' last window is the final 10 % of the run."""

    @property
    def period(self) -> float | None:
        return None


@dataclass(frozen=True, kw_only=True)
class Step(_Aperiodic):
    """``initial`` until ``t_step``, then ``final`` [N].

    Parameters
    ----------
    initial, final : float
        The force before and after the step [N].
    t_step : float
        When it steps [s].
    """

    initial: float
    final: float
    t_step: float = 0.0
    kind: str = field(default="step", init=False)  #: The kind, for metrics and files.

    def __post_init__(self) -> None:
        _finite("initial", self.initial)
        _finite("final", self.final)
        check_range("t_step", self.t_step, Range(0.0, None, unit="s"), ScenarioError)

    def __call__(self, t: Array) -> Array:
        return np.where(np.asarray(t) >= self.t_step - 1e-12, self.final, self.initial)

    @property
    def amplitude(self) -> float:
        """The step size ``|final - initial|`` [N]."""
        return abs(self.final - self.initial)

    @property
    def eval_start(self) -> float:
        """When the metrics start [s]."""
        return self.t_step


@dataclass(frozen=True, kw_only=True)
class Sine(_Periodic):
    """``mean - amplitude cos(2 pi freq t)``: starts at its minimum, no jump [N].

    Parameters
    ----------
    mean, amplitude : float
        The mean and the amplitude [N].
    freq : float
        The frequency [Hz].
    """

    mean: float
    amplitude: float
    freq: float
    kind: str = field(default="sine", init=False)  #: The kind, for metrics and files.

    def __post_init__(self) -> None:
        _finite("mean", self.mean)
        _positive("amplitude", self.amplitude)
        _positive("freq", self.freq)

    def __call__(self, t: Array) -> Array:
        out: Array = self.mean - self.amplitude * np.cos(2 * np.pi * self.freq * np.asarray(t))
        return out


@dataclass(frozen=True, kw_only=True)
class Square(_Periodic):
    """Square wave between ``low`` and ``high`` [N], starting low, first rise at half a period.

    Parameters
    ----------
    low, high : float
        The two levels [N].
    freq : float
        The frequency [Hz].
    """

    low: float
    high: float
    freq: float
    kind: str = field(default="square", init=False)  #: The kind, for metrics and files.

    def __post_init__(self) -> None:
        _finite("low", self.low)
        _finite("high", self.high)
        _positive("freq", self.freq)
        if not self.low < self.high:
            raise ScenarioError(f"square low = {self.low:g} N is not below high = "
                                f"{self.high:g} N: the wave starts at low and rises to high")

    def __call__(self, t: Array) -> Array:
        phase = np.mod(np.asarray(t) * self.freq + 1e-9, 1.0)
        return np.where(phase >= 0.5, self.high, self.low)

    @property
    def amplitude(self) -> float:
        """The size the metrics are relative to [N]."""
        return abs(self.high - self.low) / 2.0


@dataclass(frozen=True, kw_only=True)
class Ramp(_Aperiodic):
    """``start`` until ``t0``, linear to ``end`` at ``t1``, then ``end`` [N].

    Parameters
    ----------
    start, end : float
        The forces before and after the ramp [N].
    t0, t1 : float
        When the ramp starts and ends [s].
    """

    start: float
    end: float
    t0: float
    t1: float
    kind: str = field(default="ramp", init=False)  #: The kind, for metrics and files.

    def __post_init__(self) -> None:
        _finite("start", self.start)
        _finite("end", self.end)
        if not (np.isfinite(self.t0) and np.isfinite(self.t1) and 0 <= self.t0 < self.t1):
            raise ScenarioError(
                f"ramp times t0 = {self.t0!r}, t1 = {self.t1!r}: need 0 <= t0 < t1 [s]")

    def __call__(self, t: Array) -> Array:
        out: Array = np.interp(np.asarray(t, dtype=float), [self.t0, self.t1],
                               [self.start, self.end])
        return out

    @property
    def amplitude(self) -> float:
        """The size the metrics are relative to [N]."""
        return abs(self.end - self.start) / 2.0

    @property
    def eval_start(self) -> float:
        """When the metrics start [s]."""
        return self.t0


@dataclass(frozen=True, kw_only=True, eq=False)
class Tabulated(_Aperiodic):
    """A reference given as samples, interpolated linearly, held after the last one [N].

    Parameters
    ----------
    times : ndarray
        Sample times [s], strictly increasing.
    values : ndarray
        The forces at them [N].
    source : str
        Where they came from (in error messages).
    """

    times: Array
    values: Array
    source: str = "<array>"
    kind: str = field(default="csv", init=False)  #: The kind, for metrics and files.

    def __post_init__(self) -> None:
        t, v = np.asarray(self.times, float), np.asarray(self.values, float)
        if t.ndim != 1 or t.shape != v.shape or len(t) < 2:
            raise ScenarioError(f"{self.source}: need at least two (time, force) samples")
        if not (np.all(np.isfinite(t)) and np.all(np.isfinite(v))):
            raise ScenarioError(f"{self.source}: times and forces must be finite numbers")
        if np.any(np.diff(t) <= 0):
            bad = int(np.argmax(np.diff(t) <= 0)) + 1
            raise ScenarioError(f"{self.source}: time must increase strictly (row {bad + 1})")

    def __call__(self, t: Array) -> Array:
        out: Array = np.interp(np.asarray(t, dtype=float), self.times, self.values)
        return out

    @property
    def amplitude(self) -> float:
        """The size the metrics are relative to [N]."""
        return float(np.ptp(self.values)) / 2.0

    @property
    def eval_start(self) -> float:
        """When the metrics start [s]."""
        return float(self.times[0])


@dataclass(frozen=True, kw_only=True, eq=False)
class Function(_Aperiodic):
    """A plain function of time as a reference: ``func(t)`` [N] for an array of times [s]
    (a function of one scalar time is called sample by sample).

    Parameters
    ----------
    func : callable
        Time [s] to force [N].
    amplitude : float
        Half its range over the run [N], which :func:`as_reference` measures (the
        metrics are relative to it; they start at t = 0).
    name : str
        Its name in error messages.
    """

    func: Callable[[Any], Any]
    amplitude: float = 0.0
    name: str = "<function>"
    kind: str = field(default="function", init=False)  #: The kind, for metrics and files.

    def __call__(self, t: Array) -> Array:
        times = np.asarray(t, dtype=float)
        try:
            out = np.asarray(self.func(times), dtype=float)
        except (TypeError, ValueError):
            out = np.empty(0)
        if out.shape != times.shape:  # a scalar function, or one that ignores its input
            try:
                out = np.array([float(self.func(float(v))) for v in times.ravel()]
                               ).reshape(times.shape)
            except (TypeError, ValueError) as exc:
                raise ScenarioError(f"reference {self.name}: expected a force [N] for each "
                                    f"time [s] ({exc})") from None
        if not np.all(np.isfinite(out)):
            k = int(np.argmax(~np.isfinite(out.ravel())))
            raise ScenarioError(f"reference {self.name} is {out.ravel()[k]!r} at t = "
                                f"{times.ravel()[k]:g} s: expected finite forces [N]")
        return out

    @property
    def eval_start(self) -> float:
        """When the metrics start [s]."""
        return 0.0


Reference = Step | Sine | Square | Ramp | Tabulated | Function


def as_reference(reference: Any, grid: Array) -> Any:
    """``reference`` as it is if it is one of this module's, else a :class:`Function`.

    Parameters
    ----------
    reference : reference or callable
        One of this module's references, or a function of time [s] to force [N].
    grid : ndarray
        The run's sample times [s]: the function's amplitude is half its range there.
    """
    if hasattr(reference, "kind") and hasattr(reference, "amplitude"):
        return reference
    if not callable(reference):
        raise ScenarioError(f"reference = {type(reference).__name__}: expected a reference of "
                            "twostage.references or a function of time [s] -> force [N]")
    name = getattr(reference, "__name__", type(reference).__name__)
    probe = Function(func=reference, name=name)
    return Function(func=reference, name=name, amplitude=float(np.ptp(probe(grid))) / 2.0)
