"""The HIL FMU (hardware/hil/): its interface is the slave's (the plant's for hil_plant), it is
built for any .dcpx, and over real UDP sockets against the emulator it steps a slave exactly
as the slave FMU steps in process (NRT), and reports refusals and silence naming the link."""

from __future__ import annotations

import dataclasses
import math
import subprocess
import sys
import uuid
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import pytest
from fmpy import read_model_description
from fmpy.validation import validate_fmu

from hardware import dcpx

import hil_sample as sample
from hardware.hil.build import build_for
from hardware.hil.interface import HilInterfaceError
from libdcp_master import DcpMaster
from hil_helpers import HilDriver, run_in_process, serving

pytestmark = pytest.mark.hil
OWN = ("dcp_", "link_")


@pytest.fixture(scope="session")
def hil_plant(built_fmus) -> Path:
    return built_fmus["hil_plant"]


@pytest.fixture(scope="session")
def sample_fmu() -> Path:
    return sample.build()


@pytest.fixture(scope="session")
def hil_sample(sample_fmu, tmp_path_factory) -> Path:
    """A HIL FMU for the emulator's small sample slave (Real, Integer and Boolean variables)."""
    path = dcpx.write(dcpx.from_fmu(sample_fmu), tmp_path_factory.mktemp("dcpx") / "s.dcpx")
    return build_for(path, "hil_sample_link")[0]


def _interface(fmu: Path) -> dict:
    md = read_model_description(str(fmu))
    unit = (lambda v: v.unit or (v.declaredType.unit if v.declaredType else None))  # noqa: E731
    items = (lambda v: [(i.name, i.value) for i in v.declaredType.items]  # noqa: E731
             if v.type == "Enumeration" else None)
    return {v.name: (v.causality, v.type, unit(v), v.start if v.causality != "output" else None,
                     items(v)) for v in md.modelVariables}


def test_hil_plant_has_exactly_the_plants_variables(built_fmus, hil_plant):
    plant = _interface(built_fmus["plant"])
    hil = _interface(hil_plant)
    slave_side = {n: v for n, v in hil.items() if not n.startswith(OWN)}
    assert slave_side == {n: v for n, v in plant.items()
                          if v[0] in ("input", "output", "parameter")}
    own = {n: v[:2] for n, v in hil.items() if n.startswith(OWN)}
    assert own["dcp_mode"] == ("parameter", "Enumeration")
    assert own["dcp_port"] == ("parameter", "Integer") and own["dcp_host"][1] == "String"
    assert {n for n, v in own.items() if v[0] == "output"} == {
        "link_rtt", "link_lateness", "link_lost", "link_late", "link_duplicate",
        "link_out_of_order", "link_missed"}


def test_hil_plant_validates_and_declares_no_feedthrough(hil_plant):
    assert validate_fmu(str(hil_plant)) == []
    md = read_model_description(str(hil_plant))
    assert all(u.dependencies == [] for u in md.outputs)  # a value crosses only in fmi2DoStep
    assert md.coSimulation.canGetAndSetFMUstate is False
    mode = next(v for v in md.modelVariables if v.name == "dcp_mode")
    assert {i.name: int(i.value) for i in mode.declaredType.items} == {"SRT": 1, "NRT": 2}
    assert int(mode.start) == 1
    with zipfile.ZipFile(hil_plant) as z:  # the .dcpx it was built from travels with it
        desc = dcpx.parse(ET.fromstring(z.read("resources/slave.dcpx")))
    assert desc.name == "plant" and desc.resolution == (1, 1000)


def _stimulus(k: int) -> dict:
    return {"F": 2.0 * math.sin(0.02 * k), "brake": 1 if 200 <= k < 260 else 0}


def _nrt_run(fmu: Path, port: int, params: dict, inputs, steps: int, h: float, input_names,
             output_names) -> list[dict]:
    d = HilDriver(fmu).init({"dcp_port": port, "dcp_mode": 2, **params})
    d.set({n: inputs(0)[n] for n in input_names})
    rows = [d.get(output_names)]          # read in initialization mode: the slave comes up
    d.start()
    assert d.get(output_names) == rows[0]
    for k in range(1, steps + 1):
        d.set({n: inputs(k)[n] for n in input_names})
        d.step(h)
        rows.append(d.get(output_names))
    d.close()
    return rows


def test_a_hil_fmu_for_any_slave_steps_it_as_in_process_bit_for_bit(sample_fmu, hil_sample,
                                                                    tmp_path):
    params = {"k": 35.0, "c": 0.25}
    outputs = ["x", "v", "n"]
    with serving(sample_fmu, tmp_path, "--mode", "NRT", "--watchdog-ms", "0") as (port, d, f):
        wire = _nrt_run(hil_sample, port, params, _stimulus, 400, d.step, ["F", "brake"], outputs)
    ref = run_in_process(sample_fmu, params, _stimulus, 400, d.step, ["F", "brake"], outputs)
    assert wire == ref                      # every float equal; Boolean in, Integer out
    assert wire[230]["v"] == 0.0 and wire[-1]["n"] == 400
    assert f["summary_json"]["counters"]["data_accepted"] >= 401


def _started(fmu: Path, port: int, **params) -> HilDriver:
    return HilDriver(fmu).init({"dcp_port": port, "dcp_mode": 2, **params}).start()


def test_link_health_outputs_and_reset(sample_fmu, hil_sample, tmp_path):
    with serving(sample_fmu, tmp_path, "--mode", "NRT", "--watchdog-ms", "0") as (port, d, _):
        drv = _started(hil_sample, port)
        for _ in range(50):
            drv.set({"F": 1.0})
            drv.step(d.step)
        first = drv.get(["x", "v", "n", "link_lost", "link_missed", "link_rtt"])
        assert first["n"] == 50 and first["link_lost"] == first["link_missed"] == 0
        assert 0.0 < first["link_rtt"] < 0.05
        drv.fmu.reset()                     # stops and deregisters the slave; a new run
        drv.k = 0
        drv.init({"dcp_port": port, "dcp_mode": 2}).start()
        for _ in range(50):
            drv.set({"F": 1.0})
            drv.step(d.step)
        again = drv.get(["x", "v", "n"])
        drv.close()
    assert again == {k: first[k] for k in ("x", "v", "n")}


def test_contract_clauses_that_apply_to_a_link(sample_fmu, hil_sample, tmp_path):
    with serving(sample_fmu, tmp_path, "--mode", "NRT", "--watchdog-ms", "0") as (port, d, _):
        drv = _started(hil_sample, port)
        vr = {n: v.valueReference for n, v in drv.vars.items()}
        for x in (math.nan, math.inf):      # non-finite inputs refused, naming the variable
            with pytest.raises(Exception):
                drv.fmu.setReal([vr["F"]], [x])
            assert "F" in drv.messages[-1] and "non-finite" in drv.messages[-1]
        for name in ("k", "dcp_watchdog"):  # fixed parameters refused after initialization
            with pytest.raises(Exception):
                drv.fmu.setReal([vr[name]], [1.0])
            assert name in drv.messages[-1]
        with pytest.raises(Exception):      # a step that is no whole multiple of the resolution
            drv.fmu.doStep(0.0, 1.5 * d.step)
        assert "whole multiple" in drv.messages[-1]
        for call in (lambda: drv.fmu.getFMUstate(),):
            with pytest.raises(Exception):
                call()
        assert "cannot be saved" in drv.messages[-1]
        drv.step(2 * d.step)                # still usable: two resolution steps at once
        assert drv.get(["n"]) == {"n": 1}
        drv.close()


def test_silence_names_the_link(hil_sample):
    import socket

    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))            # a port where nobody answers DCP
        port = s.getsockname()[1]
        drv = HilDriver(hil_sample).init({"dcp_port": port})
        with pytest.raises(Exception):
            drv.start()
    assert f"DCP slave 'hil_sample' at 127.0.0.1:{port}" in drv.messages[-1]
    assert "no answer to STC_register" in drv.messages[-1]
    drv.close()


def test_a_slave_serving_another_master_is_a_refusal_naming_the_link(sample_fmu, hil_sample,
                                                                     tmp_path):
    with serving(sample_fmu, tmp_path, "--mode", "NRT") as (port, desc, _):
        with DcpMaster(desc, ("127.0.0.1", port)) as other:
            other.register("NRT")
            drv = HilDriver(hil_sample).init({"dcp_port": port, "dcp_mode": 2})
            with pytest.raises(Exception):
                drv.start()
            drv.close()
            other.deregister()
    msg = drv.messages[-1]
    assert f"at 127.0.0.1:{port}: refused STC_register: RSP_nack " \
           "PROTOCOL_ERROR_PDU_NOT_ALLOWED_IN_THIS_STATE" in msg and "another master" in msg


def test_a_hil_fmu_built_for_another_slave_is_told_to_rebuild(sample_fmu, tmp_path):
    desc = dataclasses.replace(dcpx.from_fmu(sample_fmu), uuid=str(uuid.uuid4()))
    other = build_for(dcpx.write(desc, tmp_path / "other.dcpx"), "hil_other_uuid")[0]
    with serving(sample_fmu, tmp_path, "--mode", "NRT") as (port, _, _f):
        drv = HilDriver(other).init({"dcp_port": port, "dcp_mode": 2})
        with pytest.raises(Exception):
            drv.start()
        drv.close()
    assert "RSP_nack INVALID_UUID" in drv.messages[-1] and "rebuild" in drv.messages[-1]


def test_slaves_the_hil_fmu_cannot_stand_for_are_one_line_each(sample_fmu, tmp_path):
    desc = dcpx.from_fmu(sample_fmu)
    text = dataclasses.replace(desc.variables[0], name="label", data_type="string", start=None,
                               value_reference=98)
    with pytest.raises(HilInterfaceError, match="variable 'label' is string"):
        build_for(dcpx.write(dataclasses.replace(desc, variables=[*desc.variables, text]),
                             tmp_path / "a.dcpx"), "hil_a")
    clash = dataclasses.replace(desc.variables[0], name="dcp_port", value_reference=99)
    with pytest.raises(HilInterfaceError, match="'dcp_port' clashes"):
        build_for(dcpx.write(dataclasses.replace(desc, variables=[*desc.variables, clash]),
                             tmp_path / "b.dcpx"), "hil_b")


def test_cosim_build_hil_from_a_dcpx(sample_fmu, tmp_path):
    path = dcpx.write(dcpx.from_fmu(sample_fmu), tmp_path / "robot.dcpx")
    run = lambda *a: subprocess.run([sys.executable, "-m", "cosim", "build", *a],  # noqa: E731
                                    capture_output=True, text=True)
    ok = run("hil", "--dcpx", str(path), "--name", "hil_robot_cli")
    assert ok.returncode == 0 and ok.stdout.strip().endswith("hil_robot_cli.fmu"), ok.stderr
    assert validate_fmu(ok.stdout.split()[-1]) == []
    (tmp_path / "bad.dcpx").write_text("<dcpSlaveDescription/>")
    bad = run("hil", "--dcpx", str(tmp_path / "bad.dcpx"))
    assert bad.returncode == 1 and bad.stderr.count("\n") == 1 and "bad.dcpx" in bad.stderr
    wrong = run("plant", "--dcpx", str(path))
    assert wrong.returncode == 1 and "cosim build hil --dcpx FILE" in wrong.stderr


ENUM_MD = """<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="arm" guid="{0c2a6bb6-3b59-4c52-9d0e-5d1f6b3b1a01}">
  <CoSimulation modelIdentifier="arm"/>
  <TypeDefinitions>
    <SimpleType name="Material"><Enumeration>
      <Item name="steel" value="1"/><Item name="pvc" value="2"/></Enumeration></SimpleType>
  </TypeDefinitions>
  <DefaultExperiment stepSize="0.001"/>
  <ModelVariables>
    <ScalarVariable name="tau" valueReference="0" causality="input"><Real start="0"/></ScalarVariable>
    <ScalarVariable name="q" valueReference="1" causality="output"><Real/></ScalarVariable>
    <ScalarVariable name="material" valueReference="0" causality="parameter" variability="fixed">
      <Enumeration declaredType="Material" start="2"/></ScalarVariable>
    <ScalarVariable name="gear" valueReference="1" causality="parameter" variability="fixed">
      <Integer start="3" min="1" max="5"/></ScalarVariable>
    <ScalarVariable name="brake" valueReference="0" causality="input">
      <Boolean start="false"/></ScalarVariable>
  </ModelVariables>
  <ModelStructure><Outputs><Unknown index="2" dependencies=""/></Outputs></ModelStructure>
</fmiModelDescription>
"""


def test_a_served_fmus_enumerations_booleans_and_ranges_carry_over(tmp_path):
    from hardware.hil.build import sources_for
    from hardware.hil.interface import fmi_details

    xml = tmp_path / "modelDescription.xml"
    xml.write_text(ENUM_MD)
    sources, _ = sources_for(dcpx.from_fmu(xml), "hil_arm", tmp_path / "src", "arm",
                             fmi_details(xml))
    out = tmp_path / "hil" / "modelDescription.xml"
    out.parent.mkdir()
    out.write_text(sources.interface.to_xml())
    md = read_model_description(str(out), validate=True)
    v = {x.name: x for x in md.modelVariables}
    assert v["material"].type == "Enumeration" and int(v["material"].start) == 2
    assert [(i.name, int(i.value)) for i in v["material"].declaredType.items] == [
        ("steel", 1), ("pvc", 2)]
    assert v["brake"].type == "Boolean" and v["dcp_mode"].type == "Enumeration"
    header = (tmp_path / "src" / "hil_config.h").read_text()
    assert '"gear"' in header and "INT_MIN_V[] = {1, 1, 1," in header  # material 1..2, gear 1..5
    assert "INT_MAX_V[] = {2, 5, 65535," in header


def test_a_killed_slave_is_a_closed_port_not_silence(sample_fmu, hil_sample, tmp_path):
    import os
    import signal

    from hil_helpers import emulator, wait_gone

    with emulator(sample_fmu, tmp_path, "--mode", "NRT", "--watchdog-ms", "0") as emu:
        drv = _started(hil_sample, emu.port)
        for _ in range(5):
            drv.step(emu.desc.step)
        pid = emu.pid
        os.kill(pid, signal.SIGKILL)
        wait_gone(pid)
        with pytest.raises(Exception):
            drv.step(emu.desc.step)
        drv.close()
    assert drv.messages[-1].endswith(
        f"DCP slave 'hil_sample' at 127.0.0.1:{emu.port}: the slave's port is closed (ICMP "
        "port unreachable): the slave process is not running"), drv.messages[-1]


def test_the_key_mode_through_the_hil_fmu(sample_fmu, hil_sample, tmp_path):
    from hil_helpers import emulator

    key = tmp_path / "bench.key"
    key.write_bytes(b"0123456789abcdef0123456789abcdef")
    with emulator(sample_fmu, tmp_path, "--mode", "NRT", "--watchdog-ms", "0",
                  "--key-file", str(key)) as emu:
        drv = _started(hil_sample, emu.port, dcp_key_file=str(key))
        for _ in range(20):
            drv.set({"F": 1.0})
            drv.step(emu.desc.step)
        assert drv.get(["n"]) == {"n": 20}
        drv.close()
        plain = HilDriver(hil_sample).init({"dcp_port": emu.port, "dcp_mode": 2})
        with pytest.raises(Exception):
            plain.start()
        plain.close()
        emu.proc.terminate()
        emu.proc.wait(timeout=20)
    missing = HilDriver(hil_sample).init({"dcp_port": emu.port, "dcp_key_file": "/no/such.key"})
    with pytest.raises(Exception):
        missing.start()
    missing.close()
    assert missing.messages[-1].endswith("dcp_key_file: cannot read the key file /no/such.key: "
                                         "No such file or directory")
    c = emu.summary()["counters"]
    assert c["auth_rejected"] == 1 and c["auth_replayed"] == 0
    assert "refused STC_register: RSP_nack PROTOCOL_ERROR_GENERIC" in plain.messages[-1]
    assert "dcp_key_file" in plain.messages[-1]


def test_a_data_port_of_the_dcpx_is_the_one_configured_and_used(sample_fmu, tmp_path):
    import socket

    from hil_helpers import emulator

    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
        probe.bind(("127.0.0.1", 0))
        data_port = probe.getsockname()[1]   # free now; the emulator binds it in PREPARING
    desc = dataclasses.replace(dcpx.from_fmu(sample_fmu), data_port=data_port)
    fmu = build_for(dcpx.write(desc, tmp_path / "d.dcpx"), "hil_sample_dataport")[0]
    with emulator(sample_fmu, tmp_path, "--mode", "NRT", "--watchdog-ms", "0",
                  "--data-port", str(data_port)) as emu:
        assert emu.desc.data_port == data_port
        drv = _started(fmu, emu.port)       # dcp_data_port 0: from the .dcpx
        for _ in range(10):
            drv.set({"F": 1.0})
            drv.step(emu.desc.step)
        drv.close()
        emu.proc.terminate()
        emu.proc.wait(timeout=20)
    ports = [kv["port"] for ev, kv in emu.events() if ev == "data_port"]
    assert ports == [str(data_port)]
    assert emu.summary()["counters"]["data_accepted"] == 12   # initial, run, 10 steps
