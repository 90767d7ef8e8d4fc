"""The actuator in its application and the experiment plan: the quarter car (ABS), the
clutch launch, and the force levels of the paper's experiments on a rig's class."""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from .schema import _Section, _spec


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
    prefill_time: float = _spec(0.0, "s", 0.0, 10.0,
                                "abs: the vehicle side anticipates the stop this long before "
                                "the brake command (the driver's foot off the throttle, a "
                                "collision warning) and commands the pre-fill: the "
                                "clearance closed before the stop (0: no pre-fill)")
    abs_target_slip: float = _spec(0.14, "", 0.01, 0.9,
                                   "the slip the ABS holds (tuned on the training roads, "
                                   "docs/application.md)")
    abs_slip: str = _spec("fixed", "", None, None,
                          "'fixed': the ABS holds abs_target_slip; 'adaptive': it starts "
                          "there and then holds the optimal slip of the published "
                          "Burckhardt surface whose friction peak matches the friction the "
                          "car's measured deceleration shows (snow 0.06 ... dry 0.17, "
                          "interpolated; docs/application.md)",
                          choices=("fixed", "adaptive"))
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
    relatch_up: bool = _spec(True, "", None, None,
                             "when the measured force sits at the stack's top with the slip "
                             "below its target (a pad weaker than the nominal), squeeze on to "
                             "a preload one stack range higher, at most what the driver can "
                             "(Supervisor.max_preload); acts with relatch")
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
