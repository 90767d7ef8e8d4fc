"""The engagement supervisor's parts, each small, stateful and tested on its own.

- :class:`Phase` -- the supervisor's phases;
- :class:`Consecutive` -- "this condition held for n consecutive samples";
- :class:`CurrentFilter` -- the first-order low-pass of the motor current;
- :class:`TravelEstimator` -- the nut travel from the motor current alone, eq. (2);
- :class:`ContactDetector` -- the current spike at contact;
- :class:`PreloadTrip` -- the filtered current above the trip current I_lim;
- :class:`StallMonitor` -- the motor driven into a stall for too long;
- :class:`StartBlanking` -- the current checks off until a motor start's inrush settles;
- :class:`ResistanceMeter` -- the winding resistance measured with the rotor held;
- :class:`ForceTrip` -- the squeeze's end on the load cell, its latency compensated;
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

    def update(self, current: float, *, rise: bool = True) -> bool:
        """One filtered current sample [A] (outside the blanking); True at contact.
        ``rise`` False: the backstop alone (the running current is not yet learned: the
        approach's speed change is still settling)."""
        spike = current > self.contact_current
        if self.slow and rise:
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


class StartBlanking:
    """The current checks are blanked after a motor start until its inrush has settled.

    Settled: the filtered current changed by less than ``rate * dt`` for ``samples``
    samples in a row (the inrush decays with the mechanical time constant, longer for a hot
    winding, so a fixed time would be wrong at one end of the envelope or the other), and
    has fallen below half its peak since the start (a current held flat by the driver's
    limit or by a stalled rotor has not settled); at most ``longest`` after the start.
    ``rate = 0`` blanks for ``longest``.

    Parameters
    ----------
    rate
        the settled current's largest change [A/s]
    samples
        consecutive settled samples
    longest
        the longest blanking [s]
    dt
        sample time [s]
    """

    def __init__(self, *, rate: float, samples: int, longest: float, dt: float) -> None:
        self.step_limit = rate * dt
        self.longest = longest
        self.count = Consecutive(samples)
        self.start(-math.inf)

    def start(self, t: float, *, inrush: bool = True) -> None:
        """A motor start at ``t`` [s]; without ``inrush`` nothing is blanked."""
        self._start = t if inrush else -math.inf
        self._settled = not inrush
        self._last: float | None = None
        self._peak = 0.0
        self.count.reset()

    def update(self, t: float, current: float) -> bool:
        """One filtered current [A] at ``t`` [s]; True while the checks are blanked."""
        if self._settled:
            return False
        if t - self._start >= self.longest - 1e-12:
            self._settled = True
            return False
        last, self._last = self._last, current
        self._peak = max(self._peak, abs(current))
        flat = last is not None and abs(current - last) < self.step_limit and \
            abs(current) < 0.5 * self._peak
        if self.step_limit > 0.0 and self.count.update(flat):
            self._settled = True
            return False
        return True


class ResistanceMeter:
    """The winding resistance from samples with the rotor held (``U = R i``: no back-EMF,
    and the inductive term gone once the current loop has settled).

    ``R = sum U_k / sum i_k`` over the samples kept (the first ``drop`` are the current
    loop's transient); the winding temperature follows from copper's coefficient,
    ``T = T_ref + (R / R_ref - 1) / alpha``.
    """

    def __init__(self, drop: int = 1) -> None:
        self.drop = drop
        self.reset()

    def reset(self) -> None:
        """A new measurement."""
        self._u = self._i = 0.0
        self.samples = 0
        self._seen = 0

    def update(self, voltage: float, current: float) -> None:
        """One sample: the driver's applied ``voltage`` [V] and the measured ``current`` [A]."""
        self._seen += 1
        if self._seen > self.drop:
            self._u += voltage
            self._i += current
            self.samples += 1

    @property
    def value(self) -> float | None:
        """The measured resistance [Ohm], None before a sample with current."""
        return self._u / self._i if self.samples and self._i > 0.0 else None


class ForceTrip:
    """The squeeze's end on the load cell: the force predicted ``latency`` ahead,
    ``F_k + slope_k latency``, at or above the wanted preload for ``samples`` samples
    (the slope a least-squares line through the last ``window`` readings). ``latency`` is
    what passes between a reading and the force ceasing to rise: the load cell's lag, the
    I/O delay and the trip's own confirmation samples (``docs/engagement.md``).

    Parameters
    ----------
    target
        the preload to latch [N]
    latency
        the compensated latency [s]
    samples
        consecutive samples at or above the target
    dt
        sample time [s]
    window
        readings in the slope's fit (>= 2)
    """

    def __init__(self, *, target: float, latency: float, samples: int, dt: float,
                 window: int = 5) -> None:
        self.target, self.latency, self.dt, self.window = target, latency, dt, window
        self.count = Consecutive(samples)
        self.reset()

    def reset(self) -> None:
        """A new squeeze."""
        self._f: list[float] = []
        self.count.reset()
        self.slope = 0.0

    def update(self, force: float) -> bool:
        """One load-cell reading [N]; True when the preload is reached."""
        f = self._f
        f.append(force)
        if len(f) > self.window:
            del f[0]
        n = len(f)
        if n >= 2:  # least-squares slope through (j dt, f_j), j = 0 .. n - 1
            mean_j, mean_f = (n - 1) / 2.0, sum(f) / n
            sxx = sum((j - mean_j) ** 2 for j in range(n))
            self.slope = max(0.0, sum((j - mean_j) * (v - mean_f) for j, v in enumerate(f))
                             / sxx / self.dt)
        return self.count.update(force + self.slope * self.latency >= self.target)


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
