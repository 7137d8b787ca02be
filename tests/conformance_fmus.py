"""Build the conformance tests' FMUs (tests/fmus/NAME.c + NAME.xml) with the project's packing.

Their modelDescription.xml files are written by hand (they use what the project's
ModelInterface does not: Enumeration types, String inputs, initial="exact" outputs); the C
file gets the GUID from its XML, so the two cannot disagree.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

from fmus.packing import FmuSources, pack_fmu

HERE = Path(__file__).resolve().parent / "fmus"
NAMES = ("typed", "counter", "faulty", "msd2")


@dataclass
class HandWritten:
    """What pack_fmu needs of an interface, from a modelDescription.xml file."""

    xml: str

    @property
    def model_identifier(self) -> str:
        return re.search(r'modelIdentifier="([^"]+)"', self.xml).group(1)

    @property
    def guid(self) -> str:
        return re.search(r'guid="([^"]+)"', self.xml).group(1)

    def to_xml(self) -> str:
        return self.xml


def build(name: str, out_dir: Path) -> Path:
    interface = HandWritten((HERE / f"{name}.xml").read_text())
    # msd2 shares its model with an FMI 3.0 test FMU (tests/fmi3/msd_core.h)
    sources = FmuSources(interface, [HERE / f"{name}.c"],
                         include_dirs=[HERE, HERE.parent / "fmi3"],
                         defines={"MODEL_GUID": f'"{interface.guid}"'})
    return pack_fmu(sources, Path(out_dir) / f"{name}.fmu")


def build_all(out_dir: Path) -> dict[str, Path]:
    return {name: build(name, out_dir) for name in NAMES}
