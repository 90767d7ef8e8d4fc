"""From bench logs to a rig configuration: the whole identification.

1. The amplifier's slew (voltage change per sample) is read off the step log.
2. Eq. (8) is fitted to the step without hysteresis (:func:`fit_linear`), with the
   voltage's timing against the force (``voltage_timing``, fitted by default).
3. Each hysteresis model is fitted to the sine logs through those dynamics
   (:func:`fit_hysteresis`); the better fit (% fit) is kept.
4. Eq. (8) is refitted with the voltage through that operator, and the kept model and
   eq. (8) are refitted in turn until
   ``wn`` changes by less than 0.05 % (at most 6 rounds): the step's loading curve is
   hysteretic too, so the two fits inform each other.
5. The fits are judged (:func:`assess`): a log eq. (8) does not describe is refused (fit
   below :data:`FIT_MIN`, a residual above :data:`NRMSE_MAX` of the force range or above
   :data:`FLOOR_RATIO_MAX` times the log's own noise floor, a parameter stopped at its
   search bound, a force that does not follow the voltage; before any fit, a log whose
   voltage or force never changes; in the fit, one that does not converge);
   signs of a missing effect -- a correlated residual, an uncertain ``wn`` -- are
   warnings, given with the configuration.
6. The result becomes a :class:`~twostage.params.RigParams`: ``piezo.wn, zeta, beta``;
   ``load.preload``; ``load.pad_stiffness`` solved from the fitted force per volt
   through eq. (3); the hysteresis model and its parameters; the amplifier's current
   limit from the slew and ``piezo.capacitance``; ``sensor.noise_std`` from the force
   residual. Everything else comes from the base configuration.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..errors import DataError
from ..params import RigParams
from .data import TestLog
from .fit import (
    MODELS,
    HysteresisFit,
    LinearFit,
    fit_hysteresis,
    fit_linear,
    slew_of,
)

#: A fit below this % (of the force's variation) is no fit: the log is refused.
FIT_MIN = 90.0
#: A residual RMS above this fraction of the force's range is far above a load cell's
#: noise (0.2 % here): the log is refused.
NRMSE_MAX = 0.02
#: The residual's lag-1 autocorrelation above this is a sign of an effect the model misses
#: (a white-noise residual gives |r1| < 0.1 over 300 samples): a warning.
WHITENESS_MAX = 0.3
#: A relative standard error of ``wn`` above this: a warning.
WN_RELATIVE_ERROR_MAX = 0.05
#: A residual RMS above this many times the log's own noise floor (:func:`noise_floor`) is
#: a response eq. (8) does not describe: the log is refused. Measured: exact eq. (8) logs
#: and the simulated rig with its hysteresis modelled 1.0-1.05, a step alone through the
#: simulated rig's slew ramps and hysteresis 1.5 (identified, with a warning); a first order
#: with five samples of dead time 2.55.
FLOOR_RATIO_MAX = 2.0
#: The search bounds of ``wn`` [rad/s] and ``zeta`` (those of :func:`fit_linear`).
WN_BOUNDS, ZETA_BOUNDS = (1.0, 1e6), (1e-3, 10.0)


class IdentificationWarning(UserWarning):
    """The fit worked, but the data show something it does not explain (the reason given)."""


def lag1(residual: Any) -> float:
    """Lag-1 autocorrelation of a residual."""
    r = np.asarray(residual, dtype=float) - float(np.mean(residual))
    den = float(r @ r)
    return float(r[1:] @ r[:-1]) / den if den > 0 else 0.0


def noise_floor(force: Any) -> float:
    """The load cell's noise in a log, from the data alone [N]: the median absolute second
    difference, ``sigma = MAD(d2) / (0.6745 sqrt 6)`` (white noise of ``sigma`` gives second
    differences of ``sqrt 6 sigma``; the median ignores the few samples of a step's
    transient). At least 1e-7 of the force's range (an exact log has none)."""
    f = np.asarray(force, dtype=float)
    d2 = np.diff(f, 2)
    sigma = float(np.median(np.abs(d2 - np.median(d2)))) / (0.6745 * float(np.sqrt(6.0)))
    return max(sigma, 1e-7 * float(np.ptp(f)))


def check_excitation(log: TestLog) -> None:
    """Refuse a log without the excitation a fit needs, in one line."""
    src = log.source
    if float(np.ptp(log.voltage)) == 0.0:
        raise DataError(f"{src}: the voltage never changes ({log.voltage[0]:g} V throughout): "
                        "a single level excites nothing to fit; give a step or square-wave "
                        "test of the stack")
    if float(np.ptp(log.force)) == 0.0:
        raise DataError(f"{src}: the force never changes ({log.force[0]:g} N throughout): is "
                        "the load-cell column the force?")


def assess(lin: LinearFit, fits: dict[str, HysteresisFit], model: str,
           sines: Sequence[TestLog], *, slew: float = float("inf")) -> list[str]:
    """Judge the fits: raise :class:`DataError` for data the model does not describe; the
    warnings (reasons) for what it may miss."""
    src = lin.log.source
    if not lin.force_per_volt > 0:
        raise DataError(f"{src}: the force does not follow the voltage (fitted force per volt "
                        f"{lin.force_per_volt:.3g} N/V): is this a test of the stack, with its "
                        "voltage and the load cell?")
    if lin.fit_pct < FIT_MIN or lin.nrmse > NRMSE_MAX:
        raise DataError(f"{src}: eq. (8) does not describe this log: {lin.fit_pct:.1f} % fit "
                        f"(at least {FIT_MIN:g} % accepted), residual {100 * lin.nrmse:.2f} % of "
                        f"the force range (at most {100 * NRMSE_MAX:g} %): is it a step or "
                        "square-wave test of the stack?")
    for name, value, (lo, hi) in (("wn", lin.wn, WN_BOUNDS), ("zeta", lin.zeta, ZETA_BOUNDS)):
        if not lo * 1.001 < value < hi / 1.001:
            raise DataError(f"{src}: {name} = {value:.4g} stopped at its search bound "
                            f"[{lo:g}, {hi:g}]: the log is not a second-order step response "
                            "(eq. 8); is the step log a step?")
    res = lin.fitted_residual
    rms = float(np.sqrt(np.mean(res * res)))
    floor = noise_floor(lin.fitted_force)
    if rms > FLOOR_RATIO_MAX * floor:
        raise DataError(f"{src}: eq. (8) does not describe this log: the residual RMS "
                        f"{rms:.3g} N is {rms / floor:.1f} x the log's own noise floor "
                        f"{floor:.3g} N (at most {FLOOR_RATIO_MAX:g} x accepted): is it a "
                        "step or square-wave test of the stack (not first order, not dead "
                        "time beyond a few samples)?")
    warnings = []
    r1 = lag1(res)
    if r1 > WHITENESS_MAX:
        hint = (" With a step alone, hysteresis along the amplifier's slew ramp bends the input "
                "the stack sees and biases wn low (docs/identification.md, 'A step alone'): "
                "give a sine test (--sine)."
                if not sines and np.isfinite(slew) else
                " The model misses part of the response (a filtered load cell, "
                "hysteresis?): check the fit's residual in the report.")
        warnings.append(f"{src}: the step's residual is correlated (lag-1 autocorrelation "
                        f"{r1:.2f} > {WHITENESS_MAX:g}).{hint}")
    if lin.stderr["wn"] > WN_RELATIVE_ERROR_MAX * lin.wn:
        warnings.append(f"{src}: wn = {lin.wn:.4g} rad/s is uncertain (standard error "
                        f"{lin.stderr['wn']:.3g}, more than {100 * WN_RELATIVE_ERROR_MAX:g} %)")
    if model in fits:
        h = fits[model]
        if h.fit_pct < FIT_MIN:
            raise DataError(f"the sine logs are not described by the step's dynamics with "
                            f"{model} hysteresis: {h.fit_pct:.1f} % fit (at least {FIT_MIN:g} % "
                            "accepted): are they of the same rig, with the same preload?")
    return warnings


@dataclass(frozen=True, kw_only=True, eq=False)
class Identification:
    """The identified rig and the fits behind it.

    Parameters
    ----------
    rig : RigParams
        The identified rig (the base rig with the fitted values).
    linear : LinearFit
        The fit of eq. (8) to the step.
    hysteresis : dict of HysteresisFit
        Each hysteresis model's fit to the sines.
    model : str
        The hysteresis model chosen (``"none"`` without sines).
    rounds : int
        Rounds of linear and hysteresis fits.
    slew_per_sample : float
        The amplifier's slew seen in the step [V per sample].
    notes : list of str
        What the fits did.
    warnings : list of str
        What the fits may miss (:func:`assess`).
    """

    rig: RigParams
    linear: LinearFit
    hysteresis: dict[str, HysteresisFit] = field(default_factory=dict)
    model: str = "none"
    rounds: int = 1
    slew_per_sample: float = 0.0
    notes: list[str] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)  #: What the fits may miss.

    def summary(self) -> dict[str, Any]:
        """The identified values with their standard errors and the fit qualities: each
        ``[value, standard error]`` pair under its key, and the same labelled under
        ``values`` (``{"value", "stderr", "unit"}``)."""
        lin = self.linear
        out: dict[str, Any] = {
            "wn_rad_per_s": [lin.wn, lin.stderr["wn"]],
            "zeta": [lin.zeta, lin.stderr["zeta"]],
            "beta_m_per_V_s2": [lin.beta, lin.stderr["beta"]],
            "beta_from": lin.beta_from,
            "force_per_volt_N_per_V": [lin.force_per_volt, lin.stderr["force_per_volt"]],
            "force_gain_N_per_m": [lin.force_gain, lin.stderr["force_gain"]],
            "preload_N": [lin.preload, lin.stderr["preload"]],
            "step_fit_pct": lin.fit_pct, "step_nrmse": lin.nrmse,
            "hysteresis_model": self.model, "rounds": self.rounds,
            "slew_rate_V_per_s": self.slew_per_sample / lin.log.dt,
            "step_residual_lag1": lag1(lin.fitted_residual),
            "voltage_delay_samples": [lin.delay, lin.stderr.get("delay", 0.0)],
            "voltage_timing": lin.timing,
            "noise_floor_N": noise_floor(lin.fitted_force),
            "force_native_samples": None if lin.native is None else int(len(lin.native)),
        }
        out["values"] = {
            name: {"value": out[key][0], "stderr": out[key][1], "unit": unit}
            for name, key, unit in (("wn", "wn_rad_per_s", "rad/s"), ("zeta", "zeta", ""),
                                    ("beta", "beta_m_per_V_s2", "m/(V s^2)"),
                                    ("force_per_volt", "force_per_volt_N_per_V", "N/V"),
                                    ("force_gain", "force_gain_N_per_m", "N/m"),
                                    ("preload", "preload_N", "N"),
                                    ("voltage_delay", "voltage_delay_samples", "samples"))}
        for name, h in self.hysteresis.items():
            out[f"hysteresis_{name}"] = {"params": {k: [v, h.stderr[k]]
                                                    for k, v in h.params.items()},
                                         "fit_pct": h.fit_pct, "nrmse": h.nrmse}
        return out


def _pad_stiffness(base: RigParams, force_per_volt: float) -> float:
    """K_b from eq. (3): ``G = F_bl / u_max * K_b / (K_b + K_p)``, solved for K_b."""
    f_bl = base.piezo.blocked_force / base.piezo.u_max
    kp = base.stack_stiffness
    if not 0.0 < force_per_volt < f_bl:
        raise DataError(
            f"the fitted force per volt, {force_per_volt:.4g} N/V, is not below the stack's "
            f"blocked force per volt {f_bl:.4g} N/V (piezo.blocked_force / piezo.u_max): "
            "eq. (3) has no pad stiffness for it; check piezo.blocked_force in --config")
    return force_per_volt * kp / (f_bl - force_per_volt)


def identify(step: TestLog, sines: Sequence[TestLog] = (), *, base: RigParams | None = None,
             models: Sequence[str] = tuple(MODELS), max_rounds: int = 6,
             tol: float = 5e-4, voltage_timing: str = "auto",
             progress: Callable[[str], None] | None = None) -> Identification:
    """Fit the rig's model to a step log and sine logs; see the module docstring.
    ``progress`` is told each fit as it starts (one line each).

    Parameters
    ----------
    step : TestLog
        The step (or square-wave) test.
    sines : sequence of TestLog
        Sine tests for the hysteresis fit (none: no hysteresis fitted).
    base : RigParams, optional
        What the logs do not determine (default: the built-in rig).
    models : sequence of str
        The hysteresis models tried.
    max_rounds : int
        The most rounds of linear and hysteresis fits.
    tol : float
        The relative change of wn that ends the rounds.
    voltage_timing : str
        ``"auto"`` (the voltage's delay against the force fitted from the step),
        ``"applied"`` or ``"command"`` (:data:`~twostage.ident.fit.TIMINGS`); the sine logs
        are taken with the step's.
    progress : callable, optional
        Told each fit as it starts.
    """
    say = progress or (lambda text: None)
    base = base or RigParams()
    for log in (step, *sines):
        check_excitation(log)
    u_min, u_max = base.piezo.u_min, base.piezo.u_max
    slew = slew_of(step)
    say(f"linear fit of {step.source} (wn, zeta, gain, preload"
        + (", voltage timing)" if voltage_timing == "auto" else ")"))
    lin = fit_linear(step, slew=slew, static_gain=base.static_gain, timing=voltage_timing)
    fits: dict[str, HysteresisFit] = {}
    best = "none"
    rounds = 1
    if sines:
        for rounds in range(1, max_rounds + 1):
            # Every model in the first round; then only the better one is refined.
            for m in (models if rounds == 1 else (best,)):
                say(f"round {rounds}: {m} hysteresis fit to {len(sines)} sine log(s)")
                fits[m] = fit_hysteresis(sines, lin, model=m, u_min=u_min, u_max=u_max,
                                         slew=slew)
            if rounds == 1:
                best = max(fits, key=lambda m: fits[m].fit_pct)
            say(f"round {rounds}: linear fit with the {best} operator")
            new = fit_linear(step, hysteresis=fits[best].operator(u_min, u_max), slew=slew,
                             static_gain=base.static_gain, guess=(lin.wn, lin.zeta),
                             timing=voltage_timing, delay_guess=lin.delay,
                             multistart=False)
            change = abs(new.wn - lin.wn) / lin.wn
            lin = new
            if change < tol:
                break
    warnings = assess(lin, fits, best, sines, slew=slew)
    values: dict[str, Any] = {
        "piezo.wn": lin.wn, "piezo.zeta": lin.zeta, "piezo.beta": lin.beta,
        "load.preload": lin.preload, "load.output_map": "series",
        "load.pad_stiffness": _pad_stiffness(base, lin.force_per_volt),
        "hysteresis.model": best,
        "sensor.noise_std": float(np.sqrt(np.mean(lin.fitted_residual ** 2))),
        "amplifier.current_limit": (slew / step.dt * base.piezo.capacitance
                                    if np.isfinite(slew) else base.amplifier.current_limit),
        "amplifier.enabled": bool(np.isfinite(slew)),
    }
    # Only the chosen model's parameters go into the configuration (the other's would be
    # inert there, and warned of when the file is read back); every fit is in the report.
    if best == "bouc-wen":
        p = fits["bouc-wen"].params
        values.update({"hysteresis.bouc_wen.alpha": p["alpha"], "hysteresis.bouc_wen.b": p["b"],
                       "hysteresis.bouc_wen.g": p["g"], "hysteresis.bouc_wen.normalise": True})
    if best == "prandtl-ishlinskii":
        p = fits["prandtl-ishlinskii"].params
        values.update({"hysteresis.prandtl_ishlinskii.r_max": p["r_max"],
                       "hysteresis.prandtl_ishlinskii.decay": p["decay"],
                       "hysteresis.prandtl_ishlinskii.n_plays": 10,
                       "hysteresis.prandtl_ishlinskii.normalise": True})
    rig = base.replace_dotted(values)
    notes = []
    if lin.beta_from == "configuration":
        notes.append("no displacement column: beta = wn^2 x the base configuration's "
                     f"displacement per volt ({base.static_gain:.4g} m/V)")
    for name, h in fits.items():
        if h.at_bound:
            notes.append(f"{name}: {', '.join(h.at_bound)} stopped at the search bound "
                         f"(the model's best within its family; {h.fit_pct:.2f} % fit)")
    if step.resampled or any(s.resampled for s in sines):
        notes.append("some logs were resampled onto a uniform grid")
    if not np.isfinite(slew):
        notes.append("the voltage jumps within a sample: no amplifier slew limit in the logs "
                     "(amplifier.enabled = false)")
    return Identification(rig=rig, linear=lin, hysteresis=fits, model=best, rounds=rounds,
                          slew_per_sample=slew, notes=notes, warnings=warnings)
