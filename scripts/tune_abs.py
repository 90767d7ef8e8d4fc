"""Tune the ABS slip controller on training roads; score it on held-out ones.

    python scripts/tune_abs.py [--preset brake]

The slip law (``vehicle.abs_slip``: a fixed target, or one adapted to the friction the
deceleration shows), the slip target (``vehicle.abs_target_slip``; the adaptive law's
start), the loop's crossover (``vehicle.abs_bandwidth``) and the force squeeze's ramp after
the pre-fill (``supervisor.squeeze_ramp``) are searched on a grid (the preset's pre-fill on:
the clearance closed ``vehicle.prefill_time`` before the brake command); a ramp with which the
engagement misses its own spec at a corner of ``scripts/envelope.py``'s envelope (a fault, or
the preload beyond +-5 %) is left out first. Each candidate
stops the quarter car from 100 km/h on the *training* roads -- wet asphalt on the
Burckhardt tyre, dry and wet tarmac on the magic-formula tyre -- and is scored by its mean
stopping distance over the ideal one (no fault, no stop longer than the locked wheel's);
within 0.1 % of the best
score the lowest crossover wins (margin for the actuator's lag). The winner is then scored
on the *held-out* roads: dry asphalt on the Burckhardt tyre (the issue's done-when),
mu-split-free, and the roads the actuator limits (snow, ice, mu-jump). The preset's
shipped values (params.VehicleParams) come from this script.
"""

from __future__ import annotations

import argparse
import itertools
from concurrent.futures import ProcessPoolExecutor
from typing import Any

from twostage.presets import RIG_PRESETS, rig_from_preset
from twostage.sim.engage import simulate_engagement
from twostage.vehicle.abs import simulate_abs

TRAINING = (("wet", "burckhardt"), ("dry", "pacejka"), ("wet", "pacejka"))
HELD_OUT = (("dry", "burckhardt"), ("mu-split-free", "burckhardt"), ("snow", "burckhardt"),
            ("mu-jump", "burckhardt"))
GRID = {"vehicle.abs_slip": ("fixed", "adaptive"),
        "vehicle.abs_target_slip": (0.06, 0.08, 0.10, 0.12, 0.14, 0.16, 0.18),
        "vehicle.abs_bandwidth": (15.0, 30.0, 60.0, 120.0),
        # the actuator's side: the force squeeze's ramp after the pre-fill
        "supervisor.squeeze_ramp": (0.015, 0.02, 0.025, 0.03)}


def stop(rig: Any, road: str, model: str) -> dict[str, Any]:
    return simulate_abs(rig.replace_dotted({"vehicle.tyre": model}), road=road).metrics()


def _training(cand: dict[str, float]) -> tuple[float, dict[str, float]]:
    """The candidate's mean stop over the ideal on the training roads (9.9: a fault, or no
    better than the locked wheel)."""
    rig = rig_from_preset(_PRESET[0]).replace_dotted(cand)
    ratios = []
    for road, model in TRAINING:
        m = stop(rig, road, model)
        ok = m["fault"] is None and m["stopping_distance_m"] is not None and \
            m["stopping_distance_m"] < m["locked_wheel_distance_m"]
        ratios.append(m["stop_ratio_to_ideal"] if ok else 9.9)
    return sum(ratios) / len(ratios), cand


_PRESET = ["brake"]

#: The engagement's own spec, which a squeeze ramp must keep whatever it does for the stop:
#: no fault and the preload within +-5 % at every corner of scripts/envelope.py's envelope
#: (the winding -40..125 degC, the screw's mu 0.08-0.20, the low supply, the sensing chain).
PRELOAD_PCT = 5.0


def _engagement_ok(ramp: float) -> tuple[float, bool]:
    """(the ramp, whether the preset's engagement keeps its spec with it at every corner)."""
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parent / "envelope.py"
    spec = importlib.util.spec_from_file_location("envelope_script", path)
    assert spec is not None and spec.loader is not None
    env = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(env)
    nominal = rig_from_preset(_PRESET[0]).replace_dotted({"supervisor.squeeze_ramp": ramp})
    for _, corner in env.CORNERS:
        over = dict(corner)
        if "supply" in over:
            over["motor.supply_voltage"] = nominal.motor.supply_voltage * over.pop("supply")
        m = simulate_engagement(nominal, nominal.experiments.engage_target,
                                truth=nominal.replace_dotted(over), hold_time=0.1).metrics()
        if m["fault"] is not None or m["preload_error_pct"] is None or \
                abs(m["preload_error_pct"]) > PRELOAD_PCT:
            return ramp, False
    return ramp, True


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--preset", default="brake", choices=tuple(RIG_PRESETS))
    ap.add_argument("--jobs", type=int, default=2, help="worker processes (default 2)")
    args = ap.parse_args(argv)
    shipped = rig_from_preset(args.preset)
    _PRESET[0] = args.preset
    with ProcessPoolExecutor(max(1, args.jobs)) as pool:
        ramps = dict(pool.map(_engagement_ok, GRID["supervisor.squeeze_ramp"]))
    for ramp, ok in ramps.items():
        print(f"squeeze_ramp = {ramp:g} s: the engagement {'keeps' if ok else 'misses'} its "
              f"spec over the envelope (preload +-{PRELOAD_PCT:g} %, no fault)")
    grid = {**GRID, "supervisor.squeeze_ramp": tuple(r for r, ok in ramps.items() if ok)}
    cands = [dict(zip(grid, values)) for values in itertools.product(*grid.values())]
    with ProcessPoolExecutor(max(1, min(args.jobs, len(cands)))) as pool:
        scores = list(pool.map(_training, cands))
    for score, cand in scores:
        print(", ".join(f"{k.split('.')[1]} = {v}" for k, v in cand.items())
              + f": training mean stop / ideal {score:.4f}")
    # Within 0.1 % of the best training score, the lowest crossover: the most margin for
    # the actuator's lag, which the training roads cannot all show.
    low = min(sc for sc, _ in scores)
    best = min((x for x in scores if x[0] <= low * 1.001),
               key=lambda x: (x[1]["vehicle.abs_bandwidth"], x[0]))
    print("\nchosen: " + ", ".join(f"{k} = {v}" for k, v in best[1].items())
          + f" (training mean {best[0]:.4f}); shipped: target slip "
          f"{shipped.vehicle.abs_target_slip:g} ({shipped.vehicle.abs_slip}), bandwidth "
          f"{shipped.vehicle.abs_bandwidth:g}, "
          f"squeeze ramp {shipped.supervisor.squeeze_ramp:g} s")
    rig = shipped.replace_dotted(best[1])
    print(f"\nheld out: {'road':>14} {'tyre':>10} {'stop m':>8} {'ideal m':>8} {'locked m':>8} "
          f"{'ratio':>6} limited")
    for road, model in HELD_OUT:
        m = stop(rig, road, model)
        print(f"{'':10}{road:>14} {model:>10} {m['stopping_distance_m']:8.2f} "
              f"{m['ideal_stopping_distance_m']:8.2f} {m['locked_wheel_distance_m']:8.2f} "
              f"{m['stop_ratio_to_ideal']:6.3f} {m['actuator_limited']}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
