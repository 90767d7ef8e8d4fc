"""The linear force-phase model and the paper's prediction matrices.

State of eq. (8): ``x = [x, x']``, the stack displacement [m] and its rate
[m/s] (``docs/model.md`` explains why the state is a displacement although
the paper calls it force). Output: the clamping force in kN,
``y = C x + y_offset`` with ``C = [K_F / 1000, 0]`` and ``y_offset`` the
preload in kN, so the cost of eq. (19) is in kN and V as in the paper.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .params import RigParams

Array = NDArray[np.floating[Any]]


@dataclass(frozen=True, kw_only=True)
class ForceModel:
    """Discrete force-phase model of eq. (9)-(10) with its output map.

    Attributes
    ----------
    Ac : (2, 2) continuous system matrix of eq. (8) [1/s, 1/s^2]
    Bc : (2,) continuous input vector of eq. (8) [m/(V s^2)]
    A : (2, 2) discrete system matrix, eq. (9)
    B : (2,) discrete input vector, eq. (9) [m/V]
    C : (2,) output map, eq. (10) [kN/m, kN s/m]
    y_offset : output offset, the preload [kN]
    dt : sample time T [s]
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
        """The nominal model of a rig (Table 1 values), discretised at ``dt``."""
        dt = rig.controller.dt if dt is None else dt
        Ac, Bc = continuous_matrices(rig.piezo.wn, rig.piezo.zeta, rig.piezo.beta)
        A, B = discretize(Ac, Bc, dt)
        C = np.array([rig.force_per_displacement / 1e3, 0.0])
        return cls(Ac=Ac, Bc=Bc, A=A, B=B, C=C, y_offset=rig.load.preload / 1e3, dt=dt)


    def summary(self) -> dict[str, Any]:
        """The model as plain numbers, units in the keys (the JSON ``model`` block)."""
        return {"A": self.A.tolist(), "B": self.B.tolist(), "C": self.C.tolist(),
                "output_offset_kN": self.y_offset, "sample_time_s": self.dt,
                "Ac": self.Ac.tolist(), "Bc": self.Bc.tolist()}


def continuous_matrices(wn: float, zeta: float, beta: float) -> tuple[Array, Array]:
    """A_c and B_c of eq. (8).

    Parameters
    ----------
    wn : natural frequency [rad/s]
    zeta : damping ratio [-]
    beta : input gain [m/(V s^2)]

    Returns
    -------
    Ac : (2, 2) ``[[0, 1], [-wn^2, -2 zeta wn]]``
    Bc : (2,) ``[0, beta]``
    """
    Ac = np.array([[0.0, 1.0], [-wn**2, -2.0 * zeta * wn]])
    Bc = np.array([0.0, beta])
    return Ac, Bc


def discretize(Ac: Array, Bc: Array, dt: float) -> tuple[Array, Array]:
    """Zero-order-hold discretisation of eq. (8), giving A and B of eq. (9).

    ``A = exp(Ac T)``, ``B = int_0^T exp(Ac tau) Bc dtau``, both read off one
    matrix exponential, ``expm([[Ac, Bc], [0, 0]] T) = [[A, B], [0, 1]]`` -- the
    computation :func:`scipy.signal.cont2discrete` makes for ``method="zoh"``,
    without importing :mod:`scipy.signal` (0.6 s at import).

    Returns
    -------
    A : (n, n), B : (n,)
    """
    import scipy.linalg  # imported here: it costs 0.1-0.2 s at `import twostage`

    n = Ac.shape[0]
    M = np.zeros((n + 1, n + 1))
    M[:n, :n] = Ac
    M[:n, n] = Bc
    E = scipy.linalg.expm(M * dt)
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
