"""Anti-lock braking: the whole two-stage actuator stopping a quarter car.

The loop (:func:`simulate_abs`) is :func:`~twostage.sim.engage.simulate_engagement`'s --
supervisor, stroke phase, force-phase controller, faults -- with the vehicle as its
:class:`~twostage.sim.engage.Application`: each 1 ms sample the quarter car advances over
``vehicle.substeps`` substeps with the true clamp force, then the slip controller moves
the supervisor's target (:meth:`~twostage.control.supervisor.Supervisor.track`).

**The quarter car** (:class:`QuarterCar`): ``m v' = -(mu(s) + c_rr) m g`` and
``J w' = mu(s) m g r - T_b`` with the braking slip ``s = (v - w r) / v`` (1 for a locked
wheel) and the brake torque ``T_b = 2 mu_pad F r_eff`` (two faces). A wheel at rest whose
brake torque exceeds the tyre's torque at s = 1 stays locked (static friction). Explicit
Euler substeps of
50 us keep the slip dynamics (rate ``r^2 m g mu' / (J v)``, ~9500 / v per second on dry
asphalt) stable down to 0.5 m/s, below which the slip is taken over ``max(v, 0.5 m/s)``.

**The slip controller** (:class:`SlipController`): a PI on the slip error with its gains
scheduled on the vehicle speed -- the wheel turns brake torque into slip rate with the
gain ``r / (J v)``, so ``K_p = w_c J v / r`` keeps the loop's crossover at ``w_c``
(``vehicle.abs_bandwidth``), ``K_i = K_p w_c / 4`` -- in velocity form with anti-windup at
the actuator's force range, the slip target ``vehicle.abs_target_slip`` (a fixed slip
tuned on the training roads; the road is not known to it) or, with ``vehicle.abs_slip =
"adaptive"``, the published Burckhardt surfaces' optimal slip at the friction the car's
measured deceleration shows, the vehicle speed from a
ground-speed sensor and the wheel speed from its encoder. Below ``abs_min_speed`` it
holds the largest force; at standstill the actuator releases.

**Roads**: a surface of :mod:`.tyre`; ``mu-jump`` (dry, then ice from
``vehicle.mu_jump_time`` after the brake command); ``mu-split-free`` (split mu with each
wheel regulated freely -- no yaw-moment limit: the braked wheel and its axle partner on
ice, the other side at the dry peak, so the car decelerates at the mean of the two sides).

**The actuator as the limit.** With the latched preload the stack spans a force range; the
road needs ``m g mu_peak r / (2 mu_pad r_eff)`` at its friction peak. When that lies above
the range's top (the dry road on a clutch) or below its bottom (ice on the brake's 6 kN
preload), :func:`actuator_check` says so and what would do: the clamp force to size for,
or the preload to latch.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..control.supervisor import Supervisor
from ..errors import Range, ScenarioError, check_range
from ..limits import MAX_SPEED_KMH
from ..linear import Array
from ..params import RigParams, truth_of
from ..plant.actuator import TwoStagePlant
from ..sim.engage import EngagementResult, application_columns, simulate_engagement
from .tyre import ROADS, ROLLING_SLIP, Burckhardt, MagicFormula, peak, rolling_peak, tyre

G = 9.81  #: [m/s^2]
V_EPS = 0.5  #: slip is taken over max(v, V_EPS) [m/s]
STOP = 0.01  #: the car has stopped below this speed [m/s]
MIN_PRELOAD = 200.0  #: the least preload a note suggests, and a relatch latches [N]
#: A relatch: the force at the stack's floor and the slip RELATCH_SLIP above its target for
#: RELATCH_WINDOW samples (the deceleration is measured over as many), at most
#: MAX_RELATCHES times a stop.
RELATCH_WINDOW, RELATCH_SLIP, MAX_RELATCHES = 50, 0.1, 3
#: A relatch up: the measured force at the range's top with the slip below its target for
#: RELATCH_UP_WINDOW samples; the preload raised by RELATCH_UP_STEP of the stack's range
#: (chosen on dry asphalt with pads of mu 0.3, 0.35 and 0.4, wet asphalt and mu-jump: 20
#: samples relatched the nominal pad too; half the range took two relatches at mu 0.3).
RELATCH_UP_WINDOW, RELATCH_UP_STEP = 50, 0.75
#: ... and only while the slip has not risen by more than this over the window (after the
#: apply's full force the slip pulls in over some 100 ms: no pad's limit yet).
RELATCH_UP_RISE = 0.01
#: The measured limit: the load cell within LIMIT_BAND of the stack's range from its ceiling
#: (floor) with the slip LIMIT_SLIP below (above) its target, for LIMIT_SAMPLES samples or
#: more, says the actuator limits the stop (``actuator_limited``).
LIMIT_BAND, LIMIT_SLIP, LIMIT_SAMPLES = 0.02, 0.02, 50
#: A wheel locked this long [s] at a speed the ABS regulates (at least
#: ``vehicle.abs_min_speed``) is a failure: the car cannot be steered.
LOCK_FAILURE = 0.05


@dataclass(frozen=True, kw_only=True)
class Road:
    """The road of a stop: the braked wheel's surface against time, and the other side's;
    ``rolling`` the rolling-resistance coefficient, which decelerates the car too."""

    name: str
    model: str = "burckhardt"
    jump_time: float = 1.0
    rolling: float = 0.0

    def __post_init__(self) -> None:
        if self.name not in ROADS:
            raise ScenarioError(f"--road {self.name!r}: accepted " + ", ".join(ROADS))

    def wheel(self, t: float) -> Burckhardt | MagicFormula:
        """The braked wheel's friction curve at ``t`` after the brake command."""
        if self.name == "mu-jump":
            return tyre("dry" if t < self.jump_time else "ice", self.model)
        if self.name == "mu-split-free":
            return tyre("ice", self.model)
        return tyre(self.name, self.model)

    def changes_within(self, t0: float, t1: float) -> bool:
        """Whether :meth:`wheel` may give another curve somewhere in ``[t0, t1]`` than at
        ``t0`` (mu-jump's jump; every other road is one surface)."""
        return self.name == "mu-jump" and t0 <= self.jump_time <= t1

    @property
    def other_side(self) -> float | None:
        """mu of the other side's wheels (mu-split-free: at the dry peak), else None."""
        return peak(tyre("dry", self.model)) if self.name == "mu-split-free" else None

    def ideal_distance(self, v0: float) -> float:
        """The physical limit with the wheels rolling: every braked wheel at its road's
        friction peak over the slips of a rolling wheel (:func:`~.tyre.rolling_peak`, up to
        :data:`~.tyre.ROLLING_SLIP`) from the first instant,
        ``v^2 / (2 g (mu_peak + c_rr))`` (the issue's ``v^2 / (2 g mu_peak)`` with the
        rolling resistance, which decelerates the car as well; mu-jump: dry until the jump,
        then ice; mu-split-free: the sides' mean) [m]. A locked wheel is no ideal: ice's
        curve rises to the locked wheel, whose stop is no shorter."""
        return self._distance(v0, rolling_peak)

    def locked_distance(self, v0: float) -> float:
        """The same stop with the braked wheels locked, mu(1) [m]."""
        return self._distance(v0, lambda c: c.mu(1.0))

    def _distance(self, v0: float, mu_of: Callable[[Any], float]) -> float:
        if self.name == "mu-jump":
            a = G * (mu_of(tyre("dry", self.model)) + self.rolling)
            t = self.jump_time
            if v0 <= a * t:
                return v0 * v0 / (2.0 * a)
            v1 = v0 - a * t
            a_ice = G * (mu_of(tyre("ice", self.model)) + self.rolling)
            return v0 * t - 0.5 * a * t * t + v1 * v1 / (2.0 * a_ice)
        mu = mu_of(self.wheel(0.0))
        if self.other_side is not None:
            mu = 0.5 * (mu + self.other_side)
        return v0 * v0 / (2.0 * G * (mu + self.rolling))


def slip(v: float, w: float, r: float) -> float:
    """Braking slip: 1 for a locked wheel (w = 0) of a moving car, else
    ``(v - w r) / max(v, V_EPS)`` clipped to [-1, 1] (0 at rest)."""
    if v <= 0.0:
        return 0.0
    if w <= 0.0:
        return 1.0
    return max(-1.0, min(1.0, (v - w * r) / max(v, V_EPS)))


def _burckhardt(curve: Burckhardt | MagicFormula) -> tuple[bool, float, float, float]:
    """(True, c1, c2, c3) of a Burckhardt curve, (False, 0, 0, 0) of another."""
    if isinstance(curve, Burckhardt):
        return True, curve.c1, curve.c2, curve.c3
    return False, 0.0, 0.0, 0.0


class QuarterCar:
    """One wheel and its share of the car (module docstring).

    Attributes
    ----------
    v
        vehicle speed [m/s]; w : wheel speed [rad/s]; x : distance travelled [m]
    """

    def __init__(self, rig: RigParams, road: Road, v0: float) -> None:
        vp = rig.vehicle
        self.m, self.J, self.r = vp.mass, vp.wheel_inertia, vp.wheel_radius
        self.c_rr, self.mu_pad, self.r_eff = vp.rolling_resistance, vp.pad_friction, \
            vp.effective_radius
        self.road = road
        self._other = road.other_side  # the other side's mu (a constant of the road)
        self.v, self.w, self.x = v0, v0 / self.r, 0.0

    def torque(self, force: float) -> float:
        """Brake torque of the clamp ``force``, 2 mu_pad F r_eff [N m]."""
        return 2.0 * self.mu_pad * max(0.0, force) * self.r_eff

    @property
    def slip(self) -> float:
        """Braking slip: 1 for a locked wheel of a moving car, else
        (v - w r) / max(v, V_EPS), in [-1, 1]."""
        return slip(self.v, self.w, self.r)

    def advance(self, t: float, h: float, n: int, brake_torque: float) -> None:
        """``n`` explicit-Euler substeps of ``h`` from ``t`` with a constant brake torque
        (the friction curve looked up once when the road's surface cannot change within
        them, the Burckhardt curve written out: the same arithmetic as ``curve.mu``)."""
        m, J, r, c_rr = self.m, self.J, self.r, self.c_rr
        other = self._other
        road = self.road
        changing = road.changes_within(t, t + n * h)
        curve = road.wheel(t)
        burckhardt, c1, c2, c3 = _burckhardt(curve)
        lock = curve.mu(1.0) * m * G * r
        v, w, x = self.v, self.w, self.x
        for i in range(n):
            if v <= 0.0:
                v, w = 0.0, 0.0
                break
            if changing:
                c = road.wheel(t + i * h)
                if c is not curve:
                    curve = c
                    burckhardt, c1, c2, c3 = _burckhardt(curve)
                    lock = curve.mu(1.0) * m * G * r
            if w <= 0.0:
                s = 1.0
            else:
                s = (v - w * r) / (v if v > V_EPS else V_EPS)
                s = 1.0 if s > 1.0 else -1.0 if s < -1.0 else s
            a = abs(s)
            mu = math.copysign(c1 * (1.0 - math.exp(-c2 * a)) - c3 * a if burckhardt
                               else curve.mu(a), s)
            t_tyre = mu * m * G * r
            locked_now = w <= 0.0 and brake_torque >= lock
            decel = G * ((mu if other is None else 0.5 * (mu + other)) + c_rr)
            w_new = 0.0 if locked_now else w + h * (t_tyre - brake_torque) / J
            v_new = v - h * decel
            if v_new <= 0.0:  # stops within the substep: the distance to rest
                x += v * v / (2.0 * decel)
                v, w = 0.0, 0.0
                break
            x += 0.5 * h * (v + v_new)
            v, w = v_new, (w_new if w_new > 0.0 else 0.0)
        self.v, self.w, self.x = v, w, x


@dataclass
class SlipController:
    """The PI slip controller of the module docstring; :meth:`step` gives the force
    reference [N] from the measured wheel and vehicle speeds."""

    target_slip: float
    bandwidth: float
    min_speed: float
    J: float
    r: float
    torque_per_newton: float  #: 2 mu_pad r_eff, nominal [m]
    dt: float
    adaptive: bool = False  #: the slip target from the measured friction (abs_slip)
    rolling: float = 0.0  #: the rolling resistance the deceleration includes (nominal)
    _torque: float | None = None
    _e_prev: float = 0.0
    _v_prev: float | None = None
    _mu: float | None = None  #: the friction the filtered deceleration shows
    current_target: float = 0.0  #: the slip target of the last step

    def slip_target(self, v: float) -> float:
        """The slip to hold: :attr:`target_slip`, or (adaptive) the optimal slip of the
        Burckhardt surfaces at the friction the car's deceleration shows, ``-v' / g -
        c_rr`` low-passed over :data:`MU_TIME` (the ground-speed sensor's ``v``)."""
        if not self.adaptive:
            return self.target_slip
        if self._v_prev is not None:
            mu = max(0.0, (self._v_prev - v) / (self.dt * G) - self.rolling)
            a = self.dt / MU_TIME
            self._mu = mu if self._mu is None else self._mu + a * (mu - self._mu)
        self._v_prev = v
        if self._mu is None:
            return self.target_slip
        peaks, slips = OPTIMAL_SLIPS
        return float(np.interp(self._mu, peaks, slips))

    def restart(self, force: float) -> None:
        """Start the integrator again from ``force`` [N] (a new force range)."""
        self._torque = force * self.torque_per_newton

    def step(self, v: float, w: float, lo: float, hi: float) -> float:
        """The clamp-force reference [N] within the actuator's range [lo, hi]."""
        target = self.slip_target(v)
        self.current_target = target
        if v < self.min_speed:
            return hi
        e = target - slip(v, w, self.r)
        kp = self.bandwidth * self.J * v / self.r
        ki = kp * self.bandwidth / 4.0
        t_lo, t_hi = lo * self.torque_per_newton, hi * self.torque_per_newton
        if self._torque is None:  # the first sample: full apply, as a driver's panic stop
            self._torque = t_hi
            self._e_prev = e
        torque = self._torque + kp * (e - self._e_prev) + ki * self.dt * e
        self._torque = min(t_hi, max(t_lo, torque))  # anti-windup at the actuator's range
        self._e_prev = e
        return self._torque / self.torque_per_newton


@dataclass
class ABS:
    """The quarter car, its slip controller and their log: the loop's application."""

    car: QuarterCar
    controller: SlipController
    substeps: int
    dt: float
    command_time: float
    log: dict[str, list[float]] = field(default_factory=lambda: {
        k: [] for k in ("vehicle_speed_mps", "wheel_speed_rad_s", "slip", "brake_torque_Nm",
                        "distance_m", "clamp_force_reference_kN")})
    rig: RigParams | None = None  #: the nominal rig (the relatch's design), None: no relatch
    stop: bool = True  #: the engagement is a stop (Supervisor.engage's ``stop``)
    released: bool = False
    stop_time: float | None = None
    floor_hits: int = 0
    ceiling_hits: int = 0
    #: samples the measured force sat at the latched preload's ceiling (floor) while the
    #: wheel wanted more (less): the run's evidence that the actuator limits the stop
    measured_ceiling: int = 0
    measured_floor: int = 0
    _floor_run: int = 0
    _ceiling_run: int = 0
    _slips: deque[float] = field(default_factory=lambda: deque(maxlen=RELATCH_UP_WINDOW))
    _speeds: deque[float] = field(default_factory=lambda: deque(maxlen=RELATCH_WINDOW))
    _wheel: deque[float] = field(default_factory=lambda: deque(maxlen=RELATCH_WINDOW))
    _preload: float | None = None  #: the latched preload the slip loop last ran with [N]

    _force: float = 0.0  #: the clamp force at the start of the sample [N]

    def _maybe_relatch(self, sup: Supervisor, car: QuarterCar, at_floor: bool) -> None:
        """The wheel locks (its speed not rising) with the force at the stack's floor, above
        zero, for RELATCH_WINDOW samples:
        latch a lower preload, centred on what the measured deceleration says the road
        takes, at most half the floor force (at most MAX_RELATCHES times)."""
        ctl = self.controller
        slipping = car.v >= ctl.min_speed and car.slip > ctl.current_target + RELATCH_SLIP
        self._floor_run = self._floor_run + 1 if at_floor and slipping else 0
        if self.rig is None or self._floor_run < RELATCH_WINDOW or \
                sup.relatches >= MAX_RELATCHES or len(self._speeds) < RELATCH_WINDOW:
            return
        floor = sup.force_range(sup.preload)[0] if sup.preload is not None else 0.0
        if floor <= 0.0 or self._wheel[-1] > self._wheel[0] + 1e-9:
            return  # no force at the floor, or the wheel is spinning up: not locking
        decel = (self._speeds[0] - self._speeds[-1]) / ((len(self._speeds) - 1) * self.dt)
        vp = self.rig.vehicle
        mu = max(0.0, decel / G - vp.rolling_resistance)
        # The car's deceleration overstates this wheel's friction when other wheels brake
        # harder (split mu); the wheel locking at the floor force bounds it from above.
        need = min(needed_force(self.rig, mu), 0.5 * floor)
        preload = relatch_preload(self.rig, need)
        if sup.preload is not None and preload < 0.8 * sup.preload:
            sup.relatch(preload, max(need, 1.0))
        self._floor_run = 0

    def _maybe_relatch_up(self, sup: Supervisor, at_ceiling: bool, lo: float,
                          hi: float) -> None:
        """The measured force at the range's top with the wheel's slip below its target for
        RELATCH_UP_WINDOW samples, the slip not rising (a pad weaker than the nominal: the
        road would take more):
        latch a preload RELATCH_UP_STEP of the range higher, at most what the driver can squeeze
        (:attr:`Supervisor.max_preload`; at most MAX_RELATCHES relatches a stop)."""
        self._ceiling_run = self._ceiling_run + 1 if at_ceiling else 0
        if self.rig is None or not self.rig.vehicle.relatch_up or \
                self._ceiling_run < RELATCH_UP_WINDOW or \
                sup.relatches >= MAX_RELATCHES or sup.preload is None:
            return
        if self._slips[-1] - self._slips[0] > RELATCH_UP_RISE:
            return  # the slip still pulling in after the apply: not the pad's limit yet
        self._ceiling_run = 0
        preload = min(sup.max_preload, sup.preload + RELATCH_UP_STEP * (hi - lo))
        if preload > 1.05 * sup.preload:
            # the force the wheel wanted more than: the slip loop goes on from there
            sup.relatch(preload, hi)

    def sample(self, t: float, sup: Supervisor, plant: TwoStagePlant,
               force_measured: float) -> bool:
        car = self.car
        torque = car.torque(self._force)  # held over the sample, as the row logs it
        for key, value in (("vehicle_speed_mps", car.v), ("wheel_speed_rad_s", car.w),
                           ("slip", car.slip if car.v > STOP else 0.0),
                           ("brake_torque_Nm", torque), ("distance_m", car.x)):
            self.log[key].append(value)
        since = t - self.command_time
        if since >= 0.0:
            car.advance(since, self.dt / self.substeps, self.substeps, torque)
        self._force = plant.force
        ref = 0.0
        if sup.preload is not None and sup.phase.value in ("FORCE", "HOLD"):
            lo, hi = sup.force_range(sup.preload)
            if sup.preload != self._preload and self._preload is not None:
                # a relatch's hand-over: the slip loop restarts from the relatch's target
                self.controller.restart(sup.target or lo)
            self._preload = sup.preload
            wanted = self.controller.step(car.v, car.w, lo, hi) if car.v > STOP else hi
            if car.v >= self.controller.min_speed:
                self.floor_hits += wanted <= lo + 1e-9
                self.ceiling_hits += wanted >= hi - 1e-9
            ref = sup.track(wanted)
            at_ceiling = False
            if car.v >= self.controller.min_speed:
                band = LIMIT_BAND * (hi - lo)
                target = self.controller.current_target
                at_ceiling = force_measured >= hi - band and car.slip < target - LIMIT_SLIP
                self.measured_ceiling += at_ceiling
                self.measured_floor += force_measured <= lo + band and \
                    car.slip > target + LIMIT_SLIP
            self._maybe_relatch(sup, car, wanted <= lo + 1e-9)
            self._slips.append(car.slip)
            self._maybe_relatch_up(sup, at_ceiling, lo, hi)
        if car.v <= STOP and self.stop_time is None:
            self.stop_time = t + self.dt
        if self.stop_time is not None and not self.released and \
                sup.phase.value in ("FORCE", "HOLD"):
            sup.release()  # at standstill
            self.released = True
        self._speeds.append(car.v)  # the last RELATCH_WINDOW samples (deques of that length)
        self._wheel.append(car.w)
        self.log["clamp_force_reference_kN"].append(ref / 1e3)
        done = sup.phase.value == "FAULT" or (self.released and sup.phase.value == "RELEASED")
        return done


#: The adaptive slip target's friction estimate: the deceleration's low-pass [s].
MU_TIME = 0.05


def _optimal_slips() -> tuple[tuple[float, ...], tuple[float, ...]]:
    """(friction peaks, optimal slips) of the published Burckhardt surfaces that peak while
    rolling (snow, wet, dry; ice rises to the locked wheel), by rising peak."""
    from .tyre import BURCKHARDT

    rows = sorted((peak(c), c.optimal_slip) for c in (Burckhardt(*BURCKHARDT[k])
                                                      for k in ("snow", "wet", "dry")))
    return tuple(r[0] for r in rows), tuple(r[1] for r in rows)


#: The adaptive slip target's map, friction peak -> optimal slip (:func:`_optimal_slips`).
OPTIMAL_SLIPS = _optimal_slips()


def relatch_preload(rig: RigParams, need: float) -> float:
    """The preload that centres the force ``need`` [N] in the stack's range (at least
    :data:`MIN_PRELOAD`)."""
    centre = 0.5 * (rig.piezo.u_min + rig.piezo.u_max) - rig.supervisor.piezo_rest_voltage
    return max(MIN_PRELOAD, need - rig.force_per_volt * centre)


def needed_force(rig: RigParams, mu: float) -> float:
    """The clamp force that holds the braked wheel at friction ``mu``:
    ``m g mu r / (2 mu_pad r_eff)`` [N]."""
    vp = rig.vehicle
    return vp.mass * G * mu * vp.wheel_radius / (2.0 * vp.pad_friction * vp.effective_radius)


def actuator_check(rig: RigParams, road: Road) -> dict[str, Any]:
    """Whether the actuator's force range with its planned preload covers what the road
    needs at its friction peak (each surface the road has), and what would."""
    sup = Supervisor(rig)
    lo, hi = sup.force_range(rig.load.preload)
    surfaces = ("dry", "ice") if road.name in ("mu-jump",) else \
        ("ice",) if road.name == "mu-split-free" else (road.name,)
    notes, limited = [], False
    for surface in surfaces:
        need = needed_force(rig, peak(tyre(surface, road.model)))
        if need > hi:
            limited = True
            notes.append(
                f"{surface}: the road's friction peak needs a {need / 1e3:.3g} kN clamp, above "
                f"the {hi / 1e3:.3g} kN the actuator reaches from its {rig.load.preload / 1e3:g}"
                f" kN preload: the actuator, not the ABS, limits the stop (twostage size "
                f"--clamp-kN {math.ceil(need / 100.0) / 10.0:g} finds one that does not; "
                "or --preset brake)")
        elif need < lo:
            limited = True
            pre = relatch_preload(rig, need)
            notes.append(
                f"{surface}: the road's friction peak needs only {need / 1e3:.3g} kN, below "
                f"the {lo / 1e3:.3g} kN the stack can reach down to from the "
                f"{rig.load.preload / 1e3:g} kN preload: the wheel locks whatever the ABS "
                f"does (the actuator is the limit); a preload of {pre / 1e3:.2g} kN "
                + ("would centre the need in the stack's range" if pre > MIN_PRELOAD else
                   f"(the least that latches firmly, {MIN_PRELOAD:g} N) would put it in the "
                   "stack's range") + " (load.preload), with an approach slow enough not to "
                "overshoot it (supervisor.approach_voltage)")
    return {"actuator_limited": limited, "force_range_kN": [lo / 1e3, hi / 1e3],
            "needed_force_kN": {s: needed_force(rig, peak(tyre(s, road.model))) / 1e3
                                for s in surfaces}, "notes": notes}


@dataclass(frozen=True, kw_only=True)
class ABSResult:
    """A stop: the engagement's record, the vehicle's columns and the figures.

    Parameters
    ----------
    engagement : EngagementResult
        The actuator's record.
    series : dict of ndarray
        The vehicle's columns (speeds, slip, distance), one value per sample.
    road : Road
        The road braked on.
    v0 : float
        The initial speed [m/s].
    target_slip : float
        The slip controller's target.
    check : dict
        The actuator check of the road (the force it needs against the force it has).
    stop_time : float or None
        When the car stopped [s] (None: it did not).
    floor_hits, ceiling_hits : int
        Samples the slip controller's target was clipped at the force range's ends.
    measured_floor, measured_ceiling : int
        Samples the measured force sat at the range's floor (ceiling) with the wheel
        wanting less (more) force.
    min_speed : float
        The ABS's lowest regulated speed [m/s] (below it a locked wheel is no failure).
    wheel_radius : float
        [m].
    """

    engagement: EngagementResult
    series: dict[str, Array]  #: The vehicle's columns, one value per sample.
    road: Road
    v0: float
    target_slip: float
    check: dict[str, Any]
    stop_time: float | None
    floor_hits: int
    ceiling_hits: int
    wheel_radius: float
    measured_floor: int = 0
    measured_ceiling: int = 0
    min_speed: float = 0.0

    def metrics(self) -> dict[str, Any]:
        """The issue's figures (module docstring) and the actuator's."""
        cols = self.series
        x, v = cols["distance_m"], cols["vehicle_speed_mps"]
        stopped = self.stop_time is not None
        dist = float(x[-1]) if stopped else None
        eng = self.engagement
        m = eng.metrics()
        moving = (v > 2.0) & (eng.t >= eng.command_time)
        slip = cols["slip"][moving]
        curve = self.road.wheel(0.0)
        latches = [tr.time for tr in eng.transitions if tr.target == "STROKE/settle"]
        latch = latches[0] if latches else None  # the first preload latched
        opt = min(curve.optimal_slip, ROLLING_SLIP) if self.road.name not in ("mu-jump",) \
            else None
        dt = float(eng.t[1] - eng.t[0]) if len(eng.t) > 1 else 0.0
        wheel_locked = (cols["wheel_speed_rad_s"] <= 0.0) & (v > 0.0)
        locked = float(np.sum(wheel_locked) * dt)
        locked_regulated = float(np.sum(wheel_locked & (v >= self.min_speed)) * dt)
        limited = self.measured_ceiling >= LIMIT_SAMPLES or \
            self.measured_floor >= LIMIT_SAMPLES
        ratio = None if dist is None else dist / self.road.ideal_distance(self.v0)
        if dist is None:
            verdict = "fail: the car did not stop"
        elif locked_regulated >= LOCK_FAILURE:
            verdict = (f"fail: the wheel locked for {locked_regulated:.3g} s above "
                       f"{3.6 * self.min_speed:.3g} km/h (not steerable)")
        else:
            verdict = (f"rolling: {ratio:.3f} x the ideal; locked only below "
                       f"{3.6 * self.min_speed:.3g} km/h ({locked:.3g} s)" if locked > 0.0
                       else f"rolling: {ratio:.3f} x the ideal")
        return {
            "stopping_distance_m": dist,
            "ideal_stopping_distance_m": self.road.ideal_distance(self.v0),
            "locked_wheel_distance_m": self.road.locked_distance(self.v0),
            "stop_ratio_to_ideal": ratio,
            "braking_distance_m": None if dist is None or latch is None
            else dist - float(np.interp(latch, eng.t, x)),
            "dead_time_s": None if latch is None else latch - eng.command_time,
            "stopping_time_s": None if self.stop_time is None
            else self.stop_time - eng.command_time,
            "mean_deceleration_mps2": None if not stopped
            else self.v0 / (self.stop_time - eng.command_time),  # type: ignore[operator]
            "slip_rms": float(np.sqrt(np.mean((slip - (opt if opt is not None else
                                                      self.target_slip)) ** 2)))
            if len(slip) else None,
            "optimal_slip": opt,
            "target_slip": self.target_slip,
            "actuator_cycles": sum(1 for tr in eng.transitions if tr.target.startswith("STROKE")
                                   and (tr.source == "RELEASED"
                                        or tr.cause.startswith("relatch:"))),
            "apply_time_s": max(0.0, m["contact_time_s"] - eng.command_time)
            if m["contact_time_s"] is not None else None,  # 0: pre-filled before the command
            "wheel_locked_s": locked,
            "wheel_locked_regulated_s": locked_regulated,
            "locked_wheel_failure": locked_regulated >= LOCK_FAILURE,
            "verdict": verdict,
            "force_at_floor_samples": self.floor_hits,
            "force_at_ceiling_samples": self.ceiling_hits,
            "measured_force_at_floor_samples": self.measured_floor,
            "measured_force_at_ceiling_samples": self.measured_ceiling,
            "actuator_limited": limited,
            "actuator_limited_predicted": self.check["actuator_limited"],
            "actuator_notes": self.check["notes"],
            "preload_kN": m["preload_kN"],
            "final_phase": m["final_phase"],
            "fault": m["fault"],
            "fault_message": m["fault_message"],
        }

    def columns(self) -> dict[str, Array]:
        """The CSV columns (the issue's, then the actuator's)."""
        eng = self.engagement
        c = self.series
        return {"t_s": eng.t, "vehicle_speed_mps": c["vehicle_speed_mps"],
                "wheel_speed_rad_s": c["wheel_speed_rad_s"], "slip": c["slip"],
                "brake_torque_Nm": c["brake_torque_Nm"], "clamp_force_kN": eng.force / 1e3,
                "clamp_force_reference_kN": c["clamp_force_reference_kN"],
                "phase": eng.phase, "distance_m": c["distance_m"],
                "clamp_force_measured_kN": eng.force_measured / 1e3,
                "motor_current_A": eng.motor_current, "voltage_V": eng.voltage}

    def plot(self, *, ax: Any = None) -> Any:
        """Speeds, slip and clamp force against time (:func:`twostage.plotting.abs_timeline`).

        Parameters
        ----------
        ax : matplotlib Axes or sequence of them, optional
            Draw on these instead of a new figure (as :func:`twostage.plotting.abs_timeline`).

        Returns
        -------
        matplotlib.figure.Figure
            The figure (the axes' own when ``ax`` is given).
        """
        from ..plotting import abs_timeline

        return abs_timeline(self, ax=ax)


def simulate_abs(rig: RigParams, *, road: str = "dry", speed: float = 100.0 / 3.6,
                 truth: RigParams | None = None, plant_rig: RigParams | None = None,
                 controller_factory: Any = None,
                 max_duration: float | None = None, seed: int | None = None) -> ABSResult:
    """Brake the quarter car from ``speed`` [m/s] to standstill with full ABS braking on
    ``road``: the supervisor and the slip controller from the nominal ``rig``; the
    actuator's plant, the car, its pads and the tyre model from ``truth`` (default
    ``rig``).

    The brake is commanded 10 ms into the run; the supervisor engages to the top of its
    force range, the slip controller then moves the target each sample, and the actuator
    releases at standstill.

    Parameters
    ----------
    rig : RigParams
        The nominal rig: the supervisor, the force-phase controller and the slip
        controller are designed from it.
    road : str
        The road (:data:`twostage.vehicle.tyre.ROADS`: dry, wet, snow, mu-split-free,
        mu-jump).
    speed : float
        Initial speed [m/s].
    truth : RigParams, optional
        The simulated truth (default ``rig``): the actuator, its sensors, the car, its
        pads and the tyre.
    plant_rig : RigParams, optional
        The older name of ``truth`` (give one).
    controller_factory : callable, optional
        Builds the force-phase controller from the nominal rig at the hand-over (default:
        the paper's MPC); a :class:`twostage.Controller` of yours too.
    max_duration : float, optional
        The longest run [s] (default: 1.5 times the locked-wheel stop plus 2 s, at most 600 s).
    seed : int, optional
        Seed of the sensors' noise (default ``rig.simulation.seed``).
    """
    check_range("speed", speed * 3.6, Range(0.0, MAX_SPEED_KMH, lo_open=True, unit="km/h"),
                ScenarioError)
    vp = rig.vehicle  # the slip controller's (nominal) values
    truth = truth_of(rig, truth, plant_rig, "plant_rig")  # the car, pads and road too
    tv = truth.vehicle
    rd = Road(name=road, model=tv.tyre, jump_time=tv.mu_jump_time,
              rolling=tv.rolling_resistance)
    dt = rig.controller.dt
    car = QuarterCar(truth, rd, speed)
    slip = SlipController(target_slip=vp.abs_target_slip, bandwidth=vp.abs_bandwidth,
                          min_speed=vp.abs_min_speed, J=vp.wheel_inertia, r=vp.wheel_radius,
                          torque_per_newton=2.0 * vp.pad_friction * vp.effective_radius, dt=dt,
                          adaptive=vp.abs_slip == "adaptive", rolling=vp.rolling_resistance)
    command = 0.01 + vp.prefill_time  # the brake command, after the pre-fill's lead
    app = ABS(car=car, controller=slip, substeps=vp.substeps, dt=dt, command_time=command,
              rig=rig if vp.relatch else None)
    check = actuator_check(rig, rd)
    lo, hi = check["force_range_kN"]
    if max_duration is None:  # the longest plausible stop: at the locked wheel's friction
        t_stop = 2.0 * rd.locked_distance(speed) / speed
        max_duration = min(600.0, 1.5 * t_stop + 2.0)
    eng = simulate_engagement(rig, 0.999 * hi * 1e3, truth=truth, hold_time=1e9,
                              release=False, command_time=command, tail=0.02,
                              max_duration=max_duration + vp.prefill_time,
                              controller_factory=controller_factory, application=app,
                              seed=seed, prefill_time=0.01 if vp.prefill_time > 0 else None)
    cols = application_columns(app.log, len(eng.t))
    return ABSResult(engagement=eng, series=cols, road=rd, v0=speed,
                     target_slip=vp.abs_target_slip, check=check, stop_time=app.stop_time,
                     floor_hits=app.floor_hits, ceiling_hits=app.ceiling_hits,
                     wheel_radius=tv.wheel_radius, measured_floor=app.measured_floor,
                     measured_ceiling=app.measured_ceiling, min_speed=vp.abs_min_speed)
