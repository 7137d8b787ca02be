"""FMI 3.0 Co-Simulation FMUs in the master, alone and mixed with FMI 2.0 ones: every type,
arrays, events with early return, discard, exact-conversion checks, refusals, the CLI (a
named conversion on a connection: test_fmi3_rounded.py).

The FMI 3.0 FMUs are the tests' own (tests/fmi3_fmus.py, tests/fmi3/); each result is
checked against an analytic reference or the same model as an FMI 2.0 FMU (msd2 / msd3).
"""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest
import yaml
from fmpy import simulate_fmu
from fmpy.validation import validate_fmu

from cosim.errors import ScenarioError
from cosim.master import Master
from cosim.scenario import load_scenario, resolve
from cosim_helpers import write_scenario
from fmi3_fmus import COUNTER_START, MODELS, NUMERIC, TYPES3_INPUTS

LOOPS = pytest.mark.parametrize("use_c_loop", [True, False], ids=["C", "python"])
ALGORITHMS = pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
STEP, STOP = 0.1, 3.0


def run(path, use_c_loop=True, algorithm=None, sets=None):
    sc = load_scenario(path, sets=sets)
    if algorithm:
        sc.algorithm = algorithm
    master = Master(resolve(sc), use_c_loop=use_c_loop)
    rec, stats = master.run()
    return rec, stats, master


# ------------------------------------------------------------------ the FMUs themselves


@pytest.mark.parametrize("name", sorted(MODELS))
def test_fmi3_test_fmus_pass_fmpy_validate_and_simulate(fmi3_fmus, name):
    path = str(fmi3_fmus[name])
    assert validate_fmu(path) == []
    start = {"t_discard": 5.0} if name == "discard3" else {}  # its discard is tested below
    result = simulate_fmu(path, stop_time=1.0, output_interval=0.1, start_values=start)
    assert len(result) == 11 and result["time"][-1] == pytest.approx(1.0)


def test_fmpy_simulates_the_event_fmu_in_event_mode(fmi3_fmus):
    r = simulate_fmu(str(fmi3_fmus["events3"]), stop_time=3.0, output_interval=0.1,
                     use_event_mode=True, early_return_allowed=True)
    assert r["count"][-1] == 2
    assert set(np.round(r["last_event"], 9)) >= {round(4 / 3, 9)}


def test_fmpy_simulates_the_array_fmu_as_the_analytic_reference(fmi3_fmus):
    u = [1.0, 2.0, 3.0]
    r = simulate_fmu(str(fmi3_fmus["array3"]), stop_time=1.0, output_interval=0.1,
                     start_values={"u": u})
    np.testing.assert_allclose(r["pos"][-1], u, rtol=1e-12)  # pos = t u
    np.testing.assert_array_equal(r["y"][-1], [1.0, 4.0, -9.0])  # gain * u
    np.testing.assert_array_equal(r["k"][-1], [10, -10])


# ------------------------------------------------------------------ the mixed scenario


def mixed_scenario(tmp_path, fmi3_fmus, test_fmus, algorithm="gauss-seidel", steps=None):
    """FMI 2.0 and FMI 3.0 FMUs of every type, arrays and events in one scenario;
    ``steps``: component -> its own communication step."""
    f3, f2 = fmi3_fmus, test_fmus
    t3_inputs = {"u_Float32": 0.1, "u_Int8": -3, "u_UInt8": 7, "u_Int16": -300,
                 "u_UInt16": 60000, "u_UInt32": 4000000000, "u_UInt64": 9007199254740000,
                 "label": "hello", "blob": "0a0bff"}
    doc = {
        "stop_time": STOP, "step": STEP, "algorithm": algorithm,
        "components": {
            "e": {"fmu": str(f3["events3"])},
            "f2": {"fmu": str(f2["typed"]), "parameters": {
                "x_in": 0.25, "mode": 2, "mode_in": 3, "tag": "ab", "b_in": True}},
            "t3": {"fmu": str(f3["types3"]), "parameters": t3_inputs},
            "s3": {"fmu": str(f3["types3"])},
            "g2": {"fmu": str(f2["typed"]), "parameters": {"mode": 1, "tag": ""}},
            "h2": {"fmu": "gain3", "parameters": {"u": [1.0, -2.0, 0.5], "k": 2.0,
                                                  "T_s": STEP}},
            "a3": {"fmu": str(f3["array3"])},
            "g3": {"fmu": "gain3", "parameters": {"k": 0.5, "T_s": STEP}},
            "m2": {"fmu": str(f2["msd2"])},
            "m3": {"fmu": str(f3["msd3"])},
        },
        "connections": [
            "e.count -> f2.n_in",  # FMI 3 Int32 -> FMI 2 Integer
            "f2.y -> t3.u_Float64", "f2.n_out -> t3.u_Int32", "f2.b_out -> t3.u_Boolean",
            "f2.mode_out -> t3.mode",  # FMI 2 Enumeration -> FMI 3 Enumeration
            "a3.k[1] -> t3.u_Int64",  # an array element, Int32 widened to Int64
            *[f"t3.c_{t} -> s3.u_{t}" for t in NUMERIC + ("Boolean",)],  # FMI 3 -> FMI 3
            "t3.mode_out -> s3.mode",
            "t3.c_Float32 -> g2.x_in", "t3.y_Int16 -> g2.n_in", "t3.c_Boolean -> g2.b_in",
            "s3.mode_out -> g2.mode_in",
            "h2.y -> a3.u",  # an FMI 2 vector into an FMI 3 array
            "a3.y -> g3.u",  # and back
            "a3.pos[1] -> m2.F", "a3.pos[1] -> m3.F",
        ],
    }
    for comp, step in (steps or {}).items():
        doc["components"][comp]["step"] = step
    return write_scenario(tmp_path, yaml.safe_dump(doc, sort_keys=False))


def expected(k: np.ndarray, d: int) -> dict[str, np.ndarray]:
    """The analytic values at base steps k; ``d`` the delay a connection into a feedthrough
    output adds (Gauss-Seidel 0, Jacobi 1 step; the rows compared start late enough)."""
    t = k * STEP

    def count(kk):  # events3: x grows at 0.75/s, drops by 1 at each crossing
        return np.floor(0.75 * kk * STEP + 1e-9)

    def odd(kk):  # types3's Boolean counter toggles every step from false
        return kk % 2

    out = {"e.count": count(k), "e.x": 0.75 * t - count(k),
           "e.last_event": count(k) / 0.75,
           "f2.y": 2 * 0.25 + count(k - d) + 0.5 + 10 * 2, "f2.n_out": 2 * count(k - d) + 2,
           "f2.b_out": np.zeros_like(t), "f2.mode_out": np.full_like(t, 3),
           "t3.y_Float64": 21 + count(k - 2 * d), "t3.y_Int32": 2 * count(k - 2 * d) + 2,
           "t3.y_Int64": k - d, "t3.y_Boolean": np.zeros_like(t),
           "t3.mode_out": np.full_like(t, 3), "t3.label_len": np.full_like(t, 5),
           "t3.blob_sum": np.full_like(t, 0x0a + 0x0b + 0xff),
           "t3.y_Float32": np.full_like(t, float(np.float32(0.1))),
           "t3.y_UInt64": np.full_like(t, 9007199254740000), "t3.y_Int16": np.full_like(t, -300),
           "t3.y_UInt32": np.full_like(t, 4000000000), "t3.y_UInt16": np.full_like(t, 60000),
           "g2.y": 2 * (COUNTER_START["Float32"] + k - d) - 300 + 0.5 * odd(k - d) + 10,
           "g2.n_out": np.full_like(t, -599), "g2.mode_out": np.full_like(t, 3),
           "g2.b_out": 1 - odd(k - d),
           "a3.y[1]": np.full_like(t, 2.0), "a3.y[2]": np.full_like(t, -8.0),
           "a3.y[3]": np.full_like(t, -3.0), "a3.k[1]": k, "a3.k[2]": -k,
           "g3.y[1]": np.full_like(t, 1.0), "g3.y[2]": np.full_like(t, -4.0),
           "g3.y[3]": np.full_like(t, -1.5)}
    for typ in NUMERIC:
        start = COUNTER_START[typ]
        out[f"t3.c_{typ}"] = start + k
        out[f"s3.y_{typ}"] = start + k - d  # every type through an FMI 3 -> FMI 3 connection
    out["s3.y_Boolean"] = odd(k - d)
    for i, u in enumerate([2.0, -4.0, 1.0]):  # pos = t * (2 u_h2) with u_h2 = (1, -2, 0.5)
        out[f"a3.pos[{i + 1}]"] = u * t
    return out


@ALGORITHMS
@LOOPS
def test_a_mixed_fmi2_fmi3_scenario_matches_its_references(tmp_path, fmi3_fmus, test_fmus,
                                                           algorithm, use_c_loop):
    path = mixed_scenario(tmp_path, fmi3_fmus, test_fmus, algorithm)
    rec, stats, master = run(path, use_c_loop)
    assert stats.error is None, stats.error
    assert master.used_c_loop == use_c_loop
    assert rec.rows == round(STOP / STEP) + 1
    d = 0 if algorithm == "gauss-seidel" else 1
    first = 3 * d  # Jacobi: the rows after the delays of the longest chain
    k = np.arange(rec.rows)[first:]
    for name, want in expected(k, d).items():
        got = rec[name][first:]
        if name.startswith(("e.x", "e.last", "a3.pos")):  # rounding of x + r h, t = k h
            np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12, err_msg=name)
        else:  # integers of every width, Float32 and Booleans: exactly
            np.testing.assert_array_equal(got, want, err_msg=name)
    # the same model in FMI 2.0 and FMI 3.0, the same input: the same bits
    np.testing.assert_array_equal(rec["m2.x"], rec["m3.x"])
    np.testing.assert_array_equal(rec["m2.v"], rec["m3.v"])
    assert np.ptp(rec["m3.x"]) > 0.1  # it moved


def test_the_c_and_python_loops_agree_bit_for_bit(tmp_path, fmi3_fmus, test_fmus):
    path = mixed_scenario(tmp_path, fmi3_fmus, test_fmus)
    rec_c, _, _ = run(path, True)
    rec_p, _, _ = run(path, False)
    assert rec_c.names == rec_p.names
    np.testing.assert_array_equal(rec_c.data[:rec_c.rows], rec_p.data[:rec_p.rows])


# ------------------------------------------------------------------ events, discard


def events_scenario(tmp_path, fmi3_fmus, **params):
    doc = {"stop_time": STOP, "step": STEP,
           "components": {"e": {"fmu": str(fmi3_fmus["events3"]), "parameters": params}}}
    return write_scenario(tmp_path, yaml.safe_dump(doc))


@LOOPS
def test_an_early_return_is_handled_at_the_event_instant(tmp_path, fmi3_fmus, use_c_loop):
    rec, stats, _ = run(events_scenario(tmp_path, fmi3_fmus), use_c_loop)
    assert stats.error is None, stats.error
    # the crossings at t = 4/3 s and 8/3 s, between grid points: event mode there, then the
    # rest of the step (without the early return the FMU would report t = 1.4 and 2.7)
    assert sorted(set(rec["e.last_event"])) == pytest.approx([0.0, 4 / 3, 8 / 3], abs=1e-12)
    t = np.arange(rec.rows) * STEP
    n = np.floor(0.75 * t + 1e-9)
    np.testing.assert_array_equal(rec["e.count"], n)
    np.testing.assert_allclose(rec["e.x"], 0.75 * t - n, atol=1e-12)


@LOOPS
def test_termination_asked_for_in_event_mode_ends_the_run(tmp_path, fmi3_fmus, use_c_loop):
    rec, stats, _ = run(events_scenario(tmp_path, fmi3_fmus, stop_after=2), use_c_loop)
    assert stats.error is None
    # the second event is at 8/3 s, inside the step from 2.6 s: the run ends at 2.7 s
    assert stats.ended_by == "component 'e' requested termination at t = 2.7 s"
    assert rec.rows == 28 and rec["e.count"][-1] == 2


def discard_scenario(tmp_path, fmi3_fmus, terminate: bool):
    doc = {"stop_time": 1.0, "step": STEP, "components": {"d": {
        "fmu": str(fmi3_fmus["discard3"]),
        "parameters": {"t_discard": 0.5, "terminate": terminate}}}}
    return write_scenario(tmp_path, yaml.safe_dump(doc))


@LOOPS
def test_a_discard_with_terminate_simulation_ends_the_run(tmp_path, fmi3_fmus, use_c_loop):
    rec, stats, _ = run(discard_scenario(tmp_path, fmi3_fmus, True), use_c_loop)
    assert stats.error is None
    assert stats.ended_by == "component 'd' requested termination at t = 0.5 s"
    np.testing.assert_allclose(rec["d.y"], np.arange(6) * STEP, atol=1e-12)


@LOOPS
def test_a_discard_without_it_is_an_error(tmp_path, fmi3_fmus, use_c_loop):
    _, stats, _ = run(discard_scenario(tmp_path, fmi3_fmus, False), use_c_loop)
    assert stats.error == (
        "component 'd': fmi3DoStep returned fmi3Discard at t = 0.5 s: cannot step past "
        "t = 0.5 (and terminateSimulation is false: the FMU did not ask to end the simulation)")


@LOOPS
def test_a_64_bit_value_beyond_2_53_is_an_error_not_a_rounded_value(tmp_path, fmi3_fmus,
                                                                    use_c_loop):
    doc = {"stop_time": 1.0, "step": STEP, "components": {"t": {
        "fmu": str(fmi3_fmus["types3"]),
        "parameters": {**TYPES3_INPUTS, "c_UInt64": 2**53 - 2}}}}
    rec, stats, _ = run(write_scenario(tmp_path, yaml.safe_dump(doc)), use_c_loop)
    assert stats.error == ("component 't': c_UInt64 (UInt64) read at t = 0.3 s: a value the "
                           "connection cannot carry exactly (an integer beyond 2^53 in "
                           "magnitude, or out of the type's range)")
    assert rec["t.c_UInt64"][-1] == 2**53  # the last exact one


# ------------------------------------------------------------------ scenario checks


def problems_of(tmp_path, fmi3_fmus, test_fmus, connection: str, params=None) -> list[str]:
    lines = ["stop_time: 1.0", "step: 0.1", "components:",
             f"  t: {{fmu: {fmi3_fmus['types3']}}}", f"  s: {{fmu: {fmi3_fmus['types3']}}}",
             f"  f: {{fmu: {test_fmus['typed']}}}", f"  a: {{fmu: {fmi3_fmus['array3']}}}",
             "connections:", f"  - {connection}"]
    path = write_scenario(tmp_path, "\n".join(lines) + "\n")
    with pytest.raises(ScenarioError) as e:
        resolve(load_scenario(path))
    return [p for p in e.value.problems if "->" in p or "elements" in p or "is " in p]


@pytest.mark.parametrize("connection, message", [
    ("t.y_Float64 -> s.u_Float32", "t.y_Float64 is Float64 but s.u_Float32 is Float32: "
                                   "Float64 -> Float32 does not keep every value exactly"),
    ("t.y_Int64 -> s.u_Float64", "t.y_Int64 is Int64 but s.u_Float64 is Float64"),
    ("t.y_Int32 -> s.u_UInt32", "t.y_Int32 is Int32 but s.u_UInt32 is UInt32"),
    ("t.y_UInt32 -> s.u_Int32", "t.y_UInt32 is UInt32 but s.u_Int32 is Int32"),
    ("f.y -> s.u_Float32", "f.y is Float64 but s.u_Float32 is Float32"),  # FMI 2 Real
    ("t.y_Int32 -> s.u_Float32", "t.y_Int32 is Int32 but s.u_Float32 is Float32"),
    ("t.y_Boolean -> s.u_Int8", "t.y_Boolean is Boolean but s.u_Int8 is Int8"),
    ("t.label_len -> s.u_Int16", "t.label_len is Int32 but s.u_Int16 is Int16"),
    ("a.k -> a.u", "a.k has 2 elements but a.u has 3"),
])
def test_an_inexact_or_mismatched_connection_is_one_located_error(
        tmp_path, fmi3_fmus, test_fmus, connection, message):
    found = [p for p in problems_of(tmp_path, fmi3_fmus, test_fmus, connection)
             if message in p]
    assert len(found) == 1, found
    assert found[0].startswith(f"{tmp_path / 'scenario.yaml'}:9:")
    assert "\n" not in found[0]


@pytest.mark.parametrize("connection", ["t.y_Int8 -> s.u_Int16", "t.y_UInt16 -> s.u_Int32",
                                        "t.y_UInt32 -> s.u_Int64", "t.y_Int16 -> s.u_Float32",
                                        "t.y_Float32 -> s.u_Float64", "t.y_Int32 -> f.x_in",
                                        "t.y_UInt8 -> f.n_in", "f.n_out -> s.u_Int64",
                                        "a.y[2] -> s.u_Float64"])
def test_exact_connections_are_accepted(tmp_path, fmi3_fmus, test_fmus, connection):
    lines = ["stop_time: 1.0", "step: 0.1", "components:",
             f"  t: {{fmu: {fmi3_fmus['types3']}}}", f"  s: {{fmu: {fmi3_fmus['types3']}}}",
             f"  f: {{fmu: {test_fmus['typed']}}}", f"  a: {{fmu: {fmi3_fmus['array3']}}}",
             "connections:", f"  - {connection}"]
    path = write_scenario(tmp_path, "\n".join(lines) + "\n")
    with pytest.raises(ScenarioError) as e:  # the inputs left unset: the only problems
        resolve(load_scenario(path))
    assert all("neither connected nor given a value" in p for p in e.value.problems), \
        e.value.problems


def test_binary_and_string_cannot_be_connected_and_values_are_checked(tmp_path, fmi3_fmus):
    text = (f"stop_time: 1.0\nstep: 0.1\ncomponents:\n"
            f"  t: {{fmu: {fmi3_fmus['types3']}, parameters: {{blob: xyz, u_Int8: 300, "
            f"u_UInt64: {2**60}}}}}\n")
    path = write_scenario(tmp_path, text)
    with pytest.raises(ScenarioError) as e:
        resolve(load_scenario(path))
    text = "\n".join(e.value.problems)
    assert "t.blob: expected a Binary as hex digits (e.g. 0a1bff), got 'xyz'" in text
    assert "t.u_Int8: 300 is outside Int8's range here (-128 .. 127)" in text
    assert f"t.u_UInt64: {2**60} is outside UInt64's range here (0 .. {2**53})" in text


@LOOPS
def test_a_float32_parameter_takes_the_nearest_float32(tmp_path, fmi3_fmus, use_c_loop):
    doc = {"stop_time": 0.2, "step": STEP, "components": {"t": {
        "fmu": str(fmi3_fmus["types3"]), "parameters": {**TYPES3_INPUTS, "u_Float32": 0.1,
                                                        "label": "abc", "blob": "ff01"}}}}
    rec, stats, _ = run(write_scenario(tmp_path, yaml.safe_dump(doc)), use_c_loop)
    assert stats.error is None
    assert rec["t.y_Float32"][0] == float(np.float32(0.1)) != 0.1
    assert rec["t.label_len"][0] == 3 and rec["t.blob_sum"][0] == 256


def test_a_two_dimensional_array_is_row_major_elements(tmp_path, fmi3_fmus):
    doc = {"stop_time": 0.1, "step": STEP, "components": {"a": {
        "fmu": str(fmi3_fmus["array3"]), "parameters": {"u": 0.0}}},
        "record": {"variables": ["a.grid"]}}
    rec, stats, _ = run(write_scenario(tmp_path, yaml.safe_dump(doc)))
    assert stats.error is None, stats.error
    assert rec.names == [f"a.grid[{i},{j}]" for i in (1, 2) for j in (1, 2, 3)]
    assert [rec[n][-1] for n in rec.names] == [11, 12, 13, 21, 22, 23]


def test_array_elements_and_whole_arrays_are_set_and_recorded(tmp_path, fmi3_fmus):
    doc = {"stop_time": 1.0, "step": STEP, "components": {"a": {
        "fmu": str(fmi3_fmus["array3"]), "parameters": {"u": 2.0, "gain": [1.0, 0.5, 4.0]}}},
        "events": [{"at": 0.5, "set": {"a.u[2]": -1.0}}],
        "record": {"variables": ["a.y", "a.pos[2]", "a.k"]}}
    rec, stats, _ = run(write_scenario(tmp_path, yaml.safe_dump(doc)))
    assert stats.error is None, stats.error
    assert rec.names == ["a.y[1]", "a.y[2]", "a.y[3]", "a.pos[2]", "a.k[1]", "a.k[2]"]
    np.testing.assert_array_equal(rec["a.y[1]"], 2.0)  # one element set: the others kept
    np.testing.assert_array_equal(rec["a.y[2]"], [1.0] * 5 + [-0.5] * 6)
    np.testing.assert_array_equal(rec["a.y[3]"], 8.0)
    t = np.arange(11) * STEP
    np.testing.assert_allclose(rec["a.pos[2]"], np.where(t <= 0.5, 2 * t, 1.0 - (t - 0.5)),
                               atol=1e-12)


# ------------------------------------------------------------------ refusals, CLI


def _rewrite_description(src, dst, change) -> None:
    import zipfile

    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w") as zout:
        for item in zin.infolist():
            data = zin.read(item.filename)
            if item.filename == "modelDescription.xml":
                data = change(data.decode()).encode()
            zout.writestr(item, data)


@pytest.mark.parametrize("element, message", [
    ("ModelExchange", "FMI 3.0 Model Exchange only: this workbench runs FMI 3.0 Co-Simulation "
                      "FMUs (scheduled execution is not supported)"),
    ("ScheduledExecution", "FMI 3.0 Scheduled Execution only: this workbench runs FMI 3.0 "
                           "Co-Simulation FMUs (scheduled execution is not supported)"),
])
def test_fmi3_without_co_simulation_is_refused(tmp_path, fmi3_fmus, element, message):
    from cosim.errors import FmuLoadError
    from cosim.fmu_instance import ModelInfo

    fmu = tmp_path / "other.fmu"
    _rewrite_description(fmi3_fmus["discard3"], fmu,
                         lambda x: x.replace("<CoSimulation", f"<{element}"))
    with pytest.raises(FmuLoadError) as e:
        ModelInfo(fmu)
    assert str(e.value) == f"{fmu}: {message}"


def test_fmi3_clocks_are_refused(tmp_path, fmi3_fmus):
    from cosim.errors import FmuLoadError
    from cosim.fmu_instance import ModelInfo

    fmu = tmp_path / "clocked.fmu"
    _rewrite_description(fmi3_fmus["discard3"], fmu, lambda x: x.replace(
        "</ModelVariables>", '    <Clock name="tick" valueReference="99" causality="input" '
                             'variability="discrete" intervalVariability="triggered"/>\n'
                             "  </ModelVariables>"))
    with pytest.raises(FmuLoadError) as e:
        ModelInfo(fmu)
    assert str(e.value) == (f"{fmu}: FMI 3.0 clocks are not supported (clock 'tick'); export "
                            "the model without clocked partitions")


def test_cosim_info_and_validate_on_fmi3(tmp_path, fmi3_fmus, test_fmus):
    cli = [sys.executable, "-m", "cosim.cli"]
    out = subprocess.run(cli + ["info", str(fmi3_fmus["array3"])], capture_output=True,
                         text=True, check=True).stdout
    assert "(FMI 3.0 Co-Simulation" in out
    assert ("event mode: no; early return: no; arrays: u[3], gain[3], y[3], pos[3], k[2], "
            "grid[6]") in out
    assert any(line.split()[:3] == ["y[2]", "output", "Float64"] for line in out.splitlines())
    path = mixed_scenario(tmp_path, fmi3_fmus, test_fmus)
    proc = subprocess.run(cli + ["validate", str(path)], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.startswith(f"{path}: OK (10 components, ")


def test_the_feedthrough_order_comes_from_the_fmi3_model_structure(fmi3_fmus):
    from cosim.fmu_instance import ModelInfo

    info = ModelInfo(fmi3_fmus["types3"])
    assert info.dependencies["y_Int8"] == ["u_Int8"]
    assert info.dependencies["c_Int8"] == []
    array = ModelInfo(fmi3_fmus["array3"])
    assert array.dependencies["y[1]"] == ["u[1]", "u[2]", "u[3]"]  # an array as a whole
    assert array.dependencies["pos[3]"] == []
    assert math.isclose(float(array.variables["gain[3]"].start), -3.0)


# ------------------------------------------------------------------ SSP


def test_an_ssp_package_of_fmi2_and_fmi3_components_runs_bit_for_bit(tmp_path, fmi3_fmus,
                                                                     test_fmus):
    from fmpy.ssp.ssd import read_ssd

    from cosim.cli import main

    path = mixed_scenario(tmp_path, fmi3_fmus, test_fmus)
    ssp = tmp_path / "mixed.ssp"
    assert main(["export", str(path), "--ssp", str(ssp)]) == 0
    rec_yaml, stats_yaml, _ = run(path)
    rec_ssp, stats_ssp, _ = run(ssp)
    assert stats_yaml.error is None and stats_ssp.error is None, stats_ssp.error
    assert rec_ssp.names == rec_yaml.names
    np.testing.assert_array_equal(rec_ssp.data[:rec_ssp.rows], rec_yaml.data[:rec_yaml.rows])
    ssd = read_ssd(str(ssp), validate=True)  # fmpy reads it, against the SSP 1.0 schemas
    comps = {c.name: c for c in ssd.system.elements}
    assert [k.name for k in comps["a3"].connectors if k.name.startswith("u")] == \
        ["u[1]", "u[2]", "u[3]"]  # an FMI 3 array as scalar connectors
    import zipfile

    from lxml import etree

    with zipfile.ZipFile(ssp) as zf:
        root = etree.fromstring(zf.read("SystemStructure.ssd"))
    ssd_ns = "{http://ssp-standard.org/SSP1/SystemStructureDescription}"
    t3 = next(c for c in root.iter(f"{ssd_ns}Component") if c.get("name") == "t3")
    kinds = {k.get("name"): etree.QName(k[0]).localname for k in t3.iter(f"{ssd_ns}Connector")}
    assert (kinds["u_Float32"], kinds["u_UInt64"], kinds["y_Boolean"], kinds["mode"]) == \
        ("Real", "Integer", "Boolean", "Enumeration")


def test_the_package_carries_its_step_for_other_importers(tmp_path, fmi3_fmus, test_fmus):
    """OSP libcosim reads the base step from its annotation on the DefaultExperiment; without
    ours, our reader does too (the FMUs' own default steps are 0.001 .. 0.1 s)."""
    import zipfile

    from lxml import etree

    from cosim.cli import main
    from cosim.scenario.ssp.format import ANNOTATION_TYPE

    path = mixed_scenario(tmp_path, fmi3_fmus, test_fmus, steps={"m3": 0.2})
    ssp = tmp_path / "mixed.ssp"
    assert main(["export", str(path), "--ssp", str(ssp)]) == 0
    with zipfile.ZipFile(ssp) as zf:
        ssd = zf.read("SystemStructure.ssd")
    root = etree.fromstring(ssd)
    osp = "http://opensimulationplatform.com/SSP/OSPAnnotations"
    ns = {"ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
          "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon", "osp": osp}
    fixed = root.xpath("ssd:DefaultExperiment/ssd:Annotations/ssc:Annotation"
                       "[@type='com.opensimulationplatform']/osp:Algorithm/"
                       "osp:FixedStepAlgorithm", namespaces=ns)
    assert [f.get("baseStepSize") for f in fixed] == ["0.1"]
    assert b"<osp:FixedStepAlgorithm" in ssd  # the literal prefix libcosim matches
    hints = root.xpath("ssd:System/ssd:Elements/ssd:Component/ssd:Annotations/ssc:Annotation"
                       "/osp:StepSizeHint", namespaces=ns)
    assert [(h.getparent().getparent().getparent().get("name"), h.get("value"))
            for h in hints] == [("m3", "0.2")]
    for note in root.xpath(f"ssd:Annotations[ssc:Annotation/@type='{ANNOTATION_TYPE}']",
                           namespaces=ns):
        root.remove(note)  # our annotation was the only one there
    foreign = tmp_path / "foreign.ssp"
    with zipfile.ZipFile(ssp) as zin, zipfile.ZipFile(foreign, "w") as zout:
        for item in zin.infolist():
            data = etree.tostring(root) if item.filename == "SystemStructure.ssd" else \
                zin.read(item.filename)
            zout.writestr(item, data)
    sc = load_scenario(foreign)
    assert sc.step == 0.1 and sc.components["m3"].step == 0.2
    rec, stats, _ = run(foreign)
    assert stats.error is None and rec.rows == round(STOP / STEP) + 1


# ------------------------------------------------------------------ our blocks in FMI 3.0


@pytest.mark.parametrize("name", ["pid", "msd_plant", "gain3"])
def test_our_blocks_built_as_fmi3_pass_fmpy(fmi3_blocks, name):
    path = str(fmi3_blocks[name])
    assert validate_fmu(path) == []
    result = simulate_fmu(path, stop_time=0.01, output_interval=0.001)
    assert len(result) == 11


@ALGORITHMS
@LOOPS
def test_a_casadi_block_in_both_versions_gives_the_same_bits(tmp_path, fmi3_blocks, built_fmus,
                                                             algorithm, use_c_loop):
    """The PID loop of scenarios/examples/msd_pid.yaml three times side by side: all FMI 2.0,
    an FMI 3.0 controller on an FMI 2.0 plant, all FMI 3.0 (the same CasADi C in both)."""
    plant = {"m": 1.0, "c": 2.0, "k": 20.0}
    gains = {"kp": 400.0, "ki": 200.0, "kd": 40.0, "r": 0.0}
    versions = {"a": ("msd_plant", "pid"), "b": ("msd_plant", str(fmi3_blocks["pid"])),
                "c": (str(fmi3_blocks["msd_plant"]), str(fmi3_blocks["pid"]))}
    comps, conns, events = {}, [], {}
    for tag, (p, c) in versions.items():
        comps[f"p{tag}"] = {"fmu": p, "parameters": plant}
        comps[f"c{tag}"] = {"fmu": c, "parameters": gains}
        conns += [f"p{tag}.pos -> c{tag}.y", f"c{tag}.u -> p{tag}.F"]
        events[f"c{tag}.r"] = 0.1
    doc = {"stop_time": 2.0, "step": 0.001, "algorithm": algorithm, "components": comps,
           "connections": conns, "events": [{"at": 0.5, "set": events}]}
    rec, stats, _ = run(write_scenario(tmp_path, yaml.safe_dump(doc)), use_c_loop)
    assert stats.error is None, stats.error
    for var in ("pos", "vel"):
        np.testing.assert_array_equal(rec[f"pa.{var}"], rec[f"pb.{var}"])
        np.testing.assert_array_equal(rec[f"pa.{var}"], rec[f"pc.{var}"])
    np.testing.assert_array_equal(rec["ca.u"], rec["cc.u"])
    assert np.ptp(rec["pa.pos"]) > 0.05  # it answered the step (Jacobi's delay: less damped)


def test_fmi3_instances_are_reset_and_reused_bit_for_bit(tmp_path, fmi3_fmus, test_fmus):
    path = mixed_scenario(tmp_path, fmi3_fmus, test_fmus)
    fresh, _, _ = run(path)
    with Master(resolve(load_scenario(path))) as m:
        first, s1 = m.run()
        again, s2 = m.rerun({"t3.u_Int8": -3})  # the scenario's own value: the same run
        assert s1.error is None and s2.error is None, s2.error
        assert m.pool.reused == 10  # every instance, FMI 2.0 and 3.0, came back by reset
    for rec in (first, again):
        np.testing.assert_array_equal(rec.data[:rec.rows], fresh.data[:fresh.rows])
