"""I/O and computation delay: when a computed voltage reaches the amplifier.

With ``timing.io_delay = d`` samples (``m = floor(d)``, ``f = d - m``), the command
``U_k`` computed from the measurement at sample ``k`` takes effect at
``t = (k + d) T``. Over the sample ``[jT, (j+1)T)`` the plant therefore holds
``U_{j-m-1}`` until ``(j + f) T`` and ``U_{j-m}`` after it; commands from before the
run are the rest voltage. ``d = 0`` is the paper's timing (the command acts at once).
"""

from __future__ import annotations

import math
from collections import deque
from typing import TYPE_CHECKING

from ..errors import Range, ScenarioError, check_range

if TYPE_CHECKING:
    from ..params import RigParams

#: The accepted delay [samples].
IO_DELAY_RANGE = Range(0.0, 2.0, unit="samples")


def check_sample_time(nominal: RigParams, truth: RigParams) -> None:
    """Refuse a true rig sampled at another rate: the sample time is the controller's."""
    dt = nominal.controller.dt
    if truth.controller.dt != dt:
        raise ScenarioError(f"the true rig's controller.dt = {truth.controller.dt:g} s differs "
                            f"from the nominal {dt:g} s: the sample time is the controller's")


class IODelay:
    """The commands a plant holds over each sample, for a delay of ``delay`` samples.

    Parameters
    ----------
    delay
        io_delay [samples], in [0, 2]
    rest
        the command in force before the run [V]
    """

    def __init__(self, delay: float, rest: float = 0.0) -> None:
        check_range("io_delay", delay, IO_DELAY_RANGE, ScenarioError)
        self.delay = float(delay)
        self.whole = int(math.floor(self.delay))
        self.fraction = self.delay - self.whole
        self.rest = float(rest)
        self.reset()

    def reset(self) -> None:
        """Forget every command; the plant holds ``rest`` until the first one arrives."""
        self._queue: deque[float] = deque([self.rest] * (self.whole + 1),
                                          maxlen=self.whole + 2)

    def push(self, command: float) -> tuple[float, float, float]:
        """Queue ``U_j``; returns ``(before, after, fraction)`` for the sample ``[jT, (j+1)T)``:
        the plant holds ``before`` for ``fraction * T``, then ``after``."""
        self._queue.append(float(command))
        after = self._queue[-1 - self.whole]
        before = self._queue[-2 - self.whole]
        return before, after, self.fraction
