"""The component catalogue that ``twostage size`` searches: classes, not part numbers.

Every entry is a *class* of catalogue component, its values rounded from the makers'
data of that class (``docs/parameters.md``, "Sizing catalogue", says where each comes
from). They are what a first sizing is done against; confirm the chosen design against
the datasheet of the part you buy.

- :data:`MOTORS` -- brushed DC motors (R, L, K, rotor inertia, rated and peak current,
  thermal resistances and the winding's time constant, top speed, mass);
- :data:`GEARS` -- planetary gearheads (ratio, efficiency, inertia at the motor, mass);
- :data:`SCREWS` -- ISO trapezoidal lead screws (lead, mean and core diameter), single-
  and two-start;
- :data:`STACKS` -- multilayer piezo stacks as multiples of the paper's 12.5 kN /
  105 um / 5 uF stack (area x blocked force and capacitance, length x stroke and
  capacitance);
- :data:`AMPLIFIERS` -- high-voltage amplifiers by peak output current.
"""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True, kw_only=True)
class Motor:
    """A brushed DC motor class.

    Attributes
    ----------
    name
        catalogue key
    voltage
        nominal winding voltage [V]
    resistance
        terminal resistance R [Ohm]
    inductance
        terminal inductance L_m [H]
    torque_constant
        K [N m/A]
    inertia
        rotor inertia [kg m^2]
    no_load_current
        current at no load and nominal voltage [A] (sets the friction)
    rated_current
        largest continuous current [A]
    peak_current
        largest short-time current (stall at nominal voltage) [A]
    r_th_winding
        thermal resistance winding-housing [K/W]
    r_th_housing
        thermal resistance housing-ambient [K/W]
    tau_winding
        the winding's thermal time constant [s]
    max_speed
        largest permissible speed [rad/s]
    mass
        [kg]
    """

    name: str
    voltage: float
    resistance: float
    inductance: float
    torque_constant: float
    inertia: float
    no_load_current: float
    rated_current: float
    peak_current: float
    r_th_winding: float
    r_th_housing: float
    tau_winding: float
    max_speed: float
    mass: float

    @property
    def friction(self) -> float:
        """Viscous friction f_r from the no-load point: K i_0 / omega_0 [N m s]."""
        omega0 = (self.voltage - self.resistance * self.no_load_current) / self.torque_constant
        return self.torque_constant * self.no_load_current / omega0

    @property
    def winding_capacity(self) -> float:
        """Heat capacity of the winding, tau_w / R_th,w [J/K]."""
        return self.tau_winding / self.r_th_winding


@dataclass(frozen=True, kw_only=True)
class Gear:
    """A planetary gearhead: ``ratio`` motor turns per screw turn."""

    name: str
    ratio: float
    efficiency: float
    inertia: float  #: at the motor shaft [kg m^2]
    mass: float  #: [kg]


@dataclass(frozen=True, kw_only=True)
class Screw:
    """An ISO trapezoidal screw, 100 mm long, steel, with a bronze nut."""

    name: str
    lead: float  #: nut travel per turn [m]
    mean_diameter: float  #: d_2 [m]
    core_diameter: float  #: d_3 [m]

    LENGTH = 0.1  #: [m]
    DENSITY = 7850.0  #: steel [kg/m^3]

    @property
    def mass(self) -> float:
        """Screw and nut [kg]: the steel rod, and a bronze nut of about half its mass."""
        return 1.5 * self.DENSITY * math.pi * (self.mean_diameter / 2.0) ** 2 * self.LENGTH

    @property
    def inertia(self) -> float:
        """The rod's inertia about its axis [kg m^2]."""
        rod = self.DENSITY * math.pi * (self.mean_diameter / 2.0) ** 2 * self.LENGTH
        return 0.5 * rod * (self.mean_diameter / 2.0) ** 2

    @property
    def core_area(self) -> float:
        """Core cross-section [m^2]."""
        return math.pi * self.core_diameter**2 / 4.0


@dataclass(frozen=True, kw_only=True)
class Stack:
    """A piezo stack (at 1000 V): ``area`` and ``length`` multiples of the paper's."""

    name: str
    area: float  #: cross-section relative to the paper's stack
    length: float  #: length relative to the paper's stack

    BLOCKED = 12.5e3  #: the paper's stack: blocked force [N]
    STROKE = 105e-6  #: free stroke [m]
    CAPACITANCE = 5e-6  #: large-signal capacitance [F]
    MASS = 0.33  #: ~420 mm^2 x 100 mm of PZT at 7.8 g/cm^3 [kg]

    @property
    def blocked_force(self) -> float:
        return self.BLOCKED * self.area

    @property
    def free_stroke(self) -> float:
        return self.STROKE * self.length

    @property
    def capacitance(self) -> float:
        return self.CAPACITANCE * self.area * self.length

    @property
    def mass(self) -> float:
        return self.MASS * self.area * self.length


@dataclass(frozen=True, kw_only=True)
class Amplifier:
    """A +-1 kV class amplifier by its peak output current."""

    name: str
    current: float  #: [A]

    @property
    def mass(self) -> float:
        """A proxy: 0.3 kg of electronics and 1 kg per ampere of output stage [kg]."""
        return 0.3 + 1.0 * self.current


_RPM = 2.0 * math.pi / 60.0

#: Brushed DC motor classes (maxon RE-class values, rounded; docs/parameters.md).
MOTORS: tuple[Motor, ...] = (
    Motor(name="re30-24v", voltage=24.0, resistance=0.611, inductance=0.119e-3,
          torque_constant=0.0259, inertia=3.33e-6, no_load_current=0.085, rated_current=3.4,
          peak_current=39.3, r_th_winding=3.0, r_th_housing=6.0, tau_winding=16.0,
          max_speed=12000 * _RPM, mass=0.238),
    Motor(name="re35-30v", voltage=30.0, resistance=1.2, inductance=0.34e-3,
          torque_constant=0.0389, inertia=6.96e-6, no_load_current=0.07, rated_current=2.9,
          peak_current=25.0, r_th_winding=1.7, r_th_housing=6.2, tau_winding=40.0,
          max_speed=12000 * _RPM, mass=0.34),
    Motor(name="re40-24v", voltage=24.0, resistance=0.299, inductance=0.082e-3,
          torque_constant=0.0302, inertia=1.42e-5, no_load_current=0.137, rated_current=5.8,
          peak_current=80.0, r_th_winding=1.93, r_th_housing=4.65, tau_winding=41.6,
          max_speed=12000 * _RPM, mass=0.48),
    Motor(name="re40-48v", voltage=48.0, resistance=1.16, inductance=0.33e-3,
          torque_constant=0.0603, inertia=1.42e-5, no_load_current=0.069, rated_current=3.17,
          peak_current=41.4, r_th_winding=1.93, r_th_housing=4.65, tau_winding=41.6,
          max_speed=12000 * _RPM, mass=0.48),
    Motor(name="re50-24v", voltage=24.0, resistance=0.103, inductance=0.072e-3,
          torque_constant=0.0385, inertia=5.42e-5, no_load_current=0.24, rated_current=10.8,
          peak_current=233.0, r_th_winding=1.2, r_th_housing=2.8, tau_winding=71.0,
          max_speed=9500 * _RPM, mass=1.1),
    Motor(name="re50-48v", voltage=48.0, resistance=0.608, inductance=0.26e-3,
          torque_constant=0.0927, inertia=5.42e-5, no_load_current=0.105, rated_current=5.4,
          peak_current=79.0, r_th_winding=1.2, r_th_housing=2.8, tau_winding=71.0,
          max_speed=9500 * _RPM, mass=1.1),
)

#: Planetary gearheads (42 mm class): one stage 0.9, two 0.81, three 0.73 efficient.
GEARS: tuple[Gear, ...] = tuple(
    Gear(name=f"{ratio:g}:1", ratio=ratio, efficiency=eff, inertia=inertia, mass=mass)
    for ratio, eff, inertia, mass in (
        (3.5, 0.90, 1.5e-6, 0.26), (5.0, 0.90, 1.5e-6, 0.26), (7.0, 0.90, 1.4e-6, 0.26),
        (10.0, 0.81, 1.5e-6, 0.36), (14.0, 0.81, 1.5e-6, 0.36), (20.0, 0.81, 1.4e-6, 0.36),
        (26.0, 0.81, 1.4e-6, 0.36), (35.0, 0.73, 1.5e-6, 0.46)))

#: ISO 2904 trapezoidal screws: (lead, d_2, d_3); the two-start ones are fast but not
#: self-locking.
SCREWS: tuple[Screw, ...] = tuple(
    Screw(name=name, lead=lead * 1e-3, mean_diameter=d2 * 1e-3, core_diameter=d3 * 1e-3)
    for name, lead, d2, d3 in (
        ("Tr10x2", 2.0, 9.0, 7.5), ("Tr12x3", 3.0, 10.5, 8.5), ("Tr14x3", 3.0, 12.5, 10.5),
        ("Tr16x4", 4.0, 14.0, 11.5), ("Tr20x4", 4.0, 18.0, 15.5), ("Tr24x5", 5.0, 21.5, 18.5),
        ("Tr12x6(P3)", 6.0, 10.5, 8.5), ("Tr16x8(P4)", 8.0, 14.0, 11.5)))

#: Piezo stacks as multiples (area, length) of the paper's.
STACKS: tuple[Stack, ...] = tuple(
    Stack(name=f"{a:g}A x {length:g}L", area=a, length=length)
    for a in (0.5, 1.0, 1.5, 2.0, 3.0) for length in (1.0, 1.5))

#: High-voltage amplifiers by peak current [A].
AMPLIFIERS: tuple[Amplifier, ...] = tuple(
    Amplifier(name=f"{i:g} A", current=i) for i in (0.1, 0.2, 0.4, 0.8, 1.6, 3.2))
