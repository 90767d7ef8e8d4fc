"""Figures of loop analysis: Bode and Nyquist."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from matplotlib.figure import Figure

if TYPE_CHECKING:
    pass

from .base import new_figure


def loop_bode(a: Any) -> Figure:
    """Bode plot of the loop L = -K P, with |S| and |T|, the crossovers marked."""
    import numpy as np

    c = a.columns()
    fig = new_figure(8.0, 6.0)
    ax1, ax2 = fig.subplots(2, 1, sharex=True)
    f = c["freq_hz"]
    ax1.loglog(f, c["loop_mag"], label="|L|")
    ax1.loglog(f, c["sensitivity_mag"], label="|S|")
    ax1.loglog(f, c["complementary_mag"], label="|T|")
    ax1.axhline(1.0, color="k", lw=0.8)
    ax1.set_ylabel("magnitude")
    ax1.legend(fontsize=8)
    ax2.semilogx(f, c["loop_phase_deg"])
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


def loop_nyquist(a: Any) -> Figure:
    """Nyquist plot of L over 0 .. pi / T (and its mirror), the critical point marked."""
    fig = new_figure(5.5, 5.5)
    ax = fig.subplots()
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
