"""Every public module, class and function of twostage is documented."""

from __future__ import annotations

import importlib
import inspect
import pkgutil
import re

import twostage


def _public_objects():  # type: ignore[no-untyped-def]
    for info in pkgutil.walk_packages(twostage.__path__, "twostage."):
        module = importlib.import_module(info.name)
        yield info.name, module
        for name, obj in vars(module).items():
            if name.startswith("_") or getattr(obj, "__module__", None) != module.__name__:
                continue
            if inspect.isclass(obj) or inspect.isfunction(obj):
                yield f"{info.name}.{name}", obj


def test_every_public_object_has_a_docstring() -> None:
    missing = [name for name, obj in _public_objects() if not (obj.__doc__ or "").strip()]
    assert missing == []


def test_controller_functions_name_their_equation() -> None:
    from twostage import linear
    from twostage.control import estimators, law, mpc, mpsmc, predictive
    from twostage.plant import stroke

    for func in (linear.continuous_matrices, linear.discretize, linear.augment,
                 linear.prediction_matrices, law.design_mpc, law.move_gains, law.ControlLaw,
                 law.ControlLaw.optimal_moves, mpc.MPC.step, predictive.PredictiveMPC.step,
                 estimators.DelayedEstimate, mpsmc.MPSMC.step, stroke.MotorModel.matrices):
        assert re.search(r"eq\. \(?\d+", func.__doc__ or ""), func.__qualname__


def test_the_api_reference_documents_every_public_name() -> None:
    """Every name of ``twostage.__all__`` has its entry in docs/api (which .ci/run builds with
    warnings as errors, numpydoc validating each docstring)."""
    from pathlib import Path

    api = "".join(p.read_text() for p in
                  (Path(__file__).resolve().parents[1] / "docs" / "api").glob("*.rst"))
    missing = [name for name in twostage.__all__ if not name.startswith("_")
               and name not in ("references",) and f"twostage.{name}\n" not in api]
    assert missing == []
    assert ".. automodule:: twostage.sim.references" in api
