"""Make tests/data/plant_ideal_reference.npz: what the plant did before it had realism terms.

Run once, on the plant of commit 0df8eea, and committed; the `ideal` preset
must reproduce it bit for bit (tests/test_plant_ideal_reference.py). Re-running it on a later
plant would only record that plant, so do not, unless the reference is meant to move.

1. The paper's point inspection (variant proposed_flow0.5, the first 8 s: approach, impact at
   5.05 s, 3 s of force control) runs closed loop; the torques pos.tau and the current
   flow.v_current_B fed to the plant are recorded at every 1 ms step.
2. Those inputs, rounded to float32 to keep the file small (192 kB instead of 384 kB), are
   replayed into the plant alone with the scenario's plant parameters, and every output of every
   step is hashed (SHA-256 of the float64 bytes); q and contact_force_n every 10 ms are kept as
   numbers too, so that a failing test can say where the plant departs.

    PYTHONPATH=. python3 tests/data/make_plant_ideal_reference.py
"""

from __future__ import annotations

import hashlib
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
OUT = HERE / "plant_ideal_reference.npz"
STOP = 8.0  # s
H = 0.001  # communication step of the plant in the scenario (s)
#: the scenario's plant parameters (scenarios/paper/point_inspection.yaml)
PLANT_INTS = {"pipe_material": 2, "n_substeps": 1}
PLANT_REALS = {"physics_dt": 0.001}
#: every plant output before the realism terms, in this order (the hash covers them all);
#: contact_normal_force was named contact_force_n when the reference was made (the npz keeps
#: that name in ``names`` and as a key; RENAMED maps it)
OUTPUTS = ["q", "qd", "ft_raw_S", "p_ee_B", "R_ee_B", "v_ee_B", "F_contact_B",
           "contact_normal_force", "probe_tilt", "in_contact"]
RENAMED = {"contact_force_n": "contact_normal_force"}


def closed_loop_inputs() -> tuple[np.ndarray, np.ndarray]:
    from cosim.master import Master
    from cosim.scenario import load_scenario, resolve

    sc = load_scenario(ROOT / "scenarios/paper/point_inspection.yaml", variant="proposed_flow0.5")
    sc.stop_time = STOP
    sc.record_interval = None
    sc.record_variables = [("pos.tau", None), ("flow.v_current_B", None)]
    rec, stats = Master(resolve(sc)).run()
    assert stats.error is None, stats.error
    tau = np.stack([rec[f"pos.tau[{i}]"] for i in range(1, 7)], 1)[:-1]
    current = np.stack([rec[f"flow.v_current_B[{i}]"] for i in range(1, 4)], 1)[:-1]
    return tau, current


def replay(fmu_path, tau, current, ints=None, reals=None, bools=None):
    """Outputs (n + 1 rows: initial, then after each step) of the plant fed tau, current."""
    return replay_outputs(fmu_path, tau, current, OUTPUTS, ints, reals, bools)


def replay_outputs(fmu_path, tau, current, outputs, ints=None, reals=None, bools=None):
    """The plant's ``outputs`` (base names, in this order) fed tau, current: n + 1 rows; driven
    by the tests' one FMU driver (tests/fmu_driver.py)."""
    import sys

    sys.path.insert(0, str(HERE.parent))  # tests/, when run as a script
    from fmu_driver import FmuDriver

    fmu = FmuDriver(fmu_path, {**PLANT_INTS, **(ints or {}), **PLANT_REALS, **(reals or {}),
                               **(bools or {})}, name="reference", step=H)
    names = [n for n in fmu.vr if n.split("[")[0] in outputs]
    order = sorted(range(len(names)), key=lambda i: (outputs.index(names[i].split("[")[0]), i))
    names = [names[i] for i in order]
    inputs = [f"tau[{i}]" for i in range(1, 7)] + [f"v_current_B[{i}]" for i in range(1, 4)]
    first = fmu.fmu.getReal([fmu.vr[n] for n in names])
    rows = fmu.run(len(tau), names, inputs, np.hstack([tau, current[:len(tau)]]), h=H)
    fmu.close()
    return np.vstack([first, rows]).astype(np.float64), names


def digest(rows: np.ndarray) -> str:
    return hashlib.sha256(np.ascontiguousarray(rows, dtype="<f8").tobytes()).hexdigest()


def main() -> None:
    import mujoco

    from cosim import registry

    tau, current = closed_loop_inputs()
    tau32, cur32 = tau.astype(np.float32), current.astype(np.float32)
    path, _ = registry.build("plant")
    rows, names = replay(path, tau32, cur32)
    every = int(round(0.01 / H))
    np.savez_compressed(
        OUT, tau=tau32, v_current_B=cur32[::every], current_every=every,
        sha256=digest(rows), names=np.array(names), mujoco=mujoco.__version__,
        q=rows[::every, [names.index(f"q[{i}]") for i in range(1, 7)]],
        contact_force_n=rows[::every, names.index("contact_normal_force")])
    print(f"{OUT}: {len(tau)} steps, sha256 {digest(rows)}, peak contact force "
          f"{rows[:, names.index('contact_normal_force')].max():.3f} N")


if __name__ == "__main__":
    main()
