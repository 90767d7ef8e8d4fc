"""The MPC as a linear controller: loop transfer function, margins, sensitivity, poles.

The paper's unconstrained law is linear (:meth:`~twostage.control.law.ControlLaw.linear_law`),
so around its operating point the closed loop is an LTI system that the usual tools
describe. :func:`analyze` builds, from a rig's nominal model and law:

- the plant ``P(z)``: eq. (9)-(10), voltage [V] to the force above the preload [N];
- the feedback part of the controller, ``K(z)``: the measured force [N] to U [V] with the
  reference held at zero (the ``difference`` state estimate inside);
- the loop ``L(z) = -K(z) P(z)`` (negative feedback: ``u = -(-K) y``), the sensitivity
  ``S = 1 / (1 + L)`` and the complementary sensitivity ``T = L / (1 + L)``;
- the gain margin (at the phase crossover, where L is real and negative) and the phase
  margin (at the gain crossover, ``|L| = 1``), each refined by Brent's method on a
  logarithmic frequency grid up to the Nyquist frequency pi / T;
- the peaks of ``|S|`` and ``|T|`` and the closed-loop poles (the eigenvalues of the
  loop's state matrix; stable when all lie inside the unit circle).

Everything is computed here with numpy and scipy; ``tests/test_analysis.py`` checks it
against python-control's ``margin`` and ``feedback`` on the same loop.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from .linear import Array, ForceModel
from .params import RigParams

#: Points of the frequency grid (log-spaced from 1e-2 rad/s to pi / T).
N_FREQ = 4000


@dataclass(frozen=True, kw_only=True)
class LoopAnalysis:
    """The loop of a rig's MPC: its systems, margins, peaks, poles and frequency response.

    Parameters
    ----------
    dt
        sample time T [s]
    lam, horizon
        the law's lambda [kN^2/V^2] and N
    plant
        (A, B, C, D) of P, voltage [V] -> force above the preload [N]
    controller
        (A, B, C, D) of K, measured force [N] -> U [V], reference zero
    gain_margin
        the factor on the loop gain that reaches instability (inf: none)
    phase_margin_deg
        [deg] at the gain crossover (nan: ``|L|`` never crosses 1)
    gain_crossover_rad_s, phase_crossover_rad_s
        where they are taken [rad/s]
    sensitivity_peak, complementary_peak
        max ``|S|`` and max ``|T|`` over the grid
    closed_loop_poles
        the loop's poles (z-plane)
    stable
        all inside the unit circle
    freq_rad_s, loop
        the grid and L on it
    """

    dt: float
    lam: float
    horizon: int
    plant: tuple[Array, Array, Array, Array]
    controller: tuple[Array, Array, Array, Array]
    gain_margin: float
    phase_margin_deg: float
    gain_crossover_rad_s: float
    phase_crossover_rad_s: float
    sensitivity_peak: float
    complementary_peak: float
    closed_loop_poles: Any  #: A complex array.
    stable: bool
    freq_rad_s: Array
    loop: Any  #: A complex array.

    def summary(self) -> dict[str, Any]:
        """The figures as plain numbers (``analysis.json``)."""
        def num(v: float) -> float | None:
            return None if not math.isfinite(v) else float(v)
        return {
            "sample_time_s": self.dt, "lam": self.lam, "horizon": self.horizon,
            "gain_margin": num(self.gain_margin),
            "gain_margin_dB": num(20.0 * math.log10(self.gain_margin))
            if math.isfinite(self.gain_margin) and self.gain_margin > 0 else None,
            "phase_margin_deg": num(self.phase_margin_deg),
            "gain_crossover_rad_s": num(self.gain_crossover_rad_s),
            "phase_crossover_rad_s": num(self.phase_crossover_rad_s),
            "sensitivity_peak": self.sensitivity_peak,
            "complementary_peak": self.complementary_peak,
            "closed_loop_poles": [[float(p.real), float(p.imag)] for p in self.closed_loop_poles],
            "closed_loop_pole_radius_max": float(np.max(np.abs(self.closed_loop_poles))),
            "stable": self.stable,
            "conventions": "L = -K P, negative feedback; P: V -> N above the preload; K: N "
                           "-> V with the reference at zero",
        }

    def columns(self) -> dict[str, Array]:
        """The frequency response (``analysis.csv``)."""
        L = self.loop
        return {"freq_rad_s": self.freq_rad_s, "freq_hz": self.freq_rad_s / (2 * math.pi),
                "loop_mag": np.abs(L), "loop_phase_deg": np.degrees(np.unwrap(np.angle(L))),
                "sensitivity_mag": np.abs(1.0 / (1.0 + L)),
                "complementary_mag": np.abs(L / (1.0 + L))}


def response(A: Array, B: Array, C: Array, D: Array, w: Array, dt: float) -> Array:
    """The frequency response of a single-input, single-output discrete system at the
    frequencies ``w`` [rad/s]: ``C (z I - A)^-1 B + D`` with ``z = exp(j w T)``.

    Parameters
    ----------
    A, B, C, D : ndarray
        The system's matrices (n x n, n, n and a scalar).
    w : ndarray
        Frequencies [rad/s].
    dt : float
        Sample time T [s].
    """
    n = A.shape[0]
    z = np.exp(1j * np.asarray(w, dtype=float) * dt)
    out = np.empty(z.shape, dtype=complex)
    eye = np.eye(n)
    for i, zi in enumerate(z.ravel()):
        out.ravel()[i] = (C @ np.linalg.solve(zi * eye - A, B)).item() + D.item()
    return out


def feedback_part(law: Any) -> tuple[Array, Array, Array, Array]:
    """(A, B, C, D) of the law's measured-force-to-U part (the reference inputs dropped).

    Parameters
    ----------
    law : scipy.signal.StateSpace
        The controller of :meth:`twostage.ControlLaw.linear_law` (measurement ``force``).
    """
    sys = law.linear_law("force", preview=False)
    return (np.asarray(sys.A), np.asarray(sys.B), np.asarray(sys.C), np.asarray(sys.D))


def closed_loop(plant: tuple[Array, ...], ctl: tuple[Array, ...]) -> Array:
    """The state matrix of the loop ``u = K y``, ``y = P u`` (P strictly proper).

    Parameters
    ----------
    plant : tuple of ndarray
        (A, B, C, D) of the plant P, from u [V] to y [kN] (D = 0).
    ctl : tuple of ndarray
        (A, B, C, D) of the controller K, from y to u.
    """
    Ap, Bp, Cp, _ = plant
    Ak, Bk, Ck, Dk = ctl
    top = np.hstack([Ap + Bp @ Dk @ Cp, Bp @ Ck])
    bottom = np.hstack([Bk @ Cp, Ak])
    return np.vstack([top, bottom])


def _refine(f: Any, a: float, b: float) -> float:
    from scipy.optimize import brentq

    return float(math.exp(brentq(lambda s: f(math.exp(s)), math.log(a), math.log(b),
                                 xtol=1e-14, rtol=1e-13)))


def analyze(rig: RigParams, *, lam: float | None = None, horizon: int | None = None,
            n_freq: int = N_FREQ) -> LoopAnalysis:
    """The loop of ``rig``'s nominal MPC (module docstring); ``lam`` and ``horizon``
    default to ``rig.controller``'s.

    Parameters
    ----------
    rig : RigParams
        The nominal rig (its model and ``controller`` settings).
    lam : float, optional
        Lambda of eq. (19) [kN^2/V^2]; default ``rig.controller.lam``.
    horizon : int, optional
        N; default ``rig.controller.horizon``.
    n_freq : int
        Frequencies of the grid, log-spaced up to the Nyquist frequency.
    """
    from .control.law import ControlLaw

    law = ControlLaw.from_rig(rig, lam=lam, horizon=horizon)
    model = ForceModel.from_rig(rig)
    dt = model.dt
    plant = (model.A, model.B.reshape(-1, 1), model.C.reshape(1, -1) * 1e3, np.zeros((1, 1)))
    ctl = feedback_part(law)

    def L(w: float | Array) -> Any:
        return -response(*ctl, np.atleast_1d(w), dt) * response(*plant, np.atleast_1d(w), dt)

    w = np.logspace(-2.0, math.log10(math.pi / dt), n_freq)
    w[-1] = math.pi / dt * (1.0 - 1e-12)
    Lw = L(w)
    mag = np.abs(Lw)
    # gain crossovers: |L| = 1
    wcp, pm = math.nan, math.nan
    for i in np.flatnonzero(np.diff(np.sign(mag - 1.0)) != 0):
        wc = _refine(lambda x: abs(L(x)[0]) - 1.0, w[i], w[i + 1])
        margin = (math.degrees(np.angle(L(wc)[0])) + 180.0 + 180.0) % 360.0 - 180.0
        if math.isnan(pm) or abs(margin) < abs(pm):
            wcp, pm = wc, margin
    # phase crossovers: L real and negative
    wcg, gm = math.nan, math.inf
    im = Lw.imag
    for i in np.flatnonzero(np.diff(np.sign(im)) != 0):
        if Lw.real[i] >= 0 and Lw.real[i + 1] >= 0:
            continue
        wg = _refine(lambda x: float(L(x)[0].imag), w[i], w[i + 1])
        value = L(wg)[0]
        if value.real < 0 and 1.0 / abs(value) < gm:
            wcg, gm = wg, 1.0 / abs(value)
    poles = np.linalg.eigvals(closed_loop(plant, ctl))
    return LoopAnalysis(
        dt=dt, lam=law.lam, horizon=law.horizon, plant=plant, controller=ctl,
        gain_margin=gm, phase_margin_deg=pm, gain_crossover_rad_s=wcp,
        phase_crossover_rad_s=wcg, sensitivity_peak=float(np.max(np.abs(1.0 / (1.0 + Lw)))),
        complementary_peak=float(np.max(np.abs(Lw / (1.0 + Lw)))),
        closed_loop_poles=poles, stable=bool(np.all(np.abs(poles) < 1.0)), freq_rad_s=w,
        loop=Lw)
