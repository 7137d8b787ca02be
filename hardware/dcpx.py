"""DCP slave description files (`.dcpx`, DCP 1.0 section 5): write, read, validate, and make
one for any FMI 2.0 Co-Simulation FMU.

Only what this bench's slaves and masters use is modelled: operating modes, the time
resolution, UDP/IPv4 transport, capability flags, and numeric Input/Output/Parameter
variables (with start values, units and the outputs' run-time dependencies). Reading reports
the first problem as one line naming the file and the element.
"""

from __future__ import annotations

import uuid as uuidlib
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from fractions import Fraction
from pathlib import Path

# DCP data type element names (Table 169) <-> the codec's type names
TYPE_ELEMENTS = {"Uint8": "uint8", "Uint16": "uint16", "Uint32": "uint32", "Uint64": "uint64",
                 "Int8": "int8", "Int16": "int16", "Int32": "int32", "Int64": "int64",
                 "Float32": "float32", "Float64": "float64", "String": "string",
                 "Binary": "binary"}
ELEMENT_OF_TYPE = {v: k for k, v in TYPE_ELEMENTS.items()}
CAUSALITIES = {"Input": "input", "Output": "output", "Parameter": "parameter",
               "StructuralParameter": "structuralParameter"}
ELEMENT_OF_CAUSALITY = {v: k for k, v in CAUSALITIES.items()}
VARIABILITIES = {"fixed", "tunable", "discrete", "continuous"}
OP_MODE_ELEMENTS = {"HardRealTime": "HRT", "SoftRealTime": "SRT", "NonRealTime": "NRT"}
MAX_PDU_SIZE = 1472
# FMI 2.0 type -> DCP type, and the high bits that keep value references of different FMI
# types apart (FMI numbers them per type; DCP needs one number per variable)
FMI_TYPES = {"Real": ("float64", 0), "Integer": ("int32", 1), "Enumeration": ("int32", 1),
             "Boolean": ("uint8", 2)}


class DcpxError(ValueError):
    """A .dcpx that does not describe a usable slave; the message is one line."""


@dataclass
class Variable:
    name: str
    value_reference: int
    causality: str                  # input, output, parameter
    data_type: str                  # codec type name: float64, int32, uint8, ...
    variability: str = "continuous"
    start: float | int | None = None
    unit: str | None = None
    description: str | None = None
    depends_on: list[int] | None = None   # outputs: vrs of the inputs they depend on directly
    min: float | int | None = None  # the data type element's min/max (inputs: the slave's
    max: float | int | None = None  # command limits), in the variable's unit


@dataclass
class SlaveDescription:
    name: str
    uuid: str
    op_modes: list[str] = field(default_factory=lambda: ["SRT", "NRT"])
    resolution: tuple[int, int] = (1, 1000)    # seconds = numerator / denominator
    host: str = "127.0.0.1"
    port: int = 8080
    variables: list[Variable] = field(default_factory=list)
    description: str | None = None
    generation_tool: str = "underwater-cosim hardware.dcpx"
    can_handle_reset: bool = True
    can_handle_variable_steps: bool = True
    max_pdu_size: int = MAX_PDU_SIZE
    # DAT_input_output: the slave's port(s) for input data; None: its control port
    data_port: int | None = None
    data_port_range: tuple[int, int] | None = None
    # Heartbeat/MaximumPeriodicInterval (s): the longest time between the master's INF_state
    # the slave accepts in Run (canMonitorHeartbeat); None: not monitored
    heartbeat: tuple[int, int] | None = None

    @property
    def input_data_port(self) -> int:
        """Where the slave takes its inputs: its declared data port (the first of a range),
        else its control port."""
        if self.data_port:
            return self.data_port
        if self.data_port_range:
            return self.data_port_range[0]
        return self.port

    @property
    def step(self) -> float:
        return self.resolution[0] / self.resolution[1]

    def by_causality(self, causality: str) -> list[Variable]:
        return [v for v in self.variables if v.causality == causality]

    def variable(self, name: str) -> Variable:
        for v in self.variables:
            if v.name == name:
                return v
        raise KeyError(name)


def _fmt(value) -> str:
    if isinstance(value, bool):
        return "1" if value else "0"
    if isinstance(value, float):
        return repr(value)
    return str(value)


def to_xml(desc: SlaveDescription) -> str:
    root = ET.Element("dcpSlaveDescription", {
        "dcpMajorVersion": "1", "dcpMinorVersion": "0", "dcpSlaveName": desc.name,
        "uuid": desc.uuid, "variableNamingConvention": "structured",
        "generationTool": desc.generation_tool})
    if desc.description:
        root.set("description", desc.description)
    modes = ET.SubElement(root, "OpMode")
    for element, mode in OP_MODE_ELEMENTS.items():
        if mode in desc.op_modes:
            attrs = _steps_attrs(desc.can_handle_variable_steps) if mode == "NRT" else {}
            ET.SubElement(modes, element, attrs)
    units = sorted({v.unit for v in desc.variables if v.unit})
    if units:
        ud = ET.SubElement(root, "UnitDefinitions")
        for u in units:
            ET.SubElement(ud, "Unit", {"name": u})
    tr = ET.SubElement(root, "TimeRes")
    ET.SubElement(tr, "Resolution", {"numerator": str(desc.resolution[0]),
                                     "denominator": str(desc.resolution[1]), "fixed": "true"})
    if desc.heartbeat:
        hb = ET.SubElement(root, "Heartbeat")
        ET.SubElement(hb, "MaximumPeriodicInterval", {"numerator": str(desc.heartbeat[0]),
                                                      "denominator": str(desc.heartbeat[1])})
    tp = ET.SubElement(root, "TransportProtocols")
    udp = ET.SubElement(tp, "UDP_IPv4", {"maxPduSize": str(desc.max_pdu_size)})
    ET.SubElement(udp, "Control", {"host": desc.host, "port": str(desc.port)})
    data = ET.SubElement(udp, "DAT_input_output", {"host": desc.host})
    if desc.data_port_range and not desc.data_port:
        ET.SubElement(data, "AvailablePortRange", {"from": str(desc.data_port_range[0]),
                                                   "to": str(desc.data_port_range[1])})
    else:
        ET.SubElement(data, "AvailablePort", {"port": str(desc.data_port or desc.port)})
    ET.SubElement(root, "CapabilityFlags", {
        "canAcceptConfigPdus": "true", "canHandleReset": _bool(desc.can_handle_reset),
        "canHandleVariableSteps": _bool(desc.can_handle_variable_steps),
        "canMonitorHeartbeat": _bool(desc.heartbeat is not None), "canProvideLogOnRequest": "false",
        "canProvideLogOnNotification": "false"})
    variables = ET.SubElement(root, "Variables")
    for v in desc.variables:
        attrs = {"name": v.name, "valueReference": str(v.value_reference),
                 "variability": v.variability}
        if v.description:
            attrs["description"] = v.description
        var = ET.SubElement(variables, "Variable", attrs)
        kind_attrs = _steps_attrs(True) if v.causality == "output" else {}
        kind = ET.SubElement(var, ELEMENT_OF_CAUSALITY[v.causality], kind_attrs)
        type_attrs = {}
        if v.start is not None and v.causality != "output":
            type_attrs["start"] = _fmt(v.start)
        if v.unit and v.data_type.startswith("float"):
            type_attrs["unit"] = v.unit
        for bound in ("min", "max"):
            if getattr(v, bound) is not None and v.causality != "output":
                type_attrs[bound] = _fmt(getattr(v, bound))
        ET.SubElement(kind, ELEMENT_OF_TYPE[v.data_type], type_attrs)
        if v.causality == "output" and v.depends_on is not None:
            run = ET.SubElement(ET.SubElement(kind, "Dependencies"), "Run")
            for vr in v.depends_on:
                ET.SubElement(run, "Dependency", {"vr": str(vr), "dependencyKind": "dependent"})
    ET.indent(root)
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="unicode") + "\n"


# Steps of an output or of NRT (DCP 1.0 schema's assertion): fixed steps have defaultSteps >= 1
# and no minSteps/maxSteps; variable steps give both, maxSteps > minSteps. Ours vary from 1 to
# the largest steps CFG_steps/STC_do_step can carry (uint32).
MAX_STEPS = 2**32 - 1


def _steps_attrs(variable: bool) -> dict[str, str]:
    if not variable:
        return {"defaultSteps": "1", "fixedSteps": "true"}
    return {"defaultSteps": "1", "fixedSteps": "false", "minSteps": "1",
            "maxSteps": str(MAX_STEPS)}


def _bool(b: bool) -> str:
    return "true" if b else "false"


def write(desc: SlaveDescription, path: Path | str) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(to_xml(desc), encoding="utf-8")
    return path


# ---- reading ----

def _uint(text: str | None, where: str, what: str, maximum: int = 2**64 - 1) -> int:
    try:
        value = int(text)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise DcpxError(f"{where}: {what} must be an unsigned integer, not {text!r}") from None
    if not 0 <= value <= maximum:
        raise DcpxError(f"{where}: {what} must be in 0..{maximum}, not {value}")
    return value


def _number(text: str, data_type: str, where: str, what: str = "start"):
    try:
        value = float(text) if data_type.startswith("float") else int(text)
    except ValueError:
        raise DcpxError(f"{where}: {what} {text!r} is not a {data_type} value") from None
    if isinstance(value, float) and value != value or value in (float("inf"), float("-inf")):
        raise DcpxError(f"{where}: {what} may not be NaN or infinite (section 5.3)")
    return value


def read(path: Path | str) -> SlaveDescription:
    """Parse and check a .dcpx; DcpxError names the file and the element on any problem."""
    path = Path(path)
    try:
        root = ET.parse(path).getroot()
    except FileNotFoundError:
        raise DcpxError(f"{path}: no such file") from None
    except ET.ParseError as e:
        raise DcpxError(f"{path}: not well-formed XML ({e})") from None
    return parse(root, str(path))


def parse(root: ET.Element, source: str = "<dcpx>") -> SlaveDescription:
    where = f"{source}: <{root.tag}>"
    if root.tag != "dcpSlaveDescription":
        raise DcpxError(f"{where}: the root element must be <dcpSlaveDescription>")
    if root.get("dcpMajorVersion") != "1" or root.get("dcpMinorVersion") != "0":
        raise DcpxError(f"{where}: dcpMajorVersion/dcpMinorVersion must be 1/0 (DCP 1.0), "
                        f"not {root.get('dcpMajorVersion')}/{root.get('dcpMinorVersion')}")
    name = root.get("dcpSlaveName") or ""
    if not name.strip():
        raise DcpxError(f"{where}: dcpSlaveName is missing")
    uuid_text = root.get("uuid") or ""
    try:
        uuidlib.UUID(uuid_text)
    except ValueError:
        raise DcpxError(f"{where}: uuid {uuid_text!r} is not a UUID (RFC 4122 text)") from None

    modes_el = root.find("OpMode")
    if modes_el is None:
        raise DcpxError(f"{source}: <OpMode>: missing (at least one operating mode is required)")
    modes = []
    for child in modes_el:
        if child.tag not in OP_MODE_ELEMENTS:
            raise DcpxError(f"{source}: <OpMode>/<{child.tag}>: unknown operating mode "
                            f"(expected {', '.join(OP_MODE_ELEMENTS)})")
        modes.append(OP_MODE_ELEMENTS[child.tag])
    if not modes:
        raise DcpxError(f"{source}: <OpMode>: no operating mode listed")

    res_el = root.find("TimeRes/Resolution")
    if res_el is None:
        raise DcpxError(f"{source}: <TimeRes>/<Resolution>: missing (this bench needs a fixed "
                        "resolution)")
    rwhere = f"{source}: <TimeRes>/<Resolution>"
    resolution = (_uint(res_el.get("numerator", "1"), rwhere, "numerator", 2**32 - 1),
                  _uint(res_el.get("denominator", "1000"), rwhere, "denominator", 2**32 - 1))
    if 0 in resolution:
        raise DcpxError(f"{rwhere}: numerator and denominator must be positive")

    udp = root.find("TransportProtocols/UDP_IPv4")
    if udp is None:
        raise DcpxError(f"{source}: <TransportProtocols>/<UDP_IPv4>: missing (the bench's "
                        "transport is UDP/IPv4)")
    control = udp.find("Control")
    cwhere = f"{source}: <UDP_IPv4>/<Control>"
    if control is None or not control.get("host") or not control.get("port"):
        raise DcpxError(f"{cwhere}: host and port of the control PDUs are required")
    port = _uint(control.get("port"), cwhere, "port", 65535)
    max_pdu = _uint(udp.get("maxPduSize", str(MAX_PDU_SIZE)), f"{source}: <UDP_IPv4>",
                    "maxPduSize", 65507)
    data_port, data_range = _data_ports(udp, source)
    if data_port == port:
        data_port = None  # the control port: nothing of its own
    heartbeat = None
    hb = root.find("Heartbeat/MaximumPeriodicInterval")
    if hb is not None:
        hwhere = f"{source}: <Heartbeat>/<MaximumPeriodicInterval>"
        heartbeat = (_uint(hb.get("numerator", "1"), hwhere, "numerator", 2**32 - 1),
                     _uint(hb.get("denominator", "1"), hwhere, "denominator", 2**32 - 1))
        if 0 in heartbeat:
            raise DcpxError(f"{hwhere}: numerator and denominator must be positive")

    flags = root.find("CapabilityFlags")
    flag = (lambda n, d: (flags.get(n, d) if flags is not None else d) == "true")

    variables_el = root.find("Variables")
    if variables_el is None:
        raise DcpxError(f"{source}: <Variables>: missing")
    variables: list[Variable] = []
    seen_vr: dict[int, str] = {}
    seen_names: set[str] = set()
    for i, el in enumerate(variables_el.findall("Variable"), start=1):
        vname = el.get("name")
        vwhere = f"{source}: <Variables>/<Variable> #{i}" + (f" '{vname}'" if vname else "")
        if not vname:
            raise DcpxError(f"{vwhere}: name is required")
        if vname in seen_names:
            raise DcpxError(f"{vwhere}: name is used by another variable")
        seen_names.add(vname)
        vr = _uint(el.get("valueReference"), vwhere, "valueReference")
        if vr in seen_vr:
            raise DcpxError(f"{vwhere}: valueReference {vr} is also '{seen_vr[vr]}'s")
        seen_vr[vr] = vname
        kinds = [c for c in el if c.tag in CAUSALITIES]
        if len(kinds) != 1:
            raise DcpxError(f"{vwhere}: needs exactly one of <Input>, <Output>, <Parameter>, "
                            "<StructuralParameter>")
        kind = kinds[0]
        types = [c for c in kind if c.tag in TYPE_ELEMENTS]
        if len(types) != 1:
            raise DcpxError(f"{vwhere}/<{kind.tag}>: needs exactly one data type element "
                            f"({', '.join(TYPE_ELEMENTS)})")
        type_el = types[0]
        data_type = TYPE_ELEMENTS[type_el.tag]
        variability = el.get("variability", "continuous" if kind.tag in ("Input", "Output")
                             else "fixed")
        if variability not in VARIABILITIES:
            raise DcpxError(f"{vwhere}: variability {variability!r} is not one of "
                            f"{', '.join(sorted(VARIABILITIES))}")
        start = type_el.get("start")
        if start is not None and data_type not in ("string", "binary"):
            start = _number(start, data_type, f"{vwhere}/<{kind.tag}>/<{type_el.tag}>")
        depends = None
        run = kind.find("Dependencies/Run")
        if run is not None:
            depends = [_uint(d.get("vr"), f"{vwhere}/<Dependencies>/<Run>/<Dependency>", "vr")
                       for d in run.findall("Dependency")]
        bounds = {}
        for bound in ("min", "max"):
            text = type_el.get(bound)
            if text is not None and data_type not in ("string", "binary"):
                bounds[bound] = _number(text, data_type, f"{vwhere}/<{kind.tag}>/<{type_el.tag}>",
                                        bound)
        if "min" in bounds and "max" in bounds and bounds["min"] > bounds["max"]:
            raise DcpxError(f"{vwhere}/<{kind.tag}>/<{type_el.tag}>: min {bounds['min']} is "
                            f"above max {bounds['max']}")
        variables.append(Variable(vname, vr, CAUSALITIES[kind.tag], data_type, variability,
                                  start, type_el.get("unit"), el.get("description"), depends,
                                  bounds.get("min"), bounds.get("max")))
    for v in variables:
        for vr in v.depends_on or []:
            if vr not in seen_vr:
                raise DcpxError(f"{source}: <Variable> '{v.name}'/<Dependency>: vr {vr} is no "
                                "variable of this slave")
    return SlaveDescription(name=name, uuid=uuid_text, op_modes=modes, resolution=resolution,
                            host=control.get("host"), port=port, variables=variables,
                            description=root.get("description"),
                            generation_tool=root.get("generationTool", ""),
                            can_handle_reset=flag("canHandleReset", "false"),
                            can_handle_variable_steps=flag("canHandleVariableSteps", "false"),
                            max_pdu_size=max_pdu, data_port=data_port,
                            data_port_range=data_range, heartbeat=heartbeat)


def _data_ports(udp: ET.Element, source: str) -> tuple[int | None, tuple[int, int] | None]:
    """DAT_input_output's first AvailablePort, else its first AvailablePortRange."""
    data = udp.find("DAT_input_output")
    if data is None:
        return None, None
    where = f"{source}: <UDP_IPv4>/<DAT_input_output>"
    single = data.find("AvailablePort")
    if single is not None:
        return _uint(single.get("port"), f"{where}/<AvailablePort>", "port", 65535) or None, None
    rng = data.find("AvailablePortRange")
    if rng is None:
        return None, None
    rwhere = f"{where}/<AvailablePortRange>"
    first = _uint(rng.get("from"), rwhere, "from", 65535)
    last = _uint(rng.get("to"), rwhere, "to", 65535)
    if not 0 < first <= last:
        raise DcpxError(f"{rwhere}: expected 0 < from <= to, not from={first} to={last}")
    return None, (first, last)


# ---- from an FMU ----

def dcp_value_reference(fmi_type: str, fmi_vr: int) -> int:
    """FMI numbers value references per type; DCP needs one per variable: type in bits 32+."""
    return (FMI_TYPES[fmi_type][1] << 32) | fmi_vr


def resolution_of(step: float) -> tuple[int, int]:
    """The step as numerator/denominator (0.001 s -> 1/1000)."""
    if not step > 0:
        raise DcpxError(f"the communication step must be positive, not {step}")
    f = Fraction(step).limit_denominator(10**9)
    return f.numerator, f.denominator


def _fmi_bound(sv, bound: str):
    """An FMI variable's min or max (its own, else its declared type's) as a number, or None;
    Booleans have none (0/1 is their range)."""
    if sv.type not in ("Real", "Integer", "Enumeration"):
        return None
    value = getattr(sv, bound, None)
    if value is None and getattr(sv, "declaredType", None) is not None:
        value = getattr(sv.declaredType, bound, None)
    if value is None:
        return None
    return float(value) if sv.type == "Real" else int(value)


def from_fmu(fmu: Path | str, *, host: str = "127.0.0.1", port: int = 8080,
             step: float | None = None, op_modes=("SRT", "NRT")) -> SlaveDescription:
    """The .dcpx of an FMI 2.0 CS FMU served by the emulator: its inputs, outputs and
    parameters (Real -> Float64, Integer/Enumeration -> Int32, Boolean -> Uint8; String
    variables are left out), its step (default experiment's stepSize unless given) as the
    fixed time resolution."""
    from fmpy import read_model_description

    fmu = Path(fmu)
    md = read_model_description(str(fmu), validate=False)
    if md.fmiVersion != "2.0" or md.coSimulation is None:
        raise DcpxError(f"{fmu}: not an FMI 2.0 Co-Simulation FMU")
    if step is None:
        de = md.defaultExperiment
        step = float(de.stepSize) if de is not None and de.stepSize else None
        if step is None:
            raise DcpxError(f"{fmu}: no DefaultExperiment stepSize; give the step (--step)")
    index_vr = {}
    for i, sv in enumerate(md.modelVariables):
        if sv.type in FMI_TYPES:
            index_vr[i] = dcp_value_reference(sv.type, sv.valueReference)
    deps = {}
    for unknown in md.outputs:
        if unknown.dependencies is not None:
            deps[id(unknown.variable)] = [
                dcp_value_reference(d.type, d.valueReference) for d in unknown.dependencies
                if d.type in FMI_TYPES and d.causality == "input"]
    variables = []
    for sv in md.modelVariables:
        if sv.type not in FMI_TYPES or sv.causality not in ("input", "output", "parameter"):
            continue
        data_type = FMI_TYPES[sv.type][0]
        start = None  # outputs carry no start value in a .dcpx (section 5.13.3)
        if sv.start is not None and sv.causality != "output":
            start = (float(sv.start) if sv.type == "Real" else
                     int(sv.start in ("true", "1", True)) if sv.type == "Boolean" else int(sv.start))
        variability = ("tunable" if sv.variability == "tunable" else "fixed") \
            if sv.causality == "parameter" else \
            ("discrete" if sv.variability == "discrete" else "continuous")
        unit = getattr(sv, "unit", None) or (sv.declaredType.unit if getattr(sv, "declaredType", None)
                                             is not None and getattr(sv.declaredType, "unit", None)
                                             else None)
        lo, hi = _fmi_bound(sv, "min"), _fmi_bound(sv, "max")
        variables.append(Variable(sv.name, dcp_value_reference(sv.type, sv.valueReference),
                                  sv.causality, data_type, variability, start, unit,
                                  sv.description, deps.get(id(sv)), lo, hi))
    guid = md.guid or md.modelName
    return SlaveDescription(
        name=md.modelName, uuid=str(uuidlib.uuid5(uuidlib.NAMESPACE_URL, f"dcp-slave:{guid}")),
        op_modes=list(op_modes), resolution=resolution_of(step), host=host, port=port,
        variables=variables, description=f"{md.modelName} (FMI 2.0 CS) served as a DCP slave")
