"""Can the motor drive the squeeze across the envelope? The share of the default set's box
where the current the preload needs exceeds what the supply drives through the winding.

    python scripts/squeeze_margin.py

For each design, 200,000 uniform draws of the default set's stroke-phase ranges (winding
-40..125 degC, thread mu 0.08-0.20, K +-5 %, R +-7 %, gear +-5 %, supply 0.75-1.08 x):
the trip current ``F lead / (2 pi eta_s(mu) eta_g n K(T))`` against
``min(supply / R(T), driver limit)``, with 3 % left for the back-EMF of the creeping rotor.
The 48 V winding through 10:1 (the brake preset of the first envelope study) fell short on
about 14 % of the box; the 36 V-class winding through 14:1 (shipped) on none.
"""

from __future__ import annotations

import math

import numpy as np

#: name, R [Ohm], K [N m/A], gear ratio, gear efficiency, screw mean diameter [m],
#: lead [m], nominal supply [V], preload + spring [N], driver limit [A] (0: none)
DESIGNS = (
    ("clutch (shipped)", 1.2, 0.0389, 5.0, 0.85, 9e-3, 2e-3, 24.0, 1305.0, 0.0),
    ("brake: 48 V winding, 10:1, Tr20x4", 1.16, 0.0603, 10.0, 0.81, 18e-3, 4e-3, 48.0,
     6055.0, 40.0),
    ("brake (shipped): 36 V-class winding, 14:1, Tr20x4", 0.5925, 0.0431, 14.0, 0.81,
     18e-3, 4e-3, 48.0, 6055.0, 40.0),
)


def screw_efficiency(mu: np.ndarray, mean_diameter: float, lead: float) -> np.ndarray:
    """tan(lambda) / tan(lambda + phi), phi = atan(mu / cos 15 deg)."""
    lam = math.atan(lead / (math.pi * mean_diameter))
    phi = np.arctan(mu / math.cos(math.radians(15.0)))
    return math.tan(lam) / np.tan(lam + phi)


def main(n: int = 200_000) -> int:
    rng = np.random.default_rng(0)
    print("| design | nominal trip current | share of the box short of current | worst "
          "need / available |")
    print("| --- | --- | --- | --- |")
    for name, r, k, gear, eta_g, dm, lead, supply, force, limit in DESIGNS:
        temp = rng.uniform(-40.0, 125.0, n)
        mu = rng.uniform(0.08, 0.20, n)
        k_true = k * rng.uniform(0.95, 1.05, n) * (1.0 - 0.001 * (temp - 25.0))
        r_true = r * rng.uniform(0.93, 1.07, n) * (1.0 + 0.00393 * (temp - 25.0))
        eta = eta_g * rng.uniform(0.95, 1.05, n)
        volts = supply * rng.uniform(0.75, 1.08, n)
        need = force * lead / (2 * math.pi * screw_efficiency(mu, dm, lead) * eta * gear
                               * k_true)
        available = volts / r_true
        if limit:
            available = np.minimum(available, limit)
        nominal = force * lead / (2 * math.pi * screw_efficiency(np.array(0.15), dm, lead)
                                  * eta_g * gear * k)
        short = float(np.mean(need > 0.97 * available))
        print(f"| {name} | {float(nominal):.1f} A | {100 * short:.1f} % | "
              f"{float(np.max(need / available)):.2f} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
