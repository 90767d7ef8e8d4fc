"""How large a request may be: each limit enforced, up front, with what it would cost.

A request beyond these would not fail cleanly later -- it would exhaust the memory (or
the patience) first -- so it is refused before any work, with an estimate. The table, with
the reasons, is ``docs/limits.md``; the figures per sample are measured by
``benchmarks/bench_simulation.py`` (about 11 us and 250 bytes per sample of a closed-loop
run on the default rig, here).
"""

from __future__ import annotations

from .errors import Range, TwostageError, check_range

#: Samples of one run: ``simulate``, an engagement, a sweep's scenario (2000 s at 1 kHz).
MAX_SAMPLES = 2_000_000
#: The MPC horizon N (H is N x N; the generated Python step has N terms).
MAX_HORIZON = 500
#: Scenarios of one sweep.
MAX_SCENARIOS = 1_000_000
#: The largest seed of a sweep or a robustness set: each run's noise seed is derived as
#: ``seed * 1_000_003 + index``, which must stay an int64 (2**63 - 1) for every index.
MAX_SEED = 2**32 - 1
#: The fastest ABS stop's initial speed [km/h], beyond any road car.
MAX_SPEED_KMH = 400.0
#: The largest reference force [N]: 1 MN, far beyond any brake or clutch.
MAX_FORCE = 1e6
#: What one sample of a closed-loop run costs: memory [bytes] and time [s] (measured).
BYTES_PER_SAMPLE = 250
SECONDS_PER_SAMPLE = 11e-6


def _amount(value: float, units: tuple[tuple[float, str], ...]) -> str:
    for size, name in units:
        if value >= size:
            return f"{value / size:.3g} {name}"
    return f"{value:.3g} {units[-1][1]}"


def run_cost(samples: float) -> str:
    """``"about 250 GB and 3.1 h"``: memory and time of a run of ``samples`` samples."""
    memory = _amount(samples * BYTES_PER_SAMPLE, ((1e12, "TB"), (1e9, "GB"), (1e6, "MB"),
                                                  (1.0, "bytes")))
    seconds = samples * SECONDS_PER_SAMPLE
    time = _amount(seconds, ((86400 * 365, "years"), (86400, "days"), (3600, "h"), (60, "min"),
                             (1.0, "s")))
    return f"about {memory} and {time}"


def check_duration(name: str, duration: float, dt: float, error: type[TwostageError],
                   shortest: float | None = None) -> int:
    """The samples of a run of ``duration`` [s] at ``dt`` [s]; ``error`` naming ``name`` if it
    is shorter than ``shortest`` (default two samples) or longer than :data:`MAX_SAMPLES`."""
    low = 2 * dt if shortest is None else shortest
    accepted = Range(low, MAX_SAMPLES * dt, unit="s")
    note = ""
    if isinstance(duration, (int, float)) and duration == duration and duration > 0:
        samples = duration / dt
        if samples > MAX_SAMPLES:
            note = (f" ({samples:.4g} samples at dt = {dt:g} s, {run_cost(samples)}; at most "
                    f"{MAX_SAMPLES:.0e} samples)")
    check_range(name, duration, accepted, error, note=note)
    return int(round(duration / dt))
