"""Figures of force-phase runs: time series, loops, overviews, class tracking, bars."""

from __future__ import annotations

import textwrap
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

from matplotlib.figure import Figure

if TYPE_CHECKING:
    from ..sim.result import SimResult

from .base import figure_axes


def time_series(results: Mapping[str, SimResult], *, signal: str, title: str,
                reference: bool = True, t_max: float | None = None,
                zoom: tuple[float, float] | None = None, ax: Any = None) -> Figure:
    """Force (``signal="force"``) or voltage (``"voltage"``) against time, one line per run.

    With ``zoom = (t0, t1)`` a second panel shows that time window [s]. ``ax``: one
    matplotlib Axes (two with ``zoom``) to draw on instead of a new figure.
    """
    if zoom is None:
        fig, axes = figure_axes(ax, (1, 1), 7.0, 3.6)
    else:
        fig, axes = figure_axes(ax, (1, 2), 10.0, 3.6, gridspec_kw={"width_ratios": [2, 1]})
    first = next(iter(results.values()))
    for ax in axes:
        if signal == "force" and reference:
            ax.plot(first.t, first.reference / 1e3, "k--", lw=1.2, label="reference")
        for label, res in results.items():
            y = res.force / 1e3 if signal == "force" else res.voltage_applied
            ax.plot(res.t, y, lw=1.2, label=label)
        ax.set_xlabel("time [s]")
        ax.set_ylabel("force [kN]" if signal == "force" else "voltage on the stack [V]")
        ax.grid(True, alpha=0.3)
    if t_max is not None:
        axes[0].set_xlim(first.t[0], t_max)
    if zoom is not None:
        axes[1].set_xlim(*zoom)
        axes[1].set_title("zoom", fontsize=9)
    axes[0].set_title(title)
    axes[0].legend(loc="best", fontsize=8)
    return fig


def loops(results: Mapping[str, SimResult], *, title: str, periods: int = 1,
          ax: Any = None) -> Figure:
    """Force against reference over the last ``periods`` periods, one loop per run.

    ``ax``: a matplotlib Axes to draw on instead of a new figure.
    """
    fig, (ax,) = figure_axes(ax, (1, 1), 4.8, 4.4)
    lo, hi = float("inf"), float("-inf")
    for label, res in results.items():
        period = res.ref.period or (res.t[-1] - res.t[0])
        tail = res.t >= res.t[-1] - periods * period
        r, f = res.reference[tail] / 1e3, res.force[tail] / 1e3
        ax.plot(r, f, lw=1.2, label=label)
        lo, hi = min(lo, r.min(), f.min()), max(hi, r.max(), f.max())
    ax.plot([lo, hi], [lo, hi], "k:", lw=1.0, label="ideal")
    ax.set_xlabel("reference force [kN]")
    ax.set_ylabel("force [kN]")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_title("\n".join(textwrap.wrap(title, 42)), fontsize=10)
    return fig


def result_overview(res: SimResult, *, ax: Any = None) -> Figure:
    """Force, reference and voltage of one run on two panels.

    ``ax``: two matplotlib axes (force, voltage) to draw on instead of a new figure.
    """
    fig, (ax_f, ax_u) = figure_axes(ax, (2, 1), 7.0, 5.0, sharex=True)
    ax_f.plot(res.t, res.reference / 1e3, "k--", lw=1.2, label="reference")
    ax_f.plot(res.t, res.force / 1e3, lw=1.2, label="force")
    ax_f.set_ylabel("force [kN]")
    ax_f.legend(loc="best", fontsize=8)
    ax_u.plot(res.t, res.voltage, lw=1.0, label="commanded")
    ax_u.plot(res.t, res.voltage_applied, lw=1.0, label="on the stack")
    ax_u.set_ylabel("voltage [V]")
    ax_u.set_xlabel("time [s]")
    ax_u.legend(loc="best", fontsize=8)
    for ax in (ax_f, ax_u):
        ax.grid(True, alpha=0.3)
    ax_f.set_title(f"{res.controller}, {res.ref.kind} reference")
    return fig




def class_tracking(results: Mapping[str, SimResult], *, title: str,
                   ax: Any = None) -> Figure:
    """One panel per actuator class: reference and force [kN] against time (last 0.3 s).

    ``ax``: one matplotlib Axes per class to draw on instead of a new figure.
    """
    own = ax is None
    fig, axes = figure_axes(ax, (1, max(1, len(results))), 10.0, 3.4)
    for ax, (label, res) in zip(axes, results.items()):
        # the last 0.3 s, up to the run's end (the last sample's step), drawn alone so the
        # force axis fits it and the end's tick is labelled
        end = res.t[-1] + (res.t[-1] - res.t[-2] if len(res.t) > 1 else 0.0)
        win = res.t >= end - 0.3 - 1e-12
        ax.plot(res.t[win], res.reference[win] / 1e3, "k--", lw=1.2, label="reference")
        ax.plot(res.t[win], res.force[win] / 1e3, lw=1.2, label="force")
        ax.set_xlim(end - 0.3, end)
        ax.set_title(label, fontsize=9)
        ax.set_xlabel("time [s]")
        ax.set_ylabel("force [kN]")
        ax.grid(True, alpha=0.3)
    axes[0].legend(loc="best", fontsize=8)
    if own:
        fig.suptitle(title, fontsize=10)
    return fig


def comparison_bars(rows: Any, *, scenarios: Any, controllers: Any, noise: str,
                    title: str, ax: Any = None) -> Figure:
    """RMS tracking error [%] per scenario, one bar per controller (log scale).

    ``rows``: the comparison table (dicts with ``controller``, ``scenario``, ``noise``,
    ``rms_error_pct``); ``scenarios``: (key, label) pairs; ``ax``: a matplotlib Axes to
    draw on instead of a new figure.
    """
    import numpy as np

    fig, (ax,) = figure_axes(ax, (1, 1), 10.5, 4.8)
    n = len(controllers)
    width = 0.8 / n
    for i, name in enumerate(controllers):
        vals = []
        for key, _ in scenarios:
            hit = [r["rms_error_pct"] for r in rows if r["controller"] == name
                   and r["scenario"] == key and r["noise"] == noise]
            vals.append(max(hit[0], 1e-2) if hit and hit[0] is not None else np.nan)
        ax.bar(np.arange(len(scenarios)) + (i - (n - 1) / 2) * width, vals, width,
               label=name, color=f"C{i % 10}", hatch="//" if i >= 10 else None)
    ax.set_xticks(np.arange(len(scenarios)), [label for _, label in scenarios])
    ax.set_yscale("log")
    ax.set_ylabel("RMS tracking error [% of the reference amplitude]")
    ax.grid(True, axis="y", alpha=0.3, which="both")
    fig.legend(*ax.get_legend_handles_labels(), fontsize=7, ncol=5, loc="outside lower center")
    ax.set_title(title, fontsize=10)
    return fig
