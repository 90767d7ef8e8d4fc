"""The only package that imports matplotlib, one module per domain. Figures are built, never shown.

Every function builds its figure with matplotlib's object API
(:class:`matplotlib.figure.Figure`), never through :mod:`matplotlib.pyplot`, and
never changes the backend: the user's own pyplot figures and their notebook's
inline backend are left alone, and nothing has to be closed. The figures are
:class:`ResultFigure`, a :class:`~matplotlib.figure.Figure` that shows itself in
Jupyter (``_repr_png_``) even where pyplot was never imported.

Forces are drawn in kN and voltages in V; every function returns the figure for
the caller to show or save (:func:`to_png`).
"""

from .analysis import loop_bode, loop_nyquist
from .application import abs_timeline, application_overlay, launch_timeline
from .base import FIGURE_FORMATS, ResultFigure, figure_bytes, new_figure, to_png
from .engagement import engagement_grid, engagement_timeline
from .identification import identification_loops, identification_step
from .runs import class_tracking, comparison_bars, loops, result_overview, time_series
from .studies import robustness_boxes, sweep_heatmap, sweep_histograms

__all__ = [
    "ResultFigure",
    "abs_timeline",
    "application_overlay",
    "class_tracking",
    "comparison_bars",
    "engagement_grid",
    "engagement_timeline",
    "identification_loops",
    "identification_step",
    "launch_timeline",
    "loop_bode",
    "loop_nyquist",
    "loops",
    "new_figure",
    "figure_bytes",
    "FIGURE_FORMATS",
    "result_overview",
    "robustness_boxes",
    "sweep_heatmap",
    "sweep_histograms",
    "time_series",
    "to_png",
]
