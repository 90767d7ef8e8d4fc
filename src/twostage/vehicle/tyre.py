"""Tyre-road friction against longitudinal slip: the Burckhardt model and the magic formula.

Braking slip ``s = (v - omega r) / v`` in [0, 1] (0: free rolling, 1: locked wheel).

- :class:`Burckhardt` -- ``mu(s) = c1 (1 - exp(-c2 s)) - c3 s`` with the published
  coefficients (Burckhardt 1993, as tabulated by Kiencke and Nielsen, *Automotive Control
  Systems*): dry asphalt 1.2801, 23.99, 0.52; wet asphalt 0.857, 33.822, 0.347; snow
  0.1946, 94.129, 0.0646; ice 0.05, 306.39, 0. Its maximum is at
  ``s* = ln(c1 c2 / c3) / c2`` (where ``d mu / ds = c1 c2 exp(-c2 s) - c3 = 0``); with
  ``c3 = 0`` (ice) the curve rises to the end and the maximum is the locked wheel, s = 1.
- :class:`MagicFormula` -- Pacejka's ``mu(s) = D sin(C atan(B s - E (B s - atan(B s))))``
  with the commonly tabulated coefficients (dry tarmac B 10, C 1.9, D 1, E 0.97; wet 12,
  2.3, 0.82, 1; snow 5, 2, 0.3, 1; ice 4, 2, 0.1, 1); its maximum is found numerically.

:data:`ROADS` names the surfaces; ``mu-jump`` and ``mu-split-free`` are scenarios built on
them (:mod:`twostage.vehicle.abs`).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Protocol

from scipy.optimize import minimize_scalar

from ..errors import ScenarioError


class Tyre(Protocol):
    """A friction curve: mu of the slip, and where it peaks."""

    def mu(self, s: float) -> float:
        """Friction coefficient at the braking slip ``s`` in [0, 1]."""

    @property
    def optimal_slip(self) -> float:
        """The slip of the largest friction on [0, 1]."""


@dataclass(frozen=True)
class Burckhardt:
    """``mu(s) = c1 (1 - exp(-c2 s)) - c3 s`` (see the module docstring)."""

    c1: float
    c2: float
    c3: float

    def mu(self, s: float) -> float:
        return self.c1 * (1.0 - math.exp(-self.c2 * s)) - self.c3 * s

    @property
    def optimal_slip(self) -> float:
        """``ln(c1 c2 / c3) / c2`` (1 when c3 = 0 or the peak lies beyond a locked wheel)."""
        if self.c3 <= 0.0 or self.c1 * self.c2 <= self.c3:
            return 1.0 if self.c3 <= 0.0 else 0.0
        return min(1.0, math.log(self.c1 * self.c2 / self.c3) / self.c2)


@dataclass(frozen=True)
class MagicFormula:
    """Pacejka's ``mu(s) = D sin(C atan(B s - E (B s - atan(B s))))``."""

    B: float
    C: float
    D: float
    E: float

    def mu(self, s: float) -> float:
        bs = self.B * s
        return self.D * math.sin(self.C * math.atan(bs - self.E * (bs - math.atan(bs))))

    @property
    def optimal_slip(self) -> float:
        """The maximum on [0, 1] (bounded scalar search, 1e-10 in slip)."""
        res = minimize_scalar(lambda s: -self.mu(s), bounds=(0.0, 1.0), method="bounded",
                              options={"xatol": 1e-10})
        return float(res.x) if -res.fun >= self.mu(1.0) else 1.0


#: The published Burckhardt coefficients (c1, c2, c3) of each surface.
BURCKHARDT = {"dry": (1.2801, 23.99, 0.52), "wet": (0.857, 33.822, 0.347),
              "snow": (0.1946, 94.129, 0.0646), "ice": (0.05, 306.39, 0.0)}
#: The tabulated magic-formula coefficients (B, C, D, E) of each surface.
PACEJKA = {"dry": (10.0, 1.9, 1.0, 0.97), "wet": (12.0, 2.3, 0.82, 1.0),
           "snow": (5.0, 2.0, 0.3, 1.0), "ice": (4.0, 2.0, 0.1, 1.0)}
#: The surfaces.
SURFACES = tuple(BURCKHARDT)
#: The roads of ``--road``: the surfaces, a jump from dry to ice, and a split-mu free road.
ROADS = (*SURFACES, "mu-jump", "mu-split-free")


@functools.cache
def tyre(surface: str, model: str = "burckhardt") -> Burckhardt | MagicFormula:
    """The friction curve of ``surface`` (one of :data:`SURFACES`) in ``model`` (one
    immutable object per pair: the quarter car asks for it every sample)."""
    if surface not in BURCKHARDT:
        raise ScenarioError(f"road surface {surface!r}: accepted " + ", ".join(SURFACES))
    if model == "burckhardt":
        return Burckhardt(*BURCKHARDT[surface])
    if model == "pacejka":
        return MagicFormula(*PACEJKA[surface])
    raise ScenarioError(f"tyre model {model!r}: accepted 'burckhardt', 'pacejka'")


def peak(t: Burckhardt | MagicFormula) -> float:
    """The largest friction coefficient of a curve, mu(s*)."""
    return t.mu(t.optimal_slip)


#: The largest slip of a rolling, steerable wheel: beyond it a tyre has lost most of its
#: lateral grip (its friction ellipse); an ABS that stops with more slip stops with a
#: wheel as good as locked.
ROLLING_SLIP = 0.3


def rolling_peak(t: Burckhardt | MagicFormula) -> float:
    """The largest friction coefficient with the wheel rolling, over slips up to
    :data:`ROLLING_SLIP` (both curves rise to their peak and fall after it): the peak where
    it lies below, else mu(ROLLING_SLIP) -- ice's curve, which rises to the locked wheel."""
    return t.mu(min(t.optimal_slip, ROLLING_SLIP))
