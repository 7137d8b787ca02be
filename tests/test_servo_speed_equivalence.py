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
from plant_driver import same_mujoco

REFERENCE = json.loads(OUT.read_text())


@pytest.mark.parametrize("name", list(CASES))
def test_realistic_point_inspection_records_what_it_did_before(name, built_fmus):
    same_mujoco(REFERENCE["mujoco"])
    ref = REFERENCE["cases"][name]
    got = run_case(name)
    assert got["rows"] == ref["rows"]
    assert sorted(got["columns"]) == sorted(ref["columns"])
    differing = [c for c in ref["columns"] if got["columns"][c] != ref["columns"][c]]
    assert not differing, (f"{name}: {len(differing)} of {len(ref['columns'])} recorded columns "
                           f"differ from the reference, e.g. {differing[:6]}")
    assert got["metrics"] == ref["metrics"]
