"""Figures of the actuator in its application: ABS, clutch launch, overlays."""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

from matplotlib.figure import Figure

if TYPE_CHECKING:
    pass

from .base import LINE_STYLES, _force_panel, _phase_band, figure_axes


def abs_timeline(res: Any, *, title: str | None = None, ax: Any = None) -> Figure:
    """An ABS stop: vehicle and wheel speed, slip against its target, clamp force and its
    reference (the stroke phase shaded).

    ``ax``: three matplotlib axes to draw on instead of a new figure.
    """
    c = res.columns()
    t = c["t_s"]
    fig, (ax1, ax2, ax3) = figure_axes(ax, (3, 1), 8.0, 7.0, sharex=True)
    r = res.engagement
    for ax in (ax1, ax2, ax3):
        _phase_band(ax, t, r.phase)
        ax.grid(True, alpha=0.3)
    ax1.plot(t, c["vehicle_speed_mps"], label="vehicle v")
    ax1.plot(t, c["wheel_speed_rad_s"] * res.wheel_radius, label="wheel w r")
    ax1.set_ylabel("speed [m/s]")
    ax1.legend(fontsize=8)
    ax2.plot(t, c["slip"], lw=1, label="slip")
    ax2.axhline(res.target_slip, color="k", ls="--", lw=1, label="target")
    ax2.set_ylim(-0.05, 1.05)
    ax2.set_ylabel("slip")
    ax2.legend(fontsize=8)
    _force_panel(ax3, c)
    m = res.metrics()
    ax1.set_title(title or f"ABS stop on {res.road.name}: {m['stopping_distance_m']:.1f} m "
                           f"(ideal {m['ideal_stopping_distance_m']:.1f} m, locked "
                           f"{m['locked_wheel_distance_m']:.1f} m)", fontsize=10)
    return fig


def launch_timeline(res: Any, *, title: str | None = None, ax: Any = None) -> Figure:
    """A clutch launch: engine and clutch speeds, torques, clamp force (stroke shaded).

    ``ax``: three matplotlib axes to draw on instead of a new figure.
    """
    c = res.columns()
    t = c["t_s"]
    fig, (ax1, ax2, ax3) = figure_axes(ax, (3, 1), 8.0, 7.0, sharex=True)
    for ax in (ax1, ax2, ax3):
        _phase_band(ax, t, res.engagement.phase)
        ax.grid(True, alpha=0.3)
    ax1.plot(t, c["engine_speed_rad_s"], label="engine")
    ax1.plot(t, c["clutch_speed_rad_s"], label="clutch")
    ax1.set_ylabel("speed [rad/s]")
    ax1.legend(fontsize=8)
    ax2.plot(t, c["engine_torque_Nm"], label="engine torque")
    ax2.plot(t, c["clutch_torque_Nm"], label="clutch torque")
    ax2.set_ylabel("torque [N m]")
    ax2.legend(fontsize=8)
    _force_panel(ax3, c)
    m = res.metrics()
    lock = m["engagement_time_s"]
    ax1.set_title(title or ("clutch launch: lock-up " + (f"{lock:.3f} s" if lock is not None
                                                          else "not reached")
                            + f" after the command, peak jerk {m['peak_jerk_mps3']:.3g} m/s^3"),
                  fontsize=10)
    return fig


def application_overlay(results: Mapping[str, Any], *, kind: str, title: str,
                        ax: Any = None) -> Figure:
    """Several controllers' ABS stops (slip and clamp force) or launches (slip speed and
    clamp force) on the same axes.

    ``ax``: two matplotlib axes to draw on instead of a new figure.
    """
    fig, (ax1, ax2) = figure_axes(ax, (2, 1), 9.0, 5.6, sharex=True)
    for i, (label, res) in enumerate(results.items()):
        c = res.columns()
        ls = LINE_STYLES[i % len(LINE_STYLES)]  # controllers whose runs coincide stay visible
        if kind == "abs":
            ax1.plot(c["t_s"], c["slip"], lw=1, ls=ls, label=label)
        else:
            ax1.plot(c["t_s"], c["engine_speed_rad_s"] - c["clutch_speed_rad_s"], lw=1, ls=ls,
                     label=label)
        ax2.plot(c["t_s"], c["clamp_force_kN"], lw=1, ls=ls, label=label)
    ax1.set_ylabel("slip" if kind == "abs" else "slip speed [rad/s]")
    if kind == "abs":
        ax1.set_ylim(-0.05, 1.05)
    ax2.set_ylabel("clamp force [kN]")
    ax2.set_xlabel("time [s]")
    for ax in (ax1, ax2):
        ax.grid(True, alpha=0.3)
    ax1.legend(fontsize=7, ncol=2)
    ax1.set_title(title, fontsize=10)
    return fig
