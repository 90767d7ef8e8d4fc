"""A whole engagement: RELEASED -> STROKE -> FORCE -> HOLD -> RELEASE -> RELEASED.

:func:`simulate_engagement` runs the :class:`~twostage.control.supervisor.Supervisor`
(which believes the nominal rig) against a :class:`~twostage.plant.actuator.TwoStagePlant`
(the true rig, which may differ: another gap, a stiffer pad, a hot winding) and
returns an :class:`EngagementResult` with the time series, the transitions and
the metrics of the issue: ``contact_time_s``, ``detection_delay_s``,
``preload_kN``, ``engagement_time_s``, ``release_time_s`` and ``fault``.

Sensor faults are injected with :class:`SensorFault`: from ``delay`` seconds
after the supervisor enters ``phase``, the named sensor reads ``value``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np

if TYPE_CHECKING:
    import pandas as pd
    from matplotlib.figure import Figure

from ..control.monitors import Phase
from ..control.supervisor import PHASES, Fault, Supervisor, Transition
from ..errors import Range, ScenarioError, check_range
from ..limits import check_duration
from ..linear import Array
from ..params import RigParams, truth_of
from ..plant.actuator import TwoStagePlant
from ..plant.sensor import LoadCell
from .timing import IODelay, check_sample_time

#: A clamp force at most this is released (a pad at its contact, no torque to speak of) [N].
RELEASED_FORCE = 100.0
#: Metric keys of an engagement, in the order the JSON and the report list them.
ENGAGE_METRICS = ("contact_time_s", "detection_delay_s", "preload_kN", "engagement_time_s",
                  "release_time_s", "fault")


@dataclass(frozen=True, kw_only=True)
class SensorFault:
    """From ``delay`` [s] after the supervisor enters ``phase``, ``sensor`` reads ``value``.

    ``sensor`` is ``"current"`` (the motor-current sensor) or ``"force"`` (the load cell).
    """

    sensor: str
    phase: str
    delay: float = 0.0
    value: float = math.nan

    def __post_init__(self) -> None:
        if self.sensor not in ("current", "force"):
            raise ScenarioError(f"sensor = {self.sensor!r}: accepted 'current', 'force'")
        if self.phase not in PHASES:
            raise ScenarioError(f"phase = {self.phase!r}: accepted " + ", ".join(PHASES))
        check_range("delay", self.delay, Range(0.0, None, unit="s"), ScenarioError)


#: Where ``--inject power-loss`` loses the board net: the step entered, and how long after.
POWER_LOSS_AT = {"stroke": ("STROKE/approach", 0.002), "squeeze": ("STROKE/squeeze", 0.01),
                 "hold": ("HOLD", 0.05)}


@dataclass(frozen=True, kw_only=True)
class PowerLoss:
    """The board net lost ``delay`` [s] after the supervisor enters ``where``.

    Parameters
    ----------
    where : str
        A phase (``"HOLD"``), or a phase and its step (``"STROKE/squeeze"``).
    delay : float
        Seconds after the supervisor enters ``where`` [s].
    """

    where: str
    delay: float = 0.0

    def __post_init__(self) -> None:
        phase = self.where.split("/")[0]
        if phase not in PHASES:
            raise ScenarioError(f"power loss where = {self.where!r}: accepted a phase ("
                                + ", ".join(PHASES) + "), optionally /step")
        check_range("delay", self.delay, Range(0.0, None, unit="s"), ScenarioError)

    @classmethod
    def at(cls, name: str) -> PowerLoss:
        """The power loss of ``--inject-at NAME`` (:data:`POWER_LOSS_AT`).

        Parameters
        ----------
        name : str
            ``stroke``, ``squeeze`` or ``hold``.
        """
        if name not in POWER_LOSS_AT:
            raise ScenarioError(f"--inject-at {name!r}: accepted " + ", ".join(POWER_LOSS_AT))
        where, delay = POWER_LOSS_AT[name]
        return cls(where=where, delay=delay)


@dataclass(frozen=True, kw_only=True, eq=False)
class EngagementResult:
    """Time series of one engagement, logged at the control samples (time-first arrays).

    Parameters
    ----------
    t : ndarray
        (n,) time [s]
    phase
        (n,) the supervisor's phase at each sample (``"STROKE"`` ...)
    step
        (n,) the step within the phase (``"approach"`` ...; ``""`` when none)
    motor_voltage, motor_current, motor_current_measured : ndarray
        (n,) [V], [A], [A]
    position
        (n,) nut position from home [m]
    gap
        (n,) pad-rotor clearance [m]
    force, force_measured, reference
        (n,) clamp force, load-cell reading, target [N]
    voltage, voltage_applied
        (n,) stack voltage command and on the stack [V]
    transitions
        every change of phase or step, with its time and cause
    fault
        the fault, or None
    target
        the commanded clamp force [N]
    command_time, release_command_time
        when engage / release were commanded [s]
    truth
        facts only the simulation knows (first touch, latch force ...)
    supervisor
        facts the supervisor logged (trip current, measured preload ...)
    """

    t: Array
    phase: Array
    step: Array
    motor_voltage: Array
    motor_current: Array
    motor_current_measured: Array
    position: Array
    gap: Array
    force: Array
    force_measured: Array
    reference: Array
    voltage: Array
    voltage_applied: Array
    transitions: tuple[Transition, ...]
    fault: Fault | None
    target: float
    command_time: float
    release_command_time: float | None
    truth: dict[str, Any] = field(default_factory=dict)
    supervisor: dict[str, Any] = field(default_factory=dict)

    def metrics(self) -> dict[str, Any]:
        """The engagement's figures; times are seconds, forces kN, ``fault`` a name or None.

        ``contact_time_s``: first pad-rotor touch (truth); ``detection_delay_s``:
        touch to contact detection; ``preload_kN``: the clamp force the stroke
        phase left (truth, at the hand-over); ``engagement_time_s`` (and its other
        name ``apply_time_s``): engage command to the force entering, for good, the
        +-2 % band around the target (before the release);
        ``force_overshoot_pct``: the largest force after the command and before the
        release above the target; ``stroke_peak_kN``: the largest force in the stroke
        phase (the approach's impact and the latched preload); ``motor_energy_J`` and
        ``winding_heat_J``: the supply's energy into the motor and its copper loss over
        the run;
        ``release_time_s``: release command to RELEASED.
        """
        touch = self.truth.get("touch_time")
        detected = self.supervisor.get("contact_time")
        handover = self.supervisor.get("stroke_end_time")
        preload = None
        if handover is not None:
            preload = float(np.interp(handover, self.t, self.force))
        engaged = None
        band = 0.02 * self.target
        window = self.t >= self.command_time
        if self.release_command_time is not None:
            window &= self.t < self.release_command_time
        if handover is not None and np.any(window):
            inside = np.abs(self.force[window] - self.target) <= band
            if inside[-1]:
                outside = np.flatnonzero(~inside)
                first = 0 if len(outside) == 0 else outside[-1] + 1
                engaged = round(float(self.t[window][first] - self.command_time), 12)
        released = None
        if self.release_command_time is not None:
            back = [tr.time for tr in self.transitions
                    if tr.target == "RELEASED" and tr.time >= self.release_command_time]
            released = round(back[0] - self.release_command_time, 12) if back else None
        pre_target = self.supervisor.get("preload_target")
        after = self.t >= self.command_time
        if self.release_command_time is not None:
            after &= self.t < self.release_command_time
        peak = float(np.max(self.force[after])) if np.any(after) else None
        stroke = self.phase == "STROKE"
        energy = self.truth.get("energy", {})
        return {
            "contact_time_s": touch,
            "detection_delay_s": (detected - touch) if detected is not None and touch is not None
            else None,
            "preload_kN": None if preload is None else preload / 1e3,
            "engagement_time_s": engaged,
            "apply_time_s": engaged,
            "release_time_s": released,
            "fault": None if self.fault is None else self.fault.name,
            "fault_message": None if self.fault is None else self.fault.message,
            "fault_time_s": None if self.fault is None else self.fault.time,
            "command_time_s": self.command_time,
            "contact_detected_time_s": detected,
            "latch_time_s": self.supervisor.get("latch_time"),
            "target_kN": self.target / 1e3,
            "preload_target_kN": None if pre_target is None else pre_target / 1e3,
            "preload_error_pct": None if preload is None or not pre_target
            else 100.0 * (preload - pre_target) / pre_target,
            "preload_measured_kN": None if self.supervisor.get("preload") is None
            else self.supervisor["preload"] / 1e3,
            "trip_current_A": self.supervisor.get("trip_current"),
            "peak_current_A": float(np.max(np.abs(self.motor_current))),
            "final_gap_mm": float(self.gap[-1]) * 1e3,
            "final_phase": str(self.phase[-1]),
            "force_overshoot_pct": None if peak is None
            else max(0.0, 100.0 * (peak - self.target) / self.target),
            "stroke_peak_kN": float(np.max(self.force[stroke])) / 1e3 if np.any(stroke)
            else None,
            "motor_energy_J": energy.get("supply"),
            "winding_heat_J": energy.get("copper"),
            **self._power_loss_metrics(),
        }

    def _power_loss_metrics(self) -> dict[str, Any]:
        """After a power loss (``--inject power-loss``): when, what the wheel keeps at the
        end -- the clamp force and its brake torque, 2 mu_pad F r_eff of the true pads -- and
        the time from the loss until the clamp force stays below :data:`RELEASED_FORCE`
        (None: it never does)."""
        lost = self.truth.get("power_loss_time")
        if lost is None:
            return {}
        residual = float(self.force[-1])
        after = self.t >= lost
        released = None
        low = self.force <= RELEASED_FORCE
        if low[-1] and np.any(after):
            high = np.flatnonzero(after & ~low)
            first = high[-1] + 1 if len(high) else int(np.argmax(after))
            released = round(float(self.t[first]) - lost, 12)
        return {"power_loss_time_s": lost, "residual_clamp_kN": residual / 1e3,
                "residual_brake_torque_Nm": residual * self.truth["brake_torque_per_newton"],
                "release_after_power_loss_s": released}

    def columns(self) -> dict[str, Array]:
        """The time series as named columns, units in the names (the CSV layout)."""
        return {
            "t_s": self.t,
            "phase": self.phase,
            "step": self.step,
            "motor_voltage_V": self.motor_voltage,
            "motor_current_A": self.motor_current,
            "motor_current_measured_A": self.motor_current_measured,
            "position_mm": self.position * 1e3,
            "gap_mm": self.gap * 1e3,
            "force_kN": self.force / 1e3,
            "force_measured_kN": self.force_measured / 1e3,
            "reference_kN": self.reference / 1e3,
            "voltage_V": self.voltage,
            "voltage_applied_V": self.voltage_applied,
        }

    def to_dataframe(self) -> pd.DataFrame:
        """The time series as a ``pandas.DataFrame`` indexed by ``t_s``, with the CSV's
        column names (units in the names); ``phase`` an ordered categorical (RELEASED,
        STROKE, FORCE, HOLD, RELEASE, FAULT) and ``step`` a categorical; the target, the
        fault (None when none), the transitions and the metrics in ``df.attrs``. Needs
        pandas (``pip install 'twostage-actuator[pandas]'``).

        Returns
        -------
        pandas.DataFrame
            One row per sample.
        """
        from .tables import dataframe

        return dataframe(self.columns(), {"target_kN": self.target / 1e3,
                                          "fault": None if self.fault is None
                                          else self.fault.name,
                                          "transitions": self.transition_log(),
                                          "metrics": self.metrics()},
                         categories={"phase": [p.value for p in Phase], "step": None})

    def _repr_html_(self) -> str:
        """The notebook summary: target, final phase, fault and the metrics."""
        from .tables import html_summary

        m = self.metrics()
        facts = {"target [kN]": self.target / 1e3, "samples": len(self.t),
                 "final phase": m["final_phase"], "fault": m["fault"],
                 "transitions": len(self.transitions)}
        shown = {k: v for k, v in m.items() if k not in ("fault", "final_phase")}
        return html_summary("EngagementResult", facts, shown)

    def transition_log(self) -> list[dict[str, Any]]:
        """The transitions as plain dicts (``time_s``, ``from``, ``to``, ``cause``), for JSON."""
        return [{"time_s": tr.time, "from": tr.source, "to": tr.target, "cause": tr.cause}
                for tr in self.transitions]

    def safe_state(self, *, current_tol: float = 0.05, voltage_tol: float = 1.0) -> bool:
        """True when the run ends in FAULT with the motor off and the stack at rest.

        Motor voltage 0, motor current within ``current_tol`` [A] of 0 and the
        stack voltage within ``voltage_tol`` [V] of its rest voltage, at the last sample.

        Parameters
        ----------
        current_tol : float
            Motor-current tolerance [A].
        voltage_tol : float
            Stack-voltage tolerance [V].
        """
        rest = self.supervisor.get("piezo_rest_voltage", 0.0)
        return bool(str(self.phase[-1]) == "FAULT" and self.motor_voltage[-1] == 0.0
                    and abs(self.motor_current[-1]) <= current_tol
                    and abs(self.voltage_applied[-1] - rest) <= voltage_tol)

    def plot(self, *, ax: Any = None) -> Figure:
        """The engagement timeline (a matplotlib Figure), phases shaded.

        Parameters
        ----------
        ax : matplotlib Axes or sequence of them, optional
            Draw on these instead of a new figure (as
            :func:`twostage.plotting.engagement_timeline`).

        Returns
        -------
        matplotlib.figure.Figure
            The figure (the axes' own when ``ax`` is given).
        """
        from ..plotting import engagement_timeline

        return engagement_timeline(self, ax=ax)


#: Faults :func:`inject` can simulate, and what each changes.
INJECTIONS = {
    "pad-missing": "the true gap is 20 mm (no pad): no contact within the travel limit",
    "hot-winding": "the winding at 175 degC, beyond its class F insulation (155 degC): the "
                   "measured resistance ends the squeeze in the overtemperature fault",
    "seized-screw": "the thread seized: the rotor cannot turn; the current sees contact, the "
                    "load cell no force, twice: the stall fault",
    "open-winding": "the winding open (1 kOhm): the motor draws no current at its start",
    "supply-low": "the motor supply at 40 % of its nominal (below half): no engagement",
    "current-sensor": "the motor-current sensor reads NaN from 60 ms into the stroke",
    "force-sensor": "the load cell reads NaN from 50 ms into the hold",
    "power-loss": "the board net lost (--inject-at stroke: 2 ms into the approach, squeeze: "
                  "10 ms into the squeeze, hold: 50 ms into the hold, the default): the "
                  "release runs on the reserve (motor.reserve_capacitance), or the screw "
                  "keeps the clamp",
}


def with_contact_stiffness(rig: RigParams, scale: float) -> RigParams:
    """``rig`` with the contact law's stiffness (k1 and k3) scaled by ``scale`` (0, inf)."""
    check_range("stiffness_scale", scale, Range(0.0, None, lo_open=True), ScenarioError)
    return rig.replace_dotted({"load.contact_k1": rig.load.contact_k1 * scale,
                               "load.contact_k3": rig.load.contact_k3 * scale})


def inject(name: str, rig: RigParams) -> tuple[RigParams, tuple[SensorFault, ...]]:
    """The true rig and sensor faults of the injected fault ``name`` (see :data:`INJECTIONS`)."""
    if name == "pad-missing":
        return rig.replace_dotted({"load.gap": 20e-3}), ()
    if name == "hot-winding":
        return rig.replace_dotted({"thermal.winding_temperature": 175.0}), ()
    if name == "seized-screw":
        return rig.replace_dotted({"screw.seized": True}), ()
    if name == "open-winding":
        return rig.replace_dotted({"motor.resistance": 1000.0}), ()
    if name == "supply-low":
        return rig.replace_dotted({"motor.supply_voltage": 0.4 * rig.motor.supply_voltage}), ()
    if name == "current-sensor":
        return rig, (SensorFault(sensor="current", phase="STROKE", delay=0.06),)
    if name == "force-sensor":
        return rig, (SensorFault(sensor="force", phase="HOLD", delay=0.05),)
    if name == "power-loss":  # the loop loses the board net (PowerLoss): the rig as it is
        return rig, ()
    raise ScenarioError(f"injected fault {name!r}: accepted " + ", ".join(map(repr, INJECTIONS)))


def application_columns(log: dict[str, list[Any]], n: int) -> dict[str, Array]:
    """An application's log as ``n``-row columns: the last row may have been logged without
    its sample (the run stopped there), so its last value is held."""
    return {k: np.asarray((v + v[-1:] * (n - len(v)))[:n]) for k, v in log.items()}


class Application(Protocol):
    """What an engaged actuator drives, stepped with it (a quarter car, a launch). One
    whose ``stop`` attribute is true (the ABS) engages as a stop (:meth:`Supervisor.engage`
    ``stop``: no back-off from an over-clamp)."""

    def sample(self, t: float, sup: Supervisor, plant: TwoStagePlant,
               force_measured: float) -> bool:
        """Advance over the sample that started at ``t`` (the plant has just advanced over
        it), move ``sup``'s target or release it; True when the run may end."""


def simulate_engagement(rig: RigParams, target_force: float, *, truth: RigParams | None = None,
                        plant_rig: RigParams | None = None,
                        hold_time: float = 0.3, release: bool = True,
                        command_time: float = 0.01, tail: float = 0.05,
                        max_duration: float = 5.0, seed: int | None = None,
                        faults: tuple[SensorFault, ...] = (),
                        controller_factory: Callable[[RigParams], Any] | None = None,
                        application: Application | None = None,
                        supervisor: Supervisor | None = None,
                        power_loss: PowerLoss | None = None,
                        prefill_time: float | None = None) -> EngagementResult:
    """Engage to ``target_force`` newtons, hold, and (optionally) release.

    Each sample k: read the motor current and the load cell (truth + seeded
    noise through the true rig's sensor chain, or an injected fault value), let the
    supervisor choose the motor and stack voltages, log, and apply both from
    ``(k + io_delay) T`` of the true rig (:mod:`twostage.sim.timing`).

    Parameters
    ----------
    rig
        the nominal rig, which the supervisor and its MPC are designed for
    target_force
        the clamp force to reach [N]
    truth
        the simulated truth (default ``rig``): the plant, the sensors, their noise and the
        timing; e.g. another ``load.gap``
    plant_rig
        the older name of ``truth`` (give one)
    hold_time
        time to stay in HOLD before the release [s]
    release
        release after the hold; otherwise the run ends clamped
    command_time
        when engage is commanded [s]
    tail
        time simulated after the last event (RELEASED, end of hold, FAULT) [s]
    max_duration
        the run stops here whatever happens [s]
    seed
        seed of the sensor noise (default ``rig.simulation.seed``)
    faults
        injected sensor faults
    controller_factory
        the force-phase controller from the nominal rig at the hand-over
        (its preload the measured one; default the paper's MPC); it must take
        ``reset(u_prev=...)`` (:class:`~twostage.control.supervisor.ForceController`)
    application
        what the actuator drives (:class:`Application`: a vehicle): called after
        every sample, it moves the supervisor's target (:meth:`Supervisor.track`), may
        command the release, and ends the run; give ``release=False`` and a long
        ``hold_time`` so that only it releases
    prefill_time
        when the pre-fill is commanded (:meth:`Supervisor.prefill`: the clearance closed
        ahead of the engage), before ``command_time`` [s]; None: none
    power_loss
        the board net lost (:class:`PowerLoss`): the plant's driver on its reserve, the
        supervisor told by its power-good signal
    supervisor
        a supervisor carried over from an earlier engagement (RELEASED, built from
        ``rig``): what it learned -- the kiss point, the wear drift, the force per ampere
        -- acts in this one (:func:`simulate_engagements`); default a new one
    """
    dt = rig.controller.dt
    for name, value in (("hold_time", hold_time), ("command_time", command_time),
                        ("tail", tail)):
        check_range(name, value, Range(0.0, None, unit="s"), ScenarioError)
    check_duration("max_duration", max_duration, dt, ScenarioError, shortest=max(0.01, 2 * dt))
    check_range("target_force", target_force, Range(0.0, None, lo_open=True, unit="N"),
                ScenarioError)
    truth = truth_of(rig, truth, plant_rig, "plant_rig")
    check_sample_time(rig, truth)
    plant = TwoStagePlant(truth)
    cell = LoadCell.from_rig(truth)
    delay = IODelay(truth.timing.io_delay, rig.supervisor.piezo_rest_voltage)
    motor_delay = IODelay(truth.timing.io_delay)
    mode_delay = IODelay(truth.timing.io_delay)  # 1.0: the motor command is a current
    full_state = rig.sensor.state_estimate == "full"
    if supervisor is None:
        sup = Supervisor(rig, controller_factory)
    else:
        if supervisor.rig != rig or supervisor.phase is not Phase.RELEASED:
            raise ScenarioError("supervisor: a carried-over supervisor must be RELEASED and "
                                f"built from this rig (it is {supervisor.phase.value})")
        sup = supervisor
    first = len(sup.transitions)  # a carried-over supervisor's log goes on
    n_max = int(round(max_duration / dt))
    rng = np.random.default_rng(rig.simulation.seed if seed is None else seed)
    # the sensors' noise is the simulated truth's (the supervisor believes the nominal's)
    noise_i = (rng.standard_normal(n_max) * truth.sensor.current_noise_std).tolist()
    noise_f = (rng.standard_normal(n_max) * truth.sensor.noise_std).tolist()
    entered: dict[str, float] = {}
    cols: dict[str, list[Any]] = {k: [] for k in (
        "t", "phase", "step", "motor_voltage", "motor_current", "motor_current_measured",
        "position", "gap", "force", "force_measured", "reference", "voltage",
        "voltage_applied")}
    k_command = int(round(command_time / dt))
    k_prefill = -1
    if prefill_time is not None:
        check_range("prefill_time", prefill_time, Range(0.0, command_time, unit="s"),
                    ScenarioError)
        k_prefill = int(round(prefill_time / dt))
    release_at: float | None = None
    stop_at = math.inf
    reference = 0.0
    t = 0.0
    for k in range(n_max):
        t = round(k * dt, 12)
        if k == k_prefill and k < k_command:
            sup.prefill()
        if k == k_command:
            sup.engage(target_force, stop=application is not None and
                       getattr(application, "stop", False))
            reference = target_force
        i_meas = plant.current + noise_i[k]                      # measure
        f_meas = cell.read(plant.force, noise_f[k])
        for fault in faults:
            since = entered.get(fault.phase)
            if since is not None and t >= since + fault.delay - 1e-12:
                if fault.sensor == "current":
                    i_meas = fault.value
                else:
                    f_meas = fault.value
        if power_loss is not None and plant.power_good:
            since = entered.get(power_loss.where)
            if since is not None and t >= since + power_loss.delay - 1e-12:
                plant.lose_power()
        u_motor, u_piezo = sup.step(t, i_meas, f_meas,           # supervise and control
                                    plant.piezo.state if full_state else (0.0, 0.0),
                                    bus_voltage=plant.bus_voltage,
                                    applied_voltage=plant.applied_voltage,
                                    power_good=plant.power_good)
        current_mode = sup.motor_mode == "current"
        entered.setdefault(sup.phase.value, t)  # keyed by name: SensorFault.phase is one
        if sup.step_name:
            entered.setdefault(f"{sup.phase.value}/{sup.step_name}", t)
        row: tuple[tuple[str, Any], ...] = (                     # log
            ("t", t), ("phase", sup.phase.value), ("step", sup.step_name),
            ("motor_voltage", u_motor), ("motor_current", plant.current),
            ("motor_current_measured", i_meas), ("position", plant.position),
            ("gap", plant.gap), ("force", plant.force), ("force_measured", f_meas),
            ("reference", reference), ("voltage", u_piezo),
            ("voltage_applied", plant.piezo_voltage))
        for key, value in row:
            cols[key].append(value)
        if t >= stop_at - 1e-12:
            break
        if delay.delay > 0.0:                                    # apply over one sample
            m_before, m_after, fraction = motor_delay.push(u_motor)
            c_before, c_after, _ = mode_delay.push(1.0 if current_mode else 0.0)
            p_before, p_after, _ = delay.push(u_piezo)
            plant.advance(m_after, p_after, (m_before, p_before), fraction,
                          current_mode=c_after == 1.0, before_current_mode=c_before == 1.0)
        else:
            plant.advance(u_motor, u_piezo, current_mode=current_mode)
        if current_mode:  # the log shows the voltage the current loop applied
            cols["motor_voltage"][-1] = plant.applied_voltage
        if application is not None:
            if application.sample(t, sup, plant, f_meas):
                stop_at = min(stop_at, t + tail)
            reference = sup.target or 0.0
        # the scenario: release after the hold, stop after the last event
        if sup.phase is Phase.HOLD and release_at is None and \
                t >= entered[Phase.HOLD] + hold_time - 1e-12:
            if release:
                sup.release()
                release_at = t + dt
                reference = 0.0
            else:
                stop_at = min(stop_at, t + dt)
        if sup.phase is Phase.FAULT or (sup.phase is Phase.RELEASED and (
                release_at is not None or not plant.power_good)):
            stop_at = min(stop_at, t + tail)
    arrays = {k: np.asarray(v) for k, v in cols.items()}
    return EngagementResult(
        **arrays, transitions=tuple(sup.transitions[first:]), fault=sup.fault,
        target=float(target_force),
        command_time=round(k_command * dt, 12),
        release_command_time=None if release_at is None else round(release_at, 12),
        truth={"touch_time": plant.touch_time, "gap": plant.load.gap,
               "power_loss_time": plant.power_loss_time,
               "brake_torque_per_newton": 2.0 * truth.vehicle.pad_friction
               * truth.vehicle.effective_radius,
               "energy": dict(plant.energy), "winding_temperature": plant.temperature},
        supervisor={"contact_time": sup.contact_time, "latch_time": sup.latch_time,
                    "stroke_end_time": sup.stroke_end_time, "preload": sup.preload,
                    "preload_target": rig.load.preload,
                    "trip_current": sup.trip_current, "squeeze_voltage": sup.squeeze_voltage,
                    "winding_resistance": sup.winding_resistance,
                    "winding_temperature": sup.winding_temperature,
                    "force_per_amp": sup.force_per_amp, "squeezes": sup.squeezes,
                    "trip_kind": sup.trip_kind, "tare": sup.tare,
                    "supply_limited_time": sup.supply_limited_time,
                    "piezo_rest_voltage": rig.supervisor.piezo_rest_voltage,
                    "kiss_point": sup.kiss_point, "next_kiss": sup.next_kiss,
                    "wear_drift": sup.wear_drift, "slow_point": sup.slow_point})


def simulate_engagements(rig: RigParams, target_force: float, count: int, *,
                         truth: RigParams | None = None, wear: float = 0.0,
                         hold_time: float = 0.1, seed: int | None = None,
                         controller_factory: Callable[[RigParams], Any] | None = None
                         ) -> list[EngagementResult]:
    """``count`` engagements and releases in a row by one supervisor, which learns the
    kiss point and the pads' wear from one to the next (``supervisor.approach =
    "learned"``): each engagement starts where the last release left the nut, its true gap
    the last one's final gap plus ``wear`` [m] (the pad and the disc worn by that much).

    Parameters
    ----------
    rig
        the nominal rig (the supervisor's)
    target_force
        each engagement's clamp force [N]
    count
        engagements, 1 to 1000
    truth
        the simulated truth of the first engagement (default ``rig``): its ``load.gap`` is
        the first gap
    wear
        the gap's growth between two engagements [m], 0 to 1 mm
    hold_time, seed, controller_factory
        as :func:`simulate_engagement` (engagement k's noise seed is ``seed + k``)
    """
    from ..errors import check_int

    check_int("count", count, 1, 1000)
    check_range("wear", wear, Range(0.0, 1e-3, unit="m"), ScenarioError)
    truth = rig if truth is None else truth
    base = rig.simulation.seed if seed is None else seed
    sup = Supervisor(rig, controller_factory)
    results: list[EngagementResult] = []
    gap = truth.load.gap
    for k in range(count):
        res = simulate_engagement(rig, target_force, truth=truth.replace_dotted(
            {"load.gap": gap}), hold_time=hold_time, seed=base + k, supervisor=sup,
            controller_factory=controller_factory)
        results.append(res)
        if sup.phase is not Phase.RELEASED:
            break  # a fault ends the series
        gap = max(1e-6, float(res.gap[-1])) + wear
    return results
