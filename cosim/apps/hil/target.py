"""Which component of a scenario is the HIL FMU, which DCP slave it was built for, which FMU
serves that slave on the emulator, and whether a served slave is the one the FMU expects."""

from __future__ import annotations

import xml.etree.ElementTree as ET
import zipfile
from dataclasses import dataclass
from pathlib import Path

from hardware import dcpx

import cosim.registry as registry
from ...errors import CosimError
from ...scenario import ResolvedScenario

#: parameters that make an FMU a HIL FMU of this project (hardware/hil/interface.py)
HIL_PARAMETERS = ("dcp_host", "dcp_port", "dcp_data_port", "dcp_reply_port", "dcp_mode",
                  "dcp_watchdog", "dcp_log")
MODES = {"SRT": 1, "NRT": 2}


@dataclass
class HilComponent:
    name: str
    fmu_path: Path
    slave: dcpx.SlaveDescription   # the .dcpx the FMU was built from (its resources/slave.dcpx)
    values: dict[str, object]      # the scenario's scalar values for it

    def value(self, name: str, default=None):
        v = self.values.get(name)
        return default if v is None else v


def built_for(fmu_path: Path) -> dcpx.SlaveDescription:
    """The slave description inside a HIL FMU."""
    where = f"{fmu_path}!resources/slave.dcpx"
    try:
        with zipfile.ZipFile(fmu_path) as z:
            text = z.read("resources/slave.dcpx")
    except (KeyError, zipfile.BadZipFile, OSError) as e:
        raise CosimError(f"{where}: cannot read the HIL FMU's slave description ({e})") from None
    try:
        return dcpx.parse(ET.fromstring(text), where)
    except (ET.ParseError, dcpx.DcpxError) as e:
        raise CosimError(str(e)) from None


def hil_component(resolved: ResolvedScenario) -> HilComponent:
    """The one component whose FMU is a HIL FMU; CosimError naming the scenario otherwise."""
    found = [n for n, m in resolved.models.items()
             if all(p in m.variables and m.variables[p].causality == "parameter"
                    for p in HIL_PARAMETERS)]
    path = resolved.scenario.path
    if not found:
        raise CosimError(f"{path}: no component is a HIL FMU (one with the parameters "
                         f"{', '.join(HIL_PARAMETERS[:2])}, ...); e.g. fmu: hil_plant")
    if len(found) > 1:
        raise CosimError(f"{path}: components {', '.join(found)} are HIL FMUs; the bench runs "
                         "one slave")
    name = found[0]
    fmu = resolved.scenario.components[name].fmu_path
    return HilComponent(name, Path(fmu), built_for(Path(fmu)), dict(resolved.values[name]))


def served_fmu(slave: dcpx.SlaveDescription, serve: str | None) -> Path:
    """The FMU the emulator serves: --serve (a path or a project FMU), else the project FMU
    named as the slave (hil_plant's slave is 'plant')."""
    name = serve or slave.name
    if serve and Path(serve).is_file():
        return Path(serve)
    if name in registry.FMUS:
        return registry.build(name)[0]
    if serve:
        raise CosimError(f"--serve {serve}: no such FMU file or project FMU")
    raise CosimError(f"the HIL FMU's slave {slave.name!r} is no project FMU: give the FMU to "
                     "serve (--serve FMU) or a real slave (--endpoint HOST:PORT)")


def _signature(d: dcpx.SlaveDescription) -> dict[str, tuple]:
    return {v.name: (v.causality, v.data_type, v.value_reference) for v in d.variables
            if v.causality in ("input", "output", "parameter")}


def mismatch(expected: dcpx.SlaveDescription, served: dcpx.SlaveDescription) -> str | None:
    """Why a served slave is not the one a HIL FMU was built for (None: it is)."""
    a, b = _signature(expected), _signature(served)
    problems = []
    if expected.uuid != served.uuid:
        problems.append(f"uuid {served.uuid}, the FMU expects {expected.uuid}")
    only_fmu = [n for n in a if n not in b]
    only_slave = [n for n in b if n not in a]
    changed = [n for n in a if n in b and a[n] != b[n]]
    for label, names in (("only in the FMU", only_fmu), ("only in the slave", only_slave),
                         ("different", changed)):
        if names:
            shown = ", ".join(names[:4]) + (f" and {len(names) - 4} more" if len(names) > 4 else "")
            problems.append(f"variables {label}: {shown}")
    if expected.resolution != served.resolution:
        problems.append(f"time resolution {served.resolution[0]}/{served.resolution[1]} s, the "
                        f"FMU expects {expected.resolution[0]}/{expected.resolution[1]}")
    return "; ".join(problems) or None
