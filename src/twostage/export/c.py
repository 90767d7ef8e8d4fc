"""Export the paper's MPC (and the constrained MPC) as a dependency-free C99 module.

The C is real C files, shipped with the package in ``twostage/export/csrc/`` and the
same for every export: ``twostage_mpc.h`` (the interface), ``twostage_mpc.c`` (the
step, and the constrained variant's QP solver) and ``main.c`` (an example that
replays a CSV). Only the design's data is generated: ``twostage_mpc_data.h`` holds
the sizes, the few switches that vary (``TSMPC_CONSTRAINED``, the real type) and the
law's coefficients as ``const`` tables, every number printed with 17 significant
digits (round-trip precision for double) -- the way TinyMPC and OSQP generate code.

:func:`export_c` returns the four files as text (``{name: text}``); the CLI writes
them. The output is deterministic (no dates, no paths): exporting twice gives
identical files. Every number comes from the one
:class:`~twostage.control.law.ControlLaw` the Python controllers run.

The unconstrained module is eq. (21)-(23) with saturation, exactly as
:class:`twostage.control.MPC` computes it. The constrained module
(``constrained=True``) is :class:`twostage.control.predictive.PredictiveMPC` with the
paper's estimate: the unconstrained optimum of all N moves, checked against the
voltage and slew bounds, and when a bound is active a small dense primal active-set QP
solver (Nocedal & Wright, Algorithm 16.3) on the same QP, with its workspace in the
controller's state.
"""

from __future__ import annotations

from importlib import resources
from typing import Any

import numpy as np

from .._version import __version__
from ..control.law import ControlLaw
from ..errors import ParameterError
from ..linear import ForceModel
from ..params import RigParams

#: The files copied unchanged from ``twostage/export/csrc/``.
STATIC_FILES = ("twostage_mpc.h", "twostage_mpc.c", "main.c")
#: The generated file.
DATA_FILE = "twostage_mpc_data.h"
#: The longest horizon of a constrained export. Its QP is dense: the workspace in the
#: state is (2N)^2 reals (N = 100: 0.3 MB) and an active-set iteration costs O(N^3)
#: (``benchmarks/bench_export_c.py`` measures it); the paper's export takes every
#: horizon the configuration accepts.
MAX_CONSTRAINED_HORIZON = 100
#: Active-set iterations of the constrained export's QP before it falls back.
QP_MAX_ITER = 200


#: The throughput the worst-case time assumes: a desktop core's multiply-adds per second
#: (a 200 MHz microcontroller is 10-50x slower: scale by your target's).
ASSUMED_MADDS_PER_S = 1e9


def worst_case_madds(horizon: int) -> float:
    """The most multiply-adds one constrained step can take: :data:`QP_MAX_ITER` iterations,
    each a dense elimination of the (2N)-dimensional KKT system (``(2N)^3 / 3``) plus its
    assembly and the constraint scan (``O(N^2)``)."""
    n = 2 * horizon
    return QP_MAX_ITER * (n ** 3 / 3 + 3 * n * n)


def worst_case_warning(law: ControlLaw) -> str | None:
    """A warning when the constrained step's worst case may not fit the sample time."""
    seconds = worst_case_madds(law.horizon) / ASSUMED_MADDS_PER_S
    if seconds <= law.dt:
        return None
    return (f"the constrained export's worst case (horizon {law.horizon}: {QP_MAX_ITER} QP "
            f"iterations, {worst_case_madds(law.horizon):.3g} multiply-adds) takes about "
            f"{1e3 * seconds:.3g} ms at {ASSUMED_MADDS_PER_S:.0e} per second, more than the "
            f"{1e3 * law.dt:g} ms sample time; typical steps are far shorter (warm-started, "
            "benchmarks/bench_export_c.py measures them): measure on your target, or lower "
            "--horizon")


def _num(v: float) -> str:
    """A C literal with round-trip precision."""
    text = f"{float(v):.17g}"
    if "e" not in text and "." not in text and "inf" not in text and "nan" not in text:
        text += ".0"
    return text


def _table(name: str, values: Any, comment: str) -> str:
    """``static const tsmpc_real name[..] = {...};`` with its comment (a scalar for 0-d)."""
    a = np.asarray(values, dtype=float)
    if a.ndim == 0:
        return f"/* {comment} */\nstatic const tsmpc_real {name} = {_num(float(a))};\n"
    if a.ndim == 1:
        body = ", ".join(_num(v) for v in a)
        return f"/* {comment} */\nstatic const tsmpc_real {name}[{a.shape[0]}] = {{{body}}};\n"
    rows = ",\n    ".join("{" + ", ".join(_num(v) for v in row) + "}" for row in a)
    return (f"/* {comment} */\nstatic const tsmpc_real {name}[{a.shape[0]}][{a.shape[1]}] = {{\n"
            f"    {rows}}};\n")


def static_source(name: str) -> str:
    """The text of one of :data:`STATIC_FILES`, as shipped with the package."""
    return resources.files("twostage.export").joinpath("csrc", name).read_text(encoding="utf-8")


def data_header(law: ControlLaw, *, rig: RigParams, constrained: bool, float32: bool) -> str:
    """``twostage_mpc_data.h``: the design's sizes, switches and tables, from ``law``."""
    model = law.model
    what = ("the constrained MPC (voltage and slew bounds as a QP)" if constrained
            else "the paper's MPC (eq. 9-23, saturated)")
    slew = "" if law.slew_rate is None else f", slew rate {law.slew_rate:g} V/s"
    lines = [
        f"/* {DATA_FILE} -- the data of {what}, exported by twostage {__version__}.",
        " *",
        " * Generated by `twostage export-c`; do not edit. Regenerate from the same configuration",
        " * and options to get the same file byte for byte. twostage_mpc.h documents the",
        " * interface; every table below is an attribute of twostage.control.law.ControlLaw.",
        " *",
        f" * Design: horizon N = {law.horizon}, lam = {law.lam:.17g} (kN^2/V^2), sample time "
        f"{model.dt:.17g} s,",
        f" * voltage range [{law.u_min:g}, {law.u_max:g}] V{slew}; force per displacement "
        f"{rig.force_per_displacement:.17g} N/m,",
        f" * preload {rig.load.preload:.17g} N (the state y_meas is formed with these two).",
        " */",
        "#ifndef TWOSTAGE_MPC_DATA_H",
        "#define TWOSTAGE_MPC_DATA_H",
        "",
        f"#define TSMPC_HORIZON {law.horizon}  /* N, the prediction horizon */",
        "#define TSMPC_NY 2  /* length of y_meas: x [m], x' [m/s] */",
        f"#define TSMPC_SAMPLE_TIME_S {_num(model.dt)}  /* T [s] */",
        f"#define TSMPC_U_MIN_V {_num(law.u_min)}",
        f"#define TSMPC_U_MAX_V {_num(law.u_max)}",
        f"#define TSMPC_FORCE_PER_DISPLACEMENT {_num(rig.force_per_displacement)}  /* K_F [N/m] */",
        f"#define TSMPC_PRELOAD_N {_num(rig.load.preload)}  /* [N] */",
        f"#define TSMPC_CONSTRAINED {int(constrained)}  /* 1: voltage and slew bounds solved as a "
        "QP */",
    ]
    if constrained:
        lines += [f"#define TSMPC_SLEW_STEP_V {_num(min(law.du_max, 1e30))}  /* largest |dU| "
                  "per sample [V] */",
                  f"#define TSMPC_QP_MAX_ITER {QP_MAX_ITER}  /* active-set iterations before "
                  "the fallback */",
                  f"#define TSMPC_WORST_CASE_MADDS {_num(worst_case_madds(law.horizon))}  /* "
                  "multiply-adds of the slowest possible step */"]
    lines += ["", f"typedef {'float' if float32 else 'double'} tsmpc_real;", "",
              "#endif /* TWOSTAGE_MPC_DATA_H */", "",
              "#if defined(TSMPC_DATA_TABLES) && !defined(TWOSTAGE_MPC_DATA_TABLES)",
              "#define TWOSTAGE_MPC_DATA_TABLES  /* the tables: in twostage_mpc.c only */", ""]
    tables = [_table("TSMPC_U_MIN", law.u_min, "saturation [V]"),
              _table("TSMPC_U_MAX", law.u_max, "saturation [V]")]
    if not constrained:
        tables += [
            _table("TSMPC_GAIN", law.gain, "gain: first row of (H'H + lam I)^-1 H', eq. (21) "
                                           "[V/kN]"),
            _table("TSMPC_OFFSET", law.offset, "offset: sum(gain) y0, the reference offset [V]"),
            _table("TSMPC_K_Z", law.k_z, "k_z = gain P: on Z = [x, x', U_{k-1}] (first step, "
                                         "d = 0)"),
            _table("TSMPC_K_X", law.k_x, "k_x = k_z[:2] + k_d: on X_k"),
            _table("TSMPC_K_U", law.k_u, "k_u = k_z[2] - k_d B: on U_{k-1}"),
            _table("TSMPC_K_PREV", law.k_prev, "k_prev = k_d A: on X_{k-1}"),
        ]
    else:
        tables += [
            _table("TSMPC_MOVES", law.moves, "moves: the unconstrained optimum of all N moves "
                                             "(eq. 21), columns r_1..r_N [kN], x, x', U_{k-1}, "
                                             "d0, d1, 1 -> dU [V]"),
            _table("TSMPC_HESSIAN", law.hessian, "hessian: the QP's 2 (H'H + lam I) "
                                                 "[kN^2/V^2]"),
            _table("TSMPC_A", model.A, "A of eq. (9)"),
            _table("TSMPC_B", model.B, "B of eq. (9) [m/V, m/(V s)]"),
            _table("TSMPC_SLEW_STEP", min(law.du_max, 1e30), "the largest move per sample: "
                                                            "slew rate x T [V]"),
        ]
    return "\n".join(lines) + "\n" + "\n".join(tables) + "\n#endif /* TSMPC_DATA_TABLES */\n"


def export_c(rig: RigParams, *, lam: float | None = None, horizon: int | None = None,
             float32: bool = False, constrained: bool = False) -> dict[str, str]:
    """The C files of the rig's MPC: ``twostage_mpc.h``, ``twostage_mpc.c``, ``main.c``
    (copied) and ``twostage_mpc_data.h`` (generated), as ``{name: text}``.

    ``constrained`` exports the constrained MPC (voltage and slew bounds, the QP; horizons
    up to :data:`MAX_CONSTRAINED_HORIZON`); otherwise the paper's MPC (eq. 21-23,
    clipped). ``float32`` computes in ``float``.

    Parameters
    ----------
    rig : RigParams
        The nominal rig.
    lam : float, optional
        Lambda of eq. (19) [kN^2/V^2]; default ``rig.controller.lam``.
    horizon : int, optional
        N; default ``rig.controller.horizon``.
    float32 : bool
        Compute in ``float`` (the paper's MPC only).
    constrained : bool
        The constrained MPC instead of the paper's.
    """
    if float32 and constrained:
        raise ParameterError("--float32 with --constrained: the embedded QP needs double "
                             "precision (its active set is decided to 1e-12); export the "
                             "constrained MPC in double, or the paper's MPC in float32")
    law = ControlLaw.from_rig(rig, lam=lam, horizon=horizon, slew=constrained)
    if constrained and law.horizon > MAX_CONSTRAINED_HORIZON:
        raise ParameterError(
            f"horizon = {law.horizon} is out of range for a constrained export: accepted "
            f"[1, {MAX_CONSTRAINED_HORIZON}] (its dense QP keeps (2N)^2 reals in the state and "
            "costs O(N^3) per iteration); the paper's export takes any horizon")
    files = {name: static_source(name) for name in STATIC_FILES}
    files[DATA_FILE] = data_header(law, rig=rig, constrained=constrained, float32=float32)
    return files


def model_summary(rig: RigParams) -> dict[str, Any]:
    """What the exported code was designed for (for ``export.json``)."""
    return {**ForceModel.from_rig(rig).summary(),
            "force_per_displacement_N_per_m": rig.force_per_displacement,
            "preload_N": rig.load.preload}
