"""The CasADi-to-FMU toolchain: valid FMUs, feedthrough from sparsity, sub-steps, state, refusals."""

from __future__ import annotations

import math
import subprocess
import sys
import zipfile
from ctypes import c_double, c_uint

import pytest
from fmpy.fmi2 import FMU2Slave
from fmpy.validation import validate_fmu

import fmpy
from controllers.casadi_fmu import BlockBuilder, dependencies
from cosim.fmu_instance import FmuInstance, ModelInfo
from cosim import registry
from fmus.cache import build_cached

EXAMPLES = ["msd_plant", "pid", "gain", "gain3", "ramp"]


@pytest.mark.parametrize("name", EXAMPLES)
def test_example_fmus_pass_fmpy_validate(built_fmus, name):
    assert validate_fmu(str(built_fmus[name])) == []


def test_feedthrough_comes_from_the_casadi_sparsity():
    b = BlockBuilder("mix", "y1 = a, y2 = 2 b + state, y3 = state")
    a, bb = b.input("a"), b.input("b", 2)
    x = b.state("x")
    b.next("x", x + a)
    b.output("y1", a)
    b.output("y2", 2 * bb + x)
    b.output("y3", x)
    deps = dependencies(b.build())
    assert deps == {"y1": ["a"], "y2[1]": ["b[1]"], "y2[2]": ["b[2]"]}  # y3: state only


def test_model_structure_lists_exactly_the_direct_dependencies(built_fmus):
    info = ModelInfo(built_fmus["pid"])
    assert info.dependencies == {"u": ["r", "y"]}
    assert ModelInfo(built_fmus["msd_plant"]).dependencies == {"pos": [], "vel": []}
    assert ModelInfo(built_fmus["gain3"]).dependencies["y[2]"] == ["u[2]"]


def test_build_cache_skips_an_unchanged_fmu(built_fmus):
    path, rebuilt = registry.build("gain")
    assert path == built_fmus["gain"] and not rebuilt
    stamp_before = path.stat().st_mtime_ns
    _, rebuilt = registry.build("gain", force=True)
    assert rebuilt and path.stat().st_mtime_ns >= stamp_before


def test_unchanged_project_sources_skip_regeneration(built_fmus):
    path = built_fmus["gain"]
    generated = path.parents[1] / "src" / "gain" / "block_gen.c"
    registry.build("gain")  # leaves the inputs stamp
    before = generated.stat().st_mtime_ns
    assert registry.build("gain") == (path, False)
    assert generated.stat().st_mtime_ns == before  # the C was not generated again
    path.with_name(path.name + ".inputs").unlink()
    assert registry.build("gain") == (path, False)  # regenerated, same key: not recompiled
    assert generated.stat().st_mtime_ns >= before


def test_build_key_changes_with_the_block(tmp_path):
    from controllers.casadi_fmu import block_sources

    def make(k0):
        b = BlockBuilder("kb", "y = k u")
        u, k = b.input("u"), b.parameter("k", start=k0)
        b.output("y", k * u)
        return b.build()

    src1, extra1 = block_sources(make(1.0), tmp_path / "a")
    out = tmp_path / "kb.fmu"
    assert build_cached(src1, out, extra1)[1] is True
    assert build_cached(src1, out, extra1)[1] is False
    src2, extra2 = block_sources(make(2.0), tmp_path / "b")
    assert build_cached(src2, out, extra2)[1] is True


def _slave(path, name="x"):
    inst = FmuInstance(ModelInfo(path), name)
    s = inst.slave
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    s.exitInitializationMode()
    return inst


def test_do_step_runs_whole_multiples_of_the_sample_period(built_fmus):
    inst = _slave(built_fmus["ramp"])
    s, vr_y = inst.slave, inst.info.variables["y"].vr
    s.doStep(currentCommunicationPoint=0.0, communicationStepSize=0.005)  # 5 sub-steps
    assert s.getReal([vr_y])[0] == pytest.approx(0.005, abs=1e-15)
    status = inst.c_do_step(inst.component, c_double(0.005), c_double(0.0015), 1)  # 1.5 periods
    assert status == 3  # fmi2Error
    assert "not a whole multiple" in inst.last_message()
    inst.close()


def test_non_finite_input_is_refused_naming_the_variable(built_fmus):
    inst = _slave(built_fmus["pid"])
    vr = (c_uint * 1)(inst.info.variables["y"].vr)
    val = (c_double * 1)(math.nan)
    assert inst.c_set_real(inst.component, vr, 1, val) == 3
    assert "y" in inst.last_message() and "non-finite" in inst.last_message()
    val[0] = math.inf
    assert inst.c_set_real(inst.component, vr, 1, val) == 3
    inst.close()


def test_get_set_fmu_state_reproduces_bit_identical_outputs(built_fmus):
    inst = _slave(built_fmus["msd_plant"])
    s = inst.slave
    vf, vp = inst.info.variables["F"].vr, inst.info.variables["pos"].vr

    def run(t, ks, read=True):
        """Steps k in ks from time t; returns (time after, pos after each step if read)."""
        out = []
        for k in ks:
            s.setReal([vf], [math.sin(0.1 * k)])
            s.doStep(t, 0.001)
            t += 0.001
            if read:
                out.append(s.getReal([vp])[0])
        return t, out

    t_saved, _ = run(0.0, range(50), read=False)
    saved = s.getFMUstate()
    _, first = run(t_saved, range(50, 100))
    s.setFMUstate(saved)
    _, again = run(t_saved, range(50, 100))
    s.freeFMUstate(saved)
    assert first == again  # bit-identical, not approximately
    inst.close()


def test_reset_returns_to_start_values(built_fmus):
    inst = _slave(built_fmus["ramp"])
    s, vr = inst.slave, inst.info.variables["y"].vr
    s.doStep(0.0, 0.01)
    assert s.getReal([vr])[0] > 0
    s.reset()
    assert s.getReal([vr])[0] == 0.0
    inst.close()


def test_guid_mismatch_is_refused(built_fmus, tmp_path):
    unzip = fmpy.extract(str(built_fmus["gain"]), unzipdir=str(tmp_path / "g"))
    slave = FMU2Slave(guid="{wrong}", unzipDirectory=unzip, modelIdentifier="gain",
                      instanceName="g")
    with pytest.raises(Exception):
        slave.instantiate()
    slave.freeLibrary()


SELF_CONTAINED = r"""
import sys
for banned in ("casadi", "mujoco", "cosim", "controllers", "fmus", "hardware"):
    sys.modules[banned] = None  # importing any of them now fails
import fmpy, json
for name in ("casadi", "cosim"):
    try:
        __import__(name)
        raise SystemExit(name + " is importable")
    except ImportError:
        pass
out = {}
for path in sys.argv[1:]:
    r = fmpy.simulate_fmu(path, stop_time=0.05, output_interval=0.001)
    out[path] = [float(r[r.dtype.names[1]][-1])] if len(r.dtype.names) > 1 else []
print(json.dumps(out))
"""


def test_fmus_run_without_casadi_or_this_package(built_fmus, tmp_path):
    paths = [str(built_fmus[n]) for n in EXAMPLES]
    proc = subprocess.run([sys.executable, "-I", "-c", SELF_CONTAINED, *paths],
                          capture_output=True, text=True, cwd=tmp_path, timeout=120)
    assert proc.returncode == 0, proc.stderr
    import json

    out = json.loads(proc.stdout.strip().splitlines()[-1])
    assert out[str(built_fmus["ramp"])][0] == pytest.approx(0.05, abs=1e-12)


def test_fmu_zip_layout(built_fmus):
    with zipfile.ZipFile(built_fmus["pid"]) as z:
        names = set(z.namelist())
    assert {"modelDescription.xml", "binaries/linux64/pid.so"} <= names
