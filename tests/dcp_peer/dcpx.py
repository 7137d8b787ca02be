"""DCP slave descriptions (.dcpx, section 5) as far as this peer needs them: identity,
operating modes, time resolution, UDP/IPv4 ports (section 5.11.2) and variables; and the
schema's assertion on <Output> step attributes (data/dcp_peer/output_steps_assertion.txt)."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

from .pdu import DATA_TYPES

_ELEMENT_TYPES = {element: name for name, (_, element, _) in DATA_TYPES.items()}  # Table 169
_CAUSALITIES = {"Input": "input", "Output": "output", "Parameter": "parameter"}   # Table 168
_OP_MODES = {"HardRealTime": "HRT", "SoftRealTime": "SRT", "NonRealTime": "NRT"}  # Table 156


@dataclass
class Variable:
    name: str
    vr: int
    causality: str
    data_type: str
    start: float | int | None = None


@dataclass
class Description:
    name: str
    uuid: str
    op_modes: set[str]
    resolution: tuple[int, int]
    control: tuple[str, int]
    data_host: str | None
    data_ports: list[tuple[int, int]] | None    # None: no port listed (section 4.2.1.3)
    variables: list[Variable] = field(default_factory=list)

    @property
    def dt(self) -> float:
        return self.resolution[0] / self.resolution[1]

    def of(self, causality: str) -> list[Variable]:
        return [v for v in self.variables if v.causality == causality]

    def by_vr(self) -> dict[int, Variable]:
        return {v.vr: v for v in self.variables}

    def accepts_data_port(self, port: int) -> bool:
        """DAT_input_output may only be received over the listed ports (section 4.2.1.3)."""
        return self.data_ports is None or any(a <= port <= b for a, b in self.data_ports)


def _bool(text: str | None, default: bool) -> bool:
    return default if text is None else text.strip() in ("true", "1")


def read(path: Path | str) -> Description:
    root = ET.parse(path).getroot()
    if root.tag != "dcpSlaveDescription":
        raise ValueError(f"{path}: root is <{root.tag}>, not <dcpSlaveDescription>")
    modes = {_OP_MODES[c.tag] for c in root.find("OpMode")}
    res = root.find("TimeRes/Resolution")     # Table 162 defaults 1 / 1000
    resolution = (int(res.get("numerator", "1")), int(res.get("denominator", "1000")))
    udp = root.find("TransportProtocols/UDP_IPv4")
    control = udp.find("Control")
    data = udp.find("DAT_input_output")
    ports = None
    if data is not None and len(data):
        ports = []
        for el in data:
            if el.tag == "AvailablePort":
                ports.append((int(el.get("port")), int(el.get("port"))))
            elif el.tag == "AvailablePortRange":
                ports.append((int(el.get("from")), int(el.get("to"))))
    variables = []
    for el in root.find("Variables").findall("Variable"):
        kind = next(c for c in el if c.tag in _CAUSALITIES)
        type_el = next(c for c in kind if c.tag in _ELEMENT_TYPES)
        data_type = _ELEMENT_TYPES[type_el.tag]
        start = type_el.get("start")
        if start is not None:
            start = float(start) if data_type.startswith("float") else int(start)
        variables.append(Variable(el.get("name"), int(el.get("valueReference")),
                                  _CAUSALITIES[kind.tag], data_type, start))
    return Description(root.get("dcpSlaveName"), root.get("uuid"), modes, resolution,
                       (control.get("host"), int(control.get("port"))),
                       data.get("host") if data is not None else None, ports, variables)


def output_step_violations(path: Path | str) -> list[str]:
    """The variables whose <Output> breaks the schema's assertion: fixed steps with no
    minSteps/maxSteps, or variable steps with both and maxSteps > minSteps."""
    bad = []
    for el in ET.parse(path).getroot().find("Variables").findall("Variable"):
        out = el.find("Output")
        if out is None:
            continue
        fixed = _bool(out.get("fixedSteps"), True)           # Table 170 defaults
        default = int(out.get("defaultSteps", "1"))
        lo, hi = out.get("minSteps"), out.get("maxSteps")
        ok = (fixed and default >= 1 and lo is None and hi is None) or \
             (not fixed and lo is not None and hi is not None and int(hi) > int(lo))
        if not ok:
            bad.append(f"{el.get('name')}: {ET.tostring(out, encoding='unicode').split('>')[0]}>")
    return bad
