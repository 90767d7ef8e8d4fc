"""Files: an output never destroys an input or another output; special files, links and
permissions are handled deliberately; an interrupted write never leaves a report that looks
complete."""

from __future__ import annotations

import os
import stat
import threading
from pathlib import Path

import pytest

from twostage import io
from twostage.cli import main, write_files
from twostage.errors import TwostageError

REFERENCE = "t_s,reference_kN\n0,1.25\n0.05,1.25\n0.06,3.0\n0.1,3.0\n"


@pytest.fixture
def here(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    monkeypatch.chdir(tmp_path)
    (tmp_path / "r.csv").write_text(REFERENCE)
    (tmp_path / "c.toml").write_text("[controller]\nlam = 0.001\n")
    return tmp_path


@pytest.mark.parametrize("args, text", [
    (["simulate", "--scenario", "csv", "--reference", "r.csv", "--csv", "r.csv"],
     "--csv 'r.csv' is the input --reference"),
    (["simulate", "--config", "c.toml", "--json", "c.toml"], "--json 'c.toml' is the input "
                                                             "--config"),
    (["simulate", "--csv", "x", "--json", "x"], "--csv and --json are the same file 'x'"),
    (["simulate", "--csv", "./x", "--plot", "x"], "--csv and --plot are the same file"),
    (["identify", "--step", "r.csv", "--out", "r.csv"], "--out 'r.csv' is the input --step"),
    (["identify", "--step", "r.csv", "--config", "c.toml", "--out", "c.toml"],
     "--out 'c.toml' is the input --config"),
    (["tune", "--settling-ms", "30", "--overshoot-pct", "2", "--config", "c.toml", "--json",
      "c.toml"], "--json 'c.toml' is the input --config"),
])
def test_an_output_that_is_an_input_or_another_output_is_refused(
        here: Path, args: list[str], text: str, capsys: pytest.CaptureFixture[str]) -> None:
    before = {p.name: p.read_bytes() for p in here.iterdir()}
    assert main(args) == 2
    err = capsys.readouterr().err
    assert text in err and err.count("\n") == 1, err
    assert {p.name: p.read_bytes() for p in here.iterdir()} == before  # nothing written


def test_a_hard_link_to_an_input_is_the_input(here: Path,
                                              capsys: pytest.CaptureFixture[str]) -> None:
    os.link(here / "r.csv", here / "alias.csv")
    assert main(["simulate", "--scenario", "csv", "--reference", "r.csv", "--csv",
                 "alias.csv"]) == 2
    assert "is the input --reference" in capsys.readouterr().err
    assert (here / "r.csv").read_text() == REFERENCE


def test_an_output_folder_never_overwrites_an_input_inside_it(
        here: Path, capsys: pytest.CaptureFixture[str]) -> None:
    (here / "run").mkdir()
    (here / "run" / "run.csv").write_text(REFERENCE)
    assert main(["simulate", "--scenario", "csv", "--reference", "run/run.csv", "--out",
                 "run"]) == 2
    assert "would destroy the input" in capsys.readouterr().err
    assert (here / "run" / "run.csv").read_text() == REFERENCE
    assert sorted(p.name for p in (here / "run").iterdir()) == ["run.csv"]


def test_dash_is_standard_output(here: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["simulate", "--duration", "0.02", "--t-step", "0.01", "--csv", "-"]) == 0
    out, err = capsys.readouterr()
    assert out.startswith("t_s,reference_kN,") and len(out.splitlines()) == 21
    assert '"metrics"' in err  # the summary moves out of the way, to stderr
    assert not (here / "-").exists()


def test_a_symbolic_link_is_followed_and_kept(here: Path) -> None:
    (here / "real.csv").write_text("old")
    (here / "link.csv").symlink_to(here / "real.csv")
    io.atomic_write_text(here / "link.csv", "new")
    assert (here / "link.csv").is_symlink() and (here / "real.csv").read_text() == "new"


def test_special_files_are_written_through_not_replaced(here: Path) -> None:
    fifo = here / "pipe"
    os.mkfifo(fifo)
    got: list[bytes] = []
    reader = threading.Thread(target=lambda: got.append(fifo.read_bytes()))
    reader.start()
    io.atomic_write_bytes(fifo, b"through the pipe")
    reader.join(timeout=10)
    assert got == [b"through the pipe"] and stat.S_ISFIFO(fifo.stat().st_mode)
    io.atomic_write_bytes("/dev/null", b"nothing")
    assert stat.S_ISCHR(os.stat("/dev/null").st_mode)
    with pytest.raises(TwostageError, match="it is a folder"):
        io.atomic_write_bytes(here, b"x")


@pytest.mark.parametrize("mode, umask", [(0o644, 0o077), (0o600, 0o022), (0o664, 0o002)])
def test_a_replaced_file_keeps_its_mode(here: Path, mode: int, umask: int) -> None:
    target = here / "kept.json"
    target.write_text("{}")
    target.chmod(mode)
    old = os.umask(umask)
    try:
        io.write_json(target, {"a": 1})
    finally:
        os.umask(old)
    assert stat.S_IMODE(target.stat().st_mode) == mode and '"a": 1' in target.read_text()


def test_an_interrupted_report_leaves_no_completion_marker(
        here: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """The old ``report.html`` goes first: a run interrupted while writing leaves no
    ``report.html`` beside the new files, so nothing looks complete."""
    out = here / "rep"
    write_files(out, {"a.png": b"old", "report.html": "old"}, last="report.html")
    real = io.atomic_write_bytes
    calls = []

    def interrupted(path: str | Path, data: bytes) -> Path:
        calls.append(Path(path).name)
        if len(calls) == 2:
            raise KeyboardInterrupt
        return real(path, data)

    monkeypatch.setattr(io, "atomic_write_bytes", interrupted)
    with pytest.raises(KeyboardInterrupt):
        write_files(out, {"a.png": b"new", "b.png": b"new", "report.html": "new"},
                    last="report.html")
    assert not (out / "report.html").exists() and (out / "a.png").read_bytes() == b"new"


def test_the_temporaries_of_a_killed_write_are_removed_by_the_next(here: Path) -> None:
    out = here / "rep"
    out.mkdir()
    (out / ".report.html.0123abcd.part").write_text("half")
    (out / ".notes.part").write_text("not ours")  # not the writer's pattern: kept
    write_files(out, {"report.html": "whole"}, last="report.html")
    assert sorted(p.name for p in out.iterdir()) == [".notes.part", "report.html"]
