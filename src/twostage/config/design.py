"""What the nominal side designs: the controller's settings (eq. 19-23) and the
supervisor's (the stroke phase, contact detection, the hand-over)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from ..errors import ParameterError
from ..limits import MAX_HORIZON
from .schema import _Section, _spec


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
                               "estimated nut travel after which the approach slows down "
                               "(the learned approach: until a kiss point is learned)")
    approach_voltage: float = _spec(9.0, "V", 0.01, 1e3, "motor voltage of the slow approach")
    approach: str = _spec("learned", "", None, None,
                          "'learned': the fast step ends when the stop the eq. (2) speed "
                          "estimate predicts (travel + (omega - omega_approach) tau_m) reaches "
                          "the learned kiss point less kiss_margin (before a kiss point is "
                          "learned: fast_travel), the kiss point and the pads' wear learned "
                          "engagement by engagement; 'fixed': the paper's, fast until the "
                          "estimated travel reaches fast_travel",
                          choices=("learned", "fixed"))
    kiss_margin: float = _spec(0.3e-3, "m", 0.0, 0.1,
                               "learned approach: the fast step ends this far before the "
                               "learned kiss point (at least 3 times the spread of the "
                               "learned kiss point's prediction errors)")
    kiss_gain: float = _spec(0.5, "", 0.0, 1.0,
                             "learned approach: the weight of one engagement's prediction "
                             "error in the learned wear drift per engagement (0: no drift "
                             "learned)")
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
    power_loss_time: float = _spec(0.01, "s", 0.0, 10.0,
                                   "after a power loss (the board net's power-good signal "
                                   "low) the release runs on the reserve; a reserve below "
                                   "half the nominal supply for this long is a supply fault "
                                   "(the clamp the screw keeps is then stuck)")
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
