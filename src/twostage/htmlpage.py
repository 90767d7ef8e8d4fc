"""What every page of the report shares: the style, number formatting, images, verdicts."""

from __future__ import annotations

import base64
import html

CSS = """
body{font-family:system-ui,sans-serif;max-width:1000px;margin:2em auto;padding:0 1em;color:#222}
table{border-collapse:collapse;margin:0.6em 0;font-size:0.9em;display:block;max-width:100%;
overflow-x:auto}
td.l{max-width:32em}
nav.toc{background:#f7f7f7;border:1px solid #ddd;padding:0.4em 1em;margin:1em 0}
nav.toc ol{margin:0.2em 0;padding-left:1.4em} nav.toc li{margin:0.1em 0}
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


def with_toc(body: str) -> str:
    """``body`` with a table of contents after its first ``<h1>``: every ``<h2>`` gets an
    id (its own, or ``s1``, ``s2`` ...) and a link in the list, in order; a body without
    two ``<h2>`` is left as it is."""
    import re

    heads: list[tuple[str, str]] = []

    def anchor(m: re.Match[str]) -> str:
        attrs, text = m.group(1) or "", m.group(2)
        found = re.search(r"id=['\"]([^'\"]+)['\"]", attrs)
        ident = found.group(1) if found else f"s{len(heads) + 1}"
        heads.append((ident, re.sub(r"<[^>]+>", "", text)))
        return m.group(0) if found else f"<h2 id='{ident}'{attrs}>{text}</h2>"

    body = re.sub(r"<h2(\s[^>]*)?>(.*?)</h2>", anchor, body, flags=re.S)
    if len(heads) < 2:
        return body
    items = "".join(f"<li><a href='#{i}'>{t}</a></li>" for i, t in heads)
    toc = f"<nav class='toc'><strong>Contents</strong><ol>{items}</ol></nav>"
    end = body.find("</h1>")
    return body[:end + 5] + toc + body[end + 5:] if end >= 0 else toc + body


def page(title: str, body: str, *, toc: bool = False) -> bytes:
    """A whole HTML page, UTF-8; with ``toc``, a table of contents of its sections
    (:func:`with_toc`)."""
    if toc:
        body = with_toc(body)
    return (f"<!doctype html><html><head><meta charset='utf-8'><title>{esc(title)}</title>"
            f"<style>{CSS}</style></head><body>{body}</body></html>\n").encode()
