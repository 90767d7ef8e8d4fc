"""Bring your own controller: the public :class:`Controller` protocol and loading one by name.

A controller of yours runs wherever the built-in ones do -- ``twostage simulate``,
``compare``, ``sweep`` and ``robustness``, :func:`twostage.simulate` and the supervisor's
force phase (engagement, ABS, clutch launch) -- when it is named

* ``module:ClassOrFactory`` -- ``module`` importable (installed, or a file under the
  current directory: ``examples.my_controller:MyController``), ``ClassOrFactory`` a
  class or a function called with the nominal rig; or
* the name of an installed plug-in: an entry point in the group
  ``twostage.controllers`` (:data:`ENTRY_POINT_GROUP`), e.g. in your ``pyproject.toml``::

      [project.entry-points."twostage.controllers"]
      my-controller = "my_package.control:MyController"

``ClassOrFactory(rig)`` builds the controller from the **nominal** rig -- what a user
knows of the actuator, never the simulated truth. If it accepts ``lam`` or ``horizon``
keywords, ``--lam`` and ``--horizon`` reach it; otherwise the commands refuse them.

``docs/controllers.md`` ("Your own controller") and ``examples/my_controller.py`` show a
complete one.
"""

from __future__ import annotations

import importlib
import inspect
import math
import os
import sys
from collections.abc import Callable, Sequence
from functools import cache
from typing import Any

from ..errors import ParameterError, TwostageError, shown
from ..params import RigParams
from ..plant.sensor import StateSensor
from .entry import Entry
from .protocols import Controller, StateController

__all__ = ["ENTRY_POINT_GROUP", "Controller", "ForceMeasured", "StateEstimate", "adapt",
           "check_command", "installed", "load", "plugin_entry"]

#: The entry-point group of installed controller plug-ins.
ENTRY_POINT_GROUP = "twostage.controllers"


class StateEstimate:
    """The state estimate of the built-in controllers, for a controller of yours.

    X_k = (x, x') of eq. (8) from the measured force: ``x = (F - preload) / K_F`` and
    ``x' = (x_k - x_{k-1}) / T`` (0 at the first sample) -- the paper's measurement with
    K_F the nominal force per stack displacement.

    Parameters
    ----------
    force_per_displacement : float
        K_F [N/m].
    preload : float
        The force at x = 0 [N].
    dt : float
        The sample time T [s].
    """

    def __init__(self, *, force_per_displacement: float, preload: float, dt: float) -> None:
        self._sensor = StateSensor(mode="difference",
                                   force_per_displacement=force_per_displacement,
                                   preload=preload, dt=dt)

    @classmethod
    def from_rig(cls, rig: RigParams) -> StateEstimate:
        """The estimate for a (nominal) rig: its K_F, preload and sample time.

        Parameters
        ----------
        rig : RigParams
            The nominal rig.
        """
        return cls(force_per_displacement=rig.force_per_displacement,
                   preload=rig.load.preload, dt=rig.controller.dt)

    def reset(self) -> None:
        """Forget the previous sample."""
        self._sensor.reset()

    def update(self, force: float) -> tuple[float, float]:
        """X_k = (x [m], x' [m/s]) from the force measured at sample k [N].

        Parameters
        ----------
        force : float
            The load cell's reading at sample k [N].

        Returns
        -------
        tuple of float
            (x [m], x' [m/s]).
        """
        return self._sensor.measure(float(force), (0.0, 0.0))


def _accepts(func: Callable[..., Any], name: str) -> bool:
    """Whether ``func`` takes the keyword ``name`` (or any keyword)."""
    try:
        params = inspect.signature(func).parameters
    except (TypeError, ValueError):
        return False
    return name in params or any(p.kind is inspect.Parameter.VAR_KEYWORD
                                 for p in params.values())


class ForceMeasured:
    """A controller of yours as the simulator and the supervisor drive it.

    They call ``step(x_meas, r_preview)`` with the state estimate of eq. (8); this hands
    your controller the force it was computed from, ``F = preload + K_F x`` (the load
    cell's reading, to rounding), and passes everything else through.

    Parameters
    ----------
    inner : Controller
        Your controller.
    rig : RigParams
        The nominal rig it was built for (its K_F and preload: at a hand-over the preload
        is the measured one).
    name : str
        What error messages call it.
    """

    measurement = "state"  #: what this adapter takes (and hands on as the force)

    def __init__(self, inner: Any, rig: RigParams, name: str) -> None:
        self.inner, self.name = inner, name
        self.horizon = _check_horizon(inner, name)
        self._kf, self._preload = rig.force_per_displacement, rig.load.preload
        self._reset_takes_u = _accepts(inner.reset, "u_prev")

    @property
    def disturbance(self) -> tuple[float, float] | None:
        """Your controller's ``disturbance``, if it has one."""
        return getattr(self.inner, "disturbance", None)

    def reset(self, *, u_prev: float | None = None,
              x_prev: tuple[float, float] | None = None) -> None:
        """Reset your controller (with ``u_prev`` if its ``reset`` takes it)."""
        if self._reset_takes_u and u_prev is not None:
            self.inner.reset(u_prev=u_prev)
        else:
            self.inner.reset()

    def step(self, x_meas: Sequence[float], r_preview: Sequence[float]) -> float:
        """Your controller's step on the measured force [N] and the preview [N]."""
        u: float = self.inner.step(self._preload + self._kf * x_meas[0], r_preview)
        return u


def adapt(controller: Any, rig: RigParams, name: str) -> StateController:
    """``controller`` as the simulator drives it: as it is if it takes the state estimate
    (``measurement = "state"``: every built-in controller), else (a :class:`Controller`
    of yours) wrapped to receive the force (:class:`ForceMeasured`)."""
    if getattr(controller, "measurement", "force") == "state":
        if type(controller).__module__.startswith("twostage."):
            return controller  # type: ignore[no-any-return]
        return Guarded(controller, name)
    return ForceMeasured(Guarded(controller, name), rig, name)


def _check_horizon(obj: Any, name: str) -> int:
    from ..limits import MAX_HORIZON

    horizon = getattr(obj, "horizon", None)
    if isinstance(horizon, bool) or not isinstance(horizon, int) or not \
            1 <= horizon <= MAX_HORIZON:
        raise ParameterError(f"controller {name!r}: horizon = {shown(horizon)}: expected an "
                             f"integer in [1, {MAX_HORIZON}] (how many future reference samples "
                             "step() takes; docs/limits.md)")
    return horizon


def _what(exc: BaseException) -> str:
    """``RuntimeError: my bug``, or ``sys.exit(0)`` for a SystemExit."""
    if isinstance(exc, SystemExit):
        return f"SystemExit (sys.exit({exc.code!r}))"
    text = str(exc)
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__


class Guarded:
    """Your controller, with what its ``step`` and ``reset`` raise made the package's error.

    An exception of your code (a ``SystemExit`` too) becomes a
    :class:`~twostage.errors.ScenarioError` naming the controller and what it raised: one
    line from a command, a fault row in a sweep or a study (whose other rows are kept),
    exactly as a NaN command is (:func:`check_command`). ``KeyboardInterrupt`` and
    ``MemoryError`` pass. Every other attribute is your controller's.

    Parameters
    ----------
    inner : Controller
        Your controller.
    name : str
        What error messages call it (its ``module:attr``).
    """

    def __init__(self, inner: Any, name: str) -> None:
        self.inner, self.name = inner, name
        self.step = self._guarded("step", inner.step)
        self.reset = self._guarded("reset", inner.reset)

    def __getattr__(self, attr: str) -> Any:
        if attr in ("inner", "name"):  # not yet set (an object being unpickled)
            raise AttributeError(attr)
        return getattr(self.inner, attr)

    def __getstate__(self) -> tuple[Any, str]:
        return self.inner, self.name

    def __setstate__(self, state: tuple[Any, str]) -> None:
        self.__init__(*state)  # type: ignore[misc]

    def _guarded(self, member: str, method: Callable[..., Any]) -> Callable[..., Any]:
        import functools

        name = self.name

        @functools.wraps(method)  # the signature stays yours (reset(u_prev=...) or not)
        def call(*args: Any, **kwargs: Any) -> Any:
            try:
                return method(*args, **kwargs)
            except (KeyboardInterrupt, MemoryError, TwostageError):
                raise
            except BaseException as exc:  # noqa: BLE001 -- your code's error, SystemExit too
                from ..errors import ScenarioError

                raise ScenarioError(f"controller {name!r}: its {member}() raised "
                                    f"{_what(exc)}") from None

        return call


def check_command(u: Any, controller: str, k: int, t: float) -> float:
    """``u`` as a float, or a :class:`~twostage.errors.ScenarioError` naming the controller,
    the sample and the value when it is not a finite number."""
    try:
        v = float(u)
    except (TypeError, ValueError):
        v = math.nan
    if not math.isfinite(v):
        from ..errors import ScenarioError

        raise ScenarioError(f"controller {controller!r} returned U = {shown(u)} at sample "
                            f"k = {k} (t = {t:.6g} s): a command must be a finite voltage [V]")
    return v


def installed() -> dict[str, Any]:
    """The installed plug-ins: entry-point name -> entry point (group
    :data:`ENTRY_POINT_GROUP`)."""
    from importlib.metadata import entry_points

    return {ep.name: ep for ep in entry_points(group=ENTRY_POINT_GROUP)}


def load(spec: str) -> Callable[..., Any]:
    """The class or factory ``spec`` names: ``module:attr`` or an installed plug-in's name.

    ``module`` is imported with the current directory on ``sys.path`` (as ``python -m``
    does), so a file of yours under it needs no installing.

    Parameters
    ----------
    spec : str
        ``module:attr`` or a plug-in's name.
    """
    if ":" in spec:
        module_name, _, attr = spec.partition(":")
        if not module_name or not attr:
            raise ParameterError(f"controller = {spec!r}: expected module:ClassOrFactory")
        cwd = os.getcwd()
        if cwd not in sys.path:
            sys.path.insert(0, cwd)
        try:
            module = importlib.import_module(module_name)
        except ImportError as exc:
            raise ParameterError(
                f"controller = {spec!r}: cannot import module {module_name!r} ({exc}); it must "
                "be installed or a file under the current directory") from None
        obj: Any = module
        for part in attr.split("."):
            try:
                obj = getattr(obj, part)
            except AttributeError:
                raise ParameterError(f"controller = {spec!r}: module {module_name!r} has no "
                                     f"{attr!r}") from None
    else:
        found = installed()
        if spec not in found:
            raise ParameterError(f"controller = {spec!r} is not an installed plug-in (group "
                                 f"{ENTRY_POINT_GROUP!r}: "
                                 + (", ".join(sorted(found)) or "none installed") + ")")
        obj = found[spec].load()
    if not callable(obj):
        raise ParameterError(f"controller = {spec!r}: {type(obj).__name__} is not a class or "
                             "a factory (called with the nominal rig)")
    return obj  # type: ignore[no-any-return]


def _label(factory: Any, spec: str) -> str:
    label = getattr(factory, "label", None)
    if isinstance(label, str) and label:
        return label
    return str(getattr(factory, "__name__", spec))


@cache
def plugin_entry(spec: str) -> Entry:
    """The catalog entry (:class:`~twostage.control.entry.Entry`) of controller ``spec``:
    built by calling its class or factory with the nominal rig (and ``lam`` / ``horizon``
    when it accepts them), the result checked against :class:`Controller` (the simulator
    and the supervisor hand it the force: :func:`adapt`)."""
    factory = load(spec)
    uses_lam, uses_horizon = _accepts(factory, "lam"), _accepts(factory, "horizon")
    label = _label(factory, spec)

    def build(rig: RigParams, lam: float | None, horizon: int | None, _: Any) -> Any:
        options: dict[str, Any] = {}
        if lam is not None:
            options["lam"] = lam
        if horizon is not None:
            options["horizon"] = horizon
        try:
            obj = factory(rig, **options)
        except TypeError as exc:
            raise ParameterError(f"controller {spec!r}: {label}(rig) failed: {exc} (a class or "
                                 "factory called with the nominal RigParams)") from exc
        except (KeyboardInterrupt, MemoryError, TwostageError):
            raise
        except BaseException as exc:  # noqa: BLE001 -- your code's error, SystemExit too
            raise ParameterError(f"controller {spec!r}: {label}(rig) raised "
                                 f"{_what(exc)}") from None
        for member in ("reset", "step"):
            if not callable(getattr(obj, member, None)):
                raise ParameterError(f"controller {spec!r}: {type(obj).__name__} has no "
                                     f"{member}() (see twostage.Controller)")
        _check_horizon(obj, spec)
        return obj

    doc = (inspect.getdoc(factory) or "").strip().splitlines()
    return Entry(name=spec, label=label, summary=doc[0] if doc else f"your controller {spec}",
                 lam=None, uses_lam=uses_lam, uses_horizon=uses_horizon, build=build)
