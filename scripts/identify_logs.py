"""Identification on logs the simulator did not write (issue 29), the figures printed.

    python scripts/identify_logs.py

The logs are the tests' own exact eq. (8) generator (tests/test_identify_logs.py: scipy's
zero-order-hold discretisation, not the project's plant; wn 1400 rad/s, zeta 0.55, 3 N/V,
5 N of noise). Prints the error of wn, zeta and the force per volt at 1-20 kHz for steps and
square waves in both voltage timings (with the delay found), the coverage of the 95 %
interval of wn over 20 noise seeds, a force on a 1 kHz raster interpolated onto a 10 kHz
voltage, and what the refused logs are told. docs/identification.md quotes it.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

root = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(root / "src"))
sys.path.insert(0, str(root / "tests"))

from test_identify_logs import F0, WN, ZETA, G, _fopdt, eq8_log  # noqa: E402

from twostage.errors import DataError  # noqa: E402
from twostage.ident import identify, prepare_log  # noqa: E402
from twostage.ident.identify import lag1  # noqa: E402


def fit(cols: dict[str, np.ndarray]):  # type: ignore[no-untyped-def]
    return identify(prepare_log(cols, source="generated"))


def main() -> int:
    print("| rate | log | timing | wn | zeta | force per volt | delay found [samples] | "
          "lag-1 | warnings |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for rate in (1_000, 2_000, 5_000, 10_000, 20_000):
        for kind in ("step", "square"):
            for timing in ("command", "applied"):
                idn = fit(eq8_log(rate, kind=kind, timing=timing))
                lin = idn.linear
                print(f"| {rate / 1e3:g} kHz | {kind} | {timing} | "
                      f"{100 * (lin.wn / WN - 1):+.2f} % | {100 * (lin.zeta / ZETA - 1):+.2f} % | "
                      f"{100 * (lin.force_per_volt / G - 1):+.2f} % | {lin.delay:g} "
                      f"({lin.timing}) | {lag1(lin.fitted_residual):+.2f} | "
                      f"{len(idn.warnings)} |")
    hits = 0
    for seed in range(20):
        lin = fit(eq8_log(5_000, seed=seed)).linear
        hits += abs(lin.wn - WN) <= 1.96 * lin.stderr["wn"]
    print(f"\n95 % interval of wn over 20 seeds (5 kHz step, command timing): contains the "
          f"truth on {hits} of 20")
    cols = eq8_log(10_000, noise=0.0)
    slow = cols["force"][::10] + 5.0 * np.random.default_rng(1).standard_normal(
        len(cols["t"][::10]))
    cols["force"] = np.interp(cols["t"], cols["t"][::10], slow)
    lin = fit(cols).linear
    print(f"10 kHz voltage, force at 1 kHz interpolated: zeta {100 * (lin.zeta / ZETA - 1):+.2f} "
          f"%, wn {100 * (lin.wn / WN - 1):+.2f} %, fitted at {len(lin.native)} native samples")
    n = 400
    noisy = eq8_log(1_000)
    noisy["force"] = F0 + 5.0 * np.random.default_rng(3).standard_normal(len(noisy["t"]))
    for name, cols in (("first order + 5 ms dead time", _fopdt()), ("pure noise", noisy),
                       ("constant", {"t": np.arange(n) * 1e-3, "voltage": np.zeros(n),
                                     "force": np.full(n, 1250.0)})):
        try:
            fit(cols)
            print(f"{name}: identified (not refused)")
        except DataError as exc:
            print(f"{name}: refused: {exc}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
