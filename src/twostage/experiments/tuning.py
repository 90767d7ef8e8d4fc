"""Tuning to a specification: the lambda (and horizon) that meet a settling time and an
overshoot limit on the rig -- the paper's drawback (ii), answered by search.

The paper cannot relate lambda to settling time or overshoot in closed form,
and on the rig the relation is not even monotone (the amplifier's slew limit
makes small lambdas overshoot). :func:`tune_lambda` therefore simulates: for
each horizon it scans lambda on a log grid, keeps the values whose training step
(preload -> 3.0 kN, :mod:`twostage.experiments.training`) meets both limits on every
training rig (the rig and its (wn, zeta) variations), and among them takes
the *largest* lambda -- the gentlest voltage, the least noise amplification --
then refines the boundary towards larger lambda by bisection in log(lambda).
If no grid value meets the specification it says so, with the closest
candidate. The answer is tuned on the training set only: ``compare`` then scores it on
the held-out step (preload -> 3.5 kN, :func:`step_response`).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..errors import ParameterError, Range, check_range
from ..limits import MAX_HORIZON
from ..params import RigParams
from ..progress import Counted
from ..sim import simulate
from ..sim.references import Step

KINDS = ("paper", "constrained")
#: The catalog's controller of each kind (:mod:`twostage.control.catalog`).
KIND_CONTROLLERS = {"paper": "mpc", "constrained": "constrained-mpc"}


@dataclass(frozen=True, kw_only=True)
class TuneResult:
    """The tuner's answer.

    Attributes
    ----------
    feasible
        whether some (lambda, horizon) meets the specification
    lam, horizon
        the answer (the closest candidate when not feasible)
    settling_time_s, overshoot_pct
        what the answer gives on the rig
    spec
        the requested settling time [s] and overshoot [%]
    table
        every simulated candidate (lam, horizon, settling_time_s, overshoot_pct, meets)
    """

    feasible: bool
    lam: float
    horizon: int
    settling_time_s: float | None
    overshoot_pct: float | None
    spec: dict[str, Any]
    kind: str
    table: list[dict[str, Any]] = field(default_factory=list)

    def summary(self) -> str:
        """One line for people."""
        got = (f"settling {_ms(self.settling_time_s)}, overshoot "
               f"{_pct(self.overshoot_pct)}")
        want = (f"settling <= {1e3 * self.spec['settling_time_s']:g} ms, overshoot <= "
                f"{self.spec['overshoot_pct']:g} %")
        if self.feasible:
            return (f"lambda = {self.lam:.3g}, horizon = {self.horizon} meets {want} "
                    f"({got}, worst training rig) with the {self.kind} MPC")
        return (f"no lambda on [1e-7, 1e-1] with horizon in {self.spec['horizons']} meets "
                f"{want} with the {self.kind} MPC; closest: lambda = {self.lam:.3g}, "
                f"horizon = {self.horizon} ({got})")


def _ms(v: float | None) -> str:
    return "none (never settles)" if v is None else f"{1e3 * v:.0f} ms"


def _pct(v: float | None) -> str:
    return "-" if v is None else f"{v:.2f} %"


def _controller(rig: RigParams, kind: str, lam: float, horizon: int) -> Any:
    from ..control.catalog import make_controller

    return make_controller(KIND_CONTROLLERS[kind], rig, lam=lam, horizon=horizon)


def step_response(rig: RigParams, kind: str, lam: float, horizon: int,
                  final: float | None = None) -> tuple[float | None, float | None]:
    """(settling time [s], overshoot [%]) of the step preload -> ``final`` on the rig
    (default: the paper's 3.5 kN mapped by ``rig.experiments``)."""
    final = rig.experiments.force(3500.0) if final is None else final
    ref = Step(initial=rig.load.preload, final=final, t_step=0.05)
    m = simulate(rig, _controller(rig, kind, lam, horizon), ref, duration=0.5).metrics()
    return m["settling_time_s"], m["overshoot_pct"]


def training_response(rig: RigParams, kind: str, lam: float, horizon: int
                      ) -> tuple[float | None, float | None]:
    """(worst settling time [s], worst overshoot [%]) of the training step over the
    training rigs of ``rig`` (:func:`twostage.experiments.training.training_rigs`);
    settling None when some rig never settles."""
    from .training import training_step_worst

    return training_step_worst(rig, lambda r: _controller(r, kind, lam, horizon))


def tune_lambda(rig: RigParams, *, settling_time: float, overshoot_pct: float,
                horizons: Sequence[int] = (5, 10, 20), kind: str = "paper",
                grid: int = 25, refine: int = 6,
                progress: Callable[[str], None] | None = None) -> TuneResult:
    """The largest lambda (over ``horizons``) whose training step meets both limits on
    every training rig (:func:`training_response`).

    Parameters
    ----------
    rig
        the rig (its seed, noise and amplifier included)
    settling_time
        the longest acceptable 2 % settling time [s]
    overshoot_pct
        the largest acceptable overshoot [%]
    horizons
        horizons to try
    kind
        ``"paper"`` (eq. 21-22, clipped) or ``"constrained"`` (the QP MPC)
    grid
        lambda values per horizon on [1e-7, 1e-1], log-spaced
    refine
        bisection steps on the boundary
    progress
        told each horizon as its search starts
    """
    check_range("settling_time", settling_time, Range(0.0, None, lo_open=True, unit="s"))
    check_range("overshoot_pct", overshoot_pct, Range(0.0, None, unit="%"))
    for horizon in horizons:
        check_range("horizon", horizon, Range(1, MAX_HORIZON, integer=True))
    if kind not in KINDS:
        raise ParameterError(f"kind = {kind!r}: accepted " + ", ".join(KINDS))
    spec: dict[str, Any] = {"settling_time_s": settling_time, "overshoot_pct": overshoot_pct,
            "horizons": list(horizons)}

    def meets(ts: float | None, os_: float | None) -> bool:
        return ts is not None and ts <= settling_time and (os_ or 0.0) <= overshoot_pct

    def miss(ts: float | None, os_: float | None) -> float:
        late = 10.0 if ts is None else max(0.0, ts / settling_time - 1.0)
        return late + max(0.0, (os_ or 0.0) / max(overshoot_pct, 1e-3) - 1.0)

    table: list[dict[str, Any]] = []
    lams = np.logspace(-7, -1, grid)
    best: tuple[float, int, float | None, float | None] | None = None
    closest: tuple[float, float, int, float | None, float | None] | None = None
    counted = Counted(progress, len(horizons)) if progress is not None else None
    for horizon in horizons:
        if counted is not None:
            counted.step(f"horizon N = {horizon}: {grid} lambdas on [1e-7, 1e-1], then "
                         f"{refine} bisections")
        results = []
        for lam in lams:
            ts, os_ = training_response(rig, kind, float(lam), int(horizon))
            ok = meets(ts, os_)
            table.append({"lam": float(lam), "horizon": int(horizon), "settling_time_s": ts,
                          "overshoot_pct": os_, "meets": ok})
            results.append((float(lam), ts, os_, ok))
            score = miss(ts, os_)
            if closest is None or score < closest[0]:
                closest = (score, float(lam), int(horizon), ts, os_)
        feasible = [i for i, r in enumerate(results) if r[3]]
        if not feasible:
            continue
        i = feasible[-1]
        lam_ok, ts_ok, os_ok = results[i][0], results[i][1], results[i][2]
        if i + 1 < len(results):  # bisect between the last feasible and the next value
            lo, hi = math.log(lam_ok), math.log(results[i + 1][0])
            for _ in range(refine):
                mid = 0.5 * (lo + hi)
                ts, os_ = training_response(rig, kind, math.exp(mid), int(horizon))
                ok = meets(ts, os_)
                table.append({"lam": math.exp(mid), "horizon": int(horizon),
                              "settling_time_s": ts, "overshoot_pct": os_, "meets": ok})
                if ok:
                    lo, lam_ok, ts_ok, os_ok = mid, math.exp(mid), ts, os_
                else:
                    hi = mid
        if best is None or lam_ok > best[0]:
            best = (lam_ok, int(horizon), ts_ok, os_ok)
    if best is not None:
        return TuneResult(feasible=True, lam=best[0], horizon=best[1], settling_time_s=best[2],
                          overshoot_pct=best[3], spec=spec, kind=kind, table=table)
    assert closest is not None
    return TuneResult(feasible=False, lam=closest[1], horizon=closest[2],
                      settling_time_s=closest[3], overshoot_pct=closest[4], spec=spec,
                      kind=kind, table=table)
