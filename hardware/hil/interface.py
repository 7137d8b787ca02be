"""The FMI interface of a HIL FMU, made from the slave's ``.dcpx``.

The slave's inputs, outputs and parameters become the FMU's own, with the same names, so that
the FMU of a slave made from an FMU (``dcpx.from_fmu``) has exactly that FMU's interface and a
scenario swaps one for the other by changing one line. DCP data types map to FMI types as the
emulator maps them the other way: Float64/Float32 -> Real, Uint8 -> Boolean, other integers ->
Integer (Uint32, Int64 and Uint64, which an fmi2Integer cannot hold, -> Real, exact to 2^53).

A ``.dcpx`` knows no FMI Enumerations, Booleans or ranges; when the slave is an FMU served by
the emulator (hil_plant's plant), its model description gives them back (``fmi_details``), so
that an Enumeration parameter of the plant is one of the HIL FMU too (a scenario then gives
its item names to either).

Then come the FMU's own variables: the link's parameters (``dcp_*``) and health outputs
(``link_*``). Every output depends on no input: a value crosses the link only in fmi2DoStep,
so an output never moves on an fmi2Set* (a slave's direct feedthrough becomes one step of
delay).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from xml.sax.saxutils import quoteattr

from fmus.model_description import UNITS, ModelInterface, ScalarVariable

from ..dcpx import SlaveDescription

REAL_TYPES = {"float64", "float32", "uint32", "int64", "uint64"}
INTEGER_TYPES = {"int8", "int16", "int32", "uint16"}
BOOLEAN_TYPES = {"uint8"}
#: DCP operating modes as an FMI Enumeration; the item values are DCP's (Table 9)
MODE_TYPE = "DcpOperatingMode"
MODE_ITEMS = (("SRT", 1, "soft real time: the slave's clock paces the co-simulation"),
              ("NRT", 2, "non-real time: each fmi2DoStep is one STC_do_step"))
#: the link watchdog: the slave is in its safe hold at most one tick (1 ms) after it fires,
#: so 49 ms keeps the hold within 50 ms of the last input
DEFAULT_WATCHDOG_S = 0.049


class HilInterfaceError(ValueError):
    """A .dcpx the HIL FMU cannot be built for; one line."""


def fmi_type(data_type: str) -> str:
    if data_type in REAL_TYPES:
        return "Real"
    if data_type in INTEGER_TYPES:
        return "Integer"
    if data_type in BOOLEAN_TYPES:
        return "Boolean"
    raise KeyError(data_type)


@dataclass(frozen=True)
class FmiDetail:
    """What an FMU's model description says of a variable beyond its .dcpx."""

    type: str                                  # Real, Integer, Boolean, Enumeration
    enumeration: tuple | None = None           # (type name, ((item, value, description), ...))
    min: float | None = None
    max: float | None = None


def fmi_details(model_description: Path | str) -> dict[str, FmiDetail]:
    """Per variable name: FMI type, Enumeration items, range (fmpy reads the FMU or its XML)."""
    from fmpy import read_model_description

    md = read_model_description(str(model_description), validate=False)
    out = {}
    for v in md.modelVariables:
        enum = None
        if v.type == "Enumeration" and v.declaredType is not None:
            enum = (v.declaredType.name, tuple((i.name, int(i.value), i.description or "")
                                               for i in v.declaredType.items))
        num = (lambda x: None if x in (None, "") else float(x))
        out[v.name] = FmiDetail(v.type, enum, num(getattr(v, "min", None)),
                                num(getattr(v, "max", None)))
    return out


@dataclass
class HilInterface(ModelInterface):
    """A ModelInterface whose Integer variables named in ``enumerations`` are FMI Enumerations
    (their types written to TypeDefinitions): ``dcp_mode``, and a served FMU's own."""

    enumerations: dict[str, tuple[str, tuple]] = field(default_factory=dict)  # var -> type, items

    def fingerprint(self) -> str:
        extra = [f"{v}:{t}:{items!r}" for v, (t, items) in sorted(self.enumerations.items())]
        return "\n".join([super().fingerprint(), *extra])

    def enumeration_range(self, name: str) -> tuple[int, int] | None:
        if name not in self.enumerations:
            return None
        values = [v for _, v, _ in self.enumerations[name][1]]
        return min(values), max(values)

    def to_xml(self) -> str:
        lines = super().to_xml().splitlines()
        types: dict[str, tuple] = {}
        for var, (type_name, items) in self.enumerations.items():
            types.setdefault(type_name, items)
            for i, line in enumerate(lines):
                if f'name="{var}"' in line and "<ScalarVariable" in line:
                    lines[i] = line.replace("<Integer", f'<Enumeration declaredType="{type_name}"')
        if not types:
            return "\n".join(lines) + "\n"
        xml = ["  <TypeDefinitions>"]
        for type_name, items in types.items():
            xml += [f"    <SimpleType name={quoteattr(type_name)}>", "      <Enumeration>"]
            xml += [f"        <Item name={quoteattr(n)} value=\"{v}\"" +
                    (f" description={quoteattr(d)}" if d else "") + "/>" for n, v, d in items]
            xml += ["      </Enumeration>", "    </SimpleType>"]
        xml.append("  </TypeDefinitions>")
        # TypeDefinitions follow UnitDefinitions (or CoSimulation) in the schema's order
        at = next((i for i, ln in enumerate(lines) if ln.strip() == "</UnitDefinitions>"),
                  next(i for i, ln in enumerate(lines) if ln.lstrip().startswith("<CoSimulation")))
        lines[at + 1:at + 1] = xml
        return "\n".join(lines) + "\n"


@dataclass(frozen=True)
class SlaveVariable:
    """A slave variable as the FMU maps it: its FMI side and its DCP side."""

    name: str
    causality: str
    fmi_type: str
    dcp_vr: int
    dcp_type: str


def _own_variables(desc: SlaveDescription) -> list[ScalarVariable]:
    mode = "SRT" if "SRT" in desc.op_modes else "NRT"
    modes = ", ".join(f"{n} = {v}" for n, v, _ in MODE_ITEMS)
    p = [
        ScalarVariable("dcp_host", "parameter", type="String", start=desc.host,
                       description="IPv4 address of the DCP slave (or of a relay in front of it)"),
        ScalarVariable("dcp_port", "parameter", type="Integer", start=desc.port, min=1,
                       max=65535, description="UDP port of the slave's control PDUs"),
        ScalarVariable("dcp_data_port", "parameter", type="Integer", start=0, min=0, max=65535,
                       description="the slave's own port for the inputs' DAT_input_output "
                                   "(CFG_source_network_information); 0 = the .dcpx's "
                                   "DAT_input_output port, else dcp_port. A relay in between: "
                                   "the slave's port behind it (the inputs still go to "
                                   "dcp_host:dcp_port)"),
        ScalarVariable("dcp_reply_host", "parameter", type="String", start="",
                       description="where the slave sends its outputs "
                                   "(CFG_target_network_information); empty = this FMU"),
        ScalarVariable("dcp_reply_port", "parameter", type="Integer", start=0, min=0,
                       max=65535, description="port of dcp_reply_host; 0 = this FMU's"),
        ScalarVariable("dcp_mode", "parameter", type="Integer", start=dict(
            (n, v) for n, v, _ in MODE_ITEMS)[mode],
            description=f"DCP operating mode ({modes})"),
        ScalarVariable("dcp_step_timeout", "parameter", start=desc.step, unit="s", min=0.0,
                       description="SRT: how long after its due time fmi2DoStep waits for the "
                                   "step's outputs before it holds the last ones (a deadline "
                                   "miss); default one slave cycle"),
        ScalarVariable("dcp_watchdog", "parameter", start=DEFAULT_WATCHDOG_S, unit="s",
                       min=0.0, description="no data from the slave for this long: the link "
                                            "is lost (fmi2Error); NRT: longest wait for an "
                                            "answer"),
        ScalarVariable("dcp_max_missed", "parameter", type="Integer", start=0, min=0,
                       max=2**31 - 1, description="more consecutive deadline misses than "
                                                  "this: fmi2Error (0 = no limit)"),
        ScalarVariable("dcp_key_file", "parameter", type="String", start="",
                       description="authenticated mode (an extension of DCP 1.0): the file "
                                   "with the key shared with the slave; empty = standard DCP"),
        ScalarVariable("dcp_log", "parameter", type="String", start="",
                       description="path prefix: per-step timing to PREFIX.steps.csv, link "
                                   "counters to PREFIX.link.json (empty = none)"),
    ]
    o = [
        ScalarVariable("link_rtt", "output", unit="s", description="newest round trip: "
                       "INF_state -> RSP_state_ack (SRT, one probe per step), STC_do_step -> "
                       "COMPUTED (NRT)"),
        ScalarVariable("link_lateness", "output", unit="s", description="how late after its "
                       "due time on the slave's clock this step's outputs came (SRT; 0 in NRT)"),
        ScalarVariable("link_lost", "output", type="Integer",
                       description="output PDUs of the slave never received (sequence gaps)"),
        ScalarVariable("link_late", "output", type="Integer",
                       description="output PDUs that came after their step had ended"),
        ScalarVariable("link_duplicate", "output", type="Integer",
                       description="output PDUs received twice"),
        ScalarVariable("link_out_of_order", "output", type="Integer",
                       description="output PDUs older than one already taken (dropped)"),
        ScalarVariable("link_missed", "output", type="Integer",
                       description="steps that ended without new outputs (held: deadline misses)"),
    ]
    for v in o:
        v.variability = "discrete"
    return p + o


def slave_variables(desc: SlaveDescription, where: str) -> list[SlaveVariable]:
    out = []
    for v in desc.variables:
        if v.causality not in ("input", "output", "parameter"):
            continue  # structural parameters are not configurable over the link
        try:
            t = fmi_type(v.data_type)
        except KeyError:
            raise HilInterfaceError(f"{where}: variable {v.name!r} is {v.data_type}; the HIL FMU "
                                    "exchanges numbers only") from None
        out.append(SlaveVariable(v.name, v.causality, t, v.value_reference, v.data_type))
    return out


def hil_interface(desc: SlaveDescription, name: str, where: str,
                  details: dict[str, FmiDetail] | None = None) -> tuple[HilInterface,
                                                                        list[SlaveVariable]]:
    """The FMU's interface and the slave variables in the order the C tables list them;
    `details` (``fmi_details`` of the served FMU) restore its Enumerations and ranges."""
    details = details or {}
    enumerations = {"dcp_mode": (MODE_TYPE, MODE_ITEMS)}
    own = _own_variables(desc)
    own_names = {v.name for v in own}
    svars = slave_variables(desc, where)
    variables = []
    for sv, dv in zip(svars, [v for v in desc.variables
                              if v.causality in ("input", "output", "parameter")]):
        if sv.name in own_names:
            raise HilInterfaceError(f"{where}: variable {sv.name!r} clashes with the HIL FMU's own "
                                    "(dcp_* parameters, link_* outputs)")
        unit = dv.unit if dv.unit in UNITS and sv.fmi_type == "Real" else None
        desc_text = dv.description or ""
        if dv.unit and unit is None and sv.fmi_type == "Real":
            desc_text = f"{desc_text} [{dv.unit}]".strip()
        kw = {}
        if sv.causality != "output":
            start = dv.start if dv.start is not None else 0
            kw["start"] = bool(start) if sv.fmi_type == "Boolean" else start
        detail = details.get(sv.name)
        if detail is not None and sv.fmi_type == "Integer":
            if detail.enumeration:
                enumerations[sv.name] = detail.enumeration
            else:
                kw.update(min=detail.min, max=detail.max)
        variables.append(ScalarVariable(sv.name, sv.causality, type=sv.fmi_type, unit=unit,
                                        description=desc_text, **kw))
    ordered = ([v for v in variables if v.causality == "input"] +
               [v for v in variables if v.causality == "output"] +
               [v for v in variables if v.causality == "parameter"] + own)
    iface = HilInterface(
        name, f"hardware in the loop: DCP 1.0 master of slave '{desc.name}' over UDP/IPv4 "
              f"({', '.join(desc.op_modes)})", ordered, dependencies={},
        can_get_and_set_state=False, can_handle_variable_step=True,
        default_step=desc.step, generation_tool="underwater-cosim hardware.hil",
        enumerations=enumerations)
    order = {"input": 0, "output": 1, "parameter": 2}
    return iface, sorted(svars, key=lambda s: order[s.causality])
