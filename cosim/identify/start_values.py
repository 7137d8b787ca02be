"""A copy of an FMU whose modelDescription.xml gives some parameters other start values: the
same binaries and resources, the same GUID (the FMU is the same model, configured otherwise).
The project's plant applies its modelDescription's start values at instantiation
(fmus/c/fmu_md_starts.h), so the copy behaves as its modelDescription says, also behind the
HIL emulator, which sets only the parameters its master sends."""

from __future__ import annotations

import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

from ..errors import UsageError

TYPES = ("Real", "Integer", "Enumeration", "Boolean")


def _text(value, kind: str) -> str:
    if kind == "Real":
        return repr(float(value))
    if kind == "Boolean":
        return "true" if value else "false"
    if isinstance(value, float) and not value.is_integer():
        raise UsageError(f"{value!r}: an {kind} start value must be a whole number")
    return str(int(value))


def write_with_start_values(fmu: Path, out: Path, values: dict[str, object]) -> Path:
    """Write ``out``, a copy of ``fmu`` with the start values of the named parameters set to
    ``values`` (name -> number or bool), each checked against the variable's min and max."""
    fmu, out = Path(fmu), Path(out)
    with zipfile.ZipFile(fmu) as z:
        root = ET.fromstring(z.read("modelDescription.xml"))
        entries = [(i, z.read(i)) for i in z.infolist() if i.filename != "modelDescription.xml"]
    by_name = {sv.get("name"): sv for sv in root.iter("ScalarVariable")}
    for name, value in values.items():
        sv = by_name.get(name)
        if sv is None:
            raise UsageError(f"{fmu}: no variable {name!r}")
        if sv.get("causality") != "parameter":
            raise UsageError(f"{fmu}: {name} is a {sv.get('causality')}, not a parameter")
        el = next((c for c in sv if c.tag in TYPES), None)
        if el is None:
            raise UsageError(f"{fmu}: {name} is not of a numeric or Boolean type")
        for bound, ok in (("min", lambda b: float(value) >= b), ("max", lambda b: float(value) <= b)):
            if el.get(bound) is not None and el.tag != "Boolean" and not ok(float(el.get(bound))):
                raise UsageError(f"{name} = {value!r} is outside its {bound} {el.get(bound)}")
        el.set("start", _text(value, el.tag))
    xml = ET.tostring(root, encoding="UTF-8", xml_declaration=True)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(out.name + ".part")
    with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("modelDescription.xml", xml)
        for info, data in entries:
            z.writestr(info, data)
    tmp.replace(out)
    return out
