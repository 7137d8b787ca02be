"""The stepping-loop optimisations (docs/speed.md) change no result: the point inspection records
what it recorded before, bit for bit.

tests/data/speed_equivalence/reference.json was made by the code before any of those
optimisations (tests/data/make_speed_equivalence_reference.py says how): for each case (a variant
of a frozen copy of the paper's point inspection, on the ideal or the realistic plant) the
SHA-256 of every recorded column at every 1 ms step, and every metric of the scenario.

Why bit for bit and not metrics to a tolerance: most of these runs are chaotic. Changing the
controller's mass error from 10 % to 10.0000000001 % (a relative change of 1e-11, the size of a
rounding difference carried through a few operations) moves the realistic plant's peak force from
153 N to 87 N and the traditional law's contact losses from 24 to 28; only the settled runs
(proposed law on the ideal plant) keep their metrics to 1e-8. So a change that is "equal to
rounding" cannot be told apart from a different result on those runs, and every optimisation
here is written to give the same numbers in the same order of operations.
"""

from __future__ import annotations

import json

import pytest

from data.make_speed_equivalence_reference import CASES, OUT, assert_as_before, run_case
from plant_driver import same_mujoco

REFERENCE = json.loads(OUT.read_text())


@pytest.mark.parametrize("name", list(CASES))
def test_point_inspection_records_what_it_did_before(name, built_fmus):
    same_mujoco(REFERENCE["mujoco"])
    ref = REFERENCE["cases"][name]
    assert_as_before(name, ref, run_case(name))
