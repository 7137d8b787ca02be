"""The `ideal` plant is the plant as it was before the realistic preset, bit for bit.

tests/data/plant_ideal_reference.npz holds the inputs the plant received in the first 8 s of the
paper's point inspection (proposed law, 0.5 m/s; approach, impact, 3 s of force control) and the
SHA-256 of every output of every step of the plant before it had any realism term
(tests/data/make_plant_ideal_reference.py says how it was made). Replaying the inputs into the
plant with the `ideal` preset must give the same bytes.
"""

from __future__ import annotations

import numpy as np
import pytest

from data.make_plant_ideal_reference import RENAMED, digest, replay
from plant_driver import same_mujoco

from fmus.plant.realism_variables import PRESETS

REFERENCE = np.load(__import__("pathlib").Path(__file__).parent / "data" /
                    "plant_ideal_reference.npz")


def assert_replayed(rows, names, reference, every: int, failure: str) -> None:
    """The replay's outputs hash to the reference's; else say where q first departs."""
    if digest(rows) == str(reference["sha256"]):
        return
    q = rows[::every, [names.index(f"q[{i}]") for i in range(1, 7)]]
    bad = np.flatnonzero(np.any(q != reference["q"], axis=1))
    where = f"q first differs at t = {bad[0] * every * 1e-3:.3f} s" if bad.size else \
        "q equal every 10 ms; another output differs"
    pytest.fail(f"{failure}: {where}")


def test_ideal_preset_replays_the_reference_bit_for_bit(built_fmus):
    same_mujoco(REFERENCE["mujoco"])
    every = int(REFERENCE["current_every"])
    current = np.repeat(REFERENCE["v_current_B"], every, axis=0)
    rows, names = replay(built_fmus["plant"], REFERENCE["tau"], current,
                         ints={"preset": PRESETS["ideal"]})
    assert names == [RENAMED.get(n, n) for n in REFERENCE["names"]]
    assert_replayed(rows, names, REFERENCE, every, "the ideal plant is not today's plant")
    # the reference covers the contact: the force control ran against the pipe
    assert REFERENCE["contact_force_n"].max() > 10.0


TORQUE_SOURCE = np.load(__import__("pathlib").Path(__file__).parent / "data" /
                        "plant_torque_source_reference.npz")


def test_torque_source_preset_is_the_realistic_plant_before_the_servo_drives(built_fmus):
    """preset torque_source replays the realistic plant of commit b5f6368 (drives as torque
    sources, before the servo drives) bit for bit:
    tests/data/make_plant_torque_source_reference.py."""
    from data.make_plant_torque_source_reference import OUTPUTS
    from data.make_plant_ideal_reference import replay_outputs

    same_mujoco(TORQUE_SOURCE["mujoco"])
    every = int(REFERENCE["current_every"])
    current = np.repeat(REFERENCE["v_current_B"], every, axis=0)
    rows, names = replay_outputs(built_fmus["plant"], REFERENCE["tau"], current, OUTPUTS,
                                 ints={"preset": PRESETS["torque_source"]})
    assert names == list(TORQUE_SOURCE["names"])
    assert_replayed(rows, names, TORQUE_SOURCE, every,
                    "preset torque_source is not the plant before the servo drives")
    assert TORQUE_SOURCE["contact_normal_force"].max() > 10.0
