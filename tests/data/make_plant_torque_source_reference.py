"""Make tests/data/plant_torque_source_reference.npz: what the realistic plant did while its
drives were torque sources (before the servo drives).

Run once, on the plant of commit b5f6368, and committed; the `torque_source` preset must
reproduce it bit for bit (tests/test_plant_ideal_reference.py). Re-running it on a later plant
would only record that plant, so do not, unless the reference is meant to move.

It replays the inputs of tests/data/plant_ideal_reference.npz (8 s of the paper's point
inspection) into the plant with the preset realistic of that commit (every realism term on) and
hashes every output of every step (SHA-256 of the float64 bytes), the realism outputs included;
q and contact_normal_force every 10 ms are kept as numbers too.

    PYTHONPATH=.:tests python3 tests/data/make_plant_torque_source_reference.py
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from data.make_plant_ideal_reference import digest, replay_outputs

HERE = Path(__file__).resolve().parent
IDEAL = HERE / "plant_ideal_reference.npz"
OUT = HERE / "plant_torque_source_reference.npz"
#: the realistic preset's value when the reference was made
PRESET_THEN = 1
#: every output of the plant of that commit, in this order
OUTPUTS = ["q", "qd", "ft_raw_S", "p_ee_B", "R_ee_B", "v_ee_B", "F_contact_B",
           "contact_normal_force", "probe_tilt", "in_contact", "tau_motor", "echo_time",
           "echo_amplitude", "q_motor", "qd_motor"]


def main() -> None:
    import mujoco

    from cosim import registry

    ref = np.load(IDEAL)
    every = int(ref["current_every"])
    current = np.repeat(ref["v_current_B"], every, axis=0)
    path, _ = registry.build("plant")
    rows, names = replay_outputs(path, ref["tau"], current, OUTPUTS, ints={"preset": PRESET_THEN})
    np.savez_compressed(
        OUT, sha256=digest(rows), names=np.array(names), mujoco=mujoco.__version__,
        q=rows[::every, [names.index(f"q[{i}]") for i in range(1, 7)]],
        contact_normal_force=rows[::every, names.index("contact_normal_force")])
    print(f"{OUT}: sha256 {digest(rows)}, peak contact force "
          f"{rows[:, names.index('contact_normal_force')].max():.3f} N")


if __name__ == "__main__":
    main()
