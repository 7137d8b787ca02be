"""Checks at validation: times against the run, typed connections, start values of
exact outputs, wildcard recording, algebraic loops and FMI versions; each problem one line at
file:line:col, found by ``cosim validate`` before anything runs."""

from __future__ import annotations

import subprocess
import sys
import zipfile

import pytest

from cosim.errors import FmuLoadError, ScenarioError
from cosim.fmu_instance import ModelInfo
from cosim.scenario import load_scenario, resolve

from cosim_helpers import MSD_PID, run_text, write_scenario
from typed_fmu import build_typed_ports

MSD = "name: checks\n" + MSD_PID.replace("stop_time: 0.01", "stop_time: 0.05")


@pytest.fixture(scope="module")
def typed(tmp_path_factory):
    return build_typed_ports(tmp_path_factory.mktemp("typed"))


@pytest.fixture(scope="module")
def typed_run(tmp_path_factory):
    """The typed FMU without its String input, so that it runs before the master sets Strings."""
    return build_typed_ports(tmp_path_factory.mktemp("typed_run"), string_input=False)


def problems(tmp_path, text, **kw):
    path = write_scenario(tmp_path, text)
    with pytest.raises(ScenarioError) as e:
        resolve(load_scenario(path, **kw))
    return path, e.value.problems


def one(found, expect):
    hits = [p for p in found if expect in p]
    assert len(hits) == 1, found
    assert "\n" not in hits[0]
    return hits[0]


def cli(*args):
    return subprocess.run([sys.executable, "-m", "cosim", *args], capture_output=True, text=True)


# ------------------------------------------------------------------ times


def test_stop_time_not_a_multiple_of_a_components_step(built_fmus, tmp_path):
    text = MSD.replace("stop_time: 0.05", "stop_time: 0.051") \
        .replace("fmu: pid,", "fmu: pid, step: 0.002,")
    path, found = problems(tmp_path, text.replace("r: 0.1", "r: 0.1, T_s: 0.002"))
    hit = one(found, "not a whole multiple of ctrl's step 0.002 s")
    assert hit.startswith(f"{path}:2:12: stop_time 0.051 s")  # where stop_time is written
    assert f"components.ctrl.step at {path}:6:" in hit  # and where the step is
    assert "after the run" in hit


def test_a_variants_stop_time_is_placed_at_the_variant(built_fmus, tmp_path):
    text = MSD.replace("fmu: pid,", "fmu: pid, step: 0.002,") \
        .replace("r: 0.1", "r: 0.1, T_s: 0.002")
    path = write_scenario(tmp_path, text + "variants: {odd: {stop_time: 0.013}}\n")
    resolve(load_scenario(path))  # the scenario as written is fine
    with pytest.raises(ScenarioError) as e:
        resolve(load_scenario(path, variant="odd"))
    assert e.value.problems[0].startswith(f"{path}:10:29: stop_time 0.013 s")
    with pytest.raises(ScenarioError) as e:
        resolve(load_scenario(path, sets=["scenario.stop_time=0.011"]))
    assert e.value.problems[0].startswith("--set scenario.stop_time=0.011: stop_time 0.011 s")


def test_stop_time_and_record_interval_off_the_grid_are_located(built_fmus, tmp_path):
    path, found = problems(tmp_path, MSD.replace("stop_time: 0.05", "stop_time: 0.0505")
                           + "record: {interval: 0.0015}\n")
    assert one(found, "not a whole number of base steps").startswith(f"{path}:2:12:")
    assert one(found, "record.interval 0.0015 s").startswith(f"{path}:10:20:")


@pytest.mark.parametrize("at, expect", [
    (0.05, "not before stop_time 0.05 s, so it would never apply"),
    (0.2, "not before stop_time 0.05 s"),
])
def test_an_event_at_or_after_stop_time(built_fmus, tmp_path, at, expect):
    path, found = problems(tmp_path, MSD + f"events: [{{at: {at}, set: {{ctrl.r: 1}}}}]\n")
    assert one(found, expect).startswith(f"{path}:10:10: event at t = {at} s")


def test_an_event_before_zero(built_fmus, tmp_path):
    path = write_scenario(tmp_path, MSD + "events: [{at: -0.01, set: {ctrl.r: 1}}]\n")
    with pytest.raises(ScenarioError) as e:
        load_scenario(path)
    assert one(e.value.problems, "events[0].at").startswith(f"{path}:10:15:")


@pytest.mark.parametrize("window, expect", [
    ("from: 0.06", "the window from/to starts at 0.06 s, at or after the end of the run"),
    ("from: 0.01, to: 0.08", "ends at 0.08 s, after the end of the run (stop_time 0.05 s)"),
    ("to: -1", "ends at -1.0 s, not after its start"),
    ("from: 0.03, to: 0.02", "ends at 0.02 s, not after its start 0.03 s"),
    ("windows: [[0.0, 0.01], [0.04, 0.09]]", "the window windows[1] ends at 0.09 s"),
    ("last: 1.0", "metrics.m.last: 1.0 s is not a time in (0, stop_time 0.05 s]"),
])
def test_a_metric_window_outside_the_run(built_fmus, tmp_path, window, expect):
    path, found = problems(tmp_path, MSD + f"metrics:\n  m: {{type: mean, signal: plant.pos, "
                                           f"{window}}}\n")
    assert one(found, expect).startswith(f"{path}:11:6:")


def test_windows_inside_the_run_are_fine(built_fmus, tmp_path):
    text = MSD + """\
metrics:
  a: {type: mean, signal: plant.pos, from: 0.0, to: 0.05}
  b: {type: mean, signal: plant.pos, last: 0.05}
  c: {type: max, signal: plant.pos, windows: [[0, 0.02]]}
"""
    resolve(load_scenario(write_scenario(tmp_path, text)))


# ------------------------------------------------------------------ algebraic loops


def test_an_algebraic_loop_is_a_located_scenario_error_in_validate(built_fmus, tmp_path):
    path = write_scenario(tmp_path, """\
stop_time: 0.01
step: 0.001
components:
  a: {fmu: gain}
  b: {fmu: gain}
connections:
  - a.y -> b.u
  - b.y -> a.u
""")
    for command in ("validate", "run"):
        proc = cli(command, str(path), "--out", str(tmp_path / "o")) if command == "run" \
            else cli(command, str(path))
        assert proc.returncode == 2, proc.stderr
        assert proc.stderr.startswith(f"error: {path}:7:5: algebraic loop between a, b: "
                                      "a.y -> b.u; b.y -> a.u"), proc.stderr
        assert "Traceback" not in proc.stderr and len(proc.stderr.splitlines()) == 1
    assert not (tmp_path / "o").exists()  # refused before anything ran
    # Jacobi has no algebraic loop: every input sees the previous step's outputs
    resolve(load_scenario(write_scenario(tmp_path, path.read_text() + "algorithm: jacobi\n",
                                         "jacobi.yaml")))


# ------------------------------------------------------------------ typed connections


INPUTS = "u: 0.0, k_in: 0, b_in: false, s_in: ''"  # the typed FMU's inputs, unconnected
RUN_INPUTS = "u: 0.0, k_in: 0, b_in: false"  # those of typed_run
TYPED = """\
stop_time: 0.01
step: 0.001
components:
  a: {{fmu: {fmu}}}
  b: {{fmu: {fmu}}}
  m: {{fmu: msd_plant}}
connections:
  - {conn}
"""


@pytest.mark.parametrize("conn, expect", [
    ("a.h -> b.k_in", "a.h is Real but b.k_in is Integer: a connection keeps its type, "
                      "except Integer -> Real"),
    ("a.h -> b.b_in", "a.h is Real but b.b_in is Boolean"),
    ("a.count -> b.b_in", "a.count is Integer but b.b_in is Boolean"),
    ("a.name_out -> b.s_in", "String variables cannot be connected (String -> String)"),
    ("a.name_out -> m.F", "String variables cannot be connected (String -> Real)"),
])
def test_connections_that_would_change_a_type_are_refused(built_fmus, typed, tmp_path, conn,
                                                          expect):
    path, found = problems(tmp_path, TYPED.format(fmu=typed, conn=conn))
    assert one(found, expect).startswith(f"{path}:8:5:")


def test_integer_widens_to_real_and_discrete_connections_resolve(built_fmus, typed, tmp_path):
    text = TYPED.format(fmu=typed, conn="a.count -> m.F") \
        .replace(f"a: {{fmu: {typed}}}", f"a: {{fmu: {typed}, parameters: {{{INPUTS}}}}}") \
        .replace(f"b: {{fmu: {typed}}}", f"b: {{fmu: {typed}, parameters: {{u: 0, s_in: x}}}}")
    path = write_scenario(tmp_path, text + "  - a.count -> b.k_in\n  - a.flag -> b.b_in\n")
    r = resolve(load_scenario(path))
    pairs = {(c.src, c.src_var, c.dst, c.dst_var) for c in r.connections}
    assert pairs == {("a", "count", "m", "F"), ("a", "count", "b", "k_in"),
                     ("a", "flag", "b", "b_in")}


# ------------------------------------------------------------------ start values


def test_start_value_of_an_exact_output_in_parameters_and_set(built_fmus, typed_run, tmp_path):
    text = f"""\
stop_time: 0.01
step: 0.001
components:
  t: {{fmu: {typed_run}, parameters: {{h: 3.0, rate: 2.0, {RUN_INPUTS}}}}}
record: {{variables: [t.h]}}
"""
    rec, stats = run_text(tmp_path, text)
    assert stats.error is None
    assert rec["t.h"][0] == 3.0 and rec["t.h"][-1] == pytest.approx(3.0 + 2.0 * 0.01)
    rec, _ = run_text(tmp_path, text, sets=["t.h=5.0"])
    assert rec["t.h"][0] == 5.0


def test_start_value_of_a_calculated_output_is_refused(built_fmus, typed, tmp_path):
    text = (f"stop_time: 0.01\nstep: 0.001\ncomponents:\n"
            f"  t: {{fmu: {typed}, parameters: {{y: 1}}}}\n")
    path, found = problems(tmp_path, text)
    hit = one(found, 't.y is an output computed by the FMU (initial="calculated")')
    assert hit.startswith(f"{path}:4:")
    path = write_scenario(tmp_path, text.replace(", parameters: {y: 1}", ""))
    with pytest.raises(ScenarioError) as e:
        resolve(load_scenario(path, sets=["t.y=1"]))
    assert e.value.problems[0].startswith("--set t.y=1: t.y is an output computed by the FMU")


def test_an_event_cannot_set_an_output(built_fmus, typed, tmp_path):
    text = (f"stop_time: 0.01\nstep: 0.001\ncomponents:\n  t: {{fmu: {typed}}}\n"
            "events: [{at: 0.005, set: {t.h: 2}}]\n")
    path, found = problems(tmp_path, text)
    assert one(found, "event: t.h is an output; it takes a start value only").startswith(
        f"{path}:5:")


# ------------------------------------------------------------------ recording


def test_wildcard_recording_skips_strings_and_records_the_rest(built_fmus, typed_run, tmp_path):
    text = (f"stop_time: 0.01\nstep: 0.001\ncomponents:\n"
            f"  t: {{fmu: {typed_run}, parameters: {{{RUN_INPUTS}}}}}\n"
            "record: {variables: ['t.*']}\n")
    r = resolve(load_scenario(write_scenario(tmp_path, text)))
    assert [v for _, v in r.record] == ["h", "y", "count", "flag"]
    rec, stats = run_text(tmp_path, text)
    assert stats.error is None and rec["t.count"][-1] == 10 and rec["t.flag"][-1] == 0
    path, found = problems(tmp_path, text.replace("'t.*'", "t.name_out"))
    assert one(found, "t.name_out is a String").startswith(f"{path}:5:")


# ------------------------------------------------------------------ FMI versions


FMI3_MD = """<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="3.0" modelName="bouncer" instantiationToken="{1}">
  <CoSimulation modelIdentifier="bouncer"/>
  <ModelVariables>
    <Float64 name="time" valueReference="0" causality="independent" variability="continuous"/>
    <Float64 name="h" valueReference="1" causality="output" variability="continuous"/>
  </ModelVariables>
  <ModelStructure><Output valueReference="1"/></ModelStructure>
</fmiModelDescription>
"""


def test_an_fmi3_fmu_is_read_and_what_stays_refused_gets_an_honest_message(built_fmus,
                                                                          tmp_path):
    fmu = tmp_path / "bouncer.fmu"
    with zipfile.ZipFile(fmu, "w") as zf:
        zf.writestr("modelDescription.xml", FMI3_MD)
    with pytest.raises(FmuLoadError) as e:  # read as FMI 3.0: only its binary is missing
        ModelInfo(fmu)
    assert str(e.value) == (f"{fmu}: no binary for this platform (binaries/x86_64-linux/"
                            "bouncer.so); the FMU has no binaries; export it for x86_64-linux")
    me_only = tmp_path / "me.fmu"
    with zipfile.ZipFile(me_only, "w") as zf:
        zf.writestr("modelDescription.xml", FMI3_MD.replace("CoSimulation", "ModelExchange"))
    with pytest.raises(FmuLoadError) as e:
        ModelInfo(me_only)
    assert str(e.value) == (f"{me_only}: FMI 3.0 Model Exchange only: this workbench runs "
                            "FMI 3.0 Co-Simulation FMUs (scheduled execution is not supported)")
    old = tmp_path / "old.fmu"
    with zipfile.ZipFile(old, "w") as zf:
        zf.writestr("modelDescription.xml", FMI3_MD.replace('"3.0"', '"1.0"'))
    with pytest.raises(FmuLoadError) as e:
        ModelInfo(old)
    assert str(e.value) == (f"{old}: FMI 1.0 FMU: this workbench runs FMI 2.0 and 3.0 "
                            "Co-Simulation; export the model as one of those")
    path = write_scenario(tmp_path, "stop_time: 0.01\nstep: 0.001\ncomponents:\n"
                                    "  b: {fmu: me.fmu}\n")
    proc = cli("validate", str(path))
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert proc.stderr.startswith(f"error: {path}:4:12: components.b.fmu: {me_only}: FMI 3.0 "
                                  "Model Exchange only:")
    assert "ScalarVariable" not in proc.stderr
