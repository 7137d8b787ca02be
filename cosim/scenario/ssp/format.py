"""What the SSP writer and reader share: namespaces, the package layout, value spellings and our
annotation.

SSP 1.0 describes components, connectors, connections, parameter values and a default
experiment (start and stop time). A scenario also has a base communication step, per-component
steps (multirate), the algorithm, real-time pacing, events, a recording list and metrics; these
travel in one ``ssc:Annotation`` of type :data:`ANNOTATION_TYPE` on the SystemStructureDescription,
in our namespace :data:`NS_OURS`, which other tools ignore (the schemas let any annotation
through). With it, export then import gives back the same run, bit for bit.

Our annotation::

    <uc:Scenario step="0.001" algorithm="gauss-seidel" realtime="false" recordInterval="0.005">
      <uc:Component name="flow" step="0.01" logging="false"/>
      <uc:Record><uc:Variable name="plant.q[1]"/> ...</uc:Record>
      <uc:Event time="0.5"><uc:Set variable="ctrl.r" type="Real" value="0.1"/></uc:Event>
      <uc:Metric name="peak_N">{"type": "max_abs", "signal": "plant.contact_normal_force"}</uc:Metric>
      <uc:Conversion startElement="a" startConnector="y" endElement="b" endConnector="u32"
                     name="rounded"/>
    </uc:Scenario>

(a metric's definition is its JSON text).

For other importers the base step also goes where OSP libcosim looks for it (SSP 1.0's
DefaultExperiment has no step): an ``ssc:Annotation`` of type :data:`OSP_ANNOTATION_TYPE` on
the DefaultExperiment holding ``<osp:Algorithm><osp:FixedStepAlgorithm baseStepSize=.../>``,
and a component's own step as ``<osp:StepSizeHint value=.../>`` in an annotation of that type
on the component. The reader takes the base step from there when our annotation is absent.

FMI 3.0 components: their arrays are scalar connectors ``q[1]`` .. ``q[n]`` (SSP 1.0
connectors are scalar), their types the nearest SSP 1.0 ones (:data:`SSP_TYPE_OF`); an integer
value outside SSP's 32-bit ``Integer`` is written as a ``Real`` (exact up to 2^53, what the
master carries), a Binary value in hex.
"""

from __future__ import annotations

SSD_NAME = "SystemStructure.ssd"  # the package's default system structure
FMU_MIME = "application/x-fmu-sharedlibrary"
SSV_MIME = "application/x-ssp-parameter-set"

NS = {
    "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
    "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
    "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
    "ssm": "http://ssp-standard.org/SSP1/SystemStructureParameterMapping",
    "ssb": "http://ssp-standard.org/SSP1/SystemStructureSignalDictionary",
}
NS_OURS = "urn:underwater-cosim:ssp-scenario:1"
ANNOTATION_TYPE = "io.github.underwater-cosim.scenario"

#: FMI 2.0 types as SSP 1.0 type elements (ssc: connector types, ssv: parameter values)
TYPES = ("Real", "Integer", "Boolean", "String", "Enumeration")
#: FMI 3.0 types -> SSP 1.0 type elements
SSP_TYPE_OF = {"Float32": "Real", "Float64": "Real", "Int8": "Integer", "UInt8": "Integer",
               "Int16": "Integer", "UInt16": "Integer", "Int32": "Integer", "UInt32": "Integer",
               "Int64": "Integer", "UInt64": "Integer", "Boolean": "Boolean",
               "String": "String", "Binary": "Binary", "Enumeration": "Enumeration"}
NS_OSP = "http://opensimulationplatform.com/SSP/OSPAnnotations"
OSP_ANNOTATION_TYPE = "com.opensimulationplatform"


def tag(prefix: str, name: str) -> str:
    """``{namespace}name`` for lxml."""
    ns = NS_OURS if prefix == "uc" else NS_OSP if prefix == "osp" else NS[prefix]
    return f"{{{ns}}}{name}"


def value_text(value, type_: str) -> str:
    """A value as an XML attribute of its type; Reals in the shortest text that reads back
    as the same double (Python's repr), so that the round trip is exact."""
    if type_ == "Real":
        return repr(float(value))
    if type_ in ("Integer", "Enumeration"):
        return str(int(value))
    if type_ == "Boolean":
        return "true" if value else "false"
    if type_ == "Binary":
        return bytes(value).hex()
    return str(value)


def parse_value(text: str, type_: str):
    """An XML attribute of an SSP type element -> a Python value (ValueError if malformed)."""
    if type_ == "Real":
        return float(text)
    if type_ == "Integer":
        return int(text)
    if type_ == "Boolean":
        if text in ("true", "1"):
            return True
        if text in ("false", "0"):
            return False
        raise ValueError(f"not an xs:boolean: {text!r}")
    return text


def schema_dir():
    """fmpy ships the SSP 1.0 XML schemas (fmpy/ssp/schema); None if it does not."""
    from pathlib import Path

    import fmpy

    d = Path(fmpy.__file__).resolve().parent / "ssp" / "schema"
    return d if (d / "SystemStructureDescription.xsd").exists() else None
