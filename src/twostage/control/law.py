"""The paper's control law, eq. (11)-(23), computed once: :class:`ControlLaw`.

Everything that runs the law reads this one frozen object through its public
attributes and computes no gain of its own: the Python step of
:class:`~twostage.control.MPC`, the constrained
:class:`~twostage.control.predictive.PredictiveMPC`, the vectorised batch engine
(:mod:`twostage.sim.batch`), MPSMC (the same law on its sliding surface) and the
C exporter (:mod:`twostage.export.c`).

Units, stated once for the whole object:

- the state ``X = [x, x']`` is in [m, m/s] (eq. 8), the disturbance ``d`` likewise;
- voltages ``U`` and moves ``dU`` are in [V];
- the output ``Y`` and the reference ``R`` are in [kN], the unit of the cost of
  eq. (19), so that ``lam`` is in [kN^2/V^2] as in the paper;
- a gain is in [V] per unit of what it multiplies ([V/kN] on the reference,
  [V/m] and [V s/m] on the state, [V/V] on a voltage).

The Python controllers take the reference in newtons (like the rest of the
package) and convert it at their edge; the exported C takes it in kN and says so
in the parameter's name, ``r_preview_kN``.

The law, with ``G = (H^T H + lam I)^-1 H^T`` and ``e_1^T G = gain``:

``dU = G (R - y_offset - P Z_k - L d)``  (eq. 21, all N moves; ``Z_k = [X_k; U_{k-1}]``)

``U_k = sat(U_{k-1} + dU_k)``  (eq. 22)

``d_{k-1} = X_k - A X_{k-1} - B U_{k-1}``, held over the horizon (eq. 23);

substituting eq. (23) into the first row of eq. (21) folds the step into five
coefficients (:attr:`ControlLaw.offset`, :attr:`~ControlLaw.k_x`,
:attr:`~ControlLaw.k_u`, :attr:`~ControlLaw.k_prev` and the reference gain):

``dU_k = gain . R - offset - k_x . X_k - k_u U_{k-1} + k_prev . X_{k-1}``

(``k_z . Z_k`` alone, with ``d = 0``, at the first step, which has no ``X_{k-1}``).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from .._version import install_hint
from ..errors import ParameterError, Range, check_range
from ..limits import MAX_HORIZON
from ..linear import Array, ForceModel, augment, prediction_matrices
from ..params import RigParams
from .inputs import check_limits

if TYPE_CHECKING:
    import control
    import scipy.signal


def move_gains(H: Array, lam: float) -> Array:
    """``(H^T H + lam I)^-1 H^T`` of eq. (21), by a solve instead of an inverse.

    Parameters
    ----------
    H
        (N, N) the input-to-output prediction matrix of eq. (18) [kN/V]
    lam
        lambda > 0 of eq. (19) [kN^2/V^2]

    Returns
    -------
    (N, N): row j maps ``R - y_offset - P Z - L d`` [kN] to the move dU_{k+j} [V]
    """
    N = H.shape[0]
    return np.linalg.solve(H.T @ H + lam * np.eye(N), H.T)


@dataclass(frozen=True, kw_only=True)
class ControlLaw:
    """The paper's MPC law, everything precomputed, with the paper's names.

    Build it with :func:`design_mpc` or :meth:`from_rig`. Units: see the module
    docstring (state [m, m/s], voltage [V], output and reference [kN]).

    Parameters
    ----------
    model
        the discrete model of eq. (9)-(10) (A, B, C, y_offset, dt)
    horizon
        N, the prediction and control horizon
    lam
        lambda of eq. (19), weight on dU [kN^2/V^2]
    u_min, u_max
        saturation limits, and the voltage bounds of the QP [V]
    slew_rate
        the constrained variant's bound on ``|dU| / dt`` [V/s], or None (no bound)
    Ahat, Bhat, Chat, Dhat
        (n+1, n+1), (n+1,), (n+1,) and (n+1, n): the augmented model of eq. (12)-(14)
    P, H, L
        (N, n+1), (N, N) and (N, N n): the prediction matrices of eq. (18)
    G
        (N, N) ``(H^T H + lam I)^-1 H^T``, all N moves of eq. (21) [V/kN]
    gain
        (N,) its first row, the move dU_k per unit of R_{k+1..k+N} [V/kN]
    k_z
        (n+1,) ``gain P``, on ``Z_k = [X_k; U_{k-1}]`` (the step with d = 0)
    k_d
        (n,) ``gain L (1_N kron I_n)``, on the held disturbance of eq. (23)
    offset
        ``sum(gain) y_offset``, the reference offset [V]
    k_x
        (n,) ``k_z[:n] + k_d``, on X_k once eq. (23) is substituted
    k_u
        ``k_z[n] - k_d . B``, on U_{k-1} once eq. (23) is substituted [V/V]
    k_prev
        (n,) ``k_d A``, on X_{k-1} once eq. (23) is substituted
    hessian
        (N, N) ``2 (H^T H + lam I)``, the QP's Hessian of J in dU [kN^2/V^2]
    moves
        (N, N + 2 n + 2) all N unconstrained moves as one linear map of
        ``v = [R_{k+1..k+N} [kN], X_k, U_{k-1}, d_{k-1}, 1]``: ``dU = moves @ v`` [V]
    moves_ramp
        (N, n) the moves per unit of ``d_{k-1} - d_{k-2}`` when the
        disturbance is extrapolated linearly, ``d_{k+j} = d_{k-1} + (j + 1)(d_{k-1} - d_{k-2})``
    cumulative
        (N, N) lower-triangular ones: ``U_{k+j} = U_{k-1} + (cumulative dU)_j``,
        the voltage constraints' matrix
    """

    model: ForceModel
    horizon: int
    lam: float
    u_min: float
    u_max: float
    slew_rate: float | None
    Ahat: Array
    Bhat: Array
    Chat: Array
    Dhat: Array
    P: Array
    H: Array
    L: Array
    G: Array
    gain: Array
    k_z: Array
    k_d: Array
    offset: float
    k_x: Array
    k_u: float
    k_prev: Array
    hessian: Array
    moves: Array
    moves_ramp: Array
    cumulative: Array

    @classmethod
    def from_rig(cls, rig: RigParams, *, lam: float | None = None, horizon: int | None = None,
                 slew: bool = False) -> ControlLaw:
        """The law for a rig's nominal model (``rig.controller`` unless overridden);
        ``slew`` sets :attr:`slew_rate` to the amplifier's (when it is modelled).

        Parameters
        ----------
        rig : RigParams
            The nominal rig.
        lam : float, optional
            Lambda of eq. (19) [kN^2/V^2]; default ``rig.controller.lam``.
        horizon : int, optional
            N; default ``rig.controller.horizon``.
        slew : bool
            Bound the moves by the amplifier's slew rate (the constrained variant).
        """
        return design_mpc(ForceModel.from_rig(rig),
                          horizon=rig.controller.horizon if horizon is None else horizon,
                          lam=rig.controller.lam if lam is None else lam,
                          u_min=rig.piezo.u_min, u_max=rig.piezo.u_max,
                          slew_rate=rig.slew_rate if slew and rig.amplifier.enabled else None)

    @property
    def dt(self) -> float:
        """The sample time T [s]."""
        return self.model.dt

    @property
    def du_max(self) -> float:
        """The largest move per sample, ``slew_rate dt`` [V] (inf without a slew bound)."""
        return math.inf if self.slew_rate is None else self.slew_rate * self.model.dt

    def with_slew_rate(self, slew_rate: float | None) -> ControlLaw:
        """The same law with another slew bound [V/s] (no gain depends on it).

        Parameters
        ----------
        slew_rate : float or None
            The bound on ``|dU| / dt`` [V/s]; None: no bound.
        """
        _check_slew_rate(slew_rate)
        return dataclasses.replace(self, slew_rate=slew_rate)

    def optimal_moves(self, z: Array, r_kN: Array, d_stack: Array) -> Array:
        """All N moves of eq. (21), solved with the full matrices (no precomputed gain).

        Parameters
        ----------
        z
            (n+1,) augmented state Z_k = [X_k; U_{k-1}]
        r_kN
            (N,) reference Y_{k+1..k+N} [kN], including the offset
        d_stack
            (N n,) disturbances (d_k, ..., d_{k+N-1}) stacked

        Returns
        -------
        (N,) dU_k .. dU_{k+N-1} [V]
        """
        H, lam = self.H, self.lam
        rhs = H.T @ (r_kN - self.model.y_offset - self.P @ z - self.L @ d_stack)
        return np.linalg.solve(H.T @ H + lam * np.eye(self.horizon), rhs)


    def linear_law(self, measurement: str = "force", *, preview: bool = True,
                   library: str = "scipy") -> scipy.signal.StateSpace | control.StateSpace:
        """The unconstrained law (eq. 21-23 folded, no saturation) as a discrete
        state-space system (``dt`` = T), from the measurement and the reference preview to
        the voltage U_k [V].

        The law is linear in (X_k, X_{k-1}, U_{k-1}, R): with the controller's state
        ``xi_k = [X_{k-1}; U_{k-1}]`` it is ``U_k = k_prev . X_{k-1} + (1 - k_u) U_{k-1}
        - k_x . X_k + gain . (R - y_offset)``, and ``xi_{k+1} = [X_k; U_k]``. The offset
        of the preload cancels when the reference is given above the preload, so every
        input is a deviation from the operating point:

        - ``measurement="force"`` (default): inputs ``[y_k, r_1 .. r_N]``, the measured
          force and the preview, both in N above the preload; the state estimate of the
          ``difference`` sensor is inside (``x = y / K``, ``x' = (x_k - x_{k-1}) / T``,
          ``K`` the force per displacement), so this is the controller of a loop around
          the plant's force;
        - ``measurement="state"``: inputs ``[x_k, x'_k, r_1 .. r_N]``, the state
          [m, m/s] as :meth:`~twostage.control.MPC.step` takes it, and the preview in N.

        From the zero state it gives the voltages :class:`~twostage.control.MPC` gives from
        rest (its first step, without X_{k-1}, agrees there) while nothing saturates.

        Parameters
        ----------
        measurement : str
            ``"force"`` or ``"state"``, as above.
        preview : bool
            With the preview's inputs (default); ``False`` keeps the measurement's only,
            the feedback part with the reference at zero: the ``K`` of the loop
            ``L = -K P`` that ``twostage analyze`` evaluates.
        library : str
            ``"scipy"`` (a :class:`scipy.signal.StateSpace`, the default) or
            ``"control"`` (a :class:`control.StateSpace` with named signals carrying their
            units: inputs ``force_N`` (or ``x_m``, ``xdot_m_per_s``) and ``r1_N`` ..
            ``rN_N``, output ``voltage_V``; with :meth:`ForceModel.to_control
            <twostage.linear.ForceModel.to_control>` as ``P``, ``control.margin(-K * P)``
            is the loop's margin).

        Returns
        -------
        scipy.signal.StateSpace or control.StateSpace
            Three states ``[x_{k-1}, x'_{k-1}, U_{k-1}]``, one output U_k [V].
        """
        import scipy.signal

        if measurement not in ("force", "state"):
            raise ParameterError(f"measurement = {measurement!r}: accepted 'force', 'state'")
        if library not in ("scipy", "control"):
            raise ParameterError(f"library = {library!r}: accepted 'scipy', 'control'")
        N = self.horizon
        kx, kp, ku = np.asarray(self.k_x, dtype=float), np.asarray(self.k_prev), self.k_u
        g = np.asarray(self.gain, dtype=float) * 1e-3  # V/kN -> V/N
        T = self.dt
        if measurement == "state":
            A = np.zeros((3, 3))
            A[2, :] = [kp[0], kp[1], 1.0 - ku]
            B = np.zeros((3, 2 + N))
            B[0, 0] = B[1, 1] = 1.0
            B[2, :2], B[2, 2:] = -kx, g
            measured = ["x_m", "xdot_m_per_s"]
        else:
            K = self.model.C[0] * 1e3  # the force per displacement [N/m]
            # xi = [x_{k-1}, x'_{k-1}, U_{k-1}]; x_k = y / K, x'_k = (y / K - xi_0) / T
            cu = np.array([kp[0] + kx[1] / T, kp[1], 1.0 - ku])  # U_k on xi
            dy = -(kx[0] + kx[1] / T) / K  # U_k on y_k
            A = np.zeros((3, 3))
            A[1, 0] = -1.0 / T
            A[2, :] = cu
            B = np.zeros((3, 1 + N))
            B[0, 0] = 1.0 / K
            B[1, 0] = 1.0 / (K * T)
            B[2, 0], B[2, 1:] = dy, g
            measured = ["force_N"]
        if not preview:
            B = B[:, :len(measured)]
        C, D = A[2:3, :].copy(), B[2:3, :].copy()
        if library == "scipy":
            return scipy.signal.StateSpace(A, B, C, D, dt=T)
        try:
            import control
        except ImportError:
            raise ParameterError("linear_law(library='control') needs python-control: "
                                 + install_hint("control")) from None
        inputs = measured + ([f"r{i}_N" for i in range(1, N + 1)] if preview else [])
        return control.ss(A, B, C, D, T, inputs=inputs, outputs=["voltage_V"],
                          states=["x_prev_m", "xdot_prev_m_per_s", "U_prev_V"],
                          name="mpc_law")


#: The name of :class:`ControlLaw` in releases before 0.4 (still accepted).
MPCDesign = ControlLaw


def _check_slew_rate(slew_rate: float | None) -> None:
    if slew_rate is not None:
        check_range("slew_rate", slew_rate, Range(0.0, None, lo_open=True, unit="V/s"),
                    note=" or None")


def design_mpc(model: ForceModel, *, horizon: int, lam: float, u_min: float, u_max: float,
               slew_rate: float | None = None) -> ControlLaw:
    """Precompute the paper's MPC law for ``model`` (eq. 11-23): the one place that does.

    Parameters
    ----------
    model
        discrete model of eq. (9)-(10)
    horizon
        N >= 1
    lam
        lambda > 0 of eq. (19), cost in kN and V [kN^2/V^2]
    u_min, u_max
        saturation limits [V], u_min < u_max
    slew_rate
        bound on ``|dU| / dt`` for the constrained variant [V/s], or None
    """
    check_range("horizon", horizon, Range(1, MAX_HORIZON, integer=True))
    check_range("lam", lam, Range(0.0, None, lo_open=True))
    check_limits(u_min, u_max)
    _check_slew_rate(slew_rate)
    N = int(horizon)
    A, B = model.A, model.B
    n = A.shape[0]
    Ahat, Bhat, Chat, Dhat = augment(A, B, model.C)
    P, H, L = prediction_matrices(Ahat, Bhat, Chat, Dhat, N)
    G = move_gains(H, lam)
    gain = G[0]
    held = np.kron(np.ones((N, 1)), np.eye(n))  # (N n, n): d held over the horizon (eq. 23)
    # d_{k-1} is estimated at step k, so d_{k+j} lies j + 1 samples ahead of it.
    ramp = np.kron(np.arange(1, N + 1, dtype=float)[:, None], np.eye(n))
    k_z = gain @ P
    k_d = gain @ L @ held
    y0 = model.y_offset
    moves = np.hstack([G, -G @ P, -G @ L @ held, -(G @ np.full(N, y0))[:, None]])
    k_u = float(k_z[n] - k_d @ B)
    offset = float(gain.sum() * y0)
    for name, values in (("gain", gain), ("k_z", k_z), ("k_d", k_d), ("offset", [offset]),
                         ("k_u", [k_u]), ("moves", moves)):
        if not np.all(np.isfinite(values)):
            raise ParameterError(
                f"the MPC design is degenerate: its {name} is not finite (model A = "
                f"{model.A.tolist()}, B = {model.B.tolist()}, horizon = {N}, lam = {lam!r}); "
                "check piezo.wn, piezo.zeta, piezo.beta and controller.dt")
    return ControlLaw(
        model=model, horizon=N, lam=float(lam), u_min=float(u_min), u_max=float(u_max),
        slew_rate=None if slew_rate is None else float(slew_rate),
        Ahat=Ahat, Bhat=Bhat, Chat=Chat, Dhat=Dhat, P=P, H=H, L=L, G=G, gain=gain,
        k_z=k_z, k_d=k_d, offset=offset, k_x=k_z[:n] + k_d, k_u=k_u, k_prev=k_d @ A,
        hessian=2.0 * (H.T @ H + lam * np.eye(N)), moves=moves, moves_ramp=-G @ L @ ramp,
        cumulative=np.tril(np.ones((N, N))))
