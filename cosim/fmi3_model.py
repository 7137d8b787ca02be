"""What the master needs of an FMI 3.0 Co-Simulation model description, in the shape of the
FMI 2.0 one (cosim/fmu_instance.py: ModelInfo), read with fmpy.

An FMI 3 variable becomes one VariableInfo per scalar: an array ``q`` of n elements (its
``<Dimension>`` a fixed size or a structural parameter's start value) is ``q[1]`` .. ``q[n]``
(``q[i,j]`` for more dimensions, row-major), as FMI 2.0 FMUs spell vectors, so the scenario,
its connections and the recording treat both alike. Each scalar gets an *adapter value
reference* (its index in ``table``), which the stepping loops pass to the adapter
(cosim/fmi3_adapter.c); the table maps it to the FMI 3 value reference, type and element.

``VariableInfo.type`` is the kind of value the loops carry (Real, Integer, Boolean; String and
Binary go through Python only), ``VariableInfo.fmi_type`` the FMI 3 type (Float32, UInt16, ...).
"""

from __future__ import annotations

import itertools
from pathlib import Path

import fmpy

from .errors import FmuLoadError
from .fmu_instance import ModelInfo, VariableInfo, check_binary

#: the adapter's type codes (cosim/fmi3_adapter.c: T_*); an Enumeration is an Int64 in the API
TYPE_CODES = {"Float32": 0, "Float64": 1, "Int8": 2, "UInt8": 3, "Int16": 4, "UInt16": 5,
              "Int32": 6, "UInt32": 7, "Int64": 8, "UInt64": 9, "Boolean": 10,
              "Enumeration": 8}
#: the kind of value each FMI 3 type travels as in the stepping loops (exactly: int32 holds
#: the narrow integers, a double the others up to 2^53, which the adapter checks)
KIND = {"Float32": "Real", "Float64": "Real", "Int8": "Integer", "UInt8": "Integer",
        "Int16": "Integer", "UInt16": "Integer", "Int32": "Integer", "UInt32": "Real",
        "Int64": "Real", "UInt64": "Real", "Boolean": "Boolean", "Enumeration": "Integer",
        "String": "String", "Binary": "Binary"}
#: causalities as the scenario checks know them (a structural parameter sizes arrays: it is
#: read from the description, not set by a scenario)
_CAUSALITY = {"calculatedParameter": "calculatedParameter"}


def parse_start(text, fmi_type: str):
    """One start value from its XML text, as a Python value of the type."""
    if text is None:
        return None
    if fmi_type in ("Float32", "Float64"):
        return float(text)
    if fmi_type == "Boolean":
        return text in ("true", "1")
    if fmi_type == "String":
        return text
    if fmi_type == "Binary":
        return bytes.fromhex(text)
    return int(text)


class Fmi3ModelInfo(ModelInfo):
    """ModelInfo of an FMI 3.0 Co-Simulation FMU (made by ``ModelInfo(path)`` for one)."""

    fmi_major = 3

    def __init__(self, path: Path):
        self.path = Path(path)
        try:
            md = fmpy.read_model_description(str(self.path), validate=False)
        except Exception as e:  # fmpy raises plain Exceptions on bad XML
            raise FmuLoadError(f"{self.path}: cannot read modelDescription.xml: "
                               f"{str(e).splitlines()[0]}") from None
        if md.coSimulation is None:
            what = "Scheduled Execution" if md.scheduledExecution is not None else \
                "Model Exchange"
            raise FmuLoadError(f"{self.path}: FMI 3.0 {what} only: this workbench runs FMI 3.0 "
                               "Co-Simulation FMUs (scheduled execution is not supported)")
        clocks = [v.name for v in md.modelVariables if v.type == "Clock"]
        if clocks:
            raise FmuLoadError(f"{self.path}: FMI 3.0 clocks are not supported (clock "
                               f"{clocks[0]!r}); export the model without clocked partitions")
        self.md = md
        self.model_identifier = md.coSimulation.modelIdentifier
        check_binary(self.path, self.model_identifier, fmpy.platform_tuple)
        self.event_mode = bool(md.coSimulation.hasEventMode)
        self.early_return = bool(md.coSimulation.mightReturnEarlyFromDoStep)
        self.variables: dict[str, VariableInfo] = {}
        #: adapter value reference -> (FMI 3 vr, type, element, size, FMI 3 variable)
        self.table: list[tuple[int, str, int, int, object]] = []
        self.arrays: dict[str, list[str]] = {}  # FMI 3 array name -> its element names
        self.strings: dict[str, tuple[int, str]] = {}  # String/Binary name -> (vr, type)
        by_vr = {v.valueReference: v for v in md.modelVariables}
        elements: dict[str, list[str]] = {}  # every FMI 3 variable -> its scalar names
        for v in md.modelVariables:
            if v.causality == "independent":
                continue
            shape = self._shape(v, by_vr)
            names = self._scalar_names(v.name, shape)
            elements[v.name] = names
            if shape:
                self.arrays[v.name] = names
            starts = self._starts(v, len(names))
            enum = v.type == "Enumeration" and v.declaredType is not None
            for i, (n, start) in enumerate(zip(names, starts)):
                vi = VariableInfo(
                    n, len(self.table), KIND.get(v.type, v.type),
                    _CAUSALITY.get(v.causality, v.causality), v.variability, v.initial, start,
                    v.unit or (v.declaredType.unit if v.declaredType is not None and
                               hasattr(v.declaredType, "unit") else None),
                    v.description or "", v.declaredType.name if enum else None,
                    {it.name: int(it.value) for it in v.declaredType.items} if enum else {},
                    fmi_type=v.type)
                self.variables[n] = vi
                self.table.append((v.valueReference, v.type, i, len(names), v))
            if v.type in ("String", "Binary"):
                self.strings[v.name] = (v.valueReference, v.type)
        inputs = [n for n, vi in self.variables.items() if vi.causality == "input"]
        listed = {u.variable.name: u for u in md.outputs}
        self.dependencies: dict[str, list[str]] = {}
        for v in md.modelVariables:
            if v.causality != "output":
                continue
            u = listed.get(v.name)
            if u is None or u.dependencies is None:
                deps = list(inputs)  # undeclared: assume all
            else:  # an array's element depends on every element of what it depends on
                deps = [e for d in u.dependencies if d.causality == "input"
                        for e in elements.get(d.name, [])]
            for n in elements[v.name]:
                self.dependencies[n] = deps
        cs = md.coSimulation
        self.can_get_set_state = bool(getattr(cs, "canGetAndSetFMUState", None) or
                                      getattr(cs, "canGetAndSetFMUstate", False))
        self._vectors = None

    @staticmethod
    def _shape(v, by_vr) -> tuple[int, ...]:
        shape = []
        for d in v.dimensions or ():
            if d.start is not None:
                shape.append(int(d.start))
            else:
                sp = by_vr.get(d.valueReference)
                if sp is None or sp.start is None:
                    raise FmuLoadError(f"variable {v.name!r}: its Dimension names value "
                                       f"reference {d.valueReference}, which has no start value")
                shape.append(int(sp.start))
        return tuple(shape)

    @staticmethod
    def _scalar_names(name: str, shape: tuple[int, ...]) -> list[str]:
        if not shape:
            return [name]
        return [f"{name}[{','.join(str(i + 1) for i in idx)}]"
                for idx in itertools.product(*(range(n) for n in shape))]

    @staticmethod
    def _starts(v, n: int) -> list:
        if v.start is None:
            return [None] * n
        if v.type in ("String", "Binary"):
            return [parse_start(v.start, v.type)] * n
        parts = str(v.start).split()
        if len(parts) == 1:
            parts = parts * n
        if len(parts) != n:
            raise FmuLoadError(f"variable {v.name!r}: {len(parts)} start values for {n} "
                               "elements")
        return [parse_start(p, v.type) for p in parts]

    def vectors(self) -> dict[str, list[str]]:
        """Every array by its FMI 3 name (any number of dimensions), beside the names ending
        in [i] that the FMI 2.0 reading finds."""
        if self._vectors is None:
            found = super().vectors()
            found.update(self.arrays)
            self._vectors = found
        return self._vectors
