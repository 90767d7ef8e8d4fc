"""The pages' shell (twostage/templates/page.html.j2): a title escaped, the body as built,
a table of contents of the sections (issue 33, points 8 and 10)."""

from __future__ import annotations

import re

from twostage.htmlpage import page, render


def test_the_page_escapes_its_title_and_keeps_the_body() -> None:
    out = page("a <b> & 'c'", "<h1>T</h1><p>x &amp; y</p>").decode()
    assert "<title>a &lt;b&gt; &amp; &#39;c&#39;</title>" in out
    assert "<body><h1>T</h1><p>x &amp; y</p></body></html>\n" in out
    assert out.startswith("<!doctype html>") and "nav" not in out.split("<body>")[1]


def test_the_table_of_contents_links_every_section_in_order() -> None:
    """Every <h2> gets an id (its own kept) and an entry, in order, after the <h1>; the
    entries' text is the heading's, tags dropped and escaped once (an ``&amp;`` in the
    heading stays ``&amp;`` in the entry, not ``&amp;amp;``); under two sections, none."""
    body = ("<h1>Report</h1><h2>Rig</h2><p>.</p><h2 id='engage'>The <i>whole</i> "
            "engagement</h2><h2>A &amp; B</h2>")
    out = page("t", body, toc=True).decode()
    nav = re.search(r"<nav class='toc'>(.*?)</nav>", out).group(1)  # type: ignore[union-attr]
    assert re.findall(r"href='#([^']+)'>([^<]+)<", nav) == [
        ("s1", "Rig"), ("engage", "The whole engagement"), ("s3", "A &amp; B")]
    assert out.index("</h1>") < out.index("<nav") < out.index("<h2 id='s1'>Rig</h2>")
    assert "<h2 id='engage'>" in out and "<h2 id='s3'>A &amp; B</h2>" in out
    assert "<nav" not in page("t", "<h1>R</h1><h2>Only</h2>", toc=True).decode()


def test_templates_escape_what_a_user_set() -> None:
    """The sizing template escapes a design's name (a user's catalogue could hold any text);
    markup the code built and marks safe (the embedded figure) passes through."""
    from types import SimpleNamespace

    spec = SimpleNamespace(clamp=10e3, apply_time=0.2, gaps=(2e-3, 3e-3), supply=48.0)
    design = {"k": 1, "name": "<script>x</script>", "parts": {"preload_kN": 6.0},
              "apply_time_s": 0.1, "mass_kg": 1.0, "energy_J": 2.0,
              "runs": [{"apply_time_s": 0.1}, {"apply_time_s": 0.12}], "config": "design-1.toml"}
    out = render("size.html.j2", spec=spec, feasible=True, designs=[design], gaps=["2", "3"],
                 reasons=[], pareto_png="<img alt='p'>", searched=5,
                 constraints=[("supply", "stall at 48 V", 3)])
    assert "&lt;script&gt;x&lt;/script&gt;" in out and "<script>" not in out
    assert "<img alt='p'>" in out and "<td class='l'>0.1, 0.12</td>" in out
    assert "Sizing: 10 kN within 0.2 s, gaps 2-3 mm, 48 V supply" in out
