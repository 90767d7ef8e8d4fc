"""A result's time series as a pandas DataFrame or MAT variables, and its notebook summary.

Shared by :class:`~twostage.sim.result.SimResult` and
:class:`~twostage.sim.engage.EngagementResult`: both name their columns with units in the
names (``t_s``, ``force_kN`` -- the CSV layout, :meth:`columns`), and these keep them.
"""

from __future__ import annotations

import html
import io
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from .._version import install_hint
from ..linear import Array

if TYPE_CHECKING:
    import pandas as pd


def dataframe(columns: Mapping[str, Array], attrs: Mapping[str, Any],
              categories: Mapping[str, Sequence[str] | None] | None = None) -> pd.DataFrame:
    """A ``pandas.DataFrame`` of ``columns`` indexed by ``t_s``, ``attrs`` in ``df.attrs``
    (pandas is an optional extra: ``pip install 'twostage-actuator[pandas]'``).

    Parameters
    ----------
    columns : mapping of str to array
        The CSV's columns (units in the names), ``t_s`` among them.
    attrs : mapping
        What goes into ``df.attrs``.
    categories : mapping, optional
        Text columns to make :class:`pandas.CategoricalDtype` columns: their categories in
        order (an ordered categorical, e.g. the supervisor's phases RELEASED .. FAULT), or
        None for the values seen (unordered).

    Returns
    -------
    pandas.DataFrame
        The frame.
    """
    try:
        import pandas as pd
    except ImportError:
        raise ModuleNotFoundError(f"to_dataframe() needs pandas: {install_hint('pandas')}",
                                  name="pandas") from None
    frame = pd.DataFrame({k: np.asarray(v) for k, v in columns.items()})
    for name, cats in (categories or {}).items():
        if name in frame:
            frame[name] = pd.Categorical(frame[name], categories=cats, ordered=cats is not None)
    frame = frame.set_index("t_s")
    frame.attrs.update(attrs)
    return frame


def mat_bytes(columns: Mapping[str, Array]) -> bytes:
    """A MAT (v5) file of one variable per column, named as the CSV columns (scipy's
    ``savemat``; text columns become char arrays, one row per sample)."""
    from scipy.io import savemat

    buf = io.BytesIO()
    savemat(buf, {k: (np.asarray(v, dtype=str) if np.asarray(v).dtype.kind in "USO"
                      else np.asarray(v, dtype=float).reshape(-1, 1))
                  for k, v in columns.items()},
            do_compression=True, oned_as="column")
    return buf.getvalue()


def _cell(value: Any) -> str:
    if value is None:
        return "&ndash;"
    if isinstance(value, float):
        return "nan" if value != value else f"{value:.4g}"
    return html.escape(str(value))


def html_summary(title: str, facts: Mapping[str, Any], metrics: Mapping[str, Any]) -> str:
    """A small HTML table: a title, the run's facts, its metrics (the notebook view)."""
    rows = "".join(f"<tr><th style='text-align:left'>{html.escape(k)}</th><td>{_cell(v)}"
                   "</td></tr>" for k, v in (*facts.items(), *metrics.items()))
    return (f"<div><strong>{html.escape(title)}</strong><table>{rows}</table></div>")
