"""What every page of the report shares: the style, number formatting, images, verdicts."""

from __future__ import annotations

import base64
import html

CSS = """
body{font-family:system-ui,sans-serif;max-width:1000px;margin:2em auto;padding:0 1em;color:#222}
table{border-collapse:collapse;margin:0.6em 0;font-size:0.9em}
td,th{border:1px solid #ccc;padding:3px 8px;text-align:right}
th{background:#f3f3f3} td.l,th.l{text-align:left}
.fig{border-top:1px solid #ddd;margin-top:1.6em;padding-top:0.6em}
.claim{background:#f7f7fb;border-left:4px solid #88a;padding:0.4em 0.8em}
.ok{color:#175c17;font-weight:600} .no{color:#9a1b1b;font-weight:600}
img{max-width:100%} .scroll{overflow-x:auto} .small td,.small th{font-size:0.8em}
"""

esc = html.escape


def fmt(value: float | None, digits: int = 4) -> str:
    """A number with ``digits`` significant digits; ``-`` for None."""
    if value is None:
        return "-"
    return f"{value:.{digits}g}"


def img(png: bytes, alt: str) -> str:
    """An ``<img>`` with the PNG embedded (the report is one self-contained file)."""
    b64 = base64.b64encode(png).decode("ascii")
    return f"<img alt='{esc(alt)}' src='data:image/png;base64,{b64}'>"


def verdict(ok: bool, text: str) -> str:
    """``Agrees: ...`` or ``Differs: ...``, coloured."""
    return f"<p class='{'ok' if ok else 'no'}'>{'Agrees' if ok else 'Differs'}: {esc(text)}</p>"


def page(title: str, body: str) -> bytes:
    """A whole HTML page, UTF-8."""
    return (f"<!doctype html><html><head><meta charset='utf-8'><title>{esc(title)}</title>"
            f"<style>{CSS}</style></head><body>{body}</body></html>\n").encode()
