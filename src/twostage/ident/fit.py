"""Fitting the rig's model to bench logs: eq. (8) from a step, hysteresis from sines.

The model is the simulator's: an input-side hysteresis ``u_eff = H[v]`` (Bouc-Wen,
Prandtl-Ishlinskii or none, the library's own operators with ``normalise``), the
linear dynamics of eq. (8) ``x'' + 2 zeta wn x' + wn^2 x = beta u_eff``, and the
force map ``F = F0 + K_F x``. The force alone fixes ``wn``, ``zeta``, the static
force per volt ``G = K_F beta / wn^2`` and ``F0``; ``beta`` needs a displacement
column (else the stack's displacement per volt, ``beta / wn^2``, is taken from the
base configuration).

Both fits are least squares on the simulated response (``scipy.optimize.least_squares``;
the response by :func:`unit_response`, exact for an input linear between samples).
Parameters that enter linearly (``G``, ``F0``, ``beta``) are eliminated by linear least
squares inside (variable projection), so the search is over ``wn, zeta`` or the
hysteresis shape only. Standard errors come from the Jacobian of the full parameter
set at the optimum, ``s^2 (J^T J)^-1`` with ``s^2`` the residual variance; the fit
quality is the normalised RMS of the residual and the "% fit" ``100 (1 - ||e|| /
||y - mean(y)||)``.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.interpolate
import scipy.optimize
import scipy.signal

from ..errors import DataError
from ..hysteresis import BoucWen, Hysteresis, NoHysteresis, PrandtlIshlinskii
from ..linear import Array, expm
from .data import TestLog

#: Points per sample interval at which the input path is rebuilt and the hysteresis
#: evaluated (the simulator uses 10 substeps as well).
FINE = 10


def input_path(v: Array, fine: int = FINE, slew: float | None = None) -> Array:
    """The voltage between samples, ``fine`` points per interval [V].

    With ``slew`` (the amplifier's slew rate times the sample time [V per sample]) the
    voltage moves from each sample towards the next at that rate and holds: what a
    slew-limited amplifier driven by a sample-and-hold command does; with ``slew = inf``
    it jumps to the next value at once. Without it the voltage is linear between samples.
    """
    v = np.asarray(v, dtype=float)
    frac = np.arange(fine) / fine
    dv = np.diff(v)
    if slew is None:
        steps = dv[:, None] * frac[None, :]
    elif not np.isfinite(slew):  # an ideal amplifier: the new voltage from the sample on
        # (the point at the sample halfway, so the linear pieces around it are symmetric
        # about the jump: no net delay of the input)
        steps = np.where(frac[None, :] > 0, 1.0, 0.5) * dv[:, None]
    else:
        steps = np.sign(dv)[:, None] * np.minimum(np.abs(dv)[:, None], slew * frac[None, :])
    return np.concatenate([(v[:-1, None] + steps).ravel(), v[-1:]])


def slew_of(log: TestLog) -> float:
    """The amplifier's slew in a log: its largest voltage change per sample [V], or inf when
    the amplifier does not limit it.

    A slew-limited amplifier takes a step in several samples of the same largest change; an
    ideal one in single jumps. Modelling an ideal jump as a ramp over one sample would
    delay the input by half a sample and bias ``wn`` (by 2.6x on the simulated rig with an
    ideal amplifier), so a log whose large changes are all single samples gets inf: the
    voltage jumps at the start of the sample, as a sample-and-hold output does.
    """
    dv = np.abs(np.diff(log.voltage))
    largest = float(np.max(dv)) if len(dv) else 0.0
    big = dv > 0.5 * largest
    if largest > 0 and not np.any(big[1:] & big[:-1]):
        return float("inf")
    return largest


def foh_filter(wn: float, zeta: float, h: float) -> tuple[Array, Array]:
    """Eq. (8) per unit beta, ``y'' + 2 zeta wn y' + wn^2 y = u``, with ``u`` linear over each
    step ``h`` (first-order hold), as the digital filter ``(num, den)`` from ``u`` to ``y``.

    The hold map ``s_{k+1} = Phi s_k + g0 u_k + g1 u_{k+1}`` (:func:`twostage.linear.expm`
    of the augmented matrix) becomes ``w_{k+1} = Phi w_k + b u_k``, ``y_k = w_k[0] + d u_k``
    with ``w = s - g1 u``, ``b = Phi g1 + g0``, ``d = g1[0]``; its transfer function in closed
    form (the 2 x 2 adjugate):

        den = [1, -tr Phi, det Phi],
        num = [d, b_0 - d tr Phi, d det Phi - Phi_11 b_0 + Phi_01 b_1].

    Each coefficient is a sum of terms of its own size (``h^2`` for ``num``), so it is exact
    to rounding at any step; ``scipy.signal.ss2tf`` formed the numerator (about 1e-11 at
    10 kHz) as a difference of order-one polynomials, with a relative jitter of 1e-6 that a
    finite-difference Jacobian took for the parameters' effect.
    """
    Ac = np.array([[0.0, 1.0], [-wn * wn, -2.0 * zeta * wn]])
    M = np.zeros((4, 4))
    M[:2, :2] = Ac
    M[1, 2] = 1.0  # the input enters y''
    M[2, 3] = 1.0  # the input's slope over a step
    E = expm(M * h)
    Phi = E[:2, :2]
    g1 = E[:2, 3] / h
    g0 = E[:2, 2] - g1
    b = Phi @ g1 + g0
    d = float(g1[0])
    tr = float(Phi[0, 0] + Phi[1, 1])
    det = float(Phi[0, 0] * Phi[1, 1] - Phi[0, 1] * Phi[1, 0])
    num = np.array([d, float(b[0]) - d * tr,
                    d * det - float(Phi[1, 1] * b[0]) + float(Phi[0, 1] * b[1])])
    return num, np.array([1.0, -tr, det])


def unit_response(t: Array, u: Array, wn: float, zeta: float, *, fine: int = 1,
                  delay: float = 0.0) -> Array:
    """y of ``y'' + 2 zeta wn y' + wn^2 y = u`` from equilibrium at ``u[0]``, at every
    ``fine``-th point of ``u`` (with ``delay``: the input delayed by that many samples).

    ``u`` is given at ``len(t) - 1`` intervals times ``fine`` points (plus the last), and
    taken linear between its points (first-order hold), integrated exactly
    (:func:`foh_filter` through ``scipy.signal.lfilter``). A delayed input gives the
    delayed response: it is read between the fine points by a cubic spline (twice
    continuously differentiable in ``delay``, so a search over it sees a smooth cost),
    at rest before the log began.
    """
    u = np.asarray(u, dtype=float)
    h = float(t[1] - t[0]) / fine
    num, den = foh_filter(wn, zeta, h)
    # From equilibrium at u_0 (the stack resting at its first voltage): the response to
    # u - u_0 from rest, which starts at 0, so the filter's zero initial state is exact.
    u0 = float(u[0])
    dy = scipy.signal.lfilter(num, den, u - u0)
    if delay == 0.0:
        out: Array = u0 / (wn * wn) + dy[::fine]
        return out
    k = np.arange(len(dy), dtype=float)
    at = k[::fine] - delay * fine
    spline = scipy.interpolate.CubicSpline(k, dy, bc_type="clamped")
    shifted = np.where(at <= 0.0, 0.0, spline(np.clip(at, 0.0, k[-1])))
    out = u0 / (wn * wn) + shifted
    return out


def fit_quality(y: Array, y_fit: Array) -> tuple[float, float]:
    """(normalised RMS error, % fit) of a fit to ``y``."""
    e = y - y_fit
    spread = float(np.linalg.norm(y - y.mean()))
    nrmse = float(np.sqrt(np.mean(e * e)) / (np.ptp(y) or 1.0))
    return nrmse, 100.0 * (1.0 - float(np.linalg.norm(e)) / (spread or 1.0))


def _std_errors(fun: Callable[[Array], Array], p: Array,
                steps: Sequence[float] | None = None) -> Array:
    """Standard errors of ``p`` from the residual function's Jacobian at ``p`` (forward
    differences of ``steps``, default 1e-6 of each parameter)."""
    r0 = fun(p)
    J = np.empty((len(r0), len(p)))
    for j in range(len(p)):
        h = steps[j] if steps is not None else 1e-6 * max(abs(p[j]), 1e-12)
        q = p.copy()
        q[j] += h
        J[:, j] = (fun(q) - r0) / h
    dof = max(len(r0) - len(p), 1)
    s2 = float(r0 @ r0) / dof
    try:
        cov = s2 * np.linalg.inv(J.T @ J)
    except np.linalg.LinAlgError:
        return np.full(len(p), np.inf)
    return np.sqrt(np.maximum(np.diag(cov), 0.0))


#: The voltage timings a log may use, as the delay of the model's input in samples: row k's
#: voltage is the one applied over the sample that ended at t_k (``"applied"``: the
#: simulator's ``voltage_applied_V``, a driver's report) or the one commanded from t_k on
#: (``"command"``: a DAQ logging its DAC output, the paper's eq. (9)-(10) convention).
TIMINGS = {"applied": 0.0, "command": 1.0}
#: The range of the voltage's delay the ``"auto"`` timing searches [samples].
DELAY_BOUNDS = (-0.5, 3.0)
#: A fitted delay within this many samples of a timing convention is taken as it.
SNAP = 0.25
#: The significance a fitted force per volt needs (in standard errors) to be a response.
RESPONSE_SIGMAS = 5.0
#: The starts of the search: the guessed wn times these (and, with ``"auto"``, each timing).
WN_STARTS = (0.3, 1.0, 3.0)
#: At a converged fit a Gauss-Newton step removes less than this share of the residual's
#: square (:func:`gauss_newton_gain`; measured on exact and simulated logs: below 1e-9; the
#: optimiser stuck at its guess of the issue's 10 kHz log: 0.95).
OPTIMALITY_MAX = 1e-6


def gauss_newton_gain(jac: Any, residual: Any, active: Any = None) -> float:
    """The share of ``||r||^2`` one Gauss-Newton step ``dx = lstsq(J, r)`` would remove:
    ``||J dx||^2 / ||r||^2`` (0 at a minimum, where ``J^T r = 0``; scale-free, unlike the
    gradient's norm). Parameters held at a bound (``active`` nonzero) are left out."""
    J, r = np.asarray(jac, dtype=float), np.asarray(residual, dtype=float)
    if active is not None:
        J = J[:, np.asarray(active) == 0]
    rr = float(r @ r)
    if rr == 0.0 or J.size == 0:
        return 0.0
    cols = np.linalg.norm(J, axis=0)
    Js = J / np.where(cols > 0, cols, 1.0)  # columns scaled: lstsq well conditioned
    dx, *_ = np.linalg.lstsq(Js, r, rcond=None)
    proj = Js @ dx
    return float(proj @ proj) / rr


def native_samples(y: Array) -> Any:
    """The indices of a channel's own samples when it was interpolated linearly onto a finer
    grid (an MDF4 channel on another raster, a piecewise-linear CSV column): between them
    its second difference vanishes. None when every sample is its own."""
    n = len(y)
    if n < 16:
        return None
    d2 = np.abs(np.diff(y, 2))
    scale = max(float(np.max(np.abs(y))), 1e-300)
    kinks = np.flatnonzero(d2 > 1e-9 * scale) + 1
    if len(kinks) < 4 or len(kinks) > 0.6 * n:
        return None
    gaps = np.diff(kinks)
    m = int(np.bincount(gaps).argmax())
    if m < 2 or float(np.mean(gaps == m)) < 0.9:
        return None
    return np.arange(int(kinks[0]) % m, n, m)


@dataclass(frozen=True, kw_only=True, eq=False)
class LinearFit:
    """Eq. (8) and the force map fitted to a step (or square-wave) log.

    Attributes
    ----------
    wn [rad/s], zeta, beta [m/(V s^2)], force_gain K_F [N/m], preload F0 [N],
    force_per_volt G [N/V] and ``stderr`` (the same keys, and ``delay`` when it was fitted);
    ``fit_pct``, ``nrmse`` of the force; ``force_fit`` (n,) [N] and ``residual`` (n,) [N];
    ``beta_from``: "displacement" or "configuration"; ``delay``: the voltage's delay against
    the force [samples] and ``timing`` ("applied", "command", or "fitted" when neither);
    ``native``: the force's own samples (the fit's), None when all are; ``optimality``: the
    share of the residual's square a Gauss-Newton step would still remove
    """

    wn: float
    zeta: float
    beta: float
    force_gain: float
    preload: float
    force_per_volt: float
    stderr: dict[str, float]
    fit_pct: float
    nrmse: float
    force_fit: Array
    residual: Array
    beta_from: str
    log: TestLog
    displacement_weight: float = 0.0  #: N per m: how the displacement residual was weighed
    delay: float = 0.0
    timing: str = "applied"
    native: Any = None  #: (m,) int indices, or None
    optimality: float = 0.0

    @property
    def fitted_residual(self) -> Array:
        """The residual at the samples the fit used (the force's own) [N]."""
        out: Array = self.residual if self.native is None else self.residual[self.native]
        return out

    @property
    def fitted_force(self) -> Array:
        """The logged force at the samples the fit used (the force's own) [N]."""
        out: Array = self.log.force if self.native is None else self.log.force[self.native]
        return out


def _timing_delay(timing: str | float) -> float | None:
    """The fixed delay of a timing [samples], None for ``"auto"``."""
    if isinstance(timing, str):
        if timing == "auto":
            return None
        if timing not in TIMINGS:
            raise DataError(f"voltage timing {timing!r}: accepted auto, "
                            + ", ".join(TIMINGS))
        return TIMINGS[timing]
    return float(timing)


def timing_name(delay: float, fitted: bool) -> str:
    """What a delay [samples] is: "fitted" (a free delay, beyond :data:`SNAP` of every
    convention), the convention it equals ("applied", "command"), or "fixed" (given)."""
    if fitted:
        return "fitted"
    return next((name for name, value in TIMINGS.items() if delay == value), "fixed")


def fit_linear(log: TestLog, *, hysteresis: Hysteresis | None = None,
               static_gain: float | None = None, slew: float | None = None,
               guess: tuple[float, float] = (1000.0, 0.7),
               timing: str | float = "applied", delay_guess: float | None = None,
               multistart: bool = True) -> LinearFit:
    """Fit ``wn, zeta, G, F0`` (and ``beta``, and the voltage's delay) to a step log.

    The search starts from the guessed ``wn`` times each of :data:`WN_STARTS` (and, with
    ``timing = "auto"``, from each of :data:`TIMINGS`) and keeps the best; a fit that does
    not converge, or ends where it started, is refused (:class:`DataError`).

    Parameters
    ----------
    log
        the step or square-wave test (voltage on the stack, load cell)
    hysteresis
        the operator the voltage goes through first (None: none)
    static_gain
        ``beta / wn^2`` [m/V] to use when the log has no displacement
    slew
        the amplifier's voltage change per sample [V] (:func:`input_path`); None: linear
    guess
        starting ``(wn, zeta)``
    delay_guess
        the starting delay [samples] of ``timing = "auto"`` (default: each of
        :data:`TIMINGS`)
    multistart
        start from each of :data:`WN_STARTS` times the guess (False: the guess alone, to
        refine an earlier fit)
    timing
        the voltage's timing against the force: ``"applied"``, ``"command"``
        (:data:`TIMINGS`), ``"auto"`` (a voltage that jumps: the delay fitted within
        :data:`DELAY_BOUNDS`; one that ramps at a finite ``slew``, the measured voltage:
        ``"applied"``) or a delay [samples]
    """
    op = hysteresis if hysteresis is not None else NoHysteresis()
    path = input_path(log.voltage, slew=slew)
    t, f_all = log.t, log.force
    native = native_samples(f_all)
    sel: Any = slice(None) if native is None else native
    f = f_all[sel]
    x_meas = None if log.displacement is None else log.displacement[sel]
    if x_meas is None and static_gain is None:
        raise DataError(f"{log.source}: no displacement column, and no static gain "
                        "(beta / wn^2) to split beta from the force map")
    fixed = _timing_delay(timing)
    if fixed is None and slew is not None and np.isfinite(slew):
        # A voltage that ramps at the amplifier's slew rate is the stack's measured voltage,
        # sampled with the force: no delay between them. (On a ramp a delay cannot be told
        # from the stack's lag: on the simulated hysteretic rig a free delay settled at 1.09
        # samples with wn = 28 000 rad/s.) Only a voltage that jumps, a command, has its
        # timing fitted.
        fixed = TIMINGS["applied"]
    # Weights: first so that both channels weigh by their range, then (second pass) by the
    # inverse of each channel's residual RMS -- weighted least squares with the noise
    # levels estimated from the data, so a precise displacement sensor counts as such.
    x_scale = 1.0 if x_meas is None else float(np.ptp(f)) / max(float(np.ptp(x_meas)), 1e-30)
    gain0 = 0.0 if static_gain is None else float(static_gain)
    op.reset()
    u = op.response(path)  # a rate-independent operator: the delay commutes with it

    def response(wn: float, zeta: float, delay: float) -> Array:
        return unit_response(t, u, wn, zeta, fine=FINE, delay=delay)  # per unit beta

    def project(wn: float, zeta: float, delay: float
                ) -> tuple[Array, float, float, float, Array, Array]:
        y = response(wn, zeta, delay)[sel]
        A = np.column_stack([wn * wn * y, np.ones_like(y)])  # F = G wn^2 y + F0
        (G, F0), *_ = np.linalg.lstsq(A, f, rcond=None)
        beta = float(x_meas @ y / (y @ y)) if x_meas is not None else gain0 * wn * wn
        res_f = f - A @ np.array([G, F0])
        res_x = (x_meas - beta * y) * x_scale if x_meas is not None else np.zeros(0)
        return y, float(G), float(F0), beta, res_f, res_x

    def params(p: Array) -> tuple[float, float, float]:
        return float(p[0]), float(p[1]), float(p[2]) if fixed is None else float(fixed)

    def outer(p: Array) -> Array:
        _, _, _, _, rf, rx = project(*params(p))
        return np.concatenate([rf, rx])

    lo, hi = [1.0, 1e-3], [1e6, 10.0]
    scale = [100.0, 0.1]
    delays: tuple[float, ...] = (0.0,)
    if fixed is None:
        lo.append(DELAY_BOUNDS[0])
        hi.append(DELAY_BOUNDS[1])
        scale.append(0.1)
        delays = tuple(TIMINGS.values()) if delay_guess is None else (float(delay_guess),)

    def solve(start: Array) -> Any:
        return scipy.optimize.least_squares(outer, start, bounds=(lo, hi), x_scale=scale,
                                            xtol=1e-12, ftol=1e-12, gtol=1e-12)

    best: Any = None
    best_start: Any = None
    for factor in WN_STARTS if multistart else (1.0,):
        for d0 in delays:
            start = np.array([guess[0] * factor, guess[1]] + ([d0] if fixed is None else []))
            start = np.clip(start, np.array(lo) * 1.0001, np.array(hi) / 1.0001)
            sol = solve(start)
            if best is None or sol.cost < best.cost:
                best, best_start = sol, start
    sol = best
    origin = np.array(best_start[:2], dtype=float)  # where the kept search began (wn, zeta)
    y0, G0, _, _, rf0, _ = project(*params(sol.x))
    A0 = np.column_stack([sol.x[0] ** 2 * y0, np.ones_like(y0)])
    dof = max(len(f) - 2 - len(sol.x), 1)
    cov = float(rf0 @ rf0) / dof * np.linalg.pinv(A0.T @ A0)
    se_g = float(np.sqrt(max(cov[0, 0], 0.0)))
    if not G0 > RESPONSE_SIGMAS * se_g:
        raise DataError(f"{log.source}: the force does not follow the voltage (fitted force per "
                        f"volt {G0:.3g} +- {se_g:.2g} N/V, not {RESPONSE_SIGMAS:g} standard "
                        "errors above 0): is this a test of the stack, with its voltage and "
                        "the load cell?")
    if fixed is None:
        # A delay within SNAP of a timing convention is that convention: refit with it fixed
        # (one parameter fewer, wn and zeta as certain as with the timing known).
        d = float(sol.x[2])
        for value in TIMINGS.values():
            if abs(d - value) <= SNAP:
                fixed = value
                lo, hi, scale = lo[:2], hi[:2], scale[:2]
                sol = solve(sol.x[:2])
                break
    if x_meas is not None:  # the second pass, weighed by the channels' residual levels
        _, _, _, _, rf, rx = project(*params(sol.x))
        sf = float(np.sqrt(np.mean(rf * rf)))
        sx = float(np.sqrt(np.mean(rx * rx))) / x_scale
        x_scale = sf / max(sx, 1e-30)  # displacement residual in units of force noise
        sol = solve(sol.x)
    optimality = gauss_newton_gain(sol.jac, sol.fun, sol.active_mask)
    if sol.status <= 0 or optimality > OPTIMALITY_MAX:
        raise DataError(
            f"{log.source}: the fit of eq. (8) did not converge (solver status {sol.status}: "
            f"{sol.message}; a Gauss-Newton step would still remove {optimality:.2g} of the "
            f"residual's square, at most {OPTIMALITY_MAX:g} accepted): is it a step or "
            "square-wave test of the stack?")
    if multistart and np.allclose(sol.x[:2], origin, rtol=1e-9, atol=0.0):
        # (a refinement from an earlier optimum may rightly stay where it is)
        raise DataError(f"{log.source}: the fit of eq. (8) ended where it started (wn = "
                        f"{sol.x[0]:.6g} rad/s): the log does not inform it")
    wn, zeta, delay = params(sol.x)
    y_all = response(wn, zeta, delay)
    y, G, F0, beta, rf, _ = project(wn, zeta, delay)

    def full(p: Array) -> Array:  # every parameter free, for the standard errors
        w, z, g, f0 = (float(v) for v in p[:4])
        d = float(p[-1]) if fixed is None else float(fixed)
        yy = response(w, z, d)[sel]
        res = [f - (g * w * w * yy + f0)]
        if x_meas is not None:
            res.append((x_meas - float(p[4]) * yy) * x_scale)
        return np.concatenate(res)

    free = [wn, zeta, G, F0] + ([beta] if x_meas is not None else []) \
        + ([delay] if fixed is None else [])
    steps = [1e-6 * max(abs(v), 1e-12) for v in free]
    if fixed is None:
        steps[-1] = 1e-4  # samples
    se = _std_errors(full, np.array(free), steps=steps)
    kf = G * wn * wn / beta
    force_fit = G * wn * wn * y_all + F0
    nrmse, pct = fit_quality(f, f - rf)
    stderr = {"wn": float(se[0]), "zeta": float(se[1]), "force_per_volt": float(se[2]),
              "preload": float(se[3]),
              # without displacement beta = wn^2 x (static gain): its error is wn's, doubled
              "beta": float(se[4]) if x_meas is not None else float(2 * beta * se[0] / wn)}
    stderr["force_gain"] = float(kf * np.hypot(stderr["force_per_volt"] / G,
                                               stderr["beta"] / beta))
    if fixed is None:
        stderr["delay"] = float(se[-1])
    return LinearFit(wn=wn, zeta=zeta, beta=beta, force_gain=kf, preload=F0, force_per_volt=G,
                     stderr=stderr, fit_pct=pct, nrmse=nrmse, force_fit=force_fit,
                     residual=f_all - force_fit,
                     beta_from="displacement" if x_meas is not None else "configuration",
                     log=log, displacement_weight=x_scale if x_meas is not None else 0.0,
                     delay=delay, timing=timing_name(delay, fixed is None), native=native,
                     optimality=optimality)


#: Hysteresis models the fit knows: name -> (parameter names, bounds, start, builder).
def _bouc_wen(p: Sequence[float], u_min: float, u_max: float) -> Hysteresis:
    alpha, b, ratio = p
    return BoucWen(alpha=alpha, b=b, g=ratio * b, u_min=u_min, u_max=u_max, normalise=True)


def _pi(p: Sequence[float], u_min: float, u_max: float, n_plays: int = 10) -> Hysteresis:
    r_max, decay = p
    return PrandtlIshlinskii(n_plays=n_plays, r_max=r_max, decay=decay, u_min=u_min,
                             u_max=u_max, normalise=True)


MODELS: dict[str, dict[str, Any]] = {
    "bouc-wen": {"names": ("alpha", "b", "g_over_b"), "lo": (0.0, 1e-5, -1.0),
                 "hi": (0.95, 0.05, 1.0), "start": (0.2, 2e-3, 0.5), "build": _bouc_wen},
    "prandtl-ishlinskii": {"names": ("r_max", "decay"), "lo": (1.0, 0.0), "hi": (1200.0, 20.0),
                           "start": (100.0, 2.0), "build": _pi},
}


@dataclass(frozen=True, kw_only=True, eq=False)
class HysteresisFit:
    """A hysteresis model fitted to sine logs through the fitted linear dynamics.

    ``params`` and ``stderr`` by name (Bouc-Wen: alpha, b, g; Prandtl-Ishlinskii:
    r_max, decay); ``force_per_volt`` and ``preload`` re-fitted with it; ``fit_pct`` and
    ``nrmse`` over all sine logs; ``force_fit`` per log [N].
    """

    model: str
    params: dict[str, float]
    stderr: dict[str, float]
    force_per_volt: float
    preload: float
    fit_pct: float
    nrmse: float
    force_fit: list[Array] = field(default_factory=list)
    logs: list[TestLog] = field(default_factory=list)
    at_bound: list[str] = field(default_factory=list)  #: parameters stopped at a search bound

    def operator(self, u_min: float, u_max: float) -> Hysteresis:
        """The fitted operator."""
        if self.model == "bouc-wen":
            p = self.params
            return _bouc_wen((p["alpha"], p["b"], p["g"] / p["b"]), u_min, u_max)
        return _pi((self.params["r_max"], self.params["decay"]), u_min, u_max)


def fit_hysteresis(logs: Sequence[TestLog], linear: LinearFit, *, model: str, u_min: float,
                   u_max: float, slew: float | None = None) -> HysteresisFit:
    """Fit ``model``'s shape (and ``G``, ``F0``) to sine logs with ``linear``'s dynamics."""
    if model not in MODELS:
        raise DataError(f"hysteresis model {model!r}: accepted " + ", ".join(MODELS))
    if not logs:
        raise DataError("a hysteresis fit needs at least one sine log")
    spec = MODELS[model]
    wn, zeta = linear.wn, linear.zeta
    forces = np.concatenate([lg.force for lg in logs])
    # With displacement in every log (and beta from displacement), it enters the fit too,
    # weighed as in the linear fit.
    use_x = linear.displacement_weight > 0 and all(lg.displacement is not None for lg in logs)
    xs = np.concatenate([lg.displacement for lg in logs]) if use_x else np.zeros(0)
    w = linear.displacement_weight

    def responses(p: Sequence[float] | Array) -> Array:
        out = []
        for lg in logs:
            op = spec["build"](p, u_min, u_max)
            u = op.response(input_path(lg.voltage, slew=slew))
            out.append(unit_response(lg.t, u, wn, zeta, fine=FINE))
        return np.concatenate(out)

    def project(p: Sequence[float] | Array) -> tuple[float, float, Array]:
        y = responses(p)
        A = np.column_stack([wn * wn * y, np.ones_like(y)])
        (G, F0), *_ = np.linalg.lstsq(A, forces, rcond=None)
        res = forces - A @ np.array([G, F0])
        if use_x:
            res = np.concatenate([res, (xs - linear.beta * y) * w])
        return float(G), float(F0), res

    sol = scipy.optimize.least_squares(lambda p: project(p)[2], np.array(spec["start"]),
                                       bounds=(spec["lo"], spec["hi"]), xtol=1e-10,
                                       ftol=1e-10, diff_step=1e-4)
    p = sol.x
    G, F0, res_all = project(p)
    res = res_all[:len(forces)]
    se = _std_errors(lambda q: project(q)[2], p.astype(float))
    if model == "bouc-wen":
        params = {"alpha": float(p[0]), "b": float(p[1]), "g": float(p[2] * p[1])}
        stderr = {"alpha": float(se[0]), "b": float(se[1]),
                  "g": float(abs(p[1]) * se[2] + abs(p[2]) * se[1])}
    else:
        params = {"r_max": float(p[0]), "decay": float(p[1])}
        stderr = {"r_max": float(se[0]), "decay": float(se[1])}
    fitted = forces - res
    nrmse, pct = fit_quality(forces, fitted)
    at_bound = [name for name, v, lo, hi in zip(spec["names"], p, spec["lo"], spec["hi"])
                if min(abs(v - lo), abs(v - hi)) <= 1e-6 * max(abs(hi), 1.0)]
    splits = np.cumsum([len(lg.t) for lg in logs])[:-1]
    return HysteresisFit(model=model, params=params, stderr=stderr, force_per_volt=G,
                         preload=F0, fit_pct=pct, nrmse=nrmse,
                         force_fit=list(np.split(fitted, splits)), logs=list(logs),
                         at_bound=at_bound)
