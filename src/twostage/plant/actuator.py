"""The whole two-stage actuator: motor, gear, lead screw, nut, stack, pad and rotor.

:class:`TwoStagePlant` is the simulated rig of an engagement. Each control
sample it takes a motor voltage and a stack voltage command and integrates

- the DC motor of eq. (1)-(2) exactly over ``simulation.motor_substeps``
  substeps (zero-order hold of the voltage and of the load torque ``T_L`` over
  a substep), with the lead screw's friction as a stick-slip law: the screw
  holds (``omega = 0``) while the motor torque ``K i`` lies between the
  backward and forward load torques of :meth:`ScrewModel.motor_torques`, so a
  self-locking screw holds any load with the motor off;
- the force phase of eq. (8) (:class:`~twostage.plant.HystereticPlant`:
  amplifier, hysteresis, dynamics), whose state ``x`` is the stack's free
  extension scaled so that ``u_max`` gives the free stroke;
- the clamp force from the series law of :class:`ContactLoad` at the nut
  position and the stack extension.

It measures what the rig measures: the motor current and the load cell
(noise is added by the caller). It also keeps the truth a test needs: the
first-touch time, the energy flows and the nut position.
"""

from __future__ import annotations

import math

import numpy as np

from ..linear import expm
from ..params import RigParams
from .piezo import HystereticPlant
from .stroke import ContactLoad, MotorModel, ScrewModel


class TwoStagePlant:
    """Motor, self-locking screw, stack and pad contact, at rest at home.

    Parameters
    ----------
    rig
        the true rig (its values, including ``load.gap``, are the truth)

    Attributes
    ----------
    current
        motor current i [A]
    speed
        motor speed omega [rad/s]
    angle
        motor angle theta from home [rad]
    stuck
        True while the screw's static friction holds the rotor
    touch_time
        time of first pad-rotor contact [s], or None
    energy
        accumulated energy flows [J]: ``supply`` (int U i), ``copper``
        (int R i^2), ``viscous`` (int f_r omega^2), ``screw`` (int T_L omega,
        the work into gear and screw)
    """

    def __init__(self, rig: RigParams) -> None:
        self.rig = rig
        self.dt = rig.controller.dt
        self.screw = ScrewModel.from_rig(rig)
        self.load = ContactLoad.from_rig(rig)
        self.piezo = HystereticPlant(rig)
        self.substeps = rig.simulation.motor_substeps
        self.h = self.dt / self.substeps
        self.current_limit = rig.motor.driver_current_limit
        self._seized = rig.screw.seized  # a seized thread: the rotor never breaks away
        self._build_motor(rig.thermal.winding_temperature)
        # x of eq. (8) -> stack free extension: u_max gives the free stroke.
        self._x_to_free = rig.free_extension_per_state
        self.reset()

    def _build_motor(self, temperature: float) -> None:
        """The motor at winding ``temperature`` [degC] and its exact one-substep maps."""
        self.motor = MotorModel.from_rig(self.rig, temperature)
        self._motor_temperature = temperature
        phi, gam, self._stuck_a = motor_maps(self.motor, self.h)
        self._phi, self._gam = phi.tolist(), gam.tolist()

    def reset(self) -> None:
        """At home, at rest, no current, stack at 0 V, the winding at its initial temperature."""
        if self._motor_temperature != self.rig.thermal.winding_temperature:
            self._build_motor(self.rig.thermal.winding_temperature)
        self.temperature = self.rig.thermal.winding_temperature
        self.current = 0.0
        self.speed = 0.0
        self.angle = 0.0
        self.stuck = True
        self.time = 0.0
        self.touch_time: float | None = None
        self.piezo.reset()
        self._d = 0.0
        self.energy = {"supply": 0.0, "copper": 0.0, "viscous": 0.0, "screw": 0.0}
        #: mean motor voltage the driver applied over the last sample [V]
        self.applied_voltage = 0.0
        #: the driver's supply at the end of the last sample [V]
        self.bus_voltage = self.rig.motor.bus_voltage(0.0)
        #: the board net's power-good signal; after :meth:`lose_power` the driver runs on
        #: the reserve (``motor.reserve_capacitance``) and the stack's amplifier discharges it
        self.power_good = True
        self.power_loss_time: float | None = None
        self._reserve_energy = self._reserve_full = 0.0
        self._update_force()

    def lose_power(self) -> None:
        """The board net is lost from now: the driver's supply is the reserve capacitor,
        charged to the supply (``1/2 C U^2``), drained by the motor's ``U i`` and the
        electronics' ``motor.reserve_load`` (a regenerating motor charges it); the stack's
        amplifier, unpowered, discharges the stack to 0 V at its slew rate."""
        if not self.power_good:
            return
        m = self.rig.motor
        self.power_good = False
        self.power_loss_time = self.time
        self._reserve_full = 0.5 * m.reserve_capacitance * m.supply_voltage ** 2
        self._reserve_energy = self._reserve_full
        self.bus_voltage = self._reserve_voltage()

    def _reserve_voltage(self) -> float:
        c = self.rig.motor.reserve_capacitance
        return math.sqrt(2.0 * self._reserve_energy / c) if c > 0.0 else 0.0

    # --- what the rig measures and what a test may look at --------------------
    @property
    def position(self) -> float:
        """Nut position from home [m]."""
        return self.angle * self.screw.travel_per_rad

    @property
    def gap(self) -> float:
        """Pad-rotor clearance [m] (negative: the pad is compressed by that much)."""
        return self.load.gap - self.position - self.x_free

    @property
    def x_free(self) -> float:
        """Free extension of the stack [m]."""
        return self.piezo.state[0] * self._x_to_free

    @property
    def force(self) -> float:
        """Clamp force on the rotor, what the load cell reads [N]."""
        return self._force

    @property
    def piezo_voltage(self) -> float:
        """Voltage on the stack [V]."""
        return self.piezo.voltage

    @property
    def kinetic_energy(self) -> float:
        """Rotor kinetic energy 1/2 J omega^2 [J]."""
        return 0.5 * self.motor.J * self.speed**2

    @property
    def magnetic_energy(self) -> float:
        """Armature magnetic energy 1/2 L i^2 [J]."""
        return 0.5 * self.motor.L * self.current**2

    @property
    def elastic_energy(self) -> float:
        """Energy in the return spring, stack and pad, from home [J]."""
        return self.load.potential(self.position, self.x_free)

    def _update_force(self) -> None:
        e = self.position + self.x_free - self.load.gap
        self._d = self.load.compression(e, self._d)
        self._force = self.load.pad_force_of_compression(self._d)

    # --- integration ---------------------------------------------------------
    def advance(self, motor_voltage: float, piezo_voltage: float,
                before: tuple[float, float] | None = None, fraction: float = 0.0, *,
                current_mode: bool = False, before_current_mode: bool | None = None) -> None:
        """Hold both commands for one control sample; with ``before`` (motor, stack),
        hold those for the first ``fraction`` of it (a delayed command, switched at the
        nearest substep).

        The motor command is a voltage [V] (``current_mode`` False, the paper's eq. 2), or
        with ``current_mode`` a current [A] that the driver's current loop regulates: within
        each substep it sets the voltage that brings ``i`` to the command at the substep's
        end, within the supply (``before_current_mode``: the mode of ``before``, default
        ``current_mode``). A voltage command is clipped to the supply too. The supply is
        ``motor.supply_voltage``, or ``motor.sag_voltage`` during a sag
        (:meth:`~twostage.params.MotorParams.bus_voltage`). The driver's current limit
        (``motor.driver_current_limit``) regulates the voltage of a voltage command within a
        substep, in either direction, so that |i| stays at the limit (a current-regulated
        H-bridge; the regulated voltage holds for the rest of the sample), and caps a current
        command. :attr:`applied_voltage` is the mean voltage the driver applied over the
        sample and :attr:`bus_voltage` its supply at the sample's end: what a driver reports."""
        if not self.power_good:  # the amplifier unpowered: the stack to 0 V
            piezo_voltage = 0.0
            before = None if before is None else (before[0], 0.0)
        switch = 0 if before is None else int(round(fraction * self.substeps))
        if switch:
            assert before is not None
            self.piezo.advance(piezo_voltage, before[1], fraction)
        else:
            self.piezo.advance(piezo_voltage)
        (p00, p01, p02), (p10, p11, p12), (p20, p21, p22) = self._phi
        (gu0, gt0), (gu1, gt1), (gu2, gt2) = self._gam
        R, K, f_r = self.motor.R, self.motor.K, self.motor.f_r
        h, travel = self.h, self.screw.travel_per_rad
        x_free, gap = self.x_free, self.load.gap
        a = self._stuck_a
        limit, motor = self.current_limit, self.rig.motor
        sagging = motor.sag_voltage > 0.0 and self.power_good
        supply = motor.bus_voltage(self.time) if self.power_good else self.bus_voltage
        supply_before = self.energy["supply"]
        command, mode = float(motor_voltage), bool(current_mode)
        if switch:
            assert before is not None
            command, mode = float(before[0]), (mode if before_current_mode is None
                                               else bool(before_current_mode))
        if mode and limit > 0.0:
            command = _within(command, limit)
        U = command if mode else _within(command, supply)
        u_sum = 0.0
        copper_before = self.energy["copper"]
        idle = not switch and self.stuck and command == 0.0 and abs(self.current) < 1e-9
        for j in range(0 if idle else self.substeps):
            if switch and j == switch:
                command, mode = float(motor_voltage), bool(current_mode)
                if mode and limit > 0.0:
                    command = _within(command, limit)
                U = command
            if sagging:
                supply = motor.bus_voltage(self.time + j * h)
            if not mode:
                U = _within(U, supply)
            i0, w0, th0 = self.current, self.speed, self.angle
            if self.stuck and command == 0.0 and abs(i0) < 1e-9:
                self.current = 0.0  # held and de-energised: nothing moves
                if mode:
                    U = 0.0
                continue
            f_ax = self._force + self.load.spring(th0 * travel)
            t_fwd, t_bwd = self.screw.motor_torques(f_ax)
            if self.stuck:
                # Held if the motor torque stays within the friction band over the substep.
                if mode:  # the current loop: i1 = command, within the supply
                    U = _within((command - a * i0) * R / (1.0 - a), supply)
                i1 = a * i0 + (1.0 - a) * U / R
                if not mode and limit > 0.0 and abs(i1) > limit:  # |i| held at the limit
                    U = _within((math.copysign(limit, i1) - a * i0) * R / (1.0 - a), supply)
                    i1 = a * i0 + (1.0 - a) * U / R
                if self._seized or (t_bwd <= K * i0 <= t_fwd and t_bwd <= K * i1 <= t_fwd):
                    self.energy["supply"] += h * U * 0.5 * (i0 + i1)
                    self.energy["copper"] += h * R * 0.5 * (i0 * i0 + i1 * i1)
                    self.current = i1
                    u_sum += U
                    continue
                self.stuck = False
                forward = K * i1 > t_fwd
            else:
                forward = w0 > 0.0
            t_l = t_fwd if forward else t_bwd
            i_free = p00 * i0 + p01 * w0 + p02 * th0 + gt0 * t_l
            if mode:
                U = _within((command - i_free) / gu0, supply)
            i1 = i_free + gu0 * U
            if not mode and limit > 0.0 and abs(i1) > limit:  # |i| held at the limit
                U = _within((math.copysign(limit, i1) - i_free) / gu0, supply)
                i1 = i_free + gu0 * U
            w1 = p10 * i0 + p11 * w0 + p12 * th0 + gu1 * U + gt1 * t_l
            th1 = p20 * i0 + p21 * w0 + p22 * th0 + gu2 * U + gt2 * t_l
            if (w1 < 0.0) if forward else (w1 > 0.0):
                # The speed crossed zero: friction stops the rotor within the substep.
                frac = w0 / (w0 - w1) if w0 != w1 else 0.0
                th1 = th0 + (th1 - th0) * frac if frac > 0.0 else th0
                w1 = 0.0
                self.stuck = True
            self.energy["supply"] += h * U * 0.5 * (i0 + i1)
            self.energy["copper"] += h * R * 0.5 * (i0 * i0 + i1 * i1)
            self.energy["viscous"] += h * f_r * 0.5 * (w0 * w0 + w1 * w1)
            self.energy["screw"] += t_l * (th1 - th0)
            u_sum += U
            if self.touch_time is None:
                e0 = th0 * travel + x_free - gap
                e1 = th1 * travel + x_free - gap
                if e1 > 0.0:
                    frac = -e0 / (e1 - e0) if e1 != e0 else 0.0
                    self.touch_time = self.time + (j + min(max(frac, 0.0), 1.0)) * h
            self.current, self.speed, self.angle = i1, w1, th1
            self._update_force()
        self.applied_voltage = u_sum / self.substeps
        if self.power_good:
            self.bus_voltage = motor.bus_voltage(self.time + self.dt)
        else:  # the reserve: the sample's U i and the electronics' draw
            drawn = self.energy["supply"] - supply_before + motor.reserve_load * self.dt
            self._reserve_energy = min(self._reserve_full,
                                       max(0.0, self._reserve_energy - drawn))
            self.bus_voltage = self._reserve_voltage()
        if idle:  # held and de-energised all sample long: nothing moves (as substep by substep)
            self.current = 0.0
        self.time += self.dt
        if self.touch_time is None and self.position + self.x_free > gap:
            self.touch_time = self.time  # touched by the stack's extension alone
        self._update_force()
        th = self.rig.thermal
        if th.model:  # C dT/dt = R(T) i^2 - (T - ambient) / R_th, explicit over one sample
            # the sample's copper loss as integrated substep by substep (its mean R i^2)
            heat = (self.energy["copper"] - copper_before) / self.dt * th.thermal_resistance
            self.temperature += self.dt / th.time_constant * (
                heat - (self.temperature - th.ambient_temperature))
            if abs(self.temperature - self._motor_temperature) > TEMPERATURE_STEP:
                self._build_motor(self.temperature)


def motor_maps(motor: MotorModel, h: float) -> tuple[np.ndarray, np.ndarray, float]:
    """The motor's exact maps over one substep ``h`` [s] (zero-order hold of ``[U, T_L]``):
    ``phi`` (3, 3) and ``gam`` (3, 2) on ``[i, omega, theta]``, and ``a = exp(-h R / L)``,
    the current's decay with the rotor held (``L i' = U - R i``)."""
    Ac, Bc = motor.matrices()
    M = np.zeros((5, 5))
    M[:3, :3], M[:3, 3:] = Ac, Bc
    E = expm(M * h)
    return E[:3, :3], E[:3, 3:], math.exp(-h * motor.R / motor.L)


#: The thermal model rebuilds the motor's maps when the winding moved this far [K].
TEMPERATURE_STEP = 0.5


def _within(wanted: float, bound: float) -> float:
    """``wanted`` within +-``bound``: the voltage a driver applies within its supply, or a
    current command within its limit."""
    return min(max(wanted, -bound), bound)
