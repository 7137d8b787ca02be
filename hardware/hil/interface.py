"""The FMI interface of a HIL FMU, made from the slave's ``.dcpx``.

The slave's inputs, outputs and parameters become the FMU's own, with the same names, so that
the FMU of a slave made from an FMU (``dcpx.from_fmu``) has exactly that FMU's interface and a
scenario swaps one for the other by changing one line. DCP data types map to FMI types as the
emulator maps them the other way: Float64/Float32 -> Real, Uint8 -> Boolean, other integers ->
Integer (Uint32, Int64 and Uint64, which an fmi2Integer cannot hold, -> Real, exact to 2^53).

Then come the FMU's own variables: the link's parameters (``dcp_*``) and health outputs
(``link_*``). Every output depends on no input: a value crosses the link only in fmi2DoStep,
so an output never moves on an fmi2Set* (a slave's direct feedthrough becomes one step of
delay).
"""

from __future__ import annotations

from dataclasses import dataclass, field

from fmus.model_description import UNITS, ModelInterface, ScalarVariable

from ..dcpx import SlaveDescription

REAL_TYPES = {"float64", "float32", "uint32", "int64", "uint64"}
INTEGER_TYPES = {"int8", "int16", "int32", "uint16"}
BOOLEAN_TYPES = {"uint8"}
#: DCP operating modes as an FMI Enumeration; the item values are DCP's (Table 9)
MODE_TYPE = "DcpOperatingMode"
MODE_ITEMS = (("SRT", 1, "soft real time: the slave's clock paces the co-simulation"),
              ("NRT", 2, "non-real time: each fmi2DoStep is one STC_do_step"))
DEFAULT_WATCHDOG_S = 0.05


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


@dataclass
class HilInterface(ModelInterface):
    """A ModelInterface whose ``dcp_mode`` is an FMI Enumeration (written to TypeDefinitions)."""

    enumerations: dict[str, tuple[str, tuple]] = field(default_factory=dict)  # var -> type, items

    def fingerprint(self) -> str:
        extra = [f"{v}:{t}:{items!r}" for v, (t, items) in sorted(self.enumerations.items())]
        return "\n".join([super().fingerprint(), *extra])

    def to_xml(self) -> str:
        lines = super().to_xml().splitlines()
        types = []
        for var, (type_name, items) in self.enumerations.items():
            types.append(f'    <SimpleType name="{type_name}">')
            types.append("      <Enumeration>")
            types += [f'        <Item name="{n}" value="{v}" description="{d}"/>'
                      for n, v, d in items]
            types += ["      </Enumeration>", "    </SimpleType>"]
            for i, line in enumerate(lines):
                if f'name="{var}"' in line and "<ScalarVariable" in line:
                    lines[i] = line.replace("<Integer", f'<Enumeration declaredType="{type_name}"')
        if types:
            # TypeDefinitions follow UnitDefinitions (or CoSimulation) in the schema's order
            at = next((i for i, ln in enumerate(lines) if ln.strip() == "</UnitDefinitions>"),
                      next(i for i, ln in enumerate(lines) if ln.lstrip().startswith("<CoSimulation")))
            lines[at + 1:at + 1] = ["  <TypeDefinitions>", *types, "  </TypeDefinitions>"]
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
                                   "(CFG_source_network_information); 0 = dcp_port. A relay "
                                   "in between: the slave's port behind it"),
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


def hil_interface(desc: SlaveDescription, name: str, where: str) -> tuple[HilInterface,
                                                                          list[SlaveVariable]]:
    """The FMU's interface and the slave variables in the order the C tables list them."""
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
        enumerations={"dcp_mode": (MODE_TYPE, MODE_ITEMS)})
    order = {"input": 0, "output": 1, "parameter": 2}
    return iface, sorted(svars, key=lambda s: order[s.causality])
