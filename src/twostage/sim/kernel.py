"""The batch engine's compiled loop: the same arithmetic as its numpy loop, one scenario at a
time, compiled by numba (the optional ``fast`` extra).

:func:`twostage.sim.batch.simulate_batch` builds every scenario's coefficients once
(the MPC's law, eq. (8)'s first-order-hold map, the amplifier, the Bouc-Wen constants,
the I/O delay, the load-cell chain, the creep elements, the references and the noise);
the loop over samples is then either numpy operations over all scenarios or, when numba
is installed, :func:`run` -- a scalar loop per scenario that numba compiles to machine
code (about 10x faster here: the numpy loop spends its time in many small array
operations per sample). Both give the single-run engine's numbers to rounding (tested
against each other and against :func:`twostage.simulate`). Prandtl-Ishlinskii rows are
not compiled: a batch with one runs the numpy loop.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..hysteresis.bouc_wen import zero_crossing as _zero_crossing

_COMPILED: Any = None


def available() -> bool:
    """Whether numba is installed (the compiled loop can run)."""
    try:
        import numba  # noqa: F401
    except ImportError:
        return False
    return True


def _round_half_even(x: float) -> float:
    """``numpy.round`` of a scalar (halves to even)."""
    r = float(math.floor(x + 0.5))
    if r - x == 0.5 and r % 2.0 != 0.0:
        r -= 1.0
    return r


def _relax(z: float, w: float, alpha: float, c: float) -> float:
    """One Bouc-Wen branch from ``z`` over an input increase ``w`` (see batch._bouc_wen_up)."""
    if c > 0.0:
        z_inf = alpha / c
        return z_inf + (z - z_inf) * math.exp(-c * w)
    return z + alpha * w


def _bouc_wen_up(z0: float, w: float, alpha: float, b: float, g: float) -> float:
    """:func:`twostage.sim.batch._bouc_wen_up` for one scenario and one point."""
    if z0 >= 0.0:
        return _relax(z0, w, alpha, b + g)
    c = b - g
    if alpha <= 0.0:
        return _relax(z0, w, alpha, c)
    w_zero = _zero_crossing(z0, alpha, c)
    if w <= w_zero:
        return _relax(z0, min(w, w_zero), alpha, c)
    return _relax(0.0, max(w - w_zero, 0.0), alpha, b + g)


def _run(n: int, M: int, horizon: int, dt: float, times: Any, G: Any, K: Any, u_lim: Any,
         kf_nom: Any, pre_nom: Any, Phi: Any, Kf: Any, slew: Any, rails: Any, kf_true: Any,
         pre_true: Any, is_bw: Any, hyst: Any, whole: Any, switch: Any, pole: Any, lsb: Any,
         adc: Any, drift: Any, gammas: Any, ce: Any, ca: Any, cc: Any, R: Any, noise: Any,
         force_log: Any, u_log: Any) -> None:  # pragma: no cover - compiled (tested)
    S = G.shape[0]
    D = ce.shape[1]
    path = np.empty(M + 1)
    path_a = np.empty(M + 1)
    u_eff = np.empty(M + 1)
    y = np.empty(D)
    history = np.zeros(4)
    for s in range(S):
        x0 = 0.0
        x1 = 0.0
        v = 0.0
        z = 0.0
        hv = 0.0
        u = 0.0
        p0 = 0.0
        p1 = 0.0
        x_prev = 0.0
        filtered = 0.0
        for i in range(4):
            history[i] = 0.0
        for d in range(D):
            y[d] = 0.0
        alpha, b, g, gain = hyst[s, 0], hyst[s, 1], hyst[s, 2], hyst[s, 3]
        sw = switch[s]
        wh = whole[s]
        for k in range(n):
            force = pre_true[s] + kf_true[s] * x0                          # measure
            filtered = force if k == 0 else pole[s] * filtered + (1.0 - pole[s]) * force
            measured = filtered + noise[s, k] + drift[s] * k
            if lsb[s] > 0.0:
                measured = min(max(_round_half_even(measured / lsb[s]) * lsb[s], -adc[s]),
                               adc[s])
            xm = (measured - pre_nom[s]) / kf_nom[s]                        # estimate
            xd = 0.0 if k == 0 else (xm - x_prev) / dt
            x_prev = xm
            pre = 0.0                                                      # eq. (21)-(23)
            for i in range(horizon):
                pre += R[s, k + 1 + i] * G[s, i]
            if k == 0:
                du = pre - K[s, 0] - (K[s, 1] * xm + K[s, 2] * xd + K[s, 3] * u)
            else:
                du = (pre - K[s, 0] - (K[s, 4] * xm + K[s, 5] * xd + K[s, 6] * u)
                      + (K[s, 7] * p0 + K[s, 8] * p1))
            u = min(max(u + du, u_lim[s, 0]), u_lim[s, 1])
            p0, p1 = xm, xd
            force_log[s, k] = force
            u_log[s, k] = u
            for i in range(3, 0, -1):                                      # the delay
                history[i] = history[i - 1]
            history[0] = u
            after, before = history[wh], history[wh + 1]
            target = min(max(after, rails[s, 0]), rails[s, 1])             # amplifier
            if sw > 0:
                first = min(max(before, rails[s, 0]), rails[s, 1])
                for q in range(M + 1):
                    delta = first - v
                    reach = slew[s] * times[q] if math.isfinite(slew[s]) else math.inf
                    path_a[q] = v + min(max(delta, -reach), reach)
                start = path_a[sw]
                for q in range(M + 1):
                    if q > sw:
                        late = slew[s] * max(q - sw, 0) * dt / M if math.isfinite(slew[s]) \
                            else math.inf
                        path[q] = start + min(max(target - start, -late), late)
                    else:
                        path[q] = path_a[q]
            else:
                for q in range(M + 1):
                    delta = target - v
                    reach = slew[s] * times[q] if math.isfinite(slew[s]) else math.inf
                    path[q] = v + min(max(delta, -reach), reach)
            v = path[M]
            if is_bw[s]:                                                   # hysteresis
                if sw > 0:  # two monotone pieces: up to and from the switch
                    h_sw = path[sw]
                    s_a = 1.0 if h_sw - hv >= 0.0 else -1.0
                    z_sw = 0.0
                    for q in range(sw + 1):
                        zq = s_a * _bouc_wen_up(s_a * z, s_a * (path[q] - hv), alpha, b, g)
                        u_eff[q] = gain * (path[q] - zq)
                        z_sw = zq
                    s_b = 1.0 if path[M] - h_sw >= 0.0 else -1.0
                    zq = z_sw
                    for q in range(sw + 1, M + 1):
                        zq = s_b * _bouc_wen_up(s_b * z_sw, s_b * (path[q] - h_sw), alpha, b, g)
                        u_eff[q] = gain * (path[q] - zq)
                    z = zq
                else:
                    sign = 1.0 if path[M] - hv >= 0.0 else -1.0
                    zq = z
                    for q in range(M + 1):
                        zq = sign * _bouc_wen_up(sign * z, sign * (path[q] - hv), alpha, b, g)
                        u_eff[q] = gain * (path[q] - zq)
                    z = zq
            else:
                for q in range(M + 1):
                    u_eff[q] = path[q]
            hv = path[M]
            if gammas[s] != 0.0:                                           # creep
                total = 0.0
                for d in range(D):
                    total += y[d]
                w0 = u_eff[0]
                u_eff[0] = w0 + gammas[s] * total
                for q in range(1, M + 1):
                    w1 = u_eff[q]
                    total = 0.0
                    for d in range(D):
                        y[d] = ce[s, d] * y[d] + ca[s, d] * w0 + cc[s, d] * (w1 - w0)
                        total += y[d]
                    u_eff[q] = w1 + gammas[s] * total
                    w0 = w1
            f0 = 0.0                                                       # eq. (8), FOH
            f1 = 0.0
            for q in range(M + 1):
                f0 += Kf[s, 0, q] * u_eff[q]
                f1 += Kf[s, 1, q] * u_eff[q]
            x0, x1 = (Phi[s, 0, 0] * x0 + Phi[s, 0, 1] * x1 + f0,
                      Phi[s, 1, 0] * x0 + Phi[s, 1, 1] * x1 + f1)


def run(**arrays: Any) -> None:
    """Run the compiled loop (numba compiles it on first use, cached on disk when it can)."""
    global _COMPILED
    if _COMPILED is None:
        import numba

        jit = numba.njit(cache=True, fastmath=False)
        g = globals()
        for name in ("_round_half_even", "_relax", "_zero_crossing", "_bouc_wen_up"):
            g[name] = jit(g[name])
        _COMPILED = jit(_run)
    _COMPILED(*(arrays[k] for k in _ARGS))


_ARGS = ("n", "M", "horizon", "dt", "times", "G", "K", "u_lim", "kf_nom", "pre_nom", "Phi",
         "Kf", "slew", "rails", "kf_true", "pre_true", "is_bw", "hyst", "whole", "switch",
         "pole", "lsb", "adc", "drift", "gammas", "ce", "ca", "cc", "R", "noise", "force_log",
         "u_log")
