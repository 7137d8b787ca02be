"""Describe an FMU's interface in Python and write its FMI 2.0 ``modelDescription.xml``.

Every FMU of the project (CasADi blocks, the MuJoCo plant, flow, gauge, HIL slave) is described
by a :class:`ModelInterface`: a list of :class:`ScalarVariable` whose value references are their
positions in that list within each type, plus the direct-feedthrough dependencies of each output.
Vectors are scalar variables named ``name[1]`` .. ``name[n]`` (Modelica style): use
:func:`vector` to make them. A variable that selects one of a few named choices (a control law,
an inspection kind) is an FMI ``Enumeration`` of an :class:`EnumerationType`, written to
``TypeDefinitions``; in C it is an ``fmi2Integer`` and shares the Integer value references.
"""

from __future__ import annotations

import math
import re
import uuid
from dataclasses import dataclass, field
from xml.sax.saxutils import quoteattr

#: SI base-unit exponents (kg, m, s, A, K, mol, cd, rad) of the units the project uses.
UNITS: dict[str, dict[str, int]] = {
    "1": {},
    "s": {"s": 1},
    "Hz": {"s": -1},
    "m": {"m": 1},
    "m2": {"m": 2},
    "m3": {"m": 3},
    "mm": {"m": 1},  # factor 1e-3, see UNIT_FACTORS
    "kg": {"kg": 1},
    "kg.m2": {"kg": 1, "m": 2},
    "kg/m3": {"kg": 1, "m": -3},
    "rad": {"rad": 1},
    "rad/s": {"rad": 1, "s": -1},
    "rad/s2": {"rad": 1, "s": -2},
    "m/s": {"m": 1, "s": -1},
    "m/s2": {"m": 1, "s": -2},
    "N": {"kg": 1, "m": 1, "s": -2},
    "N/s": {"kg": 1, "m": 1, "s": -3},
    "N.m": {"kg": 1, "m": 2, "s": -2},
    "N/m": {"kg": 1, "s": -2},
    "N.s/m": {"kg": 1, "s": -1},
    "N/(m.s)": {"kg": 1, "s": -3},
    "N.m.s/rad": {"kg": 1, "m": 2, "s": -1, "rad": -1},
    "N.m/rad": {"kg": 1, "m": 2, "s": -2, "rad": -1},
    "N.s": {"kg": 1, "m": 1, "s": -1},
    "kg/s": {"kg": 1, "s": -1},
    "s/m": {"s": 1, "m": -1},
    "1/s": {"s": -1},
    "1/s2": {"s": -2},
    "N.m/s": {"kg": 1, "m": 2, "s": -3},
    "N.m.s": {"kg": 1, "m": 2, "s": -1},
    "K": {"K": 1},
}
UNIT_FACTORS = {"mm": 1e-3}

CAUSALITIES = ("parameter", "calculatedParameter", "input", "output", "local", "independent")
TYPES = ("Real", "Integer", "Enumeration", "Boolean", "String")
#: the FMI 2.0 C type (and value-reference space) of each variable type
C_TYPE = {"Real": "Real", "Integer": "Integer", "Enumeration": "Integer", "Boolean": "Boolean",
          "String": "String"}
_NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")


@dataclass(frozen=True)
class EnumItem:
    name: str
    value: int
    description: str = ""


@dataclass(frozen=True)
class EnumerationType:
    """An FMI 2.0 ``SimpleType`` with ``Enumeration`` items: named integer choices."""

    name: str
    items: tuple[EnumItem, ...]
    description: str = ""

    def __post_init__(self):
        names = [i.name for i in self.items]
        values = [i.value for i in self.items]
        if not self.items:
            raise ValueError(f"enumeration {self.name}: needs at least one item")
        for n in names:
            if not _NAME.match(n):
                raise ValueError(f"enumeration {self.name}: item name {n!r} is not an identifier")
        if len(set(names)) != len(names) or len(set(values)) != len(values):
            raise ValueError(f"enumeration {self.name}: item names and values must be unique")
        if values != list(range(values[0], values[0] + len(values))):
            # C range checks (min..max) are exact only for consecutive values
            raise ValueError(f"enumeration {self.name}: item values must be consecutive, "
                             f"got {values}")

    @classmethod
    def of(cls, name: str, items: list[tuple[str, str]], first: int = 0,
           description: str = "") -> "EnumerationType":
        """Items numbered from ``first`` in the order given: [(name, description), ...]."""
        return cls(name, tuple(EnumItem(n, first + k, d) for k, (n, d) in enumerate(items)),
                   description)

    @property
    def min(self) -> int:
        return self.items[0].value

    @property
    def max(self) -> int:
        return self.items[-1].value

    def value_of(self, name: str) -> int:
        for i in self.items:
            if i.name == name:
                return i.value
        raise KeyError(name)


@dataclass
class ScalarVariable:
    """One FMI 2.0 scalar variable. ``start`` is required for parameters and inputs."""

    name: str
    causality: str
    type: str = "Real"
    start: float | int | bool | str | None = None
    unit: str | None = None
    description: str = ""
    variability: str | None = None
    initial: str | None = None
    min: float | None = None
    max: float | None = None
    declared_type: EnumerationType | None = None  # required for (only for) an Enumeration
    value_reference: int = -1  # assigned by ModelInterface

    def __post_init__(self):
        if self.causality not in CAUSALITIES:
            raise ValueError(f"{self.name}: causality {self.causality!r} not in {CAUSALITIES}")
        if self.type not in TYPES:
            raise ValueError(f"{self.name}: type {self.type!r} not in {TYPES}")
        if (self.type == "Enumeration") != (self.declared_type is not None):
            raise ValueError(f"{self.name}: an Enumeration needs a declared_type, and only it")
        if self.declared_type is not None:
            if isinstance(self.start, str):  # an item name
                self.start = self.declared_type.value_of(self.start)
            if self.start is not None and not (self.declared_type.min <= self.start
                                               <= self.declared_type.max):
                raise ValueError(f"{self.name}: start {self.start} is not an item of "
                                 f"{self.declared_type.name}")
        if self.unit is not None and self.unit not in UNITS:
            raise ValueError(f"{self.name}: unit {self.unit!r} is not one of {sorted(UNITS)}")
        if self.variability is None:
            if self.causality == "parameter":
                self.variability = "fixed"
            elif self.type == "Real":
                self.variability = "continuous"
            else:
                self.variability = "discrete"
        if self.initial is None:
            self.initial = {"parameter": "exact", "input": None, "output": "calculated",
                            "local": "exact" if self.start is not None else "calculated",
                            "calculatedParameter": "calculated", "independent": None}[self.causality]
        if self.initial == "calculated":
            self.start = None
        elif self.start is None and self.causality in ("parameter", "input"):
            raise ValueError(f"{self.name}: a {self.causality} needs a start value")


def vector(name: str, size: int, causality: str, start=0.0, **kwargs) -> list[ScalarVariable]:
    """Scalar variables ``name[1]`` .. ``name[size]``; ``start`` is a scalar or a sequence."""
    starts = list(start) if isinstance(start, (list, tuple)) else [start] * size
    if len(starts) != size:
        raise ValueError(f"{name}: {len(starts)} start values for {size} elements")
    desc = kwargs.pop("description", "")
    return [ScalarVariable(f"{name}[{i + 1}]", causality, start=starts[i],
                           description=f"{desc} (element {i + 1})" if desc else "", **kwargs)
            for i in range(size)]


@dataclass
class ModelInterface:
    """An FMU's variables and output dependencies.

    ``dependencies`` maps an output name to the input names it depends on *directly* (in the
    same communication step). An output missing from the map depends on no input (its value is a
    function of the FMU's state only), which is what breaks feedback loops for the master.
    """

    model_name: str
    description: str
    variables: list[ScalarVariable]
    dependencies: dict[str, list[str]] = field(default_factory=dict)
    model_identifier: str | None = None
    guid: str | None = None
    can_get_and_set_state: bool = True
    can_handle_variable_step: bool = True
    needs_execution_tool: bool = False
    default_step: float | None = None
    default_stop: float | None = None
    generation_tool: str = "underwater-cosim"

    def __post_init__(self):
        self.model_identifier = self.model_identifier or self.model_name
        counters = {t: 0 for t in C_TYPE.values()}
        names = set()
        for v in self.variables:
            if v.name in names:
                raise ValueError(f"{self.model_name}: variable {v.name!r} declared twice")
            names.add(v.name)
            v.value_reference = counters[C_TYPE[v.type]]
            counters[C_TYPE[v.type]] += 1
        types: dict[str, EnumerationType] = {}
        for t in self.type_definitions():
            if types.setdefault(t.name, t) != t:
                raise ValueError(f"{self.model_name}: two different types named {t.name!r}")
        by_name = self.by_name()
        for out, deps in self.dependencies.items():
            if by_name.get(out) is None or by_name[out].causality != "output":
                raise ValueError(f"{self.model_name}: dependency of {out!r}, which is not an output")
            for d in deps:
                if by_name.get(d) is None or by_name[d].causality != "input":
                    raise ValueError(f"{self.model_name}: {out!r} depends on {d!r}, not an input")

    def type_definitions(self) -> list[EnumerationType]:
        """The declared types of the variables, each once, in order of first use."""
        return list(dict.fromkeys(v.declared_type for v in self.variables if v.declared_type))

    def by_name(self) -> dict[str, ScalarVariable]:
        return {v.name: v for v in self.variables}

    def of(self, causality: str, type_: str | None = None) -> list[ScalarVariable]:
        return [v for v in self.variables
                if v.causality == causality and (type_ is None or v.type == type_)]

    def fingerprint(self) -> str:
        """A stable text of the interface, used for the GUID and the build cache."""
        rows = [f"{v.name}|{v.causality}|{v.type}|{v.start!r}|{v.unit}|{v.variability}|{v.initial}"
                f"|{v.description}" + (f"|{v.declared_type!r}" if v.declared_type else "")
                for v in self.variables]
        rows += [f"{k}<-{','.join(v)}" for k, v in sorted(self.dependencies.items())]
        return "\n".join([self.model_name, self.description] + rows)

    def to_xml(self) -> str:
        guid = self.guid or "{" + str(uuid.uuid5(uuid.NAMESPACE_URL, self.fingerprint())) + "}"
        index = {v.name: i + 1 for i, v in enumerate(self.variables)}  # 1-based, as FMI requires
        units = sorted({v.unit for v in self.variables if v.unit})
        out = ['<?xml version="1.0" encoding="UTF-8"?>',
               '<fmiModelDescription fmiVersion="2.0"'
               f' modelName={quoteattr(self.model_name)} guid={quoteattr(guid)}'
               f' description={quoteattr(self.description)}'
               f' generationTool={quoteattr(self.generation_tool)}'
               ' variableNamingConvention="structured" numberOfEventIndicators="0">',
               f'  <CoSimulation modelIdentifier={quoteattr(self.model_identifier)}'
               f' needsExecutionTool="{_xb(self.needs_execution_tool)}"'
               f' canHandleVariableCommunicationStepSize="{_xb(self.can_handle_variable_step)}"'
               ' canInterpolateInputs="false" maxOutputDerivativeOrder="0"'
               ' canRunAsynchronuously="false" canBeInstantiatedOnlyOncePerProcess="false"'
               ' canNotUseMemoryManagementFunctions="true"'
               f' canGetAndSetFMUstate="{_xb(self.can_get_and_set_state)}"'
               ' canSerializeFMUstate="false" providesDirectionalDerivative="false"/>']
        if units:
            out.append("  <UnitDefinitions>")
            for u in units:
                exps = "".join(f' {k}="{e}"' for k, e in UNITS[u].items())
                factor = f' factor="{UNIT_FACTORS[u]!r}"' if u in UNIT_FACTORS else ""
                out.append(f'    <Unit name={quoteattr(u)}><BaseUnit{exps}{factor}/></Unit>')
            out.append("  </UnitDefinitions>")
        types = self.type_definitions()
        if types:
            out.append("  <TypeDefinitions>")
            for t in types:
                desc = f" description={quoteattr(t.description)}" if t.description else ""
                out.append(f"    <SimpleType name={quoteattr(t.name)}{desc}>")
                out.append("      <Enumeration>")
                for item in t.items:
                    idesc = (f" description={quoteattr(item.description)}"
                             if item.description else "")
                    out.append(f"        <Item name={quoteattr(item.name)} value=\"{item.value}\""
                               f"{idesc}/>")
                out.append("      </Enumeration>")
                out.append("    </SimpleType>")
            out.append("  </TypeDefinitions>")
        if self.default_step or self.default_stop:
            attrs = ""
            if self.default_stop:
                attrs += f' stopTime="{self.default_stop!r}"'
            if self.default_step:
                attrs += f' stepSize="{self.default_step!r}"'
            out.append(f"  <DefaultExperiment startTime=\"0.0\"{attrs}/>")
        out.append("  <ModelVariables>")
        for i, v in enumerate(self.variables):
            attrs = (f' name={quoteattr(v.name)} valueReference="{v.value_reference}"'
                     f' causality="{v.causality}" variability="{v.variability}"')
            if v.initial:
                attrs += f' initial="{v.initial}"'
            if v.description:
                attrs += f" description={quoteattr(v.description)}"
            type_attrs = ""
            if v.declared_type is not None:
                type_attrs += f" declaredType={quoteattr(v.declared_type.name)}"
            if v.unit and v.type == "Real":
                type_attrs += f" unit={quoteattr(v.unit)}"
            if v.min is not None:
                type_attrs += f' min="{_xv(v.min, v.type)}"'
            if v.max is not None:
                type_attrs += f' max="{_xv(v.max, v.type)}"'
            if v.start is not None:
                type_attrs += f" start={quoteattr(_xv(v.start, v.type))}"
            out.append(f"    <!-- {i + 1} --><ScalarVariable{attrs}><{v.type}{type_attrs}/>"
                       "</ScalarVariable>")
        out.append("  </ModelVariables>")
        out.append("  <ModelStructure>")
        outputs = [v for v in self.variables if v.causality == "output"]
        if outputs:
            out.append("    <Outputs>")
            out += [self._unknown(v, index) for v in outputs]
            out.append("    </Outputs>")
            calculated = [v for v in self.variables
                          if v.causality == "output" and v.initial in ("approx", "calculated")]
            if calculated:
                out.append("    <InitialUnknowns>")
                out += [self._unknown(v, index) for v in calculated]
                out.append("    </InitialUnknowns>")
        out.append("  </ModelStructure>")
        out.append("</fmiModelDescription>")
        return "\n".join(out) + "\n"

    def _unknown(self, v: ScalarVariable, index: dict[str, int]) -> str:
        deps = sorted(index[d] for d in self.dependencies.get(v.name, []))
        kinds = " ".join("dependent" for _ in deps)  # FMI's kind for a CS input dependency
        return (f'      <Unknown index="{index[v.name]}" dependencies="{" ".join(map(str, deps))}"'
                f' dependenciesKind="{kinds}"/>')


def _xb(flag: bool) -> str:
    return "true" if flag else "false"


def _xv(value, type_: str) -> str:
    if type_ == "Boolean":
        return "true" if value else "false"
    if type_ in ("Integer", "Enumeration"):
        return str(int(value))
    if type_ == "String":
        return str(value)
    value = float(value)
    if not math.isfinite(value):
        raise ValueError(f"non-finite value {value} in a model description")
    return repr(value)
