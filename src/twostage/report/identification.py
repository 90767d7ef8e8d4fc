"""The page of ``twostage identify --report``: the fits over the data, residuals, the values."""

from __future__ import annotations

from typing import TYPE_CHECKING

from .. import plotting
from .._version import __version__
from ..htmlpage import img, page, render
from ..io import json_text
from ..params import to_dict

if TYPE_CHECKING:
    from ..ident.identify import Identification


def render_identification(idn: Identification, toml_name: str) -> dict[str, bytes]:
    """``identify.html``, ``identify.json`` and the figures, for the config ``toml_name``."""
    files: dict[str, bytes] = {}
    step_png = plotting.to_png(plotting.identification_step(idn.linear))
    files["figures/step_fit.png"] = step_png
    loops = []
    for name, fit in idn.hysteresis.items():
        png = plotting.to_png(plotting.identification_loops(fit))
        files[f"figures/loops_{name}.png"] = png
        loops.append((name, name == idn.model, img(png, name)))
    rows: list[tuple[str, str, str]] = []  # (value, estimate, standard error), as text
    for key, value in idn.summary().items():
        if key == "values":  # the same pairs, labelled (for identify.json)
            continue
        if isinstance(value, list):
            rows.append((key, f"{value[0]:.6g}", f"{value[1]:.3g}"))
        elif isinstance(value, dict):
            rows += [(f"{key}.{p}", f"{v:.6g}", f"{e:.3g}")
                     for p, (v, e) in value["params"].items()]
            rows.append((f"{key} fit", f"{value['fit_pct']:.3f} %", ""))
        else:
            rows.append((key, f"{value:.6g}" if isinstance(value, float) else str(value), ""))
    files["identify.json"] = json_text({"twostage_version": __version__, **idn.summary(),
                                        "warnings": idn.warnings, "notes": idn.notes,
                                        "rig": to_dict(idn.rig)}
                                       ).encode("utf-8")
    files["identify.html"] = page("twostage: identification", render(
        "identify.html.j2", source=idn.linear.log.source, toml_name=toml_name,
        warnings=idn.warnings, notes=idn.notes, rows=rows,
        step_png=img(step_png, "step fit"), loops=loops))
    return files
