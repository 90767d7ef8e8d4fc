"""The engagement supervisor's parts, each small, stateful and tested on its own.

- :class:`Phase` -- the supervisor's phases;
- :class:`Consecutive` -- "this condition held for n consecutive samples";
- :class:`CurrentFilter` -- the first-order low-pass of the motor current;
- :class:`TravelEstimator` -- the nut travel from the motor current alone, eq. (2);
- :class:`ContactDetector` -- the current spike at contact;
- :class:`PreloadTrip` -- the filtered current above the trip current I_lim;
- :class:`StallMonitor` -- the motor driven into a stall for too long;
- :func:`current_out_of_range`, :func:`force_out_of_range` -- the sensor checks.

:class:`~twostage.control.supervisor.Supervisor` composes them; ``docs/engagement.md``
explains how each threshold was chosen.
"""

from __future__ import annotations

import math
from enum import StrEnum

from ..plant.stroke import MotorModel


class Phase(StrEnum):
    """A phase of the engagement (its value is the name logged and written to CSV)."""

    RELEASED = "RELEASED"
    STROKE = "STROKE"
    FORCE = "FORCE"
    HOLD = "HOLD"
    RELEASE = "RELEASE"
    FAULT = "FAULT"


class Consecutive:
    """True once a condition has held for ``samples`` consecutive samples.

    Parameters
    ----------
    samples
        the number of consecutive samples, >= 1
    """

    def __init__(self, samples: int) -> None:
        self.samples = int(samples)
        self.count = 0

    def reset(self) -> None:
        """Forget the run so far."""
        self.count = 0

    def update(self, condition: bool) -> bool:
        """Count this sample; True when the condition has held ``samples`` times in a row."""
        self.count = self.count + 1 if condition else 0
        return self.count >= self.samples


class CurrentFilter:
    """First-order low-pass of the motor current, ``i_f += alpha (i - i_f)``.

    Parameters
    ----------
    cutoff
        cut-off frequency [Hz]
    dt
        sample time [s]; ``alpha = 1 - exp(-2 pi cutoff dt)``
    """

    def __init__(self, cutoff: float, dt: float) -> None:
        self.alpha = 1.0 - math.exp(-2.0 * math.pi * cutoff * dt)
        self.value = 0.0

    def reset(self) -> None:
        """Start again from 0 A."""
        self.value = 0.0

    def update(self, current: float) -> float:
        """Filter one reading [A]; the filtered current [A]."""
        self.value += self.alpha * (current - self.value)
        return self.value


class TravelEstimator:
    """The nut's travel from home, estimated from the motor current through eq. (2).

    ``K omega = U - R i - L_m di/dt`` over one sample (the inductive term telescopes),
    with the nominal motor; the screw turns the motor angle into travel.

    Parameters
    ----------
    motor
        the nominal motor model (R, L, K)
    travel_per_rad
        nut travel per motor radian [m/rad]
    dt
        sample time [s]
    """

    def __init__(self, motor: MotorModel, travel_per_rad: float, dt: float) -> None:
        self.motor, self.travel_per_rad, self.dt = motor, travel_per_rad, dt
        self.reset()

    def reset(self) -> None:
        """At home (travel 0), no previous reading."""
        self.travel = 0.0
        self.speed = 0.0
        self._i_prev: float | None = None

    def update(self, current: float, voltage: float) -> float:
        """Integrate one sample: ``current`` read now [A], ``voltage`` applied over the
        sample that ended [V]; returns the travel [m] (``speed`` [rad/s] is kept)."""
        if self._i_prev is not None:
            m = self.motor
            i_mean = 0.5 * (current + self._i_prev)
            dtheta = (voltage * self.dt - m.R * i_mean * self.dt
                      - m.L * (current - self._i_prev)) / m.K
            self.travel += dtheta * self.travel_per_rad
            self.speed = dtheta / self.dt
        self._i_prev = current
        return self.travel


class ContactDetector:
    """Contact as a current spike: ``trip_samples`` filtered samples above a threshold.

    In the fast approach the threshold is the backstop ``contact_current``. In the
    slow approach it is also ``contact_rise`` above the running current: the larger
    of the nominal model's free-running current at the approach voltage
    (``running_current``) and the current learned while running (an average with time
    constant ``baseline_time``, frozen while the current is above it by more than
    ``baseline_freeze`` times the rise). The learned value only ever raises the
    threshold, so the approach's start-up transient, which rises from below, cannot
    trip it.

    Parameters
    ----------
    contact_current
        backstop threshold [A]
    contact_rise
        rise above the running current that is contact [A]
    running_current
        free-running current of the nominal motor at the approach voltage [A]
    trip_samples
        consecutive samples above the threshold
    baseline_time
        time constant of the learned running current [s]
    baseline_freeze
        the average freezes above ``baseline_freeze * contact_rise`` [-]
    dt
        sample time [s]
    """

    def __init__(self, *, contact_current: float, contact_rise: float, running_current: float,
                 trip_samples: int, baseline_time: float, baseline_freeze: float,
                 dt: float) -> None:
        self.contact_current, self.contact_rise = contact_current, contact_rise
        self.running_current = running_current
        self.baseline_freeze = baseline_freeze
        self._rate = 1.0 - math.exp(-dt / baseline_time)
        self.count = Consecutive(trip_samples)
        self.slow = False
        self.baseline: float | None = None

    def start(self, *, slow: bool) -> None:
        """Begin an approach (``slow``: the slow one, with the learned running current)."""
        self.slow = slow
        self.baseline = None
        self.count.reset()

    @property
    def level(self) -> float | None:
        """The running current the rise is measured from [A] (None before it is learned)."""
        return None if self.baseline is None else max(self.running_current, self.baseline)

    def update(self, current: float) -> bool:
        """One filtered current sample [A] (outside the blanking); True at contact."""
        spike = current > self.contact_current
        if self.slow:
            if self.baseline is None:
                self.baseline = current
            spike = spike or current - max(self.running_current, self.baseline) \
                > self.contact_rise
            if current - self.baseline < self.baseline_freeze * self.contact_rise:
                self.baseline += self._rate * (current - self.baseline)
        return self.count.update(spike)


class PreloadTrip:
    """The squeeze's end: the filtered current above the trip current for n samples.

    Parameters
    ----------
    trip_current
        I_lim, the current the wanted preload implies [A]
    trip_samples
        consecutive samples above it
    """

    def __init__(self, trip_current: float, trip_samples: int) -> None:
        self.trip_current = trip_current
        self.count = Consecutive(trip_samples)

    def reset(self) -> None:
        """A new squeeze."""
        self.count.reset()

    def update(self, current: float) -> bool:
        """One filtered current sample [A]; True when the preload is reached."""
        return self.count.update(current > self.trip_current)


class StallMonitor:
    """True once the motor has been driven into a stall for ``stall_time`` seconds.

    Parameters
    ----------
    level
        filtered current (in the driving direction) that counts as stalling [A]
    stall_time
        the longest stall the motor may bear [s]
    """

    def __init__(self, level: float, stall_time: float) -> None:
        self.level, self.stall_time = level, stall_time
        self.since: float | None = None

    def reset(self) -> None:
        """Not stalling."""
        self.since = None

    def update(self, t: float, *, driven: bool, current: float, voltage: float) -> bool:
        """One sample at time ``t`` [s]: is the motor ``driven`` (and not blanked), with the
        filtered ``current`` [A] at ``voltage`` [V]; True when the stall has lasted too long."""
        if not (driven and current * math.copysign(1.0, voltage) > self.level):
            self.since = None
            return False
        if self.since is None:
            self.since = t
        return t - self.since >= self.stall_time


def current_out_of_range(current: float, current_range: float) -> str | None:
    """The fault message for a motor-current reading outside the sensor's range, or None."""
    if math.isfinite(current) and abs(current) <= current_range:
        return None
    return (f"motor-current reading {current!r} A is outside the sensor range "
            f"[-{current_range:g}, {current_range:g}] A")


def force_out_of_range(force: float, force_min: float, force_max: float) -> str | None:
    """The fault message for a load-cell reading outside [force_min, force_max], or None."""
    if math.isfinite(force) and force_min <= force <= force_max:
        return None
    return f"load-cell reading {force!r} N is outside [{force_min:g}, {force_max:g}] N"
