"""Bad input: every scenario problem is one line 'file:line:col: what', the CLI exits non-zero
without a traceback, and FMU failures name the component, the call and the time."""

from __future__ import annotations

import subprocess
import sys

import pytest

from cosim.cli import main
from cosim.errors import ScenarioError
from cosim.scenario import load_scenario, resolve

from cosim_helpers import MSD_PID, write_scenario

GOOD = MSD_PID


def problems(tmp_path, text, **kw):
    path = write_scenario(tmp_path, text)
    with pytest.raises(ScenarioError) as e:
        resolve(load_scenario(path, **kw))
    return e.value.problems


def test_the_good_scenario_resolves(built_fmus, tmp_path):
    resolve(load_scenario(write_scenario(tmp_path, GOOD)))


@pytest.mark.parametrize("bad, line, expect", [
    (GOOD.replace("ctrl: {fmu: pid", "ctrl: {fmu: pdi"), 5, "did you mean 'pid'"),
    (GOOD.replace("plant.pos -> ctrl.y", "plant.poss -> ctrl.y"), 7, "did you mean 'pos'"),
    (GOOD.replace("plant.pos -> ctrl.y", "plnt.pos -> ctrl.y"), 7, "did you mean 'plant'"),
    (GOOD.replace("ctrl.u -> plant.F", "ctrl.r -> plant.F"), 8, "not an output"),
    (GOOD.replace("ctrl.u -> plant.F", "ctrl.u -> plant.pos"), 8, "not an input"),
    (GOOD.replace("  - ctrl.u -> plant.F\n", ""), 4, "input plant.F is neither connected"),
    (GOOD.replace("fmu: pid,", "fmu: pid, step: 0.0015,"), 5, "not a whole multiple"),
    (GOOD.replace("r: 0.1", "r: 1.2.3"), 5, "malformed number"),
    (GOOD.replace("step: 0.001", "step: 0.001\nstep_size: 2"), 3, "unknown key 'step_size'"),
    (GOOD.replace("r: 0.1", "kp: [1, 2]"), 5, "takes one value"),
    (GOOD.replace("r: 0.1", "r: 0.1, u: 3"), 5, "is an output"),
    (GOOD + "  - plant.pos -> ctrl.y\n", 9, "already connected"),
    (GOOD.replace("r: 0.1", "r: 0.1, y: 2"), 5, "cannot also be given a value"),
    (GOOD + "events: [{at: 0.0005, set: {ctrl.r: 1}}]\n", 9, "not on the base step grid"),
    (GOOD + "events: [{at: 0.005, set: {ctrl.T_s: 0.002}}]\n", 9, "fixed parameter"),
    (GOOD + "metrics: {m: {type: rmse, signal: plant.pos}}\n", 9, "did you mean"),
    (GOOD + "record: {variables: [plant.velo]}\n", 9, "did you mean 'vel'"),
])
def test_each_scenario_problem_is_one_located_line(built_fmus, tmp_path, bad, line, expect):
    found = problems(tmp_path, bad)
    assert any(expect in p for p in found), found
    hit = next(p for p in found if expect in p)
    assert hit.startswith(f"{tmp_path / 'scenario.yaml'}:{line}:"), hit
    assert "\n" not in hit


def test_several_problems_are_all_reported(built_fmus, tmp_path):
    bad = GOOD.replace("r: 0.1", "r: x").replace("plant.pos -> ctrl.y", "plant.p -> ctrl.y")
    assert len(problems(tmp_path, bad)) >= 2


def test_unknown_variant_and_bad_set(built_fmus, tmp_path):
    path = write_scenario(tmp_path, GOOD + "variants: {slow: {ctrl.kp: 1.0}}\n")
    with pytest.raises(ScenarioError, match="did you mean 'slow'"):
        load_scenario(path, variant="slwo")
    with pytest.raises(ScenarioError, match="expected component.variable=value"):
        load_scenario(path, sets=["ctrl.kp"])
    with pytest.raises(ScenarioError, match="unknown component 'ctr'"):
        load_scenario(path, sets=["ctr.kp=1"])


def test_missing_and_corrupt_fmu_files(built_fmus, tmp_path):
    (tmp_path / "corrupt.fmu").write_bytes(b"this is not a zip")
    text = GOOD.replace("fmu: msd_plant", "fmu: corrupt.fmu")
    assert any("not a valid FMU" in p for p in problems(tmp_path, text))
    text = GOOD.replace("fmu: msd_plant", "fmu: nowhere/missing.fmu")
    assert any("FMU file not found" in p for p in problems(tmp_path, text))


def test_invalid_yaml_is_located(tmp_path):
    path = write_scenario(tmp_path, "stop_time: 1\ncomponents: {a: [\n")
    with pytest.raises(ScenarioError) as e:
        load_scenario(path)
    assert e.value.problems[0].startswith(f"{path}:")


def test_cli_reports_problems_without_traceback(built_fmus, tmp_path, capsys):
    path = write_scenario(tmp_path, GOOD.replace("fmu: pid", "fmu: pdi"))
    assert main(["validate", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and "Traceback" not in err and "did you mean" in err
    assert main(["run", str(tmp_path / "nope.yaml")]) == 2
    assert "scenario file not found" in capsys.readouterr().err


def test_cli_run_error_exit_code_and_results_written(built_fmus, tmp_path):
    path = write_scenario(tmp_path, """\
stop_time: 1.0
step: 0.001
components:
  plant: {fmu: msd_plant, parameters: {m: 1.0e-300, F: 1.0}}
""")
    proc = subprocess.run([sys.executable, "-m", "cosim.cli", "run", str(path), "--out",
                           str(tmp_path / "o"), "--no-progress"], capture_output=True, text=True)
    assert proc.returncode == 1
    assert "Traceback" not in proc.stderr
    assert "component 'plant': fmi2DoStep returned fmi2Error at t = " in proc.stderr
    assert (tmp_path / "o" / "recording.csv").exists()


def test_nan_into_an_fmu_input_stops_the_run(built_fmus, tmp_path):
    from cosim.master import Master

    path = write_scenario(tmp_path, GOOD)
    resolved = resolve(load_scenario(path))
    resolved.values["ctrl"]["r"] = float("nan")  # past the scenario checks, into the FMU
    rec, stats = Master(resolved).run()
    assert "component 'ctrl'" in stats.error and "non-finite" in stats.error
