"""The engagement across the production envelope: both presets, the force squeeze (the
default) against the paper's voltage squeeze, at the envelope's corners.

    python scripts/envelope.py [--preset clutch brake brake-front] [--docs]

Every run is ``twostage simulate --scenario engage`` with the supervisor built from the
preset (the nominal rig) and the corner as the true rig; the table gives the fault (or
"-"), the preload error against the planned preload and the apply time (command to the
target +-2 % for good). ``--docs`` writes the output into ``docs/engagement.md``'s
``<!-- envelope -->`` block (atomically); ``tests/test_envelope.py`` checks that the block
is what :func:`tables` gives.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))

import twostage as ts  # noqa: E402
from twostage.control.supervisor import PAPER_STRATEGY  # noqa: E402
from twostage.presets import RIG_PRESETS, rig_from_preset  # noqa: E402

#: The corners: the issue's cases (winding -40, 25, 80, 125 degC; screw mu 0.08, 0.20),
#: their combinations, the low supply (0.75 of the nominal) and the sensing chain's ends.
CORNERS: tuple[tuple[str, dict[str, float]], ...] = (
    ("nominal (25 degC, mu 0.15)", {}),
    ("winding -40 degC", {"thermal.winding_temperature": -40.0}),
    ("winding 80 degC", {"thermal.winding_temperature": 80.0}),
    ("winding 125 degC", {"thermal.winding_temperature": 125.0}),
    ("screw mu 0.08", {"screw.friction_coefficient": 0.08}),
    ("screw mu 0.20", {"screw.friction_coefficient": 0.20}),
    ("-40 degC, mu 0.08", {"thermal.winding_temperature": -40.0,
                           "screw.friction_coefficient": 0.08}),
    ("125 degC, mu 0.20", {"thermal.winding_temperature": 125.0,
                           "screw.friction_coefficient": 0.20}),
    ("supply x 0.75", {"supply": 0.75}),
    ("125 degC, mu 0.20, supply x 0.75", {"thermal.winding_temperature": 125.0,
                                          "screw.friction_coefficient": 0.20, "supply": 0.75}),
    ("I/O delay 1 sample", {"timing.io_delay": 1.0}),
    ("load cell 150 Hz", {"sensor.bandwidth": 150.0}),
    ("load-cell offset +100 N", {"sensor.offset": 100.0}),
)


def run(preset: str, corner: dict[str, float], paper: bool) -> dict[str, object]:
    """One engagement to the preset's target on the corner's true rig."""
    nominal = rig_from_preset(preset)
    if paper:
        nominal = nominal.replace_dotted(PAPER_STRATEGY)
    over = dict(corner)
    if "supply" in over:
        over["motor.supply_voltage"] = nominal.motor.supply_voltage * over.pop("supply")
    eng = ts.simulate_engagement(nominal, nominal.experiments.engage_target,
                                 plant_rig=nominal.replace_dotted(over), hold_time=0.3)
    return eng.metrics()


def cell(m: dict[str, object]) -> str:
    if m["fault"] is not None:
        return f"`{m['fault']}`"
    err, apply = m["preload_error_pct"], m["apply_time_s"]
    return f"{err:+.1f} %, {apply:.3f} s" if apply is not None else f"{err:+.1f} %, -"


DOC = Path(__file__).resolve().parents[1] / "docs" / "engagement.md"
BEGIN, END = "<!-- envelope -->", "<!-- /envelope -->"


def tables(presets: tuple[str, ...] = tuple(RIG_PRESETS)) -> str:
    """The markdown tables, one per preset."""
    lines: list[str] = []
    for preset in presets:
        lines += [f"`--preset {preset}`:", "",
                  "| true rig | force squeeze (default) | paper's voltage squeeze |",
                  "| --- | --- | --- |"]
        lines += [f"| {name} | {cell(run(preset, corner, False))} | "
                  f"{cell(run(preset, corner, True))} |" for name, corner in CORNERS]
        lines.append("")
    return "\n".join(lines).rstrip("\n") + "\n"


def write_docs(text: str, path: Path = DOC) -> None:
    """Replace the block between :data:`BEGIN` and :data:`END` of ``path`` (atomically)."""
    import os

    doc = path.read_text(encoding="utf-8")
    a, b = doc.index(BEGIN) + len(BEGIN), doc.index(END)
    tmp = path.with_suffix(".md.tmp")
    tmp.write_text(doc[:a] + "\n" + text + doc[b:], encoding="utf-8")
    os.replace(tmp, path)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--preset", nargs="+", default=list(RIG_PRESETS),
                        choices=list(RIG_PRESETS))
    parser.add_argument("--docs", action="store_true",
                        help="write the tables into docs/engagement.md")
    args = parser.parse_args(argv)
    text = tables(tuple(args.preset))
    print(text, end="")
    if args.docs:
        write_docs(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
