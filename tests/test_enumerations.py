"""FMI Enumerations in the workbench: a scenario gives an item's name or its value, a wrong one is
one located line listing the items (with a did-you-mean), the master sets it through
fmi2SetInteger, and ``cosim info`` lists the items."""

from __future__ import annotations

import pytest

from cosim.cli import main
from cosim.errors import ScenarioError
from cosim.master import Master
from cosim.scenario import load_scenario, resolve

from cosim_helpers import write_scenario

TASK = """\
stop_time: 0.01
step: 0.001
components:
  task: {fmu: task, parameters: {inspection: VALUE}}
record: {variables: [task.inspection, task.phase]}
"""


def resolved(tmp_path, value, sets=None):
    path = write_scenario(tmp_path, TASK.replace("VALUE", value))
    return resolve(load_scenario(path, sets=sets))


@pytest.mark.parametrize("value, expected", [("point", 0), ("path", 1), ("1", 1), ("0.0", 0)])
def test_an_item_name_or_its_value(built_fmus, tmp_path, value, expected):
    assert resolved(tmp_path, value).values["task"]["inspection"] == expected


def test_set_on_the_command_line_by_name(built_fmus, tmp_path):
    r = resolved(tmp_path, "point", sets=["task.inspection=path"])
    assert r.values["task"]["inspection"] == 1


@pytest.mark.parametrize("value, expect", [
    ("pth", "task.inspection: 'pth' is not an item of InspectionKind (did you mean 'path'?); "
            "expected one of point (0), path (1)"),
    ("2", "task.inspection: 2 is not an item of InspectionKind; expected one of point (0), "
          "path (1)"),
    ("true", "task.inspection: True is not an item of InspectionKind"),
])
def test_a_wrong_item_is_one_located_line(built_fmus, tmp_path, value, expect):
    with pytest.raises(ScenarioError) as e:
        resolved(tmp_path, value)
    (line,) = e.value.problems
    assert expect in line, line
    assert ":4:" in line  # the line of the component


def test_the_master_sets_it_through_fmi2SetInteger(built_fmus, tmp_path):
    for value, item in (("point", 0), ("path", 1)):
        rec, stats = Master(resolved(tmp_path, value)).run()
        assert stats.error is None
        assert set(rec["task.inspection"]) == {item}  # read back from the FMU (default 0)


def test_info_lists_the_items(built_fmus, capsys):
    assert main(["info", "admittance"]) == 0
    out = capsys.readouterr().out
    law = next(ln for ln in out.splitlines() if ln.strip().startswith("law "))
    assert "AdmittanceLaw" in law and "traditional" in law  # the type and the start item
    items = out[out.index("enumerations"):].splitlines()
    assert any(ln.split()[:3] == ["traditional", "=", "0"] for ln in items)
    assert any(ln.split()[:3] == ["variable", "=", "1"] for ln in items)
