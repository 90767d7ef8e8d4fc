"""The hardware's parameters: the piezo stack (eq. 8), the load, the motor and the screw,
the hysteresis, the amplifier, the sensors, the I/O timing and the thermal model (the
simulated truth is made of these)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import ClassVar

from ..errors import ParameterError
from .schema import _Section, _spec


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
    curie_temperature: float = _spec(350.0, "degC", 50.0, 1000.0,
                                     "Curie temperature of the ceramic (soft PZT about "
                                     "150-350 degC; 350: a multilayer actuator's ceramic at "
                                     "the top of that range, check the datasheet): the "
                                     "negative voltage the stack bears without depoling "
                                     "shrinks from u_min at reference_temperature to 0 V at "
                                     "half of it (depoling_voltage)")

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
    def depoling_voltage(self) -> float:
        """The most negative voltage the stack bears at its temperature without depoling
        [V]: ``u_min`` up to ``reference_temperature``, then linearly to 0 V at half the
        Curie temperature (the coercive field falls with temperature; ``../shared/RIG.md``:
        depolarisation near half the Curie temperature). The amplifier holds its output
        above it (:class:`~twostage.plant.piezo.HystereticPlant`)."""
        hot = self.temperature - self.reference_temperature
        if hot <= 0.0:
            return self.u_min
        span = 0.5 * self.curie_temperature - self.reference_temperature
        return self.u_min * max(0.0, 1.0 - hot / span) if span > 0.0 else 0.0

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
    reserve_capacitance: float = _spec(0.0, "F", 0.0, 1e3,
                                       "the release path's stored energy: a capacitor behind "
                                       "a diode on the driver's supply, charged to "
                                       "supply_voltage, that drives the release when the "
                                       "board net is lost (0: none -- the self-locking screw "
                                       "keeps the preload; docs/engagement.md, 'Power loss')")
    reserve_load: float = _spec(5.0, "W", 0.0, 1e4,
                                "what the electronics (controller, sensors, gate drive) draw "
                                "from the reserve after a power loss")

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
