"""The HTML reports, rendered from results that the experiments computed.

Nothing here simulates: :func:`render_report` turns a
:class:`~twostage.experiments.reproduction.Reproduction` into the files of
``twostage reproduce`` (``report.html``, ``metrics.json``, ``figures/*.png``,
``runs/*.csv``) as ``{relative path: bytes}``; :func:`render_comparison` and
:func:`render_identification` do the same for ``twostage compare`` and
``twostage identify --report``. The caller writes the files (atomically, through
:mod:`twostage.io`). Every number in the text comes from the data rendered.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from concurrent.futures import Executor
from typing import TYPE_CHECKING, Any

from .._version import __version__
from ..experiments.paper import METRIC_NAMES
from ..htmlpage import page, render
from ..io import json_text
from ..params import to_dict
from ..presets import differences
from . import application, classes, comparison, engagement, paper
from .comparison import render_comparison
from .identification import render_identification

if TYPE_CHECKING:
    from ..experiments.reproduction import Reproduction

__all__ = ["DRAW", "draw_part", "render_comparison", "render_identification", "render_report"]


#: What draws each part of the report from its runs: the paper's figures give what
#: ``paper.html.j2`` draws and the files, the other parts ``(html, files, metrics block)``.
DRAW: dict[str, Callable[[Any], Any]] = {
    "paper": paper.figures, "engagement": engagement.section,
    "comparison": comparison.section, "classes": classes.section,
    "application": application.section}


def draw_part(key: str, runs: Any) -> Any:
    """Part ``key`` of the report drawn from its runs (:data:`DRAW`): what
    :func:`render_report` takes as ``drawn[key]``."""
    return DRAW[key](runs)


def render_report(rep: Reproduction, executor: Executor | None = None,
                  drawn: Mapping[str, Any] | None = None) -> dict[str, bytes]:
    """Every file of the ``twostage reproduce`` report (``report.html`` among them).

    ``drawn`` holds parts already drawn (:func:`draw_part`), e.g. in the worker that ran
    them (:func:`twostage.pipelines.reproduce.reproduce_drawn`); with an ``executor``
    (a process pool) the others are drawn in its workers, here without. The files are
    the same bytes whichever way (``tests/test_application.py``)."""
    rig = rep.rig
    done: dict[str, Any] = dict(drawn or {})
    parts: tuple[tuple[str, Any, str], ...] = (
        ("engagement", rep.engagement,
         "The whole engagement (stroke phase, supervisor, faults) is in <a href='#engage'>the "
         "second part</a>."),
        ("comparison", rep.comparison,
         "Every controller beyond the paper, compared on the same rig: <a href='#compare'>the "
         "third part</a>."),
        ("classes", rep.classes,
         "The shipped actuator classes (the 4 kN clutch, the 10 kN brake) side by side: "
         "<a href='#classes'>the fourth part</a>."),
        ("application", rep.application,
         "The actuator in its application, every controller: ABS stops of a quarter car "
         "and a clutch launch, <a href='#application'>the fifth part</a>."))
    runs_of = {"paper": rep.paper, **{key: runs for key, runs, _ in parts}}
    pending = {key: executor.submit(draw_part, key, runs) for key, runs in runs_of.items()
               if runs is not None and key not in done} if executor is not None else {}

    def part(key: str) -> Any:
        if key not in done:
            done[key] = pending[key].result() if key in pending else \
                draw_part(key, runs_of[key])
        return done[key]

    summary = {"twostage_version": __version__, **paper.summary(rep.paper), "model": rep.model,
               "rig": to_dict(rig)}
    extra, links = "", []
    body = part("paper")
    files = dict(body[1])
    for key, runs, link in parts:
        if runs is not None:
            html, more, summary[key] = part(key)
            files.update(more)
            extra += html
            links.append(link)
    files["metrics.json"] = json_text(summary).encode("utf-8")
    checked = [c for c in rep.paper.claims if c.agrees is not None]
    rig_rows = (
        ("wn, zeta, beta", f"{rig.piezo.wn:g} rad/s, {rig.piezo.zeta:g}, "
                           f"{rig.piezo.beta:g} m/(V s^2)"),
        ("sample time, horizon", f"{rig.controller.dt:g} s, N = {rig.controller.horizon}"),
        ("force levels", "the paper's" if rig.experiments.force_scale == 1.0
         and rig.experiments.force_offset == 0.0 else
         f"the paper's F as {rig.experiments.force_offset / 1e3:g} kN + "
         f"{rig.experiments.force_scale:g} F; each lambda below runs as "
         f"{rig.experiments.force_scale ** 2:g} x lambda (the same loop in volts)"),
        ("voltage range", f"[{rig.piezo.u_min:g}, {rig.piezo.u_max:g}] V"),
        ("preload", f"{rig.load.preload / 1e3:g} kN"),
        ("force per volt", f"{rig.force_per_volt:.4g} N/V ({rig.load.output_map} map)"),
        ("hysteresis", rig.hysteresis.model),
        ("amplifier slew limit", f"{rig.slew_rate:.3g} V/s"
                                 + ("" if rig.amplifier.enabled else " (off)")),
        ("load-cell noise", f"{rig.sensor.noise_std:g} N RMS, seed {rig.simulation.seed}"),
    )
    drawn_paper, _ = body
    files["report.html"] = page("twostage: reproduction of the paper's force phase", toc=True,
                                body=render(
        "paper.html.j2", links=links, version=__version__,
        agree=sum(1 for c in checked if c.agrees), checked=len(checked), rig_rows=rig_rows,
        truth=differences(rep.paper.rig, rep.paper.true_rig), claims=checked,
        realistic=any(c.realistic_agrees is not None for c in checked),
        figures=drawn_paper["figures"], scan=drawn_paper["scan"],
        metric_names=METRIC_NAMES, all_runs=paper.all_runs(rep.paper),
        horizon=rig.controller.horizon, extra=extra))
    return files
