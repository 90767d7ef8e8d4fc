"""One control sample of the default rig in closed form: slew-limited amplifier, Bouc-Wen,
first-order-hold kernel.

:class:`~twostage.plant.piezo.HystereticPlant` evaluates, each sample, the amplifier's
output ``v_j`` at the substep points ``t_j`` (:class:`~twostage.plant.amplifier.Amplifier`),
the Bouc-Wen operator along it (:mod:`twostage.hysteresis.bouc_wen`) and the kernel sum
``K @ u_eff`` (:func:`~twostage.plant.piezo.foh_kernel`). For the default rig the three
compose into a sum whose terms depend on the sample only through a handful of scalars,
so it needs no arrays:

- the amplifier moves the distance ``w_j = min(r_j, D)`` by the substep point ``j``, with
  ``r_j = slew_rate t_j`` and ``D = |clip(u) - v_0|``, in the direction ``s = sign(u - v_0)``;
  the first ``m`` points (``r_j < D``) are on the ramp, the rest at ``D``;
- along a monotone input Bouc-Wen is ``s z = zbar(w)``, ``zbar`` one or two pieces of
  ``zbar = z_inf + (z_s - z_inf) exp(-c (w - w_s))`` (``z_inf = alpha / c``, ``c = b +- g``;
  ``z_s + alpha (w - w_s)`` for ``c = 0``), the second piece from the zero crossing
  ``w_0`` of ``zbar`` on;
- so ``sum_j K_j zbar(w_j)`` over the ramp points is a combination of the prefix sums
  ``sum_{j<i} K_j``, ``sum_{j<i} K_j r_j`` and ``sum_{j<i} K_j exp(-c r_j)``, computed once,
  and over the points at ``D`` one value times the remaining ``sum K_j``.

``K @ u_eff = gain (v_0 sum K + s sum K_j w_j - s sum K_j zbar(w_j))``: the same number
as the array path to rounding (tested over random command sequences, zero crossings and
rail hits included) at a tenth of the cost. :meth:`SampleMap.advance` returns None where
the closed form does not apply (an ideal amplifier, an exponent that could overflow) and
the plant takes the array path.
"""

from __future__ import annotations

import math
from bisect import bisect_left, bisect_right

from ..hysteresis.bouc_wen import BoucWen, zero_crossing
from ..linear import Array
from .amplifier import Amplifier

#: The largest ``c D`` the closed form accepts: ``exp(c w_0)`` and ``exp(-c r_j)`` stay
#: far from overflow and underflow.
MAX_EXPONENT = 600.0


def _prefix(values: list[float]) -> list[float]:
    """``[0, v_0, v_0 + v_1, ...]``."""
    out = [0.0]
    for v in values:
        out.append(out[-1] + v)
    return out


class SampleMap:
    """``K @ u_eff`` of one sample for the amplifier ``amp`` feeding the operator ``bw``.

    Parameters
    ----------
    amp
        the plant's amplifier (its ``v`` is read and moved)
    bw
        the plant's Bouc-Wen operator (its ``v`` and ``z`` are read and moved)
    K
        (2, substeps + 1) the first-order-hold kernel
    times
        (substeps + 1,) the substep points in [0, dt] [s]
    """

    def __init__(self, amp: Amplifier, bw: BoucWen, K: Array, times: Array) -> None:
        self.amp, self.bw = amp, bw
        self.usable = math.isfinite(amp.slew_rate) and amp.slew_rate > 0.0
        reach = [amp.slew_rate * float(t) for t in times] if self.usable else [0.0]
        self._reach = reach
        self._n = len(reach)
        self._r_end = reach[-1]
        self._rails = (amp.u_min, amp.u_max)
        self._alpha = bw.alpha
        self._c_max = bw.b + abs(bw.g)
        k0, k1 = K.tolist()
        self._k0, self._k1 = _prefix(k0), _prefix(k1)
        self._r0 = _prefix([k * r for k, r in zip(k0, reach)])
        self._r1 = _prefix([k * r for k, r in zip(k1, reach)])
        # per branch slope c: (c, z_inf = alpha / c, prefix sums of K_j basis(r_j)),
        # basis(r) = exp(-c r), or r for c = 0 (then z_inf is not used)
        tables = []
        for c in (bw.b + bw.g, bw.b - bw.g):
            basis = [math.exp(-c * r) if c > 0.0 else r for r in reach]
            tables.append((c, bw.alpha / c if c > 0.0 else 0.0,
                           _prefix([k * f for k, f in zip(k0, basis)]),
                           _prefix([k * f for k, f in zip(k1, basis)])))
        self._up, self._down = tables

    def advance(self, u: float) -> tuple[float, float] | None:
        """``K @ u_eff`` (two floats) for the command ``u`` [V] held over the sample, the
        amplifier's and the operator's memories moved to its end; None (nothing moved)
        where the closed form does not apply."""
        amp, bw = self.amp, self.bw
        v0 = amp.v
        if bw.v != v0 or not self.usable:
            return None
        lo, hi = self._rails
        d = (lo if u < lo else hi if u > hi else u) - v0
        if d >= 0.0:
            s, D = 1.0, d
        else:
            s, D = -1.0, -d
        if self._c_max * D > MAX_EXPONENT:
            return None
        reach, n, K0, K1, alpha = self._reach, self._n, self._k0, self._k1, self._alpha
        m = bisect_left(reach, D)  # the points on the ramp, r_j < D; the rest are at D
        w_end = self._r_end if self._r_end < D else D
        f0, f1 = K0[n] - K0[m], K1[n] - K1[m]  # the weights of the points at D
        kw0, kw1 = self._r0[m] + D * f0, self._r1[m] + D * f1  # sum_j K_j w_j
        zz0 = s * bw.z
        # zbar = a + e basis(w) on its first piece (from w = 0, zbar = zz0) ...
        c, z_inf, T0, T1 = self._up if zz0 >= 0.0 else self._down
        if c > 0.0:
            a, e = z_inf, zz0 - z_inf
        else:
            a, e = zz0, alpha
        if zz0 >= 0.0 or alpha <= 0.0 or (w0 := zero_crossing(zz0, alpha, c)) >= D:
            zD = a + e * (math.exp(-c * D) if c > 0.0 else D)
            kz0 = a * K0[m] + e * T0[m] + zD * f0
            kz1 = a * K1[m] + e * T1[m] + zD * f1
            z_end = a + e * (math.exp(-c * w_end) if c > 0.0 else w_end)
        else:  # ... up to its zero crossing w0, then a2 + e2 basis(w) (from w0, zbar = 0)
            p = bisect_right(reach, w0, 0, m)  # the ramp points on the first piece
            c2, z_inf2, U0, U1 = self._up
            if c2 > 0.0:
                a2, e2 = z_inf2, -z_inf2 * math.exp(c2 * w0)
            else:
                a2, e2 = -alpha * w0, alpha
            zD = a2 + e2 * (math.exp(-c2 * D) if c2 > 0.0 else D)
            kz0 = (a * K0[p] + e * T0[p] + a2 * (K0[m] - K0[p]) + e2 * (U0[m] - U0[p])
                   + zD * f0)
            kz1 = (a * K1[p] + e * T1[p] + a2 * (K1[m] - K1[p]) + e2 * (U1[m] - U1[p])
                   + zD * f1)
            if w_end <= w0:
                z_end = a + e * (math.exp(-c * w_end) if c > 0.0 else w_end)
            else:
                z_end = a2 + e2 * (math.exp(-c2 * w_end) if c2 > 0.0 else w_end)
        gain = bw.gain
        amp.v = bw.v = v0 + s * w_end
        bw.z = s * z_end
        return gain * (v0 * K0[n] + s * (kw0 - kz0)), gain * (v0 * K1[n] + s * (kw1 - kz1))
