"""``cosim info FMU``: an FMU's variables, causality, units, direct dependencies, items."""

from __future__ import annotations

from pathlib import Path

from .common import print_table


def run(args) -> int:
    from cosim import registry

    from ..fmu_instance import ModelInfo

    target = args.fmu
    path = Path(target)
    if not path.exists() and target in registry.FMUS:
        path, _ = registry.build(target)
    info = ModelInfo(path)
    md = info.md
    print(f"{md.modelName}  (FMI {md.fmiVersion} Co-Simulation, {path})")
    if md.description:
        print(f"  {md.description}")
    can = "yes" if info.can_get_set_state else "no"
    print(f"  GUID {md.guid}; get/set FMU state: {can}")
    if info.fmi_major == 3:
        arrays = ", ".join(f"{a}[{len(e)}]" for a, e in info.arrays.items()) or "none"
        print(f"  event mode: {'yes' if info.event_mode else 'no'}; early return: "
              f"{'yes' if info.early_return else 'no'}; arrays: {arrays}")
    rows = [("name", "causality", "type", "unit", "start", "depends on", "description")]
    for n, v in info.variables.items():
        deps = ""
        if v.causality == "output":
            d = info.dependencies.get(n, [])
            deps = ", ".join(d) if d else "-"
        start = "" if v.start is None else v.start.hex() if isinstance(v.start, bytes) else \
            str(v.start)
        if v.enumeration and v.start is not None:  # the item's name, as a scenario writes it
            start = v.item_name(int(v.start)) or start
        rows.append((n, v.causality, v.enumeration or v.fmi_type or v.type, v.unit or "", start,
                     deps, v.description))
    print_table(rows, indent="  ", rule=False, null_note=False, cap=40)
    enums = [t for t in md.typeDefinitions if t.type == "Enumeration"]
    if enums:
        print("  enumerations (a scenario gives the item name or its value):")
    for t in enums:
        print(f"    {t.name}" + (f": {t.description}" if t.description else ""))
        width = max(len(item.name) for item in t.items)
        for item in t.items:
            print(f"      {item.name.ljust(width)} = {item.value}"
                  + (f"  {item.description}" if item.description else ""))
    return 0


def register(sub) -> None:
    p = sub.add_parser("info", help="an FMU's variables: causality, type, unit, start, direct "
                       "dependencies, and the items of its Enumerations")
    p.add_argument("fmu", help="path to a .fmu file or a project FMU name")
    p.set_defaults(func=run)
