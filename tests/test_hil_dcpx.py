"""DCP slave descriptions (hardware/dcpx.py) and the one-line errors of the HIL tools."""

from __future__ import annotations

import subprocess
import sys

import pytest

from hardware import dcpx

import hil_sample as sample


@pytest.fixture(scope="module")
def sample_desc():
    return dcpx.from_fmu(sample.build())


def test_from_fmu_lists_inputs_outputs_parameters_with_dcp_types(sample_desc):
    d = sample_desc
    assert d.resolution == (1, 1000) and d.step == 0.001
    assert d.op_modes == ["SRT", "NRT"]
    kinds = {v.name: (v.causality, v.data_type) for v in d.variables}
    assert kinds == {"x": ("output", "float64"), "v": ("output", "float64"),
                     "F": ("input", "float64"), "m": ("parameter", "float64"),
                     "c": ("parameter", "float64"), "k": ("parameter", "float64"),
                     "n": ("output", "int32"), "brake": ("input", "uint8")}
    # FMI numbers references per type (Real 0 and Integer 0 both exist); DCP's are unique
    assert len({v.value_reference for v in d.variables}) == len(d.variables)
    assert d.variable("n").value_reference == 1 << 32
    assert d.variable("brake").value_reference == 2 << 32
    assert d.variable("F").unit == "N" and d.variable("k").start == 20.0
    assert d.variable("x").depends_on == []   # no direct feedthrough
    assert dcpx.from_fmu(sample.build()).uuid == d.uuid  # stable across regenerations


def test_write_read_round_trip(sample_desc, tmp_path):
    path = dcpx.write(sample_desc, tmp_path / "s.dcpx")
    assert path.read_text().startswith('<?xml version="1.0" encoding="UTF-8"?>')
    assert dcpx.read(path) == sample_desc


def test_step_override_sets_the_resolution(tmp_path):
    assert dcpx.from_fmu(sample.build(), step=0.002).resolution == (1, 500)
    assert dcpx.resolution_of(0.0005) == (1, 2000)


@pytest.mark.parametrize("edit,message", [
    (lambda s: s.replace("<dcpSlaveDescription", "<slave", 1).replace(
        "</dcpSlaveDescription>", "</slave>"), "<slave>: the root element must be"),
    (lambda s: s.replace('dcpMinorVersion="0"', 'dcpMinorVersion="1"'), "DCP 1.0"),
    (lambda s: s.replace('uuid="', 'uuid="x'), "is not a UUID"),
    (lambda s: s.replace("<SoftRealTime />", "<FastTime />"), "<OpMode>/<FastTime>: unknown"),
    (lambda s: s.replace('denominator="1000"', 'denominator="0"'), "<TimeRes>/<Resolution>"),
    (lambda s: s.replace('<Control host="127.0.0.1" port="8080" />', ""), "<Control>: host and port"),
    (lambda s: s.replace('valueReference="1"', 'valueReference="0"'), "'v': valueReference 0 is also 'x'"),
    (lambda s: s.replace('<Float64 start="0.0" unit="N" />', '<Float64 start="abc" unit="N" />'),
     "'F'/<Input>/<Float64>: start 'abc' is not a float64"),
    (lambda s: s.replace("<Int32 />", "<Int33 />"), "'n'/<Output>: needs exactly one data type"),
    (lambda s: s.replace('variability="fixed"', 'variability="sometimes"', 1), "variability 'sometimes'"),
    (lambda s: s.replace("<Variables>", "<Variables><Variable valueReference='99'><Input><Uint8/></Input></Variable>"),
     "#1: name is required"),
])
def test_bad_dcpx_gives_one_line_naming_file_and_element(sample_desc, tmp_path, edit, message):
    path = tmp_path / "bad.dcpx"
    path.write_text(edit(dcpx.to_xml(sample_desc)))
    with pytest.raises(dcpx.DcpxError) as e:
        dcpx.read(path)
    text = str(e.value)
    assert "\n" not in text and text.startswith(str(path)) and message in text, text


def test_missing_and_broken_files(tmp_path):
    with pytest.raises(dcpx.DcpxError, match="no such file"):
        dcpx.read(tmp_path / "none.dcpx")
    (tmp_path / "b.dcpx").write_text("<dcpSlaveDescription")
    with pytest.raises(dcpx.DcpxError, match="not well-formed"):
        dcpx.read(tmp_path / "b.dcpx")


@pytest.mark.parametrize("argv,message", [
    (["hardware.serve", "missing.fmu"], "missing.fmu: no such FMU"),
    (["hardware.serve", "{fmu}", "--bind", "10.0.0.1"], "name the master"),
    (["hardware.serve", "{fmu}", "--bind", "localhost"], "is not an IPv4 address"),
    (["hardware.serve", "{fmu}", "--hold", "brake"], "expected NAME=VALUE"),
    (["hardware.serve", "{fmu}", "--hold", "x=1"], "no input 'x'"),
    (["hardware.netem", "--slave", "127.0.0.1"], "the port is missing"),
    (["hardware.netem", "--slave", "127.0.0.1:9", "--up", "spike=5ms"], "SIZE@PROBABILITY"),
    (["hardware.netem", "--slave", "127.0.0.1:9", "--down", "cut=soon"], "expected a time"),
    (["hardware.netem", "--slave", "127.0.0.1:9", "--up", "wobble=1"], "unknown fault 'wobble'"),
])
def test_tools_refuse_bad_input_with_one_line(argv, message):
    argv = [a.replace("{fmu}", str(sample.build())) for a in argv]
    proc = subprocess.run([sys.executable, "-m", *argv], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0] and "Traceback" not in proc.stderr, proc.stderr


def test_cosim_cli_hands_hil_commands_to_hardware():
    proc = subprocess.run([sys.executable, "-m", "cosim", "hil", "netem", "--slave", "x"],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2 and "hardware.netem: --slave 'x'" in proc.stderr
