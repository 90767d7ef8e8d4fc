"""The linear force-phase model and the paper's prediction matrices.

State of eq. (8): ``x = [x, x']``, the stack displacement [m] and its rate
[m/s] (``docs/model.md`` explains why the state is a displacement although
the paper calls it force). Output: the clamping force in kN,
``y = C x + y_offset`` with ``C = [K_F / 1000, 0]`` and ``y_offset`` the
preload in kN, so the cost of eq. (19) is in kN and V as in the paper. The
systems that leave (:meth:`ForceModel.to_statespace`, :meth:`ForceModel.to_control`)
carry the force in N, the Python API's unit (``docs/units.md``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from ._version import install_hint
from .errors import ParameterError
from .params import RigParams

if TYPE_CHECKING:
    import control
    import scipy.signal

Array = NDArray[np.floating[Any]]

#: The force units a system out or in may carry, in N.
FORCE_UNITS = {"N": 1.0, "kN": 1e3}


def kN_per(force_unit: str) -> float:
    """kN in one ``force_unit`` (:data:`FORCE_UNITS`); a ParameterError naming the accepted
    units otherwise.

    Parameters
    ----------
    force_unit : str
        ``"N"`` or ``"kN"``.

    Returns
    -------
    float
        1e-3 for N, 1 for kN.
    """
    if force_unit not in FORCE_UNITS:
        raise ParameterError(f"force_unit = {force_unit!r}: accepted "
                             + ", ".join(repr(u) for u in FORCE_UNITS))
    return FORCE_UNITS[force_unit] / 1e3


@dataclass(frozen=True, kw_only=True)
class ForceModel:
    """Discrete force-phase model of eq. (9)-(10) with its output map.

    Parameters
    ----------
    Ac
        (2, 2) continuous system matrix of eq. (8) [1/s, 1/s^2]
    Bc
        (2,) continuous input vector of eq. (8) [m/(V s^2)]
    A
        (2, 2) discrete system matrix, eq. (9)
    B
        (2,) discrete input vector, eq. (9) [m/V]
    C
        (2,) output map, eq. (10) [kN/m, kN s/m]
    y_offset
        output offset, the preload [kN]
    dt
        sample time T [s]
    """

    Ac: Array
    Bc: Array
    A: Array
    B: Array
    C: Array
    y_offset: float
    dt: float

    @classmethod
    def from_rig(cls, rig: RigParams, dt: float | None = None) -> ForceModel:
        """The nominal model of a rig (Table 1 values), discretised at ``dt``.

        Parameters
        ----------
        rig : RigParams
            The nominal rig.
        dt : float, optional
            Sample time [s]; default ``rig.controller.dt``.
        """
        dt = rig.controller.dt if dt is None else dt
        Ac, Bc = continuous_matrices(rig.piezo.wn, rig.piezo.zeta, rig.piezo.beta)
        A, B = discretize(Ac, Bc, dt)
        C = np.array([rig.force_per_displacement / 1e3, 0.0])
        return cls(Ac=Ac, Bc=Bc, A=A, B=B, C=C, y_offset=rig.load.preload / 1e3, dt=dt)


    # --- models out and in ------------------------------------------------------
    # One unit convention for every system that leaves or enters (docs/units.md): the force
    # in N, as everywhere else in the Python API. The model's own C is in kN (eq. 19's cost is
    # in kN and V, as in the paper) and stays inside.
    def to_statespace(self, *, continuous: bool = False, force_unit: str = "N"
                      ) -> scipy.signal.StateSpace:
        """The model as :class:`scipy.signal.StateSpace` with 2-D matrices: discrete
        (``A``, ``B``, ``C``, 0, ``dt`` = T; eq. 9-10) or, with ``continuous``, eq. (8)
        (``Ac``, ``Bc``, ``C``, 0). Input U [V], state [m, m/s], output the force above
        the preload in ``force_unit`` (N; add :attr:`y_offset` [kN] for the clamp force).

        Parameters
        ----------
        continuous : bool
            Eq. (8) instead of the discrete model.
        force_unit : str
            ``"N"`` (the Python API's unit, the default) or ``"kN"`` (the model's own C).

        Returns
        -------
        scipy.signal.StateSpace
            One input, two states, one output.
        """
        import scipy.signal

        scale = 1.0 / kN_per(force_unit)  # the model's C is in kN
        A, B = (self.Ac, self.Bc) if continuous else (self.A, self.B)
        matrices = (A, B.reshape(-1, 1), scale * self.C.reshape(1, -1), np.zeros((1, 1)))
        return scipy.signal.StateSpace(*matrices) if continuous else \
            scipy.signal.StateSpace(*matrices, dt=self.dt)

    def to_control(self, *, continuous: bool = False, force_unit: str = "N"
                   ) -> control.StateSpace:
        """The model as :class:`control.StateSpace` (python-control, the ``control``
        extra), discrete with ``dt`` = T or, with ``continuous``, eq. (8); the matrices of
        :meth:`to_statespace`, with named signals that carry their units: input
        ``voltage_V``, states ``x_m`` and ``xdot_m_per_s``, output ``force_N`` (the force
        above the preload; ``force_kN`` with ``force_unit="kN"``). The force unit is the
        one :meth:`MPC.linear_law <twostage.control.MPC.linear_law>` takes, so
        ``control.margin(-K * P)`` is the loop's margin as ``twostage analyze`` prints it.

        Parameters
        ----------
        continuous : bool
            Eq. (8) instead of the discrete model.
        force_unit : str
            ``"N"`` (default) or ``"kN"``.

        Returns
        -------
        control.StateSpace
            Named ``plant``: one input, two states, one output.
        """
        try:
            import control
        except ImportError:
            raise ParameterError("ForceModel.to_control needs python-control: "
                                 + install_hint("control")) from None
        sys = self.to_statespace(continuous=continuous, force_unit=force_unit)
        names = {"inputs": ["voltage_V"], "outputs": [f"force_{force_unit}"],
                 "states": ["x_m", "xdot_m_per_s"], "name": "plant"}
        if continuous:
            return control.ss(sys.A, sys.B, sys.C, sys.D, **names)
        return control.ss(sys.A, sys.B, sys.C, sys.D, self.dt, **names)

    @classmethod
    def from_statespace(cls, sys: Any, *, y_offset: float = 0.0, dt: float | None = None,
                        force_unit: str | None = None) -> ForceModel:
        """A model from a user's state-space system: :class:`scipy.signal.StateSpace`
        (or ``dlti``/``lti`` in state-space form) or :class:`control.StateSpace`.

        Accepted: second order (the paper's eq. 8 is), one input (the voltage [V]), one
        output (the force above the preload, in ``force_unit``), no feed-through (D = 0:
        a stack's force does not jump with its voltage). A discrete system keeps its
        sample time (``dt``, if given, must equal it); its continuous matrices are the
        exact inverse of the zero-order hold, the matrix logarithm of ``[[A, B], [0, 1]]``
        divided by T (the system must have no eigenvalue on the negative real axis, or
        none exists). A continuous system is discretised at ``dt`` (required). Anything
        else is refused with the reason.

        Parameters
        ----------
        sys : scipy.signal.StateSpace or control.StateSpace
            The user's system, as above.
        y_offset : float
            The preload, in ``force_unit``.
        dt : float, optional
            Sample time [s].
        force_unit : str, optional
            ``"N"`` or ``"kN"``, the unit of the system's output and of ``y_offset``. A
            python-control system whose output is named ``force_N`` or ``force_kN`` (as
            :meth:`to_control` names it) says it itself; any other system must be told:
            a force unit guessed wrong is a model a thousand times off.

        Returns
        -------
        ForceModel
            The model, its output map in kN as :meth:`from_rig`'s.
        """
        import scipy.linalg

        named = list(getattr(sys, "output_labels", []) or [])
        said = named[0][len("force_"):] if len(named) == 1 and named[0] in (
            "force_N", "force_kN") else None
        if force_unit is None:
            if said is None:
                raise ParameterError(
                    "from_statespace: force_unit is needed (accepted 'N', 'kN'): the "
                    "system does not say the unit of its force output (a python-control "
                    "output named force_N or force_kN does)")
            force_unit = said
        elif said is not None and said != force_unit:
            raise ParameterError(f"from_statespace: force_unit = {force_unit!r}, but the "
                                 f"system's output is named force_{said}")
        to_kN = kN_per(force_unit)
        try:
            A = np.atleast_2d(np.asarray(sys.A, dtype=float))
            B = np.atleast_2d(np.asarray(sys.B, dtype=float))
            C = np.atleast_2d(np.asarray(sys.C, dtype=float)) * to_kN
            D = np.atleast_2d(np.asarray(sys.D, dtype=float))
        except (AttributeError, TypeError, ValueError):
            raise ParameterError(f"from_statespace: {type(sys).__name__} is not a state-space "
                                 "system (scipy.signal.StateSpace or control.StateSpace; "
                                 "convert a transfer function with .to_ss() or control.ss)"
                                 ) from None
        y_offset = float(y_offset) * to_kN
        shape = (A.shape, B.shape, C.shape, D.shape)
        if shape != ((2, 2), (2, 1), (1, 2), (1, 1)):
            raise ParameterError(
                f"from_statespace: a system with A {A.shape}, B {B.shape}, C {C.shape}, D "
                f"{D.shape}: accepted second order, one input (the voltage) and one output "
                "(the force), as eq. (8) is")
        if D[0, 0] != 0.0:
            raise ParameterError(f"from_statespace: D = {float(D[0, 0])!r}: accepted 0 (a stack's "
                                 "force does not jump with its voltage)")
        if not all(np.all(np.isfinite(M)) for M in (A, B, C)):
            raise ParameterError("from_statespace: the matrices must be finite")
        sys_dt: Any = getattr(sys, "dt", None)
        if sys_dt is True:
            raise ParameterError("from_statespace: a discrete system needs a numeric sample "
                                 "time (dt = True says only that it is discrete)")
        discrete = sys_dt not in (None, 0, 0.0)
        if discrete:
            if dt is not None and abs(dt - float(sys_dt)) > 1e-12 * float(sys_dt):
                raise ParameterError(f"from_statespace: dt = {dt!r} differs from the system's "
                                     f"sample time {sys_dt!r}")
            dt = float(sys_dt)
            M = np.zeros((3, 3))
            M[:2, :2], M[:2, 2], M[2, 2] = A, B[:, 0], 1.0
            if np.any((np.abs(np.linalg.eigvals(A).imag) < 1e-12)
                      & (np.linalg.eigvals(A).real <= 0.0)):
                raise ParameterError("from_statespace: A has an eigenvalue on the negative "
                                     "real axis or at 0: no continuous model has this zero-"
                                     "order hold")
            L = scipy.linalg.logm(M) / dt
            Ac, Bc = np.real(L[:2, :2]), np.real(L[:2, 2])
            return cls(Ac=Ac, Bc=Bc, A=A.copy(), B=B[:, 0].copy(), C=C[0].copy(),
                       y_offset=float(y_offset), dt=dt)
        if dt is None or not dt > 0:
            raise ParameterError(f"from_statespace: a continuous system needs dt > 0 [s] to "
                                 f"discretise it, got {dt!r}")
        Ad, Bd = discretize(A, B[:, 0], dt)
        return cls(Ac=A.copy(), Bc=B[:, 0].copy(), A=Ad, B=Bd, C=C[0].copy(),
                   y_offset=float(y_offset), dt=float(dt))

    def summary(self) -> dict[str, Any]:
        """The model as plain numbers, units in the keys (the JSON ``model`` block)."""
        return {"A": self.A.tolist(), "B": self.B.tolist(), "C": self.C.tolist(),
                "output_offset_kN": self.y_offset, "sample_time_s": self.dt,
                "Ac": self.Ac.tolist(), "Bc": self.Bc.tolist()}


def continuous_matrices(wn: float, zeta: float, beta: float) -> tuple[Array, Array]:
    """A_c and B_c of eq. (8).

    Parameters
    ----------
    wn
        natural frequency [rad/s]
    zeta
        damping ratio [-]
    beta
        input gain [m/(V s^2)]

    Returns
    -------
    Ac : (2, 2) ``[[0, 1], [-wn^2, -2 zeta wn]]``
    Bc : (2,) ``[0, beta]``
    """
    Ac = np.array([[0.0, 1.0], [-wn**2, -2.0 * zeta * wn]])
    Bc = np.array([0.0, beta])
    return Ac, Bc


# Pade coefficients b_0..b_m of the [m/m] approximant and the 1-norm bound theta_m below
# which it is accurate to double precision (Higham 2005, Table 2.3 and eq. 2.3).
_PADE = {
    3: (1.495585217958292e-2, (120.0, 60.0, 12.0, 1.0)),
    5: (2.539398330063230e-1, (30240.0, 15120.0, 3360.0, 420.0, 30.0, 1.0)),
    7: (9.504178996162932e-1, (17297280.0, 8648640.0, 1995840.0, 277200.0, 25200.0,
                               1512.0, 56.0, 1.0)),
    9: (2.097847961257068e0, (17643225600.0, 8821612800.0, 2075673600.0, 302702400.0,
                              30270240.0, 2162160.0, 110880.0, 3960.0, 90.0, 1.0)),
}
_PADE13 = (5.371920351148152e0,
           (64764752532480000.0, 32382376266240000.0, 7771770303897600.0,
            1187353796428800.0, 129060195264000.0, 10559470521600.0, 670442572800.0,
            33522128640.0, 1323241920.0, 40840800.0, 960960.0, 16380.0, 182.0, 1.0))


def expm(M: Array) -> Array:
    """The matrix exponential of a small matrix, or a stack of them (..., n, n).

    Scaling and squaring with a Pade approximant of degree 3-13 (Higham, "The scaling and
    squaring method for the matrix exponential revisited", SIAM J. Matrix Anal. Appl. 26,
    2005), in numpy alone: :func:`scipy.linalg.expm` computes the same to rounding
    (tested) but calls scipy's OpenBLAS, whose worker threads then spin for about half a
    second and double the CPU time of a short run after a design (``docs/speed.md``).
    Each matrix of a stack is balanced, scaled and approximated as it would be alone, so
    its exponential does not depend on its companions.
    """
    M = np.asarray(M, dtype=float)
    if not np.all(np.isfinite(M)):
        raise ValueError("expm: the matrix has a non-finite entry")
    d = _balance(M)
    return np.asarray(_expm_balanced(M * d[..., None, :] / d[..., :, None])
                      * d[..., :, None] / d[..., None, :])


def _balance(M: Array) -> Array:
    """Diagonal scales ``d`` (powers of 2, exact) with the rows and columns of
    ``D^-1 M D`` about equal in 1-norm (Parlett and Reinsch's balancing, LAPACK's
    ``gebal``): ``exp(M) = D exp(D^-1 M D) D^-1``, and the balanced matrix has a far
    smaller norm when the states' scales differ (eq. 8's ``x`` [m] beside ``x'`` [m/s]).
    A stack is balanced matrix by matrix (:func:`_balance_one`), so each gets the scales
    it gets alone."""
    if M.ndim == 2:
        return _balance_one(np.abs(M).tolist())
    n = M.shape[-1]
    stack = np.abs(M).reshape(-1, n, n)
    return np.array([_balance_one(a) for a in stack.tolist()]).reshape(M.shape[:-1])


def _balance_one(a: list[list[float]]) -> Array:
    """:func:`_balance` of one small matrix given as ``|M|`` in plain floats (cheaper than
    array calls at this size), one index at a time (Gauss-Seidel), as gebal does."""
    n = len(a)
    scale = [1.0] * n
    for _ in range(20):
        moved = False
        for i in range(n):
            col = sum(a[k][i] * scale[i] / scale[k] for k in range(n) if k != i)
            row = sum(a[i][k] * scale[k] / scale[i] for k in range(n) if k != i)
            if col > 0.0 and row > 0.0:
                f = 2.0 ** round(0.5 * math.log2(row / col))
                if f != 1.0:
                    scale[i] *= f
                    moved = True
        if not moved:
            break
    return np.array(scale)


def _pade_choice(norm: float) -> tuple[int, int]:
    """The Pade degree and the number of squarings for a balanced matrix's 1-norm."""
    for m, (theta, _) in _PADE.items():
        if norm <= theta:
            return m, 0
    return 13, max(0, int(math.ceil(math.log2(norm / _PADE13[0]))))


def _pade(A: Array, m: int, s: int) -> Array:
    """``exp(A)`` of a stack (S, n, n) by the [m/m] approximant of ``A / 2^s``, squared s
    times (Higham 2005, Algorithm 2.3)."""
    n = A.shape[-1]
    eye = np.eye(n)
    if m < 13:
        b = _PADE[m][1]
        A2 = A @ A
        powers = [np.broadcast_to(eye, A.shape), A2]
        for _ in range(2, m // 2 + 1):
            powers.append(powers[-1] @ A2)
        U = A @ sum(b[2 * i + 1] * P for i, P in enumerate(powers))
        V = sum(b[2 * i] * P for i, P in enumerate(powers))
        return np.asarray(np.linalg.solve(V - U, V + U))
    b = _PADE13[1]
    A = A / 2.0**s
    A2 = A @ A
    A4 = A2 @ A2
    A6 = A4 @ A2
    U = A @ (A6 @ (b[13] * A6 + b[11] * A4 + b[9] * A2)
             + b[7] * A6 + b[5] * A4 + b[3] * A2 + b[1] * eye)
    V = A6 @ (b[12] * A6 + b[10] * A4 + b[8] * A2) + b[6] * A6 + b[4] * A4 + b[2] * A2 \
        + b[0] * eye
    E = np.linalg.solve(V - U, V + U)
    for _ in range(s):
        E = E @ E
    return np.asarray(E)


def _expm_balanced(M: Array) -> Array:
    """:func:`expm` of a balanced matrix or stack (Higham 2005). Each matrix gets its own
    degree and squarings, so a matrix's exponential does not depend on the stack it is in
    (a sweep chunked two ways gives the same rows)."""
    stack = M.reshape(-1, *M.shape[-2:])
    if stack.shape[0] == 0:
        return M.copy()
    norms = np.max(np.sum(np.abs(stack), axis=-2), axis=-1).tolist()
    choices = [_pade_choice(v) for v in norms]
    out = np.empty_like(stack)
    for key in sorted(set(choices)):
        idx = [k for k, c in enumerate(choices) if c == key]
        out[idx] = _pade(stack[idx], *key)
    return out.reshape(M.shape)


def discretize(Ac: Array, Bc: Array, dt: float) -> tuple[Array, Array]:
    """Zero-order-hold discretisation of eq. (8), giving A and B of eq. (9).

    ``A = exp(Ac T)``, ``B = int_0^T exp(Ac tau) Bc dtau``, both read off one
    matrix exponential, ``expm([[Ac, Bc], [0, 0]] T) = [[A, B], [0, 1]]`` -- the
    computation :func:`scipy.signal.cont2discrete` makes for ``method="zoh"``,
    without importing :mod:`scipy.signal` (0.6 s at import), with :func:`expm`.

    Returns
    -------
    A : (n, n), B : (n,)
    """
    n = Ac.shape[0]
    M = np.zeros((n + 1, n + 1))
    M[:n, :n] = Ac
    M[:n, n] = Bc
    E = expm(M * dt)
    return E[:n, :n].copy(), E[:n, n].copy()


def augment(A: Array, B: Array, C: Array) -> tuple[Array, Array, Array, Array]:
    """The Delta-u model of eq. (11)-(14) with ``Z_k = [X_k; U_{k-1}]``.

    Returns
    -------
    Ahat : (n+1, n+1) ``[[A, B], [0, 1]]``
    Bhat : (n+1,) ``[B; 1]``
    Chat : (n+1,) ``[C, 0]``
    Dhat : (n+1, n) ``[I; 0]``
    """
    n = A.shape[0]
    Ahat = np.zeros((n + 1, n + 1))
    Ahat[:n, :n] = A
    Ahat[:n, n] = B
    Ahat[n, n] = 1.0
    Bhat = np.append(B, 1.0)
    Chat = np.append(C, 0.0)
    Dhat = np.vstack([np.eye(n), np.zeros((1, n))])
    return Ahat, Bhat, Chat, Dhat


def prediction_matrices(
    Ahat: Array, Bhat: Array, Chat: Array, Dhat: Array, horizon: int
) -> tuple[Array, Array, Array]:
    """P, H and L of eq. (18): ``Y = P Z_k + H dU + L d``.

    Row ``i`` (0-based) predicts ``Y_{k+i+1}``: ``P[i] = Chat Ahat^(i+1)``,
    ``H[i, j] = Chat Ahat^(i-j) Bhat`` and block ``L[i, j] = Chat Ahat^(i-j) Dhat``
    for ``j <= i``, zero above the diagonal; H and L are block Toeplitz.

    Returns
    -------
    P : (horizon, n+1)
    H : (horizon, horizon)
    L : (horizon, horizon * n), ``d`` stacked as ``(d_k, ..., d_{k+N-1})``
    """
    m = Ahat.shape[0]
    n = Dhat.shape[1]
    # Markov parameters Chat Ahat^i for i = 0..N.
    powers = np.empty((horizon + 1, m))
    row = Chat.copy()
    for i in range(horizon + 1):
        powers[i] = row
        row = row @ Ahat
    P = powers[1:].copy()
    h = powers[:horizon] @ Bhat  # (N,): Chat Ahat^i Bhat
    ld = powers[:horizon] @ Dhat  # (N, n): Chat Ahat^i Dhat
    H = np.zeros((horizon, horizon))
    L = np.zeros((horizon, horizon * n))
    for i in range(horizon):
        for j in range(i + 1):
            H[i, j] = h[i - j]
            L[i, j * n:(j + 1) * n] = ld[i - j]
    return P, H, L
