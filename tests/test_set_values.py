"""--set values that look like numbers are read without the YAML parser (a sweep reads
thousands): exactly as YAML 1.1 reads them, including its quirks (010 is octal, 1.5e3 a
string), or left to YAML. A value given from outside is refused with the same line before
resolution (cosim run --set) and after it (a study's worker, Master.rerun)."""

from __future__ import annotations

import random
from pathlib import Path

import pytest
import yaml

from cosim.errors import ScenarioError
from cosim.master import Master
from cosim.scenario import load_scenario, resolve
from cosim.scenario.overrides import override_values, plain_number, read_sets

EXAMPLE = Path(__file__).resolve().parents[1] / "scenarios/examples/msd_pid.yaml"


def test_the_fast_path_reads_every_number_as_yaml_does():
    rng = random.Random(4)
    parts = ["", "+", "-", "0", "1", "7", "08", "10", ".", "5", "e", "E", "e+", "e-", "3", "_"]
    texts = {"".join(rng.choice(parts) for _ in range(rng.randint(1, 6))) for _ in range(20000)}
    fast = 0
    for t in texts:
        v = plain_number(t)
        if v is None:
            continue
        fast += 1
        y = yaml.safe_load(t)
        assert v == y and type(v) is type(y), (t, v, y)
    assert fast > 500  # the fast path is taken for the plain numbers among them


@pytest.mark.parametrize("item, line", [
    ("ctrl.kp=abc", "--set ctrl.kp=abc: ctrl.kp: malformed number 'abc'"),
    ("ctl.kp=1", "--set ctl.kp=1: unknown component 'ctl' (did you mean 'ctrl'?)"),
    ("ctrl.y=1", "--set ctrl.y=1: ctrl.y is connected from plant.pos; it cannot also be given "
                 "a value"),
    ("kp=1", "--set kp=1: 'kp' must be 'component.variable'"),
    ("ctrl.kp", "--set ctrl.kp: expected component.variable=value"),
])
def test_a_value_is_refused_alike_before_and_after_resolution(built_fmus, item, line):
    built_fmus["msd_plant"], built_fmus["pid"]
    with pytest.raises(ScenarioError) as before:
        resolve(load_scenario(EXAMPLE, sets=[item]), build=False)
    resolved = resolve(load_scenario(EXAMPLE), build=False)
    with pytest.raises(ScenarioError) as after:
        override_values(resolved, read_sets([item]))
    assert before.value.problems == after.value.problems == [line]


def test_a_value_laid_over_a_resolution_is_the_value_resolved_with_it(built_fmus):
    built_fmus["msd_plant"], built_fmus["pid"]
    item = "ctrl.kp=123.5"
    fresh = resolve(load_scenario(EXAMPLE, sets=[item]), build=False)
    laid = override_values(resolve(load_scenario(EXAMPLE), build=False), read_sets([item]))
    assert laid == fresh.values and laid["ctrl"]["kp"] == 123.5
    with Master(resolve(load_scenario(EXAMPLE), build=False)) as m:
        with pytest.raises(ScenarioError,
                           match="^rerun value kp: 'kp' must be 'component.variable'$"):
            m.rerun({"kp": 1.0})
