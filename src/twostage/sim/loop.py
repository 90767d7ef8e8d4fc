"""The closed-loop simulator: measure, estimate, control, apply, log."""

from __future__ import annotations

from time import perf_counter
from typing import Protocol

import numpy as np

from ..control.plugin import adapt, check_command
from ..control.protocols import AnyController
from ..errors import Range, ScenarioError, check_range
from ..limits import MAX_FORCE, check_duration
from ..linear import Array
from ..params import RigParams, truth_of
from ..plant import HystereticPlant, LinearPlant, LoadCell, StateSensor
from .references import Reference, as_reference
from .result import SimResult
from .timing import IODelay, check_sample_time

_INF = float("inf")


class Plant(Protocol):
    """What :func:`simulate` needs of a plant."""

    @property
    def state(self) -> tuple[float, float]: ...

    @property
    def force(self) -> float: ...

    @property
    def voltage(self) -> float: ...

    def reset(self) -> None: ...

    def advance(self, u: float, before: float | None = None, fraction: float = 0.0) -> None: ...


def make_plant(rig: RigParams) -> HystereticPlant | LinearPlant:
    """The plant ``rig.simulation.plant`` names, at rest."""
    if rig.simulation.plant == "linear":
        return LinearPlant(rig)
    return HystereticPlant(rig)


def check_reference(reference: Reference, duration: float, dt: float,
                    values: Array | None = None) -> None:
    """Refuse a reference the run cannot follow or measure: above the Nyquist frequency, a
    step (or ramp) after the end of the run, a force outside [0, MAX_FORCE]. ``values``:
    the reference at ``0, dt, ...`` if the caller has it already (at least the run's
    samples and one more), so it is not computed twice."""
    freq = getattr(reference, "freq", None)
    if freq is not None:
        check_range("freq", freq, Range(0.0, 0.5 / dt, lo_open=True, unit="Hz"), ScenarioError,
                    note=f" (the Nyquist frequency of dt = {dt:g} s: above it the samples alias)")
    for name in ("t_step", "t0"):
        start = getattr(reference, name, None)
        if start is not None and reference.kind in ("step", "ramp"):
            check_range(name, start, Range(0.0, duration, hi_open=True, unit="s"), ScenarioError,
                        note=f" (the run is {duration:g} s long: the {reference.kind} would never "
                             "happen)")
    n = int(round(duration / dt)) + 1
    grid = np.arange(n) * dt
    values = reference(grid) if values is None else values[:n]
    outside = ~((values >= 0.0) & (values <= MAX_FORCE))
    if np.any(outside):
        k = int(np.argmax(outside))
        raise ScenarioError(f"the reference is {values[k]:g} N at t = {grid[k]:g} s: a clamp force "
                            f"is in [0, {MAX_FORCE:g}] N")


def simulate(rig: RigParams, controller: AnyController, reference: Reference, *,
             duration: float, plant: Plant | None = None, seed: int | None = None,
             name: str | None = None, time_steps: bool = False,
             truth: RigParams | None = None, true_rig: RigParams | None = None) -> SimResult:
    """Run ``controller`` against the rig for ``duration`` seconds.

    Each sample k: read the load cell (the true force through the sensor chain, with
    noise), form the state measurement X_k, let the controller choose U_k from X_k and
    the reference preview r_{k+1..k+N}, log, and apply U_k to the plant from
    ``(k + io_delay) T`` (the previous command held before that, :mod:`.timing`).

    Parameters
    ----------
    rig
        the nominal rig: what the controller and the state estimate believe (the
        measurement's force-to-state conversion), and the simulated truth unless
        ``truth`` is given
    controller
        a :class:`twostage.Controller` (``horizon``, ``reset()``, ``step(force,
        preview)``: the measured force [N] in), or a built-in controller
        (``measurement = "state"``: ``step(x_meas, r_preview)``, the state estimate in)
    reference
        the reference force [N]: one of :mod:`twostage.references`, or a function
        of time [s] (:class:`~twostage.sim.references.Function`)
    duration
        simulated time [s]
    plant
        a plant to use instead of the true rig's ``simulation.plant``. The
        ``linear`` plant has no noise and hands the controller its exact state.
    seed
        seed of the load-cell noise (default ``rig.simulation.seed``)
    name
        the controller's name in the result (default: its class name)
    time_steps
        time every ``controller.step`` call (``info["step_times_s"]``, (n,) [s])
    truth
        the simulated truth (plant, sensor chain, noise, ``timing.io_delay``);
        default ``rig``. Nothing of it reaches the controller but the measurements.
    true_rig
        the older name of ``truth`` (give one)
    """
    dt = rig.controller.dt
    n = check_duration("duration", duration, dt, ScenarioError)
    if seed is not None:
        check_range("seed", seed, Range(0, 2**63 - 1, integer=True), ScenarioError)
    truth = truth_of(rig, truth, true_rig, "true_rig")
    check_sample_time(rig, truth)
    label = name or type(controller).__name__
    ctl = adapt(controller, rig, label)  # a controller of yours gets the force
    horizon = controller.horizon
    reference = as_reference(reference, np.arange(n) * dt)  # a plain function too
    r_grid = reference(np.arange(n + horizon) * dt)
    check_reference(reference, duration, dt, values=r_grid)
    if plant is None:
        plant = make_plant(truth)
    exact = isinstance(plant, LinearPlant)
    sensor = StateSensor(mode="full" if exact else rig.sensor.state_estimate,
                         force_per_displacement=rig.force_per_displacement,
                         preload=rig.load.preload, dt=dt)
    # The force phase starts preloaded from a cell tared at zero force before the run (as
    # the supervisor tares it while released): sensor.offset acts in engagements only.
    cell = LoadCell(bandwidth=0.0, dt=dt) if exact else LoadCell.from_rig(
        truth.replace_dotted({"sensor.offset": 0.0}) if truth.sensor.offset else truth)
    sigma = 0.0 if exact else truth.sensor.noise_std
    rng = np.random.default_rng(rig.simulation.seed if seed is None else seed)
    noise = (rng.standard_normal(n) * sigma).tolist()
    r_all = r_grid.tolist()
    delay = IODelay(truth.timing.io_delay)
    delayed = delay.delay > 0.0

    log_force, log_meas, log_u, log_v, log_d, log_x = [], [], [], [], [], []
    step_times: list[float] = []
    plant.reset()
    ctl.reset()
    cell.reset()
    no_estimate = (0.0, 0.0)
    # the loop's methods bound once (a 1 s run is 1000 samples of a few microseconds each)
    read = (lambda force, noise: force + noise) if cell.ideal else cell.read
    measure, step, advance = sensor.measure, ctl.step, plant.advance
    for k in range(n):
        force = plant.force                                   # measure
        measured = read(force, noise[k])
        state = plant.state
        x_meas = measure(measured, state)                     # estimate the state
        if time_steps:
            t0 = perf_counter()
            u = step(x_meas, r_all[k + 1:k + 1 + horizon])    # control
            step_times.append(perf_counter() - t0)
        else:
            u = step(x_meas, r_all[k + 1:k + 1 + horizon])    # control
        if type(u) is not float or not -_INF < u < _INF:  # a NaN, or not a plain float
            u = check_command(u, label, k, k * dt)
        log_force.append(force)                               # log
        log_x.append(state[0])
        log_meas.append(measured)
        log_u.append(u)
        log_v.append(plant.voltage)
        log_d.append(ctl.disturbance or no_estimate)
        if delayed:                                           # apply over one sample
            before, after, fraction = delay.push(u)
            advance(after, before, fraction)
        else:
            advance(u)
    return SimResult(t=np.arange(n) * dt, reference=np.asarray(r_all[:n]),
                     force=np.array(log_force), force_measured=np.array(log_meas),
                     voltage=np.array(log_u), voltage_applied=np.array(log_v),
                     disturbance=np.array(log_d).reshape(n, 2), ref=reference,
                     controller=label,
                     displacement=np.array(log_x),
                     info={"plant": "linear" if exact else "hysteretic", "duration_s": duration,
                           "io_delay": delay.delay,
                           **({"step_times_s": np.array(step_times)} if time_steps else {})})
