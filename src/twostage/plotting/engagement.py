"""Figures of engagements: the timeline and the grid of experiments."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from matplotlib.figure import Figure

if TYPE_CHECKING:
    from ..sim.engage import EngagementResult

from .base import LINE_STYLES, MARKER_SIZES, PHASE_COLOURS, _shade_phases, figure_axes


def engagement_timeline(res: EngagementResult, *, title: str | None = None,
                        ax: Any = None) -> Figure:
    """Gap, motor current, voltages and force of one engagement, phases shaded.

    ``res`` is an :class:`~twostage.sim.engage.EngagementResult`; ``ax``: four matplotlib
    axes to draw on instead of a new figure.
    """
    from matplotlib.patches import Patch

    fig, axes = figure_axes(ax, (4, 1), 8.0, 8.6, sharex=True)
    ax_g, ax_i, ax_u, ax_f = axes
    t = res.t
    ax_g.plot(t, res.gap * 1e3, lw=1.2, color="C0")
    ax_g.axhline(0.0, color="k", lw=0.6)
    ax_g.set_ylabel("pad-rotor gap [mm]")
    ax_i.plot(t, res.motor_current_measured, lw=0.6, color="C7", label="measured")
    ax_i.plot(t, res.motor_current, lw=1.1, color="C3", label="true")
    trip = res.supervisor.get("trip_current")
    if trip:
        ax_i.axhline(trip, color="C3", ls="--", lw=0.8, label=f"trip {trip:.3g} A")
    ax_i.set_ylabel("motor current [A]")
    ax_i.legend(loc="upper right", fontsize=7)
    ax_u.plot(t, res.motor_voltage, lw=1.1, color="C2", label="motor")
    ax_u.set_ylabel("motor voltage [V]")
    ax_p = ax_u.twinx()
    ax_p.plot(t, res.voltage_applied, lw=1.1, color="C1", label="stack")
    ax_p.set_ylabel("stack voltage [V]")
    v = res.voltage_applied
    ax_p.set_ylim(min(-50.0, float(v.min()) - 20.0), max(200.0, 1.05 * float(v.max())))
    ax_u.legend(handles=ax_u.get_lines() + ax_p.get_lines(), loc="upper right", fontsize=7)
    ax_f.plot(t, res.reference / 1e3, "k--", lw=1.0, label="target")
    ax_f.plot(t, res.force / 1e3, lw=1.2, color="C0", label="clamp force")
    ax_f.set_ylabel("force [kN]")
    ax_f.set_xlabel("time [s]")
    ax_f.legend(loc="upper right", fontsize=7)
    for ax in axes:
        _shade_phases(ax, t, res.phase)
        ax.grid(True, alpha=0.3)
    seen = [p for p in PHASE_COLOURS if p in set(res.phase.tolist())]
    fig.legend(handles=[Patch(facecolor=PHASE_COLOURS[p], edgecolor="#999", label=p)
                        for p in seen], loc="outside upper center", ncol=len(seen), fontsize=8)
    if title:
        ax_g.set_title(title, fontsize=10)
    return fig


def engagement_grid(rows: Any, *, title: str, ax: Any = None) -> Figure:
    """Preload, detection delay and engagement time against the gap, one line per stiffness.

    ``rows`` : sequence of dicts with ``gap_mm``, ``stiffness_scale``, ``preload_kN``,
    ``preload_target_kN``, ``detection_delay_s`` and ``engagement_time_s``; ``ax``: three
    matplotlib axes to draw on instead of a new figure.
    """
    own = ax is None
    fig, axes = figure_axes(ax, (1, 3), 10.5, 3.4)
    scales = sorted({r["stiffness_scale"] for r in rows})
    for i, scale in enumerate(scales):
        sel = sorted((r for r in rows if r["stiffness_scale"] == scale), key=lambda r: r["gap_mm"])
        gaps = [r["gap_mm"] for r in sel]
        label = f"stiffness {100 * (scale - 1):+.0f} %"
        style = {"color": f"C{i}", "marker": "o", "ls": LINE_STYLES[i % len(LINE_STYLES)],
                 "ms": MARKER_SIZES[i % len(MARKER_SIZES)]}  # coinciding lines stay visible
        axes[0].plot(gaps, [r["preload_kN"] for r in sel], label=label, **style)
        axes[1].plot(gaps, [1e3 * r["detection_delay_s"] for r in sel], **style)
        axes[2].plot(gaps, [r["engagement_time_s"] for r in sel], **style)
    target = rows[0]["preload_target_kN"]
    axes[0].axhspan(0.9 * target, 1.1 * target, color="#d8f0d2", zorder=0, label="target +-10 %")
    axes[0].axhline(target, color="k", lw=0.8)
    axes[1].axhline(5.0, color="C3", ls="--", lw=0.8, label="5 ms")
    axes[0].set_ylabel("preload [kN]")
    axes[1].set_ylabel("contact detection delay [ms]")
    axes[2].set_ylabel("engagement time [s]")
    for ax in axes:
        ax.set_xlabel("true gap [mm]")
        ax.grid(True, alpha=0.3)
    axes[0].legend(fontsize=7)
    axes[1].legend(fontsize=7)
    axes[1].set_ylim(bottom=0.0)
    if own:  # a caller's figure keeps its own title
        fig.suptitle(title, fontsize=10)
    return fig
