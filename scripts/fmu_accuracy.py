"""How closely the FMUs of ``twostage export-fmu`` reproduce the Python references, run by
FMPy (a real FMI client): the figures ``tests/test_fmu.py`` bounds, printed.

- controller FMU in closed loop with the Python plant against ``twostage.simulate`` (the
  same plant, load cell and noise): the largest |dU| [V];
- plant FMU under the Python MPC against the Python plant: the largest |dF| [N], with one
  and with five communication steps per sample;
- actuator FMU against ``twostage.simulate_engagement`` (ideal sensors in both; the force
  squeeze, the paper's voltage squeeze, and a plant apart from the supervisor's rig):
  samples whose phase/step differ, and the largest |dF| [N].

::

    pip install '.[fmi]' && python scripts/fmu_accuracy.py
"""

from __future__ import annotations

import tempfile
from pathlib import Path
from typing import Any

import numpy as np

import twostage as ts
from twostage.export.fmu import build_fmu
from twostage.plant import LoadCell, StateSensor
from twostage.presets import rig_from_preset
from twostage.sim.loop import make_plant
from twostage.sim.references import Sine, Step

RUNS = ((Step(initial=1250.0, final=3500.0, t_step=0.05), 0.3, "step"),
        (Sine(mean=3000.0, amplitude=1000.0, freq=1.0), 1.0, "sine 1 Hz"),
        (Sine(mean=3000.0, amplitude=1000.0, freq=10.0), 0.5, "sine 10 Hz"))
PHASES = ("RELEASED", "STROKE", "FORCE", "HOLD", "RELEASE", "FAULT")
STEPS = ("", "fast", "approach", "brake", "squeeze", "settle", "unload", "back_off")


def slave(path: Path) -> tuple[Any, dict[str, int]]:
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    md = read_model_description(str(path))
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(path)),
                    modelIdentifier=md.coSimulation.modelIdentifier, instanceName="a")
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    return fmu, {v.name: v.valueReference for v in md.modelVariables}


def controller(folder: Path) -> None:
    rig = ts.RigParams()
    path = folder / "c.fmu"
    path.write_bytes(build_fmu("controller", rig))
    dt, N = rig.controller.dt, rig.controller.horizon
    for ref, duration, label in RUNS:
        expected = ts.simulate(rig, ts.MPC.from_rig(rig), ref, duration=duration).voltage
        fmu, vr = slave(path)
        n = len(expected)
        plant, cell = make_plant(rig), LoadCell.from_rig(rig)
        noise = np.random.default_rng(rig.simulation.seed).standard_normal(n) \
            * rig.sensor.noise_std
        r_all = ref(np.arange(n + N) * dt)
        plant.reset()
        cell.reset()
        got = []
        for k in range(n):
            f = cell.read(plant.force, noise[k])
            fmu.setReal([vr["force_measured_kN"]] + [vr[f"r_{i}_kN"] for i in range(N)],
                        [f / 1e3] + list(r_all[k + 1:k + 1 + N] / 1e3))
            fmu.doStep(k * dt, dt)
            got.append(fmu.getReal([vr["u_V"]])[0])
            plant.advance(got[-1])
        fmu.terminate()
        fmu.freeInstance()
        print(f"  controller FMU, {label:10}: max |dU| = "
              f"{np.max(np.abs(np.array(got) - expected)):.2e} V (required 1e-9 V)")


def plant(folder: Path) -> None:
    rig = ts.RigParams()
    path = folder / "p.fmu"
    path.write_bytes(build_fmu("plant", rig))
    dt, N = rig.controller.dt, rig.controller.horizon
    for ref, duration, label in RUNS:
        for split in (1, 5):
            fmu, vr = slave(path)
            py = make_plant(rig)
            py.reset()
            mpc = ts.MPC.from_rig(rig)
            sensor = StateSensor(mode="difference", preload=rig.load.preload, dt=dt,
                                 force_per_displacement=rig.force_per_displacement)
            n = int(round(duration / dt))
            r_all = ref(np.arange(n + N) * dt)
            worst = 0.0
            for k in range(n):
                worst = max(worst, abs(py.force - 1e3 * fmu.getReal([vr["force_kN"]])[0]))
                u = mpc.step(sensor.measure(py.force, py.state), list(r_all[k + 1:k + 1 + N]))
                py.advance(u)
                fmu.setReal([vr["u_V"]], [u])
                for j in range(split):
                    fmu.doStep(k * dt + j * dt / split, dt / split)
            fmu.terminate()
            fmu.freeInstance()
            print(f"  plant FMU, {label:10}, {split} step(s) per sample: max |dF| = "
                  f"{worst:.2e} N (required 1e-6 N)")


def actuator(folder: Path) -> None:
    from twostage.control.supervisor import PAPER_STRATEGY

    quiet = {"sensor.noise_std": 0.0, "sensor.current_noise_std": 0.0}
    clutch = ts.RigParams().replace_dotted(quiet)
    brake = rig_from_preset("brake").replace_dotted(quiet)
    for label, rig, plant, target in (
            ("clutch 3 kN", clutch, None, 3000.0),
            ("brake 9 kN", brake, None, 9000.0),
            ("clutch 3 kN, paper's voltage squeeze", clutch.replace_dotted(PAPER_STRATEGY),
             None, 3000.0),
            ("clutch 3 kN, plant winding at 125 degC", clutch,
             clutch.replace_dotted({"thermal.winding_temperature": 125.0}), 3000.0),
            ("brake 9 kN, plant screw mu 0.08", brake,
             brake.replace_dotted({"screw.friction_coefficient": 0.08}), 9000.0)):
        path = folder / "a.fmu"
        path.write_bytes(build_fmu("actuator", rig, plant_rig=plant))
        res = ts.simulate_engagement(rig, target, plant_rig=plant, hold_time=0.1,
                                     release=True)
        fmu, vr = slave(path)
        dt = rig.controller.dt
        k_cmd = int(round(res.command_time / dt))
        k_rel = int(round(res.release_command_time / dt))  # type: ignore[operator]
        worst, differ = 0.0, 0
        for k in range(len(res.t)):
            fmu.setReal([vr["force_reference_kN"], vr["engage"], vr["release"]],
                        [target / 1e3, float(k >= k_cmd), float(k >= k_rel)])
            worst = max(worst, abs(1e3 * fmu.getReal([vr["force_kN"]])[0] - res.force[k]))
            fmu.doStep(k * dt, dt)
            phase, step = fmu.getInteger([vr["phase"], vr["step"]])
            got = PHASES[phase] + (f"/{STEPS[step]}" if STEPS[step] else "")
            want = f"{res.phase[k]}/{res.step[k]}" if res.step[k] else str(res.phase[k])
            differ += got != want
        fmu.terminate()
        fmu.freeInstance()
        print(f"  actuator FMU, {label}: {len(res.t)} samples, {differ} with another phase, "
              f"{len(res.transitions)} transitions, max |dF| = {worst:.2e} N")


def main() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        print("FMUs run by FMPy against the Python references:")
        controller(folder)
        plant(folder)
        actuator(folder)


if __name__ == "__main__":
    main()
