"""Wall time of plant.fmu per simulated second at a 1 ms communication step, for the ideal and
the realistic preset (every realism term on).

Calls the FMU through fmpy's raw ctypes functions (fmi2SetReal / fmi2DoStep / fmi2GetReal),
i.e. the cost a lean master pays, and prints medians over repeats.  Target:
<= 25 ms per simulated second (>= 40x real time).

    python bench/bench_plant.py [--seconds 2] [--repeats 5] [--preset ideal realistic]
                                [--fmu build/fmus/plant.fmu [/tmp/before/plant.fmu ...]]

With several ``--fmu`` files (e.g. before and after a change), each repeat runs them in turn, so
that they see the same load on this shared machine.
"""

from __future__ import annotations

import argparse
import os
import ctypes
import shutil
import statistics
import time
from pathlib import Path

from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave


PRESETS = {"ideal": 0, "realistic": 1}


def open_plant(path: Path, pipe_enabled: int = 1, physics_dt: float | None = None,
               preset: str = "ideal"):
    md = read_model_description(str(path))
    unzip = extract(str(path))
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzip,
                    modelIdentifier=md.coSimulation.modelIdentifier, instanceName="bench")
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    vr = {v.name: v.valueReference for v in md.modelVariables}
    fmu.setInteger([vr["pipe_enabled"]], [pipe_enabled])
    fmu.setInteger([vr["preset"]], [PRESETS[preset]])
    if physics_dt:
        fmu.setReal([vr["physics_dt"]], [physics_dt])
    fmu.exitInitializationMode()
    return fmu, vr, unzip


CURRENT = (0.0, -0.5, 0.0)  # m/s, the paper's flow along -y_B
HOLD_TAU = (0.0,) * 6  # replaced in main() by the torque holding the home pose in that current


def run(path: Path, seconds: float, h: float = 0.001, pipe_enabled: int = 1,
        physics_dt: float | None = None, preset: str = "ideal") -> tuple[float, float]:
    """Wall seconds per simulated second: each step sets tau[1..6], v_current_B[1..3], steps,
    and reads all 46 Real outputs (what a co-simulation master does).  The arm holds its home
    pose against gravity, buoyancy and a 0.5 m/s current (constant torques)."""
    fmu, vr, unzip = open_plant(path, pipe_enabled, physics_dt, preset)
    ins = [vr[f"tau[{i}]"] for i in range(1, 7)] + [vr[f"v_current_B[{i}]"] for i in range(1, 4)]
    outs = [v for n, v in vr.items() if n.split("[")[0] in (
        "q", "qd", "ft_raw_S", "p_ee_B", "R_ee_B", "v_ee_B", "F_contact_B", "contact_normal_force",
        "probe_tilt", "in_contact")]
    n_in, n_out = len(ins), len(outs)
    vr_in = (ctypes.c_uint * n_in)(*ins)
    vr_out = (ctypes.c_uint * n_out)(*outs)
    u = (ctypes.c_double * n_in)(*(list(HOLD_TAU) + list(CURRENT)))
    y = (ctypes.c_double * n_out)()
    raw = fmu._functions  # the ctypes functions themselves, without fmpy's status-check wrapper
    set_real, get_real, do_step = raw["fmi2SetReal"], raw["fmi2GetReal"], raw["fmi2DoStep"]
    comp = fmu.component
    steps = int(round(seconds / h))
    t = 0.0
    t0, c0 = time.perf_counter(), time.process_time()
    for _ in range(steps):
        set_real(comp, vr_in, n_in, u)
        if do_step(comp, t, h, 1) != 0:
            raise RuntimeError(f"fmi2DoStep failed at t = {t}")
        get_real(comp, vr_out, n_out, y)
        t += h
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    fmu.terminate()
    fmu.freeInstance()
    shutil.rmtree(unzip, ignore_errors=True)
    return wall / seconds, cpu / seconds


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--fmu", type=Path, nargs="+", default=None)
    ap.add_argument("--seconds", type=float, default=2.0)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--physics-dt", type=float, nargs="+", default=[0.0005, 0.001],
                    help="physics steps to measure (s); 0.0005 is the FMU default")
    ap.add_argument("--preset", nargs="+", default=list(PRESETS), choices=list(PRESETS))
    args = ap.parse_args()
    paths = args.fmu
    global HOLD_TAU
    from fmus.plant.model import home_q0, static_hold_torque

    HOLD_TAU = tuple(static_hold_torque(home_q0(), CURRENT))
    if paths is None:
        from cosim import registry

        paths = [registry.build("plant")[0]]
    print(f"(machine load average: {os.getloadavg()[0]:.2f})")
    cases = [(preset, dt, label, pipe) for preset in args.preset for dt in args.physics_dt
             for label, pipe in (("pipe contact on", 1), ("pipe disabled", 0))]
    for preset, dt, label, pipe in cases:
        samples = {path: [] for path in paths}
        for _ in range(args.repeats):
            for path in paths:
                samples[path].append(run(path, args.seconds, pipe_enabled=pipe, physics_dt=dt,
                                         preset=preset))
        for path, got in samples.items():
            wall = statistics.median(s[0] for s in got) * 1e3
            cpu = statistics.median(s[1] for s in got) * 1e3
            name = f" [{path}]" if len(paths) > 1 else ""
            print(f"plant.fmu {preset}, 1 ms communication step, physics_dt {dt * 1e3:g} ms, "
                  f"{label}: median wall {wall:.2f} ms per simulated second ({1e3 / wall:.0f}x "
                  f"real time), CPU {cpu:.2f} ms; {args.repeats} repeats of {args.seconds:g} s, "
                  f"wall min {min(s[0] for s in got) * 1e3:.2f} max "
                  f"{max(s[0] for s in got) * 1e3:.2f}{name}")


if __name__ == "__main__":
    main()
