"""The paper's MPC cost with what the paper leaves out: real constraints, other
estimators, disturbance extrapolation, and running without preview.

:class:`PredictiveMPC` minimises eq. (19), ``J = ||R - Y||^2 + lam ||dU||^2`` with
``Y = P Z + H dU + L d`` (eq. 18), optionally subject to

``u_min <= U_{k-1} + sum_{i<=j} dU_i <= u_max`` and ``|dU_j| <= slew dt`` for j < N,

solved as a dense QP by DAQP (a dual active-set solver for small dense QPs;
``docs/controllers.md`` compares it with OSQP and qpOASES-class solvers).
Each step first forms the unconstrained optimum of eq. (21) for all N moves
(one matrix-vector product) and checks it against every constraint: when it
is feasible it *is* the QP's solution (no constraint active) and no solver is
called. Otherwise DAQP solves the QP, warm-started from its workspace (``Model.update``
without ``sense`` keeps the working set of the previous solve); if the
solver reports failure the step falls back to the unconstrained first move
clipped to the slew and voltage bounds (always feasible) and counts it in
``fallbacks``.

Options:

- ``estimator``: ``"delayed"`` (eq. 23) or ``"kalman"`` (:mod:`.estimators`);
- ``d_order``: 0 holds the disturbance over the horizon (the paper), 1 extrapolates
  it linearly from its last two estimates
  (``d_{k+j} = d_{k-1} + (j + 1) (d_{k-1} - d_{k-2})``);
- ``preview``: ``"full"`` (the paper: the future reference is known), ``"hold"``
  (only the present reference ``r_k``, held over the horizon) or ``"extrapolate"``
  (``r_k + j (r_k - r_{k-1})``).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from ..errors import ParameterError, TwostageError
from ..linear import Array
from ..params import RigParams
from .estimators import DelayedEstimate, KalmanDisturbance
from .inputs import checked_step_inputs
from .law import ControlLaw
from .mpc import KN_PER_N

PREVIEWS = ("full", "hold", "extrapolate")
ESTIMATORS = ("delayed", "kalman")


class PredictiveMPC:
    """Eq. (19)-(22) with constraints, estimator, extrapolation and preview options.

    Parameters
    ----------
    law
        the paper's precomputed law (model, horizon, lam, voltage limits, the QP's data)
    slew_rate
        bound on ``|dU| / dt`` [V/s]; None: the law's own ``law.slew_rate`` (None
        there too: no slew constraint)
    constrained
        enforce the voltage (and slew) bounds as QP constraints; if False,
        the unconstrained move is clipped as in the paper
    estimator
        ``"delayed"`` or ``"kalman"``
    kalman
        keyword arguments of :class:`KalmanDisturbance` (``sigma_x``, ``q_w``)
    d_order
        0 (hold d) or 1 (extrapolate d linearly)
    preview
        ``"full"``, ``"hold"`` or ``"extrapolate"``
    u_initial
        U_{-1} [V]
    qp_every_step
        solve the QP on every step, not only when the unconstrained optimum breaks a bound
        (the same commands: for benchmarking the shortcut against the plain QP)
    """

    measurement = "state"  #: step() takes the state estimate X_k (twostage.Controller)

    def __init__(self, law: ControlLaw, *, slew_rate: float | None = None,
                 constrained: bool = True, estimator: str = "delayed",
                 kalman: dict[str, Any] | None = None, d_order: int = 0,
                 preview: str = "full", u_initial: float = 0.0,
                 qp_every_step: bool = False) -> None:
        if preview not in PREVIEWS:
            raise ParameterError(f"preview = {preview!r}: accepted " + ", ".join(PREVIEWS))
        if estimator not in ESTIMATORS:
            raise ParameterError(f"estimator = {estimator!r}: accepted " + ", ".join(ESTIMATORS))
        if d_order not in (0, 1):
            raise ParameterError(f"d_order = {d_order!r}: accepted 0 or 1")
        if slew_rate is not None:
            law = law.with_slew_rate(slew_rate)
        self.law = law
        self.horizon = N = law.horizon
        self.dt = law.model.dt
        self.constrained, self.preview, self.d_order = constrained, preview, d_order
        self.qp_every_step = qp_every_step
        self.slew_rate = law.slew_rate
        A, B = law.model.A, law.model.B
        if estimator == "kalman":
            self.estimator: DelayedEstimate | KalmanDisturbance = KalmanDisturbance(
                A, B, **(kalman or {}))
        else:
            self.estimator = DelayedEstimate(A, B)
        self.estimator_name = estimator
        # The law's moves, reordered for v = [R (N, in N), Z (3), d (2), d - d_prev (2), 1]
        # (the reference in newtons here), then scaled so that feasibility is |z| <= 1
        # row by row: z = S [dU; U] - c.
        moves = law.moves
        M = np.hstack([KN_PER_N * moves[:, :N], moves[:, N:N + 5], law.moves_ramp,
                       moves[:, N + 5:]])
        T = law.cumulative
        MU = T @ M
        MU[:, N + 2] += 1.0  # U_j = U_{k-1} + sum dU: Z[2] is U_{k-1}
        step = law.du_max
        self._du_scale = 1.0 / step if np.isfinite(step) else 1e-9
        mid, half = 0.5 * (law.u_max + law.u_min), 0.5 * (law.u_max - law.u_min)
        MUs = MU / half
        MUs[:, -1] -= mid / half
        self._M = np.vstack([M * self._du_scale, MUs])  # (2N, N + 8)
        # Simple bounds on dU (slew) first, then T dU (voltage, shifted by U_{k-1}).
        self._bu = np.concatenate([np.full(N, min(step, 1e30)), np.full(N, law.u_max)])
        self._bl = np.concatenate([np.full(N, max(-step, -1e30)), np.full(N, law.u_min)])
        self._qp = self._new_qp() if constrained else None
        self.u_initial = float(u_initial)
        self.reset()

    def _new_qp(self) -> Any:
        """A DAQP model of this controller's QP (bounds filled in at each solve)."""
        import daqp

        qp = daqp.Model()
        qp.setup(self.law.hessian, np.zeros(self.horizon), self.law.cumulative,
                 self._bu.copy(), self._bl.copy())
        return qp

    def __getstate__(self) -> dict[str, Any]:
        """What pickles: everything but the DAQP model (a C object), which a copy rebuilds
        from the law (the same QP; only its warm start is lost)."""
        return {k: v for k, v in self.__dict__.items() if k != "_qp"}

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        self._qp = self._new_qp() if self.constrained else None

    @classmethod
    def from_rig(cls, rig: RigParams, *, lam: float | None = None, horizon: int | None = None,
                 slew: bool = True, **options: object) -> PredictiveMPC:
        """For a rig's nominal model; ``slew`` bounds dU by the amplifier's slew rate.

        ``options`` are the keyword options of the constructor (``constrained``,
        ``estimator``, ``kalman``, ``d_order``, ``preview``). With
        ``estimator="kalman"`` and no ``kalman`` settings, ``sigma_x`` comes from the
        rig's load-cell noise and ``q_w`` is 2 V per sample (``docs/controllers.md``).

        Parameters
        ----------
        rig : RigParams
            The nominal rig.
        lam : float, optional
            Lambda of eq. (19) [kN^2/V^2]; default ``rig.controller.lam``.
        horizon : int, optional
            N; default ``rig.controller.horizon``.
        slew : bool
            Bound the moves by the amplifier's slew rate.
        **options
            The constructor's keyword options.
        """
        law = ControlLaw.from_rig(rig, lam=lam, horizon=horizon, slew=slew)
        if options.get("estimator") == "kalman" and "kalman" not in options:
            sigma = max(rig.sensor.noise_std, 0.5) / rig.force_per_displacement
            options["kalman"] = {"sigma_x": sigma, "q_w": 2.0}
        return cls(law, **options)  # type: ignore[arg-type]

    def reset(self, *, u_prev: float | None = None,
              x_prev: tuple[float, float] | None = None) -> None:
        """Start afresh with U_{k-1} = ``u_prev`` (default ``u_initial``).

        Parameters
        ----------
        u_prev : float, optional
            U_{k-1} [V]; default ``u_initial``.
        x_prev : tuple of float, optional
            X_{k-1} [m, m/s] (the estimator starts from U_{k-1} alone).
        """
        self._u = self.u_initial if u_prev is None else float(u_prev)
        self.estimator.reset(self._u)
        self._d = (0.0, 0.0)
        self._r_prev: float | None = None
        self._r_prev2: float | None = None
        self.qp_solves = 0
        self.qp_iterations = 0
        self.fallbacks = 0

    @property
    def disturbance(self) -> tuple[float, float]:
        """The disturbance estimate used by the last step [m, m/s]."""
        return self._d

    @property
    def u_prev(self) -> float:
        """U_{k-1}, the last applied voltage [V]."""
        return self._u

    def _reference(self, r_preview: Sequence[float]) -> list[float]:
        """The reference the controller may use without preview [N]."""
        # r_k is what the previous call announced as its next sample (the first call
        # knows only r_preview[0], one sample early: documented in docs/controllers.md).
        r_k = float(r_preview[0]) if self._r_prev is None else self._r_prev
        slope = 0.0
        if self.preview == "extrapolate" and self._r_prev2 is not None:
            slope = r_k - self._r_prev2
        self._r_prev2 = r_k
        self._r_prev = float(r_preview[0])
        return [r_k + slope * (j + 1) for j in range(self.horizon)]

    def step(self, x_meas: Sequence[float], r_preview: Sequence[float]) -> float:
        """One step: estimate, the N moves of eq. (21) or the QP, apply the first (eq. 22).

        Parameters
        ----------
        x_meas
            (2,) measured state X_k [m, m/s]
        r_preview
            (N,) reference for samples k+1 .. k+N [N]

        Returns
        -------
        U_k [V]
        """
        xm0, xm1, rs = checked_step_inputs("PredictiveMPC", x_meas, r_preview, self.horizon)
        r = rs if self.preview == "full" else self._reference(rs)
        x0, x1, d0, d1 = self.estimator.update((xm0, xm1))
        if self.d_order:
            dd0, dd1 = d0 - self._d[0], d1 - self._d[1]
        else:
            dd0 = dd1 = 0.0
        self._d = (d0, d1)
        u = self._u
        zv = self._M.dot(np.array(r + [x0, x1, u, d0, d1, dd0, dd1, 1.0], dtype=float))
        if self.qp_every_step and self.constrained:  # the plain QP, no shortcut
            du = self.solve_qp(zv[:self.horizon] / self._du_scale)
        else:
            z = zv.tolist()
            du = float(z[0]) / self._du_scale
            if self.constrained and (max(z) > 1.0 or min(z) < -1.0):  # a bound acts: the QP
                du = self.solve_qp(np.array(z[:self.horizon]) / self._du_scale)
        # The paper clips the unconstrained move; the QP meets its bounds only to rounding:
        # either way the voltage itself never leaves the rails.
        u = min(max(u + du, self.law.u_min), self.law.u_max)
        self._u = u
        self.estimator.commit(u)
        return u

    def solve_qp(self, du_free: Array) -> float:
        """The constrained first move [V] from U_{k-1} = :attr:`u_prev`; ``du_free`` is the
        unconstrained optimum of the N moves [V]. A subclass may solve the same QP another
        way (``benchmarks/sec_controllers.py``: OSQP).

        Parameters
        ----------
        du_free : ndarray
            The unconstrained moves (N,) [V].
        """
        assert self._qp is not None
        N, u = self.horizon, self._u
        bu, bl = self._bu, self._bl
        bu[N:] = self.law.u_max - u
        bl[N:] = self.law.u_min - u
        # The QP's linear term: its unconstrained minimiser is du_free.
        self._qp.update(f=-self.law.hessian @ du_free, bupper=bu, blower=bl)
        x, _, exitflag, info = self._qp.solve()
        self.qp_solves += 1
        self.qp_iterations += int(info["iterations"])
        if exitflag >= 1:
            return float(x[0])
        self.fallbacks += 1
        step = min(self.law.du_max, 1e30)
        du = min(max(float(du_free[0]), -step), step)
        return min(max(u + du, self.law.u_min), self.law.u_max) - u

    def solve_reference(self, du_free: Array, u_prev: float) -> Array:
        """All N constrained moves for a given unconstrained optimum (for tests) [V].

        Parameters
        ----------
        du_free : ndarray
            The unconstrained moves (N,) [V].
        u_prev : float
            U_{k-1} [V].
        """
        self._u = float(u_prev)
        N = self.horizon
        if self._qp is None:
            raise TwostageError("solve_reference needs constrained=True")
        bu, bl = self._bu, self._bl
        bu[N:] = self.law.u_max - u_prev
        bl[N:] = self.law.u_min - u_prev
        self._qp.update(f=-self.law.hessian @ du_free, bupper=bu, blower=bl)
        x, _, exitflag, _ = self._qp.solve()
        if exitflag < 1:
            raise TwostageError(f"DAQP failed with exit flag {exitflag}")
        return np.asarray(x, dtype=float)

    def free_moves(self, x_meas: Sequence[float], r_preview: Sequence[float],
                   d: tuple[float, float] = (0.0, 0.0), u_prev: float = 0.0) -> Array:
        """The unconstrained optimum of all N moves (eq. 21), without touching the memory.

        Parameters
        ----------
        x_meas : sequence of float
            X_k [m, m/s].
        r_preview : sequence of float
            The reference for samples k+1 .. k+N [N].
        d : tuple of float
            The disturbance estimate [m, m/s].
        u_prev : float
            U_{k-1} [V].
        """
        v = np.array([float(ri) for ri in r_preview]
                     + [float(x_meas[0]), float(x_meas[1]), u_prev, d[0], d[1], 0.0, 0.0, 1.0])
        moves: Array = (self._M @ v)[:self.horizon] / self._du_scale
        return moves
