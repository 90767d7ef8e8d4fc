"""Figures of loop analysis: Bode and Nyquist."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from matplotlib.figure import Figure

if TYPE_CHECKING:
    pass

from .base import figure_axes


def bode_range_hz(a: Any) -> tuple[float, float]:
    """The loop's own frequency range [Hz]: from the decade below the decade of its gain
    crossover (where the loop's shape is decided) to the Nyquist frequency pi / T.

    Parameters
    ----------
    a : LoopAnalysis
        The loop (:func:`twostage.analysis.analyze`).

    Returns
    -------
    tuple of float
        (lowest, highest) frequency [Hz].
    """
    import math

    top = math.pi / a.dt / (2.0 * math.pi)
    wc = a.gain_crossover_rad_s
    fc = wc / (2.0 * math.pi) if math.isfinite(wc) and wc > 0 else top / 100.0
    return 10.0 ** (math.floor(math.log10(fc)) - 1), top


def loop_bode(a: Any, *, ax: Any = None) -> Figure:
    """Bode plot of the loop L = -K P, with |S| and |T| in dB, over the loop's own range
    (:func:`bode_range_hz`), the gain crossover marked.

    ``ax``: two matplotlib axes (magnitude, phase) to draw on instead of a new figure.
    """
    import numpy as np

    c = a.columns()
    fig, (ax1, ax2) = figure_axes(ax, (2, 1), 8.0, 6.0, sharex=True)
    lo, hi = bode_range_hz(a)
    keep = (c["freq_hz"] >= lo) & (c["freq_hz"] <= hi)
    f = c["freq_hz"][keep]

    def dB(mag: Any) -> Any:
        return 20.0 * np.log10(np.asarray(mag)[keep])

    ax1.semilogx(f, dB(c["loop_mag"]), label="|L|")
    ax1.semilogx(f, dB(c["sensitivity_mag"]), label="|S|")
    ax1.semilogx(f, dB(c["complementary_mag"]), label="|T|")
    ax1.axhline(0.0, color="k", lw=0.8)
    ax1.set_ylabel("magnitude [dB]")
    ax1.legend(fontsize=8)
    ax2.semilogx(f, np.asarray(c["loop_phase_deg"])[keep])
    ax2.set_xlim(lo, hi)
    ax2.axhline(-180.0, color="k", lw=0.8)
    ax2.set_ylabel("phase of L [deg]")
    ax2.set_xlabel("frequency [Hz]")
    for ax in (ax1, ax2):
        ax.grid(True, which="both", alpha=0.3)
        if np.isfinite(a.gain_crossover_rad_s):
            ax.axvline(a.gain_crossover_rad_s / (2 * np.pi), color="C3", ls="--", lw=0.8)
    ax1.set_title(f"Loop of the MPC (lambda = {a.lam:g}, N = {a.horizon}): GM "
                  f"{a.gain_margin:.3g}, PM {a.phase_margin_deg:.1f} deg, max|S| "
                  f"{a.sensitivity_peak:.3f}", fontsize=10)
    return fig


def loop_nyquist(a: Any, *, ax: Any = None) -> Figure:
    """Nyquist plot of L over 0 .. pi / T (and its mirror), the critical point marked.

    ``ax``: a matplotlib Axes to draw on instead of a new figure.
    """
    fig, (ax,) = figure_axes(ax, (1, 1), 5.5, 5.5)
    L = a.loop
    ax.plot(L.real, L.imag, label="L(e^{jwT})")
    ax.plot(L.real, -L.imag, ls="--", lw=0.8, color="C0")
    ax.plot([-1], [0], "r+", ms=12, label="-1")
    ax.set_xlabel("Re L")
    ax.set_ylabel("Im L")
    ax.grid(True, alpha=0.3)
    ax.set_aspect("equal", adjustable="datalim")
    ax.legend(fontsize=8)
    ax.set_title("Nyquist plot of the loop", fontsize=10)
    return fig
