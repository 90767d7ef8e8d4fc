"""The page of ``twostage identify --report``: the fits over the data, residuals, the values."""

from __future__ import annotations

from typing import TYPE_CHECKING

from .. import plotting
from .._version import __version__
from ..htmlpage import esc, img, page
from ..io import json_text
from ..params import to_dict

if TYPE_CHECKING:
    from ..ident.identify import Identification


def render_identification(idn: Identification, toml_name: str) -> dict[str, bytes]:
    """``identify.html``, ``identify.json`` and the figures, for the config ``toml_name``."""
    files: dict[str, bytes] = {}
    step_png = plotting.to_png(plotting.identification_step(idn.linear))
    files["figures/step_fit.png"] = step_png
    body = [f"<div class='fig'>{img(step_png, 'step fit')}</div>"]
    for name, fit in idn.hysteresis.items():
        png = plotting.to_png(plotting.identification_loops(fit))
        files[f"figures/loops_{name}.png"] = png
        chosen = " (chosen)" if name == idn.model else ""
        body.append(f"<div class='fig'><h2>{esc(name)}{chosen}</h2>{img(png, name)}</div>")
    rows = []
    for key, value in idn.summary().items():
        if key == "values":  # the same pairs, labelled (for identify.json)
            continue
        if isinstance(value, list):
            rows.append(f"<tr><td class='l'>{esc(key)}</td><td>{value[0]:.6g}</td>"
                        f"<td>{value[1]:.3g}</td></tr>")
        elif isinstance(value, dict):
            for p, (v, e) in value["params"].items():
                rows.append(f"<tr><td class='l'>{esc(key)}.{p}</td><td>{v:.6g}</td>"
                            f"<td>{e:.3g}</td></tr>")
            rows.append(f"<tr><td class='l'>{esc(key)} fit</td>"
                        f"<td>{value['fit_pct']:.3f} %</td><td></td></tr>")
        else:
            text = f"{value:.6g}" if isinstance(value, float) else str(value)
            rows.append(f"<tr><td class='l'>{esc(key)}</td><td>{esc(text)}</td><td></td></tr>")
    notes = "".join(f"<li><b>warning:</b> {esc(w)}</li>" for w in idn.warnings) + \
        "".join(f"<li>{esc(n)}</li>" for n in idn.notes)
    files["identify.json"] = json_text({"twostage_version": __version__, **idn.summary(),
                                        "warnings": idn.warnings, "notes": idn.notes,
                                        "rig": to_dict(idn.rig)}
                                       ).encode("utf-8")
    files["identify.html"] = page("twostage: identification", (
        "<h1>Identification from bench logs</h1>"
        f"<p>Step log: <code>{esc(idn.linear.log.source)}</code>; configuration written to "
        f"<code>{esc(toml_name)}</code>.</p>"
        + (f"<ul>{notes}</ul>" if notes else "")
        + "<table><tr><th class='l'>value</th><th>estimate</th><th>standard error</th></tr>"
        + "".join(rows) + "</table>" + "".join(body)))
    return files
