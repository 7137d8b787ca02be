"""The servo drives' speed work (docs/speed.md, "The servo-drive plant") changes no result: the
point inspection on the realistic plant records what it recorded before, bit for bit.

tests/data/servo_equivalence/reference.json was made by the code before that work
(tests/data/make_servo_speed_equivalence_reference.py says how); why bit for bit and not to a
tolerance: tests/test_speed_equivalence.py.
"""

from __future__ import annotations

import json

import pytest

from data.make_servo_speed_equivalence_reference import CASES, OUT, run_case
from data.make_speed_equivalence_reference import assert_as_before
from plant_driver import same_mujoco

REFERENCE = json.loads(OUT.read_text())


@pytest.mark.parametrize("name", list(CASES))
def test_realistic_point_inspection_records_what_it_did_before(name, built_fmus):
    same_mujoco(REFERENCE["mujoco"])
    ref = REFERENCE["cases"][name]
    assert_as_before(name, ref, run_case(name))
