"""The tables of docs/robustness.md, from a finished study's summary.json.

    twostage robustness --out twostage-robustness        # the shipped default set
    python scripts/robustness_tables.py twostage-robustness

Prints the claim table (each claim's fraction of the samples with its Wilson 95 %
interval, per controller), the percentiles of the headline metrics, and the worst cases
(the search's value and the re-simulated one).

    python scripts/robustness_tables.py --compare BEFORE AFTER [--controller NAME ...]
        [--preload-tolerance-pct P]

compares two finished studies claim by claim (each cell: holds/of and its Wilson 95 %
interval), every claim judged again from the rows of ``robustness.parquet`` with the
specs of the AFTER study (or the preload tolerance given): a study made at another spec is
scored at the same one.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

PANELS = (("step", "settling_time_s", 1e3, "ms"), ("step", "overshoot_pct", 1.0, "%"),
          ("sine1", "rms_error_pct", 1.0, "%"), ("sine10", "rms_error_pct", 1.0, "%"),
          ("engage", "preload_error_pct", 1.0, "%"))


def cell(v: dict | None) -> str:  # type: ignore[type-arg]
    """``holds/of (lo-hi %)``: a claim's count and its Wilson 95 % interval, or "-"."""
    if v is None:
        return "-"
    lo, hi = v["wilson95"]
    return f"{v['holds']}/{v['of']} ({100 * lo:.0f}-{100 * hi:.0f} %)"


def rejudged(folder: Path, specs: dict, controllers: list[str]) -> dict:  # type: ignore[type-arg]
    """controller -> claim -> {holds, of, wilson95}: the study's rows judged at ``specs``."""
    from types import SimpleNamespace

    import pyarrow.parquet as pq

    from twostage.robust.claims import claim_table

    rows = pq.read_table(folder / "robustness.parquet").to_pylist()
    for r in rows:  # NaN is a metric that does not apply (None), as the study writes it
        for k, v in r.items():
            if isinstance(v, float) and v != v:
                r[k] = None
    uset = SimpleNamespace(controllers=controllers, specs=specs)
    return claim_table(uset, rows)  # type: ignore[arg-type]


def compare(before: Path, after: Path, controllers: list[str] | None,
            preload_tolerance: float | None) -> None:
    """The claim table of two studies side by side, judged at the same specs."""
    a = json.loads((after / "summary.json").read_text())
    specs = dict(a["specs"])
    if preload_tolerance is not None:
        specs["preload_tolerance_pct"] = preload_tolerance
    ctl = controllers or a["controllers"]
    tables = {name: rejudged(folder, specs, ctl) for name, folder in (("before", before),
                                                                      ("after", after))}
    print(f"specs: {specs}\n")
    print("| claim | " + " | ".join(f"{w}: {c}" for w in tables for c in ctl) + " |")
    print("| --- |" + " --- |" * (2 * len(ctl)))
    claims = list(next(iter(tables["after"].values())))
    for claim in claims:
        cells = [cell(table.get(c, {}).get(claim)) for table in tables.values() for c in ctl]
        print(f"| `{claim}` | " + " | ".join(cells) + " |")


def _finished(folder: Path) -> None:
    """Exit with one line unless ``folder`` holds a finished study's summary.json."""
    if not (folder / "summary.json").is_file():
        raise SystemExit(f"robustness_tables.py: {folder}: no summary.json (not a finished "
                         "study: run twostage robustness --out DIR to the end first)")


def main() -> None:
    if len(sys.argv) > 1 and sys.argv[1] == "--compare":
        import argparse

        parser = argparse.ArgumentParser(prog="robustness_tables.py --compare")
        parser.add_argument("before", type=Path)
        parser.add_argument("after", type=Path)
        parser.add_argument("--controller", nargs="+")
        parser.add_argument("--preload-tolerance-pct", type=float)
        args = parser.parse_args(sys.argv[2:])
        _finished(args.before)
        _finished(args.after)
        compare(args.before, args.after, args.controller, args.preload_tolerance_pct)
        return
    folder = Path(sys.argv[1] if len(sys.argv) > 1 else "twostage-robustness")
    _finished(folder)
    data = json.loads((folder / "summary.json").read_text())
    ctl = data["controllers"]
    print(f"{data['samples']} samples, {data['rows']} rows, best: {data['best_controller']}\n")
    claims = list(next(iter(data["claims"].values())))
    print("| claim | " + " | ".join(ctl) + " |")
    print("| --- |" + " --- |" * len(ctl))
    for claim in claims:
        cells = [cell(data["claims"][c].get(claim)) for c in ctl]
        print(f"| `{claim}` | " + " | ".join(cells) + " |")
    print("\n| metric | " + " | ".join(ctl) + " |")
    print("| --- |" + " --- |" * len(ctl))
    for scenario, metric, scale, unit in PANELS:
        cells = []
        for c in ctl:
            m = data["metrics"][c].get(scenario, {}).get(metric)
            if m is None or m["p50"] is None:
                cells.append("-")
                continue
            miss = f", {m['missing']} missing" if m["missing"] else ""
            cells.append(f"{scale * m['p50']:.3g} / {scale * m['p95']:.3g} / "
                         f"{scale * m['worst']:.3g}{miss}")
        print(f"| {scenario} {metric} [{unit}] p50 / p95 / worst | " + " | ".join(cells) + " |")
    worst = data.get("worst_case")
    if worst:
        print("\n| controller | objective | found | re-simulated | combination |")
        print("| --- | --- | --- | --- | --- |")
        for c, per in worst.items():
            for obj, w in per.items():
                combo = ", ".join(f"{k.split('.')[-1]} {w['values'][k]:.4g}" for k in w["searched"])
                print(f"| {c} | {obj} | {w['found']:.4g} | {w['resimulated']:.4g} | {combo} |")


if __name__ == "__main__":
    main()
