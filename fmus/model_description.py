"""Describe an FMU's interface in Python and write its FMI 2.0 ``modelDescription.xml``.

Every FMU of the project (CasADi blocks, the MuJoCo plant, flow, gauge, HIL slave) is described
by a :class:`ModelInterface`: a list of :class:`ScalarVariable` whose value references are their
positions in that list within each type, plus the direct-feedthrough dependencies of each output.
Vectors are scalar variables named ``name[1]`` .. ``name[n]`` (Modelica style): use
:func:`vector` to make them.
"""

from __future__ import annotations

import math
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
TYPES = ("Real", "Integer", "Boolean", "String")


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
    value_reference: int = -1  # assigned by ModelInterface

    def __post_init__(self):
        if self.causality not in CAUSALITIES:
            raise ValueError(f"{self.name}: causality {self.causality!r} not in {CAUSALITIES}")
        if self.type not in TYPES:
            raise ValueError(f"{self.name}: type {self.type!r} not in {TYPES}")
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
        counters = {t: 0 for t in TYPES}
        names = set()
        for v in self.variables:
            if v.name in names:
                raise ValueError(f"{self.model_name}: variable {v.name!r} declared twice")
            names.add(v.name)
            v.value_reference = counters[v.type]
            counters[v.type] += 1
        by_name = self.by_name()
        for out, deps in self.dependencies.items():
            if by_name.get(out) is None or by_name[out].causality != "output":
                raise ValueError(f"{self.model_name}: dependency of {out!r}, which is not an output")
            for d in deps:
                if by_name.get(d) is None or by_name[d].causality != "input":
                    raise ValueError(f"{self.model_name}: {out!r} depends on {d!r}, not an input")

    def by_name(self) -> dict[str, ScalarVariable]:
        return {v.name: v for v in self.variables}

    def of(self, causality: str, type_: str | None = None) -> list[ScalarVariable]:
        return [v for v in self.variables
                if v.causality == causality and (type_ is None or v.type == type_)]

    def fingerprint(self) -> str:
        """A stable text of the interface, used for the GUID and the build cache."""
        rows = [f"{v.name}|{v.causality}|{v.type}|{v.start!r}|{v.unit}|{v.variability}|{v.initial}"
                f"|{v.description}" for v in self.variables]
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
    if type_ == "Integer":
        return str(int(value))
    if type_ == "String":
        return str(value)
    value = float(value)
    if not math.isfinite(value):
        raise ValueError(f"non-finite value {value} in a model description")
    return repr(value)
