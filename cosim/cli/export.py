"""``cosim export SCENARIO --ssp F``: a scenario as an SSP 1.0 package."""

from __future__ import annotations

from pathlib import Path

from ..errors import UsageError
from .common import add_set


def run(args) -> int:
    from ..outputs import check_out_file
    from ..scenario import load_scenario, resolve
    from ..scenario.ssp import export_ssp

    out = check_out_file(args.ssp, option="--ssp")
    if out.exists():
        if not _is_ssp(out):
            raise UsageError(f"--ssp {out}: exists and is not an SSP package; refusing to "
                             "overwrite it (give another file name)")
        if not args.force:
            raise UsageError(f"--ssp {out}: exists; give --force to overwrite it")
    resolved = resolve(load_scenario(args.scenario, variant=args.variant, sets=args.set))
    export_ssp(resolved, out)
    sc = resolved.scenario
    print(f"written: {out} (SSP 1.0: {len(sc.components)} components, "
          f"{len(resolved.connections)} connections, stop time {sc.stop_time:g} s"
          f"{f', variant {sc.variant}' if sc.variant else ''})")
    return 0


def _is_ssp(path: Path) -> bool:
    import zipfile

    try:
        with zipfile.ZipFile(path) as z:
            return "SystemStructure.ssd" in z.namelist()
    except (zipfile.BadZipFile, OSError):
        return False


def register(sub) -> None:
    p = sub.add_parser("export", help="write a scenario as an SSP 1.0 package (FMUs, "
                       "connections, parameter values, default experiment)")
    p.add_argument("scenario", help="scenario YAML file")
    p.add_argument("--ssp", required=True, metavar="FILE.ssp", help="package to write")
    p.add_argument("--variant", help="export this variant (default: the scenario as written)")
    p.add_argument("--force", action="store_true", help="overwrite an existing SSP package")
    add_set(p)
    p.set_defaults(func=run)
