"""The batch engine: many force-phase scenarios advanced together, vectorised with numpy.

:func:`simulate_batch` runs S scenarios of the paper's MPC on the hysteretic rig at once:
each scenario has its own true rig (wn, zeta, beta, hysteresis, amplifier, preload, force
map, noise level and seed) and its own controller design; per sample, every step of
:func:`twostage.simulate` -- measure, estimate the state, the MPC's move (eq. 21-23, the
same arithmetic as :class:`~twostage.control.MPC`), saturate, the slew-limited amplifier
path, the Bouc-Wen or Prandtl-Ishlinskii operator (exact, as in :mod:`twostage.hysteresis`),
the first-order-hold update of eq. (8) -- is one numpy operation over all scenarios. The
true rig's I/O delay (``timing.io_delay``) and load-cell chain (bandwidth, ADC, drift) are
vectorised too, and so is creep (the relaxation chain of
:mod:`twostage.hysteresis.creep`, as matrix products over a sample); the Preisach operator,
rate-dependent Prandtl-Ishlinskii and the ``contact`` force law are not (a clear error
names them: run those with :func:`twostage.simulate`). The result agrees with the single
runs to rounding (tested). With numba the loop over samples runs compiled instead
(:mod:`twostage.sim.kernel`), the same arithmetic per scenario.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..control.law import ControlLaw
from ..control.mpc import KN_PER_N
from ..errors import ScenarioError, shown
from ..hysteresis import BoucWen, NoHysteresis, PrandtlIshlinskii, make_hysteresis
from ..linear import Array, continuous_matrices
from ..params import RigParams
from ..plant.piezo import foh_kernels
from .references import Reference


@dataclass(frozen=True, kw_only=True)
class BatchResult:
    """Time series of S scenarios: ``force``, ``reference``, ``voltage`` are (S, n)."""

    t: Array
    force: Array
    reference: Array
    voltage: Array


def _slew(v: Array, target: Array, reach: Array) -> Array:
    """The amplifier's paths (rows: scenarios) from ``v`` towards ``target``, moving at most
    ``reach`` at each point (:meth:`twostage.plant.Amplifier.path`, vectorised)."""
    delta = (target - v)[:, None]
    # v + min(reach, delta) upwards, v - min(reach, -delta) downwards: one clip (reach >= 0)
    moved: Array = v[:, None] + np.minimum(np.maximum(delta, -reach), reach)
    return moved


def _bouc_wen_up(z0: Array, w: Array, alpha: Array, b: Array, g: Array) -> Array:
    """Vectorised :func:`twostage.hysteresis.bouc_wen.branch_up`: rows are scenarios."""
    def relax(z: Array, ww: Array, c: Array) -> Array:
        with np.errstate(divide="ignore", invalid="ignore"):
            z_inf = np.where(c > 0, alpha / np.where(c > 0, c, 1.0), 0.0)[:, None]
            exp = z_inf + (z[:, None] - z_inf) * np.exp(-c[:, None] * ww)
        return np.where((c > 0)[:, None], exp, z[:, None] + alpha[:, None] * ww)

    up = relax(z0, w, b + g)  # z0 >= 0
    c = b - g
    with np.errstate(divide="ignore", invalid="ignore"):
        z_inf = np.where(c > 0, alpha / np.where(c > 0, c, 1.0), 1.0)
        w_zero = np.where(c > 0, np.log(np.where(c > 0, (z_inf - z0) / z_inf, 1.0))
                          / np.where(c > 0, c, 1.0), -z0 / np.where(alpha > 0, alpha, 1.0))
    wz = w_zero[:, None]
    below = relax(z0, np.minimum(w, wz), c)
    above = relax(np.zeros_like(z0), np.maximum(w - wz, 0.0), b + g)
    neg = np.where(w <= wz, below, above)
    neg = np.where((alpha <= 0)[:, None], relax(z0, w, c), neg)
    return np.where((z0 >= 0)[:, None], up, neg)


@dataclass(frozen=True)
class _BoucWenRows:
    """Per-scenario constants of :func:`_bouc_wen_up` for a batch whose Bouc-Wen rows all
    have alpha > 0 and b + g > 0 (the usual case): the same arithmetic, the constants made
    once, and the descending branch computed only on the rows that need it."""

    alpha: Array
    c_up: Array      # b + g
    zi_up: Array     # alpha / (b + g)
    c_dn: Array      # b - g
    zi_dn: Array     # alpha / (b - g) where b > g (1 elsewhere)
    linear_dn: bool  # b <= g on every row: the descending branch is linear in w

    @classmethod
    def make(cls, alpha: Array, b: Array, g: Array) -> _BoucWenRows | None:
        """The constants, or None when some row is outside the fast path's case."""
        if not (np.all(alpha > 0) and np.all(b + g > 0)):
            return None
        c_up, c_dn = b + g, b - g
        return cls(alpha=alpha, c_up=c_up, zi_up=alpha / c_up, c_dn=c_dn,
                   zi_dn=np.where(c_dn > 0, alpha / np.where(c_dn > 0, c_dn, 1.0), 1.0),
                   linear_dn=bool(np.all(c_dn <= 0)))

    def up(self, z0: Array, w: Array, decay: Array | None = None) -> Array:
        """:func:`_bouc_wen_up` of ``z0`` along ``w`` (rows: scenarios); ``decay`` is
        ``exp(-(b + g) w)`` when the caller has it (one exponential per point serves both
        branches: the descending branch's ascent from zero uses it scaled by
        ``exp((b + g) w_zero)``)."""
        zi = self.zi_up[:, None]
        if decay is None:
            decay = np.exp(-self.c_up[:, None] * w)
        out: Array = zi + (z0[:, None] - zi) * decay
        neg = np.flatnonzero(z0 < 0)
        if neg.size:
            zn, wn, a = z0[neg], w[neg], self.alpha[neg]
            c, zd = self.c_dn[neg], self.zi_dn[neg]
            if self.linear_dn:
                wz = -zn / a
                below = zn[:, None] + a[:, None] * np.minimum(wn, wz[:, None])
            else:
                pos = c > 0
                with np.errstate(divide="ignore", invalid="ignore"):
                    wz = np.where(pos, np.log(np.where(pos, (zd - zn) / zd, 1.0))
                                  / np.where(pos, c, 1.0), -zn / a)
                    ww = np.minimum(wn, wz[:, None])
                    below = np.where(pos[:, None], zd[:, None] + (zn[:, None] - zd[:, None])
                                     * np.exp(-c[:, None] * ww), zn[:, None] + a[:, None] * ww)
            zu = self.zi_up[neg][:, None]
            cu = self.c_up[neg]
            # above the zero crossing: relax from 0 over w - w_zero, exp(-cu (w - wz))
            above = zu + (0.0 - zu) * (decay[neg] * np.exp(cu * wz)[:, None])
            out[neg] = np.where(wn <= wz[:, None], below, above)
        return out


def _decay(sign: Array, h: Array, c: Array, down: Array) -> Array:
    """``exp(-c sign (v - h))`` at the points of a path from ``down = exp(-c v)``."""
    return np.where(sign[:, None] > 0, down * np.exp(c * h)[:, None],
                    np.exp(-c * h)[:, None] / down)


def _creep_kernels(e: Array, a: Array, c: Array, M: int) -> tuple[Array, Array, Array]:
    """The creep recursion ``y_(q+1) = e y_q + a w_q + c (w_(q+1) - w_q)`` over the M + 1
    points of a sample as matrices: with ``w`` (S, M + 1) and the states ``y`` (S, D),
    ``sum_i y_i`` at every point is ``y @ hold + w @ out`` and the states at the last
    point are ``y * hold[:, -1] + w @ state`` (:mod:`twostage.hysteresis.creep`)."""
    D = len(e)
    hold = e[:, None] ** np.arange(M + 1)[None, :]            # e^q          (D, M + 1)
    out = np.zeros((M + 1, M + 1))
    state = np.zeros((M + 1, D))
    for q in range(1, M + 1):
        for m in range(q):
            p = e ** (q - 1 - m)
            out[m, q] += np.sum(p * (a - c))
            out[m + 1, q] += np.sum(p * c)
    for m in range(M):
        p = e ** (M - 1 - m)
        state[m] += p * (a - c)
        state[m + 1] += p * c
    return out, state, hold


#: Swept keys that can turn on what the batch engine does not vectorise.
NOT_VECTORISED_KEYS = ("hysteresis.prandtl_ishlinskii.rate_coefficient", "hysteresis.preisach.")


def not_vectorised(rig: RigParams) -> str | None:
    """The first key of ``rig`` whose value the batch engine does not vectorise, or None."""
    h = rig.hysteresis
    if h.model == "preisach":
        return "hysteresis.model"
    if h.model == "prandtl-ishlinskii" and h.prandtl_ishlinskii.rate_coefficient != 0.0:
        return "hysteresis.prandtl_ishlinskii.rate_coefficient"
    if rig.load.force_law != "linear":
        return "load.force_law"
    return None


def shown_value(rig: RigParams, key: str) -> str:
    """The value of a dotted parameter of ``rig``, for a message."""
    node: object = rig
    for part in key.split("."):
        node = getattr(node, part)
    return shown(node)


def simulate_batch(rigs: Sequence[RigParams], controllers: Sequence[RigParams],
                   references: Sequence[Reference], *, duration: float,
                   seeds: Sequence[int], compiled: bool | None = None) -> BatchResult:
    """Run S scenarios together (see :func:`_simulate_batch`), with one BLAS thread:
    the small matrices of the set-up run 5x faster without thread hand-offs."""
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:  # pragma: no cover - threadpoolctl comes with the sweep extra
        return _simulate_batch(rigs, controllers, references, duration=duration, seeds=seeds,
                               compiled=compiled)
    with threadpool_limits(limits=1, user_api="blas"):
        return _simulate_batch(rigs, controllers, references, duration=duration, seeds=seeds,
                               compiled=compiled)


def _simulate_batch(rigs: Sequence[RigParams], controllers: Sequence[RigParams],
                    references: Sequence[Reference], *, duration: float,
                    seeds: Sequence[int], compiled: bool | None = None) -> BatchResult:
    """Run S scenarios together.

    Parameters
    ----------
    rigs
        the true rig of each scenario (its plant and sensor)
    controllers
        the nominal rig each scenario's MPC is designed for (its model, lambda,
        horizon; the measurement's force-to-state conversion); one horizon for all
    references
        the reference of each scenario [N]
    duration
        simulated time [s], the same for all
    seeds
        the load-cell noise seed of each scenario
    compiled
        run the loop compiled (:mod:`twostage.sim.kernel`, needs numba) or with
        numpy; None: compiled when numba is installed and no row has Prandtl-Ishlinskii
        hysteresis
    """
    S = len(rigs)
    if not (len(controllers) == len(references) == len(seeds) == S) or S == 0:
        raise ScenarioError("simulate_batch: rigs, controllers, references and seeds must have "
                            "the same non-zero length")
    dt = controllers[0].controller.dt
    horizon = controllers[0].controller.horizon
    if any(c.controller.horizon != horizon or c.controller.dt != dt for c in controllers) or \
            any(r.controller.dt != dt or r.simulation.substeps != rigs[0].simulation.substeps
                for r in rigs):
        raise ScenarioError("simulate_batch: every scenario needs the same horizon, sample "
                            "time and substeps")
    if any(r.simulation.plant != "hysteretic" or r.sensor.state_estimate != "difference"
           for r in rigs):
        raise ScenarioError("simulate_batch: only the hysteretic plant with the 'difference' "
                            "state estimate is vectorised")
    for r in rigs:
        bad = not_vectorised(r)
        if bad is not None:
            raise ScenarioError(f"simulate_batch: {bad} = {shown_value(r, bad)} is not "
                                "vectorised; simulate such rigs one by one "
                                "(twostage.simulate)")
    n = int(round(duration / dt))
    M = rigs[0].simulation.substeps
    times = np.linspace(0.0, dt, M + 1)
    # --- the controllers' laws: the coefficients MPC's step reads ---------------------
    G = np.empty((S, horizon))
    K = np.empty((S, 9))  # offset, k_z (3), k_x (2), k_u, k_prev (2)
    u_lim = np.empty((S, 2))
    kf_nom = np.empty(S)
    pre_nom = np.empty(S)
    laws: dict[int, ControlLaw] = {}
    for s, c in enumerate(controllers):
        if id(c) not in laws:  # scenarios usually share the nominal controller (one object)
            laws[id(c)] = ControlLaw.from_rig(c)
        law = laws[id(c)]
        G[s] = law.gain * KN_PER_N  # the reference is in newtons
        K[s] = (law.offset, *law.k_z, *law.k_x, law.k_u, *law.k_prev)
        u_lim[s] = (law.u_min, law.u_max)
        kf_nom[s] = c.force_per_displacement
        pre_nom[s] = c.load.preload
    # --- the plants ----------------------------------------------------------------------
    Phi = np.empty((S, 2, 2))
    Kf = np.empty((S, 2, M + 1))
    slew = np.empty(S)
    rails = np.empty((S, 2))
    kf_true = np.empty(S)
    pre_true = np.empty(S)
    kinds: list[type] = []
    hyst = np.zeros((S, 4))  # Bouc-Wen: alpha, b, g, gain
    pis: list[PrandtlIshlinskii | None] = []
    normals: dict[tuple[float, float, float, float], float] = {}
    keys = [(r.piezo.wn, r.piezo.zeta, r.piezo.beta) for r in rigs]
    distinct = list(dict.fromkeys(keys))  # eq. (8)'s FOH map once per distinct plant
    mats = [continuous_matrices(*key) for key in distinct]
    phis, kfs = foh_kernels(np.array([m[0] for m in mats]), np.array([m[1] for m in mats]),
                            dt, M)
    where = {key: i for i, key in enumerate(distinct)}
    for s, r in enumerate(rigs):
        Phi[s], Kf[s] = phis[where[keys[s]]], kfs[where[keys[s]]]
        slew[s] = r.slew_rate if r.amplifier.enabled else np.inf
        rails[s] = (r.piezo.u_min, r.piezo.u_max)
        kf_true[s] = r.force_per_displacement
        pre_true[s] = r.load.preload
        h = r.hysteresis
        if h.model == "bouc-wen":  # the normalisation, once per distinct operator
            bw = h.bouc_wen
            nkey = (bw.alpha, bw.b, bw.g, r.piezo.u_max - r.piezo.u_min)
            if nkey not in normals:
                normals[nkey] = make_hysteresis(r).gain if bw.normalise else 1.0  # type: ignore[attr-defined]
            hyst[s] = (bw.alpha, bw.b, bw.g, normals[nkey] if bw.normalise else 1.0)
            kinds.append(BoucWen)
            pis.append(None)
        else:
            op = make_hysteresis(r)
            kinds.append(type(op))
            pis.append(op if isinstance(op, PrandtlIshlinskii) else None)
    is_bw = np.array([k is BoucWen for k in kinds])
    is_pi = np.array([k is PrandtlIshlinskii for k in kinds])
    if not all(k in (BoucWen, NoHysteresis, PrandtlIshlinskii) for k in kinds):
        raise ScenarioError("simulate_batch: unknown hysteresis operator")
    # --- timing and the load-cell chain (twostage.sim.timing, twostage.plant.LoadCell) ---
    delays = np.array([r.timing.io_delay for r in rigs])
    whole = np.floor(delays).astype(int)
    switch = np.rint((delays - whole) * M).astype(int)  # the substep the command switches at
    delayed = bool(delays.any())
    split = bool(switch.any())
    band = np.array([r.sensor.bandwidth for r in rigs])
    pole = np.where(band > 0, np.exp(-2.0 * np.pi * band * dt), 0.0)
    lsb = np.array([2.0 * r.sensor.adc_range / 2**r.sensor.adc_bits if r.sensor.adc_bits else 0.0
                    for r in rigs])
    adc = np.array([r.sensor.adc_range for r in rigs])
    drift = np.array([r.sensor.offset_drift * dt for r in rigs])
    chain = bool(pole.any() or lsb.any() or drift.any())
    quantised = lsb > 0
    # --- creep (twostage.hysteresis.creep): elements padded to the most decades, the
    # padding inert (its input weights 0) -----------------------------------------------
    gammas = np.array([r.hysteresis.creep.gamma for r in rigs])
    creeping = bool(gammas.any())
    if creeping:
        decades = max(r.hysteresis.creep.decades for r in rigs)
        h_sub = dt / M
        ce = np.ones((S, decades))
        ca = np.zeros((S, decades))
        cc = np.zeros((S, decades))
        for s, r in enumerate(rigs):
            cp = r.hysteresis.creep
            if cp.gamma != 0.0:
                tau = cp.tau_min * 10.0 ** np.arange(cp.decades)
                e = np.exp(-h_sub / tau)
                ce[s, :cp.decades] = e
                ca[s, :cp.decades] = 1.0 - e
                cc[s, :cp.decades] = (h_sub - tau * (1.0 - e)) / h_sub
        cy = np.zeros((S, decades))  # the elements' states
        on = gammas != 0.0
        shared = bool(np.all(ce[on] == ce[on][0]) and np.all(cc[on] == cc[on][0]))
        if shared:  # one set of elements: the recursion over a sample as matrix products
            creep_out, creep_state, creep_hold = _creep_kernels(ce[on][0], ca[on][0],
                                                                cc[on][0], M)
    # --- references and noise, exactly as simulate() draws them --------------------------
    R = np.empty((S, n + horizon))
    noise = np.empty((S, n))
    grid = np.arange(n + horizon) * dt
    made: dict[int, Array] = {}
    for s in range(S):
        if id(references[s]) not in made:  # a shared reference evaluated once
            made[id(references[s])] = references[s](grid)
        R[s] = made[id(references[s])]
        noise[s] = np.random.default_rng(seeds[s]).standard_normal(n) * rigs[s].sensor.noise_std
    from . import kernel

    if compiled is None:
        compiled = kernel.available() and not is_pi.any()
    if compiled:
        if is_pi.any():
            raise ScenarioError("simulate_batch: the compiled loop has no Prandtl-Ishlinskii "
                                "operator; run this batch with compiled=False")
        force_out, u_out = np.empty((S, n)), np.empty((S, n))
        D = ce.shape[1] if creeping else 1
        kernel.run(n=n, M=M, horizon=horizon, dt=dt, times=times, G=G, K=K, u_lim=u_lim,
                   kf_nom=kf_nom, pre_nom=pre_nom, Phi=Phi, Kf=Kf, slew=slew, rails=rails,
                   kf_true=kf_true, pre_true=pre_true, is_bw=is_bw, hyst=hyst,
                   whole=whole.astype(np.int64), switch=switch.astype(np.int64), pole=pole,
                   lsb=lsb, adc=adc, drift=drift, gammas=gammas,
                   ce=ce if creeping else np.ones((S, D)),
                   ca=ca if creeping else np.zeros((S, D)),
                   cc=cc if creeping else np.zeros((S, D)), R=R, noise=noise,
                   force_log=force_out, u_log=u_out)
        return BatchResult(t=np.arange(n) * dt, force=force_out, reference=R[:, :n],
                           voltage=u_out)
    # --- the loop: every line is one operation over the S scenarios ----------------------
    x = np.zeros((S, 2))
    v = np.zeros(S)           # amplifier output
    z = np.zeros(S)           # Bouc-Wen state
    hv = np.zeros(S)          # the hysteresis operator's last input
    u = np.zeros(S)           # U_{k-1}
    p = np.zeros((S, 2))      # X_{k-1}
    x_prev = None
    force_log = np.empty((S, n))
    u_log = np.empty((S, n))
    with np.errstate(invalid="ignore"):  # an ideal amplifier reaches its target at once
        reach = np.where(np.isfinite(slew)[:, None], slew[:, None] * times[None, :], np.inf)
        points = np.arange(M + 1)[None, :]
        late = points > switch[:, None]  # points after the switch: the new command's piece
        reach_late = np.where(np.isfinite(slew)[:, None],
                              slew[:, None] * np.maximum(points - switch[:, None], 0) * dt / M,
                              np.inf)
    # Bouc-Wen: the fast path's constants (rows without Bouc-Wen get harmless ones: their
    # result is discarded), or the general function
    a_bw, b_bw, g_bw, gain = hyst[:, 0], hyst[:, 1], hyst[:, 2], hyst[:, 3]
    fast = _BoucWenRows.make(np.where(is_bw, a_bw, 1.0), np.where(is_bw, b_bw, 1e-6),
                             np.where(is_bw, g_bw, 0.0))
    # exp(+-(b + g) v) stays finite over the rails: one exponential serves both pieces
    shared_exp = fast is not None and \
        float(np.max(fast.c_up * np.max(np.abs(rails), axis=1))) < 300.0

    def bouc_wen(z0: Array, w: Array) -> Array:
        return fast.up(z0, w) if fast is not None else _bouc_wen_up(z0, w, a_bw, b_bw, g_bw)

    any_bw = bool(is_bw.any())
    K0, K1 = Kf[:, 0, :], Kf[:, 1, :]
    P00, P01, P10, P11 = Phi[:, 0, 0], Phi[:, 0, 1], Phi[:, 1, 0], Phi[:, 1, 1]
    history = np.zeros((S, 4))  # U_k, U_(k-1), U_(k-2), U_(k-3): what the plant holds
    rows = np.arange(S)
    filtered = np.zeros(S)
    for k in range(n):
        force = pre_true + kf_true * x[:, 0]                   # measure
        if chain:
            filtered = force if k == 0 else pole * filtered + (1.0 - pole) * force
            measured = filtered + noise[:, k] + drift * k
            measured = np.where(quantised, np.clip(np.round(measured / np.where(
                quantised, lsb, 1.0)) * lsb, -adc, adc), measured)
        else:
            measured = force + noise[:, k]
        xm = (measured - pre_nom) / kf_nom                     # estimate the state
        xd = np.zeros(S) if x_prev is None else (xm - x_prev) / dt
        x_prev = xm
        rk = R[:, k + 1:k + 1 + horizon]                       # control, eq. (21)-(23)
        pre = np.einsum("sn,sn->s", rk, G)
        if k == 0:
            du = pre - K[:, 0] - (K[:, 1] * xm + K[:, 2] * xd + K[:, 3] * u)
        else:
            du = (pre - K[:, 0] - (K[:, 4] * xm + K[:, 5] * xd + K[:, 6] * u)
                  + (K[:, 7] * p[:, 0] + K[:, 8] * p[:, 1]))
        new_u = np.minimum(np.maximum(u + du, u_lim[:, 0]), u_lim[:, 1])
        p[:, 0], p[:, 1] = xm, xd
        u = new_u
        force_log[:, k] = force                                # log
        u_log[:, k] = u
        if delayed:                                            # apply: the delayed command
            history[:, 1:] = history[:, :-1]
            history[:, 0] = u
            after, before = history[rows, whole], history[rows, whole + 1]
        else:
            after = before = u
        target = np.minimum(np.maximum(after, rails[:, 0]), rails[:, 1])   # amplifier
        if split:
            first = np.minimum(np.maximum(before, rails[:, 0]), rails[:, 1])
            path_a = _slew(v, first, reach)
            path = np.where(late, _slew(path_a[rows, switch], target, reach_late), path_a)
        else:
            path = _slew(v, target, reach)
        v = path[:, -1].copy()
        u_eff = path.copy()                                    # hysteresis (none: identity)
        if any_bw and split:  # two monotone pieces, each exact: up to and from the switch
            h_sw = path[rows, switch]
            s_a = np.where(h_sw - hv >= 0, 1.0, -1.0)          # piece A: from hv to the switch
            s_b = np.where(path[:, -1] - h_sw >= 0, 1.0, -1.0)  # piece B: from the switch on
            if fast is not None and shared_exp:  # exp(-c s (path - h)) from exp(-c path)
                down = np.exp(-fast.c_up[:, None] * path)
                z_a = s_a[:, None] * fast.up(s_a * z, s_a[:, None] * (path - hv[:, None]),
                                             _decay(s_a, hv, fast.c_up, down))
                z_sw = z_a[rows, switch]
                z_b = s_b[:, None] * fast.up(s_b * z_sw, s_b[:, None] * (path - h_sw[:, None]),
                                             _decay(s_b, h_sw, fast.c_up, down))
            else:
                z_a = s_a[:, None] * bouc_wen(s_a * z, s_a[:, None] * (path - hv[:, None]))
                z_sw = z_a[rows, switch]
                z_b = s_b[:, None] * bouc_wen(s_b * z_sw, s_b[:, None] * (path - h_sw[:, None]))
            zz = np.where(late, z_b, z_a)
            u_eff = np.where(is_bw[:, None], gain[:, None] * (path - zz), u_eff)
            z = np.where(is_bw, zz[:, -1], z)
        elif any_bw:
            w = path - hv[:, None]
            sign = np.where(w[:, -1] >= 0, 1.0, -1.0)  # downwards: the mirrored upward branch
            zz = sign[:, None] * bouc_wen(sign * z, sign[:, None] * w)
            u_eff = np.where(is_bw[:, None], gain[:, None] * (path - zz), u_eff)
            z = np.where(is_bw, zz[:, -1], z)
        if is_pi.any():
            for j in np.flatnonzero(is_pi).tolist():
                u_eff[j] = pis[j].path(path[j])  # type: ignore[union-attr]
        hv = path[:, -1].copy()
        if creeping and shared:  # u_out = w + gamma sum_i y_i, each y_i exact (FOH)
            crept = u_eff + gammas[:, None] * (cy @ creep_hold + u_eff @ creep_out)
            cy = cy * creep_hold[:, -1] + u_eff @ creep_state
            u_eff = crept
        elif creeping:  # elements differ between scenarios: substep by substep
            crept = np.empty_like(u_eff)
            crept[:, 0] = u_eff[:, 0] + gammas * cy.sum(axis=1)
            for q in range(1, M + 1):
                w0, w1 = u_eff[:, q - 1], u_eff[:, q]
                cy = ce * cy + ca * w0[:, None] + cc * (w1 - w0)[:, None]
                crept[:, q] = w1 + gammas * cy.sum(axis=1)
            u_eff = crept
        f0 = np.einsum("sj,sj->s", K0, u_eff)                  # eq. (8), first-order hold
        f1 = np.einsum("sj,sj->s", K1, u_eff)
        x = np.stack((P00 * x[:, 0] + P01 * x[:, 1] + f0, P10 * x[:, 0] + P11 * x[:, 1] + f1),
                     axis=1)
    return BatchResult(t=np.arange(n) * dt, force=force_log, reference=R[:, :n], voltage=u_log)
