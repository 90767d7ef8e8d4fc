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


def unit_response(t: Array, u: Array, wn: float, zeta: float, *, fine: int = 1) -> Array:
    """y of ``y'' + 2 zeta wn y' + wn^2 y = u`` from equilibrium at ``u[0]``, at every
    ``fine``-th point of ``u``.

    ``u`` is given at ``len(t) - 1`` intervals times ``fine`` points (plus the last), and
    taken linear between its points (first-order hold), integrated exactly: the FOH map
    (:func:`twostage.linear.expm`) written as a digital filter (``scipy.signal.lfilter``).
    """
    u = np.asarray(u, dtype=float)
    h = float(t[1] - t[0]) / fine
    Ac = np.array([[0.0, 1.0], [-wn * wn, -2.0 * zeta * wn]])
    M = np.zeros((4, 4))
    M[:2, :2] = Ac
    M[1, 2] = 1.0  # the input enters y''
    M[2, 3] = 1.0  # the input's slope over a step
    E = expm(M * h)
    Phi = E[:2, :2]
    g1 = E[:2, 3] / h
    g0 = E[:2, 2] - g1
    # s_{k+1} = Phi s_k + g0 u_k + g1 u_{k+1};  w = s - g1 u:  w+ = Phi w + (Phi g1 + g0) u
    num, den = scipy.signal.ss2tf(Phi, (Phi @ g1 + g0)[:, None], np.array([[1.0, 0.0]]),
                                  np.array([[g1[0]]]))
    # From equilibrium at u_0 (the stack resting at its first voltage): the response to
    # u - u_0 from rest, which starts at 0, so the filter's zero initial state is exact.
    u0 = float(u[0])
    y = u0 / (wn * wn) + scipy.signal.lfilter(num[0], den, u - u0)
    out: Array = y[::fine]
    return out


def fit_quality(y: Array, y_fit: Array) -> tuple[float, float]:
    """(normalised RMS error, % fit) of a fit to ``y``."""
    e = y - y_fit
    spread = float(np.linalg.norm(y - y.mean()))
    nrmse = float(np.sqrt(np.mean(e * e)) / (np.ptp(y) or 1.0))
    return nrmse, 100.0 * (1.0 - float(np.linalg.norm(e)) / (spread or 1.0))


def _std_errors(fun: Callable[[Array], Array], p: Array) -> Array:
    """Standard errors of ``p`` from the residual function's Jacobian at ``p``."""
    r0 = fun(p)
    J = np.empty((len(r0), len(p)))
    for j in range(len(p)):
        h = 1e-6 * max(abs(p[j]), 1e-12)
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


@dataclass(frozen=True, kw_only=True, eq=False)
class LinearFit:
    """Eq. (8) and the force map fitted to a step (or square-wave) log.

    Attributes
    ----------
    wn [rad/s], zeta, beta [m/(V s^2)], force_gain K_F [N/m], preload F0 [N],
    force_per_volt G [N/V] and ``stderr`` (the same keys) ; ``fit_pct``, ``nrmse`` of the
    force; ``force_fit`` (n,) [N] and ``residual`` (n,) [N]; ``beta_from``: "displacement"
    or "configuration"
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


def fit_linear(log: TestLog, *, hysteresis: Hysteresis | None = None,
               static_gain: float | None = None, slew: float | None = None,
               guess: tuple[float, float] = (1000.0, 0.7)) -> LinearFit:
    """Fit ``wn, zeta, G, F0`` (and ``beta``) to a step log.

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
    """
    op = hysteresis if hysteresis is not None else NoHysteresis()
    op.reset()
    u = op.response(input_path(log.voltage, slew=slew))
    t, f = log.t, log.force
    x_meas = log.displacement
    if x_meas is None and static_gain is None:
        raise DataError(f"{log.source}: no displacement column, and no static gain "
                        "(beta / wn^2) to split beta from the force map")
    # Weights: first so that both channels weigh by their range, then (second pass) by the
    # inverse of each channel's residual RMS -- weighted least squares with the noise
    # levels estimated from the data, so a precise displacement sensor counts as such.
    x_scale = 1.0 if x_meas is None else float(np.ptp(f)) / max(float(np.ptp(x_meas)), 1e-30)
    gain0 = 0.0 if static_gain is None else float(static_gain)

    def project(wn: float, zeta: float) -> tuple[Array, float, float, float, Array, Array]:
        y = unit_response(t, u, wn, zeta, fine=FINE)  # per unit beta
        A = np.column_stack([wn * wn * y, np.ones_like(y)])  # F = G wn^2 y + F0
        (G, F0), *_ = np.linalg.lstsq(A, f, rcond=None)
        beta = float(x_meas @ y / (y @ y)) if x_meas is not None else gain0 * wn * wn
        res_f = f - A @ np.array([G, F0])
        res_x = (x_meas - beta * y) * x_scale if x_meas is not None else np.zeros(0)
        return y, float(G), float(F0), beta, res_f, res_x

    def outer(p: Array) -> Array:
        _, _, _, _, rf, rx = project(float(p[0]), float(p[1]))
        return np.concatenate([rf, rx])

    start = np.array(guess, dtype=float)
    for _ in range(2):
        sol = scipy.optimize.least_squares(outer, start, bounds=([1.0, 1e-3], [1e6, 10.0]),
                                           x_scale=[100.0, 0.1], xtol=1e-12, ftol=1e-12)
        start = sol.x
        if x_meas is None:
            break
        _, _, _, _, rf, rx = project(float(sol.x[0]), float(sol.x[1]))
        sf = float(np.sqrt(np.mean(rf * rf)))
        sx = float(np.sqrt(np.mean(rx * rx))) / x_scale
        x_scale = sf / max(sx, 1e-30)  # displacement residual in units of force noise
    wn, zeta = (float(v) for v in sol.x)
    y, G, F0, beta, rf, _ = project(wn, zeta)

    def full(p: Array) -> Array:  # every parameter free, for the standard errors
        w, z, g, f0, *b = p
        yy = unit_response(t, u, w, z, fine=FINE)
        r = [f - (g * w * w * yy + f0)]
        if x_meas is not None:
            r.append((x_meas - b[0] * yy) * x_scale)
        return np.concatenate(r)

    free = [wn, zeta, G, F0] + ([beta] if x_meas is not None else [])
    se = _std_errors(full, np.array(free))
    kf = G * wn * wn / beta
    force_fit = f - rf
    nrmse, pct = fit_quality(f, force_fit)
    stderr = {"wn": float(se[0]), "zeta": float(se[1]), "force_per_volt": float(se[2]),
              "preload": float(se[3]),
              # without displacement beta = wn^2 x (static gain): its error is wn's, doubled
              "beta": float(se[4]) if x_meas is not None else float(2 * beta * se[0] / wn)}
    stderr["force_gain"] = float(kf * np.hypot(stderr["force_per_volt"] / G,
                                               stderr["beta"] / beta))
    return LinearFit(wn=wn, zeta=zeta, beta=beta, force_gain=kf, preload=F0, force_per_volt=G,
                     stderr=stderr, fit_pct=pct, nrmse=nrmse, force_fit=force_fit, residual=rf,
                     beta_from="displacement" if x_meas is not None else "configuration",
                     log=log, displacement_weight=x_scale if x_meas is not None else 0.0)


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
