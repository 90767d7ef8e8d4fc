"""Force-phase plants: the hysteretic rig and the exact linear model.

Both expose ``reset()``, ``advance(u)`` (one control sample with the voltage
command ``u`` held), ``state`` (x [m], x' [m/s]), ``force`` [N] and
``voltage`` (the voltage the stack sees now) [V].
"""

from __future__ import annotations

import numpy as np

from ..hysteresis import Hysteresis, make_hysteresis
from ..linear import Array, ForceModel, continuous_matrices
from ..params import RigParams
from .amplifier import Amplifier


def foh_kernel(Ac: Array, Bc: Array, dt: float, substeps: int) -> tuple[Array, Array]:
    """Exact one-sample map for an input linear between ``substeps + 1`` points.

    ``x(dt) = Phi x(0) + K @ u_points`` with ``u`` interpolated linearly between
    the points ``u(j dt / substeps)``, j = 0..substeps (first-order hold).

    Returns
    -------
    Phi : (n, n) ``exp(Ac dt)``
    K : (n, substeps + 1)
    """
    import scipy.linalg  # imported here: it costs 0.1-0.2 s at `import twostage`

    n = Ac.shape[0]
    h = dt / substeps
    # Augmented system [x; u; u'] with u' constant over a substep.
    M = np.zeros((n + 2, n + 2))
    M[:n, :n] = Ac
    M[:n, n] = Bc
    M[n, n + 1] = 1.0
    E = scipy.linalg.expm(M * h)
    phi_h = E[:n, :n]
    g_u, g_du = E[:n, n], E[:n, n + 1] / h  # x(h) = phi x + g_u u0 + g_du (u1 - u0)
    g0, g1 = g_u - g_du, g_du
    K = np.zeros((n, substeps + 1))
    power = np.eye(n)
    # Substep j contributes phi^(M-1-j) (g0 u_j + g1 u_(j+1)).
    for j in range(substeps - 1, -1, -1):
        K[:, j] += power @ g0
        K[:, j + 1] += power @ g1
        power = power @ phi_h
    return power, K


class HystereticPlant:
    """The simulated rig: amplifier -> input-side hysteresis -> eq. (8).

    ``x'' = -wn^2 x - 2 zeta wn x' + beta u_eff(t)``, ``u_eff = H[v](t)``, ``v`` the
    amplifier output; force ``F = preload + K_F x``. Between control samples
    the amplifier path and the (rate-independent, exact) hysteresis are
    evaluated at ``substeps + 1`` points and the linear dynamics integrated
    exactly for an input linear between them (second-order accurate).

    Parameters
    ----------
    rig : the rig's parameters (its true values)
    hysteresis : an operator to use instead of the one the rig names
    """

    def __init__(self, rig: RigParams, hysteresis: Hysteresis | None = None) -> None:
        p = rig.piezo
        self.rig = rig
        self.dt = rig.controller.dt
        self.substeps = rig.simulation.substeps
        self.hysteresis = make_hysteresis(rig) if hysteresis is None else hysteresis
        slew = rig.slew_rate if rig.amplifier.enabled else np.inf
        self.amplifier = Amplifier(slew_rate=slew, u_min=p.u_min, u_max=p.u_max)
        Ac, Bc = continuous_matrices(p.wn, p.zeta, p.beta)
        self._phi, self._K = foh_kernel(Ac, Bc, self.dt, self.substeps)
        self._phi_rows = self._phi.tolist()
        self._times = np.linspace(0.0, self.dt, self.substeps + 1)
        self._kf = rig.force_per_displacement
        self._preload = rig.load.preload
        self.reset()

    def reset(self) -> None:
        """At rest: x = 0, 0 V, hysteresis in its initial state."""
        self.state = (0.0, 0.0)
        self.amplifier.reset(0.0)
        self.hysteresis.reset()

    @property
    def x(self) -> Array:
        """The state as an array, (2,) [m, m/s]."""
        return np.array(self.state)

    @property
    def force(self) -> float:
        """Clamping force [N]."""
        return self._preload + self._kf * self.state[0]

    @property
    def voltage(self) -> float:
        """Voltage on the stack [V]."""
        return self.amplifier.v

    def advance(self, u: float) -> None:
        """Hold the command ``u`` [V] for one sample."""
        v = self.amplifier.path(u, self._times)
        u_eff = self.hysteresis.path(v)
        k0, k1 = (self._K @ u_eff).tolist()
        (p00, p01), (p10, p11) = self._phi_rows
        x0, x1 = self.state
        self.state = (p00 * x0 + p01 * x1 + k0, p10 * x0 + p11 * x1 + k1)


class LinearPlant:
    """Exactly the ZOH discretisation of eq. (8): ``x+ = A x + B (u + u_dist)``.

    No amplifier limit, no hysteresis, no noise: the controller's own model,
    so the closed loop is what the design predicts to rounding.

    Parameters
    ----------
    rig : the rig's parameters
    input_disturbance : a constant voltage added to the input [V] (a test of eq. 23)
    """

    def __init__(self, rig: RigParams, input_disturbance: float = 0.0) -> None:
        model = ForceModel.from_rig(rig)
        self.A, self.B = model.A, model.B
        self.u_min, self.u_max = rig.piezo.u_min, rig.piezo.u_max
        self.input_disturbance = float(input_disturbance)
        self._kf = rig.force_per_displacement
        self._preload = rig.load.preload
        self.reset()

    def reset(self) -> None:
        """At rest: x = 0, 0 V."""
        self.x = np.zeros(2)
        self.voltage = 0.0

    @property
    def state(self) -> tuple[float, float]:
        """(x [m], x' [m/s])."""
        return float(self.x[0]), float(self.x[1])

    @property
    def force(self) -> float:
        """Clamping force [N]."""
        return self._preload + self._kf * float(self.x[0])

    def advance(self, u: float) -> None:
        """Apply ``u`` [V] (clipped to the rails) for one sample."""
        self.voltage = min(max(float(u), self.u_min), self.u_max)
        self.x = self.A @ self.x + self.B * (self.voltage + self.input_disturbance)
