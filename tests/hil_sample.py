"""hil_sample.fmu: a small FMI 2.0 CS FMU (mass, spring, damper, brake) for the emulator."""

from __future__ import annotations

import hashlib
import os
import subprocess
import tempfile
import zipfile
from pathlib import Path

SOURCE = Path(__file__).resolve().parent / "fmus" / "hil_sample.c"
GUID = "{6f1c1c53-5a43-4c1e-9d61-1d1e6a2b7f01}"
MODEL_DESCRIPTION = f"""<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="hil_sample" guid="{GUID}"
    description="mass-spring-damper with a brake, for the DCP emulator's tests"
    generationTool="underwater-cosim tests.hil_sample" variableNamingConvention="structured"
    numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="hil_sample" canHandleVariableCommunicationStepSize="true"/>
  <UnitDefinitions>
    <Unit name="m"><BaseUnit m="1"/></Unit>
    <Unit name="m/s"><BaseUnit m="1" s="-1"/></Unit>
    <Unit name="N"><BaseUnit kg="1" m="1" s="-2"/></Unit>
    <Unit name="kg"><BaseUnit kg="1"/></Unit>
  </UnitDefinitions>
  <DefaultExperiment startTime="0.0" stopTime="1.0" stepSize="0.001"/>
  <ModelVariables>
    <ScalarVariable name="x" valueReference="0" causality="output" variability="continuous"
        initial="exact" description="position along +x"><Real start="0.1" unit="m"/></ScalarVariable>
    <ScalarVariable name="v" valueReference="1" causality="output" variability="continuous"
        initial="exact" description="velocity along +x"><Real start="0.0" unit="m/s"/></ScalarVariable>
    <ScalarVariable name="F" valueReference="2" causality="input" variability="continuous"
        description="force along +x"><Real start="0.0" unit="N"/></ScalarVariable>
    <ScalarVariable name="m" valueReference="3" causality="parameter" variability="fixed"
        initial="exact"><Real start="1.0" unit="kg"/></ScalarVariable>
    <ScalarVariable name="c" valueReference="4" causality="parameter" variability="fixed"
        initial="exact" description="damping, N s/m"><Real start="0.5"/></ScalarVariable>
    <ScalarVariable name="k" valueReference="5" causality="parameter" variability="fixed"
        initial="exact" description="stiffness, N/m"><Real start="20.0"/></ScalarVariable>
    <ScalarVariable name="n" valueReference="0" causality="output" variability="discrete"
        initial="exact" description="doSteps taken"><Integer start="0"/></ScalarVariable>
    <ScalarVariable name="brake" valueReference="0" causality="input" variability="discrete"
        description="hold the mass"><Boolean start="false"/></ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="1" dependencies=""/>
      <Unknown index="2" dependencies=""/>
      <Unknown index="7" dependencies=""/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="1"/><Unknown index="2"/><Unknown index="7"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
"""


def build() -> Path:
    """build/hardware/hil_sample_<hash>.fmu, compiled once per source."""
    from fmus.paths import build_dir, fmi2_headers

    from hardware.build import _cc

    cmd = [_cc(), "-O2", "-std=c99", "-shared", "-fPIC", f"-I{fmi2_headers()}"]
    key = hashlib.sha256(SOURCE.read_bytes() + MODEL_DESCRIPTION.encode() + " ".join(cmd).encode())
    out = build_dir().parent / "hardware" / f"hil_sample_{key.hexdigest()[:16]}.fmu"
    if out.exists():
        return out
    out.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp:
        so = Path(tmp) / "hil_sample.so"
        proc = subprocess.run(cmd + ["-o", str(so), str(SOURCE), "-lm"], capture_output=True,
                              text=True)
        if proc.returncode != 0:
            raise RuntimeError(f"building hil_sample.fmu failed: {proc.stderr.strip()[:300]}")
        part = out.with_suffix(f".{os.getpid()}.part")
        with zipfile.ZipFile(part, "w", zipfile.ZIP_DEFLATED) as z:
            z.writestr("modelDescription.xml", MODEL_DESCRIPTION)
            z.write(so, "binaries/linux64/hil_sample.so")
        os.replace(part, out)
    return out
