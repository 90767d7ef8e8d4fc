"""Figures of sweeps and robustness studies: heatmaps, histograms, boxes."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from matplotlib.figure import Figure

if TYPE_CHECKING:
    pass

from .base import figure_axes


def sweep_heatmap(table: Any, x_key: str, y_key: str, metric: str, *,
                  ax: Any = None) -> Figure:
    """Mean ``metric`` over the two swept parameters (binned when not on a grid).

    ``ax``: a matplotlib Axes to draw on instead of a new figure.
    """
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
    fig, (ax,) = figure_axes(ax, (1, 1), 6.4, 4.8)
    im = ax.imshow(grid, origin="lower", aspect="auto", cmap="viridis")
    ax.set_xticks(range(len(xs)), [f"{v:.3g}" for v in xs], rotation=45, fontsize=7)
    ax.set_yticks(range(len(ys)), [f"{v:.3g}" for v in ys], fontsize=7)
    ax.set_xlabel(x_key)
    ax.set_ylabel(y_key)
    fig.colorbar(im, ax=ax, label=metric)
    ax.set_title(f"mean {metric}", fontsize=10)
    return fig


def sweep_histograms(table: Any, keys: Any, *, ax: Any = None) -> Figure:
    """A histogram per metric of a sweep's results.

    ``ax``: one matplotlib Axes per metric of ``keys`` the table has, to draw on instead of
    a new figure.
    """
    import numpy as np

    keys = [k for k in keys if k in table.column_names]
    fig, axes = figure_axes(ax, (1, len(keys)), 4.6 * len(keys), 3.6)
    for ax, key in zip(axes, keys):
        v = np.asarray(table.column(key).to_pylist(), dtype=float)
        v = v[np.isfinite(v)]
        try:
            ax.hist(v, bins=30, color="C0")
        except ValueError:  # a spread below the values' precision: "Too many bins"
            ax.cla()
            ax.hist(v, bins=1, color="C0")
        ax.set_xlabel(key)
        ax.set_ylabel("scenarios")
        ax.grid(True, alpha=0.3)
        ax.set_title(f"{len(v)} finite values", fontsize=9)
    return fig


def robustness_boxes(rows: Any, *, controllers: Any, panels: Any, labels: Any,
                     ax: Any = None) -> Figure:
    """Box plots of a robustness study: one panel per (scenario, metric) of ``panels``, one
    box per controller (whiskers 5-95 %, the samples beyond drawn as points); ``labels``:
    controller name -> label. Missing values (never settled, faults) are left out and
    counted in the panel's title. ``ax``: 3 x ceil(panels / 3) matplotlib axes, row by row,
    to draw on instead of a new figure."""
    import numpy as np

    cols = 3
    nrows = (len(panels) + cols - 1) // cols
    fig, axes = figure_axes(ax, (nrows, cols), 4.4 * cols, 3.4 * nrows)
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
