"""The figure class, a new figure, PNG bytes, and the helpers the domains share."""

from __future__ import annotations

import io
from collections.abc import Mapping
from typing import Any

from matplotlib.figure import Figure

#: Line styles and marker sizes cycled over the lines of one panel, so that lines which
#: coincide (controllers or stiffnesses that give the same result) stay visible.
LINE_STYLES = ("-", "--", ":", "-.")
MARKER_SIZES = (7.0, 5.0, 3.5, 2.5)

#: The shade of each supervisor phase in the engagement figures.
PHASE_COLOURS = {"RELEASED": "#ffffff", "STROKE": "#dbe9f6", "FORCE": "#fde7c8",
                  "HOLD": "#d8f0d2", "RELEASE": "#eadcf2", "FAULT": "#f6caca"}


class ResultFigure(Figure):
    """A matplotlib :class:`~matplotlib.figure.Figure` that displays itself in Jupyter."""

    def _repr_png_(self) -> bytes:
        return to_png(self)


def new_figure(width: float, height: float) -> ResultFigure:
    """A new figure [inches] with constrained layout, not registered with pyplot."""
    return ResultFigure(figsize=(width, height), layout="constrained")


def figure_axes(ax: Any, shape: tuple[int, int], width: float, height: float,
                **subplots: Any) -> tuple[Figure, list[Any]]:
    """The figure and the ``rows x cols`` axes a plot function draws on, row by row: a new
    figure of ``width`` x ``height`` inches (``subplots``: its layout, e.g. ``sharex``)
    when ``ax`` is None; else the caller's -- one matplotlib Axes for a one-panel plot, or a
    sequence (or array) of ``rows x cols`` of them -- and the figure they are on. A wrong
    ``ax`` is a ValueError naming what the plot accepts.

    Parameters
    ----------
    ax : matplotlib.axes.Axes, sequence of Axes or None
        The caller's axes, or None for a new figure.
    shape : tuple of int
        (rows, cols) of the plot's panels.
    width, height : float
        The new figure's size [inches].
    **subplots
        Passed to :meth:`matplotlib.figure.Figure.subplots` for a new figure.

    Returns
    -------
    tuple
        (the figure, the list of ``rows x cols`` axes).
    """
    import numpy as np
    from matplotlib.axes import Axes

    rows, cols = shape
    count = rows * cols
    if ax is None:
        fig = new_figure(width, height)
        made = fig.subplots(rows, cols, squeeze=False, **subplots)
        return fig, list(np.asarray(made).ravel())
    given = [ax] if isinstance(ax, Axes) else list(np.asarray(ax, dtype=object).ravel())
    if len(given) != count or not all(isinstance(a, Axes) for a in given):
        kinds = ", ".join(sorted({type(a).__name__ for a in given})) or "nothing"
        raise ValueError(f"ax: this plot draws {count} panel{'s' if count > 1 else ''} "
                         f"({rows} x {cols}); accepted None (a new figure) or "
                         + ("one matplotlib Axes" if count == 1 else f"{count} matplotlib Axes")
                         + f", got {len(given)} of {kinds}")
    theirs: Any = given[0].get_figure()
    return theirs, given


def to_png(fig: Figure, dpi: int = 110) -> bytes:
    """The figure as PNG bytes (rendered by Agg, whatever the backend)."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    return buf.getvalue()


#: The figure formats a plot file may have, by its suffix (matplotlib's own backends).
FIGURE_FORMATS = {".png": "png", ".pdf": "pdf", ".svg": "svg"}


def figure_format(path: str) -> str:
    """The format of a figure file by its suffix; ValueError naming the accepted ones."""
    from pathlib import Path

    suffix = Path(path).suffix.lower()
    if suffix not in FIGURE_FORMATS:
        raise ValueError(f"{path!r}: a figure's suffix must be one of "
                         + ", ".join(FIGURE_FORMATS) + f" (got {suffix or 'none'!r})")
    return FIGURE_FORMATS[suffix]


def figure_bytes(fig: Figure, path: str, dpi: int = 110) -> bytes:
    """The figure in the format of ``path``'s suffix (:data:`FIGURE_FORMATS`): PNG bytes for
    ``.png``, a PDF for ``.pdf``, SVG text for ``.svg``.

    Parameters
    ----------
    fig : Figure
        The figure.
    path : str
        The file it is for (only its suffix is read).
    dpi : int
        Resolution of the PNG [dots per inch].
    """
    buf = io.BytesIO()
    fig.savefig(buf, format=figure_format(path), dpi=dpi)
    return buf.getvalue()


def _shade_phases(ax: Any, t: Any, phase: Any) -> None:
    """Shade each run of equal phase over the time axis."""
    start = 0
    for k in range(1, len(phase) + 1):
        if k == len(phase) or phase[k] != phase[start]:
            end = t[k] if k < len(phase) else t[-1]
            colour = PHASE_COLOURS.get(str(phase[start]), "#eeeeee")
            if colour != "#ffffff":
                ax.axvspan(t[start], end, color=colour, lw=0, zorder=0)
            start = k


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
