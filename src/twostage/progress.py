"""Counted progress lines with an ETA, for the commands whose steps are few and long
(``compare``'s controllers, ``size``'s verifications, ``tune``'s horizons, ``reproduce``'s
parts): ``[k/n] what (12.3 s, ETA ~40 s)``. The sweeps and studies, whose steps are many
and short, have a bar (:class:`twostage.runner.engine.Progress`, tqdm).
"""

from __future__ import annotations

import time
from collections.abc import Callable


class Counted:
    """Numbered progress lines: each :meth:`step` says ``[k/n] text``, the time since the
    first step and, from the second on, an ETA -- the mean time of the steps finished so
    far times the steps left (a guess that says so: ``~``).

    Parameters
    ----------
    say : callable
        Where a line goes (the command's progress callback).
    total : int
        The number of steps, >= 1.
    """

    def __init__(self, say: Callable[[str], None], total: int) -> None:
        self.say, self.total, self.k = say, max(int(total), 1), 0
        self.t0 = time.perf_counter()

    def step(self, text: str) -> None:
        """Step ``k + 1`` starts: say so, with the time so far and the ETA.

        Parameters
        ----------
        text : str
            What the step does.
        """
        elapsed = time.perf_counter() - self.t0
        done = self.k
        self.k += 1
        eta = (f", ETA ~{elapsed / done * (self.total - done):.0f} s" if done else "")
        self.say(f"[{self.k}/{self.total}] {text} ({elapsed:.1f} s{eta})")
