"""A resolved scenario -> an SSP 1.0 package (``cosim export SCENARIO --ssp out.ssp``).

The package::

    SystemStructure.ssd       components (connectors with types and units), connections,
                              units, the default experiment, our annotation (.format)
    resources/<fmu>.fmu       each FMU file once, as built
    resources/<component>.ssv the values the scenario gives that component (parameters,
                              start values, unconnected inputs), one ssv:ParameterSet each

Everything is written from the resolved scenario, so it is scalar (vectors expanded, a
``parameters_file`` read, a variant and ``--set`` applied) and checked against the FMUs.
"""

from __future__ import annotations

import json
import os
import tempfile
import zipfile
from dataclasses import dataclass
from pathlib import Path

from lxml import etree

from ..model import ResolvedScenario
from .format import (ANNOTATION_TYPE, FMU_MIME, NS, NS_OSP, NS_OURS, OSP_ANNOTATION_TYPE,
                     SSD_NAME, SSP_TYPE_OF, tag, value_text)

INT32 = (-2**31, 2**31 - 1)  # SSP 1.0's Integer (xs:int)


def _fmu_sources(resolved: ResolvedScenario) -> dict[str, str]:
    """component -> its FMU's name in the package; one copy per distinct FMU file."""
    by_file: dict[Path, str] = {}
    taken: set[str] = set()
    out = {}
    for name, spec in resolved.scenario.components.items():
        f = Path(spec.fmu_path).resolve()
        if f not in by_file:
            stem, n = f.stem, 1
            while f"{stem}.fmu" in taken:
                n += 1
                stem = f"{f.stem}_{n}"
            taken.add(f"{stem}.fmu")
            by_file[f] = f"resources/{stem}.fmu"
        out[name] = by_file[f]
    return out


class _Types:
    """The units and enumeration types the written connectors and values use, with their
    definitions from the FMUs' model descriptions."""

    def __init__(self):
        self.units: dict[str, object] = {}  # name -> fmpy Unit
        self.enums: dict[str, object] = {}  # declared type name -> fmpy SimpleType

    def type_element(self, parent, prefix: str, md_var, models_md) -> etree._Element:
        """The ssc:/ssv: type element of one FMI variable (the caller sets ``value``)."""
        if md_var.type == "Enumeration":
            el = etree.SubElement(parent, tag(prefix, "Enumeration"))
            dt = md_var.declaredType
            if prefix == "ssc":
                el.set("name", dt.name)
            self.enums[dt.name] = dt
            return el
        el = etree.SubElement(parent, tag(prefix, md_var.type))
        unit = md_var.unit or (md_var.declaredType.unit if md_var.declaredType else None)
        if md_var.type == "Real" and unit:
            definition = next((u for u in models_md.unitDefinitions if u.name == unit), None)
            if definition is not None:  # a unit SSP can define; an undefined name is left out
                self.units.setdefault(unit, definition)
                el.set("unit", unit)
        return el

    def write(self, parent, prefix: str) -> None:
        """ssd:/ssv: Enumerations and Units, in the order the schemas ask."""
        if self.enums:
            enums = etree.SubElement(parent, tag(prefix, "Enumerations"))
            for name, dt in self.enums.items():
                e = etree.SubElement(enums, tag("ssc", "Enumeration"), name=name)
                for item in dt.items:
                    etree.SubElement(e, tag("ssc", "Item"), name=item.name, value=str(item.value))
        if self.units:
            units = etree.SubElement(parent, tag(prefix, "Units"))
            for name, u in self.units.items():
                e = etree.SubElement(units, tag("ssc", "Unit"), name=name)
                b = etree.SubElement(e, tag("ssc", "BaseUnit"))
                base = u.baseUnit
                if base is not None:
                    for k in ("kg", "m", "s", "A", "K", "mol", "cd", "rad"):
                        if getattr(base, k):
                            b.set(k, str(getattr(base, k)))
                    if base.factor != 1.0:
                        b.set("factor", repr(float(base.factor)))
                    if base.offset != 0.0:
                        b.set("offset", repr(float(base.offset)))


@dataclass
class _Port:
    """An FMI 3.0 scalar (an array's element) as the writer sees an FMI 2.0 variable."""

    name: str
    causality: str
    type: str  # its SSP 1.0 type
    declaredType: object
    unit: str | None


def _md_variables(model) -> dict:
    """Scalar name -> its variable (FMI 2.0) or _Port (FMI 3.0)."""
    if model.fmi_major == 2:
        return {v.name: v for v in model.md.modelVariables}
    out = {}
    for (_, _, _, _, v), (name, vi) in zip(model.table, model.variables.items()):
        out[name] = _Port(name, vi.causality, SSP_TYPE_OF.get(v.type, v.type), v.declaredType,
                          vi.unit)
    return out


def _parameter_set(name: str, values: dict, model) -> bytes:
    """The ssv:ParameterSet of one component's values."""
    root = etree.Element(tag("ssv", "ParameterSet"), nsmap={k: NS[k] for k in ("ssv", "ssc")},
                         version="1.0", name=name)
    params = etree.SubElement(root, tag("ssv", "Parameters"))
    md_vars = _md_variables(model)
    types = _Types()
    for var, value in values.items():
        p = etree.SubElement(params, tag("ssv", "Parameter"), name=var)
        md_var = md_vars[var]
        el = types.type_element(p, "ssv", md_var, model.md)
        if md_var.type == "Enumeration":
            item = next((i for i in md_var.declaredType.items if int(i.value) == int(value)), None)
            el.set("value", item.name if item is not None else str(value))
        elif md_var.type == "Integer" and not INT32[0] <= int(value) <= INT32[1]:
            el.tag = tag("ssv", "Real")  # a 64-bit or UInt32 value; exact up to 2^53
            el.set("value", value_text(value, "Real"))
        else:
            el.set("value", value_text(value, md_var.type))
    types.write(root, "ssv")
    return etree.tostring(root, xml_declaration=True, encoding="UTF-8", pretty_print=True)


def _annotation(parent, resolved: ResolvedScenario) -> None:
    """Our scenario annotation: what SSP 1.0 has no element for (see .format)."""
    sc = resolved.scenario
    notes = etree.SubElement(parent, tag("ssd", "Annotations"))
    note = etree.SubElement(notes, tag("ssc", "Annotation"), type=ANNOTATION_TYPE)
    top = etree.SubElement(note, tag("uc", "Scenario"), nsmap={"uc": NS_OURS},
                           step=repr(float(sc.step)), algorithm=sc.algorithm,
                           realtime="true" if sc.realtime else "false")
    if sc.record_interval is not None:
        top.set("recordInterval", repr(float(sc.record_interval)))
    for name, spec in sc.components.items():
        c = etree.SubElement(top, tag("uc", "Component"), name=name,
                             logging="true" if spec.logging else "false")
        if spec.step is not None:
            c.set("step", repr(float(spec.step)))
    rec = etree.SubElement(top, tag("uc", "Record"))
    for comp, var in resolved.record:
        etree.SubElement(rec, tag("uc", "Variable"), name=f"{comp}.{var}")
    for t, sets in resolved.events:
        ev = etree.SubElement(top, tag("uc", "Event"), time=repr(float(t)))
        for comp, var, value in sets:
            type_ = resolved.models[comp].variables[var].type
            etree.SubElement(ev, tag("uc", "Set"), variable=f"{comp}.{var}", type=type_,
                             value=value_text(value, type_))
    for name, body in sc.metrics.items():
        m = etree.SubElement(top, tag("uc", "Metric"), name=name)
        m.text = json.dumps(body)
    for c in resolved.connections:  # SSP 1.0 has no rounding to a narrower float
        if c.conversion:
            etree.SubElement(top, tag("uc", "Conversion"), startElement=c.src,
                             startConnector=c.src_var, endElement=c.dst,
                             endConnector=c.dst_var, name=c.conversion)


def _osp_annotation(parent, prefix: str, element: str, **attrs):
    """``<ssd:Annotations><ssc:Annotation type="com.opensimulationplatform"><osp:ELEMENT>``;
    libcosim matches the literal prefix ``osp``, declared on the annotation."""
    notes = etree.SubElement(parent, tag(prefix, "Annotations"))
    note = etree.SubElement(notes, tag("ssc", "Annotation"), type=OSP_ANNOTATION_TYPE,
                            nsmap={"osp": NS_OSP})
    return etree.SubElement(note, tag("osp", element), **attrs)


def system_structure(resolved: ResolvedScenario, sources: dict[str, str]) -> tuple[bytes, dict]:
    """(SystemStructure.ssd, {package path of an .ssv: its bytes})."""
    from ...provenance import package_version

    sc = resolved.scenario
    root = etree.Element(tag("ssd", "SystemStructureDescription"),
                         nsmap={k: NS[k] for k in ("ssd", "ssc")}, version="1.0", name=sc.name,
                         generationTool=f"underwater-cosim {package_version() or ''}".strip())
    system = etree.SubElement(root, tag("ssd", "System"), name=sc.name)
    if sc.description:
        system.set("description", sc.description.strip())
    elements = etree.SubElement(system, tag("ssd", "Elements"))
    types = _Types()
    ssv: dict[str, bytes] = {}
    for name in sc.components:
        model = resolved.models[name]
        comp = etree.SubElement(elements, tag("ssd", "Component"), name=name, type=FMU_MIME,
                                source=sources[name], implementation="CoSimulation")
        step = sc.components[name].step
        ports = [v for v in _md_variables(model).values() if v.causality in ("input", "output")]
        if ports:
            connectors = etree.SubElement(comp, tag("ssd", "Connectors"))
            for v in ports:
                c = etree.SubElement(connectors, tag("ssd", "Connector"), name=v.name,
                                     kind=v.causality)
                types.type_element(c, "ssc", v, model.md)
        if resolved.values[name]:
            bindings = etree.SubElement(comp, tag("ssd", "ParameterBindings"))
            source = f"resources/{name}.ssv"
            etree.SubElement(bindings, tag("ssd", "ParameterBinding"), source=source)
            ssv[source] = _parameter_set(name, resolved.values[name], model)
        if step is not None:  # OSP's per-component step
            _osp_annotation(comp, "ssd", "StepSizeHint", value=repr(float(step)))
    if resolved.connections:
        conns = etree.SubElement(system, tag("ssd", "Connections"))
        for c in resolved.connections:
            etree.SubElement(conns, tag("ssd", "Connection"), startElement=c.src,
                             startConnector=c.src_var, endElement=c.dst, endConnector=c.dst_var)
    types.write(root, "ssd")
    exp = etree.SubElement(root, tag("ssd", "DefaultExperiment"), startTime="0.0",
                           stopTime=repr(float(sc.stop_time)))
    algorithm = _osp_annotation(exp, "ssd", "Algorithm")
    etree.SubElement(algorithm, tag("osp", "FixedStepAlgorithm"),
                     baseStepSize=repr(float(sc.step)))
    _annotation(root, resolved)
    return etree.tostring(root, xml_declaration=True, encoding="UTF-8", pretty_print=True), ssv


def _add(zf: zipfile.ZipFile, name: str, data: bytes, compress: bool = True) -> None:
    """A member with a fixed date, so that the same scenario gives the same package bytes."""
    info = zipfile.ZipInfo(name, date_time=(1980, 1, 1, 0, 0, 0))
    info.compress_type = zipfile.ZIP_DEFLATED if compress else zipfile.ZIP_STORED
    info.external_attr = 0o644 << 16
    zf.writestr(info, data)


def export_ssp(resolved: ResolvedScenario, out) -> Path:
    """Write the SSP package of ``resolved`` at ``out`` (replaced atomically)."""
    out = Path(out)
    sources = _fmu_sources(resolved)
    ssd, ssv = system_structure(resolved, sources)
    out.parent.mkdir(parents=True, exist_ok=True)
    fd, partial = tempfile.mkstemp(prefix=f".{out.name}.", suffix=".part", dir=out.parent)
    os.close(fd)
    try:
        with zipfile.ZipFile(partial, "w") as zf:
            _add(zf, SSD_NAME, ssd)
            written = set()
            for name, spec in resolved.scenario.components.items():
                if sources[name] not in written:  # an FMU is a zip already: stored as is
                    _add(zf, sources[name], Path(spec.fmu_path).read_bytes(), compress=False)
                    written.add(sources[name])
            for path, data in ssv.items():
                _add(zf, path, data)
        os.chmod(partial, 0o644)
        os.replace(partial, out)
    except BaseException:
        Path(partial).unlink(missing_ok=True)
        raise
    return out
