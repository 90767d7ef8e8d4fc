"""Stroke-phase physics: the DC motor of eq. (1)-(2), the gear and lead screw, the load.

Three small immutable models, each built from :class:`~twostage.params.RigParams`:

- :class:`MotorModel` -- eq. (1)-(2) as a linear system in ``[i, omega, theta]``
  with inputs ``[U, T_L]``;
- :class:`ScrewModel` -- gear and self-locking trapezoidal lead screw: the
  motor-side load torque for a given axial force, in either direction, and
  the trip current that corresponds to a wanted preload;
- :class:`ContactLoad` -- return spring, gap, the stack (stiffness ``K_p``) in
  series with the stiffening pad contact ``F = k1 d + k3 d^3``.

Sign convention: the nut position ``s`` [m] is 0 at home and grows towards the
rotor; the axial load ``F_ax = F_pad + F_spring >= 0`` pushes the nut home.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..linear import Array
from ..params import RigParams


@dataclass(frozen=True, kw_only=True)
class MotorModel:
    """DC motor, eq. (1) ``J theta'' + f_r theta' + T_L = K i`` and eq. (2)
    ``L_m i' + R i + K theta' = U``.

    Attributes
    ----------
    R
        armature resistance [Ohm]
    L
        armature inductance L_m [H]
    K
        motor constant (torque per ampere = back-EMF per rad/s) [N m/A]
    J
        total inertia at the motor shaft J_total [kg m^2]
    f_r
        viscous friction [N m s]
    """

    R: float
    L: float
    K: float
    J: float
    f_r: float

    @classmethod
    def from_rig(cls, rig: RigParams, temperature: float | None = None) -> MotorModel:
        """The motor of ``rig.motor`` at the winding's temperature (``thermal``), or at
        ``temperature`` [degC]: R and K scaled by their temperature coefficients."""
        m = rig.motor
        r_scale, k_scale = rig.thermal.factor(temperature)
        return cls(R=m.resistance * r_scale, L=m.inductance, K=m.torque_constant * k_scale,
                   J=m.inertia, f_r=m.friction)

    def matrices(self) -> tuple[Array, Array]:
        """The motor of eq. (1)-(2) as ``q' = Ac q + Bc [U, T_L]``, ``q = [i, omega, theta]``.

        Returns
        -------
        Ac : (3, 3), Bc : (3, 2)
        """
        R, L, K, J, f = self.R, self.L, self.K, self.J, self.f_r
        Ac = np.array([[-R / L, -K / L, 0.0],
                       [K / J, -f / J, 0.0],
                       [0.0, 1.0, 0.0]])
        Bc = np.array([[1.0 / L, 0.0],
                       [0.0, -1.0 / J],
                       [0.0, 0.0]])
        return Ac, Bc

    @property
    def electrical_time_constant(self) -> float:
        """L / R: the current's time constant with the rotor held [s]."""
        return self.L / self.R

    @property
    def mechanical_time_constant(self) -> float:
        """J R / (K^2 + R f_r): the speed's time constant when L -> 0 [s]."""
        return self.J * self.R / (self.K**2 + self.R * self.f_r)

    def steady_speed(self, U: float, T_L: float = 0.0) -> float:
        """Steady speed of eq. (1)-(2) at voltage ``U`` and load torque ``T_L`` [rad/s]."""
        return (self.K * U - self.R * T_L) / (self.K**2 + self.R * self.f_r)


@dataclass(frozen=True, kw_only=True)
class ScrewModel:
    """Gear (ratio ``n``, efficiency ``eta_g``) and a trapezoidal lead screw.

    With lead angle ``lambda = atan(lead / (pi d_m))`` and friction angle
    ``phi = atan(mu / cos(alpha / 2))`` (``alpha`` the included thread angle),
    pushing an axial force ``F`` forward takes the screw torque
    ``F d_m / 2 tan(lambda + phi) = F lead / (2 pi eta_s)`` with
    ``eta_s = tan(lambda) / tan(lambda + phi)``; moving backward takes
    ``F d_m / 2 tan(lambda - phi)``, which is negative -- the motor must drive
    backward -- exactly when the screw is self-locking, ``lambda < phi``.

    Attributes
    ----------
    gear_ratio, gear_efficiency, lead [m], mean_diameter [m], mu, thread_angle [rad]
    """

    gear_ratio: float
    gear_efficiency: float
    lead: float
    mean_diameter: float
    mu: float
    thread_angle: float

    @classmethod
    def from_rig(cls, rig: RigParams) -> ScrewModel:
        """The gear and screw of ``rig.screw``."""
        s = rig.screw
        return cls(gear_ratio=s.gear_ratio, gear_efficiency=s.gear_efficiency, lead=s.lead,
                   mean_diameter=s.mean_diameter, mu=s.friction_coefficient,
                   thread_angle=s.thread_angle)

    @property
    def lead_angle(self) -> float:
        """lambda = atan(lead / (pi d_m)) [rad]."""
        return math.atan(self.lead / (math.pi * self.mean_diameter))

    @property
    def friction_angle(self) -> float:
        """phi = atan(mu / cos(alpha / 2)) [rad] (flank friction of a trapezoidal thread)."""
        return math.atan(self.mu / math.cos(self.thread_angle / 2.0))

    @property
    def efficiency(self) -> float:
        """Forward efficiency of the screw, tan(lambda) / tan(lambda + phi)."""
        lam, phi = self.lead_angle, self.friction_angle
        return math.tan(lam) / math.tan(lam + phi)

    @property
    def self_locking(self) -> bool:
        """True when the nut cannot drive the screw: lambda < phi."""
        return self.lead_angle < self.friction_angle

    @property
    def travel_per_rad(self) -> float:
        """Nut travel per motor radian, lead / (2 pi n) [m/rad]."""
        return self.lead / (2.0 * math.pi * self.gear_ratio)

    def screw_torque(self, force: float, forward: bool = True) -> float:
        """Torque on the screw to move the nut against the axial ``force`` [N m].

        Forward: ``F d_m/2 tan(lambda + phi)``; backward: ``F d_m/2 tan(lambda - phi)``.
        """
        angle = self.lead_angle + (self.friction_angle if forward else -self.friction_angle)
        return force * self.mean_diameter / 2.0 * math.tan(angle)

    def motor_torques(self, force: float) -> tuple[float, float]:
        """Motor-side load torques (forward, backward) for the axial ``force`` [N m].

        The gear divides a torque the motor delivers by ``n eta_g`` and multiplies
        one the load delivers by ``eta_g / n``. Between the two values the screw
        holds (static friction); with a self-locking screw the band contains 0.
        """
        n, eta = self.gear_ratio, self.gear_efficiency
        fwd = self.screw_torque(force, True)
        bwd = self.screw_torque(force, False)
        t_fwd = fwd / (n * eta) if fwd >= 0.0 else fwd * eta / n
        t_bwd = bwd / (n * eta) if bwd <= 0.0 else bwd * eta / n
        return t_fwd, t_bwd

    def trip_current(self, force: float, K: float) -> float:
        """Motor current that holds ``force`` against forward motion at stall [A].

        ``I_lim = F lead / (2 pi eta_s eta_g n K)``: the documented trip formula.
        """
        return force * self.lead / (
            2.0 * math.pi * self.efficiency * self.gear_efficiency * self.gear_ratio * K)


@dataclass(frozen=True, kw_only=True)
class ContactLoad:
    """What the nut pushes: a return spring, then (past the gap) the stack and the pad.

    The stack (stiffness ``K_p``, free extension ``x_free``) sits on the nut in
    series with the pad, whose contact with the rotor is ``F = k1 d + k3 d^3``
    for a compression ``d > 0``. With ``e = s + x_free - gap`` the approach past
    first touch, the clamp force solves ``e = d + F(d) / K_p``.

    Attributes
    ----------
    gap
        pad-rotor gap at home [m]
    k1 [N/m], k3 [N/m^3] : contact law
    stack_stiffness
        K_p [N/m]
    spring_force
        return-spring force at home [N]
    spring_rate
        return-spring rate [N/m]
    """

    gap: float
    k1: float
    k3: float
    stack_stiffness: float
    spring_force: float
    spring_rate: float

    @classmethod
    def from_rig(cls, rig: RigParams) -> ContactLoad:
        """The load of ``rig.load`` with the stack of ``rig.piezo``."""
        ld = rig.load
        k1, k3 = ld.effective_contact
        return cls(gap=ld.effective_gap, k1=k1, k3=k3,
                   stack_stiffness=rig.stack_stiffness, spring_force=ld.return_spring_force,
                   spring_rate=ld.return_spring_rate)

    def pad_force_of_compression(self, d: float) -> float:
        """The contact law, ``k1 d + k3 d^3`` for ``d > 0``, else 0 [N]."""
        return self.k1 * d + self.k3 * d**3 if d > 0.0 else 0.0

    def compression(self, e: float, guess: float | None = None) -> float:
        """Pad compression d [m] for an approach ``e`` past first touch [m].

        Solves ``d + (k1 d + k3 d^3) / K_p = e`` (:func:`solve_cubic`); ``guess``
        (the last solution) speeds it up.
        """
        if e <= 0.0:
            return 0.0
        kp = self.stack_stiffness
        return solve_cubic(1.0 + self.k1 / kp, self.k3 / kp, e, guess)

    def pad_force(self, e: float) -> float:
        """Clamp force [N] for an approach ``e`` past first touch [m]."""
        return self.pad_force_of_compression(self.compression(e))

    def spring(self, s: float) -> float:
        """Return-spring force at nut position ``s`` [N]."""
        return self.spring_force + self.spring_rate * s

    def potential(self, s: float, x_free: float = 0.0) -> float:
        """Elastic energy stored at nut position ``s`` from home [J]: spring, pad, stack.

        ``spring_force s + spring_rate s^2 / 2 + k1 d^2 / 2 + k3 d^4 / 4 + F^2 / (2 K_p)``.
        """
        d = self.compression(s + x_free - self.gap)
        F = self.pad_force_of_compression(d)
        return (self.spring_force * s + 0.5 * self.spring_rate * s * s
                + 0.5 * self.k1 * d * d + 0.25 * self.k3 * d**4
                + F * F / (2.0 * self.stack_stiffness))

    def approach_for_force(self, force: float) -> float:
        """Approach ``e`` past first touch that gives the clamp ``force`` [m]."""
        if force <= 0.0:
            return 0.0
        return solve_cubic(self.k1, self.k3, force) + force / self.stack_stiffness


def solve_cubic(c1: float, c3: float, rhs: float, guess: float | None = None) -> float:
    """The root x > 0 of ``c1 x + c3 x^3 = rhs`` (c1 > 0, c3 >= 0, rhs > 0).

    The left side is increasing and convex for x >= 0, so Newton's method
    started above the root (``min(rhs / c1, (rhs / c3)^(1/3))`` is) decreases to
    it monotonically; a ``guess`` below the root is sent above by the first step.
    """
    x = rhs / c1
    if c3 > 0.0:
        x = min(x, (rhs / c3) ** (1.0 / 3.0))
    if guess is not None and 0.0 < guess < x:
        x = guess
    for _ in range(100):
        x_new = x - (c1 * x + c3 * x**3 - rhs) / (c1 + 3.0 * c3 * x * x)
        if x_new <= 0.0:
            x_new = 0.5 * x
        if abs(x_new - x) <= 1e-15 + 1e-13 * x:
            return x_new
        x = x_new
    return x
