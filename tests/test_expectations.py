"""A scenario says what its runs should give (expect:); cosim run prints a verdict per run with
the paper's number and the known cause beside a failure, and what each column is; a variant
that is the scenario as written is not run twice."""

from __future__ import annotations

from pathlib import Path

import pytest

from cosim.cli import main
from cosim.errors import ScenarioError
from cosim.scenario import load_scenario, resolve

from cosim_helpers import write_scenario

SCENARIO = """\
stop_time: 2.0
step: 0.001
components:
  plant: {fmu: msd_plant, parameters: {m: 1.0, c: 2.0, k: 20.0}}
  ctrl: {fmu: pid, parameters: {kp: 400.0, ki: 200.0, kd: 40.0, r: 0.0}}
connections: [plant.pos -> ctrl.y, ctrl.u -> plant.F]
events: [{at: 0.5, set: {ctrl.r: 0.1}}]
metrics:
  peak_m: {type: max, signal: plant.pos, description: "highest position, m"}
  final_m: {type: final, signal: plant.pos}
expect:
  - {check: peak_m <= 0.15, paper: "50 % overshoot at most"}
  - {variants: [soft], check: final_m >= 0.2, known: "a soft spring cannot get there"}
variants:
  same: {plant.k: 20.0}
  soft: {plant.k: 5.0}
"""


def test_each_run_gets_a_verdict_and_the_columns_a_legend(built_fmus, tmp_path, capsys):
    built_fmus["msd_plant"], built_fmus["pid"]
    path = write_scenario(tmp_path, SCENARIO)
    assert main(["run", str(path), "--out", str(tmp_path / "out"), "--no-progress"]) == 0
    out = capsys.readouterr().out
    lines = out.splitlines()
    verdict = {ln.split()[0]: ln for ln in lines if ln.startswith("  ") and
               ("meets" in ln or "FAIL" in ln)}
    assert "meets its target" in verdict["same"]
    assert verdict["soft"].split(None, 1)[1].startswith("FAIL 1 of 2: final_m >= 0.2 fails")
    assert "known: a soft spring cannot get there" in verdict["soft"]
    assert "peak_m  highest position, m" in out
    # 'same' is the scenario as written: base is not run beside it
    assert "base" not in verdict and not (tmp_path / "out" / "base").exists()
    assert "the scenario as written is variant same" in out


@pytest.mark.parametrize("item, message", [
    ("{check: peak_mm <= 1}", "expect[1].check: 'peak_mm' is not a scalar metric"),
    ("{variants: [stiff], check: peak_m <= 1}", "expect[1].variants ['stiff'] match no variant"),
    ("{check: peak_m <= 1, bogus: 1}", "expect[1]: unknown key 'bogus'"),
    ("{variants: [same]}", "expect[1]: expected a mapping with 'check'"),
])
def test_a_bad_expectation_is_a_scenario_error_at_its_place(built_fmus, tmp_path, item,
                                                            message):
    built_fmus["msd_plant"], built_fmus["pid"]
    text = SCENARIO.replace("  - {check: peak_m <= 0.15, paper: \"50 % overshoot at most\"}",
                            f"  - {item}")
    path = write_scenario(tmp_path, text)
    with pytest.raises(ScenarioError) as e:
        resolve(load_scenario(path))
    assert any(message in p and p.startswith(str(path) + ":") for p in e.value.problems), \
        e.value.problems


def test_a_piped_run_says_each_run_as_it_ends(built_fmus, tmp_path):
    import subprocess
    import sys

    built_fmus["msd_plant"], built_fmus["pid"]
    path = write_scenario(tmp_path, SCENARIO)
    proc = subprocess.run([sys.executable, "-m", "cosim.cli", "run", str(path), "--out",
                           str(tmp_path / "out")], capture_output=True, text=True, timeout=120,
                          cwd=Path(__file__).resolve().parents[1])
    assert proc.returncode == 0, proc.stderr
    lines = [ln for ln in proc.stderr.splitlines() if " of 2" in ln]
    assert [ln.split(":")[0] for ln in lines] == ["same", "soft"], proc.stderr
    assert all("real time" in ln for ln in lines)
