"""``twostage reproduce``: every experiment of the report, run, in one result.

:func:`reproduce` runs the paper's figures (:mod:`.paper`), the two-stage
engagement (:mod:`.engage`) and the controller comparison (:mod:`.compare`) and
returns a :class:`Reproduction`, which :func:`twostage.report.render_report` turns
into files without simulating anything.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from concurrent.futures import Executor
from dataclasses import dataclass
from functools import partial
from typing import Any

from ..experiments.application import APPLIED, ApplicationRuns, run_applications
from ..experiments.classes import run_classes
from ..experiments.compare import run_comparison_runs
from ..experiments.engage import run_engagements
from ..experiments.paper import Run, run_paper
from ..experiments.reproduction import Reproduction
from ..linear import ForceModel
from ..params import RigParams


def reproduce(rig: RigParams, progress: Callable[[str], None] | None = None, *,
              engagement: bool = True, comparison: bool = True,
              true_rig: RigParams | None = None, realistic: bool = True,
              classes: bool = True, application: bool = True,
              executor: Executor | None = None) -> Reproduction:
    """Run the report's experiments: controllers from the nominal ``rig``, runs on
    ``true_rig`` (default ``rig``); with ``realistic``, every paper check again on the
    realistic rig (the nominal rig with :data:`twostage.presets.TRUE_PRESETS`
    ``realistic``). ``progress`` receives one line per step.

    With an ``executor`` (a process pool: ``twostage reproduce --workers``), every part
    is a job (the application one controller a job), the longest first; the result is
    the same as without (every run is seeded and independent of the others;
    ``tests/test_application.py`` compares the two)."""
    return _reproduce(rig, progress, engagement=engagement, comparison=comparison,
                      true_rig=true_rig, realistic=realistic, classes=classes,
                      application=application, executor=executor, draw=False)[0]


def reproduce_drawn(rig: RigParams, progress: Callable[[str], None] | None = None, *,
                    executor: Executor, true_rig: RigParams | None = None,
                    **parts: bool) -> tuple[Reproduction, dict[str, Any]]:
    """:func:`reproduce` in the ``executor``'s workers, each part drawn in the worker that
    ran it as soon as its runs are done (what ``twostage reproduce --workers`` does):
    the reproduction and its drawn parts, for
    ``twostage.report.render_report(rep, drawn=drawn)`` -- the same files as
    ``render_report(reproduce(...))``. ``parts``: :func:`reproduce`'s switches."""
    return _reproduce(rig, progress, true_rig=true_rig, executor=executor, draw=True,
                      **parts)


@dataclass(frozen=True)
class Part:
    """One job of the report: ``run(progress=...)`` gives the runs of part ``key``
    (``tag``: its progress lines' prefix; ``label``: its name in them)."""

    key: str
    tag: str
    label: str
    run: Callable[..., Any]


def report_parts(rig: RigParams, *, true_rig: RigParams | None = None, realistic: bool = True,
                 engagement: bool = True, comparison: bool = True, classes: bool = True,
                 application: bool = True) -> list[Part]:
    """The jobs of :func:`reproduce` (its switches), the longest first: the comparison,
    the paper's figures, the application one controller a job, the engagement, the
    classes."""
    from ..presets import preset_overrides
    from ..presets import true_rig as make_true

    real = make_true(rig, preset_overrides("realistic")) if realistic else None
    parts = []
    if comparison:
        parts.append(Part("comparison", "compare", "compare",
                          partial(run_comparison_runs, rig, true_rig=true_rig)))
    parts.append(Part("paper", "paper", "paper",
                      partial(run_paper, rig, true_rig=true_rig, realistic=real, scan=True)))
    if application:
        parts += [Part("application", "application", f"application: {name}",
                       partial(run_applications, names=(name,))) for name in APPLIED]
    if engagement:
        parts.append(Part("engagement", "engage", "engage",
                          partial(run_engagements, rig, true_rig=true_rig)))
    if classes:
        parts.append(Part("classes", "classes", "classes", run_classes))
    return parts


def run_part(part: Part, draw: bool) -> tuple[Any, Any]:
    """One part of the report, as a worker runs it: ``part.run(progress=None)`` and, with
    ``draw``, the part drawn from its runs (:func:`twostage.report.draw_part`)."""
    runs = part.run(progress=None)
    if not draw:
        return runs, None
    from ..report import draw_part

    return runs, draw_part(part.key, runs)


#: The order of the report's parts (and of a run in one process).
REPORT_ORDER = ("paper", "engagement", "comparison", "classes", "application")


#: Seconds between the lines that name the parts still running (no silence longer).
HEARTBEAT_S = 5.0


def _await_parts(jobs: Mapping[Any, Any], finished: dict[Any, tuple[str, Any, Any]],
                 say: Callable[[str], None]) -> None:
    """Wait for the report's parts in the workers, as each finishes: ``[k/n parts] LABEL
    done at T s, ETA ~E s`` (the ETA: the mean time per finished part times the parts
    left), and every :data:`HEARTBEAT_S` seconds the parts still running; each part's
    ``(key, runs, drawn)`` into ``finished`` under its job."""
    import time
    from concurrent.futures import FIRST_COMPLETED, wait

    t0 = time.perf_counter()
    total, pending = len(jobs), set(jobs)
    say(f"[0/{total} parts] running in worker processes: "
        + ", ".join(jobs[j].label for j in jobs))
    while pending:
        done, pending = wait(pending, timeout=HEARTBEAT_S, return_when=FIRST_COMPLETED)
        elapsed = time.perf_counter() - t0
        if not done:
            names = sorted(jobs[j].label for j in pending)
            shown = ", ".join(names[:4]) + (f" and {len(names) - 4} more" if len(names) > 4
                                            else "")
            say(f"[{total - len(pending)}/{total} parts] {elapsed:.0f} s: {len(names)} to "
                f"finish ({shown})")
            continue
        for job in done:
            p = jobs[job]
            runs, drawn_part = job.result()
            finished[job] = (p.key, runs, drawn_part)
            n = len(finished)
            eta = f", ETA ~{elapsed / n * (total - n):.0f} s" if n < total else ""
            say(f"[{n}/{total} parts] {p.label} done at {elapsed:.1f} s{eta}")


def _reproduce(rig: RigParams, progress: Callable[[str], None] | None, *,
               true_rig: RigParams | None = None, executor: Executor | None, draw: bool,
               **switches: bool) -> tuple[Reproduction, dict[str, Any]]:
    say = progress or (lambda text: None)

    def paper_progress(i: int, n: int, run: Run) -> None:
        say(f"[{i + 1:2d}/{n}] {run.key} ({run.duration:g} s simulated)")

    def tagged(tag: str) -> Callable[[str], None]:
        return lambda text: say(f"[{tag}] {text}")

    parts = report_parts(rig, true_rig=true_rig, **switches)
    results: list[tuple[str, Any, Any]] = []
    if executor is None:  # here, one after the other, in the report's order
        for p in sorted(parts, key=lambda p: REPORT_ORDER.index(p.key)):
            shown = paper_progress if p.key == "paper" else tagged(p.tag)
            results.append((p.key, p.run(progress=shown), None))
    else:
        jobs = {executor.submit(run_part, p, draw and p.key != "application"): p
                for p in parts}
        finished: dict[Any, tuple[str, Any, Any]] = {}
        try:
            _await_parts(jobs, finished, say)
        except BaseException:  # a part failed (or Ctrl-C): the queued parts never start
            for job in jobs:
                job.cancel()
            raise
        results = [finished[job] for job in jobs]  # in the parts' order
    found: dict[str, Any] = {}
    drawn: dict[str, Any] = {}
    for key, runs, drawn_part in results:
        if key != "application":
            found[key] = runs
        if drawn_part is not None:
            drawn[key] = drawn_part
    applied = [runs for key, runs, _ in results if key == "application"]
    if applied:  # the controllers' parts in APPLIED's order: one run_applications call
        found["application"] = ApplicationRuns.merge(applied)
        if draw:
            from ..report import draw_part

            drawn["application"] = draw_part("application", found["application"])
    rep = Reproduction(rig=rig, model=ForceModel.from_rig(rig).summary(), paper=found["paper"],
                       engagement=found.get("engagement"), comparison=found.get("comparison"),
                       classes=found.get("classes"), application=found.get("application"))
    return rep, drawn
