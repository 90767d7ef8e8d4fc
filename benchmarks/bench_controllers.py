"""Per-step time of every controller, and the constrained MPC's QP against the closed form
and OSQP, in one run.

Inputs are logged from closed-loop runs on the default rig (a 1.25 -> 3.5 kN step,
where the slew and voltage bounds are active, and a 10 Hz sine) and replayed
into each controller, timing every ``step`` call (timer overhead subtracted):

    pip install -e '.[bench]' && python benchmarks/bench_controllers.py

Then the constrained MPC's QP (the paper's cost, voltage and slew bounds) is
solved on every logged state three ways in the same pass: the controller's own
path (unconstrained optimum, feasibility check, DAQP only when a bound is
active), DAQP on every step, and OSQP (warm-started, tight tolerances); the
first moves are compared.
"""

from __future__ import annotations

import argparse
import time
from typing import Any

import numpy as np
from _timer import call_times, overhead

import twostage as ts
from twostage.control.catalog import FAST_LAM
from twostage.control.compensation import Compensated
from twostage.control.mpsmc import MPSMC
from twostage.control.pid import PID
from twostage.control.predictive import PredictiveMPC
from twostage.sim.references import Sine, Step


def _inputs(rig: ts.RigParams, sine_duration: float = 1.0
            ) -> list[tuple[tuple[float, float], list[float]]]:
    """(x_meas, r_preview) of closed-loop runs of the constrained MPC (step and 10 Hz)."""
    out: list[tuple[tuple[float, float], list[float]]] = []
    N, dt = rig.controller.horizon, rig.controller.dt
    kf, pre = rig.force_per_displacement, rig.load.preload
    for ref, duration in ((Step(initial=1250.0, final=3500.0, t_step=0.05), 0.5),
                          (Sine(mean=3000.0, amplitude=1000.0, freq=10.0), sine_duration)):
        res = ts.simulate(rig, PredictiveMPC.from_rig(rig, lam=FAST_LAM), ref,
                          duration=duration)
        x = (res.force_measured - pre) / kf
        xdot = np.concatenate([[0.0], np.diff(x) / dt])
        r = ref(np.arange(len(x) + N + 1) * dt)
        out += [((float(x[k]), float(xdot[k])), r[k + 1:k + 1 + N].tolist())
                for k in range(len(x))]
    return out


def _time(make: Any, inputs: list[Any], repeat: int) -> tuple[float, float, Any]:
    """(median, p99) of the step time [us], and the last controller."""
    cost = overhead()  # the clock's own cost, subtracted from every timing (benchmarks/_timer.py)
    times: list[float] = []
    for _ in range(repeat):
        ctl = make()
        inputs = [(x, r[:ctl.horizon]) for x, r in inputs]  # the preview its horizon takes
        times += call_times(ctl.step, inputs, cost=cost)
    a = np.array(times) / 1e3
    return float(np.median(a)), float(np.percentile(a, 99)), ctl


def qp_comparison(rig: ts.RigParams, inputs: list[Any]) -> None:
    """DAQP every step, OSQP every step, and the controller's path, on the same states."""
    ctl = PredictiveMPC.from_rig(rig, lam=FAST_LAM)
    N = ctl.horizon
    states, u = [], 0.0
    for x, r in inputs:  # the controller's own path: its states (free optimum, U_{k-1})
        x0, x1, d0, d1 = ctl.estimator.update(x)
        free = ctl.free_moves((x0, x1), r, d=(d0, d1), u_prev=u)
        states.append((free, u))
        u += float(ctl.solve_reference(free, u)[0])
        ctl.estimator.commit(u)
    clock, cost = time.perf_counter_ns, overhead()
    daqp_t: list[float] = []
    daqp_x: list[float] = []
    for free, u0 in states:
        t0 = clock()
        x = ctl.solve_reference(free, u0)
        daqp_t.append(clock() - t0 - cost)
        daqp_x.append(float(x[0]))
    try:
        import osqp
        import scipy.sparse as sp
    except ImportError:
        print("  OSQP: not installed (pip install -e '.[bench]')")
        return
    T = np.tril(np.ones((N, N)))
    A = sp.csc_matrix(np.vstack([np.eye(N), T]))
    s = ctl.slew_rate * ctl.dt
    solver = osqp.OSQP()
    solver.setup(P=sp.csc_matrix(np.triu(ctl.law.hessian)), q=np.zeros(N), A=A,
                 l=np.concatenate([np.full(N, -s), np.full(N, -200.0)]),
                 u=np.concatenate([np.full(N, s), np.full(N, 1000.0)]),
                 eps_abs=1e-10, eps_rel=1e-10, max_iter=50000, polishing=False, verbose=False,
                 warm_starting=True)
    os_t, worst, active = [], 0.0, 0
    for (free, u0), ref in zip(states, daqp_x):
        t0 = clock()
        q = -ctl.law.hessian @ free
        solver.update(q=q, l=np.concatenate([np.full(N, -s), np.full(N, -200.0 - u0)]),
                      u=np.concatenate([np.full(N, s), np.full(N, 1000.0 - u0)]))
        sol = solver.solve(raise_error=False)
        os_t.append(clock() - t0 - cost)
        worst = max(worst, abs(float(sol.x[0]) - ref))
        active += abs(free[0] - ref) > 1e-9
    d_med, d_p99 = np.median(daqp_t) / 1e3, np.percentile(daqp_t, 99) / 1e3
    o_med, o_p99 = np.median(os_t) / 1e3, np.percentile(os_t, 99) / 1e3
    print(f"the constrained MPC's QP (N = {N}, voltage and slew bounds) on {len(states)} "
          f"logged states ({active} with an active bound), microseconds per solve")
    print(f"  DAQP, every step (reused workspace):   median {d_med:7.2f}  p99 {d_p99:7.2f}")
    print(f"  OSQP, every step (warm start, 1e-10):  median {o_med:7.2f}  p99 {o_p99:7.2f}  "
          f"({o_med / d_med:.1f}x DAQP)")
    print(f"  largest |first move DAQP - OSQP|: {worst:.2e} V")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args()
    rig = ts.RigParams()
    inputs = _inputs(rig)
    lam = FAST_LAM
    cases = {
        "paper's MPC (closed form, compiled)": lambda: ts.MPC.from_rig(rig),
        "constrained MPC (DAQP when a bound is active)": lambda: PredictiveMPC.from_rig(
            rig, lam=lam),
        "constrained MPC + Kalman": lambda: PredictiveMPC.from_rig(rig, lam=lam,
                                                                   estimator="kalman"),
        "constrained MPC + d extrapolation": lambda: PredictiveMPC.from_rig(rig, lam=lam,
                                                                            d_order=1),
        "constrained MPC without preview": lambda: PredictiveMPC.from_rig(rig, lam=lam,
                                                                      preview="extrapolate"),
        "MPSMC": lambda: MPSMC.from_rig(rig),
        "PID": lambda: PID.from_rig(rig),
        "MPC + inverse PI": lambda: Compensated.from_rig(
            rig, PredictiveMPC.from_rig(rig, lam=lam, constrained=False, slew=False)),
    }
    print(f"controller step on {len(inputs)} logged inputs x {args.repeat}, microseconds")
    t_end = time.perf_counter() + 0.5
    while time.perf_counter() < t_end:  # let the CPU settle at its clock before timing
        _time(cases["paper's MPC (closed form, compiled)"], inputs[:100], 1)
    base = None
    for name, make in cases.items():
        _time(make, inputs[:200], 1)  # warm-up
        med, p99, ctl = _time(make, inputs, args.repeat)
        base = base or med
        qp = ""
        if getattr(ctl, "qp_solves", 0):
            qp = (f"  QP on {ctl.qp_solves}/{len(inputs)} steps, "
                  f"{ctl.qp_iterations / ctl.qp_solves:.1f} DAQP iterations each (warm)")
        print(f"  {name:46s} median {med:7.2f}  p99 {p99:7.2f}  ({med / base:5.1f}x the paper's)"
              f"{qp}")
    qp_comparison(rig, inputs)


if __name__ == "__main__":
    main()
