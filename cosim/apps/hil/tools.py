"""The HIL application's doors to ``hardware/``: the DCP slave emulator and the fault relay as
commands (``cosim hil serve``, ``cosim hil netem``), and a HIL FMU built for any DCP slave
(``cosim build hil --dcpx F``), so that the command line names no hardware module itself."""

from __future__ import annotations

from pathlib import Path

from ...errors import CosimError

#: name -> (module whose main(argv) runs it, what it is)
TOOLS = {
    "serve": ("hardware.serve", "serve an FMI 2.0 CS FMU as a DCP 1.0 slave over UDP"),
    "netem": ("hardware.netem", "UDP fault relay between a DCP master and its slave"),
}


def run_tool(name: str, argv: list[str]) -> int:
    if name == "serve":
        from hardware.serve import main
    else:
        from hardware.netem import main
    return main(argv)


def build_hil_fmu(dcpx_file: Path, name: str | None, force: bool) -> tuple[Path, bool]:
    """A HIL FMU for the DCP slave ``dcpx_file`` describes: (path, rebuilt)."""
    from hardware import dcpx
    from hardware.hil.build import build_for
    from hardware.hil.interface import HilInterfaceError

    try:
        return build_for(dcpx_file, name, force=force)
    except (dcpx.DcpxError, HilInterfaceError) as e:
        raise CosimError(str(e)) from None
