"""The plant FMU's step in C against the Python plant's, measured in the same run.

Builds ``twostage export-fmu --what plant`` for the default rig (Bouc-Wen hysteresis, the
amplifier's slew limit, 10 substeps per 1 ms sample), records the commands of a closed-loop
10 Hz run of the paper's MPC, and replays them:

- **C**: the FMU's own sources compiled with ``-O2`` into a driver that calls
  ``fmi2SetReal`` and ``fmi2DoStep`` directly (no Python), the whole replay timed with
  ``clock_gettime`` and divided by its steps;
- **through FMPy**: the same FMU driven from Python (``setReal`` + ``doStep`` + ``getReal``
  by ctypes), what a Python co-simulation pays per step;
- **Python**: :class:`twostage.plant.HystereticPlant.advance` on the same commands.

Each is the median of 5 repetitions; the loops are timed whole, so the timer's own cost
(tens of ns) is spread over thousands of steps. ::

    pip install '.[fmi]' && python benchmarks/bench_fmu.py

Needs a C compiler (cc, gcc or clang).
"""

from __future__ import annotations

import statistics
import subprocess
import tempfile
import time
import zipfile
from pathlib import Path

import twostage as ts
from twostage.export.fmu import build_fmu, fmu_files
from twostage.export.harness import find_compiler
from twostage.sim.loop import make_plant
from twostage.sim.references import Sine

REPEATS = 5
DRIVER = r"""
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#include "fmi2Functions.h"

int main(int argc, char **argv)
{
    FILE *f = fopen(argv[1], "r");
    int n = 0, k, rep, reps = atoi(argv[2]);
    double *u = malloc(sizeof(double) * 100000), sink = 0.0;
    fmi2ValueReference vu = 0, vf = 1;
    struct timespec t0, t1;
    fmi2CallbackFunctions cb = {0};
    while (n < 100000 && fscanf(f, "%lf", &u[n]) == 1) ++n;
    fclose(f);
    for (rep = 0; rep < reps; ++rep) {
        fmi2Component c = fmi2Instantiate("bench", fmi2CoSimulation, MODEL_GUID, "", &cb, 0, 0);
        clock_gettime(CLOCK_MONOTONIC, &t0);
        for (k = 0; k < n; ++k) {
            double force;
            fmi2SetReal(c, &vu, 1, &u[k]);
            fmi2DoStep(c, k * 1e-3, 1e-3, fmi2True);
            fmi2GetReal(c, &vf, 1, &force);
            sink += force;
        }
        clock_gettime(CLOCK_MONOTONIC, &t1);
        printf("%.3f\n", ((t1.tv_sec - t0.tv_sec) * 1e9 + (t1.tv_nsec - t0.tv_nsec)) / n);
        fmi2FreeInstance(c);
    }
    fprintf(stderr, "checksum %.17g\n", sink);
    return 0;
}
"""


def commands(rig: ts.RigParams, duration: float = 2.0) -> list[float]:
    """The paper's MPC's voltages in a closed-loop 10 Hz run on the rig."""
    res = ts.simulate(rig, ts.MPC.from_rig(rig), Sine(mean=3000.0, amplitude=1000.0, freq=10.0),
                      duration=duration)
    return [float(u) for u in res.voltage]


def c_ns_per_step(rig: ts.RigParams, u: list[float], folder: Path) -> list[float]:
    files = fmu_files("plant", rig)
    src = folder / "src"
    src.mkdir()
    for name, text in files.items():
        if name.startswith("sources/"):
            (src / name.removeprefix("sources/")).write_text(text)
    (src / "driver.c").write_text(DRIVER.replace("MODEL_GUID", "MODEL_GUID_STR"))
    guid = files["sources/fmu_plant_data.h"].split('MODEL_GUID "')[1].split('"')[0]
    (folder / "u.txt").write_text("\n".join(repr(v) for v in u))
    exe = folder / "bench"
    cc = find_compiler()
    if cc is None:
        raise SystemExit("no C compiler (cc, gcc or clang): the benchmark compiles the FMU")
    subprocess.run([cc, "-std=c99", "-O2", f'-DMODEL_GUID_STR="{guid}"', "-I", str(src),
                    "-o", str(exe), str(src / "driver.c"), str(src / "fmu_plant.c"), "-lm"],
                   check=True)
    out = subprocess.run([str(exe), str(folder / "u.txt"), str(REPEATS)], check=True,
                         capture_output=True, text=True).stdout
    return [float(v) for v in out.split()]


def fmpy_ns_per_step(rig: ts.RigParams, u: list[float], folder: Path) -> list[float]:
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    path = folder / "plant.fmu"
    path.write_bytes(build_fmu("plant", rig))
    md = read_model_description(str(path))
    unzipped = extract(str(path))
    times = []
    for _ in range(REPEATS):
        s = FMU2Slave(guid=md.guid, unzipDirectory=unzipped,
                      modelIdentifier=md.coSimulation.modelIdentifier, instanceName="b")
        s.instantiate()
        s.setupExperiment(startTime=0.0)
        s.enterInitializationMode()
        s.exitInitializationMode()
        t0 = time.perf_counter()
        for k, v in enumerate(u):
            s.setReal([0], [v])
            s.doStep(k * 1e-3, 1e-3)
            s.getReal([1])
        times.append((time.perf_counter() - t0) / len(u) * 1e9)
        s.terminate()
        s.freeInstance()
    return times


def python_ns_per_step(rig: ts.RigParams, u: list[float]) -> list[float]:
    times = []
    for _ in range(REPEATS):
        plant = make_plant(rig)
        plant.reset()
        t0 = time.perf_counter()
        for v in u:
            plant.advance(v)
            plant.force  # noqa: B018  (the output read, as the FMU's is)
        times.append((time.perf_counter() - t0) / len(u) * 1e9)
    return times


def main() -> None:
    rig = ts.RigParams()
    u = commands(rig)
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        c = c_ns_per_step(rig, u, folder)
        fm = fmpy_ns_per_step(rig, u, folder)
        py = python_ns_per_step(rig, u)
        with zipfile.ZipFile(folder / "plant.fmu") as z:
            size = sum(i.file_size for i in z.infolist() if i.filename.startswith("binaries/"))
    med = {k: statistics.median(v) for k, v in (("c", c), ("fmpy", fm), ("python", py))}
    print(f"plant FMU step, default rig (Bouc-Wen, slew limit, {rig.simulation.substeps} "
          f"substeps per {rig.controller.dt * 1e3:g} ms), {len(u)} steps x {REPEATS} repeats:")
    print(f"  C (fmi2DoStep, no Python)  {med['c']:9.1f} ns per step   "
          f"(runs: {', '.join(f'{v:.0f}' for v in c)})")
    print(f"  through FMPy (ctypes)      {med['fmpy']:9.1f} ns per step   "
          f"(runs: {', '.join(f'{v:.0f}' for v in fm)})")
    print(f"  Python HystereticPlant     {med['python']:9.1f} ns per step   "
          f"(runs: {', '.join(f'{v:.0f}' for v in py)})")
    print(f"  Python / C: {med['python'] / med['c']:.0f}x;  Python / FMPy-driven FMU: "
          f"{med['python'] / med['fmpy']:.1f}x;  binary {size / 1024:.0f} KiB")


if __name__ == "__main__":
    main()
