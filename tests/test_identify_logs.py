"""Identification on logs the simulator did not write (issue 29): exact eq. (8) logs from a
generator of the tests' own (scipy's zero-order-hold discretisation, not the project's
plant), at 1-20 kHz, steps and square waves, in both voltage timings; mixed rasters; logs it
must refuse."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import scipy.signal

from twostage.cli import main
from twostage.errors import DataError
from twostage.ident import identify, prepare_log
from twostage.ident.fit import foh_filter, unit_response
from twostage.ident.identify import WHITENESS_MAX, lag1
from twostage.io import csv_text

#: The truth of every generated log: not the fit's default guess (1000 rad/s, 0.7), so a fit
#: that never moves cannot pass.
WN, ZETA, G, F0, BETA = 1400.0, 0.55, 3.0, 1250.0, 0.132


def eq8_log(rate: float, *, kind: str = "step", timing: str = "command", noise: float = 5.0,
            seed: int = 0, duration: float = 0.08, wn: float = WN, zeta: float = ZETA
            ) -> dict[str, np.ndarray]:
    """Exactly eq. (8) with a zero-order-hold input, ``F_k = F0 + K_F x_k`` plus white noise:
    a 0 -> 900 V step at 5 ms or a 900 / -200 V square wave of 50 Hz. ``timing``: row k holds
    the voltage commanded over [t_k, t_k+1) ("command") or the one applied over the sample
    that ended at t_k ("applied")."""
    dt = 1.0 / rate
    n = int(round(duration * rate))
    t = np.arange(n) * dt
    if kind == "step":
        v = np.where(t >= 0.005 - 1e-12, 900.0, 0.0)
    else:
        v = np.where(np.floor(t / 0.01 + 1e-9) % 2 == 1, 900.0, -200.0)
    A = np.array([[0.0, 1.0], [-wn * wn, -2.0 * zeta * wn]])
    B = np.array([[0.0], [BETA]])
    Ad, Bd, *_ = scipy.signal.cont2discrete((A, B, np.eye(2), np.zeros((2, 1))), dt,
                                            method="zoh")
    x = np.zeros((n, 2))
    x[0] = [BETA * v[0] / wn ** 2, 0.0]
    for k in range(n - 1):
        x[k + 1] = Ad @ x[k] + Bd[:, 0] * v[k]
    kf = G * wn * wn / BETA
    f = F0 + kf * x[:, 0] + noise * np.random.default_rng(seed).standard_normal(n)
    volt = v if timing == "command" else np.concatenate([[v[0]], v[:-1]])
    return {"t": t, "voltage": volt, "force": f}


def _identify(cols: dict[str, np.ndarray], **options: object):  # type: ignore[no-untyped-def]
    return identify(prepare_log(cols, source="generated"), **options)  # type: ignore[arg-type]


def _check(idn) -> None:  # type: ignore[no-untyped-def]
    # The bounds: wn within 1 %, zeta 2 %, the force per volt 1 %; a white residual
    # (lag-1 below the warning's 0.3) and no warning.
    lin = idn.linear
    assert lin.wn == pytest.approx(WN, rel=0.01)
    assert lin.zeta == pytest.approx(ZETA, rel=0.02)
    assert lin.force_per_volt == pytest.approx(G, rel=0.01)
    assert abs(lag1(lin.fitted_residual)) < WHITENESS_MAX
    assert idn.warnings == []


@pytest.mark.parametrize("rate, kind, timing", [(10_000, "step", "command"),
                                                (10_000, "step", "applied"),
                                                (1_000, "square", "command")])
def test_an_exact_eq8_log_identifies_in_either_timing(rate: float, kind: str,
                                                      timing: str) -> None:
    idn = _identify(eq8_log(rate, kind=kind, timing=timing))
    _check(idn)
    assert idn.linear.timing == timing  # the delay found, and named
    # the written noise is the log's (5 N), not a stuck fit's residual (the issue: 23.7 N);
    # 15 %: the RMS of a few hundred samples of white noise
    assert idn.rig.sensor.noise_std == pytest.approx(5.0, rel=0.15)


@pytest.mark.heavy
@pytest.mark.parametrize("rate", [1_000, 2_000, 5_000, 10_000, 20_000])
@pytest.mark.parametrize("kind", ["step", "square"])
@pytest.mark.parametrize("timing", ["command", "applied"])
def test_exact_eq8_logs_at_every_rate(rate: float, kind: str, timing: str) -> None:
    _check(_identify(eq8_log(rate, kind=kind, timing=timing)))


def test_the_timing_given_is_the_timing_used() -> None:
    cols = eq8_log(5_000, timing="command")
    told = _identify(cols, voltage_timing="command")
    assert told.linear.delay == 1.0 and told.linear.timing == "command"
    _check(told)
    # told wrong, the fit of a command log as applied is one sample early: refused, or
    # identified with a bias the right timing does not have
    try:
        wrong = _identify(cols, voltage_timing="applied")
    except DataError:
        return
    assert abs(wrong.linear.wn / WN - 1) > 5 * abs(told.linear.wn / WN - 1)


@pytest.mark.heavy
def test_the_95_percent_interval_covers_the_true_wn_on_17_of_20_seeds() -> None:
    # 95 % coverage on 20 seeds: at least 17 by the issue (the binomial's 1st percentile is
    # 16); measured 19.
    hits = 0
    for seed in range(20):
        lin = _identify(eq8_log(5_000, seed=seed)).linear
        hits += abs(lin.wn - WN) <= 1.96 * lin.stderr["wn"]
    assert hits >= 17, hits


def test_a_force_on_a_slower_raster_is_fitted_at_its_own_samples() -> None:
    # 10 kHz voltage, the force logged at 1 kHz (with its noise) and interpolated linearly
    # onto the voltage's time stamps, as an MDF4 reader does: zeta within 2 %.
    cols = eq8_log(10_000, noise=0.0)
    rng = np.random.default_rng(1)
    slow = cols["force"][::10] + 5.0 * rng.standard_normal(len(cols["t"][::10]))
    cols["force"] = np.interp(cols["t"], cols["t"][::10], slow)
    lin = _identify(cols).linear
    assert lin.zeta == pytest.approx(ZETA, rel=0.02)
    assert lin.native is not None and len(lin.native) == len(slow)


def test_the_response_is_exact_and_smooth_at_fast_rates() -> None:
    # Against scipy's own first-order-hold discretisation (cont2discrete + dlsim, another
    # algorithm) to 1e-10 of the response; and smooth in wn: a finite difference of 1.5e-8
    # (least_squares' default) points the way of a central one of 1e-5 (cosine 0.9999),
    # where ss2tf's numerator gave 0.004 at 10 kHz.
    for h in (1e-4, 1e-5, 2e-6):
        num, den = foh_filter(WN, ZETA, h)
        u = np.zeros(3000)
        u[100:] = 1.0
        Ac = np.array([[0.0, 1.0], [-WN * WN, -2.0 * ZETA * WN]])
        sysd = scipy.signal.cont2discrete((Ac, np.array([[0.0], [1.0]]), np.array([[1.0, 0.0]]),
                                           np.zeros((1, 1))), h, method="foh")
        _, ref, _ = scipy.signal.dlsim(sysd[:4] + (h,), u)
        y = scipy.signal.lfilter(num, den, u)
        assert np.max(np.abs(y - ref[:, 0])) <= 1e-10 * np.max(np.abs(ref))
    for rate in (10_000, 50_000):
        t = np.arange(int(0.04 * rate)) / rate
        u = np.repeat(np.where(t >= 0.005, 900.0, 0.0)[:-1], 10)
        u = np.concatenate([u, [900.0]])

        r = [unit_response(t, u, WN * (1 + e), ZETA, fine=10)
             for e in (0.0, 1.5e-8, 1e-5, -1e-5)]
        small = (r[1] - r[0]) / (WN * 1.5e-8)
        central = (r[2] - r[3]) / (WN * 2e-5)
        cos = small @ central / np.linalg.norm(small) / np.linalg.norm(central)
        assert cos > 0.9999, (rate, cos)


def _fopdt(rate: float = 1_000.0, seed: int = 2) -> dict[str, np.ndarray]:
    """First order (2 ms) with 5 ms of dead time, the same step, 5 N of noise."""
    cols = eq8_log(rate, noise=0.0)
    v, dt = cols["voltage"], 1.0 / rate
    a = np.exp(-dt / 2e-3)
    lag = int(round(5e-3 / dt))
    y = np.zeros(len(v))
    for k in range(1, len(v)):
        y[k] = a * y[k - 1] + (1 - a) * G * v[max(k - 1 - lag, 0)]
    cols["force"] = F0 + y + 5.0 * np.random.default_rng(seed).standard_normal(len(v))
    return cols


@pytest.mark.parametrize("case, message", [
    ("fopdt", "eq. (8) does not describe this log"),
    ("noise", "the force does not follow the voltage"),
    ("constant", "the voltage never changes"),
    ("single-level", "the voltage never changes"),
])
def test_logs_it_cannot_fit_are_refused_in_one_line(tmp_path: Path,
                                                    capsys: pytest.CaptureFixture[str],
                                                    case: str, message: str) -> None:
    n = 400
    if case == "fopdt":
        cols = _fopdt()
    elif case == "noise":
        cols = eq8_log(1_000)
        cols["force"] = F0 + 5.0 * np.random.default_rng(3).standard_normal(len(cols["t"]))
    elif case == "constant":  # the issue's: ZeroDivisionError
        cols = {"t": np.arange(n) * 1e-3, "voltage": np.zeros(n), "force": np.full(n, 1250.0)}
    else:  # one voltage level, the force noisy
        cols = {"t": np.arange(n) * 1e-3, "voltage": np.full(n, 300.0),
                "force": 2200.0 + 5.0 * np.random.default_rng(4).standard_normal(n)}
    path = tmp_path / "log.csv"
    path.write_text(csv_text({"t_s": cols["t"], "voltage_V": cols["voltage"],
                              "force_N": cols["force"]}))
    capsys.readouterr()
    assert main(["identify", "-q", "--step", str(path), "--out", str(tmp_path / "idn")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and message in err, err
    assert not (tmp_path / "idn" / "rig.toml").exists()


def test_the_identified_config_reads_back_without_a_warning(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    cols = eq8_log(2_000)
    path = tmp_path / "step.csv"
    path.write_text(csv_text({"t_s": cols["t"], "voltage_V": cols["voltage"],
                              "force_N": cols["force"]}))
    assert main(["identify", "--step", str(path), "--out", str(tmp_path / "idn")]) == 0
    err = capsys.readouterr().err
    assert "next: twostage tune --config" in err and "warning" not in err, err
    assert main(["params", "--config", str(tmp_path / "idn" / "rig.toml")]) == 0
    assert "warning" not in capsys.readouterr().err
    assert main(["identify", "-q", "--step", str(path), "--out", str(tmp_path / "q")]) == 0
    assert capsys.readouterr().err == ""
