"""A controller of your own, run as ``twostage compare --controller
examples.my_controller:MyController``: a PI on the measured force with the nominal static
inverse as feedforward.

It implements the public :class:`twostage.Controller` protocol -- ``horizon``, ``reset()``,
``step(force, preview)`` with the load cell's reading and the reference preview in newtons,
the stack voltage out -- and nothing else: no base class, no state estimate (take one from
:class:`twostage.StateEstimate` if your law needs it). It is built from the **nominal**
rig, the only one a user has, and it pickles (plain floats), so ``--workers`` pools and
Dask can run it.

The law, with T the sample time, K_s the nominal static gain [N/V] and F_0 the preload::

    e_k   = r_{k+1} - F_k
    I_k   = I_{k-1} + T e_k                          (frozen while the voltage saturates)
    U_k   = sat((r_{k+1} - F_0) / K_s + (kp e_k + ki I_k) / K_s)

``kp`` [1] and ``ki`` [1/s] are loop gains on the force error, not tuned: around the
static inverse the integral loop crosses over at about ki / (2 pi) = 40 Hz, a quarter of
the stack's 177 Hz resonance (``piezo.wn``), so it needs no model of the resonance.
"""

from __future__ import annotations

from collections.abc import Sequence

from twostage import RigParams


class MyController:
    """PI with the nominal static inverse as feedforward (a user's own controller)."""

    label = "my PI + feedforward"  # its name in tables and figures
    horizon = 1  # it reads r_{k+1} only

    def __init__(self, rig: RigParams, *, kp: float = 0.2, ki: float = 250.0) -> None:
        self.dt = rig.controller.dt
        self.gain = rig.force_per_volt  # K_s [N/V], nominal
        self.preload = rig.load.preload  # F_0 [N]: at a hand-over, the measured one
        self.u_min, self.u_max = rig.piezo.u_min, rig.piezo.u_max
        self.kp, self.ki = kp, ki
        self.reset()

    def reset(self, u_prev: float | None = None) -> None:
        """Start afresh; at a hand-over ``u_prev`` is the stack's voltage [V], which the
        integrator takes over so that the first command does not jump."""
        self.integral = 0.0
        if u_prev is not None and self.ki > 0:  # at the hand-over r = F_0 and e = 0:
            self.integral = u_prev * self.gain / self.ki  # U = ki I / K_s = u_prev

    def step(self, force: float, preview: Sequence[float]) -> float:
        """U_k [V] from the measured force F_k [N] and r_{k+1} [N]."""
        r = preview[0]
        e = r - force
        integral = self.integral + self.dt * e
        u = (r - self.preload + self.kp * e + self.ki * integral) / self.gain
        if self.u_min < u < self.u_max:  # anti-windup: integrate only off the rails
            self.integral = integral
        return min(max(u, self.u_min), self.u_max)
