"""Every controller by name: the one way commands choose one (``--controller NAME``).

==============================  =============================================  ===============
name                            controller                                     lambda default
==============================  =============================================  ===============
``mpc``                         the paper's MPC, eq. (9)-(23), clipped         ``controller.lam``
``mpc-no-preview``              the same, knowing only the present reference   ``controller.lam``
``constrained-mpc``             eq. (19) as a QP with voltage and slew bounds  :data:`FAST_LAM`
                                fed the state predicted over the nominal
                                ``timing.io_delay`` (whole samples, >= 1)
``constrained-mpc-kalman``      the same with a Kalman disturbance estimate    :data:`VARIANT_LAM`
``constrained-mpc-extrapolated`` the same, the disturbance extrapolated        :data:`VARIANT_LAM`
``constrained-mpc-no-preview``  the same, the reference extrapolated           :data:`VARIANT_LAM`
``mpc-inverse-pi``              inverse Prandtl-Ishlinskii feedforward around  :data:`VARIANT_LAM`
                                the unconstrained MPC (identified on the rig)
``mpc-delay-compensated``       the paper's MPC fed with the state predicted   ``controller.lam``
                                over the nominal ``timing.io_delay``
``mpsmc``                       model predictive sliding mode control          1e-5
``pid``                         the tuned PID                                  (none)
``open-loop``                   the static inverse of the nominal gain         (none)
==============================  =============================================  ===============

A controller of yours joins them as ``module:ClassOrFactory`` or as an installed
plug-in (:mod:`twostage.control.plugin`). ``docs/controllers.md`` describes each and how
its defaults were tuned. Every controller is built from the rig it is given -- the
nominal one -- and never sees the simulated truth.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import Any

from ..errors import ParameterError
from ..params import RigParams
from .entry import Entry
from .plugin import installed, plugin_entry
from .protocols import AnyController

#: lambda of the constrained MPC [kN^2/V^2], tuned on the training set only
#: (``scripts/tune_baselines.py``, :mod:`twostage.experiments.training`).
FAST_LAM = 1e-5
#: lambda of each variant, tuned the same way, each on its own [kN^2/V^2].
VARIANT_LAM = {"constrained-mpc-kalman": 3e-6, "constrained-mpc-extrapolated": 1e-4,
               "constrained-mpc-no-preview": 1e-5, "mpc-inverse-pi": 3e-4}
#: lambda of MPSMC's reaching law [kN^2/V^2] (``scripts/tune_baselines.py``, training set).
MPSMC_LAM = 1e-5


def _pi_inner(rig: RigParams, lam: float | None, horizon: int | None, pi_model: Any) -> Any:
    from .compensation import Compensated
    from .predictive import PredictiveMPC

    inner = PredictiveMPC.from_rig(rig, lam=lam, horizon=horizon, constrained=False, slew=False)
    return Compensated.from_rig(rig, inner, pi_model)


def _predictive(**options: Any) -> Callable[[RigParams, float | None, int | None, Any], Any]:
    def build(rig: RigParams, lam: float | None, horizon: int | None, _: Any) -> Any:
        from .delay import DelayCompensated
        from .predictive import PredictiveMPC

        inner = PredictiveMPC.from_rig(rig, lam=lam, horizon=horizon, **options)
        if options or not round(rig.timing.io_delay):
            return inner
        return DelayCompensated.from_rig(rig, inner)
    return build


def _mpc(rig: RigParams, lam: float | None, horizon: int | None, _: Any) -> Any:
    from .mpc import MPC

    return MPC.from_rig(rig, lam=lam, horizon=horizon)


def _mpc_delay(rig: RigParams, lam: float | None, horizon: int | None, _: Any) -> Any:
    from .delay import DelayCompensated
    from .mpc import MPC

    return DelayCompensated.from_rig(rig, MPC.from_rig(rig, lam=lam, horizon=horizon))


def _mpsmc(rig: RigParams, lam: float | None, horizon: int | None, _: Any) -> Any:
    from .mpsmc import MPSMC

    return MPSMC.from_rig(rig, lam=MPSMC_LAM if lam is None else lam, horizon=horizon)


def _pid(rig: RigParams, lam: float | None, horizon: int | None, _: Any) -> Any:
    from .pid import DEFAULT_GAINS, PID

    kp, ti, td = DEFAULT_GAINS  # tuned on the clutch: Kp [V/N] scales as 1 / force_scale
    return PID.from_rig(rig, gains=(kp / rig.experiments.force_scale, ti, td))


def _open_loop(rig: RigParams, lam: float | None, horizon: int | None, _: Any) -> Any:
    from .openloop import OpenLoop

    return OpenLoop.from_rig(rig)


CATALOG: dict[str, Entry] = {e.name: e for e in (
    Entry(name="mpc", label="paper MPC", summary="the paper's MPC, eq. (9)-(23), clipped",
          lam=None, uses_lam=True, uses_horizon=True, build=_mpc, batchable=True),
    Entry(name="mpc-no-preview", label="paper MPC without preview",
          summary="the paper's MPC knowing only the present reference", lam=None,
          uses_lam=True, uses_horizon=True,
          build=_predictive(constrained=False, slew=False, preview="hold")),
    Entry(name="constrained-mpc", label="constrained MPC",
          summary="eq. (19) as a QP with the voltage and slew bounds (DAQP)", lam=FAST_LAM,
          uses_lam=True, uses_horizon=True, build=_predictive(), constrained=True),
    Entry(name="constrained-mpc-kalman", label="constrained MPC + Kalman",
          summary="the constrained MPC with a Kalman disturbance estimate",
          lam=VARIANT_LAM["constrained-mpc-kalman"],
          uses_lam=True, uses_horizon=True, build=_predictive(estimator="kalman"),
          constrained=True),
    Entry(name="constrained-mpc-extrapolated", label="constrained MPC + d extrapolation",
          summary="the constrained MPC, the disturbance extrapolated linearly",
          lam=VARIANT_LAM["constrained-mpc-extrapolated"],
          uses_lam=True, uses_horizon=True, build=_predictive(d_order=1), constrained=True),
    Entry(name="constrained-mpc-no-preview", label="constrained MPC without preview",
          summary="the constrained MPC, the reference extrapolated",
          lam=VARIANT_LAM["constrained-mpc-no-preview"],
          uses_lam=True, uses_horizon=True, build=_predictive(preview="extrapolate"),
          constrained=True),
    Entry(name="mpc-inverse-pi", label="MPC + inverse PI",
          summary="inverse Prandtl-Ishlinskii feedforward (identified on the rig) around "
                  "the MPC", lam=VARIANT_LAM["mpc-inverse-pi"], uses_lam=True,
          uses_horizon=True, build=_pi_inner, hands_over=False, bench_model=True),
    Entry(name="mpc-delay-compensated", label="paper MPC + delay predictor",
          summary="the paper's MPC fed with the state predicted over the nominal "
                  "timing.io_delay (whole samples)", lam=None, uses_lam=True,
          uses_horizon=True, build=_mpc_delay),
    Entry(name="mpsmc", label="MPSMC", summary="model predictive sliding mode control",
          lam=MPSMC_LAM, uses_lam=True, uses_horizon=True, build=_mpsmc),
    Entry(name="pid", label="PID", summary="the tuned PID with feedforward and anti-windup",
          lam=None, uses_lam=False, uses_horizon=False, build=_pid),
    Entry(name="open-loop", label="open loop",
          summary="the static inverse of the nominal gain (no feedback)", lam=None,
          uses_lam=False, uses_horizon=False, build=_open_loop, hands_over=False),
)}
#: The command-line names, in the catalog's order.
NAMES = tuple(CATALOG)


def entry(name: str) -> Entry:
    """The catalog's entry ``name`` -- a built-in name, ``module:ClassOrFactory`` or an
    installed plug-in's name (:mod:`twostage.control.plugin`); a clear error naming the
    accepted names otherwise.

    Parameters
    ----------
    name : str
        The controller's name.
    """
    if name in CATALOG:
        return CATALOG[name]
    if isinstance(name, str) and (":" in name or name in installed()):
        e = plugin_entry(name)
        if e.label in {c.label for c in CATALOG.values()}:
            e = dataclasses.replace(e, label=name)  # never two rows of one name
        return e
    raise ParameterError(f"controller = {name!r}: accepted " + ", ".join(NAMES)
                         + ", module:ClassOrFactory (your own, see twostage.Controller) or "
                         "an installed plug-in's name")


def hands_over(name: str) -> bool:
    """Whether controller ``name`` can take over the force phase from the stroke phase
    (:attr:`Entry.hands_over`): engagement, ABS and clutch-launch scenarios need it.

    Parameters
    ----------
    name : str
        The controller's name (a catalog name, a plug-in's, ``module:ClassOrFactory``).
    """
    return entry(name).hands_over


def make_controller(name: str, rig: RigParams, *, lam: float | None = None,
                    horizon: int | None = None, pi_model: Any = None) -> AnyController:
    """A fresh controller ``name`` for the (nominal) ``rig``.

    Parameters
    ----------
    name
        one of :data:`NAMES`
    rig
        the rig the controller is designed for (its nominal model)
    lam
        lambda [kN^2/V^2]; None: the entry's default (:attr:`Entry.lam` times
        ``experiments.force_scale`` squared -- the same closed loop in volts as on the
        clutch it was tuned on -- or the configuration's ``controller.lam``); refused for
        controllers without one
    horizon
        N; None: the configuration's ``controller.horizon``; refused likewise
    pi_model
        for ``mpc-inverse-pi``, an identified
        :class:`~twostage.control.compensation.PIModel` to reuse (identified on ``rig``
        otherwise)
    """
    e = entry(name)
    if lam is not None and not e.uses_lam:
        raise ParameterError(f"lam = {lam!r} does not apply to controller {name!r} "
                             "(it has no lambda)")
    if horizon is not None and not e.uses_horizon:
        raise ParameterError(f"horizon = {horizon!r} does not apply to controller {name!r} "
                             "(it has no horizon)")
    if lam is None and e.lam is not None:
        # Tuned on the clutch (the training set's rigs): the same closed loop in volts on a
        # rig whose forces are force_scale times the clutch's costs force_scale^2 lambda.
        lam = e.lam * rig.experiments.force_scale**2
    return e.build(rig, lam, horizon, pi_model)
