"""A clutch launch: the whole two-stage actuator engaging a dry clutch between an engine and
a car at rest.

The loop (:func:`simulate_launch`) is :func:`~twostage.sim.engage.simulate_engagement`'s
with the driveline as its :class:`~twostage.sim.engage.Application` (``[launch]`` holds
every value and its source):

**Engine.** ``J_e w_e' = T_e - T_c`` with ``T_e`` an engine-speed governor (PI, the ECU's
idle control, then its launch-speed control) limited to the full-load curve
``T_max(w) = T_peak max(0.2, 1 - ((w - w_peak) / w_peak)^2)``; below ``stall_speed`` the
engine has stalled and gives no torque.

**Clutch.** Slipping, it transmits ``T_c = mu F r_m z`` against the slip (the true clamp
force ``F``); once the slip reaches zero it sticks while the torque it must pass,
``(J_d T_e + J_e T_L) / (J_e + J_d)``, stays within its capacity ``mu F r_m z``.

**Driveline and car.** At the clutch: ``J_d w_c' = T_c - T_L`` with
``J_d = J_gearbox + (J_wheels + M r^2) / i^2`` and the road load
``T_L = (M g c_rr + rho C_d A v^2 / 2) r / i``; ``v = w_c r / i``; a car at rest stays at
rest while the clutch passes less than the rolling resistance.

**Launch controller** (:class:`LaunchController`, a slip-speed trajectory with feedforward,
the usual automated-launch scheme): from the hand-over the slip ``dw = w_e - w_c`` is to
fall linearly from its value then to zero in ``launch_time``, the governor holding the
engine at ``launch_speed``; the clutch-torque reference is the feedforward that
accelerates the driveline along that plan, ``J_d dw_0 / T + T_L``, plus
``slip_gain (dw - dw_ref)``, divided by ``mu r_m z`` for the clamp-force target. Once the
clutch sticks it asks the largest force (a locked clutch with margin) and the driver's
pedal holds the engine torque of the lock-up.

All integration is explicit Euler over ``launch.substeps`` substeps per sample; the energy
flows are summed on the same substeps, so the balance ``engine work = kinetic energies +
friction energy + road losses`` closes to the integration's O(h) error.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..control.supervisor import Supervisor
from ..linear import Array
from ..params import RigParams, truth_of
from ..plant.actuator import TwoStagePlant
from ..sim.engage import EngagementResult, application_columns, simulate_engagement

G = 9.81  #: [m/s^2]
LOCK_SLIP = 1e-9  #: slip speeds within this are zero [rad/s]
JERK_WINDOW = 0.01  #: the acceleration is averaged over this before its derivative [s]
AFTER_LOCK = 0.5  #: the run goes on this long after the lock-up [s]


@dataclass
class Driveline:
    """Engine, clutch, driveline and car; the state and the energy flows (module docstring).

    Attributes
    ----------
    w_e, w_c
        engine and clutch speeds [rad/s]; locked : the clutch sticks;
    stalled
        the engine has stalled; energy : ``engine``, ``friction``, ``road`` [J]
    """

    rig: RigParams
    w_e: float = 0.0
    w_c: float = 0.0
    locked: bool = False
    stalled: bool = False
    governor_target: float = 0.0
    pedal_torque: float | None = None  #: after the lock-up: the engine torque held
    _integral: float = 0.0
    energy: dict[str, float] = field(default_factory=lambda: {
        "engine": 0.0, "friction": 0.0, "road": 0.0})
    last: dict[str, float] = field(default_factory=dict)

    def __post_init__(self) -> None:
        lp = self.rig.launch
        self.J_e = lp.engine_inertia
        self.J_d = lp.driveline_inertia + (lp.wheel_inertia + lp.vehicle_mass
                                           * lp.wheel_radius**2) / lp.gear_ratio**2
        self.w_e = lp.idle_speed
        self.governor_target = lp.idle_speed
        self._integral = 0.0  # no losses: idle with the clutch open takes no torque

    @property
    def speed(self) -> float:
        """Vehicle speed [m/s]."""
        lp = self.rig.launch
        return self.w_c * lp.wheel_radius / lp.gear_ratio

    def full_load(self, w: float) -> float:
        """The full-load torque at ``w`` [N m]."""
        lp = self.rig.launch
        if w <= 0.0:
            return 0.0
        return lp.max_torque * max(0.2, 1.0 - ((w - lp.peak_speed) / lp.peak_speed) ** 2)

    def road_torque(self, w_c: float) -> float:
        """Road load at the clutch [N m] (rolling resistance and drag)."""
        lp = self.rig.launch
        v = max(0.0, w_c) * lp.wheel_radius / lp.gear_ratio
        force = lp.vehicle_mass * G * lp.rolling_resistance + 0.5 * lp.air_density \
            * lp.drag_area * v * v
        return force * lp.wheel_radius / lp.gear_ratio

    def capacity(self, force: float) -> float:
        """The clutch's torque capacity at the clamp ``force``, mu F r_m z [N m]."""
        lp = self.rig.launch
        return lp.clutch_friction * max(0.0, force) * lp.mean_radius * lp.faces

    def engine_torque(self, h: float) -> float:
        """The governor's torque over the next substep (full-load limited)."""
        lp = self.rig.launch
        if self.stalled:
            return 0.0
        limit = self.full_load(self.w_e)
        if self.pedal_torque is not None:
            return min(self.pedal_torque, limit)
        err = self.governor_target - self.w_e
        self._integral = min(limit, max(0.0, self._integral + lp.governor_integral * err * h))
        return min(limit, max(0.0, lp.governor_gain * err + self._integral))

    def advance(self, h: float, n: int, force: float) -> None:
        """``n`` substeps of ``h`` with the clamp ``force`` held; the last substep's
        torques in :attr:`last` (``engine``, ``clutch``, ``road``)."""
        lp = self.rig.launch
        J_e, J_d = self.J_e, self.J_d
        cap = self.capacity(force)
        for _ in range(n):
            t_e = self.engine_torque(h)
            t_l = self.road_torque(self.w_c) if self.w_c > 0.0 else 0.0
            if self.locked:
                t_pass = (J_d * t_e + J_e * t_l) / (J_e + J_d)
                if abs(t_pass) > cap:
                    self.locked = False  # it slips again
            if self.locked:
                acc = (t_e - t_l) / (J_e + J_d)
                t_c = t_e - J_e * acc
                w_new = self.w_e + h * acc
                self.energy["engine"] += t_e * self.w_e * h
                self.energy["road"] += t_l * self.w_c * h
                self.w_e = self.w_c = w_new
            else:
                slip = self.w_e - self.w_c
                t_c = math.copysign(cap, slip) if abs(slip) > LOCK_SLIP else 0.0
                if self.w_c <= 0.0 and t_c <= self.road_torque(0.0):
                    t_l, acc_c = t_c, 0.0  # at rest: the rolling resistance holds the car
                else:
                    acc_c = (t_c - t_l) / J_d
                acc_e = (t_e - t_c) / J_e
                w_e_new = self.w_e + h * acc_e
                w_c_new = max(0.0, self.w_c + h * acc_c)
                self.energy["engine"] += t_e * self.w_e * h
                self.energy["friction"] += t_c * slip * h
                self.energy["road"] += t_l * self.w_c * h
                if slip > 0.0 and w_e_new - w_c_new <= 0.0 and cap > 0.0:
                    # the slip closes within the substep: stick if the clutch can hold it
                    t_pass = (J_d * t_e + J_e * t_l) / (J_e + J_d)
                    if abs(t_pass) <= cap:
                        w = (J_e * w_e_new + J_d * w_c_new) / (J_e + J_d)  # momentum
                        self.energy["friction"] += 0.5 * J_e * (w_e_new - w) ** 2 \
                            + 0.5 * J_d * (w_c_new - w) ** 2  # the sticking's loss
                        w_e_new = w_c_new = w
                        self.locked = True
                self.w_e, self.w_c = w_e_new, w_c_new
            if self.w_e < lp.stall_speed and not self.stalled and self.governor_target > 0:
                self.stalled = True
            self.last = {"engine": t_e, "clutch": t_c, "road": t_l}

    def kinetic(self) -> float:
        """Kinetic energy of the engine and of the driveline with the car [J]."""
        return 0.5 * self.J_e * self.w_e**2 + 0.5 * self.J_d * self.w_c**2


@dataclass
class LaunchController:
    """The slip-speed trajectory controller of the module docstring: it measures the
    engine and clutch speeds of ``line`` and knows the driveline's inertia and road load
    only as the nominal ``model`` (built from the nominal rig)."""

    rig: RigParams
    model: Driveline
    start: float | None = None
    slip0: float = 0.0

    def force(self, t: float, line: Driveline) -> float:
        """The clamp-force reference [N] at ``t`` (the hand-over is its first call)."""
        lp = self.rig.launch
        slip = line.w_e - line.w_c
        if self.start is None:
            self.start, self.slip0 = t, max(0.0, slip)
        frac = max(0.0, 1.0 - (t - self.start) / lp.launch_time)
        ref = self.slip0 * frac
        torque = (self.model.J_d * self.slip0 / lp.launch_time if frac > 0.0 else 0.0) \
            + self.model.road_torque(line.w_c) + lp.slip_gain * (slip - ref)
        return max(0.0, torque) / (lp.clutch_friction * lp.mean_radius * lp.faces)


@dataclass
class Launch:
    """The driveline, the launch controller and their log: the loop's application."""

    line: Driveline
    controller: LaunchController
    substeps: int
    dt: float
    command_time: float
    log: dict[str, list[float]] = field(default_factory=lambda: {
        k: [] for k in ("engine_speed_rad_s", "clutch_speed_rad_s", "clutch_torque_Nm",
                        "engine_torque_Nm", "vehicle_speed_mps", "clamp_force_reference_kN",
                        "locked")})
    lock_time: float | None = None
    _force: float = 0.0

    def sample(self, t: float, sup: Supervisor, plant: TwoStagePlant,
               force_measured: float) -> bool:
        line = self.line
        lp = line.rig.launch
        self.log["engine_speed_rad_s"].append(line.w_e)
        self.log["clutch_speed_rad_s"].append(line.w_c)
        self.log["vehicle_speed_mps"].append(line.speed)
        self.log["locked"].append(float(line.locked))
        if t >= self.command_time and line.pedal_torque is None:
            line.governor_target = lp.launch_speed
        line.advance(self.dt / self.substeps, self.substeps, self._force)
        self.log["clutch_torque_Nm"].append(line.last["clutch"])
        self.log["engine_torque_Nm"].append(line.last["engine"])
        self._force = plant.force
        ref = 0.0
        if sup.preload is not None and sup.phase.value in ("FORCE", "HOLD"):
            lo, hi = sup.force_range(sup.preload)
            if line.locked and self.lock_time is None:
                self.lock_time = t + self.dt
                line.pedal_torque = line.last["engine"]
            ref = sup.track(hi if self.lock_time is not None
                            else self.controller.force(t, line))
        elif line.locked and self.lock_time is None and sup.phase.value == "STROKE":
            self.lock_time = t + self.dt  # locked by the preload alone
            line.pedal_torque = line.last["engine"]
        if self.lock_time is not None and not line.locked:
            self.lock_time = None  # it slipped again: the lock-up is the last one
            line.pedal_torque = None
        self.log["clamp_force_reference_kN"].append(ref / 1e3)
        if sup.phase.value == "FAULT" or line.stalled:
            return True
        return self.lock_time is not None and t >= self.lock_time + AFTER_LOCK


@dataclass(frozen=True, kw_only=True)
class LaunchResult:
    """A launch: the engagement's record, the driveline's columns and the figures.

    Parameters
    ----------
    engagement : EngagementResult
        The actuator's record.
    series : dict of ndarray
        The driveline's columns (speeds, torques, jerk), one value per sample.
    energy : dict of float
        The energy balance's terms [J].
    kinetic : float
        The car's kinetic energy at the end [J].
    lock_time : float or None
        When the clutch locked up [s].
    stalled : bool
        Whether the engine stalled.
    final_engine_speed : float
        At the end of the last sample [rad/s].
    """

    engagement: EngagementResult
    series: dict[str, Array]  #: The driveline's columns, one value per sample.
    energy: dict[str, float]
    kinetic: float
    lock_time: float | None
    stalled: bool
    final_engine_speed: float  #: At the end of the last sample [rad/s].

    def metrics(self) -> dict[str, Any]:
        """The issue's figures and the energy balance."""
        eng = self.engagement
        c = self.series
        t = eng.t
        dt = t[1] - t[0] if len(t) > 1 else 1e-3
        a = np.gradient(c["vehicle_speed_mps"], dt) if len(t) > 2 else np.zeros_like(t)
        k = max(1, int(round(JERK_WINDOW / dt)))
        a_f = np.convolve(a, np.ones(k) / k, mode="same")
        jerk = np.gradient(a_f, dt) if len(t) > 2 else np.zeros_like(t)
        inner = slice(k, max(k, len(t) - k))  # the moving average's edges are not the car's
        e = self.energy
        balance = e["engine"] - (self.kinetic + e["friction"] + e["road"])
        m = eng.metrics()
        return {
            "engagement_time_s": None if self.lock_time is None
            else self.lock_time - eng.command_time,
            "peak_jerk_mps3": float(np.max(np.abs(jerk[inner]))) if len(t) > 2 * k else None,
            "friction_energy_J": e["friction"],
            "engine_stalled": self.stalled,
            "fault": m["fault"],
            "fault_message": m["fault_message"],
            "engine_work_J": e["engine"],
            "kinetic_energy_J": self.kinetic,
            "road_energy_J": e["road"],
            "energy_balance_J": balance,
            "lockup_vehicle_speed_mps": None if self.lock_time is None
            else float(np.interp(self.lock_time, t, c["vehicle_speed_mps"])),
            "min_engine_speed_rad_s": min(float(np.min(c["engine_speed_rad_s"])),
                                          self.final_engine_speed),
            "preload_kN": m["preload_kN"],
            "final_phase": m["final_phase"],
        }

    def columns(self) -> dict[str, Array]:
        """The CSV columns (the issue's, then more)."""
        eng = self.engagement
        c = self.series
        return {"t_s": eng.t, "engine_speed_rad_s": c["engine_speed_rad_s"],
                "clutch_speed_rad_s": c["clutch_speed_rad_s"],
                "clutch_torque_Nm": c["clutch_torque_Nm"],
                "vehicle_speed_mps": c["vehicle_speed_mps"], "clamp_force_kN": eng.force / 1e3,
                "phase": eng.phase, "engine_torque_Nm": c["engine_torque_Nm"],
                "clamp_force_reference_kN": c["clamp_force_reference_kN"],
                "locked": c["locked"], "motor_current_A": eng.motor_current,
                "voltage_V": eng.voltage}

    def plot(self, *, ax: Any = None) -> Any:
        """Speeds, torques and clamp force (:func:`twostage.plotting.launch_timeline`).

        Parameters
        ----------
        ax : matplotlib Axes or sequence of them, optional
            Draw on these instead of a new figure (as :func:`twostage.plotting.launch_timeline`).

        Returns
        -------
        matplotlib.figure.Figure
            The figure (the axes' own when ``ax`` is given).
        """
        from ..plotting import launch_timeline

        return launch_timeline(self, ax=ax)


def simulate_launch(rig: RigParams, *, truth: RigParams | None = None,
                    plant_rig: RigParams | None = None,
                    controller_factory: Any = None, max_duration: float = 10.0,
                    seed: int | None = None) -> LaunchResult:
    """Launch the car from rest: the launch is commanded 10 ms into the run (the governor
    goes to the launch speed, the actuator engages), the controller closes the slip, and
    the run ends ``AFTER_LOCK`` after the lock-up (or at a stall or a fault). The
    supervisor and the launch controller from the nominal ``rig``; the actuator's plant,
    the engine, clutch and car from ``truth`` (default ``rig``).

    Parameters
    ----------
    rig : RigParams
        The nominal rig (the clutch preset's ``[launch]`` car and engine).
    truth : RigParams, optional
        The simulated truth (default ``rig``): the actuator, its sensors, the engine,
        clutch and car.
    plant_rig : RigParams, optional
        The older name of ``truth`` (give one).
    controller_factory : callable, optional
        Builds the force-phase controller from the nominal rig at the hand-over (default:
        the paper's MPC); a :class:`twostage.Controller` of yours too.
    max_duration : float
        The longest run [s].
    seed : int, optional
        Seed of the sensors' noise (default ``rig.simulation.seed``).
    """
    truth = truth_of(rig, truth, plant_rig, "plant_rig")
    lp = truth.launch
    dt = rig.controller.dt
    line = Driveline(truth)  # the engine, clutch and car are the truth
    # the launch controller knows the nominal driveline only
    app = Launch(line=line, controller=LaunchController(rig=rig, model=Driveline(rig)),
                 substeps=lp.substeps, dt=dt, command_time=0.01)
    sup = Supervisor(rig)
    lo, hi = sup.force_range(rig.load.preload)
    first = min(hi, max(lo, app.controller.force(0.0, line)))
    app.controller.start = None  # the plan starts at the hand-over
    eng = simulate_engagement(rig, first, truth=truth, hold_time=1e9, release=False,
                              command_time=0.01, tail=0.0, max_duration=max_duration,
                              controller_factory=controller_factory, application=app,
                              seed=seed)
    cols = application_columns(app.log, len(eng.t))
    return LaunchResult(engagement=eng, series=cols, energy=dict(line.energy),
                        kinetic=line.kinetic() - 0.5 * line.J_e * lp.idle_speed**2,
                        lock_time=app.lock_time, stalled=line.stalled,
                        final_engine_speed=line.w_e)
