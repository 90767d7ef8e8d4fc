"""Controller step time: the paper's MPC (precomputed gain) against OSQP on the same problem.

Prints median and 99th percentile per step in microseconds, measured in one run,
and the ratio OSQP / closed form. Needs the ``bench`` extra (osqp):

    pip install -e '.[bench]' && python benchmarks/bench_controller.py

The OSQP problem is the same cost (eq. 19) as a QP in dU, with the voltage
bounds u_min <= U_{k-1} + cumsum(dU) <= u_max as constraints (inactive in these
states, so both solve the same problem), warm-started, with tight tolerances;
its answer is checked against the closed form. The strongest numpy baseline --
the same folded law, every array precomputed, behind the same ``step(x, r)``
interface (:class:`NumpyGain`) -- is printed with its agreement; the naive one that
rebuilds the law's arrays each step is printed beside it, labelled as such.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from _timer import call_times, overhead

import twostage as ts


def _states(rig: ts.RigParams, n: int) -> tuple[list[tuple[float, float]], list[list[float]]]:
    """Realistic controller inputs, logged from a closed-loop 1 Hz sine run."""
    res = ts.simulate(rig, ts.MPC.from_rig(rig), ts.references.Sine(
        mean=3000.0, amplitude=1000.0, freq=1.0), duration=n * rig.controller.dt)
    kf, pre = rig.force_per_displacement, rig.load.preload
    x = (res.force_measured - pre) / kf
    xdot = np.concatenate([[0.0], np.diff(x) / rig.controller.dt])
    r = np.concatenate([res.reference, np.full(20, res.reference[-1])])
    N = rig.controller.horizon
    return list(zip(x.tolist(), xdot.tolist())), [r[k + 1:k + 1 + N].tolist() for k in range(n)]


def _percentiles(ns: list[float] | list[int]) -> tuple[float, float]:
    a = np.array(ns) / 1e3
    return float(np.median(a)), float(np.percentile(a, 99))


def bench_closed_form(ctl: ts.MPC, xs, rs, repeat: int) -> list[float]:  # type: ignore[no-untyped-def]
    out: list[float] = []
    cost = overhead()  # the clock's own cost, subtracted from every timing (benchmarks/_timer.py)
    for _ in range(repeat):
        ctl.reset()
        out += call_times(ctl.step, zip(xs, rs), cost=cost)
    return out


def bench_numpy(ctl: ts.MPC, xs, rs, repeat: int) -> list[float]:  # type: ignore[no-untyped-def]
    d = ctl.law
    gain, kz, kd, A, B = d.gain * 1e-3, d.k_z, d.k_d, d.model.A, d.model.B
    c0 = d.offset
    clock, cost = time.perf_counter_ns, overhead()
    out: list[float] = []
    for _ in range(repeat):
        u, xp = 0.0, None
        for x, r in zip(xs, rs):
            t0 = clock()
            xv = np.asarray(x)
            dist = np.zeros(2) if xp is None else xv - A @ xp - B * u
            du = gain @ np.asarray(r) - c0 - kz @ np.array([xv[0], xv[1], u]) - kd @ dist
            u = float(np.clip(u + du, d.u_min, d.u_max))
            xp = xv
            out.append(clock() - t0 - cost)
    return out


class NumpyGain:
    """The strongest numpy baseline (issue 19): the paper's folded law of
    :mod:`twostage.control.law` -- ``dU = gain . R - offset - k_x . X - k_u U_{k-1} +
    k_prev . X_{k-1}`` (``k_z . [X, U_{k-1}]`` at the first step) -- as one precomputed
    coefficient row and one dot product per step on ``[R, X, U_{k-1}, X_{k-1}]``, behind
    the controller's own interface (``reset``, ``step(x, r)``)."""

    def __init__(self, ctl: ts.MPC) -> None:
        d = ctl.law
        gain = np.asarray(d.gain, dtype=float) * 1e-3  # V/kN -> V/N: r in newtons
        kx, kp, kz = (np.asarray(v, dtype=float) for v in (d.k_x, d.k_prev, d.k_z))
        self.coef = np.concatenate([gain, -kx, [-float(d.k_u)], kp])
        self.coef_first = np.concatenate([gain, -kz[:2], [-float(kz[2])], [0.0, 0.0]])
        self.offset = float(d.offset)
        self.u_min, self.u_max = d.u_min, d.u_max
        self.reset()

    def reset(self) -> None:
        self.u, self.x_prev, self.first = 0.0, (0.0, 0.0), True

    def step(self, x, r):  # type: ignore[no-untyped-def]
        coef = self.coef_first if self.first else self.coef
        du = float(coef.dot(np.array([*r, *x, self.u, *self.x_prev]))) - self.offset
        self.u = min(max(self.u + du, self.u_min), self.u_max)
        self.x_prev, self.first = (x[0], x[1]), False
        return self.u


def bench_numpy_gain(ctl: ts.MPC, xs, rs, repeat: int) -> tuple[list[float], float]:  # type: ignore[no-untyped-def]
    """:class:`NumpyGain`'s step times [ns], and its largest |U - U_closed_form| [V]."""
    base = NumpyGain(ctl)
    cost = overhead()
    out: list[float] = []
    for _ in range(repeat):
        base.reset()
        out += call_times(base.step, zip(xs, rs), cost=cost)
    base.reset()
    ctl.reset()
    worst = max(abs(base.step(x, r) - ctl.step(x, r)) for x, r in zip(xs, rs))
    return out, worst


def bench_osqp(ctl: ts.MPC, xs, rs, repeat: int) -> tuple[list[float], float]:  # type: ignore[no-untyped-def]
    import osqp
    import scipy.sparse as sp

    d = ctl.law
    N = d.horizon
    Hs = d.hessian / 2.0  # H'H + lam I
    P = sp.csc_matrix(np.triu(Hs))
    T = sp.csc_matrix(np.tril(np.ones((N, N))))  # U_{k+i} = U_{k-1} + sum_{j<=i} dU_j
    solver = osqp.OSQP()
    solver.setup(P=P, q=np.zeros(N), A=T, l=np.full(N, d.u_min), u=np.full(N, d.u_max),
                 eps_abs=1e-9, eps_rel=1e-9, max_iter=20000, polishing=False, verbose=False,
                 warm_starting=True)
    A, B = d.model.A, d.model.B
    clock, cost = time.perf_counter_ns, overhead()
    out: list[float] = []
    worst = 0.0
    for _ in range(repeat):
        ctl.reset()
        u, xp = 0.0, None
        for x, r in zip(xs, rs):
            t0 = clock()
            xv = np.asarray(x)
            dist = np.zeros(2) if xp is None else xv - A @ xp - B * u
            z = np.array([xv[0], xv[1], u])
            rhs = d.H.T @ (np.asarray(r) / 1e3 - d.model.y_offset - d.P @ z
                           - d.L @ np.tile(dist, N))
            solver.update(q=-rhs, l=np.full(N, d.u_min - u), u=np.full(N, d.u_max - u))
            sol = solver.solve(raise_error=False)
            u_new = float(np.clip(u + sol.x[0], d.u_min, d.u_max))
            out.append(clock() - t0 - cost)
            u_ref = ctl.step(x, r)  # the closed form on the same input, outside the timing
            worst = max(worst, abs(u_new - u_ref))
            u, xp = u_ref, xv
    return out, worst


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=2000)
    parser.add_argument("--repeat", type=int, default=10)
    args = parser.parse_args()
    rig = ts.RigParams()
    xs, rs = _states(rig, args.steps)
    ctl = ts.MPC.from_rig(rig)
    bench_closed_form(ctl, xs, rs, 1)  # warm-up
    cf_med, cf_p99 = _percentiles(bench_closed_form(ctl, xs, rs, args.repeat))
    ng_times, ng_worst = bench_numpy_gain(ctl, xs, rs, args.repeat)
    ng_med, ng_p99 = _percentiles(ng_times)
    np_med, np_p99 = _percentiles(bench_numpy(ctl, xs, rs, max(1, args.repeat // 2)))
    print(f"controller step, {args.steps * args.repeat} steps, horizon {ctl.horizon}, "
          "default rig (Table 1), microseconds per step")
    print(f"  paper's MPC, closed form (twostage.MPC.step): median {cf_med:6.2f}  "
          f"p99 {cf_p99:6.2f}")
    print(f"  numpy, the folded law precomputed (baseline): median {ng_med:6.2f}  "
          f"p99 {ng_p99:6.2f}  ({ng_med / cf_med:.1f}x the closed form; same U to "
          f"{ng_worst:.1e} V)")
    print(f"  numpy, the law rebuilt from arrays each step: median {np_med:6.2f}  "
          f"p99 {np_p99:6.2f}  ({np_med / cf_med:.1f}x; a naive baseline, not the strongest)")
    try:
        times, worst = bench_osqp(ctl, xs, rs, max(1, args.repeat // 5))
    except ImportError:
        print("  OSQP: not installed (pip install -e '.[bench]')")
        return
    os_med, os_p99 = _percentiles(times)
    print(f"  OSQP, same QP with voltage bounds, warm start: median {os_med:6.2f}  "
          f"p99 {os_p99:6.2f}  ({os_med / cf_med:.0f}x the closed form)")
    print(f"  largest |U_osqp - U_closed_form| over the run: {worst:.2e} V")


if __name__ == "__main__":
    main()
