"""``twostage size``: search the catalogue for actuators that clamp F within T, verified.

The search, in four steps (``docs/sizing.md`` derives every rule):

1. **Designs.** Every motor x gear x screw x stack of :mod:`.catalogue`, each with the
   smallest amplifier whose slew rate meets the slew bound and the next larger one, the
   preload that puts the
   target at 65 % of the stack's range above it, and the supervisor and MPC settings
   that follow from the parts (:func:`design_rig`).
2. **Statics.** Each design is checked against every constraint that needs no
   simulation (:data:`CONSTRAINTS`): self-locking at the lowest thread friction,
   screw stress, stack stroke after the preload, the stack's blocked force, the
   amplifier's slew rate, the squeeze voltage against the supply, the trip current
   against the motor's peak current, the motor's top speed, and the apply time's
   lower bound (:func:`apply_time_estimate`) against the target.
3. **Verification.** The designs that pass are ranked by the estimated objectives;
   the Pareto set of those estimates (and the next best, up to ``max_verify``) is
   simulated: one full engagement (stroke phase, supervisor, MPC, release) per gap
   of ``gaps`` at 25 degC, and one at each corner of the production envelope
   (:data:`CORNERS`: a cold winding on a fresh screw at the smallest gap, a hot winding on
   a stiff screw at the largest, and the same on a low supply). A design passes when every
   engagement ends RELEASED without a fault, reaches the target +-2 % within the apply
   time, latches its preload within the supervisor's tolerance (+-5 %) and heats its
   winding by at most :data:`HEAT_RISE_MAX` (the I^2 t limit); the first engagement that
   rejects it is named, with its corner.
4. **Pareto set.** Of the verified designs, those no other beats on all three
   objectives -- apply time (worst over the gaps), mass (a proxy: motor, gear,
   screw, stack, amplifier) and energy per engagement (motor supply energy plus the
   stack's charge, 1/2 C U^2) -- are the answer.

When no design passes, :class:`SizingResult` names the binding constraints: those no
design of the catalogue meets, or else the one that removes the most.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

from ..errors import ParameterError, Range, check_range
from ..params import RigParams
from ..plant.stroke import ContactLoad, MotorModel, ScrewModel
from ..progress import Counted
from .catalogue import (
    AMPLIFIERS,
    GEARS,
    MOTORS,
    SCREWS,
    STACKS,
    Amplifier,
    Gear,
    Motor,
    Screw,
    Stack,
)

#: The production envelope the designs must work across (``../shared/RIG.md``, "Production
#: envelope"; the default uncertainty set, ``docs/robustness.md``): the winding's
#: temperature [degC], the thread's friction (lubricated steel on bronze, fresh and warm to
#: cold and aged) and the supply's low end (LV 148's 36 V on 48 V, a 12 V system's 9 V).
T_COLD, T_HOT = -40.0, 125.0
MU_MIN, MU_MAX = 0.08, 0.20
SUPPLY_LOW = 0.75
#: The corners each verified design is simulated at, besides the gaps at 25 degC: name,
#: the gap (``"lo"`` or ``"hi"`` of the range) and the true rig's overrides.
CORNERS: tuple[tuple[str, str, dict[str, float]], ...] = (
    ("cold winding (-40 degC), fresh screw (mu 0.08)", "lo",
     {"thermal.winding_temperature": T_COLD, "thermal.ambient_temperature": T_COLD,
      "screw.friction_coefficient": MU_MIN}),
    ("hot winding (125 degC), stiff screw (mu 0.20)", "hi",
     {"thermal.winding_temperature": T_HOT, "thermal.ambient_temperature": T_HOT,
      "screw.friction_coefficient": MU_MAX}),
    ("hot winding, stiff screw, low supply (x 0.75)", "hi",
     {"thermal.winding_temperature": T_HOT, "thermal.ambient_temperature": T_HOT,
      "screw.friction_coefficient": MU_MAX, "supply": SUPPLY_LOW}),
)
#: Allowed axial stress on the screw's core at the largest clamp force [Pa].
SCREW_STRESS_MAX = 150e6
#: The target sits at this share of the stack's range above the preload.
STACK_SHARE = 0.65
#: The stack may be asked for at most this share of its range (reserve for tracking).
STACK_RESERVE = 0.9
#: The largest clamp force the stack may carry, in blocked forces (multilayer stacks
#: are generating ~30 MPa blocked and carry about twice that in compression).
STACK_LOAD = 2.0
#: Slew the amplifier must manage: a full-range sine at this frequency [Hz].
SLEW_FREQ = 10.0
#: The trip current may be at most this share of the motor's peak current.
PEAK_SHARE = 0.9
#: The largest winding temperature rise per engagement (the I^2 t limit), simulated by
#: the rig's one-node thermal model (heat capacity tau_w / R_th, conservative) [K].
HEAT_RISE_MAX = 10.0
#: The slow approach's speed: its impact force, about v sqrt(m_eff k), must stay below
#: the preload, so v = IMPACT P / sqrt(m_eff) with m_eff = J / (travel per rad)^2 the
#: inertia reflected to the nut; IMPACT is the brake preset's (31.7 mm/s, m_eff 3943 kg,
#: 6 kN preload: preload within 1.5 % over its gaps) [m s^-1 N^-1 kg^0.5].
IMPACT = 3.3e-4
#: The fastest slow approach [m/s].
APPROACH_MAX = 0.1
#: And the nut must not run more than DETECT_SHARE of the pad's compression at the
#: preload during the contact detection's delay (~3 ms on the presets) [-, s].
DETECT_SHARE, DETECT_TIME = 0.6, 3e-3
#: Nut travel left between the end of the fast approach and the smallest gap: at least
#: FAST_MARGIN (the brake preset's, tuned), and COAST_BASE plus the travel of two
#: mechanical time constants at the fast speed (the nut's coast down to the approach
#: speed) [m].
FAST_MARGIN, COAST_BASE = 0.6e-3, 0.3e-3
#: Supervisor times of the brake preset that the apply-time estimate adds [s].
BRAKE_TIME, SETTLE_TIME, FORCE_RATE = 0.01, 0.01, 400e3
#: The force squeeze's ramp of a sized design [s]: the default 30 ms; a design that misses
#: only its apply time with it is verified again with SQUEEZE_RAMP_FAST, a faster squeeze that
#: latches closer to the preload's tolerance, and keeps the ramp it passes with. 25 kN at
#: 0.1-0.3 mm within 0.15 s needs the fast ramp (30 ms: 0.150-0.162 s at 25 degC); the 10 kN
#: request at 2-3 mm passes 23 of 24 with 30 ms, 8 with 15 ms alone (docs/sizing.md).
SQUEEZE_RAMP, SQUEEZE_RAMP_FAST = 0.03, 0.015
#: The paper's (clutch) force per volt and lambda: the MPC's lambda scales with the
#: square of the force per volt (the same closed loop in volts).
CLUTCH_FORCE_PER_VOLT, CLUTCH_LAM = 3.1437125748502996, 5e-4

#: (key, what it bounds) of every constraint, in the order checked.
CONSTRAINTS: tuple[tuple[str, str], ...] = (
    ("self_locking", f"screw lead angle below the friction angle at mu = {MU_MIN:g}"),
    ("screw_stress", f"axial stress on the screw core at the largest clamp <= "
                     f"{SCREW_STRESS_MAX / 1e6:g} MPa"),
    ("stack_stroke", f"force the stack must add after the preload <= {STACK_RESERVE:g} of "
                     "its stroke's force (series with the pad)"),
    ("stack_blocked_force", "stack blocked force >= the force it must add"),
    ("stack_load", f"largest clamp force <= {STACK_LOAD:g} x the stack's blocked force (its "
                   "compressive load)"),
    ("amplifier_slew", f"amplifier slew rate >= a full-range {SLEW_FREQ:g} Hz sine's"),
    ("supply_voltage", f"the squeeze's stall voltage R I_trip at the hot corner ({T_HOT:g} "
                       f"degC, mu {MU_MAX:g}) <= {SUPPLY_LOW:g} x supply"),
    ("peak_current", f"trip current at the hot corner <= {PEAK_SHARE:g} x the motor's peak "
                     "current"),
    ("motor_speed", "no-load speed at the supply <= the motor's top speed"),
    ("apply_time", "estimated apply time (lower bound) <= the target"),
    ("verified", "full simulated engagement at every gap and every corner of the envelope: "
                 "no fault, target +-2 % within the apply time, preload within the "
                 f"supervisor's tolerance, winding rise <= {HEAT_RISE_MAX:g} K"),
)


@dataclass(frozen=True, kw_only=True)
class SizingSpec:
    """What the user asks for.

    Parameters
    ----------
    clamp
        clamp force to reach [N]
    apply_time
        longest time from the engage command to the clamp +-2 % [s]
    gaps
        (smallest, largest) pad-rotor gap the design must close [m]
    supply
        motor supply voltage [V]
    """

    clamp: float
    apply_time: float
    gaps: tuple[float, float]
    supply: float

    def __post_init__(self) -> None:
        # 0.1 kN: below any brake or clutch of this class (the catalogue's smallest stack
        # blocks 6.25 kN); a smaller clamp only reaches the rig's ranges (engage target,
        # preload) as a refusal after 7680 combinations
        check_range("--clamp-kN", self.clamp / 1e3, Range(0.1, 1e4, unit="kN"),
                    ParameterError)
        check_range("--apply-time-s", self.apply_time, Range(0.0, 100.0, lo_open=True,
                                                             unit="s"), ParameterError)
        lo, hi = self.gaps
        for value in (lo, hi):
            check_range("--gap-mm", value * 1e3, Range(0.01, 100.0, unit="mm"), ParameterError)
        if not lo <= hi:
            raise ParameterError(f"--gap-mm {lo * 1e3:g} {hi * 1e3:g}: the smallest gap must "
                                 "come first")
        # 1 V: motor.supply_voltage accepts 0.1 V, but no catalogue motor turns below a few V
        check_range("--supply-V", self.supply, Range(1.0, 1000.0, unit="V"), ParameterError)


@dataclass(frozen=True, kw_only=True)
class Design:
    """One combination of parts, and the rig it makes."""

    motor: Motor
    gear: Gear
    screw: Screw
    stack: Stack
    amplifier: Amplifier
    rig: RigParams
    statics: dict[str, float] = field(default_factory=dict)  #: each constraint's figure
    failed: tuple[str, ...] = ()  #: the constraints it misses
    apply_estimate: float = math.inf  #: :func:`apply_time_estimate` [s]
    mass: float = 0.0  #: the mass proxy [kg]

    @property
    def name(self) -> str:
        return (f"{self.motor.name} + {self.gear.name} + {self.screw.name} + stack "
                f"{self.stack.name} + amplifier {self.amplifier.name}")

    def parts(self) -> dict[str, Any]:
        """The parts, as plain values."""
        m, s = self.motor, self.screw
        return {
            "motor": m.name, "gear_ratio": self.gear.ratio, "screw": s.name,
            "screw_lead_mm": s.lead * 1e3, "screw_mean_diameter_mm": s.mean_diameter * 1e3,
            "stack": self.stack.name, "stack_blocked_force_kN": self.stack.blocked_force / 1e3,
            "stack_free_stroke_um": self.stack.free_stroke * 1e6,
            "stack_capacitance_uF": self.stack.capacitance * 1e6,
            "amplifier_current_A": self.amplifier.current,
            "driver_current_limit_A": self.rig.motor.driver_current_limit,
            "preload_kN": self.rig.load.preload / 1e3,
            "squeeze_ramp_ms": self.rig.supervisor.squeeze_ramp * 1e3,
        }


def _amplifiers_for(stack: Stack, rig: RigParams) -> tuple[Amplifier, ...]:
    """The smallest amplifier whose slew rate meets the slew bound and the next larger one
    (a faster force phase for more mass); the largest alone when none meets it."""
    need = slew_needed(rig)
    for i, amp in enumerate(AMPLIFIERS):
        if amp.current / stack.capacitance >= need:
            return AMPLIFIERS[i:i + 2]
    return AMPLIFIERS[-1:]


def slew_needed(rig: RigParams) -> float:
    """Slew rate of a full-range sine at :data:`SLEW_FREQ`: 2 pi f (u_max - u_min) / 2 [V/s]."""
    return 2.0 * math.pi * SLEW_FREQ * (rig.piezo.u_max - rig.piezo.u_min) / 2.0


def design_rig(base: RigParams, spec: SizingSpec, motor: Motor, gear: Gear, screw: Screw,
               stack: Stack, amp: Amplifier) -> RigParams:
    """The rig of a combination of parts on ``base`` (the application: pad, gap, sensors).

    Set from the parts: the motor (its friction from the no-load point, the inertia of
    rotor, gear and reflected screw), the driver's current limit (the motor's peak
    current), the thermal model's constants, the gear and screw, the stack and the
    amplifier. Set from the target: the preload (the clamp at :data:`STACK_SHARE` of the
    stack's range above it, at least 10 % of the clamp), the MPC's lambda (the clutch's
    scaled by the square of the force per volt), the experiment levels and the load
    cell's noise (scaled with the force per volt), and the supervisor's approach profile:
    fast to a margin before the smallest gap (:data:`FAST_MARGIN`), then at the speed whose impact
    stays below the preload (:data:`IMPACT`, :data:`DETECT_SHARE`).
    """
    inertia = motor.inertia + gear.inertia + screw.inertia / gear.ratio**2
    rig = base.replace_dotted({
        "motor.resistance": motor.resistance, "motor.inductance": motor.inductance,
        "motor.torque_constant": motor.torque_constant, "motor.inertia": inertia,
        "motor.friction": motor.friction, "motor.supply_voltage": spec.supply,
        "motor.driver_current_limit": motor.peak_current,
        "thermal.model": True,
        "thermal.thermal_resistance": motor.r_th_winding + motor.r_th_housing,
        "thermal.time_constant": motor.tau_winding,
        "screw.gear_ratio": gear.ratio, "screw.gear_efficiency": gear.efficiency,
        "screw.lead": screw.lead, "screw.mean_diameter": screw.mean_diameter,
        "piezo.blocked_force": stack.blocked_force, "piezo.free_stroke": stack.free_stroke,
        "piezo.capacitance": stack.capacitance, "amplifier.current_limit": amp.current,
    })
    kv = rig.force_per_volt
    span = kv * (rig.piezo.u_max - rig.supervisor.piezo_rest_voltage)
    preload = max(0.1 * spec.clamp, spec.clamp - STACK_SHARE * span)
    preload = round(preload / 10.0) * 10.0
    scale = kv / CLUTCH_FORCE_PER_VOLT
    travel_per_rad = screw.lead / (2.0 * math.pi * gear.ratio)
    tau_m = MotorModel.from_rig(rig, rig.thermal.reference_temperature).mechanical_time_constant
    v_fast = spec.supply / motor.torque_constant * travel_per_rad
    margin = max(FAST_MARGIN, COAST_BASE + 2.0 * v_fast * tau_m)
    m_eff = inertia / travel_per_rad**2
    pad = ContactLoad.from_rig(rig)
    d_pre = pad.approach_for_force(preload) - preload / pad.stack_stiffness  # pad only
    speed = min(APPROACH_MAX, IMPACT * preload / math.sqrt(m_eff),
                DETECT_SHARE * d_pre / DETECT_TIME)
    approach = min(spec.supply, speed / travel_per_rad * motor.torque_constant)
    lo, hi = spec.gaps
    return rig.replace_dotted({
        "load.preload": preload,
        "controller.lam": CLUTCH_LAM * scale**2,
        "experiments.force_scale": scale,
        "experiments.force_offset": preload - scale * 1250.0,
        "experiments.engage_target": spec.clamp,
        "sensor.noise_std": 5.0 * scale,
        "load.gap": 0.5 * (lo + hi),
        "supervisor.fast_voltage": spec.supply, "supervisor.release_voltage": spec.supply,
        "supervisor.approach_voltage": max(0.5, approach),
        "supervisor.fast_travel": max(0.0, lo - margin),
        "supervisor.max_travel": hi + 0.5e-3,
        "supervisor.home_gap": 0.5 * (lo + hi),
        "supervisor.force_rate": FORCE_RATE, "supervisor.settle_time": SETTLE_TIME,
        "supervisor.brake_time": BRAKE_TIME, "supervisor.squeeze_ramp": SQUEEZE_RAMP,
        "supervisor.contact_current": max(2.0, 0.2 * _trip(rig, preload)),
        "supervisor.current_range": 2.0 * motor.peak_current,
        "supervisor.force_max": max(3.0 * spec.clamp, 1.2 * (preload + span)),
    })


def _trip(rig: RigParams, preload: float) -> float:
    screw = ScrewModel.from_rig(rig)
    load = ContactLoad.from_rig(rig)
    return screw.trip_current(preload + load.spring(rig.load.gap), rig.motor.torque_constant)


def apply_time_estimate(rig: RigParams, spec: SizingSpec) -> float:
    """A lower-bound estimate of the apply time at the largest gap [s].

    The fast approach at the no-load speed of the supply (plus one mechanical time
    constant to reach it), the slow approach at the approach voltage's no-load speed,
    the brake, the squeeze (the force squeeze: the winding's measurement and half the
    current ramp, the impact having left part of the preload; the voltage squeeze: ln 21
    squeeze-time constants, the ramp to 1/1.05 of the squeeze voltage), the settle, and the
    force reference's ramp plus 10 ms to settle.
    """
    motor = MotorModel.from_rig(rig)
    screw = ScrewModel.from_rig(rig)
    sp = rig.supervisor
    v_fast = motor.steady_speed(rig.motor.supply_voltage) * screw.travel_per_rad
    v_slow = motor.steady_speed(sp.approach_voltage) * screw.travel_per_rad
    lo, hi = spec.gaps
    fast = min(sp.fast_travel, hi)
    t = fast / v_fast + motor.mechanical_time_constant + (hi - fast) / v_slow
    if sp.squeeze == "force":
        squeeze = sp.resistance_samples * rig.controller.dt + 0.5 * sp.squeeze_ramp
    else:
        squeeze = math.log(1.0 / (1.0 - 1.0 / (1.0 + sp.squeeze_margin))) * sp.squeeze_time
    t += sp.brake_time + squeeze + sp.settle_time
    t += (spec.clamp - rig.load.preload) / sp.force_rate + 0.01
    return t


def check_statics(d: Design, spec: SizingSpec) -> Design:
    """The design with every static constraint's figure, the ones it misses, its
    apply-time estimate and mass."""
    rig = d.rig
    screw = ScrewModel.from_rig(rig)
    kv = rig.force_per_volt
    span = kv * (rig.piezo.u_max - rig.supervisor.piezo_rest_voltage)
    add = spec.clamp - rig.load.preload
    f_max = rig.load.preload + span
    low_mu = ScrewModel(gear_ratio=screw.gear_ratio, gear_efficiency=screw.gear_efficiency,
                        lead=screw.lead, mean_diameter=screw.mean_diameter, mu=MU_MIN,
                        thread_angle=screw.thread_angle)
    hot = rig.replace_dotted({"thermal.winding_temperature": T_HOT,
                              "screw.friction_coefficient": MU_MAX})
    hot_motor = MotorModel.from_rig(hot)
    trip = ScrewModel.from_rig(hot).trip_current(
        rig.load.preload + ContactLoad.from_rig(rig).spring(rig.load.gap), hot_motor.K)
    squeeze = hot_motor.R * trip  # the stall voltage of the trip current, hot
    motor = MotorModel.from_rig(rig)
    est = apply_time_estimate(rig, spec)
    figures = {
        "self_locking": math.degrees(low_mu.friction_angle - low_mu.lead_angle),
        "screw_stress": f_max / d.screw.core_area,
        "stack_stroke": add / (STACK_RESERVE * span),
        "stack_blocked_force": d.stack.blocked_force / max(add, 1.0),
        "stack_load": f_max / d.stack.blocked_force,
        "amplifier_slew": rig.slew_rate / slew_needed(rig),
        "supply_voltage": squeeze,
        "peak_current": trip,
        "motor_speed": motor.steady_speed(rig.motor.supply_voltage),
        "apply_time": est,
    }
    ok = {
        "self_locking": figures["self_locking"] > 0.0,
        "screw_stress": figures["screw_stress"] <= SCREW_STRESS_MAX,
        "stack_stroke": figures["stack_stroke"] <= 1.0,
        "stack_blocked_force": figures["stack_blocked_force"] >= 1.0,
        "stack_load": figures["stack_load"] <= STACK_LOAD,
        "amplifier_slew": figures["amplifier_slew"] >= 1.0,
        "supply_voltage": squeeze <= SUPPLY_LOW * rig.motor.supply_voltage,
        "peak_current": trip <= PEAK_SHARE * d.motor.peak_current,
        "motor_speed": figures["motor_speed"] <= d.motor.max_speed,
        "apply_time": est <= spec.apply_time,
    }
    mass = d.motor.mass + d.gear.mass + d.screw.mass + d.stack.mass + d.amplifier.mass
    return Design(motor=d.motor, gear=d.gear, screw=d.screw, stack=d.stack,
                  amplifier=d.amplifier, rig=rig, statics=figures,
                  failed=tuple(k for k, v in ok.items() if not v), apply_estimate=est,
                  mass=mass)


def candidates(base: RigParams, spec: SizingSpec,
               refused: list[str] | None = None) -> list[Design]:
    """Every combination of the catalogue, with its statics (step 1 and 2); ``refused``,
    if given, collects why each combination that makes no valid rig does not."""
    out = []
    for motor, gear, screw, stack in itertools.product(MOTORS, GEARS, SCREWS, STACKS):
        for amp in _amplifiers_for(stack, base):
            try:
                rig = design_rig(base, spec, motor, gear, screw, stack, amp)
            except ParameterError as exc:
                if refused is not None:
                    refused.append(str(exc))
                continue  # a combination outside the parameters' ranges is not a design
            d = Design(motor=motor, gear=gear, screw=screw, stack=stack, amplifier=amp,
                       rig=rig)
            out.append(check_statics(d, spec))
    return out


def pareto(points: Sequence[tuple[float, ...]]) -> list[int]:
    """Indices of the points no other point beats or equals on every objective (minimised)
    while beating it on one."""
    front = []
    for i, p in enumerate(points):
        dominated = any(all(q[k] <= p[k] for k in range(len(p))) and q != p
                        for q in points)
        if not dominated:
            front.append(i)
    return front


def stack_energy(rig: RigParams, clamp: float) -> float:
    """The stack's charge at the clamp, 1/2 C U^2 with U = (clamp - preload) / (N/V) [J]."""
    u = (clamp - rig.load.preload) / rig.force_per_volt + rig.supervisor.piezo_rest_voltage
    return 0.5 * rig.piezo.effective_capacitance * u * u


def verify(d: Design, spec: SizingSpec) -> dict[str, Any]:
    """Full engagements of ``d`` at the smallest, middle and largest gap (25 degC) and at each
    corner of :data:`CORNERS`: the verdict and the figures (:data:`CONSTRAINTS`
    ``verified``); a problem names its gap and corner."""
    from ..sim.engage import simulate_engagement

    lo, hi = spec.gaps
    cases: list[tuple[str, float, dict[str, float]]] = [
        ("25 degC", gap, {}) for gap in sorted({lo, 0.5 * (lo + hi), hi})]
    cases += [(name, lo if where == "lo" else hi, over) for name, where, over in CORNERS]
    tolerance = 100.0 * d.rig.supervisor.preload_tolerance
    runs, problems = [], []
    for corner, gap, over in cases:
        over = dict(over)
        if "supply" in over:
            over["motor.supply_voltage"] = over.pop("supply") * d.rig.motor.supply_voltage
        true = d.rig.replace_dotted({"load.gap": gap, **over})
        res = simulate_engagement(d.rig, spec.clamp, truth=true, hold_time=0.1,
                                  release=True)
        m = res.metrics()
        rise = res.truth["winding_temperature"] - true.thermal.winding_temperature
        run = {"corner": corner, "gap_mm": gap * 1e3, "apply_time_s": m["apply_time_s"],
               "preload_error_pct": m["preload_error_pct"], "fault": m["fault"],
               "final_phase": m["final_phase"], "peak_current_A": m["peak_current_A"],
               "winding_rise_K": rise, "motor_energy_J": m["motor_energy_J"],
               "release_time_s": m["release_time_s"]}
        runs.append(run)
        where = f"{corner}, gap {gap * 1e3:g} mm"
        if m["fault"] is not None:
            problems.append(f"{where}: fault {m['fault']}: {m['fault_message']}")
        elif m["apply_time_s"] is None or m["apply_time_s"] > spec.apply_time:
            problems.append(f"{where}: apply time {m['apply_time_s']} s > "
                            f"{spec.apply_time:g} s")
        elif m["preload_error_pct"] is None or abs(m["preload_error_pct"]) > tolerance:
            problems.append(f"{where}: preload error {m['preload_error_pct']} % (tolerance "
                            f"+-{tolerance:g} %)")
        elif m["final_phase"] != "RELEASED":
            problems.append(f"{where}: ended in {m['final_phase']}, not RELEASED")
        elif rise > HEAT_RISE_MAX:
            problems.append(f"{where}: winding rise {rise:.3g} K > {HEAT_RISE_MAX:g} K "
                            "(I^2 t)")
    nominal = [r for r in runs if r["corner"] == "25 degC"]
    mid = nominal[len(nominal) // 2]
    apply = [r["apply_time_s"] for r in runs]
    return {
        "ok": not problems, "problems": problems, "runs": runs,
        "rejected_by": problems[0].split(":")[0] if problems else None,
        "apply_time_s": max(apply) if all(a is not None for a in apply) else None,
        "energy_J": (mid["motor_energy_J"] or 0.0) + stack_energy(d.rig, spec.clamp),
    }


@dataclass(frozen=True, kw_only=True)
class SizingResult:
    """What the search found.

    Attributes
    ----------
    spec
        the request
    searched
        combinations of the catalogue
    passes
        constraint -> how many combinations meet it (alone)
    verified
        the designs simulated, each (design, verification)
    designs
        the Pareto set, each (design, verification), by apply time
    binding
        the constraints that make the target impossible (empty when feasible)
    reasons
        one line per binding constraint: its figure at the best design
    """

    spec: SizingSpec
    searched: int
    passes: dict[str, int]
    verified: list[tuple[Design, dict[str, Any]]]
    designs: list[tuple[Design, dict[str, Any]]]
    binding: tuple[str, ...]
    reasons: tuple[str, ...]

    @property
    def feasible(self) -> bool:
        return bool(self.designs)


def _binding(spec: SizingSpec, designs: list[Design], passes: dict[str, int]
             ) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """The constraints no design meets (else the one that removes the most), and a line
    on each: the best figure of the catalogue against its bound."""
    statics = [k for k, _ in CONSTRAINTS if k != "verified"]
    binding = tuple(k for k in statics if passes[k] == 0)
    if not binding:
        survivors = [k for k in statics if passes[k] < len(designs)]
        binding = (min(survivors, key=lambda k: passes[k]),) if survivors else ("verified",)
    lines = []
    for key in binding:
        if key == "verified":
            lines.append("verified: no design that meets the statics passes its simulated "
                         "engagements")
            continue
        best = {"self_locking": max, "screw_stress": min, "stack_stroke": min,
                "stack_blocked_force": max, "stack_load": min, "amplifier_slew": max,
                "supply_voltage": min,
                "peak_current": min, "motor_speed": min, "apply_time": min}[key]
        value = best(d.statics[key] for d in designs)
        bound = {"self_locking": "> 0 deg", "screw_stress": f"<= {SCREW_STRESS_MAX:g} Pa",
                 "stack_stroke": "<= 1", "stack_blocked_force": ">= 1",
                 "stack_load": f"<= {STACK_LOAD:g}",
                 "amplifier_slew": ">= 1",
                 "supply_voltage": f"<= {SUPPLY_LOW * spec.supply:g} V",
                 "peak_current": f"<= {PEAK_SHARE:g} x the motor's peak",
                 "motor_speed": "<= the motor's top speed",
                 "apply_time": f"<= {spec.apply_time:g} s"}[key]
        text = dict(CONSTRAINTS)[key]
        lines.append(f"{key}: {text}; best in the catalogue {value:.4g} (needed {bound})")
    return binding, tuple(lines)


def size(spec: SizingSpec, base: RigParams, *, max_verify: int = 24,
         progress: Callable[[str], None] | None = None) -> SizingResult:
    """Search, verify and keep the Pareto set (the module docstring's four steps).

    Parameters
    ----------
    spec : SizingSpec
        The target.
    base : RigParams
        The application's rig (what is not sized).
    max_verify : int
        The most candidates verified by simulation.
    progress : callable, optional
        Told each stage.
    """
    say = progress or (lambda text: None)
    check_range("--max-verify", max_verify, Range(1, 10000), ParameterError)
    refused: list[str] = []
    designs = candidates(base, spec, refused)
    if not designs:  # the target itself puts every rig outside the parameters' ranges
        raise ParameterError(
            f"--clamp-kN {spec.clamp / 1e3:g} with --supply-V {spec.supply:g}: no combination "
            f"of the catalogue makes a valid rig (e.g. {refused[0] if refused else 'none'})")
    passes = {k: sum(1 for d in designs if k not in d.failed)
              for k, _ in CONSTRAINTS if k != "verified"}
    good = [d for d in designs if not d.failed]
    say(f"{len(designs)} combinations of the catalogue; {len(good)} meet every static "
        "constraint")
    estimated = [(d.apply_estimate, d.mass, stack_energy(d.rig, spec.clamp)) for d in good]
    order = pareto(estimated)
    front = sorted(order, key=lambda i: estimated[i])
    rest = sorted((i for i in range(len(good)) if i not in set(order)),
                  key=lambda i: estimated[i])
    chosen = (front + rest)[:max_verify]
    verified = []
    counted = Counted(say, len(chosen))
    for n, i in enumerate(chosen):
        d = good[i]
        counted.step(f"verifying {d.name}")
        v = verify(d, spec)
        if not v["ok"] and all(": apply time " in p for p in v["problems"]):
            fast = replace(d, rig=d.rig.replace_dotted(
                {"supervisor.squeeze_ramp": SQUEEZE_RAMP_FAST}))
            say(f"[{n + 1}/{len(chosen)}] verifying {d.name} with a "
                f"{SQUEEZE_RAMP_FAST * 1e3:g} ms squeeze ramp")
            v_fast = verify(fast, spec)
            if v_fast["ok"]:
                d, v = fast, v_fast
        verified.append((d, v))
    passing = [(d, v) for d, v in verified if v["ok"]]
    passes["verified"] = len(passing)
    points = [(v["apply_time_s"], d.mass, v["energy_J"]) for d, v in passing]
    best = sorted((passing[i] for i in pareto(points)), key=lambda dv: dv[1]["apply_time_s"])
    binding: tuple[str, ...] = ()
    reasons: tuple[str, ...] = ()
    if not best:
        binding, reasons = _binding(spec, designs, passes)
        if good and not passing:
            binding, reasons = ("verified",), tuple(
                f"verified: {d.name}: {v['problems'][0]}" for d, v in verified[:3])
    return SizingResult(spec=spec, searched=len(designs), passes=passes, verified=verified,
                        designs=best, binding=binding, reasons=reasons)
