"""The master as an FMI 2.0 Co-Simulation importer of any FMU, on FMUs written for these tests
(tests/fmus/: typed ports, a counter that ends the simulation itself, an FMU that fails on
purpose and logs every call the master makes), in both stepping loops, against
fmpy.simulate_fmu."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import fmpy
import numpy as np
import pytest
import yaml

from cosim.errors import CosimError, ScenarioError
from cosim.master import Master
from cosim.pool import InstancePool
from cosim.scenario import load_scenario, resolve
from cosim.stop import Predicate, parse_stop_condition

from cosim_helpers import write_scenario

LOOPS = pytest.mark.parametrize("use_c_loop", [True, False], ids=["C_loop", "Python_loop"])


def scenario(tmp_path, test_fmus, doc: dict, name="scenario.yaml") -> Path:
    """A scenario file; ``fmu: typed`` names a test FMU."""
    for spec in doc["components"].values():
        spec["fmu"] = str(test_fmus[spec["fmu"]])
    return write_scenario(tmp_path, yaml.safe_dump(doc, allow_unicode=True, sort_keys=False),
                          name)


def run(path, use_c_loop=True, **kw):
    master = Master(resolve(load_scenario(path)), use_c_loop=use_c_loop, **kw)
    rec, stats = master.run()
    return rec, stats, master


def call_log(path: Path) -> list[str]:
    return path.read_text().splitlines()


def fmpy_result(path, stop, step, start_values, outputs):
    return fmpy.simulate_fmu(str(path), stop_time=stop, output_interval=step,
                             start_values=start_values, output=outputs)


# ----------------------------------------------------------------------------- values


@LOOPS
def test_string_parameters_and_inputs_reach_the_fmu(test_fmus, tmp_path, use_c_loop):
    label = "héllo wörld"  # not ASCII: encoded once, as UTF-8
    path = scenario(tmp_path, test_fmus, {
        "stop_time": 0.01, "step": 0.001,
        "components": {"t": {"fmu": "typed", "parameters": {
            "label": label, "tag": "ab", "x_in": 0.0, "n_in": 0, "b_in": False,
            "mode_in": 1}}},
        "events": [{"at": 0.005, "set": {"t.tag": "abcd"}}],
        "record": {"variables": ["t.text_len"]}})
    rec, stats, _ = run(path, use_c_loop)
    assert stats.error is None, stats.error
    n = len(label.encode())
    assert list(rec["t.text_len"]) == [n + 2] * 5 + [n + 4] * 6
    # and from the command line's --set
    sc = load_scenario(path, sets=["t.label=xyz"])
    rec, stats = Master(resolve(sc), use_c_loop=use_c_loop).run()
    assert stats.error is None and rec["t.text_len"][0] == 5


def typed_chain(tmp_path, test_fmus, record=None) -> Path:
    """counter -> a (Integer and Boolean) -> b (Enumeration, and Integer widened to Real)."""
    return scenario(tmp_path, test_fmus, {
        "stop_time": 0.05, "step": 0.001,
        "components": {
            "c": {"fmu": "counter"},
            "a": {"fmu": "typed", "parameters": {"x_in": 0.25, "mode": 2, "mode_in": 3,
                                                 "tag": ""}},
            "b": {"fmu": "typed", "step": 0.002, "parameters": {"n_in": 1, "b_in": False,
                                                                "tag": ""}}},
        "connections": ["c.count -> a.n_in", "c.odd -> a.b_in", "a.mode_out -> b.mode_in",
                        "a.n_out -> b.x_in"],
        "record": {"variables": record or ["c.count", "c.odd", "a.n_out", "a.b_out", "a.y",
                                           "a.mode_out", "b.y", "b.mode_out"]}})


@LOOPS
def test_integer_boolean_and_enumeration_connections(test_fmus, tmp_path, use_c_loop):
    rec, stats, master = run(typed_chain(tmp_path, test_fmus), use_c_loop)
    assert stats.error is None, stats.error
    # Integer and Boolean outputs are recorded on the fast path: the C loop stays in use
    assert master.used_c_loop == use_c_loop
    count = np.arange(51)  # the counter's steps taken at t_k
    np.testing.assert_array_equal(rec["c.count"], count)
    np.testing.assert_array_equal(rec["c.odd"], count % 2)
    np.testing.assert_array_equal(rec["a.n_out"], 2 * count + 2)  # Integer -> Integer
    np.testing.assert_array_equal(rec["a.b_out"], 1 - count % 2)  # Boolean -> Boolean
    np.testing.assert_array_equal(rec["a.y"], 2 * 0.25 + count + 0.5 * (count % 2) + 20)
    np.testing.assert_array_equal(rec["a.mode_out"], 3)
    np.testing.assert_array_equal(rec["b.mode_out"], 3)  # Enumeration -> Enumeration
    held = (2 * count + 2)[count // 2 * 2]  # b communicates every 2 ms: its input is held
    np.testing.assert_array_equal(rec["b.y"], 2.0 * held + 1 + 10)  # Integer -> Real (widened)


def test_typed_connections_c_and_python_loops_are_bit_identical(test_fmus, tmp_path):
    path = typed_chain(tmp_path, test_fmus)
    (rc, _, mc), (rp, _, mp) = run(path, True), run(path, False)
    assert mc.used_c_loop and not mp.used_c_loop
    assert rc.names == rp.names and rc.rows == rp.rows == 51
    np.testing.assert_array_equal(rc.data[:rc.rows], rp.data[:rp.rows])


@LOOPS
def test_integer_boolean_enumeration_and_string_events(test_fmus, tmp_path, use_c_loop):
    path = scenario(tmp_path, test_fmus, {
        "stop_time": 0.01, "step": 0.001,
        "components": {"t": {"fmu": "typed", "parameters": {
            "x_in": 0.0, "n_in": 1, "b_in": False, "mode_in": 1, "gain": 1.0, "tag": "a"}}},
        "events": [{"at": 0.004, "set": {"t.n_in": 5, "t.b_in": True, "t.mode_in": 2,
                                         "t.tag": "xyz", "t.gain": 3.0, "t.x_in": 1.0}}],
        "record": {"variables": ["t.n_out", "t.b_out", "t.mode_out", "t.text_len", "t.y",
                                 "t.n_in", "t.b_in"]}})
    rec, stats, _ = run(path, use_c_loop)
    assert stats.error is None, stats.error
    before, after = slice(0, 4), slice(4, None)
    assert set(rec["t.n_out"][before]) == {3} and set(rec["t.n_out"][after]) == {11}
    assert set(rec["t.b_out"][before]) == {1} and set(rec["t.b_out"][after]) == {0}
    assert set(rec["t.mode_out"][before]) == {1} and set(rec["t.mode_out"][after]) == {2}
    assert set(rec["t.text_len"][before]) == {5} and set(rec["t.text_len"][after]) == {7}
    assert set(rec["t.y"][after]) == {3.0 + 5 + 0.5 + 10}
    # recorded Integer and Boolean inputs the master sets are mirrored in the recording
    assert list(rec["t.n_in"]) == [1] * 4 + [5] * 7 and list(rec["t.b_in"]) == [0] * 4 + [1] * 7


def test_real_to_integer_connection_is_refused(test_fmus, tmp_path):
    path = scenario(tmp_path, test_fmus, {
        "stop_time": 0.01, "step": 0.001,
        "components": {"a": {"fmu": "typed", "parameters": {"x_in": 0, "tag": ""}},
                       "b": {"fmu": "typed"}},
        "connections": ["a.y -> b.n_in"]})
    with pytest.raises(ScenarioError) as e:
        resolve(load_scenario(path))
    assert "a.y is Real but b.n_in is Integer" in str(e.value)


# ----------------------------------------------------------------------------- ending itself


def counter_run(tmp_path, test_fmus, interval=None, stop_time=10.0, **params):
    doc = {"stop_time": stop_time, "step": 0.001,
           "components": {"c": {"fmu": "counter", "parameters": {"stop_at": 9.0, **params}}},
           "record": {"variables": ["c.count", "c.height", "c.odd"]}}
    if interval:
        doc["record"]["interval"] = interval
    return scenario(tmp_path, test_fmus, doc)


@LOOPS
def test_fmu_that_ends_the_simulation_ends_the_run_with_its_final_row(test_fmus, tmp_path,
                                                                      use_c_loop):
    rec, stats, _ = run(counter_run(tmp_path, test_fmus), use_c_loop)
    assert stats.error is None
    assert stats.ended_by == "component 'c' requested termination at t = 9 s"
    assert stats.steps == 9000 and stats.sim_time_s == pytest.approx(9.0)
    assert rec.time[-1] == pytest.approx(9.0) and rec["c.count"][-1] == 9000
    # the same as fmpy on the same grid (which repeats its last row at the terminating step)
    ref = fmpy_result(test_fmus["counter"], 10.0, 0.001, {"stop_at": 9.0},
                      ["count", "height", "odd"])
    assert len(ref) == rec.rows + 1 and ref["time"][-1] == ref["time"][-2]
    ref = ref[:-1]
    np.testing.assert_allclose(rec.time, ref["time"], rtol=0, atol=1e-12)
    for n in ("count", "height", "odd"):
        np.testing.assert_allclose(rec[f"c.{n}"], ref[n].astype(float), rtol=0, atol=1e-12)


@LOOPS
def test_the_final_row_is_written_when_termination_falls_between_record_instants(
        test_fmus, tmp_path, use_c_loop):
    rec, stats, _ = run(counter_run(tmp_path, test_fmus, interval=0.7), use_c_loop)
    assert stats.ended_by and stats.error is None
    assert list(np.round(rec.time, 9)[-3:]) == [7.7, 8.4, 9.0]
    assert rec["c.count"][-1] == 9000 and rec["c.height"][-1] == pytest.approx(9.0)


def test_cli_exits_0_and_run_json_says_who_ended_the_run(test_fmus, tmp_path):
    path = counter_run(tmp_path, test_fmus)
    out = tmp_path / "out"
    proc = subprocess.run([sys.executable, "-m", "cosim", "run", str(path), "--out", str(out),
                           "--no-progress"], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    info = json.loads((out / "run.json").read_text())
    assert info["ended_by"] == "component 'c' requested termination at t = 9 s"
    assert info["error"] is None and info["sim_time_s"] == pytest.approx(9.0)


@LOOPS
def test_discard_without_termination_is_an_error_naming_component_and_time(
        test_fmus, tmp_path, use_c_loop):
    rec, stats, _ = run(counter_run(tmp_path, test_fmus, discard_only=True), use_c_loop)
    assert stats.ended_by is None
    assert stats.error.startswith("component 'c': fmi2DoStep returned fmi2Discard at t = 9 s")
    assert "did not ask to end the simulation" in stats.error
    assert rec.rows == 9001  # everything up to the failure is kept


# ----------------------------------------------------------------------------- start values


@LOOPS
def test_initial_exact_state_outputs_take_start_values_before_initialisation(
        test_fmus, tmp_path, use_c_loop):
    path = counter_run(tmp_path, test_fmus, stop_time=0.5, rate=2.0)
    resolved = resolve(load_scenario(path))
    # what `parameters: {count: 100, height: 2.5}` gives once resolution accepts start values
    # of initial="exact" outputs (the scenario side): the master sets them before
    # fmi2EnterInitializationMode
    values = {c: dict(v) for c, v in resolved.values.items()}
    values["c"].update(count=100, height=2.5)
    rec, stats = Master(replace(resolved, values=values), use_c_loop=use_c_loop).run()
    assert stats.error is None
    assert rec["c.count"][0] == 100 and rec["c.height"][0] == 2.5
    ref = fmpy_result(test_fmus["counter"], 0.5, 0.001,
                      {"stop_at": 9.0, "rate": 2.0, "count": 100, "height": 2.5},
                      ["count", "height"])
    assert len(ref) == rec.rows
    np.testing.assert_allclose(rec["c.count"], ref["count"], rtol=0, atol=1e-12)
    np.testing.assert_allclose(rec["c.height"], ref["height"], rtol=0, atol=1e-12)


@LOOPS
def test_typed_fmu_alone_matches_fmpy_simulate_fmu(test_fmus, tmp_path, use_c_loop):
    start = {"label": "ünïcode", "tag": "t", "mode": 3, "mode_in": 2, "n_in": 7, "b_in": True,
             "x_in": 0.125, "gain": -1.5}
    path = scenario(tmp_path, test_fmus, {
        "stop_time": 0.02, "step": 0.001,
        "components": {"t": {"fmu": "typed", "parameters": start}},
        "record": {"variables": ["t.*"]}})
    rec, stats, _ = run(path, use_c_loop)
    assert stats.error is None, stats.error
    outputs = ["y", "n_out", "mode_out", "text_len", "b_out"]
    ref = fmpy_result(test_fmus["typed"], 0.02, 0.001, start, outputs)
    assert len(ref) == rec.rows == 21
    for n in outputs:
        np.testing.assert_allclose(rec[f"t.{n}"], ref[n].astype(float), rtol=0, atol=1e-12,
                                   err_msg=n)


# ----------------------------------------------------------------------------- failures


def faulty_pair(tmp_path, test_fmus, where=0, status=3, algorithm="gauss-seidel"):
    """ok0 -> bad -> ok1 (in that order); bad fails at t = 0.5 s (or in initialisation)."""
    comps = {}
    for name, fail_at in (("ok0", -1.0), ("bad", 0.5 if where == 0 else 0.0), ("ok1", -1.0)):
        comps[name] = {"fmu": "faulty", "parameters": {
            "fail_at": fail_at, "fail_status": status, "fail_where": where,
            "call_log": str(tmp_path / f"{name}.log")}}
    comps["ok0"]["parameters"]["u"] = 1.0
    return scenario(tmp_path, test_fmus, {
        "stop_time": 1.0, "step": 0.001, "algorithm": algorithm, "components": comps,
        "connections": ["ok0.y -> bad.u", "bad.y -> ok1.u"],
        "record": {"variables": ["ok1.y"]}})


def assert_legal(log: list[str]) -> None:
    assert not [line for line in log if line.startswith("ILLEGAL")], log


@LOOPS
@pytest.mark.parametrize("status", [3, 4], ids=["fmi2Error", "fmi2Fatal"])
def test_after_a_failed_step_the_instance_is_only_freed(test_fmus, tmp_path, use_c_loop,
                                                        status):
    rec, stats, _ = run(faulty_pair(tmp_path, test_fmus, status=status), use_c_loop)
    name = {3: "fmi2Error", 4: "fmi2Fatal"}[status]
    assert stats.error.startswith(f"component 'bad': fmi2DoStep returned {name} at t = 0.5 s")
    assert "failing on purpose" in stats.error
    bad = call_log(tmp_path / "bad.log")
    assert_legal(bad)
    assert bad[-2:] == [f"fmi2DoStep -> {status}", "fmi2FreeInstance"]  # no fmi2Terminate
    for ok in ("ok0", "ok1"):
        log = call_log(tmp_path / f"{ok}.log")
        assert_legal(log)
        assert log[-2:] == ["fmi2Terminate", "fmi2FreeInstance"]
    assert rec.rows == 501  # rows up to t = 0.5 s are kept


def test_failure_in_initialisation_terminates_only_initialised_instances(test_fmus, tmp_path):
    # jacobi keeps the declared order: ok0 leaves initialisation before bad fails, ok1 never
    rec, stats, _ = run(faulty_pair(tmp_path, test_fmus, where=1, algorithm="jacobi"))
    assert stats.error.startswith("component 'bad': fmi2ExitInitializationMode returned "
                                  "fmi2Error at t = 0 s")
    logs = {n: call_log(tmp_path / f"{n}.log") for n in ("ok0", "bad", "ok1")}
    for log in logs.values():
        assert_legal(log)
    assert logs["ok0"][-3:] == ["fmi2ExitInitializationMode", "fmi2Terminate",
                                "fmi2FreeInstance"]
    assert logs["bad"][-2:] == ["fmi2ExitInitializationMode -> 3", "fmi2FreeInstance"]
    assert logs["ok1"][-2:] == ["fmi2EnterInitializationMode", "fmi2FreeInstance"]


def test_a_normal_run_terminates_and_frees_every_instance(test_fmus, tmp_path):
    path = faulty_pair(tmp_path, test_fmus)
    sc = load_scenario(path, sets=["bad.fail_at=-1"])
    rec, stats = Master(resolve(sc)).run()
    assert stats.error is None and stats.ended_by is None
    for n in ("ok0", "bad", "ok1"):
        log = call_log(tmp_path / f"{n}.log")
        assert_legal(log)
        assert log == ["fmi2Instantiate", "fmi2SetupExperiment", "fmi2EnterInitializationMode",
                       "fmi2ExitInitializationMode", "fmi2Terminate", "fmi2FreeInstance"]


# ----------------------------------------------------------------------------- reuse


def test_rerun_with_other_values_is_bit_identical_to_a_fresh_run(built_fmus, tmp_path):
    from test_master import MSD_PID

    path = write_scenario(tmp_path, MSD_PID)
    pool = InstancePool()
    with Master(resolve(load_scenario(path)), pool=pool) as master:
        first, st1 = master.run()
        again, st2 = master.rerun({"ctrl.kp": 200.0, "plant.m": 2.0})
        back, st3 = master.rerun({})
    pool.close()
    assert pool.reused == 4  # two instances, taken back twice with fmi2Reset
    fresh, _ = Master(resolve(load_scenario(path, sets=["ctrl.kp=200", "plant.m=2"]))).run()
    np.testing.assert_array_equal(again.data[:again.rows], fresh.data[:fresh.rows])
    np.testing.assert_array_equal(back.data[:back.rows], first.data[:first.rows])
    assert not np.array_equal(first.data[:first.rows], again.data[:again.rows])
    assert st1.setup_time_s > 0 and st2.setup_time_s > 0


@LOOPS
def test_reuse_after_a_failed_run_is_bit_identical_to_a_fresh_run(test_fmus, tmp_path,
                                                                   use_c_loop):
    path = faulty_pair(tmp_path, test_fmus)
    with Master(resolve(load_scenario(path)), use_c_loop=use_c_loop) as master:
        _, failed = master.run()
        assert failed.error is not None
        rec, stats = master.rerun({"bad.fail_at": -1.0})
        assert master.pool.reused == 3
    assert stats.error is None
    bad = call_log(tmp_path / "bad.log")
    assert_legal(bad)
    i = bad.index("fmi2DoStep -> 3")
    assert bad[i + 1] == "fmi2Reset"  # after fmi2Error: reset, never terminate
    fresh, _ = Master(resolve(load_scenario(path, sets=["bad.fail_at=-1"])),
                      use_c_loop=use_c_loop).run()
    np.testing.assert_array_equal(rec.data[:rec.rows], fresh.data[:fresh.rows])


def test_reuse_after_an_fmu_ended_the_run(test_fmus, tmp_path):
    path = counter_run(tmp_path, test_fmus, stop_time=1.0, **{"stop_at": 0.5})
    with Master(resolve(load_scenario(path))) as master:
        rec1, st1 = master.run()
        rec2, st2 = master.rerun({"c.stop_at": -1.0})
    assert st1.ended_by and st2.ended_by is None and rec2.rows == 1001
    fresh, _ = Master(resolve(load_scenario(path, sets=["c.stop_at=-1"]))).run()
    np.testing.assert_array_equal(rec2.data[:rec2.rows], fresh.data[:fresh.rows])


def test_rerun_values_are_checked(test_fmus, tmp_path):
    path = typed_chain(tmp_path, test_fmus)
    master = Master(resolve(load_scenario(path)))
    with pytest.raises(ScenarioError, match="a.n_in is connected"):
        master.rerun({"a.n_in": 3})
    with pytest.raises(ScenarioError, match="'medium' is not an item of Mode"):
        master.rerun({"a.mode": "medium"})  # an Enumeration takes its item names or values
    with pytest.raises(ScenarioError, match="has no variable 'nope'"):
        master.rerun({"a.nope": 1})


# ----------------------------------------------------------------------------- stop conditions


@LOOPS
def test_a_stop_condition_ends_the_run_at_the_first_row_where_it_holds(test_fmus, tmp_path,
                                                                       use_c_loop):
    path = counter_run(tmp_path, test_fmus, interval=0.01)
    rec, stats, master = run(path, use_c_loop, stop_when="c.height > 3.456")
    assert master.used_c_loop == use_c_loop
    assert stats.error is None
    assert stats.ended_by == "stop condition c.height > 3.456 at t = 3.46 s"
    assert rec.time[-1] == pytest.approx(3.46) and rec["c.height"][-2] <= 3.456
    assert stats.sim_time_s == pytest.approx(3.46)
    whole, _, _ = run(path, use_c_loop)
    np.testing.assert_array_equal(rec.data[:rec.rows], whole.data[:rec.rows])


def test_a_predicate_stops_a_run_and_reads_signals_not_recorded(test_fmus, tmp_path):
    path = counter_run(tmp_path, test_fmus)
    cond = Predicate(("c.count",), lambda t, n: n >= 1234 or not math.isfinite(n),
                     "count reached 1234")
    rec, stats, _ = run(path, stop_when=cond)
    assert stats.ended_by == "stop condition count reached 1234 at t = 1.234 s"
    assert rec["c.count"][-1] == 1234
    # a signal the recording does not hold is recorded for the condition
    doc = yaml.safe_load(path.read_text())
    doc["record"]["variables"] = ["c.odd"]
    rec, stats, _ = run(write_scenario(tmp_path, yaml.safe_dump(doc), "b.yaml"),
                        stop_when="abs(c.height) >= 0.5")
    assert "c.height" in rec and stats.ended_by.endswith("at t = 0.5 s")


def test_stop_conditions_are_checked(test_fmus, tmp_path):
    assert parse_stop_condition("abs(plant.f[3]) >= -2e1").text == "abs(plant.f[3]) >= -20"
    for bad in ("plant.f >> 3", "f > 3", "abs(plant.f > 3", "plant.f > x"):
        with pytest.raises(CosimError, match="stop condition"):
            parse_stop_condition(bad)
    path = counter_run(tmp_path, test_fmus)
    with pytest.raises(CosimError, match="no variable 'c.nope'"):
        Master(resolve(load_scenario(path)), stop_when="c.nope > 1")


# ----------------------------------------------------------------------------- timing


@LOOPS
def test_component_times_and_overhead_add_up_to_the_loop_time(test_fmus, tmp_path, use_c_loop):
    rec, stats, _ = run(typed_chain(tmp_path, test_fmus), use_c_loop)
    d = stats.as_dict()
    total = sum(d["component_time_s"].values()) + d["master_overhead_s"]
    assert d["master_overhead_s"] >= 0 and all(v > 0 for v in d["component_time_s"].values())
    assert abs(total - d["wall_time_s"]) <= 0.01 * d["wall_time_s"]
    assert d["setup_time_s"] > 0 and d["init_time_s"] > 0
    assert d["real_time_factor"] == pytest.approx(d["sim_time_s"] / d["wall_time_s"])


def test_the_plant_and_controllers_reused_for_a_batch_match_fresh_runs(built_fmus):
    # the studies' case: the paper's point inspection (MuJoCo plant, CasADi controllers)
    sc = load_scenario(Path(__file__).parents[1] / "scenarios/paper/point_inspection.yaml",
                       variant="proposed_flow0.5")
    resolved = resolve(replace(sc, stop_time=0.3, metrics={}))  # its windows lie later
    fresh, _ = Master(resolved).run()
    with Master(resolved) as master:
        master.run()
        reused, stats = master.rerun({})
        assert master.pool.reused == len(resolved.models)
    assert stats.error is None
    np.testing.assert_array_equal(reused.data[:reused.rows], fresh.data[:fresh.rows])


def test_the_state_machine_allows_only_what_fmi_2_allows():
    from cosim.lifecycle import Lifecycle

    life = Lifecycle()
    assert not life.allows("fmi2Terminate") and not life.allows("fmi2DoStep")
    for call in ("fmi2SetupExperiment", "fmi2SetReal", "fmi2EnterInitializationMode"):
        assert life.allows(call)
        life.after(call, 0)
    assert life.state == "initializing" and not life.allows("fmi2Terminate")
    life.after("fmi2ExitInitializationMode", 0)
    assert life.allows("fmi2DoStep") and life.initialized
    life.after("fmi2DoStep", 2)  # fmi2Discard
    assert life.state == "step_failed" and life.allows("fmi2GetBooleanStatus")
    assert life.allows("fmi2Terminate") and not life.allows("fmi2DoStep")
    life.after("fmi2GetRealStatus", 3)  # fmi2Error
    assert [c for c in ("fmi2Terminate", "fmi2SetReal", "fmi2GetReal", "fmi2DoStep",
                        "fmi2Reset", "fmi2FreeInstance") if life.allows(c)] == \
        ["fmi2Reset", "fmi2FreeInstance"]
    life.after("fmi2Reset", 0)
    assert life.state == "instantiated"
    life.after("fmi2SetReal", 4)  # fmi2Fatal
    assert not life.reusable and [c for c in ("fmi2Reset", "fmi2FreeInstance")
                                  if life.allows(c)] == ["fmi2FreeInstance"]
