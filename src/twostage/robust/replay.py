"""One row of a robustness study, again, through ``twostage simulate``.

:func:`replay_files` turns a row of ``robustness.parquet`` into ``nominal.toml`` (the set's
``[rig]``: what the controller is designed from), ``true.toml`` (the sampled values: the
rig simulated) and the ``twostage simulate`` arguments that run the row's controller on
its scenario with its seed -- the same numbers as the row's (``twostage robustness
--replay ID``; tested to 1e-9).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from ..errors import ParameterError
from ..sim import scenario as scn
from .study import scenario_table
from .uncertainty import UncertaintySet


def dotted_toml(values: Mapping[str, Any], header: str = "") -> str:
    """Dotted keys as TOML tables; floats in their shortest round-trip form (exact)."""
    sections: dict[str, list[str]] = {}
    for key, v in values.items():
        *path, name = key.split(".")
        text = repr(float(v)) if isinstance(v, float) else repr(v) if isinstance(v, (int, bool)) \
            else f'"{v}"'
        if isinstance(v, bool):
            text = "true" if v else "false"
        sections.setdefault(".".join(path), []).append(f"{name} = {text}")
    lines = [f"# {line}" for line in header.splitlines()]
    for section, items in sections.items():
        lines += ["", f"[{section}]", *items]
    return "\n".join(lines) + "\n"


def scenario_args(uset: UncertaintySet, scenario: str) -> list[str]:
    """The ``twostage simulate`` options of a scenario of the set (the scenario model's
    :func:`~twostage.sim.scenario.simulate_args` of its table, made explicit)."""
    return scn.simulate_args(scn.resolve(scenario_table(uset, scenario), uset.nominal()))


def replay_files(uset: UncertaintySet, row: Mapping[str, Any]) -> tuple[dict[str, str],
                                                                         list[str]]:
    """(``nominal.toml`` and ``true.toml`` texts, the simulate arguments without the config
    paths) of a row of ``robustness.parquet``."""
    missing = [k for k in ("controller", "scenario", "seed", *uset.keys) if k not in row]
    if missing:
        raise ParameterError(f"the row lacks {missing}: not a row of this set's study")
    values = {k: row[k] for k in uset.keys}
    ints = {p.key for p in uset.parameters if p.integer}
    typed = {k: int(round(v)) if k in ints else float(v) for k, v in values.items()}
    files = {
        "nominal.toml": dotted_toml(uset.base, f"the nominal rig of set {uset.name!r}: the "
                                                "controller's model"),
        "true.toml": dotted_toml(typed, f"the true rig of row {row['id']} (sample "
                                        f"{row['sample']}) of set {uset.name!r}"),
    }
    args = ["simulate", *scenario_args(uset, row["scenario"]), "--controller",
            str(row["controller"]), "--seed", str(int(row["seed"]))]
    return files, args
