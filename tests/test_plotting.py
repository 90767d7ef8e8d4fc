"""Figures: built with the object API, the backend untouched, inline in a notebook."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import twostage as ts
from twostage.plotting import ResultFigure, to_png
from twostage.sim.references import Step

NOTEBOOK = Path(__file__).resolve().parents[1] / "examples" / "quickstart.ipynb"


def test_result_plots_are_figures_that_render_to_png(rig: ts.RigParams) -> None:
    res = ts.simulate(rig, ts.MPC.from_rig(rig), Step(initial=1250.0, final=3500.0,
                                                      t_step=0.01), duration=0.05)
    fig = res.plot()
    assert isinstance(fig, ResultFigure)
    for png in (to_png(fig), fig._repr_png_()):
        assert png.startswith(b"\x89PNG\r\n\x1a\n") and len(png) > 1000


def test_plotting_leaves_the_backend_and_pyplot_alone() -> None:
    """In a fresh interpreter: building and saving every kind of figure neither selects a
    backend nor imports pyplot, so the user's own figures behave as without twostage."""
    code = (
        "import sys, matplotlib\n"
        "before = dict.__getitem__(matplotlib.rcParams, 'backend')\n"
        "import twostage as ts\n"
        "from twostage.plotting import to_png\n"
        "from twostage.sim.references import Step\n"
        "rig = ts.RigParams()\n"
        "res = ts.simulate(rig, ts.MPC.from_rig(rig), Step(initial=1250.0, final=3500.0,"
        " t_step=0.01), duration=0.05)\n"
        "eng = ts.simulate_engagement(rig, 4000.0, hold_time=0.0, release=False)\n"
        "to_png(res.plot()); to_png(eng.plot())\n"
        "after = dict.__getitem__(matplotlib.rcParams, 'backend')\n"
        "assert after is before or after == before, (before, after)\n"
        "assert 'matplotlib.pyplot' not in sys.modules\n"
        "print('ok')\n")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 0 and proc.stdout.strip() == "ok", proc.stderr


@pytest.mark.heavy
def test_notebook_shows_the_result_plot_inline_and_then_pyplot() -> None:
    """examples/quickstart.ipynb, executed: ``res.plot()`` displays as a PNG although pyplot
    was never imported, a later ``plt.plot`` still displays, the backend is still inline."""
    import nbclient  # the test extra brings nbclient, nbformat and ipykernel
    import nbformat

    nb = nbformat.read(NOTEBOOK, as_version=4)
    nbclient.NotebookClient(nb, timeout=120, kernel_name="python3").execute()
    code = [c for c in nb.cells if c.cell_type == "code"]
    assert [o["data"]["text/plain"] for o in code[0].outputs] == [
        repr(round(ts.simulate(ts.RigParams(), ts.MPC.from_rig(ts.RigParams()),
                               ts.references.Sine(mean=3e3, amplitude=1e3, freq=10.0),
                               duration=0.3).metrics()["rms_error_pct"], 2))]

    def pngs(cell) -> list[str]:  # type: ignore[no-untyped-def]
        return [o["data"]["image/png"] for o in cell.outputs if "image/png" in o.get("data", {})]

    assert len(pngs(code[1])) == 1  # res.plot(), inline, once
    assert len(pngs(code[2])) == 1  # the user's own pyplot figure
    assert "matplotlib_inline" in code[3].outputs[0]["data"]["text/plain"]


@pytest.mark.parametrize("suffix, magic", [(".png", b"\x89PNG\r\n\x1a\n"), (".pdf", b"%PDF-"),
                                           (".svg", b"<?xml")])
def test_plot_is_written_in_the_format_of_its_suffix(tmp_path: Path, suffix: str,
                                                     magic: bytes) -> None:
    """Issue 33: ``--plot run.pdf`` and ``run.svg`` wrote PNG bytes. Each file now starts
    with its own format's signature (PNG's eight bytes, ``%PDF-``, an XML declaration with an
    ``<svg`` element), checked without matplotlib."""
    from twostage.cli import main

    out = tmp_path / f"run{suffix}"
    assert main(["simulate", "--duration-s", "0.1", "--plot", str(out), "-q"]) == 0
    data = out.read_bytes()
    assert data.startswith(magic)
    if suffix == ".svg":
        assert b"<svg" in data[:2000]


def test_an_unknown_plot_suffix_is_refused_before_the_run(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from twostage.cli import main

    assert main(["simulate", "--plot", str(tmp_path / "run.jpg")]) == 2
    err = capsys.readouterr().err
    assert "--plot" in err and ".png, .pdf, .svg" in err and "'.jpg'" in err
    assert not list(tmp_path.iterdir())


def test_every_plot_function_and_method_takes_ax() -> None:
    """Issue 33, point 7: every public plot function of twostage.plotting, and every
    result's ``plot()``, takes ``ax=`` (a caller's axes to draw on)."""
    import inspect

    from twostage import plotting
    from twostage.sim.engage import EngagementResult
    from twostage.vehicle.abs import ABSResult
    from twostage.vehicle.launch import LaunchResult

    helpers = {"ResultFigure", "new_figure", "figure_bytes", "FIGURE_FORMATS", "to_png"}
    functions = [getattr(plotting, n) for n in plotting.__all__ if n not in helpers]
    assert len(functions) == 17  # the figures listed in twostage.plotting.__all__
    methods = [ts.SimResult.plot, EngagementResult.plot, ABSResult.plot, LaunchResult.plot]
    for f in functions + methods:
        assert "ax" in inspect.signature(f).parameters, f.__qualname__


def test_a_plot_draws_on_the_callers_axes(rig: ts.RigParams) -> None:
    """A run's plot on the caller's two axes of their own figure: the lines land there (the
    force line's data is the run's, in kN), the figure returned is theirs, and a wrong
    number of axes is a ValueError naming ``ax`` and what it accepts."""
    from matplotlib.figure import Figure

    res = ts.simulate(rig, ts.MPC.from_rig(rig), Step(initial=1250.0, final=3500.0),
                      duration=0.05)
    mine = Figure()
    axes = mine.subplots(1, 3)
    assert res.plot(ax=axes[1:]) is mine
    force = [ln for ln in axes[1].get_lines() if ln.get_label() == "force"][0]
    np.testing.assert_array_equal(force.get_ydata(), res.force / 1e3)
    assert axes[0].get_lines() == [] and len(axes[2].get_lines()) == 2
    with pytest.raises(ValueError, match=r"ax: this plot draws 2 panels .* got 3"):
        res.plot(ax=axes)


def test_the_bode_plot_is_in_dB_over_the_loops_own_range() -> None:
    """The Bode magnitude is 20 log10 |L| (checked against the analysis' own |L| at each
    plotted frequency), from the decade below the gain crossover's decade (114 rad/s =
    18.2 Hz on the paper's rig -> 1 Hz) to the Nyquist frequency 500 Hz, with 0 dB marked."""
    from twostage.analysis import analyze
    from twostage.plotting import loop_bode

    a = analyze(ts.RigParams())
    fig = loop_bode(a)
    mag, phase = fig.axes[0], fig.axes[1]
    assert mag.get_ylabel() == "magnitude [dB]"
    assert mag.get_xlim() == pytest.approx((1.0, 500.0))
    line = [ln for ln in mag.get_lines() if ln.get_label() == "|L|"][0]
    f, db = line.get_xdata(), line.get_ydata()
    c = a.columns()
    keep = (c["freq_hz"] >= 1.0) & (c["freq_hz"] <= 500.0)
    np.testing.assert_allclose(f, c["freq_hz"][keep])
    np.testing.assert_allclose(db, 20 * np.log10(c["loop_mag"][keep]), rtol=1e-12)
    assert f.min() >= 1.0 and phase.get_xlim() == mag.get_xlim()


def test_the_class_panels_end_at_the_run_and_coinciding_lines_stay_visible() -> None:
    """The class panels end at the run's end (the last sample plus its step: 0.1 s here, so
    the end has its tick) and their force axis fits the window drawn; lines that coincide
    (two stiffnesses giving the same detection delay) differ in line style and marker."""
    from twostage.plotting import class_tracking, engagement_grid

    rig = ts.RigParams()
    res = ts.simulate(rig, ts.MPC.from_rig(rig), Step(initial=1250.0, final=3500.0,
                                                      t_step=0.05), duration=0.4)
    fig = class_tracking({"clutch": res}, title="t")
    ax = fig.axes[0]
    assert ax.get_xlim() == pytest.approx((0.1, 0.4))
    shown = res.force[res.t >= 0.1 - 1e-12] / 1e3
    lo, hi = ax.get_ylim()
    assert lo >= min(shown.min(), 1.25) - 0.2 and hi <= max(shown.max(), 3.5) + 0.2
    rows = [{"gap_mm": g, "stiffness_scale": s, "preload_kN": 1.25, "preload_target_kN": 1.25,
             "detection_delay_s": 2e-3, "engagement_time_s": 0.2}
            for s in (0.7, 1.0, 1.3) for g in (2.0, 3.0)]
    lines = engagement_grid(rows, title="t").axes[1].get_lines()[:3]
    assert len({ln.get_linestyle() for ln in lines}) == 3
    assert len({ln.get_markersize() for ln in lines}) == 3
