"""FMI 2.0 co-simulation FMUs of the controller and the force-phase plant (``twostage
export-fmu``).

An FMU is a zip file: ``modelDescription.xml`` (every variable with its unit and
description), ``sources/`` (the C of a source FMU: the FMI glue, the model, the FMI 2.0
standard headers) and ``binaries/<platform>/twostage_<what>.so`` built from those sources
with the system's C compiler (``$CC``, else cc, gcc or clang). The C is shipped with the package
(``twostage/export/csrc/fmu/``); only the data headers are generated, every number with 17
significant digits, so the same options give the same sources (and the same archive: sorted
entries, fixed dates). The GUID is a hash of the sources and the variables.

- ``controller``: :func:`twostage.export.export_c`'s MPC behind the FMI interface, with the
  simulator's state estimate (the force in, kN): :func:`controller_variables`.
- ``plant``: :class:`twostage.plant.HystereticPlant` in C -- amplifier rails and slew
  limit, Bouc-Wen, Prandtl-Ishlinskii or no hysteresis, eq. (8) with its exact
  first-order-hold integration, the linear output map: :func:`plant_variables`. Its
  one-substep map (``Phi_h``, ``g0``, ``g1``) comes from the same matrix exponential as
  the Python plant's.

``docs/fmi.md`` shows how to import them and a complete FMPy closed loop.
"""

from __future__ import annotations

import hashlib
import io
import platform
import subprocess
import sys
import tempfile
import uuid
import zipfile
from importlib import resources
from pathlib import Path
from xml.sax.saxutils import escape

import numpy as np

from .. import __version__
from ..control.law import ControlLaw
from ..errors import ParameterError, TwostageError
from ..params import RigParams
from .c import export_c

#: What ``--what`` builds.
KINDS = ("controller", "plant", "actuator")
#: FMI 2.0 standard headers shipped in ``csrc/fmi2`` (2-clause BSD, Modelica Association).
FMI2_HEADERS = ("fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h")
#: Units of the variables, as FMI base units (kg, m, s, A exponents and a factor).
UNITS: dict[str, dict[str, float]] = {
    "V": {"kg": 1, "m": 2, "s": -3, "A": -1},
    "kN": {"kg": 1, "m": 1, "s": -2, "factor": 1000.0},
    "m": {"m": 1},
    "m/s": {"m": 1, "s": -1},
}


class FMUBuildError(TwostageError):
    """The system's C compiler could not build the FMU's binary (its output attached)."""


def _real(name: str, vr: int, causality: str, unit: str, description: str,
          start: float | None = None, variability: str = "continuous",
          initial: str | None = None) -> dict[str, object]:
    return {"name": name, "vr": vr, "causality": causality, "unit": unit, "type": "Real",
            "description": description, "start": start, "variability": variability,
            "initial": initial}


def controller_variables(horizon: int) -> list[dict[str, object]]:
    """The controller FMU's variables (value references as ``fmu_controller.c`` has them).

    Parameters
    ----------
    horizon : int
        N, the preview's length.
    """
    out = [_real("force_measured_kN", 0, "input", "kN",
                 "the load cell's reading at the step's start t_k (the total force)",
                 start=0.0)]
    out += [_real(f"r_{i}_kN", 1 + i, "input", "kN",
                  f"the reference force for sample k+{i + 1} (the preview; total force)",
                  start=0.0) for i in range(horizon)]
    out.append(_real("u_V", 1000, "output", "V",
                     "U_k, the stack voltage to hold over [t_k, t_k + T]; apply it over the "
                     "same step", variability="discrete", initial="exact", start=0.0))
    out.append({"name": "status", "vr": 1001, "causality": "output", "type": "Integer",
                "unit": None, "variability": "discrete", "initial": "exact", "start": 0,
                "description": "0 ok; 1 a non-finite input (U_k held); 2 the QP did not "
                               "converge (a clipped, feasible move)"})
    return out


def plant_variables(rig: RigParams) -> list[dict[str, object]]:
    """The plant FMU's variables (value references as ``fmu_plant.c`` has them).

    Parameters
    ----------
    rig : RigParams
        The simulated rig (the force output's start value is its preload).
    """
    return [
    _real("u_V", 0, "input", "V", "the voltage command, held over the step (clipped to the "
          "rails, slew-limited by the amplifier)", start=0.0),
    _real("force_kN", 1, "output", "kN", "the clamp force F = preload + K_F x",
          initial="exact", start=rig.load.preload / 1e3),
    _real("x_m", 2, "output", "m", "the state x of eq. (8) (stack displacement-equivalent)",
          initial="exact", start=0.0),
    _real("xdot_m_per_s", 3, "output", "m/s", "its rate x'", initial="exact", start=0.0),
    _real("voltage_applied_V", 4, "output", "V",
          "the amplifier's output, the voltage on the stack", initial="exact", start=0.0),
    ]


def _num(v: float) -> str:
    return repr(float(v))


def _source(name: str) -> str:
    return resources.files("twostage.export").joinpath("csrc", name).read_text(encoding="utf-8")


def plant_support(rig: RigParams) -> None:
    """Refuse what the plant FMU does not model, naming the key and what it accepts."""
    h = rig.hysteresis
    if h.model not in ("bouc-wen", "prandtl-ishlinskii", "none"):
        raise ParameterError(f"hysteresis.model = {h.model!r}: the plant FMU models "
                             "'bouc-wen', 'prandtl-ishlinskii' or 'none'")
    if h.model == "prandtl-ishlinskii" and h.prandtl_ishlinskii.rate_coefficient != 0.0:
        raise ParameterError("hysteresis.prandtl_ishlinskii.rate_coefficient = "
                             f"{h.prandtl_ishlinskii.rate_coefficient!r}: the plant FMU models "
                             "the rate-independent operator only (accepted: 0)")
    if h.creep.gamma != 0.0:
        raise ParameterError(f"hysteresis.creep.gamma = {h.creep.gamma!r}: the plant FMU has "
                             "no creep (accepted: 0)")
    if rig.load.force_law != "linear":
        raise ParameterError(f"load.force_law = {rig.load.force_law!r}: the plant FMU has the "
                             "linear output map only (accepted: 'linear')")


def plant_data(rig: RigParams, guid: str) -> str:
    """``fmu_plant_data.h``: the plant's numbers."""
    import scipy.linalg

    from ..hysteresis import make_hysteresis
    from ..linear import continuous_matrices

    plant_support(rig)
    p = rig.piezo
    dt, n = rig.controller.dt, rig.simulation.substeps
    h = dt / n
    Ac, Bc = continuous_matrices(p.wn, p.zeta, p.beta)
    M = np.zeros((4, 4))  # the first-order hold over one substep, as plant.piezo.foh_kernel
    M[:2, :2], M[:2, 2], M[2, 3] = Ac, Bc, 1.0
    E = scipy.linalg.expm(M * h)
    phi, g_u, g_du = E[:2, :2], E[:2, 2], E[:2, 3] / h
    g0, g1 = g_u - g_du, g_du
    ideal = not rig.amplifier.enabled
    op = make_hysteresis(rig)
    kind = {"none": 0, "bouc-wen": 1, "prandtl-ishlinskii": 2}[rig.hysteresis.model]
    lines = [
        "/* fmu_plant_data.h -- generated by twostage " + __version__ + " (export-fmu --what "
        "plant): the rig's force-phase plant. Do not edit; export again. */",
        "#ifndef FMU_PLANT_DATA_H", "#define FMU_PLANT_DATA_H", "",
        f'#define MODEL_GUID "{guid}"',
        f"#define PLANT_SAMPLE_TIME_S {_num(dt)}  /* T [s] */",
        f"#define PLANT_SUBSTEPS {n}  /* integration substeps per sample */",
        f"#define PLANT_SUBSTEP_S {_num(h)}  /* T / substeps [s] */",
        f"#define PLANT_IDEAL_AMPLIFIER {int(ideal)}",
        f"#define PLANT_SLEW_V_PER_S {_num(0.0 if ideal else rig.slew_rate)}",
        f"#define PLANT_U_MIN_V {_num(p.u_min)}", f"#define PLANT_U_MAX_V {_num(p.u_max)}",
        f"#define PLANT_PRELOAD_N {_num(rig.load.preload)}",
        f"#define PLANT_KF {_num(rig.force_per_displacement)}  /* K_F [N/m] */",
        f"#define PLANT_HYSTERESIS {kind}  /* 0 none, 1 Bouc-Wen, 2 Prandtl-Ishlinskii */",
        "/* one substep of eq. (8) with a first-order-hold input: "
        "x+ = PHI x + G0 u_j + G1 u_(j+1) */",
        "static const double PLANT_PHI[2][2] = {{" + f"{_num(phi[0, 0])}, {_num(phi[0, 1])}"
        + "}, {" + f"{_num(phi[1, 0])}, {_num(phi[1, 1])}" + "}};",
        f"static const double PLANT_G0[2] = {{{_num(g0[0])}, {_num(g0[1])}}};",
        f"static const double PLANT_G1[2] = {{{_num(g1[0])}, {_num(g1[1])}}};",
    ]
    if kind == 1:
        bw = rig.hysteresis.bouc_wen
        lines += [f"#define BW_ALPHA {_num(bw.alpha)}", f"#define BW_B {_num(bw.b)}",
                  f"#define BW_G {_num(bw.g)}", f"#define BW_GAIN {_num(op.gain)}"]  # type: ignore[attr-defined]
    if kind == 2:
        r, w = op.thresholds, op.weights  # type: ignore[attr-defined]
        lines += [f"#define PLANT_PI_PLAYS {len(r)}", f"#define PI_GAIN {_num(op.gain)}",  # type: ignore[attr-defined]
                  "static const double PI_R[] = {" + ", ".join(_num(v) for v in r) + "};",
                  "static const double PI_W[] = {" + ", ".join(_num(v) for v in w) + "};"]
    else:
        lines.append("#define PLANT_PI_PLAYS 0")
    lines += ["", "#endif", ""]
    return "\n".join(lines)


def _xml_variables(variables: list[dict[str, object]]) -> tuple[str, list[int]]:
    rows, outputs = [], []
    for i, v in enumerate(variables, start=1):
        attrs = (f'name="{v["name"]}" valueReference="{v["vr"]}" causality="{v["causality"]}"'
                 f' variability="{v["variability"]}"')
        if v["initial"]:
            attrs += f' initial="{v["initial"]}"'
        attrs += f' description="{escape(str(v["description"]), {chr(34): "&quot;"})}"'
        inner = f'<{v["type"]}'
        if v["unit"]:
            inner += f' unit="{v["unit"]}"'
        if v["start"] is not None:
            inner += f' start="{v["start"]!r}"'
        rows.append(f"    <ScalarVariable {attrs}>\n      {inner}/>\n    </ScalarVariable>")
        if v["causality"] == "output":
            outputs.append(i)
    return "\n".join(rows), outputs


def model_description(what: str, variables: list[dict[str, object]], guid: str, dt: float,
                      sources: list[str], description: str) -> str:
    """``modelDescription.xml`` (FMI 2.0, co-simulation)."""
    body, outputs = _xml_variables(variables)
    units = []
    for name in sorted({str(v["unit"]) for v in variables if v["unit"]}):
        base = " ".join(f'{k}="{val}"' for k, val in UNITS[name].items())
        units.append(f'    <Unit name="{name}">\n      <BaseUnit {base}/>\n    </Unit>')
    files = "\n".join(f'        <File name="{s}"/>' for s in sources if s.endswith(".c"))
    outs = "\n".join(f'      <Unknown index="{i}"/>' for i in outputs)
    variable_step = "true" if what == "plant" else "false"
    return f"""<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription
  fmiVersion="2.0"
  modelName="twostage_{what}"
  guid="{guid}"
  description="{escape(description)}"
  generationTool="twostage {__version__}"
  variableNamingConvention="flat"
  numberOfEventIndicators="0">
  <CoSimulation
    modelIdentifier="twostage_{what}"
    canHandleVariableCommunicationStepSize="{variable_step}"
    canBeInstantiatedOnlyOncePerProcess="false"
    canNotUseMemoryManagementFunctions="true"
    canGetAndSetFMUstate="false"
    canSerializeFMUstate="false"
    providesDirectionalDerivative="false">
    <SourceFiles>
{files}
    </SourceFiles>
  </CoSimulation>
  <UnitDefinitions>
{chr(10).join(units)}
  </UnitDefinitions>
  <LogCategories>
    <Category name="logStatusError" description="a refused call or step, with the reason"/>
  </LogCategories>
  <DefaultExperiment startTime="0.0" stopTime="1.0" stepSize="{dt!r}"/>
  <ModelVariables>
{body}
  </ModelVariables>
  <ModelStructure>
    <Outputs>
{outs}
    </Outputs>
  </ModelStructure>
</fmiModelDescription>
"""


def _guid(parts: list[str]) -> str:
    digest = hashlib.sha256("\x00".join(parts).encode("utf-8")).hexdigest()
    return "{" + str(uuid.UUID(digest[:32])) + "}"


def fmu_files(what: str, rig: RigParams, *, lam: float | None = None,
              horizon: int | None = None, constrained: bool = False) -> dict[str, str]:
    """The FMU's text files, ``{path in the archive: text}``: ``modelDescription.xml`` and
    ``sources/*``. Deterministic: the same arguments give the same text.

    Parameters
    ----------
    what : str
        ``"controller"`` or ``"plant"`` (``"actuator"`` is refused: not built yet).
    rig : RigParams
        The nominal rig (controller) or the simulated one (plant).
    lam : float, optional
        Lambda of eq. (19) [kN^2/V^2] (controller); default ``rig.controller.lam``.
    horizon : int, optional
        N (controller); default ``rig.controller.horizon``.
    constrained : bool
        The constrained MPC (controller).
    """
    if what not in KINDS:
        raise ParameterError(f"what = {what!r}: accepted " + ", ".join(KINDS))
    if what == "actuator":
        raise ParameterError("what = 'actuator': the actuator FMU (the supervisor and the "
                             "stroke phase in C) is not built yet; accepted: controller, plant")
    sources: dict[str, str] = {f"sources/{h}": _source(f"fmi2/{h}") for h in FMI2_HEADERS}
    sources["sources/fmi2_glue.h"] = _source("fmu/fmi2_glue.h")
    if what == "controller":
        if rig.sensor.state_estimate != "difference":
            raise ParameterError(f"sensor.state_estimate = {rig.sensor.state_estimate!r}: the "
                                 "controller FMU estimates the state from the force "
                                 "(accepted: 'difference')")
        for name, text in export_c(rig, lam=lam, horizon=horizon,
                                   constrained=constrained).items():
            if name != "main.c":
                sources[f"sources/{name}"] = text
        sources["sources/fmu_controller.c"] = _source("fmu/fmu_controller.c")
        law = ControlLaw.from_rig(rig, lam=lam, horizon=horizon, slew=constrained)
        variables = controller_variables(law.horizon)
        dt = law.model.dt
        kind = "the constrained MPC" if constrained else "the paper's MPC"
        description = (f"{kind} of a two-stage actuator (lambda = {law.lam:g} kN^2/V^2, N = "
                       f"{law.horizon}, T = {dt:g} s), exported by twostage")
        data_name = "sources/fmu_controller_data.h"
    else:
        if lam is not None or horizon is not None or constrained:
            raise ParameterError("--lam, --horizon and --constrained configure the controller: "
                                 "they do not apply to --what plant")
        plant_support(rig)
        sources["sources/fmu_plant.c"] = _source("fmu/fmu_plant.c")
        variables = plant_variables(rig)
        dt = rig.controller.dt
        description = (f"the force-phase plant of a two-stage actuator (hysteresis "
                       f"{rig.hysteresis.model}, amplifier slew "
                       f"{'ideal' if not rig.amplifier.enabled else f'{rig.slew_rate:g} V/s'}"
                       f", {rig.simulation.substeps} substeps per {dt:g} s), exported by "
                       "twostage")
        data_name = "sources/fmu_plant_data.h"
    # The GUID: a hash of everything but itself (the data header is hashed without it).
    body = plant_data(rig, "GUID") if what == "plant" else '#define MODEL_GUID "GUID"\n'
    names = sorted([*sources, data_name])
    guid = _guid([what, body, *[sources[k] for k in sorted(sources)],
                  repr(variables), repr(dt)])
    if what == "plant":
        data = plant_data(rig, guid)
    else:
        data = ("/* fmu_controller_data.h -- generated by twostage export-fmu: the GUID. */\n"
                "#ifndef FMU_CONTROLLER_DATA_H\n#define FMU_CONTROLLER_DATA_H\n"
                f'#define MODEL_GUID "{guid}"\n#endif\n')
    sources[data_name] = data
    files = {"modelDescription.xml": model_description(
        what, variables, guid, dt, [n.removeprefix("sources/") for n in names], description)}
    files.update({k: sources[k] for k in sorted(sources)})
    return files


def platform_folder() -> str:
    """The FMI 2.0 binaries folder of this platform (``linux64``, ``darwin64``, ``win64``)."""
    bits = "64" if sys.maxsize > 2**32 else "32"
    system = platform.system()
    if system == "Linux":
        return "linux" + bits
    if system == "Darwin":
        return "darwin" + bits
    if system == "Windows":
        return "win" + bits
    raise FMUBuildError(f"no FMI 2.0 platform name for {system!r}")


def compile_binary(what: str, files: dict[str, str]) -> bytes:
    """The shared library of the FMU, built from its sources by ``$CC`` (default ``cc``)."""
    from .harness import find_compiler

    cc = find_compiler()
    if cc is None:
        raise FMUBuildError("no C compiler: none of $CC, cc, gcc, clang is on PATH (the FMU's "
                            "binary is built from its sources on this machine)")
    suffix = ".dll" if platform.system() == "Windows" else \
        ".dylib" if platform.system() == "Darwin" else ".so"
    with tempfile.TemporaryDirectory() as tmp:
        src = Path(tmp)
        for name, text in files.items():
            if name.startswith("sources/"):
                (src / name.removeprefix("sources/")).write_text(text, encoding="utf-8")
        c_files = sorted(str(src / n.removeprefix("sources/")) for n in files
                         if n.endswith(".c"))
        out = src / f"twostage_{what}{suffix}"
        cmd = [cc, "-std=c99", "-O2", "-shared", "-fPIC", "-fvisibility=default", "-I", str(src),
               "-o", str(out), *c_files, "-lm"]
        proc = subprocess.run(cmd, capture_output=True, text=True)
        if proc.returncode != 0:
            raise FMUBuildError(f"{cc} failed to build twostage_{what}{suffix}: "
                                + (proc.stderr.strip() or proc.stdout.strip())[-2000:])
        return out.read_bytes()


def fmu_archive(files: dict[str, str], binary: bytes, what: str) -> bytes:
    """The FMU's zip: sorted entries, fixed dates and modes (the same inputs give the same
    bytes)."""
    suffix = ".dll" if platform.system() == "Windows" else \
        ".dylib" if platform.system() == "Darwin" else ".so"
    entries = {**{k: v.encode("utf-8") for k, v in files.items()},
               f"binaries/{platform_folder()}/twostage_{what}{suffix}": binary}
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as z:
        for name in sorted(entries):
            info = zipfile.ZipInfo(name, date_time=(1980, 1, 1, 0, 0, 0))
            info.external_attr = 0o644 << 16
            info.compress_type = zipfile.ZIP_DEFLATED
            z.writestr(info, entries[name])
    return buf.getvalue()


def build_fmu(what: str, rig: RigParams, *, lam: float | None = None,
              horizon: int | None = None, constrained: bool = False) -> bytes:
    """The FMU ``twostage_<what>.fmu`` as bytes: its files, compiled for this platform.

    Parameters
    ----------
    what : str
        ``"controller"`` or ``"plant"``.
    rig : RigParams
        The rig (see :func:`fmu_files`).
    lam : float, optional
        Lambda [kN^2/V^2] (controller).
    horizon : int, optional
        N (controller).
    constrained : bool
        The constrained MPC (controller).
    """
    files = fmu_files(what, rig, lam=lam, horizon=horizon, constrained=constrained)
    return fmu_archive(files, compile_binary(what, files), what)
