"""Every section of ``run.py`` in turn: the sections' repetitions interleaved, the one-off
commands last. The harness is ``harness.py``, each section a ``sec_*.py``, the rendering
``docs_blocks.py``."""

from __future__ import annotations

import time
from contextlib import ExitStack
from typing import Any

from harness import Say, Section, machine
from sec_batch import robustness_section, sweep_10k_section, sweep_section
from sec_c import c_section
from sec_controllers import constrained_section, controller_section
from sec_fmu import fmu_section
from sec_reproduce import reproduce_section
from sec_single_run import single_run_sections


def run_all(*, repeat: int, quick: bool, say: Say) -> dict[str, Any]:
    """Every section; the JSON ``run.py`` writes. The sections' repetitions are interleaved
    (:class:`Section`); the one-off commands (the 10,000-scenario sweep, reproduce) last."""
    t0 = time.perf_counter()
    info = machine()
    with ExitStack() as stack:
        sections: list[Section] = [controller_section(quick), constrained_section(quick)]
        for extra in (c_section(quick, stack), fmu_section(quick, stack)):
            if extra is not None:
                sections.append(extra)
        sections += single_run_sections(quick)
        sections += [robustness_section(quick), sweep_section(quick)]
        for rep in range(repeat):
            for sec in sections:
                sec.repetition()
            say(f"  repetition {rep + 1}/{repeat} of {len(sections)} sections "
                f"({time.perf_counter() - t0:.0f} s)")
        results = [sec.result() for sec in sections]
    if not quick:
        results.append(sweep_10k_section(say))
        results.append(reproduce_section(say))
    return {"machine": info, "quick": quick, "repeat": repeat, "sections": results,
            "duration_s": time.perf_counter() - t0}
