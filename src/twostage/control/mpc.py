"""The paper's model predictive controller, eq. (9)-(23), with saturation.

The law itself -- the augmented model of eq. (11)-(14), the prediction matrices
of eq. (18) and the closed-form optimum of eq. (21) folded with the estimate of
eq. (23) -- is computed once, in :mod:`twostage.control.law`
(:class:`~twostage.control.law.ControlLaw`). :class:`MPC` runs it as a small
stateful controller whose step is a few multiply-adds on Python floats:

``dU_k = gain . R - offset - k_x . X_k - k_u U_{k-1} + k_prev . X_{k-1}``   (eq. 21-23)
``U_k  = sat(U_{k-1} + dU_k)``                                             (eq. 22)
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

from ..errors import ParameterError, shown
from ..params import RigParams
from .inputs import INPUT_MAX, NonFiniteInput
from .law import ControlLaw, MPCDesign, design_mpc

if TYPE_CHECKING:
    import control
    import scipy.signal

__all__ = ["MPC", "ControlLaw", "MPCDesign", "NonFiniteInput", "design_mpc"]

#: kN per N: the law's reference is in kN, the controllers' in N.
KN_PER_N = 1e-3


def _step_source(law: ControlLaw) -> str:
    """Python source of the controller step with every coefficient of ``law`` as a literal.

    The step is the folded law of :mod:`twostage.control.law`, unrolled over the
    horizon, so that it runs as a handful of float multiply-adds (about 1 us in
    CPython) instead of array operations; at the first step, with no X_{k-1},
    ``d = 0`` and the step uses ``k_z``. The estimate d_{k-1} itself is only
    formed when asked for (:attr:`MPC.disturbance`).
    """
    N = law.horizon
    g = [float(v) * KN_PER_N for v in law.gain]  # V/kN -> V/N: the reference is in newtons
    c0 = law.offset
    kz = [float(v) for v in law.k_z]
    cx0, cx1 = (float(v) for v in law.k_x)
    cp0, cp1 = (float(v) for v in law.k_prev)
    cu = law.k_u
    a = [float(v) for v in law.model.A.ravel()]
    b = [float(v) for v in law.model.B]
    rs = ", ".join(f"r{i}" for i in range(N)) + ("," if N == 1 else "")
    preview = " + ".join(f"{g[i]!r} * r{i}" for i in range(N))
    size = " + ".join(["abs(x0)", "abs(x1)"] + [f"abs(r{i})" for i in range(N)])
    return f"""
def make(u, p0, p1, first, pp0=0.0, pp1=0.0, up=None):
    # pp0, pp1, up: X_(k-1) and U_(k-1) of the last step, kept to form d on request

    def step(x_meas, r_preview):
        nonlocal u, p0, p1, first, pp0, pp1, up
        try:
            x0, x1 = x_meas
            {rs} = r_preview
            size = {size}
            if first:  # no X_(k-1): d = 0
                du = ({preview} - {c0!r}
                      - ({kz[0]!r} * x0 + {kz[1]!r} * x1 + {kz[2]!r} * u))
            else:
                du = ({preview} - {c0!r}
                      - ({cx0!r} * x0 + {cx1!r} * x1 + {cu!r} * u)
                      + ({cp0!r} * p0 + {cp1!r} * p1))
        except OverflowError:  # an integer beyond any float
            size = du = float("inf")
        except (TypeError, ValueError):
            raise ParameterError(f"MPC.step: x_meas = {{shown(x_meas)}}, r_preview = "
                                 f"{{shown(r_preview)}}: expected the state [x, x'] (2 numbers) "
                                 "and the reference for the next horizon = {N} samples") from None
        if not isinstance(du, float):
            raise ParameterError(f"MPC.step: x_meas and r_preview must hold plain numbers, got "
                                 f"{{type(du).__name__}}")
        if not size <= {INPUT_MAX!r}:  # NaN, infinite, or beyond INPUT_MAX
            raise NonFiniteInput(f"MPC.step got a non-finite input, or one beyond {INPUT_MAX:g} "
                                 f"in magnitude (x_meas = {{shown(x_meas)}}, or a reference); "
                                 "state unchanged")
        v = u + du  # eq. (22), then saturation
        if v > {law.u_max!r}:
            v = {law.u_max!r}
        elif v < {law.u_min!r}:
            v = {law.u_min!r}
        pp0, pp1, up, first = p0, p1, (u if not first else None), False
        u, p0, p1 = v, x0, x1
        return v

    def memory():
        return u, p0, p1, pp0, pp1, up, first

    def disturbance():  # eq. (23): d_(k-1) = X_k - A X_(k-1) - B U_(k-1)
        if up is None:
            return (0.0, 0.0)
        return (p0 - ({a[0]!r} * pp0 + {a[1]!r} * pp1 + {b[0]!r} * up),
                p1 - ({a[2]!r} * pp0 + {a[3]!r} * pp1 + {b[1]!r} * up))

    return step, memory, disturbance
"""


def _compiled(source: str) -> Any:
    """The ``make`` function of a step's source (:func:`_step_source`)."""
    namespace: dict[str, Any] = {"ParameterError": ParameterError,
                                 "NonFiniteInput": NonFiniteInput, "shown": shown}
    exec(compile(source, "<twostage.MPC.step>", "exec"), namespace)
    return namespace["make"]


class MPC:
    """The paper's MPC as a small stateful controller.

    Memory: the previous measured state X_{k-1}, the previous applied
    (saturated) voltage U_{k-1} and the last disturbance estimate. Use
    :meth:`from_rig` to build one. :meth:`step` is compiled from
    :func:`_step_source` with the law's coefficients as literals; ``source`` holds it.

    Parameters
    ----------
    law
        the precomputed :class:`~twostage.control.law.ControlLaw`
    u_initial
        U_{-1}, the voltage the stack holds when control starts [V]
    """

    measurement = "state"  #: step() takes the state estimate X_k (twostage.Controller)

    def __init__(self, law: ControlLaw, u_initial: float = 0.0) -> None:
        self.law = law
        self.horizon = law.horizon
        self.dt = law.model.dt
        self.u_initial = float(u_initial)
        self.source = _step_source(law)
        self._make = _compiled(self.source)
        self.reset()

    def __getstate__(self) -> dict[str, Any]:
        """What pickles: everything but the compiled step, which is rebuilt from
        ``source`` with the controller's memory (so a copy continues where it stood)."""
        state = {k: v for k, v in self.__dict__.items() if k not in ("step", "_make",
                                                                      "_memory", "_disturbance")}
        state["_memory_values"] = self._memory()
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        u, p0, p1, pp0, pp1, up, first = state.pop("_memory_values")
        self.__dict__.update(state)
        self._make = _compiled(self.source)
        self.step, self._memory, self._disturbance = self._make(  # type: ignore[method-assign]
            u, p0, p1, first, pp0, pp1, up)

    @classmethod
    def from_rig(cls, rig: RigParams, *, horizon: int | None = None, lam: float | None = None,
                 u_initial: float = 0.0) -> MPC:
        """The paper's MPC for a rig's nominal model (Table 1 values by default).

        Parameters
        ----------
        rig : RigParams
            The nominal rig.
        horizon : int, optional
            N; default ``rig.controller.horizon``.
        lam : float, optional
            Lambda of eq. (19) [kN^2/V^2]; default ``rig.controller.lam``.
        u_initial : float
            U_{-1}, the stack's voltage when control starts [V].
        """
        return cls(ControlLaw.from_rig(rig, lam=lam, horizon=horizon), u_initial=u_initial)

    def linear_law(self, measurement: str = "force", *, preview: bool = True,
                   library: str = "scipy") -> scipy.signal.StateSpace | control.StateSpace:
        """This controller's unconstrained law as a discrete state-space system
        (:meth:`ControlLaw.linear_law`: inputs the measured force and the preview, in N above
        the preload; output U [V]).

        Parameters
        ----------
        measurement : str
            ``"force"`` (the measured force in) or ``"state"`` (X_k in).
        preview : bool
            ``False``: the measurement's inputs only (the feedback part, the loop's ``K``).
        library : str
            ``"scipy"`` or ``"control"`` (named, unit-labelled signals).

        Returns
        -------
        scipy.signal.StateSpace or control.StateSpace
            The law, as :meth:`ControlLaw.linear_law` returns it.
        """
        return self.law.linear_law(measurement, preview=preview, library=library)

    def reset(self, *, u_prev: float | None = None,
              x_prev: tuple[float, float] | None = None) -> None:
        """Start afresh: U_{k-1} = ``u_prev`` (default ``u_initial``), no disturbance.

        With ``x_prev`` the controller also knows X_{k-1}, so its first step
        already estimates d (eq. 23); without it the first estimate is zero.

        Parameters
        ----------
        u_prev : float, optional
            U_{k-1} [V]; default ``u_initial``.
        x_prev : tuple of float, optional
            X_{k-1} [m, m/s], when known.
        """
        u = self.u_initial if u_prev is None else float(u_prev)
        first = x_prev is None
        p0, p1 = (0.0, 0.0) if x_prev is None else (float(x_prev[0]), float(x_prev[1]))
        self.step, self._memory, self._disturbance = self._make(u, p0, p1, first)  # type: ignore[method-assign]

    def step(self, x_meas: Sequence[float], r_preview: Sequence[float]) -> float:
        """One control step: estimate d (eq. 23), move (eq. 21-22), saturate.

        (Replaced per instance by the compiled step; this documents it.)

        Parameters
        ----------
        x_meas
            (2,) measured state X_k = [x, x'] [m, m/s]
        r_preview
            (N,) reference force for samples k+1 .. k+N [N]

        Returns
        -------
        U_k, the voltage to apply over the next sample [V]
        """
        raise NotImplementedError  # pragma: no cover - replaced in reset()

    @property
    def u_prev(self) -> float:
        """U_{k-1}, the last applied voltage [V]."""
        return float(self._memory()[0])

    @property
    def disturbance(self) -> tuple[float, float]:
        """The estimate d_{k-1} = X_k - A X_{k-1} - B U_{k-1} of the last step (eq. 23) [m, m/s].

        Zero before the first step and when the last step had no X_{k-1}.
        """
        return self._disturbance()  # type: ignore[no-any-return]
