"""The controller protocols, in one place.

- :class:`Controller` -- the public one: a controller of yours (the load cell's force in,
  the stack voltage out); exported as :class:`twostage.Controller`.
- :class:`StateController` -- what the simulator drives: the built-in controllers'
  interface, the state estimate X_k of eq. (8) in. A :class:`Controller` of yours is
  adapted to it (:func:`twostage.control.plugin.adapt`).
- :class:`HandOverController` -- what the supervisor's force phase needs: a
  :class:`StateController` that starts from the voltage the stroke phase left
  (``reset(u_prev=...)``).

:data:`AnyController` is what :func:`twostage.control.catalog.make_controller` returns and
:func:`twostage.simulate` accepts.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Protocol, runtime_checkable

__all__ = ["AnyController", "Controller", "HandOverController", "StateController"]


@runtime_checkable
class Controller(Protocol):
    """What a controller of yours provides (a structural protocol: no base class needed).

    Attributes
    ----------
    horizon : int
        How many future reference samples :meth:`step` receives (at least 1).

    Notes
    -----
    Optional members, used when present:

    * ``label`` (str): the controller's name in tables and figures (default: the name of
      its class or factory);
    * ``disturbance`` (a pair of floats, or None): an estimate the simulator logs in the
      result's ``disturbance`` columns;
    * ``reset(u_prev=...)``: when the supervisor hands the force phase over, ``u_prev`` is
      the stack voltage the stroke phase left [V];
    * ``measurement = "state"``: :meth:`step` receives the state estimate ``(x, x')`` [m,
      m/s] of eq. (8) (what the built-in controllers take) instead of the force.

    Controllers that pickle (plain attributes, no open handles) run in ``--workers`` pools
    and on Dask.
    """

    horizon: int

    def reset(self) -> None:
        """Start afresh (called before every run)."""

    def step(self, force: float, preview: Sequence[float]) -> float:
        """One control step.

        Parameters
        ----------
        force : float
            The load cell's reading at sample k [N] -- with the simulated cell's noise,
            filter and ADC; the state estimate is available from :class:`StateEstimate`.
        preview : sequence of float
            The reference for samples k+1 .. k+``horizon`` [N].

        Returns
        -------
        float
            The stack voltage U_k to apply over the next sample [V]; a non-finite value
            stops the simulation with an error naming the controller and the sample.
        """


class StateController(Protocol):
    """What :func:`twostage.simulate` drives: the state estimate X_k = (x [m], x' [m/s])
    of eq. (8) in, the stack voltage U_k [V] out, ``horizon`` reference samples of
    preview; every built-in controller (``measurement = "state"``)."""

    horizon: int

    @property
    def disturbance(self) -> tuple[float, float] | None:
        """The disturbance estimate the simulator logs, or None."""

    def reset(self) -> None:
        """Start afresh (called before every run)."""

    def step(self, x_meas: Sequence[float], r_preview: Sequence[float]) -> float:
        """The stack voltage for the next sample [V]."""


class HandOverController(Protocol):
    """What the supervisor needs of a force-phase controller (the paper's MPC): a
    :class:`StateController` whose ``reset`` takes the voltage the stroke phase left."""

    horizon: int

    def reset(self, *, u_prev: float | None = None,
              x_prev: tuple[float, float] | None = None) -> None:
        """Start afresh with the stack at ``u_prev`` [V]."""

    def step(self, x_meas: Sequence[float], r_preview: Sequence[float]) -> float:
        """The stack voltage for the next sample [V]."""


#: Any controller the catalog makes: a built-in (state in) or one of yours (force in).
AnyController = StateController | Controller
