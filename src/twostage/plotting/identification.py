"""Figures of identification: the step fit and the hysteresis loops."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from matplotlib.figure import Figure

if TYPE_CHECKING:
    from ..ident.fit import HysteresisFit, LinearFit

from .base import figure_axes


def identification_step(fit: LinearFit, *, ax: Any = None) -> Figure:
    """The step log against the fitted model (force, and displacement if logged), residuals.

    ``fit`` is a :class:`~twostage.ident.fit.LinearFit`; ``ax``: two matplotlib axes (the
    fit, the residual) to draw on instead of a new figure.
    """
    log = fit.log
    fig, (ax, ax_r) = figure_axes(ax, (2, 1), 7.5, 5.2, sharex=True,
                                  gridspec_kw={"height_ratios": [3, 1]})
    ax.plot(log.t, log.force / 1e3, color="C7", lw=0.8, label="measured")
    ax.plot(log.t, fit.force_fit / 1e3, color="C3", lw=1.2, label="fitted model")
    ax.set_ylabel("force [kN]")
    ax.legend(fontsize=8)
    ax.set_title(f"Step fit: wn = {fit.wn:.1f} rad/s, zeta = {fit.zeta:.4f}, "
                 f"beta = {fit.beta:.4g} ({fit.fit_pct:.2f} % fit)", fontsize=10)
    ax_r.plot(log.t, fit.residual, color="C0", lw=0.8)
    ax_r.set_ylabel("residual [N]")
    ax_r.set_xlabel("time [s]")
    for a in (ax, ax_r):
        a.grid(True, alpha=0.3)
    return fig


def identification_loops(fit: HysteresisFit, *, ax: Any = None) -> Figure:
    """Measured and fitted force against voltage for each sine log (a HysteresisFit), and
    the residual against time below each.

    ``ax``: 2 x (number of logs) matplotlib axes, row by row (the loops, then the
    residuals), to draw on instead of a new figure.
    """
    n = len(fit.logs)
    fig, flat = figure_axes(ax, (2, n), 4.8 * n, 6.0, gridspec_kw={"height_ratios": [3, 1]})
    for j, (log, model) in enumerate(zip(fit.logs, fit.force_fit)):
        ax, ax_r = flat[j], flat[n + j]
        ax.plot(log.voltage, log.force / 1e3, color="C7", lw=0.6, label="measured")
        ax.plot(log.voltage, model / 1e3, color="C3", lw=1.2, label=f"fitted {fit.model}")
        ax.set_xlabel("voltage on the stack [V]")
        ax.set_ylabel("force [kN]")
        ax.legend(fontsize=8)
        ax.set_title(f"{fit.model}: {fit.fit_pct:.2f} % fit", fontsize=10)
        ax_r.plot(log.t, log.force - model, color="C0", lw=0.6)
        ax_r.set_xlabel("time [s]")
        ax_r.set_ylabel("residual [N]")
        for a in (ax, ax_r):
            a.grid(True, alpha=0.3)
    return fig
