"""The FMI 2.0 contract every project FMU keeps, one parametrised test per clause over every FMU
of cosim.registry (and each value of the FMUs' Enumerations that select a law):

- fmpy validate finds no problem;
- ModelStructure/Outputs tells the truth: an output changes on an fmi2SetReal alone only if it
  declares that input (so a declared no-feedthrough FMU's outputs do not move), and the inputs do
  reach the outputs over a run;
- a run is deterministic; a different ``seed`` (where the FMU has one) gives a different run;
- fmi2Get/Set/FreeFMUstate replays a run bit for bit, restorable twice;
- fmi2Reset replays a run, and with the defaults gives a fresh instance's run;
- non-finite inputs and parameters are refused naming the variable, and nothing of them is kept;
- fixed parameters are refused after initialization naming the variable, tunable ones taken;
- a communication step that is not a whole multiple of the sample period is refused;
- the FMU runs in a Python that has only fmpy (no casadi, mujoco, controllers, fmus, cosim),
  with the same outputs bit for bit, and loads its bundled libraries from its own binaries.

Each FMU is driven by an *exercise* (parameters and inputs that make its run non-trivial: noise
on, a contact, a law switched on); FMU-specific physics stays in the FMU's own test file.
"""

from __future__ import annotations

import json
import math
import subprocess
import zipfile
from dataclasses import dataclass, field
from typing import Callable

import numpy as np
import pytest
from fmpy.fmi1 import FMICallException
from fmpy.validation import validate_fmu

from cosim import registry
from fmu_driver import FmuDriver, extracted, fmpy_only_python

NON_FINITE = (math.nan, math.inf, -math.inf)


@dataclass(frozen=True)
class Exercise:
    """How to run one FMU so that its contract checks have something to check."""

    params: dict = field(default_factory=dict)  # scalar names; an Enumeration by item name
    inputs: Callable | None = None  # t (array) -> {scalar input: values}; the rest: excitation
    steps: int = 200
    h: float | None = None  # communication step; default: the FMU's default experiment step
    sample_period: str = "T_s"  # the parameter every communication step is a multiple of


def _plant_inputs(t):
    tau = [0.0, 25.0, 10.0, 0.0, 1.0, 0.0]
    return {**{f"tau[{i + 1}]": np.full_like(t, x) for i, x in enumerate(tau)},
            "v_current_B[1]": 0.0 * t, "v_current_B[2]": -0.5 * (t > 0.05),
            "v_current_B[3]": 0.0 * t}


def _pressing(t):
    """A probe pressing a pipe with about 10 N, slightly tilted, the force fluctuating, with the
    echo of a 2.8 mm steel wall (2 d / v at the gauge's default 5740 m/s)."""
    force = 10.0 + 0.3 * np.sin(2 * np.pi * 7.0 * t) + 0.2 * np.sin(2 * np.pi * 13.0 * t)
    return {"contact_normal_force": force, "probe_tilt": np.full_like(t, 0.05),
            "in_contact": np.ones_like(t), "echo_time": np.full_like(t, 2 * 2.8e-3 / 5740.0),
            "echo_amplitude": np.ones_like(t)}


def _contact_wrench(t):
    """Pressing down with 10 N (F_d_B) against an estimated 9-11 N: the force law runs."""
    return {"F_d_B[3]": np.full_like(t, -10.0), "F_ext_B[3]": 10.0 + np.sin(2 * np.pi * 3.0 * t)}


EXERCISES: dict[str, Exercise] = {
    "plant": Exercise(inputs=_plant_inputs, sample_period="physics_dt"),
    "flow": Exercise(params={"seed": 9, "series_file": "flow_series.csv", "mean_speed": 0.5,
                             "turbulence_intensity": 0.2, "turbulence_time_constant": 0.3}),
    "gauge": Exercise(params={"measurement_interval": 0.1, "seed": 8}, inputs=_pressing,
                      steps=300, h=0.01),
    "admittance": Exercise(inputs=_contact_wrench),
    "task": Exercise(h=0.05),  # 10 s: approach, contact, hold and path
    "excitation": Exercise(params={"t_start": 0.0}),  # the motion from t = 0, not at rest
}
#: the laws an FMU selects with an Enumeration: each runs the whole contract
LAWS = {"admittance": [{"law": "traditional"}, {"law": "variable"}],
        "position_controller": [{"control_law": law}
                                for law in ("ctc", "ctc_usde", "ctc_usde_st",
                                            "ctc_usde_st_implicit")],
        "task": [{"inspection": "point"}, {"inspection": "path"}]}

#: every clause that runs the FMU: the FMUs that run on their own (a HIL FMU needs its slave:
#: tests/test_hil_fmu.py runs the clauses that apply to it against the emulator)
CASES = [pytest.param((name, law), id=name + "".join(f"-{v}" for v in law.values()))
         for name in registry.standalone() for law in LAWS.get(name, [{}])]
FMUS = registry.names()  # validation: every FMU


# ----------------------------------------------------------------------------- helpers
@dataclass
class Case:
    """One FMU with its exercise: parameters, communication step, inputs of every step."""

    name: str
    path: object
    params: dict
    h: float
    inputs: list[str]
    values: np.ndarray  # (steps, inputs)
    exercise: Exercise

    def driver(self, params: dict | None = None, **kw) -> FmuDriver:
        return FmuDriver(self.path, self.params if params is None else params, **kw)

    def run(self, d: FmuDriver, values=None, steps=None) -> np.ndarray:
        values = self.values if values is None else values
        n = len(values) if steps is None else steps
        return d.run(n, d.output_names(), self.inputs, values[:n], h=self.h)

    def fresh_run(self, params: dict | None = None, values=None) -> np.ndarray:
        d = self.driver(params)
        out = self.run(d, values)
        d.close()
        return out


def excitation(d: FmuDriver, names: list[str], t: np.ndarray) -> np.ndarray:
    """Each input about its start value: start + 0.1 (1 + |start|) sin(2 pi f_i t + i)."""
    cols = []
    for i, n in enumerate(names):
        s = float(d.vars[n].start or 0.0)
        cols.append(s + 0.1 * (1 + abs(s)) * np.sin(2 * np.pi * (1.0 + 0.37 * i) * t + i))
    return np.column_stack(cols) if cols else np.empty((len(t), 0))


def make_case(built_fmus, name: str, law: dict) -> Case:
    ex = EXERCISES.get(name, Exercise())
    path = built_fmus[name]
    probe = FmuDriver(path, initialize=False)
    h = ex.h or probe.h
    inputs = [v.name for v in probe.md.modelVariables
              if v.causality == "input" and v.type == "Real"]
    t = h * np.arange(ex.steps)  # the time at the start of each step
    values = excitation(probe, inputs, t)
    for n, col in (ex.inputs(t) if ex.inputs else {}).items():
        values[:, inputs.index(n)] = col
    probe.close()
    return Case(name, path, {**ex.params, **law}, h, inputs, values, ex)


@pytest.fixture
def case(built_fmus, request) -> Case:
    return make_case(built_fmus, *request.param)


def parametrize_cases(f):
    return pytest.mark.parametrize("case", CASES, indirect=True)(f)


def declared_dependencies(d: FmuDriver) -> dict[str, set[str]]:
    return {u.variable.name: {x.name for x in (u.dependencies or [])} for u in d.md.outputs}


def non_trivial(trajectory: np.ndarray) -> bool:
    """Some output moves during the run: a comparison of two runs then means something."""
    return trajectory.size > 0 and np.ptp(trajectory, axis=0).max() > 0


# ----------------------------------------------------------------------------- clauses
@pytest.mark.parametrize("name", FMUS)
def test_fmpy_validate_finds_no_problem(built_fmus, name):
    assert validate_fmu(str(built_fmus[name])) == []


@parametrize_cases
def test_outputs_change_only_through_declared_dependencies(case):
    d = case.driver()
    base = case.values[0]
    d.set_many(dict(zip(case.inputs, base)))
    names, deps = d.output_names(), declared_dependencies(d)
    o0 = d.outputs()
    seen = 0
    for i, name in enumerate(case.inputs):
        d.set(name, base[i] + 0.5 * (1 + abs(base[i])))
        changed = [names[j] for j in np.flatnonzero(d.outputs() != o0)]
        for out in changed:
            assert name in deps[out], f"{case.name}.{out} moved with {name}, not declared"
        seen += len(changed)
        d.set(name, base[i])
        assert np.array_equal(d.outputs(), o0)  # reading has no side effect
    d.close()
    if any(deps.values()):  # the check above saw the feedthrough it allows
        assert seen > 0
    if case.inputs:  # and the inputs reach the outputs through the state
        pushed = case.values + 0.5 * (1 + np.abs(case.values))
        assert not np.array_equal(case.fresh_run(values=pushed), case.fresh_run())


@parametrize_cases
def test_deterministic_for_a_seed(case):
    first = case.fresh_run()
    assert non_trivial(first)
    assert np.array_equal(first, case.fresh_run())
    if any(v.name == "seed" for v in extracted(case.path)[0].modelVariables):
        seed = int(case.params.get("seed", 1))
        other = case.fresh_run({**case.params, "seed": seed + 1})
        assert not np.array_equal(first, other), "the seed changes nothing"


@parametrize_cases
def test_fmu_state_replays_a_run(case):
    d = case.driver()
    assert d.md.coSimulation.canGetAndSetFMUstate
    half = len(case.values) // 2
    case.run(d, steps=half)
    saved = d.save_state()
    first = case.run(d, case.values[half:])
    assert non_trivial(first)
    for _ in range(2):  # a state can be restored more than once
        d.restore_state(saved)
        assert np.array_equal(case.run(d, case.values[half:]), first)
    d.free_state(saved)
    d.close()


@parametrize_cases
def test_reset_replays_a_run(case):
    d = case.driver()
    first = case.run(d)
    d.reset()
    assert np.array_equal(case.run(d), first)
    d.reset({})  # the defaults: as a fresh instance with no parameters set
    assert np.array_equal(case.run(d), case.fresh_run({}))
    d.close()


@parametrize_cases
def test_non_finite_values_are_refused_naming_the_variable(case):
    d = case.driver(initialize=False)
    reals = [v.name for v in d.md.modelVariables if v.type == "Real"]
    params = [n for n in reals if d.vars[n].causality == "parameter"]
    inputs = [n for n in reals if d.vars[n].causality == "input"]
    for phase, names in (("initialization", params + inputs), ("stepping", inputs)):
        if phase == "stepping":
            d.start()
        for n in names:
            for x in NON_FINITE:
                with pytest.raises(FMICallException):
                    d.fmu.setReal([d.vr[n]], [x])
                assert n in d.messages[-1] and "non-finite" in d.messages[-1], d.messages[-1]
    # nothing refused was kept: the run is the exercise's
    assert np.array_equal(case.run(d), case.fresh_run())
    d.close()


@parametrize_cases
def test_fixed_parameters_are_refused_after_initialization(case):
    d = case.driver()
    params = [v for v in d.md.modelVariables if v.causality == "parameter"]
    assert any(v.variability == "fixed" for v in params)
    for v in params:
        value = d.get(v.name)
        if v.variability == "fixed":
            with pytest.raises(FMICallException):
                d.set(v.name, value)
            assert v.name in d.messages[-1], d.messages[-1]
        else:  # tunable: taken during the run
            d.set(v.name, value)
    assert np.array_equal(case.run(d), case.fresh_run())
    d.close()


@parametrize_cases
def test_a_step_that_is_not_a_whole_multiple_is_refused(case):
    d = case.driver()
    period = d.get(case.exercise.sample_period)
    with pytest.raises(FMICallException):
        d.fmu.doStep(d.t, 1.5 * period)
    assert "whole multiple" in d.messages[-1], d.messages[-1]
    d.step(2 * period)  # still usable
    assert np.all(np.isfinite(d.outputs()))
    d.close()


PLAIN_RUN = r"""
import json
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

job = json.load(open(JOB))
def libraries():
    return {line.split()[-1] for line in open("/proc/self/maps")
            if ".so" in line.rsplit("/", 1)[-1]}
md = read_model_description(job["path"])
unzip = str(extract(job["path"]))
before = libraries()
fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzip, modelIdentifier=md.coSimulation.modelIdentifier,
                instanceName="plain")
ref = {v.name: (v.valueReference, v.type) for v in md.modelVariables}
fmu.instantiate()
fmu.setupExperiment(startTime=0.0)
fmu.enterInitializationMode()
for name, value in job["params"]:
    vr, kind = ref[name]
    if kind == "Real":
        fmu.setReal([vr], [value])
    elif kind in ("Integer", "Enumeration"):
        fmu.setInteger([vr], [value])
    else:
        fmu.setString([vr], [value])
fmu.exitInitializationMode()
ins = [ref[n][0] for n in job["inputs"]]
outs = [ref[n][0] for n in job["outputs"]]
rows, h = [], job["h"]
for k, u in enumerate(job["values"]):
    if ins:
        fmu.setReal(ins, u)
    fmu.doStep(k * h, h)
    rows.append(fmu.getReal(outs))
loaded = sorted(libraries() - before)
fmu.terminate()
fmu.freeInstance()
# and through fmpy's own simulation loop, the inputs held at their start values
from fmpy import simulate_fmu
r = simulate_fmu(job["path"], start_values=dict(job["params"]), stop_time=len(rows) * h,
                 step_size=h, output_interval=h, output=job["outputs"])
simulated = [[float(r[n][k]) for n in job["outputs"]] for k in range(len(r))]
print(json.dumps({"rows": rows, "libraries": loaded, "unzip": unzip, "simulated": simulated}))
"""


def scalar_params(d: FmuDriver, params: dict) -> list:
    """(scalar name, value) pairs of ``params``, an Enumeration's item by its value."""
    out = []
    for name, value in params.items():
        v = d.vars[name]
        if isinstance(value, str) and v.declaredType is not None:
            value = next(int(i.value) for i in v.declaredType.items if i.name == value)
        out.append((name, value))
    return out


@parametrize_cases
def test_runs_in_a_python_with_only_fmpy(case, tmp_path):
    d = case.driver()
    expected = case.run(d)
    job = {"path": str(case.path), "params": scalar_params(d, case.params), "h": case.h,
           "inputs": case.inputs, "outputs": d.output_names(), "values": case.values.tolist()}
    d.close()
    (tmp_path / "job.json").write_text(json.dumps(job))
    cmd = fmpy_only_python(tmp_path)
    cmd[-1] += f"JOB = {str(tmp_path / 'job.json')!r}\n" + PLAIN_RUN
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=120, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr[-3000:] + proc.stdout[-1000:]
    got = json.loads(proc.stdout.strip().splitlines()[-1])
    assert np.all(np.isfinite(expected)) and non_trivial(expected)
    assert np.array_equal(np.array(got["rows"]), expected)
    # fmpy.simulate_fmu: its grid k h may differ from ours in the last bit of the step size
    held = np.tile([float(d.vars[n].start) for n in case.inputs], (len(case.values), 1))
    simulated = np.array(got["simulated"])
    assert simulated.shape == (len(case.values) + 1, len(job["outputs"]))
    np.testing.assert_allclose(simulated[1:], case.fresh_run(values=held), rtol=1e-9,
                               atol=1e-12)
    # every library it loaded is its own or the system's; the ones it bundles come from it
    binaries = f"{got['unzip']}/binaries/linux64/"
    for lib in got["libraries"]:
        assert lib.startswith((binaries, "/lib", "/usr/lib")), lib
    with zipfile.ZipFile(case.path) as z:
        bundled = {n.rsplit("/", 1)[-1] for n in z.namelist()
                   if n.startswith("binaries/linux64/") and ".so" in n}
    assert bundled and {lib.rsplit("/", 1)[-1] for lib in got["libraries"]} >= bundled
