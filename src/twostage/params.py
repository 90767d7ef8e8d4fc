"""Rig parameters: typed, immutable, validated, and round-tripped through TOML.

The defaults are the paper's Table 1 and its test rig, completed where the
paper is silent; ``docs/parameters.md`` derives every value that is not in
the paper. All values are SI. Vary a rig with :func:`dataclasses.replace` or
:meth:`RigParams.replace_dotted`; every constructor validates its values and
raises :class:`~twostage.errors.ParameterError` naming the key, the value and
the accepted range.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar

from .errors import ParameterError, Range, check_range, shown
from .limits import MAX_HORIZON
from .textfiles import parse_toml, read_text
from .units import accepted_units, parse_quantity


def _spec(
    default: Any,
    unit: str,
    lo: float | None,
    hi: float | None,
    doc: str,
    *,
    lo_open: bool = False,
    hi_open: bool = False,
    choices: tuple[str, ...] | None = None,
) -> Any:
    """A dataclass field with its unit, accepted range and one-line doc."""
    meta = {"unit": unit, "lo": lo, "hi": hi, "lo_open": lo_open, "hi_open": hi_open,
            "doc": doc, "choices": choices,
            "range": Range(lo, hi, lo_open, hi_open, unit)}  # built once: checked often
    return field(default=default, metadata=meta)


def _range_text(meta: Mapping[str, Any]) -> str:
    if meta["choices"] is not None:
        return "one of " + ", ".join(repr(c) for c in meta["choices"])
    return str(meta["range"].text())


class _Section:
    """Validation shared by every parameter section (a frozen dataclass)."""

    section: ClassVar[str] = ""

    def __post_init__(self) -> None:
        checked = _CHECKED.get(type(self))
        if checked is None:  # the fields with a spec, once per class
            checked = _CHECKED[type(self)] = tuple(
                f for f in dataclasses.fields(self) if f.metadata)  # type: ignore[arg-type]
        for f in checked:
            _check_value(self.section, f, getattr(self, f.name))
        self._check_consistency()

    def _check_consistency(self) -> None:
        """Cross-field checks; overridden where a section has them."""


#: Each section class's fields that carry a spec (their values are checked).
_CHECKED: dict[type, tuple[dataclasses.Field[Any], ...]] = {}


def _check_value(section: str, f: dataclasses.Field[Any], value: Any) -> None:
    meta = f.metadata
    kind = f.type if isinstance(f.type, str) else f.type.__name__
    if kind == "float" and type(value) is float and value in meta["range"]:
        return  # the common case: a finite float in range (the checks below would pass)
    key = f"{section}.{f.name}"
    if kind == "bool":
        if not isinstance(value, bool):
            raise ParameterError(f"{key} = {value!r}: expected true or false")
        return
    if kind == "str":
        if value not in meta["choices"]:
            raise ParameterError(f"{key} = {value!r}: accepted {_range_text(meta)}")
        return
    if kind == "int":
        if isinstance(value, bool) or not isinstance(value, int):
            raise ParameterError(f"{key} = {value!r}: expected an integer in {_range_text(meta)}")
    elif isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ParameterError(f"{key} = {value!r}: expected a number in {_range_text(meta)}")
    if isinstance(value, float) and not math.isfinite(value):
        raise ParameterError(f"{key} = {value!r}: expected a finite number in {_range_text(meta)}")
    check_range(key, value, meta["range"])


@dataclass(frozen=True, kw_only=True)
class PiezoParams(_Section):
    """Force-phase model of eq. (8) and the stack of the paper's rig (Table 1)."""

    section: ClassVar[str] = "piezo"
    wn: float = _spec(1113.0, "rad/s", 1.0, 1e6,
                      "natural frequency, Table 1 (below 1 rad/s no stack: the static gain "
                      "beta / wn^2 overflows)")
    zeta: float = _spec(0.75, "", 1e-3, 10.0, "damping ratio, Table 1")
    beta: float = _spec(0.132, "m/(V s^2)", 1e-9, 1e3,
                        "input gain of eq. (8), Table 1. It only scales the state x: every "
                        "force is preload + K_F x with K_F = force_per_volt wn^2 / beta, so "
                        "beta cancels out of every output; change piezo.blocked_force or "
                        "load.pad_stiffness to change the force per volt (below 1e-9 the "
                        "static gain beta / wn^2 underflows)")
    blocked_force: float = _spec(12.5e3, "N", 1.0, 1e6, "stack blocked force at u_max")
    free_stroke: float = _spec(105e-6, "m", 1e-7, 1e-2, "stack free stroke at u_max")
    capacitance: float = _spec(5e-6, "F", 1e-9, 1e-2,
                               "large-signal stack capacitance (sets the amplifier slew rate)")
    u_min: float = _spec(-200.0, "V", -1e4, 0.0, "minimum control voltage, Table 1")
    u_max: float = _spec(1000.0, "V", 1.0, 1e4, "maximum control voltage, Table 1")
    temperature: float = _spec(25.0, "degC", -60.0, 200.0,
                               "stack temperature (blocked force, free stroke and capacitance "
                               "are the datasheet's at reference_temperature)")
    reference_temperature: float = _spec(25.0, "degC", -60.0, 200.0,
                                         "temperature of the datasheet values")
    gain_tc: float = _spec(0.002, "1/K", -0.05, 0.05,
                           "relative change of the stack's blocked force and free stroke per "
                           "kelvin (soft PZT: 0.1-0.5 %/K)")
    capacitance_tc: float = _spec(0.003, "1/K", -0.05, 0.05,
                                  "relative change of the stack capacitance per kelvin")

    def _check_consistency(self) -> None:
        if not self.u_min < self.u_max:
            raise ParameterError(
                f"piezo.u_min = {self.u_min!r} must be below piezo.u_max = {self.u_max!r}")
        for name, tc in (("gain_tc", self.gain_tc), ("capacitance_tc", self.capacitance_tc)):
            if not 1.0 + tc * (self.temperature - self.reference_temperature) > 0.1:
                raise ParameterError(
                    f"piezo.{name} = {tc!r} at piezo.temperature = {self.temperature!r} degC "
                    "scales the stack by less than 0.1: out of the model's range")

    @property
    def gain_factor(self) -> float:
        """Stack gain at its temperature relative to the datasheet's [-]."""
        return 1.0 + self.gain_tc * (self.temperature - self.reference_temperature)

    @property
    def effective_blocked_force(self) -> float:
        """Blocked force at the stack's temperature [N]."""
        return self.blocked_force * self.gain_factor

    @property
    def effective_free_stroke(self) -> float:
        """Free stroke at the stack's temperature [m]."""
        return self.free_stroke * self.gain_factor

    @property
    def effective_capacitance(self) -> float:
        """Capacitance at the stack's temperature [F]."""
        return self.capacitance * (1.0 + self.capacitance_tc
                                   * (self.temperature - self.reference_temperature))


@dataclass(frozen=True, kw_only=True)
class LoadParams(_Section):
    """What the stack pushes against: the preload and the force output map."""

    section: ClassVar[str] = "load"
    preload: float = _spec(1250.0, "N", 0.0, 1e6,
                           "clamping force left by the stroke phase (the force at 0 V)")
    pad_stiffness: float = _spec(4.0e7, "N/m", 1e3, 1e12,
                                 "brake-pad stiffness K_b of eq. (3) and (5)")
    output_map: str = _spec("series", "", None, None,
                            "force per displacement: 'series' (eq. 3, stack against the pad) "
                            "or 'blocked' (1000 V <-> blocked force)",
                            choices=("series", "blocked"))
    gap: float = _spec(2.5e-3, "m", 1e-5, 0.1,
                       "gap between pad and rotor at the home position (2-3 mm, grows with wear)")
    contact_k1: float = _spec(5e6, "N/m", 1e3, 1e12,
                              "linear term of the contact law F = k1 d + k3 d^3")
    contact_k3: float = _spec(5e14, "N/m^3", 0.0, 1e22,
                              "cubic (stiffening) term of the contact law")
    return_spring_force: float = _spec(50.0, "N", 0.0, 1e5,
                                       "return-spring force on the nut at the home position")
    return_spring_rate: float = _spec(2.0e3, "N/m", 0.0, 1e9, "return-spring rate")
    force_law: str = _spec("linear", "", None, None,
                           "force-phase force: 'linear' (preload + K_F x, eq. 3) or 'contact' "
                           "(the stiffening contact law k1 d + k3 d^3 in series with the "
                           "stack, from the nut where the preload was reached)",
                           choices=("linear", "contact"))
    pad_thickness: float = _spec(5e-3, "m", 1e-4, 0.1,
                                 "friction-lining thickness when new (scales the pad "
                                 "stiffness as wear thins it)")
    wear: float = _spec(0.0, "m", 0.0, 0.1,
                        "lining worn away: the gap grows by it, the pad stiffens as "
                        "t / (t - wear) (k3 as its cube), so the force per volt rises")

    def _check_consistency(self) -> None:
        if not self.wear < 0.9 * self.pad_thickness:
            raise ParameterError(
                f"load.wear = {self.wear!r} is out of range: accepted [0, "
                f"{0.9 * self.pad_thickness:g}) m (90 % of load.pad_thickness)")

    @property
    def wear_factor(self) -> float:
        """Stiffness factor of the worn lining, t / (t - wear) [-]."""
        return self.pad_thickness / (self.pad_thickness - self.wear)

    @property
    def effective_gap(self) -> float:
        """Gap at home with the wear, gap + wear [m]."""
        return self.gap + self.wear

    @property
    def effective_pad_stiffness(self) -> float:
        """K_b with the wear [N/m]."""
        return self.pad_stiffness * self.wear_factor

    @property
    def effective_contact(self) -> tuple[float, float]:
        """(k1 [N/m], k3 [N/m^3]) of the worn lining: strain d / (t - wear) at the same stress."""
        f = self.wear_factor
        return self.contact_k1 * f, self.contact_k3 * f**3


@dataclass(frozen=True, kw_only=True)
class MotorParams(_Section):
    """DC motor of eq. (1)-(2), a 30 V maxon RE 35 class motor (docs/parameters.md)."""

    section: ClassVar[str] = "motor"
    resistance: float = _spec(1.2, "Ohm", 1e-3, 1e3, "armature resistance R of eq. (2)")
    inductance: float = _spec(0.34e-3, "H", 1e-6, 1.0, "armature inductance L_m of eq. (2)")
    torque_constant: float = _spec(0.0389, "N m/A", 1e-4, 10.0,
                                   "motor constant K of eq. (1)-(2) (torque and back-EMF)")
    inertia: float = _spec(8.8e-6, "kg m^2", 1e-9, 1.0,
                           "J_total of eq. (1): rotor with gear, screw, nut and stack reflected")
    friction: float = _spec(6.3e-6, "N m s", 0.0, 1.0, "viscous friction f_r of eq. (1)")
    supply_voltage: float = _spec(24.0, "V", 0.1, 1e3,
                                  "largest motor voltage the driver applies")
    driver_current_limit: float = _spec(0.0, "A", 0.0, 1e4,
                                        "H-bridge current limit: the driver regulates its "
                                        "voltage (within +-supply) so ``|i|`` stays at most this "
                                        "(0: an ideal voltage source, the paper's eq. 2)")
    sag_voltage: float = _spec(0.0, "V", 0.0, 1e3,
                               "supply voltage during a sag (0: no sag); the driver's output "
                               "stays within it from sag_start for sag_duration")
    sag_start: float = _spec(0.0, "s", 0.0, 1e4, "when the supply sag begins")
    sag_duration: float = _spec(0.0, "s", 0.0, 1e4, "how long the supply sag lasts")

    def bus_voltage(self, t: float) -> float:
        """The supply the driver has at time ``t`` [V]: ``supply_voltage``, or
        ``sag_voltage`` within the sag.

        Parameters
        ----------
        t : float
            Time [s].
        """
        if self.sag_voltage and self.sag_start <= t < self.sag_start + self.sag_duration:
            return min(self.sag_voltage, self.supply_voltage)
        return self.supply_voltage


@dataclass(frozen=True, kw_only=True)
class ScrewParams(_Section):
    """Gear and trapezoidal lead screw between the motor and the nut carrying the stack."""

    section: ClassVar[str] = "screw"
    gear_ratio: float = _spec(5.0, "", 0.01, 1e3, "motor turns per screw turn")
    gear_efficiency: float = _spec(0.85, "", 0.01, 1.0, "gear efficiency")
    lead: float = _spec(2e-3, "m", 1e-5, 0.1, "nut travel per screw turn (Tr10x2)")
    mean_diameter: float = _spec(9e-3, "m", 1e-4, 1.0, "thread mean diameter")
    friction_coefficient: float = _spec(0.15, "", 0.0, 2.0, "thread friction coefficient mu")
    thread_angle: float = _spec(math.radians(30.0), "rad", 0.0, 2.0,
                                "included thread angle (trapezoidal: \"30 deg\")")
    seized: bool = _spec(False, "", None, None,
                         "a seized thread: the rotor cannot turn whatever the torque (a fault "
                         "to inject)")


@dataclass(frozen=True, kw_only=True)
class BoucWenParams(_Section):
    """Input-side Bouc-Wen operator (n = 1), see :mod:`twostage.hysteresis.bouc_wen`."""

    section: ClassVar[str] = "hysteresis.bouc_wen"
    alpha: float = _spec(0.3, "", 0.0, 0.95, "hysteretic share of the input slope")
    b: float = _spec(2e-3, "1/V", 1e-6, 1.0, "loop-shape coefficient (beta of Bouc-Wen)")
    g: float = _spec(2e-3, "1/V", -1.0, 1.0, "loop-shape coefficient (gamma of Bouc-Wen)")
    normalise: bool = _spec(True, "", None, None,
                            "rescale so the full-range loop spans u_max - u_min")

    def _check_consistency(self) -> None:
        if abs(self.g) > self.b:
            raise ParameterError(
                f"hysteresis.bouc_wen.g = {self.g!r} must satisfy |g| <= b = {self.b!r} "
                "(bounded, passive Bouc-Wen loop)")


@dataclass(frozen=True, kw_only=True)
class PrandtlIshlinskiiParams(_Section):
    """Prandtl-Ishlinskii operator of play operators, see its module."""

    section: ClassVar[str] = "hysteresis.prandtl_ishlinskii"
    n_plays: int = _spec(10, "", 1, 200, "number of play operators")
    r_max: float = _spec(110.0, "V", 0.0, 1e4, "largest play threshold")
    decay: float = _spec(2.0, "", 0.0, 50.0, "weights proportional to exp(-decay * r / r_max)")
    normalise: bool = _spec(True, "", None, None,
                            "rescale so the full-range loop spans u_max - u_min")
    rate_coefficient: float = _spec(0.0, "s/V", 0.0, 1.0,
                                    "rate dependence: thresholds r_i (1 + c ``|dv/dt|``) (0: "
                                    "rate-independent)")


@dataclass(frozen=True, kw_only=True)
class PreisachParams(_Section):
    """Discrete Preisach operator: a triangular grid of relays, see its module."""

    section: ClassVar[str] = "hysteresis.preisach"
    n_levels: int = _spec(40, "", 2, 200, "switching levels over [u_min, u_max]; "
                                          "n (n + 1) / 2 relays")
    share: float = _spec(0.3, "", 0.0, 1.0,
                         "hysteretic share: u_eff = (1 - share) v + share P[v] (the rest is "
                         "reversible)")
    width: float = _spec(0.25, "", 1e-3, 10.0,
                         "relay weights exp(-(alpha - beta)^2 / (2 (width span)^2)): "
                         "loop width as a fraction of the span")


@dataclass(frozen=True, kw_only=True)
class CreepParams(_Section):
    """Logarithmic creep of the stack, realised by relaxation elements (see its module)."""

    section: ClassVar[str] = "hysteresis.creep"
    gamma: float = _spec(0.0, "", 0.0, 0.2,
                         "creep per decade of time, x(t) = x(t0) (1 + gamma log10(t / t0)) "
                         "(stacks: 0.01-0.02; 0: none)")
    tau_min: float = _spec(0.01, "s", 1e-4, 100.0, "fastest relaxation time")
    decades: int = _spec(5, "", 1, 12, "relaxation times tau_min 10^j, j = 0 .. decades - 1")


@dataclass(frozen=True, kw_only=True)
class HysteresisParams(_Section):
    """Which input-side hysteresis operator the hysteretic plant uses."""

    section: ClassVar[str] = "hysteresis"
    model: str = _spec("bouc-wen", "", None, None, "hysteresis operator",
                       choices=("bouc-wen", "prandtl-ishlinskii", "preisach", "none"))
    bouc_wen: BoucWenParams = field(default_factory=BoucWenParams)
    prandtl_ishlinskii: PrandtlIshlinskiiParams = field(default_factory=PrandtlIshlinskiiParams)
    preisach: PreisachParams = field(default_factory=PreisachParams)
    creep: CreepParams = field(default_factory=CreepParams)


@dataclass(frozen=True, kw_only=True)
class AmplifierParams(_Section):
    """High-voltage amplifier: output slew rate = current_limit / capacitance."""

    section: ClassVar[str] = "amplifier"
    enabled: bool = _spec(True, "", None, None, "model the amplifier's slew-rate limit")
    current_limit: float = _spec(0.2, "A", 1e-6, 1e3, "peak output current")


@dataclass(frozen=True, kw_only=True)
class SensorParams(_Section):
    """Load cell and the state measurement handed to the controller."""

    section: ClassVar[str] = "sensor"
    noise_std: float = _spec(5.0, "N", 0.0, 1e5, "load-cell noise, standard deviation per sample")
    state_estimate: str = _spec("difference", "", None, None,
                                "'difference': x from the load cell, x' by backward difference; "
                                "'full': the true state with the load-cell noise on x",
                                choices=("difference", "full"))
    current_noise_std: float = _spec(0.02, "A", 0.0, 100.0,
                                     "motor-current sensor noise, standard deviation per sample")
    bandwidth: float = _spec(0.0, "Hz", 0.0, 1e6,
                             "load-cell and amplifier bandwidth: a first-order low-pass of the "
                             "force before the ADC (0: ideal, no filter)")
    adc_bits: int = _spec(0, "", 0, 32, "ADC resolution over the range (0: no quantisation)")
    adc_range: float = _spec(20e3, "N", 1.0, 1e7,
                             "ADC range: readings are clipped to [-adc_range, adc_range]")
    offset_drift: float = _spec(0.0, "N/s", -1e5, 1e5,
                                "load-cell zero drift, added to the reading times the time")
    offset: float = _spec(0.0, "N", -1e5, 1e5,
                          "load-cell zero offset, added to every reading of an engagement "
                          "(the supervisor tares it while released; a force-phase run starts "
                          "from a cell tared before it: no effect there)")


@dataclass(frozen=True, kw_only=True)
class TimingParams(_Section):
    """I/O and computation delay between the measurement and the voltage it produces."""

    section: ClassVar[str] = "timing"
    io_delay: float = _spec(0.0, "samples", 0.0, 2.0,
                            "the voltage computed from the measurement at sample k reaches the "
                            "amplifier and the motor driver at t = (k + io_delay) T; before "
                            "that the previous voltage is held (0: the paper's timing)")


@dataclass(frozen=True, kw_only=True)
class ThermalParams(_Section):
    """Winding temperature: R and K of eq. (1)-(2), optionally an I^2 R thermal model."""

    section: ClassVar[str] = "thermal"
    winding_temperature: float = _spec(25.0, "degC", -60.0, 200.0,
                                       "winding temperature at the start of a run")
    reference_temperature: float = _spec(25.0, "degC", -60.0, 200.0,
                                         "temperature of motor.resistance and "
                                         "motor.torque_constant")
    resistance_tc: float = _spec(0.00393, "1/K", 0.0, 0.01,
                                 "copper resistance temperature coefficient")
    torque_constant_tc: float = _spec(-0.001, "1/K", -0.01, 0.0,
                                      "torque-constant temperature coefficient (NdFeB)")
    model: bool = _spec(False, "", None, None,
                        "integrate C dT/dt = R(T) i^2 - (T - ambient) / R_th over the run")
    ambient_temperature: float = _spec(25.0, "degC", -60.0, 200.0,
                                       "ambient of the thermal model")
    thermal_resistance: float = _spec(8.0, "K/W", 0.01, 1e3,
                                      "winding to ambient (RE 35 class: 1.7 + 6.2 K/W)")
    time_constant: float = _spec(40.0, "s", 0.01, 1e5,
                                 "winding thermal time constant R_th C_th")

    def factor(self, temperature: float | None = None) -> tuple[float, float]:
        """(R, K) scale factors at ``temperature`` (default: the winding's) [-].

        Parameters
        ----------
        temperature : float, optional
            Winding temperature [degC].
        """
        dT = (self.winding_temperature if temperature is None else temperature) \
            - self.reference_temperature
        return 1.0 + self.resistance_tc * dT, 1.0 + self.torque_constant_tc * dT


@dataclass(frozen=True, kw_only=True)
class ControllerParams(_Section):
    """The paper's MPC (eq. 9-23)."""

    section: ClassVar[str] = "controller"
    dt: float = _spec(1e-3, "s", 1e-6, 1.0, "sample time T, Table 1")
    horizon: int = _spec(10, "", 1, MAX_HORIZON, "prediction horizon N")
    lam: float = _spec(5e-4, "", 1e-12, 1e6, "weight lambda on dU in eq. (19), cost in kN and V")


@dataclass(frozen=True, kw_only=True)
class SupervisorParams(_Section):
    """The engagement supervisor: approach, contact detection, preload trip, faults."""

    section: ClassVar[str] = "supervisor"
    fast_voltage: float = _spec(24.0, "V", 0.01, 1e3, "motor voltage of the fast approach")
    fast_travel: float = _spec(1.0e-3, "m", 0.0, 0.1,
                               "estimated nut travel after which the approach slows down")
    approach_voltage: float = _spec(9.0, "V", 0.01, 1e3, "motor voltage of the slow approach")
    contact_rise: float = _spec(0.1, "A", 1e-4, 1e3,
                                "contact: filtered current this far above the running current "
                                "of the slow approach")
    contact_current: float = _spec(2.0, "A", 1e-3, 1e3,
                                   "contact: filtered current above this at any point of the "
                                   "approach (backstop, also in the fast approach)")
    baseline_time: float = _spec(0.02, "s", 1e-5, 10.0,
                                 "time constant of the running current learned in the slow "
                                 "approach")
    baseline_freeze: float = _spec(0.5, "", 1e-3, 1.0,
                                   "the learned running current freezes while the current is "
                                   "more than this fraction of contact_rise above it")
    current_filter_hz: float = _spec(500.0, "Hz", 1.0, 1e5,
                                     "cut-off of the first-order current filter")
    blanking: float = _spec(0.1, "s", 0.0, 10.0,
                            "current checks ignored after the motor starts until the inrush has "
                            "settled (blanking_rate), at most this long")
    blanking_rate: float = _spec(100.0, "A/s", 0.0, 1e6,
                                 "the inrush has settled once the filtered current changes by "
                                 "less than this for trip_samples + 1 samples in a row "
                                 "(0: the whole blanking)")
    trip_samples: int = _spec(2, "", 1, 100,
                              "consecutive samples above a limit before it trips")
    brake_time: float = _spec(0.01, "s", 0.0, 10.0, "motor shorted after contact detection")
    squeeze: str = _spec("force", "", None, None,
                         "'force': the driver's current loop ramps the current and the load "
                         "cell's force trips the latch (the current as a backstop); "
                         "'voltage': the paper's strategy, a voltage ramp tripped on the "
                         "current I_lim of the nominal motor and screw",
                         choices=("force", "voltage"))
    contact_force: float = _spec(25.0, "N", 0.0, 1e6,
                                 "force squeeze: a contact whose load-cell reading after the "
                                 "brake is below this is false; the approach resumes")
    squeeze_ramp: float = _spec(0.03, "s", 1e-4, 10.0,
                                "force squeeze: the current ramps from the breakaway current to "
                                "the planned trip current in this time")
    squeeze_damping: float = _spec(1.0, "", 0.0, 100.0,
                                   "force squeeze: the current loop's command is lowered by "
                                   "this times K / R times the speed estimated from the "
                                   "driver's voltage (a pure current loop leaves the rotor "
                                   "undamped on the pad: stick-slip overshoot; 1 emulates "
                                   "the back-EMF damping of a voltage drive)")
    squeeze_aim: float = _spec(0.02, "", 0.0, 0.5,
                               "force squeeze: the load-cell trip aims this fraction below "
                               "the preload (a latency the nominal rig does not know makes "
                               "it overshoot, and only a short preload can be squeezed again)")
    resistance_samples: int = _spec(5, "", 3, 100,
                                    "force squeeze: samples at half the breakaway current "
                                    "(rotor held by the screw) that measure the winding "
                                    "resistance; the first two are dropped (the current "
                                    "loop's transient through the I/O delay)")
    backstop: float = _spec(1.6, "", 1.0, 10.0,
                            "force squeeze: the current backstop, this times the planned trip "
                            "current (the envelope's weakest screw and motor need 1.52)")
    preload_tolerance: float = _spec(0.05, "", 1e-3, 1.0,
                                     "force squeeze: the preload's tolerance; one latched more "
                                     "than 80 % of it short is squeezed again, one above it is "
                                     "backed off and approached again")
    resqueezes: int = _spec(2, "", 0, 10, "force squeeze: the most squeezes again")
    learn_bounds: float = _spec(2.0, "", 1.0, 100.0,
                                "the learned force per ampere stays within [1/b, b] times the "
                                "nominal rig's")
    supply_timeout: float = _spec(0.05, "s", 1e-3, 100.0,
                                  "force squeeze: while the supply limit holds the current "
                                  "below its command the ramp waits, at most this long; then "
                                  "the force reached is latched (the stack makes up the rest)")
    winding_limit: float = _spec(155.0, "degC", -60.0, 400.0,
                                 "winding temperature (from the measured resistance) beyond "
                                 "which the winding is a fault: its insulation class (F)")
    open_fraction: float = _spec(0.1, "", 1e-4, 1.0,
                                 "a motor start whose current stays below this fraction of U/R "
                                 "(nominal R) for 5 samples is an open winding")
    tare: bool = _spec(True, "", None, None,
                       "tare the load cell while released: the mean reading is its zero")
    tare_limit: float = _spec(500.0, "N", 0.0, 1e6,
                              "the load cell is tared while released; a zero reading further "
                              "from 0 than this is a load-cell fault")
    squeeze_margin: float = _spec(0.05, "", 1e-3, 1.0,
                                  "squeeze voltage = (1 + margin) R I_lim: the stall current "
                                  "alone cannot exceed the trip current by more")
    squeeze_time: float = _spec(0.015, "s", 1e-5, 10.0,
                                "time constant of the squeeze-voltage ramp")
    false_contact_ramps: float = _spec(5.0, "", 1.0, 1e3,
                                       "a squeeze whose current is still below the stall level "
                                       "after this many squeeze_time is a false contact")
    settle_time: float = _spec(0.02, "s", 0.0, 10.0,
                               "wait after the trip; the preload is measured over its end")
    preload_samples: int = _spec(5, "", 1, 10000,
                                 "load-cell samples averaged at the end of the settle: the "
                                 "measured preload")
    max_travel: float = _spec(4.0e-3, "m", 1e-5, 0.1,
                              "estimated travel without contact that is a fault (the "
                              "largest gap with a worn lining, 3.5 mm, and 0.5 mm for the "
                              "estimate)")
    stroke_timeout: float = _spec(1.0, "s", 1e-3, 100.0,
                                  "stroke phase longer than this is a fault")
    stall_fraction: float = _spec(0.5, "", 1e-3, 10.0,
                                  "current above this fraction of I_lim counts as stalling")
    stall_time: float = _spec(0.1, "s", 1e-3, 100.0,
                              "longest stall the motor may bear")
    current_range: float = _spec(30.0, "A", 1e-3, 1e4,
                                 "current-sensor range: readings beyond are a fault")
    force_min: float = _spec(-1000.0, "N", -1e6, 1e6,
                             "load-cell readings below this are a fault")
    force_max: float = _spec(15000.0, "N", -1e6, 1e7,
                             "load-cell readings above this are a fault")
    force_rate: float = _spec(100e3, "N/s", 1.0, 1e9,
                              "the force reference moves to a new target at this rate")
    engaged_band: float = _spec(0.02, "", 1e-4, 1.0,
                                "engaged when the force is within this fraction of the target")
    engaged_samples: int = _spec(10, "", 1, 10000,
                                 "consecutive samples in the band before HOLD")
    piezo_rest_voltage: float = _spec(0.0, "V", -1e4, 1e4, "stack voltage at rest")
    unload_margin: float = _spec(0.01, "s", 0.0, 10.0,
                                 "wait beyond the stack's swing to rest at the slew rate before "
                                 "the motor backs off")
    release_voltage: float = _spec(24.0, "V", 0.01, 1e3, "motor voltage backing off")
    home_gap: float = _spec(2.5e-3, "m", 1e-5, 0.1,
                            "release backs the nut off this far from the contact point")
    relatch_back_off: float = _spec(0.3e-3, "m", 1e-5, 0.1,
                                    "a relatch (Supervisor.relatch: another preload without "
                                    "going home) backs the nut off this far")
    relatch_voltage: float = _spec(3.0, "V", 0.01, 1e3,
                                   "motor voltage of a relatch's approach (slow: its impact "
                                   "must stay below a small preload)")

    def _check_consistency(self) -> None:
        if not self.force_min < self.force_max:
            raise ParameterError(
                f"supervisor.force_min = {self.force_min!r} must be below "
                f"supervisor.force_max = {self.force_max!r}")
        if not self.fast_travel < self.max_travel:
            raise ParameterError(
                f"supervisor.fast_travel = {self.fast_travel!r} must be below "
                f"supervisor.max_travel = {self.max_travel!r}")


@dataclass(frozen=True, kw_only=True)
class SimulationParams(_Section):
    """How the plant is simulated."""

    section: ClassVar[str] = "simulation"
    plant: str = _spec("hysteretic", "", None, None,
                       "'hysteretic' (amplifier, hysteresis, noise) or "
                       "'linear' (exact ZOH of eq. 8)",
                       choices=("hysteretic", "linear"))
    substeps: int = _spec(10, "", 1, 10000, "integration substeps per control sample")
    motor_substeps: int = _spec(20, "", 1, 10000,
                                "motor integration substeps per control sample")
    seed: int = _spec(0, "", 0, 2**63 - 1, "seed of the sensor noise generators")


@dataclass(frozen=True, kw_only=True)
class VehicleParams(_Section):
    """The quarter car the brake stops (``simulate --scenario abs``) and its ABS."""

    section: ClassVar[str] = "vehicle"
    mass: float = _spec(350.0, "kg", 1.0, 1e5, "vehicle mass on the braked wheel (a quarter of "
                                               "a 1400 kg car)")
    wheel_inertia: float = _spec(1.0, "kg m^2", 1e-3, 1e3,
                                 "wheel, tyre, hub and brake disc about the axle")
    wheel_radius: float = _spec(0.30, "m", 0.05, 3.0, "tyre rolling radius (195/65 R15: 0.30 m)")
    rolling_resistance: float = _spec(0.01, "", 0.0, 0.2,
                                      "rolling-resistance coefficient (passenger tyre on "
                                      "asphalt: 0.01-0.015)")
    pad_friction: float = _spec(0.4, "", 0.01, 2.0,
                                "pad-disc friction coefficient mu_pad (0.35-0.45)")
    effective_radius: float = _spec(0.13, "m", 0.01, 2.0,
                                    "effective friction radius r_eff of the disc: brake "
                                    "torque 2 mu_pad F r_eff (two faces)")
    tyre: str = _spec("burckhardt", "", None, None,
                      "tyre friction model: 'burckhardt' (mu(s) = c1 (1 - exp(-c2 s)) - c3 s) "
                      "or 'pacejka' (the magic formula)", choices=("burckhardt", "pacejka"))
    mu_jump_time: float = _spec(1.0, "s", 0.0, 100.0,
                                "road 'mu-jump': dry asphalt until this time after the brake "
                                "command, ice after it")
    abs_target_slip: float = _spec(0.14, "", 0.01, 0.9,
                                   "the slip the ABS holds (tuned on the training roads, "
                                   "docs/application.md)")
    abs_bandwidth: float = _spec(60.0, "rad/s", 0.1, 1e4,
                                 "the slip loop's crossover: the PI's gains are scheduled on "
                                 "the vehicle speed to keep it")
    abs_min_speed: float = _spec(2.0, "m/s", 0.0, 100.0,
                                 "below this vehicle speed the ABS stops modulating and holds "
                                 "the largest force (production ABS: 5-7 km/h)")
    relatch: bool = _spec(True, "", None, None,
                          "when the wheel locks with the force at the stack's floor, latch a "
                          "lower preload centred on what the measured deceleration says the "
                          "road takes (Supervisor.relatch)")
    substeps: int = _spec(20, "", 1, 10000, "vehicle integration substeps per control sample")


@dataclass(frozen=True, kw_only=True)
class LaunchParams(_Section):
    """The engine, clutch and driveline of a launch (``simulate --scenario clutch-launch``)."""

    section: ClassVar[str] = "launch"
    engine_inertia: float = _spec(0.2, "kg m^2", 1e-3, 100.0, "engine and flywheel")
    max_torque: float = _spec(200.0, "N m", 1.0, 1e4, "full-load torque at its peak speed")
    peak_speed: float = _spec(314.0, "rad/s", 10.0, 2000.0,
                              "speed of the full-load torque peak (3000 rpm); the curve is "
                              "max_torque (1 - ((w - peak_speed) / peak_speed)^2), at least "
                              "20 % of it")
    idle_speed: float = _spec(83.8, "rad/s", 1.0, 1000.0, "idle speed (800 rpm)")
    stall_speed: float = _spec(52.4, "rad/s", 0.0, 1000.0,
                               "below this (500 rpm) the engine has stalled")
    launch_speed: float = _spec(157.0, "rad/s", 1.0, 2000.0,
                                "engine speed the ECU holds while the clutch slips (1500 rpm)")
    governor_gain: float = _spec(5.0, "N m s/rad", 0.0, 1e4,
                                 "engine-speed governor (idle and launch): proportional gain")
    governor_integral: float = _spec(50.0, "N m/rad", 0.0, 1e5,
                                     "engine-speed governor: integral gain")
    clutch_friction: float = _spec(0.3, "", 0.01, 2.0,
                                   "facing friction coefficient mu (dry organic: 0.25-0.35)")
    mean_radius: float = _spec(0.10, "m", 0.01, 1.0, "mean friction radius r_m")
    faces: int = _spec(2, "", 1, 100, "friction faces z (single dry plate: 2)")
    gear_ratio: float = _spec(13.0, "", 0.1, 100.0,
                              "first gear times final drive (3.5 x 3.7)")
    driveline_inertia: float = _spec(0.05, "kg m^2", 0.0, 100.0,
                                     "clutch disc and gearbox input, at the clutch")
    wheel_inertia: float = _spec(4.0, "kg m^2", 0.0, 1000.0, "the four wheels, at the axle")
    vehicle_mass: float = _spec(1400.0, "kg", 1.0, 1e5, "the car")
    wheel_radius: float = _spec(0.30, "m", 0.05, 3.0, "tyre rolling radius")
    rolling_resistance: float = _spec(0.012, "", 0.0, 0.2, "rolling-resistance coefficient")
    drag_area: float = _spec(0.7, "m^2", 0.0, 100.0, "C_d A")
    air_density: float = _spec(1.2, "kg/m^3", 0.0, 10.0, "air density")
    launch_time: float = _spec(1.0, "s", 0.05, 100.0,
                               "the slip the launch controller plans to close in this time "
                               "after the hand-over")
    slip_gain: float = _spec(1.0, "N m s/rad", 0.0, 1e4,
                             "launch controller: clutch torque per rad/s of slip-speed error")
    substeps: int = _spec(20, "", 1, 10000, "driveline integration substeps per sample")


@dataclass(frozen=True, kw_only=True)
class ExperimentParams(_Section):
    """Force levels of the built-in experiments, scaled to the actuator's class."""

    section: ClassVar[str] = "experiments"
    force_offset: float = _spec(0.0, "N", -1e6, 1e6,
                                "the reference forces of the report, compare, tune, the "
                                "training set and simulate's defaults are the paper's "
                                "(clutch) levels F mapped to force_offset + force_scale F "
                                "(a 3 +- 1 kN sine becomes (force_offset + 3 force_scale) "
                                "+- force_scale kN); a single run with its levels given is "
                                "not affected")
    force_scale: float = _spec(1.0, "", 1e-3, 1e3,
                               "scale of the map of force_offset (1 and 0 N: the paper's "
                               "levels)")
    engage_target: float = _spec(4000.0, "N", 1.0, 1e7,
                                 "clamp force of the report's engagement experiments")

    def force(self, level: float) -> float:
        """The paper's (clutch) force ``level`` [N] mapped to this actuator [N].

        Parameters
        ----------
        level : float
            A force of the paper's experiments [N].
        """
        return self.force_offset + self.force_scale * level

    def span(self, amplitude: float) -> float:
        """A paper force difference or amplitude [N] mapped to this actuator [N].

        Parameters
        ----------
        amplitude : float
            A paper force difference or amplitude [N].
        """
        return self.force_scale * amplitude


@dataclass(frozen=True, kw_only=True)
class RigParams:
    """The whole simulated rig: every section, with the paper's rig as default."""

    piezo: PiezoParams = field(default_factory=PiezoParams)
    load: LoadParams = field(default_factory=LoadParams)
    motor: MotorParams = field(default_factory=MotorParams)
    screw: ScrewParams = field(default_factory=ScrewParams)
    hysteresis: HysteresisParams = field(default_factory=HysteresisParams)
    amplifier: AmplifierParams = field(default_factory=AmplifierParams)
    sensor: SensorParams = field(default_factory=SensorParams)
    controller: ControllerParams = field(default_factory=ControllerParams)
    supervisor: SupervisorParams = field(default_factory=SupervisorParams)
    simulation: SimulationParams = field(default_factory=SimulationParams)
    timing: TimingParams = field(default_factory=TimingParams)
    thermal: ThermalParams = field(default_factory=ThermalParams)
    experiments: ExperimentParams = field(default_factory=ExperimentParams)
    vehicle: VehicleParams = field(default_factory=VehicleParams)
    launch: LaunchParams = field(default_factory=LaunchParams)

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            section = _SECTIONS[f.name]
            if not isinstance(getattr(self, f.name), section):
                raise ParameterError(f"RigParams({f.name}={shown(getattr(self, f.name))}): "
                                     f"expected a {section.__name__}")

    # --- derived quantities -------------------------------------------------
    @property
    def free_extension_per_state(self) -> float:
        """Stack free extension per unit of the state x of eq. (8) [m/m]: u_max gives the
        free stroke (at the stack's temperature)."""
        return self.piezo.effective_free_stroke / (self.static_gain * self.piezo.u_max)

    @property
    def static_gain(self) -> float:
        """Static displacement per volt of eq. (8), beta / wn^2 [m/V]."""
        return self.piezo.beta / self.piezo.wn**2

    @property
    def stack_stiffness(self) -> float:
        """Stack stiffness K_p = F_bl / x_max [N/m] (section 'Piezoelectric actuator model').

        Temperature scales F_bl and x_max alike, so K_p does not change with it."""
        return self.piezo.blocked_force / self.piezo.free_stroke

    @property
    def force_per_volt(self) -> float:
        """Static force per volt above the preload [N/V].

        ``series``: eq. (3), F_eq = F_bl(U) K_b / (K_b + K_p) with F_bl(U) = F_bl U / u_max.
        ``blocked``: F_bl / u_max. F_bl at the stack's temperature, K_b with the pad's wear.
        """
        f_bl_per_volt = self.piezo.effective_blocked_force / self.piezo.u_max
        if self.load.output_map == "blocked":
            return f_bl_per_volt
        kb, kp = self.load.effective_pad_stiffness, self.stack_stiffness
        return f_bl_per_volt * kb / (kb + kp)

    @property
    def force_per_displacement(self) -> float:
        """Output map K_F: force = preload + K_F * x, x the state of eq. (8) [N/m]."""
        return self.force_per_volt / self.static_gain

    @property
    def slew_rate(self) -> float:
        """Amplifier output slew-rate limit, current_limit / capacitance [V/s] (the
        capacitance at the stack's temperature)."""
        return self.amplifier.current_limit / self.piezo.effective_capacitance

    # --- variation and I/O --------------------------------------------------
    def replace_dotted(self, values: dict[str, Any]) -> RigParams:
        """A copy with values replaced by dotted key (``"controller.lam"``), validated.

        Plain values rebuild only the sections they change (each section and the rig
        validated as on construction); a value given as text with a unit (``"2.5 mm"``)
        goes through :func:`from_dict`, which parses it.

        Parameters
        ----------
        values : dict
            Dotted key -> value.
        """
        tree: dict[str, Any] = {}
        for dotted, value in values.items():
            if isinstance(value, str):
                return self._replace_dotted_parsed(values)
            node = tree
            *path, last = dotted.split(".")
            for part in path:
                node = node.setdefault(part, {})
                if not isinstance(node, dict):
                    raise ParameterError(f"unknown parameter {dotted!r}")
            if isinstance(node.get(last), dict):
                raise ParameterError(f"unknown parameter {dotted!r}")
            node[last] = value
        return _replaced(self, tree, "")  # type: ignore[no-any-return]

    def _replace_dotted_parsed(self, values: dict[str, Any]) -> RigParams:
        """:meth:`replace_dotted` through :func:`from_dict` (parses text with units)."""
        data = to_dict(self)
        for dotted, value in values.items():
            node = data
            *path, last = dotted.split(".")
            for part in path:
                if not isinstance(node.get(part), dict):
                    raise ParameterError(f"unknown parameter {dotted!r}")
                node = node[part]
            if last not in node or isinstance(node[last], dict):
                raise ParameterError(f"unknown parameter {dotted!r}")
            node[last] = value
        return from_dict(data)


def _replaced(obj: Any, tree: dict[str, Any], where: str) -> Any:
    """``obj`` (a parameter dataclass) with the values of the nested ``tree`` replaced."""
    names = {f.name for f in dataclasses.fields(obj)}
    changes: dict[str, Any] = {}
    for key, value in tree.items():
        dotted = f"{where}.{key}" if where else key
        if key not in names:
            raise ParameterError(f"unknown parameter {dotted!r}")
        current = getattr(obj, key)
        if isinstance(value, dict):
            if not dataclasses.is_dataclass(current):
                raise ParameterError(f"unknown parameter {dotted!r}")
            changes[key] = _replaced(current, value, dotted)
        elif dataclasses.is_dataclass(current):
            raise ParameterError(f"unknown parameter {dotted!r}")
        else:
            changes[key] = value
    return dataclasses.replace(obj, **changes)


_SECTIONS: dict[str, type] = {
    "piezo": PiezoParams,
    "load": LoadParams,
    "motor": MotorParams,
    "screw": ScrewParams,
    "hysteresis": HysteresisParams,
    "amplifier": AmplifierParams,
    "sensor": SensorParams,
    "controller": ControllerParams,
    "supervisor": SupervisorParams,
    "simulation": SimulationParams,
    "timing": TimingParams,
    "thermal": ThermalParams,
    "experiments": ExperimentParams,
    "vehicle": VehicleParams,
    "launch": LaunchParams,
}


def _parameters_section(cls: type, where: str) -> str:
    """The numpydoc Parameters section of a section class, from its fields' specs (the one
    place each parameter's doc, unit and range are written)."""
    lines = ["", "", "    Parameters", "    ----------"]
    for f in dataclasses.fields(cls):
        kind = f.type if isinstance(f.type, str) else f.type.__name__
        if f.metadata:
            doc = f.metadata["doc"]
            accepted = "true or false" if kind == "bool" else _range_text(f.metadata)
            text = f"{doc[:1].upper()}{doc[1:]}; accepted {accepted}."
        else:
            text = f"The ``{where}{f.name}`` section."
        lines.append(f"    {f.name} : {kind}")
        lines.extend("        " + part for part in _wrap(text))
    return "\n".join(lines) + "\n    "


def _wrap(text: str, width: int = 80) -> list[str]:
    import textwrap

    return textwrap.wrap(text, width) or [""]


def _document(cls: type, where: str) -> None:
    """Append the generated Parameters section to ``cls``'s docstring (and its nested
    sections' to theirs), unless it has one."""
    doc = (cls.__doc__ or "").rstrip()
    if "\n    Parameters\n" not in doc:
        cls.__doc__ = doc + _parameters_section(cls, where)
    for f in dataclasses.fields(cls):
        nested = f.default_factory  # a nested section's class
        if not f.metadata and isinstance(nested, type) and dataclasses.is_dataclass(nested):
            _document(nested, f"{where}{f.name}.")


for _name, _cls in _SECTIONS.items():
    _document(_cls, f"{_name}.")
_document(RigParams, "")


def truth_of(nominal: RigParams, truth: RigParams | None, alias: RigParams | None,
             alias_name: str) -> RigParams:
    """The simulated truth of a run: ``truth`` (the one name every runner takes), or the
    runner's older keyword ``alias_name`` (``true_rig``, ``plant_rig``; kept for scripts
    that use them), or -- neither given -- the nominal rig itself."""
    if truth is not None and alias is not None and truth is not alias:
        raise ParameterError(f"truth and {alias_name} name the same rig: give one of them")
    chosen = truth if truth is not None else alias
    return nominal if chosen is None else chosen


def check_dotted(key: str, value: Any) -> None:
    """Check one dotted key's value (``"piezo.wn"``) against its own type and range -- not
    against its section's cross-field rules; :class:`ParameterError` naming it otherwise."""
    *path, name = key.split(".")
    cls: Any = RigParams
    for part in path:
        fields = {f.name: f for f in dataclasses.fields(cls)}
        factory = fields[part].default_factory if part in fields else dataclasses.MISSING
        if factory is dataclasses.MISSING:
            raise ParameterError(f"unknown parameter {key!r}")
        cls = type(factory())
    fields = {f.name: f for f in dataclasses.fields(cls)}
    if name not in fields or not fields[name].metadata:
        raise ParameterError(f"unknown parameter {key!r}")
    _check_value(".".join(path), fields[name], value)


def to_dict(obj: Any) -> dict[str, Any]:
    """Parameters as a nested dict of plain values (SI), the TOML layout."""
    out: dict[str, Any] = {}
    for f in dataclasses.fields(obj):
        value = getattr(obj, f.name)
        out[f.name] = to_dict(value) if dataclasses.is_dataclass(value) else value
    return out


def _build(cls: type, data: dict[str, Any], where: str) -> Any:
    if not isinstance(data, dict):
        raise ParameterError(f"[{where}] must be a table of keys, got {data!r}")
    names = {f.name: f for f in dataclasses.fields(cls)}
    kwargs: dict[str, Any] = {}
    for key, value in data.items():
        dotted = f"{where}.{key}" if where else key
        if key not in names:
            raise ParameterError(
                f"unknown parameter {dotted!r}; accepted keys in [{where or 'top level'}]: "
                + ", ".join(names))
        f = names[key]
        sub = f.default_factory() if f.default_factory is not dataclasses.MISSING else None
        if dataclasses.is_dataclass(sub):
            kwargs[key] = _build(type(sub), value, dotted)
            continue
        meta = f.metadata
        if isinstance(value, str) and meta.get("choices") is None:
            parsed = parse_quantity(value, meta["unit"])
            if parsed is None:
                raise ParameterError(
                    f"{dotted} = {value!r}: not a number with an accepted unit "
                    f"({accepted_units(meta['unit']) if meta['unit'] else 'dimensionless'}); "
                    f"accepted range {_range_text(meta)}")
            value = parsed[0]
            if f.type in ("int", int) and float(value).is_integer():
                value = int(value)
        kwargs[key] = value
    return cls(**kwargs)


def from_dict(data: dict[str, Any]) -> RigParams:
    """Build validated :class:`RigParams` from a nested dict (the TOML layout).

    Missing keys take their defaults; unknown keys raise :class:`ParameterError`.
    """
    if not isinstance(data, dict):
        raise ParameterError(f"rig parameters must be a table, got {data!r}")
    for key in data:
        if key not in _SECTIONS:
            raise ParameterError(
                f"unknown section [{key}]; accepted sections: " + ", ".join(_SECTIONS))
    return RigParams(**{k: _build(_SECTIONS[k], v, k) for k, v in data.items()})


def loads_toml(text: str, source: str = "<string>") -> RigParams:
    """Parse rig parameters from TOML text.

    Parameters
    ----------
    text : str
        The TOML text.
    source : str
        Its name in error messages.
    """
    return from_dict(parse_toml(text, source, ParameterError))


def load_toml(path: str | Path) -> RigParams:
    """Read rig parameters from a TOML file (see ``twostage params``).

    Parameters
    ----------
    path : str or Path
        The file.
    """
    path = Path(path)
    return loads_toml(read_text(path, ParameterError), str(path))


def _toml_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return f'"{value}"'
    if isinstance(value, int):
        return str(value)
    return repr(float(value))


def _dump_section(obj: Any, name: str, lines: list[str]) -> None:
    doc = (type(obj).__doc__ or "").strip().splitlines()[0]
    lines += ["", f"[{name}]", f"# {doc}"]
    nested = []
    for f in dataclasses.fields(obj):
        value = getattr(obj, f.name)
        if dataclasses.is_dataclass(value):
            nested.append((f.name, value))
            continue
        meta = f.metadata
        unit = f"[{meta['unit']}] " if meta["unit"] else ""
        lines.append(f"{f.name} = {_toml_value(value)}  # {unit}{meta['doc']}; "
                     f"accepted {_range_text(meta)}")
    for sub_name, sub in nested:
        _dump_section(sub, f"{name}.{sub_name}", lines)


def dumps_toml(rig: RigParams) -> str:
    """The full parameter set as commented TOML; :func:`loads_toml` reads it back.

    Parameters
    ----------
    rig : RigParams
        The parameters.
    """
    lines = [
        "# twostage rig parameters. SI units; a value may also be written with a unit,",
        '# e.g. preload = "1.25 kN". Every key is optional: missing keys take these defaults.',
    ]
    for f in dataclasses.fields(rig):
        _dump_section(getattr(rig, f.name), f.name, lines)
    return "\n".join(lines) + "\n"


def inert_reason(rig: RigParams, key: str) -> tuple[str, tuple[str, ...]] | None:
    """Why the dotted ``key`` cannot change any output of ``rig``, and the keys that would
    let it act (empty: nothing does); None when it can act.

    ``piezo.beta`` never acts: forces are ``preload + K_F x`` with ``K_F = force_per_volt
    wn^2 / beta`` and ``x`` proportional to beta, so it cancels out of every force.
    """
    if key == "piezo.beta":
        return ("piezo.beta cancels out of every force (F = preload + K_F x, K_F = "
                "force_per_volt wn^2 / beta, x proportional to beta): change "
                "piezo.blocked_force or load.pad_stiffness for the force per volt, piezo.wn "
                "and piezo.zeta for the dynamics", ())
    h = rig.hysteresis
    rules: tuple[tuple[str, bool, str, str], ...] = (
        ("hysteresis.bouc_wen.", h.model != "bouc-wen", "hysteresis.model",
         f"hysteresis.model = {h.model!r}"),
        ("hysteresis.prandtl_ishlinskii.", h.model != "prandtl-ishlinskii", "hysteresis.model",
         f"hysteresis.model = {h.model!r}"),
        ("hysteresis.preisach.", h.model != "preisach", "hysteresis.model",
         f"hysteresis.model = {h.model!r}"),
        ("hysteresis.creep.tau_min", h.creep.gamma == 0.0, "hysteresis.creep.gamma",
         "hysteresis.creep.gamma = 0 (no creep)"),
        ("hysteresis.creep.decades", h.creep.gamma == 0.0, "hysteresis.creep.gamma",
         "hysteresis.creep.gamma = 0 (no creep)"),
        ("sensor.adc_range", rig.sensor.adc_bits == 0, "sensor.adc_bits",
         "sensor.adc_bits = 0 (no ADC)"),
        ("thermal.ambient_temperature", not rig.thermal.model, "thermal.model",
         "thermal.model = false"),
        ("thermal.thermal_resistance", not rig.thermal.model, "thermal.model",
         "thermal.model = false"),
        ("thermal.time_constant", not rig.thermal.model, "thermal.model",
         "thermal.model = false"),
    )
    for prefix, inert, enabler, because in rules:
        if key.startswith(prefix) and inert:
            return f"{key} has no effect while {because}", (enabler,)
    return None


def inert_notes(rig: RigParams, keys: Mapping[str, Any] | tuple[str, ...]) -> list[str]:
    """One note per key of ``keys`` that cannot act on ``rig`` (see :func:`inert_reason`)."""
    notes = []
    for key in keys:
        why = inert_reason(rig, key)
        # piezo.beta at its default, or set with piezo.wn (a model fitted as a whole, as
        # twostage identify writes it: there beta is the displacement per volt the
        # displacement sensor measured), is no knob turned in vain
        if why is not None and not (key == "piezo.beta" and (
                (isinstance(keys, Mapping) and keys[key] == PiezoParams().beta)
                or "piezo.wn" in keys)):
            notes.append(why[0])
    return notes
