"""The master: closed loop against python-control, fmpy equivalence, ordering, multirate,
events, recording and failures."""

from __future__ import annotations

import json

import control
import fmpy
import numpy as np
import pytest
import yaml

from cosim.errors import ScenarioError
from cosim.fmu_instance import ModelInfo
from cosim.master import Master, feedthrough_order
from cosim.recording import Recording
from cosim.run_files import run_file
from cosim.scenario import load_scenario, resolve
from cosim import registry

from cosim_helpers import run_text, write_scenario

MSD_PID = """
name: loop
stop_time: 2.0
step: 0.001
components:
  plant: {fmu: msd_plant, parameters: {m: 1.5, c: 3.0, k: 40.0}}
  ctrl: {fmu: pid, parameters: {kp: 300.0, ki: 150.0, kd: 20.0, r: 0.0}}
connections:
  - plant.pos -> ctrl.y
  - ctrl.u -> plant.F
events:
  - {at: 0.25, set: {ctrl.r: 0.1}}
record: {variables: [plant.pos, ctrl.u]}
"""


def test_closed_loop_matches_python_control(built_fmus, tmp_path):
    rec, stats = run_text(tmp_path, MSD_PID)
    assert stats.error is None
    m, c, k, T = 1.5, 3.0, 40.0, 1e-3
    kp, ki, kd = 300.0, 150.0, 20.0
    plant = control.c2d(control.ss([[0, 1], [-k / m, -c / m]], [[0], [1 / m]], [[1, 0]], 0),
                        T, method="zoh")
    pid = control.ss([[1, 0], [0, 0]], [[T], [1]], [[ki, -kd / T]], [[kp + kd / T]], T)
    closed = control.feedback(control.series(pid, plant), 1)
    t = np.arange(2001) * T
    r = np.where(t >= 0.25 - 1e-12, 0.1, 0.0)
    y = control.forced_response(closed, T=t, U=r).outputs
    assert rec.rows == 2001
    np.testing.assert_allclose(rec.time, t, atol=1e-12)
    assert np.max(np.abs(rec["plant.pos"] - y)) < 1e-9
    assert np.max(np.abs(y)) > 0.05  # the step response is not trivially zero


def _inputs_at_start(info: ModelInfo) -> dict:
    """Every input's start value, of its type (fmpy gives start values as text)."""
    def typed(v):
        if v.type == "Boolean":
            return str(v.start).lower() in ("true", "1")
        return int(v.start) if v.type == "Integer" else float(v.start)
    return {n: typed(v) for n, v in info.variables.items() if v.causality == "input"}


@pytest.mark.parametrize("name", registry.standalone())  # a HIL FMU: tests/test_hil_*.py
def test_each_fmu_alone_matches_fmpy_simulate(built_fmus, tmp_path, name):
    path = built_fmus[name]
    info = ModelInfo(path)
    step = info.md.defaultExperiment.stepSize if info.md.defaultExperiment and \
        info.md.defaultExperiment.stepSize else 1e-3
    inputs = _inputs_at_start(info)
    doc = {"name": "alone", "stop_time": 40 * float(step), "step": float(step),
           "components": {"c": {"fmu": str(path),
                                "parameters": dict(inputs)}},
           "record": {"variables": ["c.*"]}}
    text = yaml.safe_dump(doc)
    rec, stats = run_text(tmp_path, text)
    assert stats.error is None, stats.error
    outputs = [n for n in info.names("output") if info.variables[n].type == "Real"]
    ref = fmpy.simulate_fmu(str(path), stop_time=40 * float(step), output_interval=float(step),
                            start_values=dict(inputs),
                            output=outputs)
    assert len(ref) == rec.rows
    for n in outputs:
        np.testing.assert_array_equal(rec[f"c.{n}"], ref[n], err_msg=n)


CHAIN = """
name: chain
stop_time: 0.05
step: 0.001
algorithm: {alg}
components:
  src: {{fmu: ramp, parameters: {{rate: 3.0, x: 1.0}}}}
  g1: {{fmu: gain, parameters: {{k: 1.0}}}}
  g2: {{fmu: gain, parameters: {{k: 1.0}}}}
  g3: {{fmu: gain, parameters: {{k: 1.0}}}}
connections: [src.y -> g1.u, g1.y -> g2.u, g2.y -> g3.u]
record: {{variables: [src.y, g3.y]}}
"""


def test_gauss_seidel_and_jacobi_differ_by_one_step_per_feedthrough_link(built_fmus, tmp_path):
    gs, _ = run_text(tmp_path, CHAIN.format(alg="gauss-seidel"))
    jac, _ = run_text(tmp_path, CHAIN.format(alg="jacobi"))
    np.testing.assert_array_equal(gs["g3.y"], gs["src.y"])  # no delay through feedthrough
    np.testing.assert_array_equal(jac["src.y"], gs["src.y"])
    np.testing.assert_array_equal(jac["g3.y"][3:], gs["g3.y"][:-3])  # three links, three steps
    assert not np.array_equal(jac["g3.y"][2:], gs["g3.y"][:-2])


def test_feedthrough_order_puts_sources_first(built_fmus, tmp_path):
    path = write_scenario(tmp_path, CHAIN.format(alg="gauss-seidel").replace(
        "src: {fmu: ramp", "zz: {fmu: ramp").replace("src.y", "zz.y"))
    order = feedthrough_order(resolve(load_scenario(path)))
    assert order.index("zz") < order.index("g1") < order.index("g2") < order.index("g3")


def test_algebraic_loop_is_reported_with_its_variables(built_fmus, tmp_path):
    text = """
    stop_time: 0.01
    step: 0.001
    components:
      a: {fmu: gain}
      b: {fmu: gain}
    connections: [a.y -> b.u, b.y -> a.u]
    """
    path = write_scenario(tmp_path, text)
    # a scenario error (a check at validation): refused by resolution, at a connection on the cycle
    with pytest.raises(ScenarioError) as e:
        resolve(load_scenario(path))
    msg = str(e.value)
    assert "algebraic loop" in msg and "a.y -> b.u" in msg and "b.y -> a.u" in msg
    assert msg.startswith(f"{path}:7:")


def test_multirate_holds_a_slow_components_output(built_fmus, tmp_path):
    text = """
    stop_time: 0.02
    step: 0.001
    components:
      src: {fmu: ramp, parameters: {rate: 1.0}}
      slow: {fmu: gain, step: 0.005, parameters: {k: 2.0, T_s: 0.005}}
    connections: [src.y -> slow.u]
    record: {variables: [src.y, slow.y]}
    """
    rec, stats = run_text(tmp_path, text)
    assert stats.error is None
    k = np.arange(rec.rows)
    held = 2.0 * 0.001 * (k // 5 * 5)  # sampled at t = 0, 5, 10, ... ms and held
    np.testing.assert_allclose(rec["slow.y"], held, atol=1e-15)
    assert stats.component_steps == {"src": 20, "slow": 4}


def test_vector_connections_expand_element_wise(built_fmus, tmp_path):
    text = """
    stop_time: 0.003
    step: 0.001
    components:
      a: {fmu: gain3, parameters: {k: 2.0, u: [1.0, 2.0, 3.0]}}
      b: {fmu: gain3, parameters: {k: 10.0}}
    connections: [a.y -> b.u]
    record: {variables: [b.y]}
    """
    rec, _ = run_text(tmp_path, text)
    assert [rec[f"b.y[{i}]"][-1] for i in (1, 2, 3)] == [20.0, 40.0, 60.0]


@pytest.mark.parametrize("use_c_loop", [True, False], ids=["C_loop", "Python_loop"])
def test_events_and_variants_and_sets(built_fmus, tmp_path, use_c_loop):
    text = """
    stop_time: 0.01
    step: 0.001
    components:
      g: {fmu: gain, parameters: {k: 1.0, u: 1.0}}
    events: [{at: 0.005, set: {g.u: 4.0}}, {at: 0.005, set: {g.k: 2.0}}]
    record: {variables: [g.y]}
    variants:
      double: {g.k: 2.0}
    """
    rec, _ = run_text(tmp_path, text, use_c_loop=use_c_loop)
    # both events at 5 ms are applied: u = 4 and k = 2
    assert list(rec["g.y"][:5]) == [1.0] * 5 and list(rec["g.y"][5:]) == [8.0] * 6
    rec, _ = run_text(tmp_path, text, variant="double", sets=["g.u=3"], use_c_loop=use_c_loop)
    assert rec["g.y"][0] == 6.0 and rec["g.y"][-1] == 8.0


def test_failure_stops_the_run_and_keeps_what_was_recorded(built_fmus, tmp_path):
    # a mass of 1e-300 kg makes the exact discretisation overflow within a few steps
    text = """
    name: diverge
    stop_time: 1.0
    step: 0.001
    components:
      plant: {fmu: msd_plant, parameters: {m: 1.0e-300, F: 1.0}}
    record: {variables: [plant.pos]}
    """
    path = write_scenario(tmp_path, text)
    outcomes = run_file(path, out_dir=tmp_path / "out")
    o = outcomes[0]
    assert o.stats.error is not None
    assert "'plant'" in o.stats.error and "fmi2DoStep" in o.stats.error and "t = " in o.stats.error
    info = json.loads((tmp_path / "out" / "run.json").read_text())
    assert info["error"] == o.stats.error
    saved = Recording.read_npz(tmp_path / "out" / "recording.npz")
    assert saved.rows == o.recording.rows >= 1
    assert (tmp_path / "out" / "recording.csv").read_text().startswith("time,plant.pos")


def test_outputs_written_csv_npz_run_json_metrics(built_fmus, tmp_path):
    path = write_scenario(tmp_path, MSD_PID + """
metrics:
  final: {type: final, signal: plant.pos}
  peak_u: {type: max_abs, signal: ctrl.u}
""")
    outcomes = run_file(path, out_dir=tmp_path / "res")
    out = tmp_path / "res"
    run = json.loads((out / "run.json").read_text())
    for key in ("sim_time_s", "wall_time_s", "steps", "component_time_s"):
        assert key in run
    assert run["steps"] == 2000 and run["sim_time_s"] == pytest.approx(2.0)
    assert set(run["component_time_s"]) == {"plant", "ctrl"}
    csv = np.loadtxt(out / "recording.csv", delimiter=",", skiprows=1)
    npz = Recording.read_npz(out / "recording.npz")
    np.testing.assert_array_equal(csv[:, 1], npz["plant.pos"])
    mets = json.loads((out / "metrics.json").read_text())
    assert mets["final"] == pytest.approx(npz["plant.pos"][-1])
    assert mets["peak_u"] == pytest.approx(np.max(np.abs(npz["ctrl.u"])))
    assert outcomes[0].metrics == mets


def test_record_interval_decimates(built_fmus, tmp_path):
    rec, _ = run_text(tmp_path, MSD_PID.replace("record: {variables",
                                                "record: {interval: 0.01, variables"))
    assert rec.rows == 201
    np.testing.assert_allclose(np.diff(rec.time), 0.01, atol=1e-12)


def test_realtime_pacing_keeps_the_loop_at_the_wall_clock(built_fmus, tmp_path):
    text = """
    stop_time: 0.3
    step: 0.001
    realtime: true
    components:
      g: {fmu: gain, parameters: {u: 1.0}}
    """
    rec, stats = run_text(tmp_path, text)
    assert stats.error is None
    assert 0.3 <= stats.wall_time_s < 0.6


KERNEL_CASES = {
    "closed_loop": MSD_PID.replace("record: {variables: [plant.pos, ctrl.u]}",
                                   "record: {interval: 0.002, variables: [plant.pos, ctrl.u]}"),
    "jacobi_chain": CHAIN.format(alg="jacobi"),
    "multirate": """
    stop_time: 0.05
    step: 0.001
    components:
      src: {fmu: ramp, parameters: {rate: 1.0}}
      slow: {fmu: gain, step: 0.005, parameters: {k: 2.0, T_s: 0.005}}
      g: {fmu: gain3, step: 0.002, parameters: {T_s: 0.002}}
    connections: [src.y -> slow.u, "slow.y -> g.u[1]", "src.y -> g.u[2]", "src.y -> g.u[3]"]
    events: [{at: 0.02, set: {src.rate: -3.0}}]
    """,
    "recorded_inputs": MSD_PID.replace("record: {variables: [plant.pos, ctrl.u]}",
                                       "record: {variables: [plant.pos, ctrl.u, ctrl.r, ctrl.y, "
                                       "ctrl.kp, plant.F]}"),
    "failure": """
    stop_time: 1.0
    step: 0.001
    components:
      plant: {fmu: msd_plant, parameters: {m: 1.0e-300, F: 1.0}}
    """,
}


@pytest.mark.parametrize("case", list(KERNEL_CASES))
def test_c_loop_and_python_loop_are_bit_identical(built_fmus, tmp_path, case):
    from cosim.stepping import c_loop

    assert c_loop.library() is not None  # the same C compiler builds the FMUs
    path = write_scenario(tmp_path, KERNEL_CASES[case])
    runs = [Master(resolve(load_scenario(path)), use_c_loop=flag) for flag in (True, False)]
    (rec_c, st_c), (rec_py, st_py) = [m.run() for m in runs]
    assert runs[0].used_c_loop and not runs[1].used_c_loop
    assert st_c.error == st_py.error and st_c.steps == st_py.steps
    assert rec_c.rows == rec_py.rows > 0
    np.testing.assert_array_equal(rec_c.data[:rec_c.rows], rec_py.data[:rec_py.rows])
    assert set(st_c.component_time_s) == set(st_py.component_time_s)
