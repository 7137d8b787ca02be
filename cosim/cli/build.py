"""``cosim build [NAME ...]``: build the registered FMUs into build/fmus (cached); ``cosim build
hil --dcpx F``: a HIL FMU for any DCP slave."""

from __future__ import annotations

from pathlib import Path

from ..errors import CosimError


def run(args) -> int:
    from .. import registry

    names = args.names or registry.available()
    if names == ["hil"] and args.dcpx:  # a HIL FMU for any DCP slave
        from ..apps.hil.tools import build_hil_fmu

        path, rebuilt = build_hil_fmu(Path(args.dcpx), args.name, args.force)
        print(f"{'built ' if rebuilt else 'cached'} {path}")
        return 0
    if args.dcpx or args.name:
        raise CosimError("--dcpx and --name build a HIL FMU: cosim build hil --dcpx FILE "
                         "[--name NAME] (the plant's is cosim build hil_plant)")
    if names == ["hil"]:
        names = ["hil_plant"]
    for n in names:
        if n not in registry.FMUS:
            from ..scenario import suggest

            raise CosimError(f"unknown FMU {n!r}{suggest(n, registry.FMUS)}; project "
                             f"FMUs: {', '.join(registry.names())}")
    for n in names:
        path, rebuilt = registry.build(n, force=args.force)
        print(f"{'built ' if rebuilt else 'cached'} {path}")
    return 0


def register(sub) -> None:
    p = sub.add_parser("build", help="build the project's FMUs into build/fmus (cached)")
    p.add_argument("names", nargs="*", help="FMUs to build (default: all)")
    p.add_argument("--force", action="store_true", help="rebuild even if unchanged")
    p.add_argument("--dcpx", help="with the name hil: build a HIL FMU for the DCP slave this "
                   ".dcpx describes")
    p.add_argument("--name", help="with --dcpx: the HIL FMU's name (default hil_<slave name>)")
    p.set_defaults(func=run)
