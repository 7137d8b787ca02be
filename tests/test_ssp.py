"""SSP 1.0: ``cosim export`` writes a package that validates against the SSP 1.0
schemas and that fmpy's SSP reader accepts; ``cosim run PACKAGE.ssp`` runs it, bit for bit as
the scenario it came from; a package from another tool runs too; what cannot run here is
refused one line each."""

from __future__ import annotations

import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest
from lxml import etree

from cosim.cli import main
from cosim.errors import ScenarioError
from cosim.recording import Recording
from cosim.run_files import run_one
from cosim.scenario import load_scenario, resolve
from cosim.scenario.ssp.format import schema_dir

from cosim_helpers import write_scenario

ROOT = Path(__file__).resolve().parents[1]
POINT = ROOT / "scenarios" / "paper" / "point_inspection.yaml"
EXAMPLE = ROOT / "scenarios" / "examples" / "msd_pid.yaml"


def schema(name: str) -> etree.XMLSchema:
    return etree.XMLSchema(etree.parse(str(schema_dir() / name)))


def export(scenario, ssp: Path, *args) -> Path:
    assert main(["export", str(scenario), "--ssp", str(ssp), *args]) == 0
    return ssp


@pytest.fixture(scope="module")
def point_ssp(built_fmus, tmp_path_factory):
    return export(POINT, tmp_path_factory.mktemp("ssp") / "point.ssp", "--variant",
                  "proposed_flow0.5")


def test_the_round_trip_runs_bit_for_bit(point_ssp, tmp_path):
    from_yaml = run_one(POINT, "proposed_flow0.5", out_dir=tmp_path / "yaml")
    from_ssp = run_one(point_ssp, out_dir=tmp_path / "ssp")
    assert from_yaml.stats.error is None and from_ssp.stats.error is None
    a = Recording.read_npz(tmp_path / "yaml" / "recording.npz")
    b = Recording.read_npz(tmp_path / "ssp" / "recording.npz")
    assert a.names == b.names and a.rows == b.rows == 14001  # 14 s recorded every 1 ms
    assert np.array_equal(a.data, b.data)  # bit for bit, NaN-free
    assert (tmp_path / "yaml" / "recording.csv").read_bytes() == \
        (tmp_path / "ssp" / "recording.csv").read_bytes()
    assert from_ssp.metrics == from_yaml.metrics
    # steps, order and algorithm came through the annotation
    ry = resolve(load_scenario(POINT, variant="proposed_flow0.5"))
    rs = resolve(load_scenario(point_ssp))
    assert (rs.steps, rs.ratios, rs.record_every, rs.scenario.algorithm) == \
        (ry.steps, ry.ratios, ry.record_every, ry.scenario.algorithm)
    assert rs.values == ry.values


def test_the_package_validates_against_the_ssp_schemas(point_ssp):
    ssd_schema = schema("SystemStructureDescription.xsd")
    ssv_schema = schema("SystemStructureParameterValues.xsd")
    with zipfile.ZipFile(point_ssp) as zf:
        names = zf.namelist()
        ssd = etree.fromstring(zf.read("SystemStructure.ssd"))
        assert ssd_schema.validate(ssd), ssd_schema.error_log
        ssvs = [n for n in names if n.endswith(".ssv")]
        assert sorted(ssvs) == sorted(f"resources/{c}.ssv" for c in
                                      ("task", "adm", "pos", "est", "plant", "flow", "gauge"))
        for n in ssvs:
            doc = etree.fromstring(zf.read(n))
            assert ssv_schema.validate(doc), (n, ssv_schema.error_log)
        fmus = sorted(n for n in names if n.endswith(".fmu"))
    assert len(fmus) == 8 and all(n.startswith("resources/") for n in fmus)


def test_fmpy_reads_the_exported_package(point_ssp):
    from fmpy.ssp.ssd import read_ssd

    ssd = read_ssd(str(point_ssp), validate=True)
    comps = {c.name: c for c in ssd.system.elements}
    assert list(comps) == ["task", "adm", "ik", "pos", "est", "plant", "flow", "gauge"]
    assert comps["plant"].source == "resources/plant.fmu"
    assert len(ssd.system.connections) == 155  # every scalar connection of the scenario
    plant_q = next(k for k in comps["plant"].connectors if k.name == "q[1]")
    assert plant_q.kind == "output"
    flow = {p.name: p for p in comps["flow"].parameterBindings[0].parameterValues[0].parameters}
    assert (flow["mean_speed"].type, float(flow["mean_speed"].value), flow["mean_speed"].unit) \
        == ("Real", 0.5, "m/s")
    assert (flow["seed"].type, flow["seed"].value) == ("Integer", "7")
    units = {u.name: u for u in ssd.units}
    assert (units["N.m"].kg, units["N.m"].m, units["N.m"].s) == (1, 2, -2)


def test_connectors_carry_types_and_units(point_ssp):
    ns = {"ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
          "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon"}
    with zipfile.ZipFile(point_ssp) as zf:
        ssd = etree.fromstring(zf.read("SystemStructure.ssd"))
    tau = ssd.find(".//ssd:Component[@name='plant']/ssd:Connectors/ssd:Connector[@name='tau[1]']",
                   ns)
    assert tau.get("kind") == "input" and tau.find("ssc:Real", ns).get("unit") == "N.m"
    exp = ssd.find("ssd:DefaultExperiment", ns)
    assert (exp.get("startTime"), exp.get("stopTime")) == ("0.0", "14.0")


def test_export_is_reproducible_and_keeps_a_variants_values(built_fmus, tmp_path):
    a = export(EXAMPLE, tmp_path / "a.ssp", "--variant", "stiff")
    b = export(EXAMPLE, tmp_path / "b.ssp", "--variant", "stiff")
    assert a.read_bytes() == b.read_bytes()
    sc = load_scenario(a)
    values = {v.variable: v.value for v in sc.components["plant"].values}
    assert values["k"] == 100.0 and sc.events[0].time == 0.5
    assert [t for t, _ in sc.record_variables] == ["plant.pos", "plant.vel", "ctrl.u", "ctrl.r"]


def test_cli_run_and_validate_a_package(built_fmus, tmp_path, capsys):
    ssp = export(EXAMPLE, tmp_path / "msd.ssp")
    assert main(["validate", str(ssp)]) == 0
    assert "OK (2 components, 2 scalar connections, order plant -> ctrl)" in capsys.readouterr().out
    assert main(["run", str(ssp), "--out", str(tmp_path / "o"), "--no-progress"]) == 0
    assert "final_position_m" in capsys.readouterr().out
    assert main(["run", str(ssp), "--variant", "soft", "--out", str(tmp_path / "p")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: --variant soft: ") and "has no variants" in err


# ------------------------------------------------------------------ packages of other tools

FOREIGN_SSD = """<?xml version="1.0" encoding="UTF-8"?>
<ssd:SystemStructureDescription version="1.0" name="other tool's msd"
    xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription"
    xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon"
    xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues">
  <ssd:System name="root">
    <ssd:Elements>
      <ssd:Component name="plant" source="resources/msd.fmu">
        <ssd:ParameterBindings>
          <ssd:ParameterBinding>
            <ssd:ParameterValues>
              <ssv:ParameterSet version="1.0" name="p">
                <ssv:Parameters>
                  <ssv:Parameter name="k"><ssv:Real value="40"/></ssv:Parameter>
                </ssv:Parameters>
              </ssv:ParameterSet>
            </ssd:ParameterValues>
          </ssd:ParameterBinding>
        </ssd:ParameterBindings>
      </ssd:Component>
      <ssd:Component name="ctrl" source="resources/pid.fmu">
        <ssd:ParameterBindings>
          <ssd:ParameterBinding source="ctrl.ssv" prefix="ctrl."/>
        </ssd:ParameterBindings>
      </ssd:Component>
      EXTRA_ELEMENT
    </ssd:Elements>
    <ssd:Connections>
      <ssd:Connection startElement="plant" startConnector="pos" endElement="ctrl" endConnector="y"/>
      <ssd:Connection startElement="ctrl" startConnector="u" endElement="plant" endConnector="F">
        TRANSFORM
      </ssd:Connection>
    </ssd:Connections>
  </ssd:System>
  <ssd:DefaultExperiment startTime="START" stopTime="0.5"/>
</ssd:SystemStructureDescription>
"""
FOREIGN_SSV = """<?xml version="1.0" encoding="UTF-8"?>
<ssv:ParameterSet version="1.0" name="gains"
    xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues">
  <ssv:Parameters>
    <ssv:Parameter name="ctrl.kp"><ssv:Real value="300"/></ssv:Parameter>
    <ssv:Parameter name="ctrl.r"><ssv:Real value="0.05"/></ssv:Parameter>
    <ssv:Parameter name="other.x"><ssv:Real value="1"/></ssv:Parameter>
  </ssv:Parameters>
</ssv:ParameterSet>
"""
FOREIGN_YAML = """\
stop_time: 0.5
step: 0.001
components:
  plant: {fmu: FMU_PLANT, parameters: {k: 40.0}}
  ctrl: {fmu: FMU_PID, parameters: {kp: 300.0, r: 0.05}}
connections: [plant.pos -> ctrl.y, ctrl.u -> plant.F]
"""


def foreign(path: Path, built_fmus, extra="", transform="", start="0", ssv=FOREIGN_SSV) -> Path:
    ssd = FOREIGN_SSD.replace("EXTRA_ELEMENT", extra).replace("TRANSFORM", transform) \
        .replace("START", start)
    with zipfile.ZipFile(path, "w") as zf:
        zf.writestr("SystemStructure.ssd", ssd)
        zf.writestr("ctrl.ssv", ssv)
        zf.write(built_fmus["msd_plant"], "resources/msd.fmu")
        zf.write(built_fmus["pid"], "resources/pid.fmu")
    return path


def test_a_package_of_another_tool_runs_like_the_same_scenario(built_fmus, tmp_path):
    ssp = foreign(tmp_path / "other.ssp", built_fmus)
    yaml_file = write_scenario(tmp_path, FOREIGN_YAML
                               .replace("FMU_PLANT", str(built_fmus["msd_plant"]))
                               .replace("FMU_PID", str(built_fmus["pid"])))
    a = run_one(ssp, out_dir=tmp_path / "ssp")
    b = run_one(yaml_file, out_dir=tmp_path / "yaml")
    sc = resolve(load_scenario(ssp)).scenario
    assert sc.step == 0.001  # from the FMUs' DefaultExperiment stepSize
    assert {v.variable: v.value for v in sc.components["ctrl"].values} == {"kp": 300.0, "r": 0.05}
    assert sc.name == "other_tool_s_msd"
    assert a.recording.names == b.recording.names
    assert a.recording.rows == b.recording.rows == 501
    n = a.recording.rows
    assert np.array_equal(a.recording.data[:n], b.recording.data[:n])


@pytest.mark.parametrize("change, expect", [
    ({"extra": '<ssd:System name="sub"/>'}, "sub-system 'sub'"),
    ({"extra": '<ssd:Component name="nested" type="application/x-ssp-package" '
               'source="resources/pid.fmu"/>'},
     "component 'nested' of type 'application/x-ssp-package'"),
    ({"extra": '<ssd:Component name="me" implementation="ModelExchange" '
               'source="resources/pid.fmu"/>'}, "implementation ModelExchange"),
    ({"extra": '<ssd:Component name="far" source="../pid.fmu"/>'}, "leaves the package"),
    ({"extra": '<ssd:Component name="web" source="http://example.org/pid.fmu"/>'},
     "is not a file inside the package"),
    ({"transform": '<ssc:LinearTransformation factor="2"/>'},
     "LinearTransformation on the connection ctrl.u -> plant.F"),
    ({"start": "1.5"}, "DefaultExperiment startTime 1.5 (runs start at t = 0)"),
])
def test_unsupported_ssp_features_are_one_line_each(built_fmus, tmp_path, capsys, change, expect):
    ssp = foreign(tmp_path / "bad.ssp", built_fmus, **change)
    assert main(["validate", str(ssp)]) == 2
    err = capsys.readouterr().err
    lines = err.splitlines()
    hit = [ln for ln in lines if expect in ln]
    assert len(hit) == 1, err
    assert hit[0].startswith(f"error: {ssp}!/") and "unsupported SSP feature" in hit[0]
    assert "Traceback" not in err


def test_a_system_connector_connection_is_refused(built_fmus, tmp_path, capsys):
    ssp = foreign(tmp_path / "bad.ssp", built_fmus)
    with zipfile.ZipFile(ssp) as zf:
        ssd = zf.read("SystemStructure.ssd").decode()
    ssd = ssd.replace('<ssd:Connection startElement="plant" startConnector="pos"',
                      '<ssd:Connection startConnector="pos"')
    with zipfile.ZipFile(ssp, "w") as zf:
        zf.writestr("SystemStructure.ssd", ssd)
    with pytest.raises(ScenarioError) as e:
        load_scenario(ssp)
    assert any("a connection to a system connector ((system).pos -> ctrl.y)" in p
               for p in e.value.problems)


@pytest.mark.parametrize("content, expect", [
    (None, "not an SSP package (expected a zip with SystemStructure.ssd)"),
    ({"other.txt": "x"}, "not an SSP package: no SystemStructure.ssd at its root"),
    ({"SystemStructure.ssd": "<ssd:SystemStructureDescription"}, "invalid XML"),
    ({"SystemStructure.ssd": FOREIGN_SSD.replace('version="1.0" name="other tool\'s msd"',
                                                 'version="1.0"')},
     "not valid SSP 1.0 (SystemStructureDescription.xsd)"),
])
def test_not_an_ssp_package(tmp_path, content, expect):
    ssp = tmp_path / "x.ssp"
    if content is None:
        ssp.write_text("plain text")
    else:
        with zipfile.ZipFile(ssp, "w") as zf:
            for k, v in content.items():
                zf.writestr(k, v)
    proc = subprocess.run([sys.executable, "-m", "cosim", "validate", str(ssp)],
                          capture_output=True, text=True)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert len(proc.stderr.splitlines()) == 1 and expect in proc.stderr, proc.stderr


def test_export_refuses_a_bad_ssp_path_first(tmp_path, capsys):
    assert main(["export", str(EXAMPLE), "--ssp", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err == f"error: --ssp {tmp_path}: is a folder; expected a file name\n"
    assert list(tmp_path.iterdir()) == []
