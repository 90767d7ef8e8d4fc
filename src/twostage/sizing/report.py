"""The files of ``twostage size``: ``designs.json``, ``design-<k>.toml``, ``report.html``."""

from __future__ import annotations

from typing import Any

from .._version import __version__
from ..io import json_text
from ..params import dumps_toml
from .search import CONSTRAINTS, CORNERS, Design, SizingResult


def _design_row(k: int, d: Design, v: dict[str, Any]) -> dict[str, Any]:
    return {
        "k": k, "name": d.name, "config": f"design-{k}.toml", "parts": d.parts(),
        "apply_time_s": v["apply_time_s"], "mass_kg": d.mass, "energy_J": v["energy_J"],
        "apply_time_estimate_s": d.apply_estimate, "statics": d.statics, "runs": v["runs"],
    }


def summary(res: SizingResult) -> dict[str, Any]:
    """The ``designs.json`` document."""
    s = res.spec
    return {
        "twostage_version": __version__,
        "spec": {"clamp_kN": s.clamp / 1e3, "apply_time_s": s.apply_time,
                 "gap_mm": [g * 1e3 for g in s.gaps], "supply_V": s.supply},
        "feasible": res.feasible,
        "binding": list(res.binding),
        "reasons": list(res.reasons),
        "searched": res.searched,
        "constraints": dict(CONSTRAINTS),
        "passes": res.passes,
        "corners": [{"name": name, "gap": where, "true_rig": over}
                    for name, where, over in CORNERS],
        "objectives": {"apply_time_s": "worst over the gaps and the envelope's corners, "
                                       "simulated", "mass_kg":
                       "motor + gear + screw and nut + stack + amplifier (a proxy)",
                       "energy_J": "motor supply energy (middle gap) + 1/2 C U^2 of the stack"},
        "designs": [_design_row(k, d, v) for k, (d, v) in enumerate(res.designs, start=1)],
        "verified": [{"name": d.name, "ok": v["ok"], "problems": v["problems"],
                      "rejected_by": v["rejected_by"],
                      "apply_time_s": v["apply_time_s"], "mass_kg": d.mass,
                      "energy_J": v["energy_J"]} for d, v in res.verified],
    }


def design_toml(k: int, d: Design, res: SizingResult) -> str:
    """A whole parameter set (usable as ``--config``), headed by what it is."""
    s = res.spec
    head = (f"# twostage size design {k}: {d.name}\n"
            f"# for {s.clamp / 1e3:g} kN within {s.apply_time:g} s over gaps "
            f"{s.gaps[0] * 1e3:g}-{s.gaps[1] * 1e3:g} mm on {s.supply:g} V (twostage "
            f"{__version__}); use as: twostage simulate --config design-{k}.toml --scenario "
            f"engage --target-force-kN {s.clamp / 1e3:g}\n")
    return head + dumps_toml(d.rig)


def pareto_figure(res: SizingResult) -> Any:
    """Apply time against mass: every verified design, the Pareto set marked, energy as
    colour."""
    from ..plotting import new_figure

    fig = new_figure(7.5, 4.2)
    ax = fig.subplots()
    ok = [(d, v) for d, v in res.verified if v["ok"]]
    bad = [(d, v) for d, v in res.verified if not v["ok"] and v["apply_time_s"] is not None]
    if bad:
        ax.scatter([d.mass for d, _ in bad], [v["apply_time_s"] for _, v in bad], marker="x",
                   color="0.6", label="failed verification")
    if ok:
        sc = ax.scatter([d.mass for d, _ in ok], [v["apply_time_s"] for _, v in ok],
                        c=[v["energy_J"] for _, v in ok], cmap="viridis", s=22,
                        label="verified")
        fig.colorbar(sc, ax=ax, label="energy per engagement [J]")
    for k, (d, v) in enumerate(res.designs, start=1):
        ax.scatter([d.mass], [v["apply_time_s"]], s=90, facecolors="none", edgecolors="r")
        ax.annotate(str(k), (d.mass, v["apply_time_s"]), fontsize=7, xytext=(4, 3),
                    textcoords="offset points")
    ax.axhline(res.spec.apply_time, color="k", ls="--", lw=1, label="apply-time target")
    ax.set_xlabel("mass proxy [kg]")
    ax.set_ylabel("apply time, worst gap [s]")
    ax.set_title(f"{res.spec.clamp / 1e3:g} kN: Pareto set (circled) of the verified designs",
                 fontsize=10)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8, loc="best")
    return fig


def render(res: SizingResult) -> dict[str, bytes | str]:
    """Every file of ``twostage size --out DIR``."""
    from ..htmlpage import img, page
    from ..htmlpage import render as render_template
    from ..plotting import to_png

    doc = summary(res)
    files: dict[str, bytes | str] = {"designs.json": json_text(doc)}
    for k, (d, _) in enumerate(res.designs, start=1):
        files[f"design-{k}.toml"] = design_toml(k, d, res)
    s = res.spec
    gaps = sorted({s.gaps[0] * 1e3, sum(s.gaps) * 500, s.gaps[1] * 1e3})
    png = img(to_png(pareto_figure(res)), "Pareto plot") if res.verified else ""
    files["report.html"] = page("twostage size", render_template(
        "size.html.j2", spec=s, feasible=res.feasible, designs=doc["designs"],
        gaps=[f"{x:g}" for x in gaps], reasons=list(res.reasons), pareto_png=png,
        searched=res.searched,
        constraints=[(k, text, res.passes.get(k, 0)) for k, text in CONSTRAINTS]))
    return files
