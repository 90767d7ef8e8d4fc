"""The command line: contracts (options, columns, JSON keys), errors, atomic writes."""

from __future__ import annotations

import csv
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import twostage as ts
from twostage.cli import main
from twostage.control.catalog import NAMES
from twostage.experiments.application import APPLIED

METRIC_NAMES = {"settling_time_s", "overshoot_pct", "steady_state_error_kN", "rms_error_kN",
                "rms_error_pct", "max_error_kN", "hysteresis_width_pct"}


def _read_csv(path: Path) -> dict[str, np.ndarray]:
    with open(path, newline="") as fh:
        rows = list(csv.reader(fh))
    return {name: np.array([float(r[i]) for r in rows[1:]]) for i, name in enumerate(rows[0])}


def test_params_prints_a_loadable_full_set(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["params"]) == 0
    assert ts.loads_toml(capsys.readouterr().out) == ts.RigParams()


def test_simulate_writes_contract_columns_and_keys(tmp_path: Path) -> None:
    out_csv, out_json = tmp_path / "run.csv", tmp_path / "run.json"
    code = main(["simulate", "--scenario", "sine", "--freq", "10", "--lam", "0.0005",
                 "--horizon", "10", "--hysteresis", "prandtl-ishlinskii", "--plant",
                 "hysteretic", "--controller", "mpc", "--duration", "0.3", "--seed", "3",
                 "--csv", str(out_csv), "--json", str(out_json)])
    assert code == 0
    cols = _read_csv(out_csv)
    assert {"t_s", "reference_kN", "force_kN", "voltage_V"} <= set(cols)
    assert len(cols["t_s"]) == 300
    data = json.loads(out_json.read_text())
    assert METRIC_NAMES <= set(data["metrics"])
    model = data["model"]
    for key in ("A", "B", "C", "output_offset_kN", "sample_time_s", "horizon", "lam",
                "u_min_V", "u_max_V"):
        assert key in model
    assert model["lam"] == 0.0005 and model["horizon"] == 10
    assert data["rig"]["hysteresis"]["model"] == "prandtl-ishlinskii"


def test_json_model_block_re_derives_the_controller(tmp_path: Path) -> None:
    """From the JSON alone, an independent MPC (rollout + least squares) gives the voltages."""
    out_csv, out_json = tmp_path / "run.csv", tmp_path / "run.json"
    assert main(["simulate", "--scenario", "step", "--plant", "linear", "--lam", "0.001",
                 "--horizon", "8", "--duration", "0.1", "--csv", str(out_csv),
                 "--json", str(out_json)]) == 0
    m = json.loads(out_json.read_text())["model"]
    cols = _read_csv(out_csv)
    A, B, C = np.array(m["A"]), np.array(m["B"]), np.array(m["C"])
    N, lam, off = m["horizon"], m["lam"], m["output_offset_kN"]
    r = cols["reference_kN"]
    r = np.concatenate([r, np.full(N, r[-1])])  # the step holds its final value

    def predict(x, u_prev, d, du):  # type: ignore[no-untyped-def]
        ys, u = [], u_prev
        for step in du:
            u += step
            x = A @ x + B * u + d
            ys.append(C @ x + off)
        return np.array(ys)

    x, x_prev, u_prev = np.zeros(2), None, 0.0
    for k in range(len(cols["t_s"])):
        d = np.zeros(2) if x_prev is None else x - A @ x_prev - B * u_prev  # eq. (23)
        base = predict(x, u_prev, d, np.zeros(N))
        G = np.column_stack([predict(x, u_prev, d, e) - base for e in np.eye(N)])
        M = np.vstack([G, np.sqrt(lam) * np.eye(N)])
        du = np.linalg.lstsq(M, np.concatenate([r[k + 1:k + 1 + N] - base, np.zeros(N)]),
                             rcond=None)[0]
        u = float(np.clip(u_prev + du[0], m["u_min_V"], m["u_max_V"]))
        # CSV numbers carry 10 significant digits: 1e-5 V on a few hundred volts.
        assert u == pytest.approx(cols["voltage_V"][k], abs=1e-5)
        x_prev, u_prev, x = x, u, A @ x + B * u


def test_reference_from_csv(tmp_path: Path) -> None:
    ref = tmp_path / "ref.csv"
    ref.write_text("t_s,reference_kN\n0,1.25\n0.05,1.25\n0.06,3.0\n0.3,3.0\n")
    out = tmp_path / "out.json"
    assert main(["simulate", "--scenario", "csv", "--reference", str(ref), "--json",
                 str(out)]) == 0
    assert json.loads(out.read_text())["scenario"]["duration_s"] == pytest.approx(0.3)


@pytest.mark.parametrize("content, message", [
    ("t_s,force\n0,1\n1,2\n", "no column 'reference_kN'"),
    ("t_s,reference_kN\n0,1\n0.1,abc\n", "row 3: not a number"),
    ("t_s,reference_kN\n0,1\n0.1,nan\n", "NaN or infinite"),
    ("t_s,reference_kN\n0,1\n0,2\n", "time must increase"),
    ("t_s,reference_kN\n0,1\n", "at least two"),
])
def test_bad_reference_csv_gives_clear_error(tmp_path: Path, content: str, message: str,
                                             capsys: pytest.CaptureFixture[str]) -> None:
    ref = tmp_path / "ref.csv"
    ref.write_text(content)
    assert main(["simulate", "--scenario", "csv", "--reference", str(ref)]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1 and "Traceback" not in err


def test_bad_config_gives_one_line_error(tmp_path: Path,
                                         capsys: pytest.CaptureFixture[str]) -> None:
    cfg = tmp_path / "rig.toml"
    cfg.write_text("[controller]\nlam = -1\n")
    assert main(["simulate", "--config", str(cfg)]) == 2
    err = capsys.readouterr().err
    assert "controller.lam = -1 is out of range: accepted [1e-12, 1e+06]" in err


def test_bad_option_values_are_told_in_the_options_terms(
        capsys: pytest.CaptureFixture[str]) -> None:
    """The library checks the value; the message names the option as typed, its value in
    the option's unit and the library's range converted to it."""
    for args, text in (
            (["--lam", "0"], "--lam = 0.0 is out of range: accepted [1e-12, 1e+06] "
                             "(controller.lam)"),
            (["--scenario", "sine", "--freq", "-1"], "--freq = -1.0 is out of range: accepted "
                                                    "(0, inf) Hz"),
            (["--scenario", "sine", "--freq-hz", "-1"], "--freq-hz = -1.0 is out of range"),
            (["--duration", "0"], "--duration = 0.0 is out of range: accepted [0.002, 2000] s"),
            (["--duration-s", "0"], "--duration-s = 0.0 is out of range"),
            (["--scenario", "engage", "--target-force-kN", "4", "--gap-mm", "200"],
             "--gap-mm = 200.0 is out of range: accepted [0.01, 100] mm (load.gap)"),
            (["--config", "/nonexistent/rig.toml"], "cannot read")):
        assert main(["simulate", *args]) == 2
        err = capsys.readouterr().err
        assert text in err and err.count("\n") == 1 and "Traceback" not in err, err


def test_an_error_in_the_config_file_is_not_blamed_on_an_option(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    cfg = tmp_path / "rig.toml"
    cfg.write_text("[controller]\nhorizon = 0\n")
    assert main(["simulate", "--config", str(cfg), "--horizon", "5"]) == 2
    assert "controller.horizon = 0 is out of range" in capsys.readouterr().err


@pytest.mark.parametrize("args, text", [
    (["--scenario", "sine", "--final-kN", "3"], "--final-kN applies to --scenario step or ramp"),
    (["--scenario", "step", "--freq", "5"], "--freq applies to --scenario sine or square"),
    (["--scenario", "step", "--mean-kN", "3"], "--mean-kN applies to --scenario sine only"),
    (["--controller", "open-loop", "--lam", "1e-3"],
     "--lam does not apply to --controller open-loop"),
    (["--controller", "pid", "--horizon", "5"], "--horizon does not apply to --controller pid"),
    (["--hold-s", "1"], "--hold-s applies to --scenario engage only"),
    (["--release"], "--release applies to --scenario engage only"),
    (["--scenario", "step", "--target-force-kN", "4"],
     "--target-force-kN applies to --scenario engage only"),
    (["--reference", "r.csv"], "--reference applies to --scenario csv only"),
    (["--scenario", "engage", "--target-force-kN", "4", "--controller", "open-loop"],
     "--controller open-loop does not apply to --scenario engage"),
])
def test_options_that_cannot_act_are_refused(args: list[str], text: str,
                                             capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["simulate", *args]) == 2
    err = capsys.readouterr().err
    assert text in err and err.count("\n") == 1, err


@pytest.mark.parametrize("command", ["params", "simulate", "compare", "tune", "sweep", "size",
                                     "analyze",
                                     "export-c", "identify", "reproduce", "robustness"])
def test_every_subcommand_prints_its_help(command: str,
                                          capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as done:
        main([command, "--help"])
    assert done.value.code == 0
    out = capsys.readouterr().out
    assert out.startswith(f"usage: twostage {command}") and "--" in out
    assert "%(" not in out  # no argparse internals in the text


def test_one_scheme_of_option_names_and_the_earlier_names_still_work(
        tmp_path: Path) -> None:
    """--duration-s/--duration and --freq-hz/--freq are one option; tune --kind and
    export-c --constrained are --controller by their earlier names."""
    runs = {}
    for name, args in (("new", ["--duration-s", "0.1", "--freq-hz", "5"]),
                       ("old", ["--duration", "0.1", "--freq", "5"])):
        out = tmp_path / f"{name}.csv"
        assert main(["simulate", "--scenario", "sine", *args, "--csv", str(out)]) == 0
        runs[name] = out.read_text()
    assert runs["new"] == runs["old"]
    for args in (["--controller", "constrained-mpc"], ["--constrained"]):
        assert main(["export-c", "--out", str(tmp_path / args[-1]), *args]) == 0
    new, old = tmp_path / "constrained-mpc", tmp_path / "--constrained"
    assert (new / "twostage_mpc_data.h").read_text() == (old / "twostage_mpc_data.h").read_text()


@pytest.mark.parametrize("name", sorted(NAMES))
def test_simulate_runs_every_controller_of_the_catalog(tmp_path: Path, name: str) -> None:
    out = tmp_path / "run"
    assert main(["simulate", "--controller", name, "--duration", "0.06", "--t-step", "0.01",
                 "--out", str(out)]) == 0
    data = json.loads((out / "run.json").read_text())
    assert data["scenario"]["controller"] == name
    cols = _read_csv(out / "run.csv")
    assert len(cols["t_s"]) == 60 and np.all(np.isfinite(cols["voltage_V"]))
    assert (out / "run.png").read_bytes().startswith(b"\x89PNG")


@pytest.mark.heavy
def test_compare_runs_a_chosen_subset(tmp_path: Path) -> None:
    out = tmp_path / "cmp"
    assert main(["compare", "--controller", "mpc", "pid", "--scenario", "step", "sine10",
                 "--no-tune", "--no-application", "--out", str(out)]) == 0
    rows = (out / "compare.csv").read_text().splitlines()
    assert len(rows) == 1 + 2 * 2 * 2  # controllers x scenarios x noise conditions
    data = json.loads((out / "compare.json").read_text())
    assert data["best_10hz"]["controller"] in ("paper MPC", "PID") and "tune" not in data
    assert (out / "compare.html").stat().st_size > 1000
    # issue 33: no constrained MPC ran, so the verdict says so instead of "violations: 0"
    html = (out / "compare.html").read_text()
    assert "no constrained MPC ran" in html and "constraint violations over" not in html


def test_config_drives_simulate(tmp_path: Path) -> None:
    cfg = tmp_path / "rig.toml"
    cfg.write_text('[controller]\nlam = 0.001\nhorizon = 12\n[load]\npreload = "1.5 kN"\n')
    out = tmp_path / "o.json"
    assert main(["simulate", "--config", str(cfg), "--json", str(out), "--duration",
                 "0.1"]) == 0
    model = json.loads(out.read_text())["model"]
    assert (model["lam"], model["horizon"], model["output_offset_kN"]) == (0.001, 12, 1.5)


def test_interrupted_write_leaves_no_file(tmp_path: Path, monkeypatch: pytest.MonkeyPatch
                                          ) -> None:
    from twostage import io

    target = tmp_path / "result.json"

    def boom(src: str, dst: str) -> None:
        raise KeyboardInterrupt

    monkeypatch.setattr(os, "replace", boom)
    with pytest.raises(KeyboardInterrupt):
        io.write_json(target, {"a": 1})
    assert list(tmp_path.iterdir()) == []


@pytest.mark.heavy
def test_reproduce_writes_complete_report(reproduction: tuple[Path, str]) -> None:
    out, stderr = reproduction
    # progress is shown: every paper run in one process; in a pool, each part as it
    # finishes with the count of parts (k/n) and an ETA until the last
    one = os.cpu_count() == 1
    parts = 4 + len(APPLIED)
    assert ("[14/14]" if one else f"[0/{parts} parts] running in worker processes") in stderr
    if not one:
        done = [line for line in stderr.splitlines() if " done at " in line]
        assert [line.split("]")[0] + "]" for line in done] == [
            f"[{k}/{parts} parts]" for k in range(1, parts + 1)]
        assert all(", ETA ~" in line for line in done[:-1]) and "ETA" not in done[-1]
        assert any(" paper done at " in line for line in done)
    html = (out / "report.html").read_text()
    for number in range(8, 17):
        assert f"Fig. {number}:" in html
        assert (out / "figures" / f"fig{number:02d}.png").stat().st_size > 1000
    assert html.count("<b>Paper:</b>") == 10  # nine figures and the slew-rate scan
    data = json.loads((out / "metrics.json").read_text())
    assert METRIC_NAMES <= set(data["runs"]["step_lam0.0005"]["metrics"])
    assert len(list((out / "runs").glob("fig*.csv")) + list((out / "runs").glob("s*.csv"))) == 14
    # Every checked claim has its numbers on the rig and on the realistic rig; Fig. 16 is
    # judged at 10 Hz, Fig. 12 on its transients, and the slew scan says Fig. 8 and 10 differ.
    claims = {c["figure"]: c for c in data["claims"]}
    for c in claims.values():
        if c["agrees"] is not None:
            assert c["realistic_agrees"] is not None and any(ch.isdigit()
                                                             for ch in c["realistic_check"])
    assert claims["16"]["check"].startswith("at 10 Hz, lambda = 0.0005")
    assert "transient (first period) RMS error" in claims["12"]["check"]
    assert claims["8+10"]["agrees"] is False and len(data["slew_scan"]) == 6
    # The two-stage part: the timeline, the grid and every fault case.
    assert "Full engagement: RELEASED -> 4 kN -> RELEASED" in html
    for name in ("engage_timeline", "engage_grid", "engage_fault"):
        assert (out / "figures" / f"{name}.png").stat().st_size > 1000
    engagement = data["engagement"]
    assert engagement["timeline"]["final_phase"] == "RELEASED"
    assert len(engagement["grid"]) == 9 and engagement["grid_check"]["agrees"]
    assert {k: v["fault"] for k, v in engagement["faults"].items()} == {
        k: k for k in engagement["faults"]}
    assert all(v["safe_state"] for v in engagement["faults"].values())
    # The comparison: the paper's MPC is the reference row; the targets hold.
    assert "Beyond the paper: every controller on the same rig" in html
    comparison = data["comparison"]
    assert comparison["agrees"] and comparison["best_10hz"]["ratio"] >= 3.0
    assert comparison["constrained_violations"] == 0
    assert comparison["tune"]["meets"]
    rows = (out / "compare.csv").read_text().splitlines()
    assert rows[0].startswith("controller,scenario,noise,rms_error_pct")
    assert sum(line.split(",")[0] == "paper MPC" for line in rows) == 12  # 6 scenarios x 2
    # The actuator classes: the brake's 1 Hz and 10 Hz tracking beside the clutch's, at
    # each one's own levels (9.5 +- 2 kN against 3 +- 1 kN), and one engagement each.
    assert "id='classes'" in html and (out / "figures" / "classes_sine10.png").exists()
    presets = {r["preset"]: r for r in data["classes"]["presets"]}
    assert set(presets) == {"clutch", "brake", "brake-front"}
    assert (presets["brake"]["sine_mean_kN"], presets["brake"]["sine_amplitude_kN"]) == (9.5, 2)
    assert (presets["brake-front"]["sine_mean_kN"],
            presets["brake-front"]["sine_amplitude_kN"]) == (24.4, 2)
    for name in ("brake", "brake-front"):  # both the clutch's force phase scaled x2
        for key in ("sine1_rms_error_pct", "sine10_rms_error_pct"):
            assert presets[name][key] == pytest.approx(presets["clutch"][key], rel=1e-9)
    assert presets["brake"]["engage_fault"] is None and presets["brake"]["engage_target_kN"] == 10
    assert presets["brake-front"]["engage_fault"] is None
    assert presets["brake-front"]["engage_target_kN"] == 25
    # The application: every controller's ABS stops and launch, between the physical limits.
    assert "id='application'" in html
    app = data["application"]
    dry = [r for r in app["abs"] if r["road"] == "dry"]
    assert len(dry) == 8 and all(r["fault"] is None for r in app["abs"])
    assert all(r["ideal_stopping_distance_m"] <= r["stopping_distance_m"]
               < r["locked_wheel_distance_m"] for r in dry)
    assert len(app["launch"]) == 8 and not any(r["engine_stalled"] for r in app["launch"])
    assert not list(out.rglob("*.part"))


@pytest.mark.parametrize("args, kind", [
    (["--scenario", "square", "--freq", "5", "--low-kN", "2", "--high-kN", "3.5"], "square"),
    (["--scenario", "ramp", "--final-kN", "4", "--ramp-s", "0.1"], "ramp"),
    (["--scenario", "step", "--controller", "open-loop", "--hysteresis", "none"], "step"),
])
def test_other_scenarios_run(tmp_path: Path, args: list[str], kind: str) -> None:
    out_csv = tmp_path / "o.csv"
    assert main(["simulate", *args, "--csv", str(out_csv)]) == 0
    cols = _read_csv(out_csv)
    assert np.all(np.isfinite(cols["force_kN"]))
    if kind == "square":  # the reference alternates between the two levels
        assert set(np.round(cols["reference_kN"], 9)) == {2.0, 3.5}
    if kind == "ramp":  # ends at the final level, reached by the force too
        assert cols["reference_kN"][-1] == pytest.approx(4.0)
        assert cols["force_kN"][-1] == pytest.approx(4.0, abs=0.02)
    if kind == "step":  # open loop without hysteresis: static gain exact, offset-free
        assert cols["force_kN"][-1] == pytest.approx(3.5, abs=0.02)


def test_params_smoke() -> None:
    """The one real subprocess run of ``params``."""
    proc = subprocess.run([sys.executable, "-m", "twostage.cli", "params"], capture_output=True,
                          text=True, timeout=120)
    assert proc.returncode == 0 and ts.loads_toml(proc.stdout) == ts.RigParams()


@pytest.mark.heavy
def test_compare_smoke(tmp_path: Path) -> None:
    """The one real subprocess run of ``compare`` (one controller, one scenario)."""
    proc = subprocess.run([sys.executable, "-m", "twostage.cli", "compare", "--controller",
                           "mpc", "--scenario", "step", "--no-tune", "--no-application",
                           "--out", str(tmp_path)],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert len((tmp_path / "compare.csv").read_text().splitlines()) == 1 + 2


def test_sweep_workers_are_checked_by_the_library(tmp_path: Path,
                                                  capsys: pytest.CaptureFixture[str]) -> None:
    spec = tmp_path / "spec.toml"
    spec.write_text('[parameters]\n"piezo.wn" = { values = [1000.0] }\n[scenario]\nkind = "step"\n')
    assert main(["sweep", str(spec), "--out", str(tmp_path / "o"), "--workers", "0"]) == 2
    err = capsys.readouterr().err
    assert "--workers = 0 is out of range: accepted integers in [1, inf)" in err


@pytest.mark.parametrize("umask", [0o022, 0o077, 0o002])
def test_outputs_are_created_with_the_users_umask(tmp_path: Path, umask: int) -> None:
    """Every file a command writes has the mode a new file gets under the umask (0o666
    masked), not the temporary writer's 0600."""
    old = os.umask(umask)
    try:
        assert main(["simulate", "--duration", "0.02", "--t-step", "0.01", "--out",
                     str(tmp_path / "run")]) == 0
    finally:
        os.umask(old)
    for f in (tmp_path / "run").iterdir():
        assert f.stat().st_mode & 0o777 == 0o666 & ~umask, f


def test_json_model_block_has_no_mpc_design_for_a_pid(tmp_path: Path) -> None:
    """Issue 33: ``simulate --json`` showed the MPC's horizon and lambda for the PID. A
    controller without them (the catalog entry says --lam and --horizon cannot act) gets
    null; the paper's MPC its own N and lambda (the defaults, 10 and 5e-4)."""
    out = tmp_path / "run.json"
    for name, expected in (("pid", (None, None)), ("mpc", (10, 5e-4))):
        assert main(["simulate", "--controller", name, "--duration-s", "0.1", "--json",
                     str(out), "-q"]) == 0
        model = json.loads(out.read_text())["model"]
        assert (model["horizon"], model["lam"]) == expected, name
