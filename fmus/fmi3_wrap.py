"""One of the project's FMI 2.0 FMUs also as an FMI 3.0 Co-Simulation FMU, from the same C.

:func:`fmi3_sources` takes the FMI 2.0 build recipe of an FMU (its ``FmuSources``) and returns
the FMI 3.0 one: the same C files plus ``fmus/c/fmi3_from_fmi2.c``, whose fmi3* functions call
their fmi2* ones in the same binary (fmpy's fmi2Functions.h has no function prefix, so the
binary exports both sets; an FMI 3.0 importer uses the fmi3* names), and the
modelDescription.xml translated by :func:`fmi3_description`. The model code is the same, so the
two builds of a block give the same results bit for bit.

Translation of the description: Real -> Float64, Integer -> Int32, Enumeration ->
Enumeration (its type an EnumerationType), Boolean, String; value references by type into the
ranges fmi3_from_fmi2.c routes (:data:`VR_BASE`); the independent variable ``time`` added;
``ModelStructure`` outputs and initial unknowns with value references; units and the default
experiment copied. An Integer or Boolean output is ``discrete`` (FMI 3.0 allows
``continuous`` for floats only).
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path
from xml.etree import ElementTree as ET

from .packing import FmuSources, pack_fmu
from .paths import C_DIR

#: first FMI 3 value reference of each FMI 2.0 type (fmus/c/fmi3_from_fmi2.c: VR_*)
VR_BASE = {"Real": 0, "Integer": 1 << 20, "Enumeration": 1 << 20, "Boolean": 2 << 20,
           "String": 3 << 20}
VR_TIME = 0x7FFFFFFF  # the independent variable
_FMI3_TYPE = {"Real": "Float64", "Integer": "Int32", "Enumeration": "Enumeration",
              "Boolean": "Boolean", "String": "String"}
_ATTRS = ("unit", "displayUnit", "min", "max", "nominal", "quantity")


def _variables(md) -> list[tuple[ET.Element, ET.Element, int]]:
    """(ScalarVariable, its type element, FMI 3 value reference), in order."""
    out = []
    for sv in md.find("ModelVariables"):
        typ = next(iter(sv))
        out.append((sv, typ, VR_BASE[typ.tag] + int(sv.get("valueReference"))))
    return out


def fmi3_description(fmi2_xml: str) -> str:
    """An FMI 2.0 Co-Simulation modelDescription.xml as the FMI 3.0 one of the same model."""
    md = ET.fromstring(fmi2_xml)
    cs = md.find("CoSimulation")
    root = ET.Element("fmiModelDescription", {
        "fmiVersion": "3.0", "modelName": md.get("modelName"),
        "instantiationToken": md.get("guid"), "variableNamingConvention": "structured",
        **{k: md.get(k) for k in ("description", "generationTool", "author", "version")
           if md.get(k)}})
    ET.SubElement(root, "CoSimulation", {
        "modelIdentifier": cs.get("modelIdentifier"),
        "canHandleVariableCommunicationStepSize":
            cs.get("canHandleVariableCommunicationStepSize", "false")})
    units = md.find("UnitDefinitions")
    if units is not None:
        root.append(units)
    types = md.find("TypeDefinitions")
    if types is not None:
        defs = ET.SubElement(root, "TypeDefinitions")
        for st in types:
            kind = next(iter(st))
            if kind.tag == "Enumeration":
                e = ET.SubElement(defs, "EnumerationType", {"name": st.get("name")})
                for item in kind:
                    ET.SubElement(e, "Item", {k: v for k, v in item.attrib.items()
                                              if k in ("name", "value", "description")})
            elif kind.tag == "Real":
                ET.SubElement(defs, "Float64Type", {"name": st.get("name"), **{
                    k: v for k, v in kind.attrib.items() if k in _ATTRS}})
            elif kind.tag == "Integer":
                ET.SubElement(defs, "Int32Type", {"name": st.get("name"), **{
                    k: v for k, v in kind.attrib.items() if k in ("min", "max", "quantity")}})
    exp = md.find("DefaultExperiment")
    if exp is not None:
        root.append(exp)
    mv = ET.SubElement(root, "ModelVariables")
    ET.SubElement(mv, "Float64", {"name": "time", "valueReference": str(VR_TIME),
                                  "causality": "independent", "variability": "continuous"})
    variables = _variables(md)
    for sv, typ, vr in variables:
        attrs = {"name": sv.get("name"), "valueReference": str(vr)}
        for k in ("description", "causality", "variability", "initial"):
            if sv.get(k):
                attrs[k] = sv.get(k)
        if typ.tag in ("Integer", "Boolean", "Enumeration", "String") and \
                attrs.get("variability") == "continuous":
            attrs["variability"] = "discrete"
        if typ.get("declaredType"):
            attrs["declaredType"] = typ.get("declaredType")
        attrs.update({k: v for k, v in typ.attrib.items()
                      if k in _ATTRS and typ.tag in ("Real", "Integer")})
        el = ET.SubElement(mv, _FMI3_TYPE[typ.tag], attrs)
        if typ.get("start") is not None:
            if typ.tag == "String":
                ET.SubElement(el, "Start", {"value": typ.get("start")})
            else:
                el.set("start", typ.get("start"))
    structure = ET.SubElement(root, "ModelStructure")
    by_index = {i + 1: vr for i, (_, _, vr) in enumerate(variables)}
    ms = md.find("ModelStructure")
    for fmi2_tag, fmi3_tag in (("Outputs", "Output"), ("InitialUnknowns", "InitialUnknown")):
        group = ms.find(fmi2_tag) if ms is not None else None
        for u in group if group is not None else []:
            attrs = {"valueReference": str(by_index[int(u.get("index"))])}
            if u.get("dependencies") is not None:
                attrs["dependencies"] = " ".join(str(by_index[int(i)])
                                                 for i in u.get("dependencies").split())
            ET.SubElement(structure, fmi3_tag, attrs)
    ET.indent(root)
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, "unicode") + "\n"


class _Fmi3Interface:
    def __init__(self, fmi2_interface):
        self.model_identifier = fmi2_interface.model_identifier
        self.xml = fmi3_description(fmi2_interface.to_xml())

    def to_xml(self) -> str:
        return self.xml

    def fingerprint(self) -> str:
        return self.xml


def fmi3_sources(sources: FmuSources) -> FmuSources:
    """The FMI 3.0 build recipe of the FMU whose FMI 2.0 recipe is ``sources``."""
    return replace(sources, interface=_Fmi3Interface(sources.interface),
                   c_files=[*sources.c_files, C_DIR / "fmi3_from_fmi2.c"],
                   # the fmi3* functions call this binary's own fmi2* ones, whatever else
                   # the process has loaded (and without going through the PLT)
                   link_flags=[*sources.link_flags, "-Wl,-Bsymbolic"],
                   binaries="x86_64-linux")


def pack_fmi3(sources: FmuSources, fmu_path: Path) -> Path:
    """Compile and pack the FMI 3.0 build of the FMU whose FMI 2.0 recipe is ``sources``."""
    return pack_fmu(fmi3_sources(sources), fmu_path)
