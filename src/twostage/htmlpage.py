"""What every page of the report shares: the style, number formatting, images,
and the Jinja2 environment of the templates in ``twostage/templates`` (autoescaped: a value
a user or a file set is escaped unless the template says ``| safe`` of markup built here).

Every page is a template: the shell (:func:`page`, with its table of contents) and each
report's parts; the helpers here format what they show (``docs/developing.md``, "HTML").
"""

from __future__ import annotations

import base64
import html
from typing import Any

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


def environment() -> Any:
    """The Jinja2 environment of ``twostage/templates`` (autoescape on; ``num`` formats a
    number as :func:`fmt`), made once."""
    global _ENV
    if _ENV is None:
        import jinja2

        _ENV = jinja2.Environment(loader=jinja2.PackageLoader("twostage", "templates"),
                                  autoescape=True, keep_trailing_newline=True,
                                  undefined=jinja2.StrictUndefined)
        _ENV.filters["num"] = fmt
    return _ENV


_ENV: Any = None


def render(template: str, **values: Any) -> str:
    """``template`` of ``twostage/templates`` rendered with ``values``.

    Parameters
    ----------
    template : str
        The file name (``page.html.j2``).
    **values
        What the template reads.

    Returns
    -------
    str
        The rendered text.
    """
    return str(environment().get_template(template).render(**values))


def sections(body: str) -> tuple[str, list[tuple[str, str]]]:
    """``body`` with an id on every ``<h2>`` (its own, or ``s1``, ``s2`` ...) and the list
    of (id, heading text) in order: the table of contents' entries.

    Parameters
    ----------
    body : str
        The page's HTML.

    Returns
    -------
    tuple
        (the body with ids, the entries).
    """
    import re

    heads: list[tuple[str, str]] = []

    def anchor(m: re.Match[str]) -> str:
        attrs, text = m.group(1) or "", m.group(2)
        found = re.search(r"id=['\"]([^'\"]+)['\"]", attrs)
        ident = found.group(1) if found else f"s{len(heads) + 1}"
        heads.append((ident, html.unescape(re.sub(r"<[^>]+>", "", text))))
        return m.group(0) if found else f"<h2 id='{ident}'{attrs}>{text}</h2>"

    return re.sub(r"<h2(\s[^>]*)?>(.*?)</h2>", anchor, body, flags=re.S), heads


def page(title: str, body: str, *, toc: bool = False) -> bytes:
    """A whole HTML page, UTF-8 (``page.html.j2``); with ``toc``, a table of contents of its
    sections after the first ``<h1>`` (:func:`sections`; none for fewer than two).

    Parameters
    ----------
    title : str
        The page's title (escaped).
    body : str
        Its HTML, built with :func:`esc` around every value.
    toc : bool
        With a table of contents.

    Returns
    -------
    bytes
        The page.
    """
    entries: list[tuple[str, str]] = []
    head, rest = "", body
    if toc:
        body, entries = sections(body)
        end = body.find("</h1>")
        head, rest = (body[:end + 5], body[end + 5:]) if end >= 0 else ("", body)
    return (render("page.html.j2", title=title, css=CSS, body=body, head=head, rest=rest,
                   toc=entries if len(entries) >= 2 else None)).encode()
