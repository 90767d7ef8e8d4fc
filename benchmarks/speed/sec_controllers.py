"""Sections 1-2: the paper's MPC step against numpy and OSQP; the constrained MPC against
DAQP and OSQP solving its own QP on every step."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
from _timer import call_times, overhead
from bench_controller import NumpyGain, _states, bench_numpy, bench_osqp
from bench_controllers import _inputs
from harness import Section

import twostage as ts
from twostage.control.catalog import FAST_LAM
from twostage.control.predictive import PredictiveMPC


def daqp_every_step(law: Any) -> PredictiveMPC:
    """The constrained MPC's own QP solved by DAQP on every step (no feasibility shortcut):
    the same estimate, the same linear term, the same bounds, the same warm-started model."""
    return PredictiveMPC(law, qp_every_step=True)


class OsqpEveryStep(PredictiveMPC):
    """The same QP solved by OSQP on every step (warm-started, eps 1e-10, no polishing):
    the slew bounds on dU, the voltage bounds on U_{k-1} + T dU, built from the law."""

    def __init__(self, law: Any) -> None:
        import osqp
        import scipy.sparse as sp

        super().__init__(law, qp_every_step=True)
        N = self.horizon
        step = min(law.du_max, 1e30)
        self._lo = np.concatenate([np.full(N, -step), np.full(N, law.u_min)])
        self._hi = np.concatenate([np.full(N, step), np.full(N, law.u_max)])
        A = sp.csc_matrix(np.vstack([np.eye(N), law.cumulative]))
        self._osqp = osqp.OSQP()
        self._osqp.setup(P=sp.csc_matrix(np.triu(law.hessian)), q=np.zeros(N), A=A,
                         l=self._lo.copy(), u=self._hi.copy(), eps_abs=1e-10, eps_rel=1e-10,
                         max_iter=50000, polishing=False, verbose=False, warm_starting=True)

    def solve_qp(self, du_free: Any) -> float:
        """The first move by OSQP (the controller's public hook)."""
        N, u = self.horizon, self.u_prev
        lo, hi = self._lo.copy(), self._hi.copy()
        lo[N:] -= u
        hi[N:] -= u
        self._osqp.update(q=-self.law.hessian @ du_free, l=lo, u=hi)
        return float(self._osqp.solve(raise_error=False).x[0])


def replay(ctl: Any, inputs: list[Any]) -> list[float]:
    """The commands of ``ctl`` fed ``inputs`` from a reset."""
    ctl.reset()
    return [ctl.step(x, r) for x, r in inputs]


def controller_section(quick: bool) -> Section:
    """1: the paper's MPC step against the precomputed numpy gain, naive numpy, OSQP."""
    rig = ts.RigParams()
    n = 500 if quick else 2000
    xs, rs = _states(rig, n)
    ctl = ts.MPC.from_rig(rig)
    base = NumpyGain(ctl)
    cost = overhead()

    def closed() -> list[float]:  # fresh controllers a repetition (memory layout varies too)
        c = ts.MPC(ctl.law)
        return call_times(c.step, zip(xs, rs), cost=cost)

    def numpy_gain() -> list[float]:
        b = NumpyGain(ctl)
        return call_times(b.step, zip(xs, rs), cost=cost)

    cases: dict[str, Callable[[], list[float]]] = {
        "paper's MPC (twostage.MPC.step, compiled closed form)": closed,
        "numpy: the same law, precomputed (baseline)": numpy_gain,
        "numpy: the law's arrays rebuilt each step (naive)":
            lambda: bench_numpy(ctl, xs, rs, 1),
    }
    notes = []
    worst = max(abs(a - b) for a, b in zip(replay(base, list(zip(xs, rs))),
                                           replay(ctl, list(zip(xs, rs)))))
    notes.append(f"The precomputed numpy gain gives the same U as the closed form to "
                 f"{worst:.1e} V over the {n} inputs.")
    osqp_worst: list[float] = []
    try:
        import osqp  # noqa: F401

        def run_osqp() -> list[float]:
            times, w = bench_osqp(ctl, xs[:n // 4], rs[:n // 4], 1)
            osqp_worst.append(w)
            return times

        cases["OSQP: the same QP with the voltage bounds, warm start"] = run_osqp
    except ImportError:
        notes.append("OSQP is not installed (pip install -e '.[bench]'): its row is missing.")
    closed()  # warm-up
    out = Section("Controller step: the paper's MPC", "us", cases,
                  "numpy: the same law, precomputed (baseline)", notes,
                  inputs=f"{n} closed-loop inputs (a 1 Hz sine), horizon {ctl.horizon}")

    def finish(res: dict[str, Any]) -> None:
        if osqp_worst:
            res["notes"].append(f"OSQP's U agrees with the closed form to "
                                f"{max(osqp_worst):.1e} V (on the first {n // 4} inputs).")

    out.finish = finish
    return out


def constrained_inputs(rig: ts.RigParams, quick: bool) -> list[Any]:
    """(x_meas, r_preview) logged from closed-loop runs of the constrained MPC: a step (the
    slew and voltage bounds active) and a 10 Hz sine (bench_controllers.py's inputs)."""
    return _inputs(rig, 0.25 if quick else 1.0)


def constrained_section(quick: bool) -> Section:
    """2: the constrained MPC against DAQP and OSQP on its own QP, every step."""
    rig = ts.RigParams()
    inputs = constrained_inputs(rig, quick)
    law = PredictiveMPC.from_rig(rig, lam=FAST_LAM).law
    ctl = PredictiveMPC(law)
    daqp_every = daqp_every_step(law)
    cost = overhead()
    cases: dict[str, Callable[[], list[float]]] = {}

    def timer(make: Callable[[], Any]) -> Callable[[], list[float]]:
        def run() -> list[float]:  # a fresh controller (and solver workspace) a repetition
            c = make()
            c.reset()
            return call_times(c.step, inputs, cost=cost)
        return run

    cases["constrained MPC (twostage: free optimum, check, DAQP when a bound is active)"] = \
        timer(lambda: PredictiveMPC(law))
    cases["DAQP on its QP every step (baseline)"] = timer(lambda: daqp_every_step(law))
    ref = replay(ctl, inputs)
    active = ctl.qp_solves
    notes = [f"Bounds are active on {active} of the {len(inputs)} steps (lambda = "
             f"{FAST_LAM:g}, N = {law.horizon}, voltage [{law.u_min:g}, {law.u_max:g}] V, "
             f"slew {law.du_max:g} V per sample)."]
    worst = max(abs(a - b) for a, b in zip(replay(daqp_every, inputs), ref))
    notes.append(f"DAQP on every step gives the same U to {worst:.1e} V.")
    try:
        osqp_every = OsqpEveryStep(law)
        cases["OSQP on its QP every step (warm start, eps 1e-10)"] = timer(
            lambda: OsqpEveryStep(law))
        worst = max(abs(a - b) for a, b in zip(replay(osqp_every, inputs), ref))
        notes.append(f"OSQP on every step gives the same U to {worst:.1e} V (its tolerance).")
    except ImportError:
        notes.append("OSQP is not installed (pip install -e '.[bench]'): its row is missing.")
    timer(lambda: PredictiveMPC(law))()  # warm-up
    return Section("Constrained MPC against its own QP", "us", cases,
                   "DAQP on its QP every step (baseline)", notes,
                   inputs=f"{len(inputs)} closed-loop inputs (a 1.25 -> 3.5 kN step, a 10 Hz "
                          "sine)")
