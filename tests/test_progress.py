"""Progress: on standard error for the commands that run long, silent with --quiet, never in
the JSON or CSV a command writes to standard output."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

import twostage as ts
from twostage.cli import main
from twostage.cli.parser import build_parser
from twostage.io import csv_text


def test_every_command_takes_quiet() -> None:
    parser = build_parser()
    sub = next(a for a in parser._actions if a.dest == "command")
    for name, command in sub.choices.items():  # type: ignore[union-attr]
        options = {s for a in command._actions for s in a.option_strings}
        assert {"-q", "--quiet"} <= options, name


def _log(tmp_path: Path) -> Path:
    rig = ts.RigParams()
    res = ts.simulate(rig, ts.OpenLoop.from_rig(rig),
                      ts.references.Step(initial=1250.0, final=3500.0, t_step=0.05),
                      duration=0.3)
    path = tmp_path / "step.csv"
    path.write_text(csv_text(res.columns()))
    return path


def _commands(tmp_path: Path) -> dict[str, list[str]]:
    log = _log(tmp_path)
    spec = tmp_path / "spec.toml"
    spec.write_text('[parameters]\n"piezo.wn" = { values = [1000.0, 1200.0] }\n'
                    '[scenario]\nkind = "step"\nduration = 0.2\n')
    return {
        "identify": ["identify", "--step", str(log), "--out", str(tmp_path / "idn")],
        "analyze": ["analyze", "--out", str(tmp_path / "an")],
        "tune": ["tune", "--settling-ms", "30", "--overshoot-pct", "2", "--horizons", "5"],
        "simulate abs": ["simulate", "--scenario", "abs", "--preset", "brake"],
        "sweep": ["sweep", str(spec), "--out", str(tmp_path / "sw"), "--workers", "1"],
    }


@pytest.mark.parametrize("command", ["identify", "analyze", "tune", "simulate abs", "sweep"])
@pytest.mark.heavy
def test_long_commands_report_progress_on_stderr_and_quiet_silences_it(
        tmp_path: Path, capsys: pytest.CaptureFixture[str], command: str) -> None:
    args = _commands(tmp_path)[command]
    code = main(args)
    assert code in (0, 1)  # tune: 1 when the target is infeasible, a result all the same
    out, err = capsys.readouterr()
    lines = [line for line in err.splitlines() if line.strip()]
    assert lines, f"{command}: no progress"
    assert not any(line.startswith("twostage: error") for line in lines)
    if command not in ("tune",):  # tune prints its one-line answer, the others JSON
        json.loads(out)  # the summary on stdout is JSON alone: no progress in it
    for stage in lines:
        assert stage not in out
    # --quiet: the same run, not a word of progress (the sweep resumes: nothing to say)
    if command == "sweep":
        args = [*args[:3], str(tmp_path / "sw2"), *args[4:]]
    assert main([*args, "--quiet"]) == code
    out_q, err_q = capsys.readouterr()
    # warnings are not progress: they stay (identify warns about a step alone)
    assert all(line.startswith(("twostage: warning", "twostage: note"))
               for line in err_q.splitlines()), err_q
    assert len(err_q.splitlines()) < len(lines)
    if command != "tune":
        assert json.loads(out_q).keys() == json.loads(out).keys()


def test_progress_never_enters_piped_json(tmp_path: Path,
                                          capsys: pytest.CaptureFixture[str]) -> None:
    # with --json -, the JSON alone is on stdout; progress and the summary go to stderr
    assert main(["simulate", "--scenario", "abs", "--preset", "brake", "--json", "-"]) == 0
    out, err = capsys.readouterr()
    assert json.loads(out)["scenario"]["name"] == "abs"
    assert "twostage simulate: ABS stop" in err


def test_the_sweep_bar_counts_and_gives_an_eta() -> None:
    """The sweep's and the study's bar (tqdm): nothing before the first finished chunk (an
    error before any stays alone on its line), then done/total from the resumed count, the
    rate, and elapsed<remaining (tqdm's ETA), ending in a newline."""
    import io

    from twostage.runner.engine import Progress

    stream = io.StringIO()
    bar = Progress(10, 4, stream=stream, label="sweep")
    assert stream.getvalue() == ""
    bar.update(3)
    bar.update(3)
    text = stream.getvalue()
    assert "[sweep]" in text and "10/10" in text and "runs/s" in text
    assert "<" in text.splitlines()[-1] and text.endswith("\n")


def test_counted_steps_say_k_of_n_and_an_eta(monkeypatch: pytest.MonkeyPatch) -> None:
    """compare's, size's and tune's lines: ``[k/n] text (elapsed, ETA ~mean x left)``, the
    ETA from the second step on; checked against a clock that advances 10 s per step."""
    import twostage.progress as prog

    clock = iter([0.0, 0.0, 10.0, 20.0])
    monkeypatch.setattr(prog.time, "perf_counter", lambda: next(clock))
    lines: list[str] = []
    c = prog.Counted(lines.append, 3)
    for text in ("a", "b", "c"):
        c.step(text)
    assert lines == ["[1/3] a (0.0 s)", "[2/3] b (10.0 s, ETA ~20 s)",
                     "[3/3] c (20.0 s, ETA ~10 s)"]
