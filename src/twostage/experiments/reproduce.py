"""``twostage reproduce``: every experiment of the report, run, in one result.

:func:`reproduce` runs the paper's figures (:mod:`.paper`), the two-stage
engagement (:mod:`.engage`) and the controller comparison (:mod:`.compare`) and
returns a :class:`Reproduction`, which :func:`twostage.report.render_report` turns
into files without simulating anything.
"""

from __future__ import annotations

from collections.abc import Callable
from concurrent.futures import Executor
from dataclasses import dataclass
from typing import Any

from ..linear import ForceModel
from ..params import RigParams
from .application import APPLIED, ApplicationRuns, run_applications
from .classes import ClassRuns, run_classes
from .compare import ComparisonRuns, run_comparison_runs
from .engage import EngagementRuns, run_engagements
from .paper import PaperRuns, Run, run_paper


@dataclass(frozen=True, kw_only=True)
class Reproduction:
    """Everything the report shows.

    Attributes
    ----------
    rig
        the rig of every run (and the nominal model of every controller)
    model
        the nominal discrete model, as plain numbers (:meth:`ForceModel.summary`)
    paper
        the paper's figures (Fig. 8-16)
    engagement
        the two-stage experiments, or None when not run
    comparison
        the controller comparison, or None when not run
    classes
        the shipped presets side by side (:mod:`.classes`), or None when not run
    application
        ABS stops and clutch launches per controller (:mod:`.application`)
    """

    rig: RigParams
    model: dict[str, Any]
    paper: PaperRuns
    engagement: EngagementRuns | None
    comparison: ComparisonRuns | None
    classes: ClassRuns | None = None
    application: ApplicationRuns | None = None


def reproduce(rig: RigParams, progress: Callable[[str], None] | None = None, *,
              engagement: bool = True, comparison: bool = True,
              true_rig: RigParams | None = None, realistic: bool = True,
              classes: bool = True, application: bool = True,
              executor: Executor | None = None) -> Reproduction:
    """Run the report's experiments: controllers from the nominal ``rig``, runs on
    ``true_rig`` (default ``rig``); with ``realistic``, every paper check again on the
    realistic rig (the nominal rig with :data:`twostage.presets.TRUE_PRESETS`
    ``realistic``). ``progress`` receives one line per step.

    With an ``executor`` (a process pool: ``twostage reproduce --workers``), the
    application's runs go to it, one controller a job, while this process runs the rest;
    the result is the same as without (every run is seeded and independent of the others;
    ``tests/test_application.py`` compares the two)."""
    from ..presets import preset_overrides
    from ..presets import true_rig as make_true

    say = progress or (lambda text: None)

    def paper_progress(i: int, n: int, run: Run) -> None:
        say(f"[{i + 1:2d}/{n}] {run.key} ({run.duration:g} s simulated)")

    pending = []
    if application and executor is not None:  # the longest first: the paper's MPC's long roads
        pending = [executor.submit(run_applications, None, names=(name,)) for name in APPLIED]
    real = make_true(rig, preset_overrides("realistic")) if realistic else None
    paper = run_paper(rig, paper_progress, true_rig=true_rig, realistic=real, scan=True)
    engage = run_engagements(rig, lambda text: say(f"[engage] {text}"), true_rig=true_rig) \
        if engagement else None
    compared = run_comparison_runs(rig, lambda text: say(f"[compare] {text}"),
                                   true_rig=true_rig) if comparison else None
    presets = run_classes(lambda text: say(f"[classes] {text}")) if classes else None
    if pending:
        parts = []
        for name, job in zip(APPLIED, pending):
            parts.append(job.result())
            say(f"[application] {name} (in a worker)")
        applied: ApplicationRuns | None = ApplicationRuns.merge(parts)
    else:
        applied = run_applications(lambda text: say(f"[application] {text}")) \
            if application else None
    return Reproduction(rig=rig, model=ForceModel.from_rig(rig).summary(), paper=paper,
                        engagement=engage, comparison=compared, classes=presets,
                        application=applied)
