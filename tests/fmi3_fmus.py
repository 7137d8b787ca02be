"""The tests' own FMI 3.0 Co-Simulation FMUs: one declaration per model here, its behaviour in
tests/fmi3/NAME.c over the generic functions of tests/fmi3/fmi3_test_fmu.h.

From a declaration this writes the FMU's modelDescription.xml and the C header vars.h (the
struct of variables, their table, their start values), so that the two cannot disagree, and
compiles and packs the FMU with the project's packing (binaries/x86_64-linux, FMI 3's
platform folder). Each model has an independent reference in tests/test_fmi3.py: an analytic
solution, or the same model as an FMI 2.0 FMU.
"""

from __future__ import annotations

import hashlib
import uuid
from dataclasses import dataclass, field
from pathlib import Path
from xml.sax.saxutils import quoteattr

from fmus.packing import FmuSources, pack_fmu

HERE = Path(__file__).resolve().parent / "fmi3"
C_TYPES = {"Float32": "fmi3Float32", "Float64": "fmi3Float64", "Int8": "fmi3Int8",
           "UInt8": "fmi3UInt8", "Int16": "fmi3Int16", "UInt16": "fmi3UInt16",
           "Int32": "fmi3Int32", "UInt32": "fmi3UInt32", "Int64": "fmi3Int64",
           "UInt64": "fmi3UInt64", "Boolean": "fmi3Boolean", "String": "Str", "Binary": "Bin",
           "Enumeration": "fmi3Int64"}
T_CODES = {"Float32": "T_FLOAT32", "Float64": "T_FLOAT64", "Int8": "T_INT8", "UInt8": "T_UINT8",
           "Int16": "T_INT16", "UInt16": "T_UINT16", "Int32": "T_INT32", "UInt32": "T_UINT32",
           "Int64": "T_INT64", "UInt64": "T_UINT64", "Boolean": "T_BOOLEAN",
           "String": "T_STRING", "Binary": "T_BINARY", "Enumeration": "T_INT64"}
C_CAUSALITY = {"parameter": "C_PARAMETER", "structuralParameter": "C_STRUCTURAL",
               "input": "C_INPUT", "output": "C_OUTPUT", "local": "C_LOCAL",
               "calculatedParameter": "C_CALCULATED", "independent": "C_LOCAL"}
NUMERIC = ("Float32", "Float64", "Int8", "UInt8", "Int16", "UInt16", "Int32", "UInt32", "Int64",
           "UInt64")
#: every input of types3, set
TYPES3_INPUTS = {**{f"u_{t}": 0 for t in NUMERIC}, "u_Boolean": False, "mode": 1}


@dataclass
class Var:
    name: str
    type: str  # FMI 3 type element name
    causality: str
    start: object = None  # a number, a list for an array, bytes for a Binary
    dims: tuple = ()  # element counts, or names of structural parameters
    variability: str | None = None
    initial: str | None = None
    depends: tuple[str, ...] | None = None  # outputs: the inputs they depend on directly
    declared: str | None = None  # an Enumeration's type
    unit: str | None = None
    vr: int = 0


@dataclass
class Model:
    name: str
    variables: list[Var]
    event_mode: bool = False
    early_return: bool = False
    enumerations: dict[str, dict[str, int]] = field(default_factory=dict)
    step: float = 0.1
    stop: float = 1.0

    def __post_init__(self):
        # FMI 3 asks for exactly one independent variable
        self.variables.insert(0, Var("time", "Float64", "independent"))
        for i, v in enumerate(self.variables):
            v.vr = i

    def var(self, name: str) -> Var:
        return next(v for v in self.variables if v.name == name)

    def count(self, v: Var) -> int:
        n = 1
        for d in v.dims:
            n *= d if isinstance(d, int) else int(self.var(d).start)
        return n

    @property
    def token(self) -> str:
        return "{" + str(uuid.UUID(hashlib.md5(self.name.encode()).hexdigest())) + "}"


def _text(value, type_: str) -> str:
    if type_ == "Boolean":
        return "true" if value else "false"
    if type_ == "Float32":
        return repr(float(value))
    return str(value)


def _start_attr(m: Model, v: Var) -> str:
    if v.start is None or v.type in ("String", "Binary"):
        return ""
    values = v.start if isinstance(v.start, (list, tuple)) else [v.start]
    return f" start={quoteattr(' '.join(_text(x, v.type) for x in values))}"


def _variability(v: Var) -> str:
    if v.variability:
        return v.variability
    if v.causality in ("parameter", "structuralParameter"):
        return "fixed"
    return "continuous" if v.type in ("Float32", "Float64") else "discrete"


def model_description(m: Model) -> str:
    cs = (f'  <CoSimulation modelIdentifier="{m.name}" '
          'canHandleVariableCommunicationStepSize="true"'
          + (' hasEventMode="true"' if m.event_mode else "")
          + (' mightReturnEarlyFromDoStep="true" canReturnEarlyAfterIntermediateUpdate="false"'
             if m.early_return else "") + "/>")
    lines = ['<?xml version="1.0" encoding="UTF-8"?>',
             f'<fmiModelDescription fmiVersion="3.0" modelName="{m.name}" '
             f'instantiationToken="{m.token}" description="a test FMU of the co-simulation '
             'workbench" variableNamingConvention="structured">', cs]
    if m.enumerations:
        lines.append("  <TypeDefinitions>")
        for name, items in m.enumerations.items():
            lines.append(f'    <EnumerationType name="{name}">')
            lines += [f'      <Item name="{n}" value="{val}"/>' for n, val in items.items()]
            lines.append("    </EnumerationType>")
        lines.append("  </TypeDefinitions>")
    lines.append(f'  <DefaultExperiment startTime="0" stopTime="{m.stop}" stepSize="{m.step}"/>')
    lines.append("  <ModelVariables>")
    for v in m.variables:
        attrs = f'name="{v.name}" valueReference="{v.vr}" causality="{v.causality}"'
        attrs += f' variability="{_variability(v)}"'
        if v.declared:
            attrs += f' declaredType="{v.declared}"'
        if v.initial:
            attrs += f' initial="{v.initial}"'
        if v.unit:
            attrs += f' unit="{v.unit}"'
        attrs += _start_attr(m, v)
        children = []
        for d in v.dims:
            children.append(f'<Dimension start="{d}"/>' if isinstance(d, int) else
                            f'<Dimension valueReference="{m.var(d).vr}"/>')
        if v.type == "String" and v.start is not None:
            children.append(f"<Start value={quoteattr(str(v.start))}/>")
        if v.type == "Binary" and v.start is not None:
            children.append(f'<Start value="{bytes(v.start).hex()}"/>')
        if children:
            lines.append(f"    <{v.type} {attrs}>" + "".join(children) + f"</{v.type}>")
        else:
            lines.append(f"    <{v.type} {attrs}/>")
    lines.append("  </ModelVariables>")
    lines.append("  <ModelStructure>")
    for kind in ("Output", "InitialUnknown"):
        for v in m.variables:
            if v.causality != "output" or (kind == "InitialUnknown" and v.initial == "exact"):
                continue
            deps = "" if v.depends is None else \
                f' dependencies="{" ".join(str(m.var(d).vr) for d in v.depends)}"'
            lines.append(f'    <{kind} valueReference="{v.vr}"{deps}/>')
    lines.append("  </ModelStructure>")
    lines.append("</fmiModelDescription>")
    return "\n".join(lines) + "\n"


def _c_value(x, type_: str) -> str:
    if type_ == "Boolean":
        return "true" if x else "false"
    if type_ in ("Float32", "Float64"):
        return repr(float(x)) + ("f" if type_ == "Float32" else "")
    if type_ == "UInt64":
        return f"{int(x)}ULL"
    if type_ in ("Int64", "Enumeration"):
        return f"{int(x)}LL" if int(x) > -2**63 else "INT64_MIN"
    return str(int(x))


def vars_header(m: Model) -> str:
    lines = ["/* vars.h: generated by tests/fmi3_fmus.py from the model's declaration */",
             f'#define MODEL_TOKEN "{m.token}"', "typedef struct {"]
    for v in m.variables:
        n = m.count(v)
        lines.append(f"    {C_TYPES[v.type]} {v.name}" + (f"[{n}];" if v.dims else ";"))
    lines += ["} Vars;", "static const VarDesc VARS[] = {"]
    for v in m.variables:
        lines.append(f"    {{{v.vr}, {T_CODES[v.type]}, offsetof(Vars, {v.name}), {m.count(v)}, "
                     f'{C_CAUSALITY[v.causality]}, "{v.name}"}},')
    lines += ["};", "static void vars_start(Vars *v) {"]
    for v in m.variables:
        if v.start is None:
            continue
        if v.type == "String":
            lines.append(f'    snprintf(v->{v.name}.data, STRING_CAP, "%s", "{v.start}");')
        elif v.type == "Binary":
            data = bytes(v.start)
            lines.append(f"    v->{v.name}.size = {len(data)};")
            lines += [f"    v->{v.name}.data[{i}] = {b};" for i, b in enumerate(data)]
        elif v.dims:
            values = v.start if isinstance(v.start, (list, tuple)) else [v.start] * m.count(v)
            lines += [f"    v->{v.name}[{i}] = {_c_value(x, v.type)};"
                      for i, x in enumerate(values)]
        else:
            lines.append(f"    v->{v.name} = {_c_value(v.start, v.type)};")
    lines += ["}", "#define VR(name) vr_##name"]
    lines += [f"enum {{ vr_{v.name} = {v.vr} }};" for v in m.variables]
    return "\n".join(lines) + "\n"


class _Interface:
    """What pack_fmu needs of an interface."""

    def __init__(self, m: Model):
        self.model_identifier, self.xml = m.name, model_description(m)

    def to_xml(self) -> str:
        return self.xml


def build(m: Model, out_dir: Path) -> Path:
    """Compile and pack model ``m`` into ``out_dir/NAME.fmu``."""
    gen = Path(out_dir) / f"{m.name}-gen"
    gen.mkdir(parents=True, exist_ok=True)
    (gen / "vars.h").write_text(vars_header(m))
    sources = FmuSources(_Interface(m), [HERE / f"{m.name}.c"], include_dirs=[gen, HERE],
                         binaries="x86_64-linux")
    return pack_fmu(sources, Path(out_dir) / f"{m.name}.fmu")


# ----------------------------------------------------------------------------- the models

MODE = {"off": 1, "slow": 2, "fast": 3}  # as the FMI 2.0 test FMU "typed" has them
#: each numeric type's counter start: large values of the wide types, negative ones of the
#: signed types, so that an inexact conversion anywhere shows
COUNTER_START = {"Float32": 0.5, "Float64": -1.25, "Int8": -100, "UInt8": 200, "Int16": -30000,
                 "UInt16": 65000, "Int32": -2**31 + 1, "UInt32": 2**32 - 100,
                 "Int64": -2**53 + 1, "UInt64": 2**53 - 100}


def types3() -> Model:
    """Every FMI 3 type: per numeric type T an input u_T fed through to y_T (direct
    feedthrough) and an output c_T counting steps from COUNTER_START[T] (Boolean: toggling);
    an Enumeration in and out; a String and a Binary parameter whose length and byte sum are
    outputs."""
    vs = []
    for t in NUMERIC + ("Boolean",):
        vs.append(Var(f"u_{t}", t, "input", start=False if t == "Boolean" else 0))
        vs.append(Var(f"y_{t}", t, "output", depends=(f"u_{t}",)))
        vs.append(Var(f"c_{t}", t, "output", initial="exact", depends=(),
                      start=COUNTER_START.get(t, False)))
    vs += [Var("mode", "Enumeration", "input", declared="Mode", start=1),
           Var("mode_out", "Enumeration", "output", declared="Mode", depends=("mode",)),
           Var("label", "String", "parameter", start="fmi3"),
           Var("blob", "Binary", "parameter", start=b"\x01\x02\xff"),
           Var("label_len", "Int32", "output", depends=()),
           Var("blob_sum", "UInt32", "output", depends=())]
    return Model("types3", vs, enumerations={"Mode": MODE})


def array3() -> Model:
    """Arrays: n (a structural parameter) sizes u, y = gain * u (feedthrough) and the
    integral pos of u (pos += h u); k = (steps, -steps) is an Int32 array of fixed size 2;
    grid a 2 x 3 Int16 array holding 10 i + j (1-based row i, column j)."""
    return Model("array3", [
        Var("n", "UInt64", "structuralParameter", start=3),
        Var("u", "Float64", "input", start=0.0, dims=("n",)),
        Var("gain", "Float64", "parameter", start=[1.0, 2.0, -3.0], dims=("n",)),
        Var("y", "Float64", "output", dims=("n",), depends=("u",)),
        Var("pos", "Float64", "output", dims=("n",), depends=(), initial="exact",
            start=[0.0, 0.0, 0.0]),
        Var("k", "Int32", "output", dims=(2,), depends=()),
        Var("grid", "Int16", "output", dims=(2, 3), depends=()),  # 10 i + j, row-major
    ])


def events3() -> Model:
    """Events: x grows at ``rate``; when it reaches ``threshold`` inside a step the FMU returns
    early at that instant (when allowed) and asks for event mode, where x drops by threshold
    and ``count`` grows; ``last_event`` is the time of the last one. With ``stop_after``
    events it asks to terminate."""
    return Model("events3", [
        Var("rate", "Float64", "parameter", start=0.75),
        Var("threshold", "Float64", "parameter", start=1.0),
        Var("stop_after", "Int32", "parameter", start=0),
        Var("x", "Float64", "output", depends=(), initial="exact", start=0.0),
        Var("count", "Int32", "output", depends=()),
        Var("last_event", "Float64", "output", depends=()),
    ], event_mode=True, early_return=True)


def discard3() -> Model:
    """fmi3Discard: y = t until ``t_discard``, where fmi3DoStep returns fmi3Discard with
    terminateSimulation = ``terminate``."""
    return Model("discard3", [
        Var("t_discard", "Float64", "parameter", start=0.5),
        Var("terminate", "Boolean", "parameter", start=True),
        Var("y", "Float64", "output", depends=()),
    ])


def msd3() -> Model:
    """The mass-spring-damper of tests/fmi3/msd_core.h, as the FMI 2.0 test FMU msd2."""
    return Model("msd3", [
        Var("m", "Float64", "parameter", start=2.0),
        Var("c", "Float64", "parameter", start=0.5),
        Var("k", "Float64", "parameter", start=8.0),
        Var("F", "Float64", "input", start=0.0),
        Var("x", "Float64", "output", depends=(), initial="exact", start=0.1),
        Var("v", "Float64", "output", depends=(), initial="exact", start=0.0),
    ], step=0.01)


MODELS = {"types3": types3, "array3": array3, "events3": events3, "discard3": discard3,
          "msd3": msd3}


def build_all(out_dir: Path) -> dict[str, Path]:
    return {name: build(make(), out_dir) for name, make in MODELS.items()}
