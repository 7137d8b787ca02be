"""Every .dcpx this bench writes passes the DCP 1.0 schema's assertions (rules kept as data in
tests/data/dcpx_schema_assertions.json): Output and NonRealTime steps, Heartbeat with
canMonitorHeartbeat, a fixed time resolution alone; min/max, data ports and the heartbeat
round-trip; the checker itself refuses the forms it is meant to catch."""

from __future__ import annotations

import dataclasses
import json
import zipfile
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from hardware import dcpx

import hil_sample as sample
from hardware.hil.build import _own_data_port

RULES = json.loads((Path(__file__).parent / "data" / "dcpx_schema_assertions.json").read_text())


def violations(root: ET.Element) -> list[str]:
    """What in a .dcpx breaks the rules, one line each."""
    out = []
    steps = RULES["steps"]
    for path in steps["elements"]:
        for el in root.findall(path):
            a = {**steps["defaults"], **el.attrib}
            where = f"<{el.tag}> {el.attrib}"
            if a["fixedSteps"] == "true":
                if int(a["defaultSteps"]) < steps["fixed"]["defaultSteps_at_least"]:
                    out.append(f"{where}: fixed steps need defaultSteps >= 1")
                for name in steps["fixed"]["forbidden"]:
                    if name in el.attrib:
                        out.append(f"{where}: fixed steps forbid {name}")
            else:
                missing = [n for n in steps["variable"]["required"] if n not in el.attrib]
                if missing:
                    out.append(f"{where}: variable steps need {', '.join(missing)}")
                elif int(a["maxSteps"]) <= int(a["minSteps"]):
                    out.append(f"{where}: maxSteps must be above minSteps")
    flags = root.find("CapabilityFlags")
    for flag, element in RULES["capability_requires_element"].items():
        if flags is not None and flags.get(flag) == "true" and root.find(element) is None:
            out.append(f"{flag}=true needs <{element}>")
    res = root.findall("TimeRes/Resolution")
    if any(r.get("fixed") == "true" for r in res) and (
            len(res) > 1 or root.findall("TimeRes/ResolutionRange")):
        out.append("a fixed Resolution must be the only resolution")
    return out


@pytest.fixture(scope="module")
def sample_desc() -> dcpx.SlaveDescription:
    return dcpx.from_fmu(sample.build())


def _variants(desc: dcpx.SlaveDescription):
    yield "as from_fmu", desc
    yield "fixed steps", dataclasses.replace(desc, can_handle_variable_steps=False)
    yield "heartbeat", dataclasses.replace(desc, heartbeat=(50, 1000))
    yield "data port", dataclasses.replace(desc, data_port=40100)
    yield "data port range", dataclasses.replace(desc, data_port_range=(40100, 40120))
    yield "NRT only", dataclasses.replace(desc, op_modes=["NRT"])


def test_every_file_we_write_passes_the_schema_assertions(sample_desc, built_fmus, tmp_path):
    written = list(_variants(sample_desc))
    written.append(("plant.fmu", dcpx.from_fmu(built_fmus["plant"])))
    for name, desc in written:
        path = dcpx.write(desc, tmp_path / f"{name.replace(' ', '_')}.dcpx")
        assert violations(ET.parse(path).getroot()) == [], name
        assert dcpx.read(path) == desc, name


def test_the_checker_refuses_what_the_old_writer_wrote():
    bad = ET.fromstring(
        '<dcpSlaveDescription><OpMode><NonRealTime defaultSteps="1" fixedSteps="false" '
        'minSteps="1"/></OpMode><TimeRes><Resolution numerator="1" denominator="1000" '
        'fixed="true"/><Resolution numerator="1" denominator="100"/></TimeRes>'
        '<CapabilityFlags canMonitorHeartbeat="true"/><Variables><Variable name="x">'
        '<Output defaultSteps="1" fixedSteps="false"><Float64/></Output></Variable>'
        '<Variable name="y"><Output minSteps="1"><Float64/></Output></Variable>'
        '<Variable name="z"><Output fixedSteps="false" minSteps="5" maxSteps="5"><Float64/>'
        '</Output></Variable></Variables></dcpSlaveDescription>')
    assert len(violations(bad)) == 6


def test_limits_ports_and_heartbeat_round_trip(sample_desc, tmp_path):
    desc = dataclasses.replace(sample_desc, data_port=40100, heartbeat=(50, 1000))
    f = desc.variable("F")
    f.min, f.max = -10.0, 10.0
    back = dcpx.read(dcpx.write(desc, tmp_path / "x.dcpx"))
    assert (back.variable("F").min, back.variable("F").max) == (-10.0, 10.0)
    assert (back.data_port, back.input_data_port, back.heartbeat) == (40100, 40100, (50, 1000))
    assert _own_data_port(back) == 40100
    ranged = dcpx.read(dcpx.write(dataclasses.replace(sample_desc, data_port_range=(40100, 40120)),
                                  tmp_path / "r.dcpx"))
    assert (ranged.data_port, ranged.data_port_range, ranged.input_data_port) == \
        (None, (40100, 40120), 40100)
    assert _own_data_port(sample_desc) == 0          # the control port: nothing of its own


def _with_bounds(fmu: Path, out: Path, name: str, lo: str, hi: str) -> Path:
    """A copy of an FMU whose input `name` declares min/max in its model description."""
    with zipfile.ZipFile(fmu) as src, zipfile.ZipFile(out, "w") as dst:
        for item in src.infolist():
            data = src.read(item)
            if item.filename == "modelDescription.xml":
                root = ET.fromstring(data)
                sv = next(v for v in root.iter("ScalarVariable") if v.get("name") == name)
                real = sv.find("Real")
                real.set("min", lo)
                real.set("max", hi)
                data = ET.tostring(root, encoding="utf-8", xml_declaration=True)
            dst.writestr(item, data)
    return out


def test_from_fmu_takes_the_fmus_min_and_max(tmp_path):
    fmu = _with_bounds(sample.build(), tmp_path / "bounded.fmu", "F", "-12.5", "40")
    desc = dcpx.from_fmu(fmu)
    assert (desc.variable("F").min, desc.variable("F").max) == (-12.5, 40.0)
    assert (desc.variable("brake").min, desc.variable("brake").max) == (None, None)
    back = dcpx.read(dcpx.write(desc, tmp_path / "b.dcpx"))
    assert (back.variable("F").min, back.variable("F").max) == (-12.5, 40.0)


@pytest.mark.parametrize("snippet, message", [
    ('<AvailablePortRange from="40120" to="40100"/>', "expected 0 < from <= to"),
    ('<AvailablePort port="x"/>', "port must be an unsigned integer"),
])
def test_bad_data_ports_are_one_line_errors(sample_desc, tmp_path, snippet, message):
    text = dcpx.to_xml(sample_desc).replace(f'<AvailablePort port="{sample_desc.port}" />',
                                            snippet)
    path = tmp_path / "bad.dcpx"
    path.write_text(text)
    with pytest.raises(dcpx.DcpxError, match=message) as err:
        dcpx.read(path)
    assert "\n" not in str(err.value)
