"""Force-phase plants: the hysteretic rig and the exact linear model.

Both expose ``reset()``, ``advance(u)`` (one control sample with the voltage
command ``u`` held), ``state`` (x [m], x' [m/s]), ``force`` [N] and
``voltage`` (the voltage the stack sees now) [V].
"""

from __future__ import annotations

import numpy as np

from ..hysteresis import BoucWen, Hysteresis, make_creep, make_hysteresis
from ..linear import Array, ForceModel, continuous_matrices, expm
from ..params import RigParams
from .amplifier import Amplifier
from .sample_map import SampleMap
from .stroke import ContactLoad


def foh_substep(Ac: Array, Bc: Array, h: float) -> tuple[Array, Array, Array]:
    """Exact map of one substep ``h`` for an input linear between its two ends:
    ``x(h) = phi_h x(0) + g0 u_0 + g1 u_1`` (first-order hold).

    Returns
    -------
    phi_h : (n, n) ``exp(Ac h)``
    g0, g1 : (n,) the weights of the substep's first and last input
    """
    n = Ac.shape[0]
    # Augmented system [x; u; u'] with u' constant over a substep.
    M = np.zeros((n + 2, n + 2))
    M[:n, :n] = Ac
    M[:n, n] = Bc
    M[n, n + 1] = 1.0
    E = expm(M * h)
    g_u, g_du = E[:n, n], E[:n, n + 1] / h  # x(h) = phi x + g_u u0 + g_du (u1 - u0)
    return E[:n, :n], g_u - g_du, g_du


def foh_kernel(Ac: Array, Bc: Array, dt: float, substeps: int) -> tuple[Array, Array]:
    """Exact one-sample map for an input linear between ``substeps + 1`` points.

    ``x(dt) = Phi x(0) + K @ u_points`` with ``u`` interpolated linearly between
    the points ``u(j dt / substeps)``, j = 0..substeps (first-order hold).

    Returns
    -------
    Phi : (n, n) ``exp(Ac dt)``
    K : (n, substeps + 1)
    """
    n = Ac.shape[0]
    phi_h, g0, g1 = foh_substep(Ac, Bc, dt / substeps)
    K = np.zeros((n, substeps + 1))
    power = np.eye(n)
    # Substep j contributes phi^(M-1-j) (g0 u_j + g1 u_(j+1)).
    for j in range(substeps - 1, -1, -1):
        K[:, j] += power @ g0
        K[:, j + 1] += power @ g1
        power = power @ phi_h
    return power, K


def foh_kernels(Ac: Array, Bc: Array, dt: float, substeps: int) -> tuple[Array, Array]:
    """:func:`foh_kernel` of many systems at once: ``Ac`` (S, n, n), ``Bc`` (S, n);
    returns Phi (S, n, n) and K (S, n, substeps + 1) (one batched matrix exponential)."""
    S, n = Ac.shape[0], Ac.shape[1]
    h = dt / substeps
    M = np.zeros((S, n + 2, n + 2))
    M[:, :n, :n] = Ac
    M[:, :n, n] = Bc
    M[:, n, n + 1] = 1.0
    E = expm(M * h)
    phi_h = E[:, :n, :n]
    g_u, g_du = E[:, :n, n], E[:, :n, n + 1] / h
    g0, g1 = g_u - g_du, g_du
    K = np.zeros((S, n, substeps + 1))
    power = np.broadcast_to(np.eye(n), (S, n, n)).copy()
    for j in range(substeps - 1, -1, -1):
        K[:, :, j] += np.einsum("sij,sj->si", power, g0)
        K[:, :, j + 1] += np.einsum("sij,sj->si", power, g1)
        power = power @ phi_h
    return power, K


class HystereticPlant:
    """The simulated rig: amplifier -> input-side hysteresis -> creep -> eq. (8).

    ``x'' = -wn^2 x - 2 zeta wn x' + beta u_eff(t)``, ``u_eff = C[H[v]](t)``, ``v`` the
    amplifier output, ``H`` the hysteresis operator, ``C`` the creep operator (the
    identity without creep); force ``F = preload + K_F x`` (``load.force_law =
    "linear"``), or the stiffening contact law in series with the stack from the nut
    position that gave the preload (``"contact"``). Between control samples the
    amplifier path, the hysteresis and the creep are evaluated at ``substeps + 1``
    points and the linear dynamics integrated exactly for an input linear between
    them (second-order accurate). A command delayed into the sample (``advance``'s
    ``before``/``fraction``) switches at the substep point nearest ``fraction * dt``.

    Parameters
    ----------
    rig
        the rig's parameters (its true values)
    hysteresis
        an operator to use instead of the one the rig names
    closed_form
        evaluate a sample in closed form where it can (:mod:`.sample_map`: the default
        rig's Bouc-Wen without creep; the same numbers to rounding, a tenth of the cost);
        False: the general array path of every sample (the benchmarks' 0.11.0 baseline)
    """

    def __init__(self, rig: RigParams, hysteresis: Hysteresis | None = None, *,
                 closed_form: bool = True) -> None:
        p = rig.piezo
        self.rig = rig
        self.dt = rig.controller.dt
        self.substeps = rig.simulation.substeps
        self.hysteresis = make_hysteresis(rig) if hysteresis is None else hysteresis
        self.creep = make_creep(rig)
        slew = rig.slew_rate if rig.amplifier.enabled else np.inf
        # the amplifier's lower rail: u_min, or the hot stack's depoling limit above it
        self.amplifier = Amplifier(slew_rate=slew, u_min=max(p.u_min, p.depoling_voltage),
                                   u_max=p.u_max)
        Ac, Bc = continuous_matrices(p.wn, p.zeta, p.beta)
        self._phi, self._K = foh_kernel(Ac, Bc, self.dt, self.substeps)
        self._phi_rows = self._phi.tolist()
        self._times = np.linspace(0.0, self.dt, self.substeps + 1)
        self._kf = rig.force_per_displacement
        self._preload = rig.load.preload
        self._contact: ContactLoad | None = None
        if rig.load.force_law == "contact":
            self._contact = ContactLoad.from_rig(rig)
            self._e0 = self._contact.approach_for_force(self._preload)
            self._x_to_free = rig.free_extension_per_state
        self._split: dict[int, tuple[Array, Array]] = {}
        # The default rig's sample in closed form (:mod:`.sample_map`): the same numbers to
        # rounding, a tenth of the cost
        self._map: SampleMap | None = None
        if closed_form and type(self.hysteresis) is BoucWen and self.creep is None:
            sample_map = SampleMap(self.amplifier, self.hysteresis, self._K, self._times)
            self._map = sample_map if sample_map.usable else None
        self.reset()

    def reset(self) -> None:
        """At rest: x = 0, 0 V, hysteresis in its initial state, no creep history."""
        self.state = (0.0, 0.0)
        self.amplifier.reset(0.0)
        self.hysteresis.reset()
        if self.creep is not None:
            self.creep.reset()

    @property
    def x(self) -> Array:
        """The state as an array, (2,) [m, m/s]."""
        return np.array(self.state)

    @property
    def force(self) -> float:
        """Clamping force [N]."""
        if self._contact is None:
            return self._preload + self._kf * self.state[0]
        return self._contact.pad_force(self._e0 + self.state[0] * self._x_to_free)

    @property
    def voltage(self) -> float:
        """Voltage on the stack [V]."""
        return self.amplifier.v

    def advance(self, u: float, before: float | None = None, fraction: float = 0.0) -> None:
        """Hold the command ``u`` [V] for one sample; with ``before``, hold ``before`` for
        the first ``fraction`` of the sample (a delayed command, :mod:`twostage.sim.timing`)."""
        kernel = None
        if before is None:
            if self._map is not None:
                kernel = self._map.advance(u)
            j = 0
        else:
            j = int(round(fraction * self.substeps))
        if kernel is not None:
            k0, k1 = kernel
        else:
            if j == 0:
                v = self.amplifier.path(u, self._times)
                u_eff = self.hysteresis.path_monotone(v)
            else:
                first, second = self._split_times(j)
                va = self.amplifier.path(before, first)  # type: ignore[arg-type]
                vb = self.amplifier.path(u, second)
                u_eff = np.concatenate([self.hysteresis.path_monotone(va),
                                        self.hysteresis.path_monotone(vb)[1:]])
            if self.creep is not None:
                u_eff = self.creep.path(u_eff)
            k0, k1 = (self._K @ u_eff).tolist()
        (p00, p01), (p10, p11) = self._phi_rows
        x0, x1 = self.state
        self.state = (p00 * x0 + p01 * x1 + k0, p10 * x0 + p11 * x1 + k1)

    def _split_times(self, j: int) -> tuple[Array, Array]:
        """The substep times of the two pieces of a sample split at point ``j`` (cached)."""
        if j not in self._split:
            self._split[j] = (self._times[:j + 1].copy(),
                              self._times[:self.substeps - j + 1].copy())
        return self._split[j]


class LinearPlant:
    """Exactly the ZOH discretisation of eq. (8): ``x+ = A x + B (u + u_dist)``.

    No amplifier limit, no hysteresis, no noise: the controller's own model,
    so the closed loop is what the design predicts to rounding.

    Parameters
    ----------
    rig
        the rig's parameters
    input_disturbance
        a constant voltage added to the input [V] (a test of eq. 23)
    """

    def __init__(self, rig: RigParams, input_disturbance: float = 0.0) -> None:
        model = ForceModel.from_rig(rig)
        self.A, self.B = model.A, model.B
        self._Ac, self._Bc = continuous_matrices(rig.piezo.wn, rig.piezo.zeta, rig.piezo.beta)
        self._dt = rig.controller.dt
        self._split: dict[float, tuple[Array, Array]] = {}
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

    def advance(self, u: float, before: float | None = None, fraction: float = 0.0) -> None:
        """Apply ``u`` [V] (clipped to the rails) for one sample; with ``before``, apply
        ``before`` for the first ``fraction`` of it (exact: two zero-order holds)."""
        if before is None or fraction == 0.0:
            self.voltage = min(max(float(u), self.u_min), self.u_max)
            self.x = self.A @ self.x + self.B * (self.voltage + self.input_disturbance)
            return
        b_first, b_second = self._split_inputs(fraction)
        first = min(max(float(before), self.u_min), self.u_max)
        self.voltage = min(max(float(u), self.u_min), self.u_max)
        self.x = (self.A @ self.x + b_first * (first + self.input_disturbance)
                  + b_second * (self.voltage + self.input_disturbance))

    def _split_inputs(self, fraction: float) -> tuple[Array, Array]:
        """(B_first, B_second): the input maps of the two holds, ``B_first + B_second = B``."""
        if fraction not in self._split:
            def zoh(h: float) -> tuple[Array, Array]:
                M = np.zeros((3, 3))
                M[:2, :2], M[:2, 2] = self._Ac, self._Bc
                E = expm(M * h)
                return E[:2, :2], E[:2, 2]

            phi_b, gam_b = zoh((1.0 - fraction) * self._dt)
            _, gam_a = zoh(fraction * self._dt)
            self._split[fraction] = (phi_b @ gam_a, gam_b)
        return self._split[fraction]
