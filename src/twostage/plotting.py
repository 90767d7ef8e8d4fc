"""The only module that imports matplotlib. Figures are built, never shown.

Every function builds its figure with matplotlib's object API
(:class:`matplotlib.figure.Figure`), never through :mod:`matplotlib.pyplot`, and
never changes the backend: the user's own pyplot figures and their notebook's
inline backend are left alone, and nothing has to be closed. The figures are
:class:`ResultFigure`, a :class:`~matplotlib.figure.Figure` that shows itself in
Jupyter (``_repr_png_``) even where pyplot was never imported.

Forces are drawn in kN and voltages in V; every function returns the figure for
the caller to show or save (:func:`to_png`).
"""

from __future__ import annotations

import io
import textwrap
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

from matplotlib.figure import Figure

if TYPE_CHECKING:
    from .ident.fit import HysteresisFit, LinearFit
    from .sim.engage import EngagementResult
    from .sim.result import SimResult


class ResultFigure(Figure):
    """A matplotlib :class:`~matplotlib.figure.Figure` that displays itself in Jupyter."""

    def _repr_png_(self) -> bytes:
        return to_png(self)


def new_figure(width: float, height: float) -> ResultFigure:
    """A new figure [inches] with constrained layout, not registered with pyplot."""
    return ResultFigure(figsize=(width, height), layout="constrained")


def time_series(results: Mapping[str, SimResult], *, signal: str, title: str,
                reference: bool = True, t_max: float | None = None,
                zoom: tuple[float, float] | None = None) -> Figure:
    """Force (``signal="force"``) or voltage (``"voltage"``) against time, one line per run.

    With ``zoom = (t0, t1)`` a second panel shows that time window [s].
    """
    if zoom is None:
        fig = new_figure(7.0, 3.6)
        axes = [fig.subplots()]
    else:
        fig = new_figure(10.0, 3.6)
        axes = list(fig.subplots(1, 2, gridspec_kw={"width_ratios": [2, 1]}))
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


def loops(results: Mapping[str, SimResult], *, title: str, periods: int = 1) -> Figure:
    """Force against reference over the last ``periods`` periods, one loop per run."""
    fig = new_figure(4.8, 4.4)
    ax = fig.subplots()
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


def result_overview(res: SimResult) -> Figure:
    """Force, reference and voltage of one run on two panels."""
    fig = new_figure(7.0, 5.0)
    ax_f, ax_u = fig.subplots(2, 1, sharex=True)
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


_PHASE_COLOURS = {"RELEASED": "#ffffff", "STROKE": "#dbe9f6", "FORCE": "#fde7c8",
                  "HOLD": "#d8f0d2", "RELEASE": "#eadcf2", "FAULT": "#f6caca"}


def _shade_phases(ax: Any, t: Any, phase: Any) -> None:
    """Shade each run of equal phase over the time axis."""
    start = 0
    for k in range(1, len(phase) + 1):
        if k == len(phase) or phase[k] != phase[start]:
            end = t[k] if k < len(phase) else t[-1]
            colour = _PHASE_COLOURS.get(str(phase[start]), "#eeeeee")
            if colour != "#ffffff":
                ax.axvspan(t[start], end, color=colour, lw=0, zorder=0)
            start = k


def engagement_timeline(res: EngagementResult, *, title: str | None = None) -> Figure:
    """Gap, motor current, voltages and force of one engagement, phases shaded.

    ``res`` is an :class:`~twostage.sim.engage.EngagementResult`.
    """
    from matplotlib.patches import Patch

    fig = new_figure(8.0, 8.6)
    axes = fig.subplots(4, 1, sharex=True)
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
    seen = [p for p in _PHASE_COLOURS if p in set(res.phase.tolist())]
    fig.legend(handles=[Patch(facecolor=_PHASE_COLOURS[p], edgecolor="#999", label=p)
                        for p in seen], loc="outside upper center", ncol=len(seen), fontsize=8)
    if title:
        ax_g.set_title(title, fontsize=10)
    return fig


def engagement_grid(rows: Any, *, title: str) -> Figure:
    """Preload, detection delay and engagement time against the gap, one line per stiffness.

    ``rows`` : sequence of dicts with ``gap_mm``, ``stiffness_scale``, ``preload_kN``,
    ``preload_target_kN``, ``detection_delay_s`` and ``engagement_time_s``.
    """
    fig = new_figure(10.5, 3.4)
    axes = fig.subplots(1, 3)
    scales = sorted({r["stiffness_scale"] for r in rows})
    for i, scale in enumerate(scales):
        sel = sorted((r for r in rows if r["stiffness_scale"] == scale), key=lambda r: r["gap_mm"])
        gaps = [r["gap_mm"] for r in sel]
        label = f"stiffness {100 * (scale - 1):+.0f} %"
        axes[0].plot(gaps, [r["preload_kN"] for r in sel], "o-", color=f"C{i}", label=label)
        axes[1].plot(gaps, [1e3 * r["detection_delay_s"] for r in sel], "o-", color=f"C{i}")
        axes[2].plot(gaps, [r["engagement_time_s"] for r in sel], "o-", color=f"C{i}")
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
    fig.suptitle(title, fontsize=10)
    return fig


def comparison_bars(rows: Any, *, scenarios: Any, controllers: Any, noise: str,
                    title: str) -> Figure:
    """RMS tracking error [%] per scenario, one bar per controller (log scale).

    ``rows``: the comparison table (dicts with ``controller``, ``scenario``, ``noise``,
    ``rms_error_pct``); ``scenarios``: (key, label) pairs.
    """
    import numpy as np

    fig = new_figure(10.5, 4.8)
    ax = fig.subplots()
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


def identification_step(fit: LinearFit) -> Figure:
    """The step log against the fitted model (force, and displacement if logged), residuals.

    ``fit`` is a :class:`~twostage.ident.fit.LinearFit`.
    """
    log = fit.log
    fig = new_figure(7.5, 5.2)
    ax, ax_r = fig.subplots(2, 1, sharex=True, gridspec_kw={"height_ratios": [3, 1]})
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


def identification_loops(fit: HysteresisFit) -> Figure:
    """Measured and fitted force against voltage for each sine log (a HysteresisFit), and
    the residual against time below each."""
    n = len(fit.logs)
    fig = new_figure(4.8 * n, 6.0)
    axes = fig.subplots(2, n, squeeze=False, gridspec_kw={"height_ratios": [3, 1]})
    for j, (log, model) in enumerate(zip(fit.logs, fit.force_fit)):
        ax, ax_r = axes[0][j], axes[1][j]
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


def sweep_heatmap(table: Any, x_key: str, y_key: str, metric: str) -> Figure:
    """Mean ``metric`` over the two swept parameters (binned when not on a grid)."""
    import numpy as np

    x = np.asarray(table.column(x_key).to_pylist(), dtype=float)
    y = np.asarray(table.column(y_key).to_pylist(), dtype=float)
    z = np.asarray(table.column(metric).to_pylist(), dtype=float)
    xs, ys = np.unique(x), np.unique(y)
    if len(xs) > 12:
        xs = np.linspace(x.min(), x.max(), 12)
    if len(ys) > 12:
        ys = np.linspace(y.min(), y.max(), 12)
    ix = np.clip(np.searchsorted(xs, x, side="right") - 1, 0, len(xs) - 1)
    iy = np.clip(np.searchsorted(ys, y, side="right") - 1, 0, len(ys) - 1)
    grid = np.full((len(ys), len(xs)), np.nan)
    for i in range(len(ys)):
        for j in range(len(xs)):
            sel = (iy == i) & (ix == j) & np.isfinite(z)
            if sel.any():
                grid[i, j] = z[sel].mean()
    fig = new_figure(6.4, 4.8)
    ax = fig.subplots()
    im = ax.imshow(grid, origin="lower", aspect="auto", cmap="viridis")
    ax.set_xticks(range(len(xs)), [f"{v:.3g}" for v in xs], rotation=45, fontsize=7)
    ax.set_yticks(range(len(ys)), [f"{v:.3g}" for v in ys], fontsize=7)
    ax.set_xlabel(x_key)
    ax.set_ylabel(y_key)
    fig.colorbar(im, ax=ax, label=metric)
    ax.set_title(f"mean {metric}", fontsize=10)
    return fig


def sweep_histograms(table: Any, keys: Any) -> Figure:
    """A histogram per metric of a sweep's results."""
    import numpy as np

    keys = [k for k in keys if k in table.column_names]
    fig = new_figure(4.6 * len(keys), 3.6)
    axes = fig.subplots(1, len(keys), squeeze=False)
    for ax, key in zip(axes[0], keys):
        v = np.asarray(table.column(key).to_pylist(), dtype=float)
        v = v[np.isfinite(v)]
        ax.hist(v, bins=30, color="C0")
        ax.set_xlabel(key)
        ax.set_ylabel("scenarios")
        ax.grid(True, alpha=0.3)
        ax.set_title(f"{len(v)} finite values", fontsize=9)
    return fig


def robustness_boxes(rows: Any, *, controllers: Any, panels: Any, labels: Any) -> Figure:
    """Box plots of a robustness study: one panel per (scenario, metric) of ``panels``, one
    box per controller (whiskers 5-95 %, the samples beyond drawn as points); ``labels``:
    controller name -> label. Missing values (never settled, faults) are left out and
    counted in the panel's title."""
    import numpy as np

    cols = 3
    nrows = (len(panels) + cols - 1) // cols
    fig = new_figure(4.4 * cols, 3.4 * nrows)
    axes = fig.subplots(nrows, cols, squeeze=False).ravel()
    for ax, (scenario, metric) in zip(axes, panels):
        data, names, missing = [], [], 0
        for c in controllers:
            v = np.asarray([np.nan if r.get(metric) is None else r[metric] for r in rows
                            if r["controller"] == c and r["scenario"] == scenario
                            and r.get("role", "scored") == "scored"], dtype=float)
            missing += int(np.sum(~np.isfinite(v)))
            data.append(v[np.isfinite(v)])
            names.append(labels.get(c, c))
        ax.boxplot(data, whis=(5, 95), showfliers=True, flierprops={"markersize": 2})
        ax.set_xticks(range(1, len(names) + 1), names, rotation=30, ha="right", fontsize=8)
        ax.set_title(f"{scenario}: {metric}" + (f" ({missing} missing)" if missing else ""),
                     fontsize=9)
        ax.grid(True, alpha=0.3)
    for ax in axes[len(panels):]:
        ax.set_visible(False)
    return fig


def to_png(fig: Figure, dpi: int = 110) -> bytes:
    """The figure as PNG bytes (rendered by Agg, whatever the backend)."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    return buf.getvalue()


def class_tracking(results: Mapping[str, SimResult], *, title: str) -> Figure:
    """One panel per actuator class: reference and force [kN] against time (last 0.3 s)."""
    fig = new_figure(10.0, 3.4)
    axes = fig.subplots(1, max(1, len(results)), squeeze=False)[0]
    for ax, (label, res) in zip(axes, results.items()):
        ax.plot(res.t, res.reference / 1e3, "k--", lw=1.2, label="reference")
        ax.plot(res.t, res.force / 1e3, lw=1.2, label="force")
        ax.set_xlim(res.t[-1] - 0.3, res.t[-1])
        ax.set_title(label, fontsize=9)
        ax.set_xlabel("time [s]")
        ax.set_ylabel("force [kN]")
        ax.grid(True, alpha=0.3)
    axes[0].legend(loc="best", fontsize=8)
    fig.suptitle(title, fontsize=10)
    return fig


def _phase_band(ax: Any, t: Any, phase: Any) -> None:
    """Shade the actuator's stroke phase."""
    stroke = phase == "STROKE"
    if stroke.any():
        ax.axvspan(t[stroke][0], t[stroke][-1], color="0.9", lw=0)


def _force_panel(ax: Any, c: Mapping[str, Any]) -> None:
    """The clamp force and its reference [kN] against time."""
    ax.plot(c["t_s"], c["clamp_force_reference_kN"], "k--", lw=1, label="reference")
    ax.plot(c["t_s"], c["clamp_force_kN"], lw=1.2, label="clamp force")
    ax.set_ylabel("force [kN]")
    ax.set_xlabel("time [s]")
    ax.legend(fontsize=8)


def abs_timeline(res: Any, *, title: str | None = None) -> Figure:
    """An ABS stop: vehicle and wheel speed, slip against its target, clamp force and its
    reference (the stroke phase shaded)."""
    c = res.columns()
    t = c["t_s"]
    fig = new_figure(8.0, 7.0)
    ax1, ax2, ax3 = fig.subplots(3, 1, sharex=True)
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


def launch_timeline(res: Any, *, title: str | None = None) -> Figure:
    """A clutch launch: engine and clutch speeds, torques, clamp force (stroke shaded)."""
    c = res.columns()
    t = c["t_s"]
    fig = new_figure(8.0, 7.0)
    ax1, ax2, ax3 = fig.subplots(3, 1, sharex=True)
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


def application_overlay(results: Mapping[str, Any], *, kind: str, title: str) -> Figure:
    """Several controllers' ABS stops (slip and clamp force) or launches (slip speed and
    clamp force) on the same axes."""
    fig = new_figure(9.0, 5.6)
    ax1, ax2 = fig.subplots(2, 1, sharex=True)
    for label, res in results.items():
        c = res.columns()
        if kind == "abs":
            ax1.plot(c["t_s"], c["slip"], lw=1, label=label)
        else:
            ax1.plot(c["t_s"], c["engine_speed_rad_s"] - c["clutch_speed_rad_s"], lw=1,
                     label=label)
        ax2.plot(c["t_s"], c["clamp_force_kN"], lw=1, label=label)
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
