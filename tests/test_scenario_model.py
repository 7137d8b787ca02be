"""The scenario data model does not depend on YAML: a scenario built in code, without source
positions (as another loader, e.g. SSP, may build it), resolves like the same YAML file, and
its problems are reported without a place."""

from __future__ import annotations

from pathlib import Path

import pytest

from cosim.errors import ScenarioError
from cosim.scenario import ComponentSpec, Connection, Scenario, Value, load_scenario, resolve

from cosim_helpers import MSD_PID, write_scenario

YAML = MSD_PID


def in_code(tmp_path: Path, r=0.1, src="plant.pos") -> Scenario:
    comp, var = src.split(".")
    return Scenario(path=tmp_path / "in_code.ssp", name="in_code", stop_time=0.01, step=0.001,
                    components={"plant": ComponentSpec("plant", "msd_plant"),
                                "ctrl": ComponentSpec("ctrl", "pid",
                                                      values=[Value("ctrl", "r", r)])},
                    connections=[Connection(comp, var, "ctrl", "y"),
                                 Connection("ctrl", "u", "plant", "F")])


def test_a_scenario_built_in_code_resolves_like_its_yaml(built_fmus, tmp_path):
    from_yaml = resolve(load_scenario(write_scenario(tmp_path, YAML)))
    from_code = resolve(in_code(tmp_path))
    assert from_code.values == from_yaml.values
    assert [(c.src, c.src_var, c.dst, c.dst_var) for c in from_code.connections] == \
        [(c.src, c.src_var, c.dst, c.dst_var) for c in from_yaml.connections]
    assert (from_code.steps, from_code.ratios, from_code.record, from_code.record_every) == \
        (from_yaml.steps, from_yaml.ratios, from_yaml.record, from_yaml.record_every)
    assert from_code.scenario.components["plant"].fmu_path == \
        from_yaml.scenario.components["plant"].fmu_path


def test_problems_without_a_source_position_have_no_place(built_fmus, tmp_path):
    with pytest.raises(ScenarioError) as e:
        resolve(in_code(tmp_path, r="fast", src="plant.poss"))
    assert e.value.problems == ["plant has no variable 'poss' (did you mean 'pos'?)",
                                "ctrl.r: malformed number 'fast'",
                                "input ctrl.r is neither connected nor given a value "
                                "(connect it or set it under components.ctrl.parameters)",
                                "input ctrl.y is neither connected nor given a value "
                                "(connect it or set it under components.ctrl.parameters)"]
