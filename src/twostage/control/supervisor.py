"""The engagement supervisor: a small explicit state machine over the two stages.

Phases (the paper's operating strategy, section "DC motor and lead screw and
nut assembly"; ``docs/engagement.md`` explains every step and value)::

    RELEASED --engage--> STROKE --preload latched--> FORCE --within band--> HOLD
    HOLD --release--> RELEASE --home gap reached--> RELEASED
    any active phase --fault--> FAULT (motor voltage off, stack to rest)

STROKE runs through five steps, each logged as a transition:

1. ``fast``: ``fast_voltage`` until the estimated travel reaches ``fast_travel``;
2. ``approach``: ``approach_voltage`` until *contact* is detected -- the current,
   low-pass filtered and blanked during the start-up inrush, stays
   ``contact_rise`` above the running current for ``trip_samples`` samples (the
   current spike; :class:`~twostage.control.monitors.ContactDetector`);
3. ``brake``: the motor is shorted (0 V) for ``brake_time``; the self-locking
   screw keeps whatever force the approach's impact left, below the preload;
4. ``squeeze``: the voltage rises towards ``(1 + squeeze_margin) R I_lim`` with time
   constant ``squeeze_time`` until the filtered current stays above the trip
   current ``I_lim`` for ``trip_samples`` samples; then the voltage is cut and the
   screw latches the preload. ``I_lim`` follows from the wanted preload:
   ``I_lim = (F_pre + F_spring) lead / (2 pi eta_s eta_g n K)``
   (:meth:`~twostage.plant.stroke.ScrewModel.trip_current`). The squeeze is slow
   (quasi-static), so the preload is set by the motor torque, not by the rotor's
   kinetic energy;
5. ``settle``: 0 V for ``settle_time``; the load cell's mean over its last
   ``preload_samples`` samples is the preload, the operating point handed to the
   force-phase controller (the hand-over, :attr:`Supervisor.stroke_end_time`).

A squeeze whose current stays low once the ramp is done reveals a false
contact and resumes the approach. Only the motor current is measured in the
stroke phase; the nut travel is estimated from it through eq. (2),
``omega = (U - R i - L_m di/dt) / K`` (:class:`~twostage.control.monitors.TravelEstimator`).
The parts -- filter, travel estimate, contact detector, preload trip, stall and
sensor checks -- are the small components of :mod:`twostage.control.monitors`.
In FORCE and HOLD the force-phase controller (the paper's MPC by default)
drives the stack so that the total force -- preload plus piezo force -- tracks
the target.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import cast

from ..errors import ScenarioError
from ..params import RigParams
from ..plant.sensor import StateSensor
from ..plant.stroke import ContactLoad, MotorModel, ScrewModel
from .monitors import (
    Consecutive,
    ContactDetector,
    CurrentFilter,
    ForceTrip,
    Phase,
    PreloadTrip,
    ResistanceMeter,
    StallMonitor,
    StartBlanking,
    TravelEstimator,
    current_out_of_range,
    force_out_of_range,
)
from .mpc import MPC
from .plugin import adapt, check_command
from .protocols import HandOverController

#: The phase names, in order (``Phase`` members are these strings).
PHASES = tuple(p.value for p in Phase)
#: Fault names, as reported in the JSON ``fault`` key.
FAULTS = ("no_contact", "stall", "current_sensor", "force_sensor", "unreachable_reference",
          "open_winding", "overtemperature", "supply")
#: The stroke strategy of the paper and of releases up to 0.11 (the voltage squeeze tripped
#: on the nominal motor's current, a fixed 30 ms blanking, no tare): what the actuator FMU
#: implements in C, and the baseline the force squeeze is measured against.
PAPER_STRATEGY = {"supervisor.squeeze": "voltage", "supervisor.tare": False,
                  "supervisor.blanking": 0.03, "supervisor.blanking_rate": 0.0}
#: A measured winding more than this above ``winding_limit`` is no winding: the rotor moved
#: during the measurement [K] (Supervisor._measured_winding).
PLAUSIBLE_MARGIN = 60.0
#: Tolerance of the time comparisons: sample times are k dt, rounded [s].
_T_EPS = 1e-12


@dataclass(frozen=True, kw_only=True)
class Transition:
    """One logged change of phase or step: when, from, to and why."""

    time: float
    source: str
    target: str
    cause: str


@dataclass(frozen=True, kw_only=True)
class Fault:
    """A detected fault: its name (one of :data:`FAULTS`), when, and a one-line message."""

    name: str
    time: float
    message: str


_INF = math.inf


#: The supervisor's force-phase controller (:class:`~.protocols.HandOverController`).
ForceController = HandOverController


class Supervisor:
    """The state machine of one actuator; call :meth:`step` once per sample.

    Parameters
    ----------
    rig
        the nominal rig the supervisor believes in (its thresholds and models)
    controller_factory
        builds the force-phase controller at the hand-over from the rig
        with ``load.preload`` set to the measured preload, the new operating point
        (default: the paper's MPC, :meth:`MPC.from_rig`)

    Attributes
    ----------
    phase
        the current :class:`~twostage.control.monitors.Phase`
    step_name
        the step within STROKE or RELEASE ("" otherwise)
    transitions
        every change of phase or step, in order
    fault
        the fault that stopped the actuator, or None
    trip_current
        I_lim [A] for the wanted preload ``rig.load.preload``
    contact_time
        when contact was detected [s], or None
    latch_time
        when the preload was latched (voltage cut) [s], or None
    stroke_end_time
        when the stroke phase ended with the preload latched and measured --
        the settle step left for FORCE (the hand-over) or for a fault [s], or None
    preload
        the measured preload handed to the force phase [N], or None
    travel
        the estimated nut travel from home [m]
    """

    def __init__(self, rig: RigParams,
                 controller_factory: Callable[[RigParams], ForceController | MPC] | None = None
                 ) -> None:
        self.rig = rig
        self._kv = rig.force_per_volt  # [N/V], a property chain: computed once
        self.dt = dt = rig.controller.dt
        self.sp = sp = rig.supervisor
        self.motor = MotorModel.from_rig(rig)
        self.screw = ScrewModel.from_rig(rig)
        load = ContactLoad.from_rig(rig)
        self._load = load
        supply = rig.motor.supply_voltage
        for key, value in (("fast_voltage", sp.fast_voltage),
                           ("approach_voltage", sp.approach_voltage),
                           ("release_voltage", sp.release_voltage),
                           ("relatch_voltage", sp.relatch_voltage)):
            if value > supply:
                raise ScenarioError(
                    f"supervisor.{key} = {value:g} V is out of range: accepted (0, "
                    f"{supply:g}] V (motor.supply_voltage)")
        #: The nominal rig's force per ampere, 2 pi eta_s eta_g n K / lead [N/A].
        self.nominal_force_per_amp = 1.0 / self.screw.trip_current(1.0, self.motor.K)
        self.force_per_amp = self.nominal_force_per_amp
        self._plan(rig.load.preload, check_supply=True)
        self.controller_factory: Callable[[RigParams], ForceController | MPC] = \
            controller_factory or MPC.from_rig
        spring = self.screw.motor_torques(load.spring(rig.load.gap))[0]
        speed = self.motor.steady_speed(sp.approach_voltage, spring)
        #: Free-running current at the approach voltage, nominal model [A].
        self.running_current = (sp.approach_voltage - self.motor.K * speed) / self.motor.R
        #: The approach's free-running speed, nominal model [rad/s].
        self.approach_speed = speed
        # the parts (twostage.control.monitors)
        self.filter = CurrentFilter(sp.current_filter_hz, dt)
        self.travel_estimate = TravelEstimator(self.motor, self.screw.travel_per_rad, dt)
        self.contact = ContactDetector(
            contact_current=sp.contact_current, contact_rise=sp.contact_rise,
            running_current=self.running_current, trip_samples=sp.trip_samples,
            baseline_time=sp.baseline_time, baseline_freeze=sp.baseline_freeze, dt=dt)
        self.engaged = Consecutive(sp.engaged_samples)
        self.force_contact = Consecutive(sp.trip_samples)
        #: The load cell's contact threshold, contact_force or 5 sigma of its noise [N].
        self.contact_force = max(sp.contact_force, 5.0 * rig.sensor.noise_std)
        self.blanking = StartBlanking(rate=sp.blanking_rate, samples=sp.trip_samples + 1,
                                      longest=sp.blanking, dt=dt)
        self.approach_settling = StartBlanking(rate=sp.blanking_rate,
                                               samples=sp.trip_samples + 1,
                                               longest=sp.blanking, dt=dt)
        self.resistance_meter = ResistanceMeter(drop=2)
        bw = rig.sensor.bandwidth
        #: The trip's latency: the cell's lag, the I/O delay and its confirmation [s].
        self.force_latency = (1.0 / (2.0 * math.pi * bw) if bw > 0 else 0.0) \
            + rig.timing.io_delay * dt + (sp.trip_samples - 1.0) * dt
        self.reset()

    def _plan(self, preload: float, *, check_supply: bool = False) -> None:
        """The trip current, squeeze voltage, trip and stall monitors for ``preload`` [N].

        The voltage squeeze trips at ``I_lim`` of the nominal motor and screw; the force
        squeeze plans ``I_lim`` from the learned force per ampere and backs it up with
        ``backstop`` times that (within the driver's limit and the sensor's range)."""
        rig, sp = self.rig, self.sp
        force = preload + self._load.spring(rig.load.gap)
        if sp.squeeze == "force":
            self.trip_current = force / self.force_per_amp
        else:
            self.trip_current = self.screw.trip_current(force, self.motor.K)
        self.squeeze_voltage = (1.0 + sp.squeeze_margin) * self.motor.R * self.trip_current
        limit = rig.motor.driver_current_limit
        backstop = min(sp.backstop * self.trip_current, 0.95 * sp.current_range)
        #: the force squeeze's current backstop [A]
        self.backstop_current = min(backstop, limit) if limit > 0 else backstop
        supply = rig.motor.supply_voltage
        if (check_supply or sp.squeeze == "voltage") and self.squeeze_voltage > supply:
            needed = supply / ((1.0 + sp.squeeze_margin) * self.motor.R)
            f_max = preload * needed / self.trip_current
            raise ScenarioError(
                f"load.preload = {preload:g} N needs a trip current of "
                f"{self.trip_current:.3g} A and a squeeze voltage of {self.squeeze_voltage:.3g} V, "
                f"above motor.supply_voltage = {supply:g} V: accepted preload up to "
                f"about {f_max:.4g} N")
        #: the preload the stroke phase is to latch [N]
        self.planned_preload = preload
        self.trip = PreloadTrip(self.trip_current, sp.trip_samples)
        self.stall = StallMonitor(sp.stall_fraction * self.trip_current, sp.stall_time)

    # --- commands -------------------------------------------------------------
    def reset(self) -> None:
        """RELEASED at home, no history."""
        self.phase = Phase.RELEASED
        self.step_name = ""
        self.transitions: list[Transition] = []
        self.fault: Fault | None = None
        self.target: float | None = None
        self.contact_time: float | None = None
        self.latch_time: float | None = None
        self.stroke_end_time: float | None = None
        self.preload: float | None = None
        self.filter.reset()
        self.travel_estimate.reset()
        self.travel_estimate.motor = self.motor
        self.contact.start(slow=False)
        self.trip.reset()
        self.stall.reset()
        self.engaged.reset()
        self._back_off_to = 0.0
        self._unload_time = 0.0
        self._reference = 0.0
        self._u_motor = 0.0
        self._u_piezo = self.sp.piezo_rest_voltage
        self._t = 0.0
        self._step_start = 0.0
        self._stroke_start = 0.0
        self._motor_start = 0.0
        self._preload_samples: list[float] = []
        self._sensor: StateSensor | None = None
        self.controller: ForceController | MPC | None = None
        self._pending: str | None = None
        self._stack_state = (0.0, 0.0)
        self._relatch: tuple[float, float] | None = None  # (preload, target) under way
        self._relatch_to: tuple[float, float] | None = None  # commanded
        self._relatch_up = False  # the relatch under way squeezes on (a higher preload)
        self.motor_mode = "voltage"  # what the motor command is: "voltage" [V] or "current" [A]
        self._bus: float | None = None
        self._applied: float | None = None
        self._blank_now = False
        self._settling_now = False
        self._start_peak: float | None = None
        self._tare_sum, self._tare_n = 0.0, 0
        #: when the power-good signal went low [s], or None
        self.power_loss_time: float | None = None
        self._reserve_low_since: float | None = None
        #: the load cell's zero, measured while released [N]
        self.tare = 0.0
        #: the learned approach (supervisor.approach = "learned"): the estimated travel from
        #: home to the last engagement's contact [m]; the contact predicted for the next
        #: engagement from its home [m]; the learned wear drift per engagement [m]; the spread
        #: of the prediction errors [m]; engagements learned from. All None or 0 until the
        #: first contact: reset() forgets them.
        self.kiss_point: float | None = None
        self.next_kiss: float | None = None
        self.wear_drift = 0.0
        self.kiss_spread = 0.0
        self.kiss_learned = 0
        self._contact_travel: float | None = None
        self._learn_pending = False
        #: a pre-fill under way or done, no engage yet (:meth:`prefill`)
        self.prefilling = False
        #: the engagement is a stop's (:meth:`engage` ``stop``)
        self.stopping = False
        #: where this engagement's fast step ends [m]
        self.slow_point = self.sp.fast_travel
        #: the winding resistance measured in the last squeeze [Ohm], and its temperature
        #: [degC] (None before the first)
        self.winding_resistance: float | None = None
        self.winding_temperature: float | None = None
        self._r_temperature = math.nan
        #: the force squeeze's facts: squeezes, supply-limited time [s], how it tripped
        self.squeezes = 0
        self._backed_off = False
        self._false_contacts = 0
        self._contact_by_force = False
        self._approach_voltage = self.sp.approach_voltage
        self._f_floor: float | None = None
        self._f_smooth = 0.0
        self.supply_limited_time = 0.0
        self.trip_kind: str | None = None
        self._squeeze: dict[str, float] = {}
        # the learned force per ampere starts again from the nominal rig's
        if self.force_per_amp != self.nominal_force_per_amp or \
                self.planned_preload != self.rig.load.preload:
            self.force_per_amp = self.nominal_force_per_amp
            self._plan(self.rig.load.preload)

    def engage(self, target: float, *, stop: bool = False) -> None:
        """Command a clamp of ``target`` newtons (acted on at the next :meth:`step`).

        Parameters
        ----------
        target : float
            The clamp force [N].
        stop : bool
            A stop under way (an ABS's): time is distance, so a preload latched above its
            tolerance is handed over instead of backed off and approached again, the target
            then within what the stack reaches from it.
        """
        if not (isinstance(target, (int, float)) and math.isfinite(target) and target > 0):
            raise ScenarioError(f"target force = {target!r} is out of range: accepted (0, inf) N")
        self.target = float(target)
        self.stopping = bool(stop)
        self._pending = "engage"

    def release(self) -> None:
        """Command the release (acted on at the next :meth:`step`)."""
        self._pending = "release"

    def prefill(self) -> None:
        """Close the clearance now, a stop being anticipated (a vehicle's pre-fill command;
        acted on at the next :meth:`step`, in RELEASED): the stroke phase runs to the
        contact and its brake, then waits in ``STROKE/prefilled`` with the motor off, the
        self-locking screw holding the pad at the rotor with the contact's light force. An
        :meth:`engage` then starts the squeeze at once; a :meth:`release` backs off home.
        An engage during the pre-fill's stroke makes it an engagement."""
        self._pending = "prefill"

    def relatch(self, preload: float, target: float) -> None:
        """Latch another preload without going home (acted on at the next :meth:`step`, in
        FORCE or HOLD): the stack to rest, the nut back ``relatch_back_off``, a slow
        approach at ``relatch_voltage``, contact, squeeze to the new trip current, settle,
        and the force phase again towards ``target`` [N]. A higher preload (the force
        squeeze) needs no back-off: the stack to rest, then the squeeze on from the pad's
        present force. An application's way to move the stack's force range (an ABS on a
        low-friction road, or a hot pad that needs more than the range's top).

        Parameters
        ----------
        preload : float
            The new preload [N].
        target : float
            The clamp force after it [N].
        """
        for name, value in (("preload", preload), ("target force", target)):
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ScenarioError(f"{name} = {value!r} is out of range: accepted (0, inf) N")
        lo, hi = self.force_range(preload)
        self._relatch_to = (float(preload), min(hi, max(lo, float(target))))
        self._pending = "relatch"

    @property
    def max_preload(self) -> float:
        """The largest preload the force squeeze can latch [N]: 90 % of the least of the
        driver's current limit, 95 % of the current sensor's range and what the supply drives
        through a hot winding (0.7 U / R: R at 125 degC is 1.39 times the nominal) at the
        learned force per ampere, less the return spring."""
        limit = self.rig.motor.driver_current_limit
        amps = min(0.95 * self.sp.current_range,
                   0.7 * self.rig.motor.supply_voltage / self.motor.R)
        if limit > 0:
            amps = min(amps, limit)
        return 0.9 * amps * self.force_per_amp - self._load.spring(self.rig.load.gap)

    @property
    def relatches(self) -> int:
        """Preloads latched again since the engagement began."""
        return sum(1 for tr in self.transitions if tr.cause.startswith("relatch to"))

    def track(self, target: float) -> float:
        """Move the clamp-force target of an engaged actuator without a transition (an
        application's continuous reference: the ABS's, the launch's): clipped to the force
        range the latched preload allows (the planned preload before the hand-over) and
        returned; the force reference still moves to it at ``force_rate``. Ignored (and the
        target returned) in RELEASED, RELEASE and FAULT.

        Parameters
        ----------
        target : float
            The new clamp-force target [N].
        """
        if not math.isfinite(target):
            raise ScenarioError(f"target force = {target!r} is out of range: accepted a "
                                "finite force [N]")
        if self.phase not in (Phase.STROKE, Phase.FORCE, Phase.HOLD):
            return target
        lo, hi = self.force_range(self.preload if self.preload is not None
                                  else self.planned_preload)
        self.target = min(hi, max(lo, float(target)))
        return self.target

    @property
    def travel(self) -> float:
        """The estimated nut travel from home [m]."""
        return self.travel_estimate.travel

    @property
    def reachable_range(self) -> tuple[float, float]:
        """The total force the stack can produce above the wanted preload [N]."""
        return self.force_range(self.rig.load.preload)

    def force_range(self, preload: float) -> tuple[float, float]:
        """(lowest, highest) total force with ``preload`` over the voltage range [N].

        Parameters
        ----------
        preload : float
            The latched preload [N].
        """
        kv = self._kv
        rest = self.sp.piezo_rest_voltage
        return (preload + kv * (self.rig.piezo.u_min - rest),
                preload + kv * (self.rig.piezo.u_max - rest))

    # --- the state machine ----------------------------------------------------
    def _go(self, phase: Phase, step_name: str, cause: str) -> None:
        if self.phase is Phase.STROKE and self.step_name == "settle":
            self.stroke_end_time = self._t
        src = self.phase + (f"/{self.step_name}" if self.step_name else "")
        dst = phase + (f"/{step_name}" if step_name else "")
        self.transitions.append(Transition(time=self._t, source=src, target=dst, cause=cause))
        self.phase, self.step_name = phase, step_name
        self._step_start = self._t
        self._f_floor = None
        # every count of consecutive samples starts again with the new step
        self.contact.count.reset()
        self.force_contact.reset()
        self.trip.reset()
        self.engaged.reset()

    def _trip_fault(self, name: str, message: str) -> None:
        self.fault = Fault(name=name, time=self._t, message=message)
        self._go(Phase.FAULT, "", f"{name}: {message}")
        self._u_motor = 0.0
        self.motor_mode = "voltage"  # the motor off
        self._u_piezo = self.sp.piezo_rest_voltage

    def _start_motor(self, voltage: float, *, inrush: bool = True) -> None:
        """Apply ``voltage``; with ``inrush`` the current checks are blanked until it settles
        (:class:`~twostage.control.monitors.StartBlanking`) and an open winding is looked
        for over the first samples."""
        self._u_motor = voltage
        self.motor_mode = "voltage"
        self._motor_start = self._t
        self.blanking.start(self._t, inrush=inrush)
        self._blank_now = inrush
        self._start_peak = 0.0 if inrush and voltage != 0.0 else None
        self.stall.reset()

    def _unreachable(self, preload: float, when: str) -> bool:
        assert self.target is not None
        lo, hi = self.force_range(preload)
        if lo <= self.target <= hi:
            return False
        bound, side, least = (hi, "above", "at least") if self.target > hi else \
            (lo, "below", "at most")
        need = self.target - (bound - preload)  # the preload that puts the target at the edge
        self._trip_fault("unreachable_reference", (
            f"target {self.target / 1e3:.4g} kN is {side} the {bound / 1e3:.4g} kN the stack "
            f"can reach from the {preload / 1e3:.4g} kN preload ({when}); a preload of "
            f"{least} {need / 1e3:.4g} kN would be needed"))
        return True

    def _thermal_step(self, current: float) -> None:
        """With ``thermal.model`` on, the last measured winding temperature carried on by the
        rig's one-node model, ``C dT/dt = R(T) i^2 - (T - ambient) / R_th``, on the measured
        current; the travel estimate's R follows it (every 0.5 K)."""
        th, temp = self.rig.thermal, self.winding_temperature
        if not th.model or temp is None:
            return
        r = self.rig.motor.resistance * th.factor(temp)[0]
        temp += self.dt / th.time_constant * (r * current * current * th.thermal_resistance
                                              - (temp - th.ambient_temperature))
        self.winding_temperature = temp
        if abs(temp - self._r_temperature) > 0.5:
            self._r_temperature = temp
            self.winding_resistance = r
            self.travel_estimate.motor = dataclasses.replace(self.travel_estimate.motor, R=r)

    def _update_current(self, i_meas: float) -> bool:
        """Filter the current and integrate the travel estimate; False on a sensor fault."""
        message = current_out_of_range(i_meas, self.sp.current_range)
        if message is not None:
            self._trip_fault("current_sensor", message)
            return False
        self.filter.update(i_meas)
        self._thermal_step(i_meas)
        if self._applied is not None and self.sp.squeeze == "force":
            applied = self._applied  # the driver's report (the voltage squeeze: the command)
        elif self.motor_mode == "current":
            applied = self.travel_estimate.motor.R * i_meas
        else:
            applied = self._u_motor if self._bus is None else \
                min(max(self._u_motor, -self._bus), self._bus)
        self.travel_estimate.update(i_meas, applied)
        self._blank_now = self.blanking.update(self._t, self.filter.value)
        self._settling_now = self.approach_settling.update(self._t, self.filter.value)
        if self._start_peak is not None:
            self._start_peak = max(self._start_peak, abs(self.filter.value))
            if self._t - self._motor_start >= 5 * self.dt - _T_EPS:
                u = abs(self._u_motor) if self._bus is None else \
                    min(abs(self._u_motor), self._bus)
                expected = u / self.motor.R
                if self._start_peak < self.sp.open_fraction * expected:
                    self._trip_fault("open_winding", (
                        f"motor current at most {self._start_peak:.3g} A over 5 samples at "
                        f"{u:.3g} V (expected about {expected:.3g} A): open winding or "
                        "driver"))
                    return False
                self._start_peak = None
        return True

    @property
    def _blanked(self) -> bool:
        """The current checks are off: a motor start's inrush has not settled."""
        return self._blank_now

    def _check_stall(self) -> bool:
        """True (and FAULT) when the motor has been driven into a stall for too long."""
        if self.step_name == "squeeze" and self.sp.squeeze == "force":
            return False  # bounded by its backstop and its supply timeout
        driven = (self._u_motor != 0.0 or self.step_name == "squeeze") and not self._blanked
        if self.stall.update(self._t, driven=driven, current=self.filter.value,
                             voltage=self._u_motor):
            self._trip_fault("stall", (
                f"motor current above {self.stall.level:.3g} A for {self.sp.stall_time:g} s "
                f"at {self._u_motor:.3g} V (motor stalled: trip current "
                f"{self.trip_current:.3g} A not reached)"))
            return True
        return False

    def _check_force(self, f_meas: float) -> bool:
        """The load cell's range check, on its raw reading (the tare added back)."""
        message = force_out_of_range(f_meas + self.tare, self.sp.force_min, self.sp.force_max)
        if message is not None:
            self._trip_fault("force_sensor", message)
            return False
        return True

    def step(self, t: float, current_meas: float, force_meas: float,
             stack_state: tuple[float, float] = (0.0, 0.0), *,
             bus_voltage: float | None = None,
             applied_voltage: float | None = None,
             power_good: bool = True) -> tuple[float, float]:
        """One sample: read the sensors, maybe change phase, and return the voltages.

        Parameters
        ----------
        t
            time [s]
        current_meas
            motor-current reading [A]
        force_meas
            load-cell reading [N]
        stack_state
            the stack's state (x [m], x' [m/s]) from an ideal state sensor; read
            only with ``sensor.state_estimate = "full"`` (its x', the rest comes from the
            load cell)
        bus_voltage
            the driver's supply reading [V] (None: the nominal supply)
        applied_voltage
            the driver's report of the mean voltage it applied over the sample that ended
            [V] (None: the command, within the supply)
        power_good
            the board net's power-good signal: False in an active phase starts the release
            on the reserve (:meth:`_power_lost`; ``docs/engagement.md``, "Power loss")

        Returns
        -------
        (motor command, stack voltage command [V]) for the next sample: the motor command
        is a voltage [V], or a current [A] for the driver's current loop while
        :attr:`motor_mode` is ``"current"`` (the force squeeze)
        """
        self._t = t
        self._stack_state = stack_state
        self._bus, self._applied = bus_voltage, applied_voltage
        pending, self._pending = self._pending, None
        if self.phase is Phase.FAULT:
            return 0.0, self.sp.piezo_rest_voltage
        if not power_good and self.power_loss_time is None:
            self.power_loss_time = t
            if self.phase in (Phase.STROKE, Phase.FORCE, Phase.HOLD):
                pending = "power-loss"
        if self.phase is Phase.RELEASED:
            if self.sp.tare and math.isfinite(force_meas):  # the zero of an unloaded cell
                self._tare_sum += force_meas
                self._tare_n += 1
            self._thermal_step(0.0)
        else:
            force_meas -= self.tare
            if not self._update_current(current_meas):
                return self._u_motor, self._u_piezo
        if pending == "power-loss":
            self._power_lost()
        elif self.power_loss_time is not None and self._reserve_empty():
            return self._u_motor, self._u_piezo
        else:
            _HANDLERS[self.phase](self, pending, current_meas, force_meas)
        return self._u_motor, self._u_piezo

    # --- power loss -----------------------------------------------------------
    def _power_lost(self) -> None:
        """The board net lost in an active phase: the release on the reserve -- back home
        from the stroke's approach, else the stack to rest and the nut backed off the home
        gap from the contact (the release path of ``docs/engagement.md``, "Power loss")."""
        cause = "power lost (power-good low): release on the reserve"
        self._pending = None
        self._u_motor, self.motor_mode = 0.0, "voltage"  # a squeeze's current loop off
        if self.phase is Phase.STROKE and self.step_name in ("fast", "approach"):
            self._go(Phase.RELEASE, "back_off", cause + "; back home")
            self._start_motor(-self.sp.release_voltage)
            self._back_off_to = 0.0
            return
        if self.phase is Phase.STROKE and self.contact_time is None:
            self._back_off_to = 0.0  # (no contact: home)
        self._begin_release(cause)

    def _reserve_empty(self) -> bool:
        """After a power loss, the reserve below half the nominal supply for
        ``power_loss_time``: the supply fault (the screw keeps what it holds); True then."""
        if self.phase is Phase.RELEASED:
            return False
        supply = self.rig.motor.supply_voltage
        low = self._bus is not None and self._bus < 0.5 * supply
        if not low:
            self._reserve_low_since = None
            return False
        if self._reserve_low_since is None:
            self._reserve_low_since = self._t
        if self._t - self._reserve_low_since < self.sp.power_loss_time - _T_EPS:
            return False
        self._trip_fault("supply", (
            f"power lost at {self.power_loss_time:.4g} s and the reserve at {self._bus:.3g} V, "
            f"below half the nominal {supply:g} V, for {self.sp.power_loss_time:g} s: the "
            "release cannot run; the self-locking screw keeps the clamp"))
        return True

    # --- phases ---------------------------------------------------------------
    def _released(self, pending: str | None, i_meas: float, f_meas: float) -> None:
        if pending not in ("engage", "prefill"):
            return
        self.prefilling = pending == "prefill"
        if self._tare_n:
            self.tare = self._tare_sum / self._tare_n
            self._tare_sum, self._tare_n = 0.0, 0
            if abs(self.tare) > self.sp.tare_limit:
                self._trip_fault("force_sensor", (
                    f"load-cell zero {self.tare:.4g} N while released, beyond "
                    f"+-{self.sp.tare_limit:g} N (supervisor.tare_limit)"))
                return
            f_meas -= self.tare
        if self._over_temperature():
            return
        supply = self.rig.motor.supply_voltage
        if self.power_loss_time is not None:
            self._trip_fault("supply", (
                f"power lost at {self.power_loss_time:.4g} s (power-good low): no engagement "
                "on the reserve"))
            return
        if self._bus is not None and self._bus < 0.5 * supply:
            self._trip_fault("supply", (
                f"the motor supply reads {self._bus:.3g} V, below half its nominal "
                f"{supply:g} V (motor.supply_voltage): no engagement"))
            return
        if not self.prefilling and self._unreachable(self.rig.load.preload, "planned preload"):
            return
        self.travel_estimate.reset()
        self.filter.reset()
        self._false_contacts = 0
        self._backed_off = False
        self._contact_travel = None
        self._learn_pending = True
        self.slow_point = self._slow_point()
        if not self._update_current(i_meas):
            return
        self._stroke_start = self._t
        what = "pre-fill (close the clearance)" if self.prefilling else \
            f"engage to {self.target / 1e3:.4g} kN"  # type: ignore[operator]
        self._go(Phase.STROKE, "fast", f"{what} commanded; "
                 f"fast to {self.slow_point * 1e3:.3g} mm"
                 + (" (the learned kiss point less its margin)" if self._predicting else ""))
        self.contact.start(slow=False)
        self._start_motor(self.sp.fast_voltage)

    @property
    def _predicting(self) -> bool:
        """The learned approach with a kiss point to predict the contact from."""
        return self.sp.approach == "learned" and self.next_kiss is not None

    def _slow_point(self) -> float:
        """Where the fast step ends [m]: the learned approach's predicted kiss point less
        ``max(kiss_margin, 3 kiss_spread)`` (at least 0), or ``fast_travel`` (the fixed
        approach, and the learned one before its first contact)."""
        if not self._predicting:
            return self.sp.fast_travel
        assert self.next_kiss is not None
        return max(0.0, self.next_kiss - max(self.sp.kiss_margin, 3.0 * self.kiss_spread))

    def _fast_done(self) -> bool:
        """The fast step's end. Fixed, and learned before a kiss point is: the estimated
        travel at ``fast_travel`` (the tuned prior). Learned: the
        stop predicted from eq. (2)'s speed estimate -- at the approach voltage the motor
        slows from omega to omega_approach over ``(omega - omega_approach) tau_m`` of angle
        -- at the slow point, so that the nut enters the slow zone at the approach's speed
        (bang-bang position control, time-optimal within the two voltages)."""
        if not self._predicting:
            return self.travel >= self.slow_point  # fast_travel (_slow_point)
        excess = max(0.0, self.travel_estimate.speed - self.approach_speed)
        ahead = excess * self.motor.mechanical_time_constant * self.screw.travel_per_rad
        return self.travel + ahead >= self.slow_point

    def _learn_kiss(self) -> None:
        """At the hand-over: this engagement's contact travel against its prediction; the
        wear drift and the spread follow the error (``kiss_gain``)."""
        measured = self._contact_travel
        if measured is None:
            return
        if self.next_kiss is not None:
            error = measured - self.next_kiss
            self.wear_drift += self.sp.kiss_gain * error
            self.kiss_spread = abs(error) if self.kiss_learned <= 1 else \
                0.7 * self.kiss_spread + 0.3 * abs(error)
        self.kiss_point = measured
        self.kiss_learned += 1
        # until a release says where home is: this engagement's contact again
        self.next_kiss = measured + self.wear_drift

    def _released_home(self) -> None:
        """RELEASED after a release: the next contact predicted from the new home."""
        if self.kiss_point is None or self._contact_travel is None:
            return
        home = self.travel + self._coast()
        self.next_kiss = max(0.0, self.kiss_point - home + self.wear_drift)

    def _approach(self, cause: str, *, standstill: bool = False) -> None:
        """The slow approach: its voltage, and contact detection from a fresh baseline."""
        self._go(Phase.STROKE, "approach", cause)
        self.contact.start(slow=True)
        if standstill:  # a motor start at this approach's voltage: its inrush is blanked
            self._start_motor(self._approach_voltage)
        else:  # the speed change's transient: the backstop only until it settles
            self._approach_voltage = self._u_motor = self.sp.approach_voltage
            self.approach_settling.start(self._t, inrush=self.sp.blanking_rate > 0.0)
            self._settling_now = self.sp.blanking_rate > 0.0

    def _stroke(self, pending: str | None, i_meas: float, f_meas: float) -> None:
        sp, elapsed = self.sp, self._t - self._step_start
        if pending == "engage" and self.prefilling:  # the stop is here
            self.prefilling = False
            if self._unreachable(self.rig.load.preload, "planned preload"):
                return
            if self.step_name == "prefilled":
                self._squeeze_from_contact(f_meas)
                return
        if self.step_name == "prefilled":
            if pending == "release":
                self._go(Phase.RELEASE, "back_off", "release commanded after the pre-fill; "
                         "backing off the home gap")
                self._start_motor(-sp.release_voltage)
            return
        if pending == "release" and self.step_name in ("fast", "approach"):
            self._go(Phase.RELEASE, "back_off", "release commanded during the stroke; back home")
            self._start_motor(-sp.release_voltage)
            self._back_off_to = 0.0
            return
        if self._check_stall():
            return
        stroke_time = self._t - self._stroke_start
        if self.step_name in ("fast", "approach"):
            by_current = not self._blanked and self.contact.update(
                self.filter.value, rise=not self._settling_now)
            # the load cell sees the pad first (the force squeeze's rig reads it): a rise of
            # contact_force above the least force since the step began (a relatch starts
            # with the pad's last force still decaying)
            if self._f_floor is None:
                self._f_floor = self._f_smooth = f_meas
            self._f_smooth += 0.3 * (f_meas - self._f_smooth)  # the floor: of the smoothed
            self._f_floor = min(self._f_floor, self._f_smooth)
            thr = self.contact_force
            by_force = sp.squeeze == "force" and self.force_contact.update(
                f_meas >= thr and f_meas - self._f_floor >= thr)
            if by_current or by_force:
                self._contact_by_force = by_force and not by_current
                if not (self._backed_off and self.contact_time is not None):
                    self.contact_time = self._t  # (after a back-off: the first contact's)
                    self._contact_travel = self.travel
                self._back_off_to = self.travel - sp.home_gap
                level = self.contact.level
                text = "" if level is None else f", running current {level:.3g} A"
                self._go(Phase.STROKE, "brake",
                         f"contact: filtered current {self.filter.value:.3g} A{text} for "
                         f"{sp.trip_samples} samples" if by_current else
                         f"contact: load cell {f_meas:.4g} N >= {self.contact_force:g} N for "
                         f"{sp.trip_samples} samples")
                self._u_motor = 0.0
                return
            if self.travel > sp.max_travel or stroke_time > sp.stroke_timeout:
                what = (f"{self.travel * 1e3:.3g} mm of estimated travel"
                        if self.travel > sp.max_travel else f"{stroke_time:.3g} s")
                self._trip_fault("no_contact", (
                    f"no contact after {what} (limits {sp.max_travel * 1e3:g} mm, "
                    f"{sp.stroke_timeout:g} s): pad missing or gap too large"))
                return
            if self.step_name == "fast" and self._fast_done():
                self._approach(f"estimated travel {self.travel * 1e3:.3g} mm "
                               + (f"at {self.travel_estimate.speed:.4g} rad/s: stop predicted "
                                  f"at the {self.slow_point * 1e3:.3g} mm slow point"
                                  if self._predicting else f">= {sp.fast_travel * 1e3:g} mm"))
        elif self.step_name == "brake":
            # the force squeeze measures the winding with the rotor held: the shorted
            # motor's current (-K omega / R) must have died out first (at most 5 brakes)
            turning = sp.squeeze == "force" and abs(self.filter.value) > 2.0 * sp.contact_rise \
                and elapsed < 5.0 * sp.brake_time - _T_EPS
            if elapsed >= sp.brake_time - _T_EPS and not turning:
                if sp.squeeze == "force":
                    if f_meas < self.contact_force and not self._contact_by_force:
                        # the current's contact, which the load cell does not see
                        self._false_contacts += 1
                        if self._false_contacts >= 2:  # twice: a fault, which one by travel
                            if self.travel < 0.1 * sp.fast_travel:
                                self._trip_fault("stall", (
                                    f"the current saw contact twice with "
                                    f"{self.travel * 1e3:.3g} mm of estimated travel and "
                                    f"{f_meas:.3g} N on the load cell: seized screw or "
                                    "jammed rotor"))
                            else:
                                self._trip_fault("force_sensor", (
                                    f"the current saw contact twice after "
                                    f"{self.travel * 1e3:.3g} mm of travel but the load cell "
                                    f"reads {f_meas:.3g} N (below {self.contact_force:g} N): "
                                    "load cell failed"))
                            return
                        self.contact_time = None
                        self._approach(standstill=True, cause=f"false contact: load cell "
                                       f"{f_meas:.3g} N after the "
                                       f"brake (below {self.contact_force:g} N)")
                        return
                if self.prefilling:
                    self._prefilled(f_meas)
                    return
                self._squeeze_from_contact(f_meas)
        elif self.step_name == "squeeze" and sp.squeeze == "force":
            self._force_squeeze(i_meas, f_meas)
        elif self.step_name == "back_off":
            if self.travel + self._coast() <= self._back_off_to:
                self._u_motor = 0.0
                self._approach_voltage = sp.relatch_voltage
                self._approach(standstill=True, cause=f"backed off "
                               f"{sp.relatch_back_off * 1e3:g} mm; approach at "
                               f"{sp.relatch_voltage:g} V")
        elif self.step_name == "squeeze":
            i_filt = self.filter.value
            if elapsed > sp.false_contact_ramps * sp.squeeze_time and i_filt < self.stall.level:
                # The ramp is done but the current stays low: the motor runs free.
                self.contact_time = None
                self._approach(f"false contact: filtered current {i_filt:.3g} A after "
                               f"{elapsed:.3g} s of squeeze (below {self.stall.level:.3g} A)")
                return
            if self.trip.update(i_filt):
                self.latch_time = self._t
                self._go(Phase.STROKE, "settle",
                         f"trip: filtered current {i_filt:.3g} A > {self.trip_current:.3g} A"
                         f" for {sp.trip_samples} samples; voltage cut, screw latched")
                self._u_motor = 0.0
                self._preload_samples = []
                return
            self._u_motor = self.squeeze_voltage * (1.0 - math.exp(-elapsed / sp.squeeze_time))
        elif self.step_name == "settle":
            if not self._check_force(f_meas):
                return
            self._preload_samples = (self._preload_samples + [f_meas])[-sp.preload_samples:]
            if elapsed >= sp.settle_time - _T_EPS:
                if sp.squeeze == "force" and self._settled_force_squeeze():
                    return
                self._hand_over()

    def _squeeze_from_contact(self, f_meas: float) -> None:
        """The squeeze after the brake (or a pre-fill's engage): the force squeeze, or the
        paper's voltage squeeze, a voltage ramp towards the squeeze voltage."""
        if self.sp.squeeze == "force":
            self._begin_force_squeeze(f_meas, first=True)
            return
        self._go(Phase.STROKE, "squeeze",
                 f"braked {self.sp.brake_time:g} s; squeeze towards "
                 f"{self.squeeze_voltage:.3g} V, trip at {self.trip_current:.3g} A")
        self._start_motor(0.0, inrush=False)  # a ramp from 0 V: no inrush

    def _prefilled(self, f_meas: float) -> None:
        """The pre-fill's end: the pad at the rotor, the motor off; wait for the stop."""
        self._go(Phase.STROKE, "prefilled", f"pre-filled: the pad at the rotor with "
                 f"{f_meas:.4g} N on the load cell; motor off, waiting for the engage")
        self._u_motor = 0.0
        self.motor_mode = "voltage"

    # --- the force squeeze ------------------------------------------------------
    def _over_temperature(self) -> bool:
        """True (and FAULT) when the measured winding is beyond its insulation class."""
        temp = self.winding_temperature
        if temp is None or temp <= self.sp.winding_limit:
            return False
        self._trip_fault("overtemperature", (
            f"winding at {temp:.4g} degC (measured resistance "
            f"{self.winding_resistance:.4g} Ohm) beyond supervisor.winding_limit = "
            f"{self.sp.winding_limit:g} degC"))
        return True

    def _begin_force_squeeze(self, f_meas: float, *, first: bool) -> None:
        """The current loop from the breakaway: half of it first (``first``: the rotor held,
        the winding resistance measured), then a ramp through the planned trip current."""
        over = (1.0 + self.sp.preload_tolerance) * self.planned_preload
        if first and f_meas > over and not self._backed_off and not self.stopping:
            self._stroke_back_off(f"the impact left {f_meas / 1e3:.4g} kN, above "
                                  f"{over / 1e3:.4g} kN")
            return
        spring = self._load.spring(self.rig.load.gap)
        breakaway = max(0.0, f_meas + spring) / self.force_per_amp
        self.squeezes += 1
        self.trip_kind = None
        aim = (1.0 - self.sp.squeeze_aim) * self.planned_preload
        self.force_trip = ForceTrip(target=aim, latency=self.force_latency,
                                    samples=self.sp.trip_samples, dt=self.dt)
        # the ramp's time: squeeze_ramp for up to half the preload to cover, longer in
        # proportion beyond (a squeeze from a light touch must not rise faster)
        left = max(self.planned_preload - f_meas, 0.0)
        ramp = self.sp.squeeze_ramp * max(1.0, left / (0.5 * self.planned_preload))
        rate = max(self.trip_current - 0.8 * breakaway, 0.0) / ramp
        self._squeeze = {"measure": float(self.sp.resistance_samples if first else 0),
                         "command": 0.5 * breakaway if first else 0.8 * breakaway,
                         "ramp_from": 0.8 * breakaway, "rate": max(rate, 1e-9),
                         "peak": 0.0, "limited_since": -1.0, "backstop_count": 0.0,
                         "force_rate": max(left, 0.05 * self.planned_preload) / ramp}
        self.resistance_meter.reset()
        what = (f"measure the winding at {0.5 * breakaway:.3g} A, then " if first else "")
        self._go(Phase.STROKE, "squeeze",
                 f"{'braked ' + format(self.sp.brake_time, 'g') + ' s' if first else 'again'}; "
                 f"{what}current ramp from {0.8 * breakaway:.3g} A through "
                 f"{self.trip_current:.3g} A (backstop {self.backstop_current:.3g} A), trip "
                 f"at {self.planned_preload / 1e3:.4g} kN on the load cell")
        self._start_motor(0.0, inrush=False)
        self.motor_mode = "current"
        self._u_motor = self._squeeze["command"]

    def _force_squeeze(self, i_meas: float, f_meas: float) -> None:
        """One sample of the force squeeze (``docs/engagement.md``, "The force squeeze")."""
        sq, sp = self._squeeze, self.sp
        if not self._check_force(f_meas):
            return
        if sq["measure"] > 0:  # the rotor held: U = R i
            if self._applied is not None and abs(i_meas - sq["command"]) <= \
                    0.1 * sq["command"] + 3.0 * self.rig.sensor.current_noise_std:
                self.resistance_meter.update(self._applied, i_meas)
            sq.setdefault("f_first", f_meas)
            sq["f_last"] = f_meas
            sq["measure"] -= 1
            if sq["measure"] <= 0:
                self._measured_winding()
                if self.phase is Phase.FAULT:
                    return
                sq["command"] = sq["ramp_from"]
            self._u_motor = sq["command"]
            return
        i_filt = self.filter.value
        sq["peak"] = max(sq["peak"], i_filt)
        if self.force_trip.update(f_meas):
            self._latch("force", f"trip: load cell {f_meas / 1e3:.4g} kN + "
                        f"{self.force_trip.slope / 1e3:.3g} kN/s x "
                        f"{self.force_latency * 1e3:.3g} ms >= "
                        f"{self.planned_preload / 1e3:.4g} kN at {i_filt:.3g} A")
            return
        # the supply limit: the driver at its supply and the current below its command
        limited = (self._applied is not None and self._bus is not None
                   and abs(self._applied) >= 0.98 * self._bus
                   and i_filt < 0.95 * sq["command"])
        if limited:
            if sq["limited_since"] < 0:
                sq["limited_since"] = self._t
                self.transitions.append(Transition(
                    time=self._t, source="STROKE/squeeze", target="STROKE/squeeze",
                    cause=f"supply limit: {self._bus:.3g} V drives {i_filt:.3g} A of the "
                          f"{sq['command']:.3g} A commanded; the ramp waits"))
            self.supply_limited_time += self.dt
            if self._t - sq["limited_since"] >= sp.supply_timeout - _T_EPS:
                # the stack makes up what the preload lacks, if it can (the hand-over checks)
                self._latch("supply", (
                    f"supply limit for {sp.supply_timeout:g} s: {self._bus:.3g} V drove "
                    f"{i_filt:.3g} A of the {sq['command']:.3g} A commanded; "
                    f"{f_meas / 1e3:.4g} kN of {self.planned_preload / 1e3:.4g} kN latched"))
            return
        sq["limited_since"] = -1.0
        # damping: the speed from eq. (2) with the measured R, omega = (U - R i) / K
        r = self.travel_estimate.motor.R
        speed = 0.0 if self._applied is None else (self._applied - r * i_meas) / self.motor.K
        damp = sp.squeeze_damping * self.motor.K / r * max(speed, 0.0)
        if sq["command"] >= self.backstop_current:
            # at the backstop until the rotor has stopped: the damping lowers the current
            # while the nut still moves (the force still rising)
            self._u_motor = max(0.0, self.backstop_current - damp)
            moving = damp > 0.1 * self.backstop_current
            sq["backstop_count"] = 0.0 if moving else sq["backstop_count"] + 1.0
            if sq["backstop_count"] >= sp.trip_samples + 1:
                if f_meas < 0.5 * self.planned_preload:
                    self._trip_fault("stall", (
                        f"motor held at the {self.backstop_current:.3g} A backstop with "
                        f"{f_meas / 1e3:.4g} kN on the load cell (wanted "
                        f"{self.planned_preload / 1e3:.4g} kN): jammed screw or load cell"))
                    return
                self._latch("backstop", f"trip: current backstop {self.backstop_current:.3g} A "
                            f"with {f_meas / 1e3:.4g} kN on the load cell")
            return
        # the force may rise at most 1.25 x its planned rate: a screw more efficient than
        # the learned one (cold, fresh grease) slows the current ramp instead of overshooting
        slope, planned = self.force_trip.slope, sq["force_rate"]
        scale = 1.0 if slope <= 1.25 * planned else max(0.3, 1.25 * planned / slope)
        sq["command"] = min(sq["command"] + scale * sq["rate"] * self.dt,
                            self.backstop_current)
        self._u_motor = max(0.0, sq["command"] - damp)

    def _measured_winding(self) -> None:
        """The winding resistance and temperature from the held samples; none when the load
        cell saw the force move (the rotor was not held: back-EMF in the voltage), or when
        the temperature it gives lies outside [-60 degC, ``winding_limit`` + 60 K]: a rotor
        still creeping against a soft contact (a motor of large K through a fine gear, its
        back-EMF at a speed the load cell does not see) reads a winding no copper can be."""
        r = self.resistance_meter.value
        sq = self._squeeze
        f_first = sq.get("f_first", 0.0)
        moved = abs(sq.get("f_last", 0.0) - f_first) > max(
            5.0 * self.rig.sensor.noise_std, 0.02 * abs(f_first))
        if r is None or moved or f_first < self.contact_force:  # not held by the pad
            return
        th = self.rig.thermal
        r_ref = self.rig.motor.resistance
        temperature = th.reference_temperature + (r / r_ref - 1.0) / th.resistance_tc
        if not -60.0 <= temperature <= self.sp.winding_limit + PLAUSIBLE_MARGIN:
            return
        self.winding_resistance = r
        self.winding_temperature = temperature
        self._r_temperature = self.winding_temperature
        self.travel_estimate.motor = dataclasses.replace(self.travel_estimate.motor, R=r)
        self._over_temperature()

    def _latch(self, kind: str, cause: str) -> None:
        """Cut the motor (shorted, 0 V): the screw latches the force; settle."""
        self.latch_time = self._t
        self.trip_kind = kind
        self._go(Phase.STROKE, "settle", cause + "; motor cut, screw latched")
        self._u_motor = 0.0
        self.motor_mode = "voltage"
        self._preload_samples = []

    def _settled_force_squeeze(self) -> bool:
        """After the force squeeze's settle: learn the force per ampere and squeeze again if
        the latched preload is short; True when squeezing again."""
        sp = self.sp
        preload = sum(self._preload_samples) / len(self._preload_samples)
        peak = self._squeeze.get("peak", 0.0)
        if self.trip_kind == "force" and peak > 0.0 and preload > 0.0:
            k = (preload + self._load.spring(self.rig.load.gap)) / peak
            b = sp.learn_bounds
            self.force_per_amp = min(max(k, self.nominal_force_per_amp / b),
                                     self.nominal_force_per_amp * b)
            self._plan(self.planned_preload)
        short = preload < (1.0 - 0.8 * sp.preload_tolerance) * self.planned_preload
        if short and self.trip_kind == "force" and self.squeezes <= sp.resqueezes:
            self._begin_force_squeeze(preload, first=False)
            return True
        over = (1.0 + sp.preload_tolerance) * self.planned_preload
        if preload > over and not self._backed_off and not self.stopping:
            self._stroke_back_off(f"preload {preload / 1e3:.4g} kN latched, above "
                                  f"{over / 1e3:.4g} kN")
            return True
        return False

    def _coast(self) -> float:
        """The travel a shorted motor coasts from its present speed, omega tau_m [m]: a
        back-off is cut that early so that the nut stops where it should."""
        return self.travel_estimate.speed * self.motor.mechanical_time_constant \
            * self.screw.travel_per_rad

    def _stroke_back_off(self, cause: str) -> None:
        """An over-clamp the screw cannot give back: back the nut off ``relatch_back_off`` and
        approach again at ``relatch_voltage`` (once per engagement)."""
        self._backed_off = True
        self._back_off_to = self.travel - self.sp.relatch_back_off
        self._go(Phase.STROKE, "back_off", cause + f"; backing off "
                 f"{self.sp.relatch_back_off * 1e3:g} mm to approach again at "
                 f"{self.sp.relatch_voltage:g} V")
        self._start_motor(-self.sp.release_voltage)

    def _hand_over(self) -> None:
        preload = sum(self._preload_samples) / len(self._preload_samples)
        self.preload = preload
        if not preload > 0.0:
            self._trip_fault("force_sensor", (
                f"load-cell reading {preload:.4g} N after the preload was latched "
                f"(expected about {self.rig.load.preload:g} N): no clamp force measured"))
            return
        clipped = ""
        if self.sp.squeeze == "force" and self.target is not None:
            # A target the planned preload reaches, missed by a preload within its
            # tolerance, is clipped to the stack's edge rather than refused.
            lo, hi = self.force_range(preload)
            slack = self.sp.preload_tolerance * self.planned_preload
            edge = hi if hi < self.target <= hi + slack else \
                lo if lo - slack <= self.target < lo else None
            if edge is not None:
                clipped = (f" (the target {self.target / 1e3:.4g} kN clipped to the "
                           f"{edge / 1e3:.4g} kN the stack reaches from it)")
                self.target = edge
        if (self._relatch_up or self.stopping) and self.target is not None:
            # a relatch up that latched short: the target within what the stack reaches
            lo, hi = self.force_range(preload)
            self.target = min(hi, max(lo, self.target))
        self._relatch_up = False
        if self._unreachable(preload, "measured preload"):
            return
        # The measured preload is the new operating point of the force-phase model.
        rig = self.rig.replace_dotted({"load.preload": preload})
        made = self.controller_factory(rig)
        # a controller of yours (twostage.Controller) gets the force, a built-in one X_k
        self.controller = cast(HandOverController, adapt(made, rig, type(made).__name__))
        self._sensor = StateSensor(mode=rig.sensor.state_estimate,
                                   force_per_displacement=rig.force_per_displacement,
                                   preload=preload, dt=self.dt)
        self.controller.reset(u_prev=self.sp.piezo_rest_voltage)
        self._reference = preload
        if self._learn_pending:  # the engagement's first hand-over (not a relatch's)
            self._learn_pending = False
            self._learn_kiss()
        self._go(Phase.FORCE, "", f"preload {preload / 1e3:.4g} kN measured; force control "
                                  f"to {self.target / 1e3:.4g} kN{clipped}")  # type: ignore[operator]

    def _force_step(self, f_meas: float) -> None:
        """One force-phase sample: the reference moves towards the target at
        ``force_rate``; the controller sees its next ``horizon`` values (preview)."""
        assert self._sensor is not None and self.target is not None
        assert self.controller is not None
        x = self._sensor.measure(f_meas, self._stack_state)
        r0, target = self._reference, self.target
        rate = self.sp.force_rate * self.dt
        gap = target - r0
        if -rate <= gap <= rate:  # within one sample's move: every preview sample at r0 + gap
            preview = [r0 + gap] * self.controller.horizon
        else:
            preview = [r0 + max(-rate * j, min(rate * j, gap))
                       for j in range(1, self.controller.horizon + 1)]
        u = self.controller.step(x, preview)
        if type(u) is not float or not -_INF < u < _INF:  # a NaN, or not a plain float
            u = check_command(u, getattr(self.controller, "name",
                                         type(self.controller).__name__),
                              round(self._t / self.dt), self._t)
        self._u_piezo = u
        self._reference = preview[0]

    def _new_target(self, pending: str | None) -> bool:
        """A new engage command in FORCE or HOLD changes the target; True if FAULT."""
        if pending != "engage":
            return False
        assert self.preload is not None
        if self._unreachable(self.preload, "measured preload"):
            return True
        self._go(Phase.FORCE, "", f"new target {self.target / 1e3:.4g} kN")  # type: ignore[operator]
        return False

    def _force(self, pending: str | None, i_meas: float, f_meas: float) -> None:
        if pending == "release":
            self._begin_release("release commanded before the target was reached")
            return
        if pending == "relatch":
            self._begin_relatch()
            return
        if self._new_target(pending):
            return
        if not self._check_force(f_meas):
            return
        self._force_step(f_meas)
        assert self.target is not None
        band = self.sp.engaged_band * self.target
        if self.engaged.update(abs(f_meas - self.target) <= band):
            self._go(Phase.HOLD, "", f"force within {self.sp.engaged_band:.0%} of the target "
                                     f"for {self.sp.engaged_samples} samples")

    def _hold(self, pending: str | None, i_meas: float, f_meas: float) -> None:
        if pending == "release":
            self._begin_release("release commanded")
            return
        if pending == "relatch":
            self._begin_relatch()
            return
        if self._new_target(pending):
            return
        if self.phase is Phase.FORCE:  # a new target was set: track it in FORCE
            self._force(None, i_meas, f_meas)
            return
        if not self._check_force(f_meas):
            return
        self._force_step(f_meas)

    def _begin_release(self, cause: str) -> None:
        self._go(Phase.RELEASE, "unload", cause + "; stack to rest")
        swing = abs(self._u_piezo - self.sp.piezo_rest_voltage)
        self._unload_time = swing / self.rig.slew_rate + self.sp.unload_margin
        self._u_piezo = self.sp.piezo_rest_voltage

    def _begin_relatch(self) -> None:
        assert self._relatch_to is not None
        self._relatch = self._relatch_to
        pre, _ = self._relatch
        self._relatch_up = self.sp.squeeze == "force" and self.preload is not None and \
            pre > self.preload
        self._begin_release(f"relatch to a {pre / 1e3:.4g} kN preload commanded"
                            + (" (up: squeezed on, no back-off)" if self._relatch_up else ""))
        self._back_off_to = self.travel - self.sp.relatch_back_off

    def _begin_relatch_stroke(self) -> float:
        """A relatch's stroke begins: the new preload planned, its target set, the last
        hand-over forgotten; the new preload [N]."""
        assert self._relatch is not None
        preload, target = self._relatch
        self._relatch = None
        self._plan(preload)
        self.target, self.preload, self.controller = target, None, None
        self.latch_time = None
        self._stroke_start = self._t
        return preload

    def _release(self, pending: str | None, i_meas: float, f_meas: float) -> None:
        sp, elapsed = self.sp, self._t - self._step_start
        if self.step_name == "unload":
            if elapsed >= self._unload_time - _T_EPS and self._relatch_up:
                # squeeze on to the higher preload from here; a preload over its tolerance
                # stays (the stack makes up the difference, or the target is clipped to
                # its reach at the hand-over)
                self._begin_relatch_stroke()
                self._backed_off = True
                self._begin_force_squeeze(f_meas, first=False)
                return
            if elapsed >= self._unload_time - _T_EPS:
                away = sp.relatch_back_off if self._relatch is not None else sp.home_gap
                self._go(Phase.RELEASE, "back_off",
                         f"stack at rest; backing off {away * 1e3:g} mm")
                self._start_motor(-sp.release_voltage)
            return
        if self._check_stall():
            return
        if self.travel + self._coast() <= self._back_off_to:
            self._u_motor = 0.0
            if self._relatch is not None:  # approach again, slowly, for the new preload
                preload = self._begin_relatch_stroke()
                self.contact_time = None
                self._go(Phase.STROKE, "approach",
                         f"relatch: backed off {self.sp.relatch_back_off * 1e3:g} mm; "
                         f"approach at {self.sp.relatch_voltage:g} V for a "
                         f"{preload / 1e3:.4g} kN preload")
                self.contact.start(slow=True)
                self._approach_voltage = self.sp.relatch_voltage
                self._start_motor(self.sp.relatch_voltage)
                return
            self._released_home()
            self._go(Phase.RELEASED, "", f"home gap reached (estimated travel "
                                         f"{self.travel * 1e3:.3g} mm)")

    def _fault(self, pending: str | None, i_meas: float, f_meas: float) -> None:
        """FAULT is absorbing: handled in :meth:`step`."""


_HANDLERS: dict[Phase, Callable[[Supervisor, str | None, float, float], None]] = {
    Phase.RELEASED: Supervisor._released,
    Phase.STROKE: Supervisor._stroke,
    Phase.FORCE: Supervisor._force,
    Phase.HOLD: Supervisor._hold,
    Phase.RELEASE: Supervisor._release,
    Phase.FAULT: Supervisor._fault,
}
