"""The one row runner: scenario + controller + nominal rig + truth + seed -> a row of metrics.

``twostage simulate``, ``compare``, ``sweep`` and ``robustness`` all score a scenario
here, so the same scenario, controller, rigs and seed give the same row under each
(``tests/test_rows.py`` runs every catalog controller on every kind through every
command). The two rigs:

- ``nominal`` -- what the user knows: every controller, estimator and supervisor is
  designed from it, and nothing else;
- ``truth`` -- the simulated rig: the plant, the load cell, its noise, the I/O timing,
  and the bench on which a model the controller needs is identified (the inverse-PI
  model of ``mpc-inverse-pi``, :func:`bench_model`).

A row is a dict of the kind's metric keys (:func:`twostage.sim.scenario.keys_of`),
``fault`` (None when none -- a missing value in the Parquet tables and in pandas;
``"error: ..."`` for a combination of values that is not a valid rig, from :func:`row`)
and ``stable`` (every force finite and within 10x the range of the reference,
:func:`stable`).

The batch engine (:func:`batch_rows`) is a backend of the same rows for the controllers
whose entry is ``batchable``, checked equal to :func:`row` (to 1e-9 N in force).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .control.catalog import entry, make_controller
from .errors import TwostageError
from .params import RigParams
from .sim import scenario as scn
from .sim.engage import simulate_engagement
from .sim.loop import simulate
from .sim.result import SimResult

__all__ = ["Outcome", "batch_rows", "bench_model", "row", "run", "span", "stable"]


def span(reference: Any) -> float:
    """The reference's range (its size for a constant one) [N]."""
    return float(np.ptp(reference)) or float(np.max(np.abs(reference)))


def stable(forces: Any, width: float) -> bool:
    """Every force finite and within 10x the reference's range ``width`` (plus 100 kN)."""
    return bool(np.all(np.isfinite(forces)) and np.max(np.abs(forces)) < 10 * max(width, 1.0)
                + 1e5)


def bench_model(controller: str, nominal: RigParams, truth: RigParams) -> Any:
    """The model ``controller`` needs identified on the bench (its entry's
    ``bench_model``), or None: the inverse-PI model from an open-loop run on ``truth``,
    the preload fitted from the data, the weights scaled by the nominal force per volt
    (the controller's own model), never the truth's.

    Parameters
    ----------
    controller : str
        The catalog name.
    nominal : RigParams
        The rig the controller is designed from.
    truth : RigParams
        The bench the model is identified on.
    """
    if not entry(controller).bench_model:
        return None
    from .control.compensation import identification_run, identify_pi

    data = identification_run(truth)
    return identify_pi(data["voltage"], data["force"], preload=None,
                       force_per_volt=nominal.force_per_volt)


@dataclass(frozen=True, kw_only=True)
class Outcome:
    """A scored scenario: the run itself (a :class:`~twostage.SimResult`, an
    :class:`~twostage.EngagementResult` or an application's result) and its row."""

    result: Any
    row: dict[str, Any] = field(default_factory=dict)
    controller: Any = None  #: the force-phase controller (a force-phase kind's), or None


def run(s: Mapping[str, Any], controller: str, nominal: RigParams, truth: RigParams,
        seed: int, *, lam: float | None = None, horizon: int | None = None,
        model: Any = None, name: str | None = None, time_steps: bool = False,
        max_duration: float | None = None, release: bool = True,
        faults: tuple[Any, ...] = (), power_loss: Any = None) -> Outcome:
    """Run scenario table ``s`` with catalog ``controller`` designed from ``nominal`` on
    ``truth``, the sensors' noise seeded by ``seed``; errors propagate (:func:`row` records
    them).

    Parameters
    ----------
    s : mapping
        The scenario table (:mod:`twostage.sim.scenario`).
    controller : str
        A catalog name (or ``module:ClassOrFactory``, an installed plug-in's name).
    nominal, truth : RigParams
        The rig the controller is designed from; the rig simulated.
    seed : int
        The sensors' noise seed.
    lam, horizon : optional
        The controller's lambda [kN^2/V^2] and horizon (default: its entry's).
    model : optional
        The bench model a ``bench_model`` controller needs, when the caller identified it
        already (default: :func:`bench_model` on ``truth``).
    name : str, optional
        The controller's name in a force-phase result.
    time_steps : bool
        Time every controller step (force-phase kinds).
    max_duration : float, optional
        The longest engagement or application run [s] (default: theirs).
    release : bool
        An engagement releases after its hold.
    faults : tuple
        Sensor faults injected into an engagement.
    power_loss : PowerLoss, optional
        The board net lost in an engagement (:class:`~twostage.sim.engage.PowerLoss`).
    """
    kind = scn.kind_of(s)

    def factory(r: RigParams) -> Any:  # the controller, from the rig it is given
        return make_controller(controller, r, lam=lam, horizon=horizon)

    if kind in scn.APPLICATION_KINDS:
        return _application(s, kind, nominal, truth, seed, factory, max_duration)
    if kind == scn.ENGAGE_KIND:
        eng = simulate_engagement(nominal, scn.engage_target(s, nominal), truth=truth,
                                  hold_time=float(scn.option(s, "hold_s")), release=release,
                                  seed=seed, controller_factory=factory, faults=faults,
                                  power_loss=power_loss,
                                  max_duration=5.0 if max_duration is None else max_duration)
        m = eng.metrics()
        out: dict[str, Any] = {k: m[k] for k in scn.ENGAGE_KEYS}
        out["fault"] = m["fault"]
        out["stable"] = stable(eng.force, eng.target)
        return Outcome(result=eng, row=out)
    if model is None:
        model = bench_model(controller, nominal, truth)
    ctl = make_controller(controller, nominal, lam=lam, horizon=horizon, pi_model=model)
    res = simulate(nominal, ctl, scn.reference(s, nominal), duration=scn.duration(s),
                   truth=truth, seed=seed, name=name, time_steps=time_steps)
    return Outcome(result=res, row=force_row(res), controller=ctl)


def force_row(res: SimResult) -> dict[str, Any]:
    """The row of a force-phase result.

    Parameters
    ----------
    res : SimResult
        The run.
    """
    m = res.metrics()
    out: dict[str, Any] = {k: m[k] for k in scn.METRIC_KEYS}
    out["fault"] = None
    out["stable"] = stable(res.force, span(res.reference))
    return out


def _application(s: Mapping[str, Any], kind: str, nominal: RigParams, truth: RigParams,
                 seed: int, factory: Callable[[RigParams], Any],
                 max_duration: float | None) -> Outcome:
    """An ``abs`` stop (``road``, ``speed_kmh``) or a ``clutch-launch``; a stalled engine
    is the fault ``engine_stalled``."""
    res: Any
    if kind == "abs":
        from .vehicle.abs import simulate_abs

        res = simulate_abs(nominal, road=str(scn.option(s, "road")),
                           speed=float(scn.option(s, "speed_kmh")) / 3.6, truth=truth,
                           controller_factory=factory, seed=seed, max_duration=max_duration)
        m = res.metrics()
        fault = m["fault"]
    else:
        from .vehicle.launch import simulate_launch

        res = simulate_launch(nominal, truth=truth, controller_factory=factory, seed=seed,
                              max_duration=10.0 if max_duration is None else max_duration)
        m = res.metrics()
        fault = m["fault"] or ("engine_stalled" if m["engine_stalled"] else None)
    out: dict[str, Any] = {k: m[k] for k in scn.keys_of(kind)}
    out["fault"] = fault
    out["stable"] = not fault
    return Outcome(result=res, row=out)


def row(s: Mapping[str, Any], controller: str, nominal: RigParams,
        truth: RigParams | Callable[[], RigParams], seed: int, **options: Any) -> dict[str, Any]:
    """:func:`run`'s row; an invalid combination of values (a :class:`TwostageError`,
    also from making ``truth`` when it is a callable) is the fault row ``{"fault":
    "error: ...", "stable": False}``, never a failed sweep or study.

    Parameters
    ----------
    s : mapping
        The scenario table.
    controller : str
        The catalog name.
    nominal : RigParams
        The rig the controller is designed from.
    truth : RigParams or callable
        The rig simulated, or a function making it (a sample's, which may be invalid).
    seed : int
        The sensors' noise seed.
    **options
        :func:`run`'s keyword options.
    """
    try:
        true = truth() if callable(truth) else truth
        return run(s, controller, nominal, true, seed, **options).row
    except TwostageError as exc:
        return {"fault": f"error: {exc}", "stable": False}


def batchable(controller: str, s: Mapping[str, Any], nominal: RigParams) -> bool:
    """Whether :func:`batch_rows` can run ``controller`` on ``s`` from ``nominal``: a
    ``batchable`` entry, a force-phase kind, the hysteretic plant and the 'difference'
    state estimate.

    Parameters
    ----------
    controller : str
        The catalog name.
    s : mapping
        The scenario table.
    nominal : RigParams
        The nominal rig.
    """
    return entry(controller).batchable and scn.kind_of(s) in scn.FORCE_KINDS and \
        nominal.simulation.plant == "hysteretic" and \
        nominal.sensor.state_estimate == "difference"


def batch_rows(s: Mapping[str, Any], controller: str, nominals: Sequence[RigParams],
               truths: Sequence[RigParams], seeds: Sequence[int]) -> list[dict[str, Any]] | None:
    """The rows of :func:`row` for many (nominal, truth, seed), simulated together on the
    batch engine (:func:`twostage.sim.batch.simulate_batch`); None when it cannot run
    them (:func:`batchable`, a truth it does not vectorise) -- the caller then runs
    :func:`row` one by one.

    Parameters
    ----------
    s : mapping
        The scenario table (a force-phase kind).
    controller : str
        The catalog name (a ``batchable`` entry).
    nominals, truths : sequence of RigParams
        Each row's nominal rig and truth.
    seeds : sequence of int
        Each row's noise seed.
    """
    from .sim.batch import not_vectorised, simulate_batch

    if not nominals or not all(batchable(controller, s, n) for n in nominals):
        return None
    if any(not_vectorised(t) is not None or t.simulation.plant != "hysteretic"
           for t in truths):
        return None
    refs = [scn.reference(s, n) for n in nominals]
    res = simulate_batch(list(truths), list(nominals), refs, duration=scn.duration(s),
                         seeds=list(seeds))
    zeros = np.zeros(len(res.t))
    rows = []
    for i, ref in enumerate(refs):
        one = SimResult(t=res.t, reference=res.reference[i], force=res.force[i],
                        force_measured=zeros, voltage=res.voltage[i], voltage_applied=zeros,
                        disturbance=np.zeros((len(res.t), 2)), ref=ref, controller="MPC")
        rows.append(force_row(one))
    return rows
