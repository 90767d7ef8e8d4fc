"""Every closed-loop runner takes the sensors, their noise and the timing from the truth.

The runners: the single-run loop (:func:`twostage.simulate`), the engagement
(:func:`twostage.simulate_engagement`), the batch engine in numpy and compiled
(:func:`twostage.sim.batch.simulate_batch`), the ABS stop and the clutch launch
(:mod:`twostage.vehicle`). Two checks against the runner itself:

- force-phase runners (the loop, the batch engine): the nominal rig's load-cell noise,
  bandwidth and I/O delay changed, the truth kept, the run is bit-for-bit the same (the
  paper's MPC designs nothing from them, so a runner that read them from the nominal rig
  is the only way the run could change). The supervisor of the other runners designs its
  contact threshold and trip latency from those nominal values, as it should, so there
  the check is the next one;
- every runner with a load cell: the truth's noise set to 0 gives a smooth measured force
  while the nominal rig says 5 N, and the truth's 5 N stays noisy while the nominal rig
  says 0 N (issue 30's finding: an engagement on a noise-free truth still showed the
  nominal 5 N).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import pytest

from twostage.params import RigParams

NOMINAL = RigParams()
#: What the nominal rig may say about the sensors and the timing without changing a run.
ELSEWHERE = {"sensor.noise_std": 50.0, "sensor.bandwidth": 300.0, "timing.io_delay": 1.0}
QUIET = {"sensor.noise_std": 0.0}


def _loop(nominal: RigParams, truth: RigParams) -> Any:
    from twostage import MPC, simulate
    from twostage.sim.references import Sine

    return simulate(nominal, MPC.from_rig(NOMINAL), Sine(mean=3000.0, amplitude=1000.0,
                                                         freq=1.0),
                    duration=0.2, truth=truth, seed=4)


def _engage(nominal: RigParams, truth: RigParams) -> Any:
    from twostage import simulate_engagement

    return simulate_engagement(nominal, 4000.0, truth=truth, hold_time=0.05, seed=4)


def _batch(compiled: bool) -> Callable[[RigParams, RigParams], Any]:
    def run(nominal: RigParams, truth: RigParams) -> Any:
        from twostage.sim import kernel
        from twostage.sim.batch import simulate_batch
        from twostage.sim.references import Sine

        if compiled and not kernel.available():
            pytest.skip("numba is not installed: no compiled loop")
        return simulate_batch([truth], [nominal], [Sine(mean=3000.0, amplitude=1000.0,
                                                        freq=10.0)],
                              duration=0.2, seeds=[4], compiled=compiled)
    return run


def _abs(nominal: RigParams, truth: RigParams) -> Any:
    from twostage.vehicle.abs import simulate_abs

    return simulate_abs(nominal, road="dry", speed=30.0 / 3.6, truth=truth, seed=4).engagement


def _launch(nominal: RigParams, truth: RigParams) -> Any:
    from twostage.vehicle.launch import simulate_launch

    return simulate_launch(nominal, truth=truth, seed=4, max_duration=1.0).engagement


RUNNERS = {"loop": _loop, "engagement": _engage, "batch-numpy": _batch(False),
           "batch-compiled": _batch(True), "abs": _abs, "clutch-launch": _launch}


def _traces(res: Any) -> dict[str, Any]:
    return {k: np.asarray(getattr(res, k)) for k in ("force", "force_measured", "voltage")
            if hasattr(res, k)}


@pytest.mark.parametrize("runner", ["loop", "batch-numpy", "batch-compiled"])
def test_the_nominal_sensors_and_timing_do_not_reach_the_plant(runner: str) -> None:
    run = RUNNERS[runner]
    truth = NOMINAL.replace_dotted({"sensor.noise_std": 3.0})
    a = _traces(run(NOMINAL, truth))
    b = _traces(run(NOMINAL.replace_dotted(ELSEWHERE), truth))
    assert a.keys() == b.keys() and "force" in a
    for key in a:
        np.testing.assert_array_equal(a[key], b[key], err_msg=key)


@pytest.mark.parametrize("runner", [r for r in RUNNERS if not r.startswith("batch")])
def test_a_quiet_truth_gives_a_quiet_load_cell(runner: str) -> None:
    """Noise from the truth: 0 N there gives a measured force that differs from the true
    one only by the cell's filter (a smooth signal: its second difference is small), while
    the nominal rig still says 5 N."""
    run = RUNNERS[runner]
    quiet_rig = NOMINAL.replace_dotted(QUIET)
    noisy = _traces(run(NOMINAL, NOMINAL))["force_measured"]
    quiet = _traces(run(NOMINAL, quiet_rig))["force_measured"]
    told_quiet = _traces(run(quiet_rig, NOMINAL))["force_measured"]

    def roughness(x: Any) -> float:
        """The median |second difference| [N]: white noise's share of the signal, blind to
        the few sharp samples of a contact or a latch (a median, not a spread)."""
        return float(np.median(np.abs(np.diff(x, 2))))

    # 5 N of white noise through the cell's filter: newtons of second difference in most
    # samples; the force itself, filtered, moves far less from sample to sample
    assert roughness(noisy) > 2.0
    assert roughness(quiet) < 0.2 * roughness(noisy)
    assert roughness(told_quiet) > 0.5 * roughness(noisy)


def test_truth_is_the_one_name_and_the_old_ones_still_work() -> None:
    """``truth=`` everywhere; ``true_rig=`` (simulate) and ``plant_rig=`` (the actuator
    runners) name the same rig, and giving two different rigs is refused by name."""
    from twostage import MPC, simulate, simulate_engagement
    from twostage.errors import ParameterError
    from twostage.sim.references import Step

    truth = NOMINAL.replace_dotted({"piezo.wn": 1.1 * NOMINAL.piezo.wn})
    ref = Step(initial=1250.0, final=3000.0, t_step=0.01)
    a = simulate(NOMINAL, MPC.from_rig(NOMINAL), ref, duration=0.05, truth=truth)
    b = simulate(NOMINAL, MPC.from_rig(NOMINAL), ref, duration=0.05, true_rig=truth)
    np.testing.assert_array_equal(a.force, b.force)
    with pytest.raises(ParameterError, match="truth and true_rig"):
        simulate(NOMINAL, MPC.from_rig(NOMINAL), ref, duration=0.05, truth=truth,
                 true_rig=NOMINAL)
    with pytest.raises(ParameterError, match="truth and plant_rig"):
        simulate_engagement(NOMINAL, 4000.0, truth=truth, plant_rig=NOMINAL)
