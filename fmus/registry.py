"""Every FMU the project defines, and ``build()`` that makes ``build/fmus/NAME.fmu``.

An entry names a function ``f(workdir: Path) -> (FmuSources, extra_cache_keys)``, imported
only when that FMU is built, so that building the controllers needs no MuJoCo and vice versa.
"""

from __future__ import annotations

import importlib
from pathlib import Path

from .cache import build_cached
from .paths import build_dir

PROJECT_FMUS: dict[str, str] = {
    # name: "module:function"
    "msd_plant": "controllers.registry_entries:msd_plant",
    "pid": "controllers.registry_entries:pid",
    "gain": "controllers.registry_entries:gain",
    "ramp": "controllers.registry_entries:ramp",
    "gain3": "controllers.registry_entries:gain3",
    # the underwater plant and its environment (issue 3)
    "plant": "fmus.plant.build:plant_sources",
    "flow": "fmus.flow.build:flow_sources",
    "gauge": "fmus.gauge.build:gauge_sources",
    # the paper's controllers (issue 4)
    "ft_estimator": "controllers.entries_inner:ft_estimator",
    "position_controller": "controllers.entries_inner:position_controller",
    "admittance": "controllers.entries_outer:admittance",
    "ik": "controllers.entries_outer:ik",
    "task": "controllers.entries_outer:task",
}


def available() -> list[str]:
    """Names whose builder module exists in this checkout."""
    import importlib.util

    def exists(module: str) -> bool:
        try:
            return importlib.util.find_spec(module) is not None
        except ModuleNotFoundError:  # its parent package is missing
            return False

    return [n for n, ref in PROJECT_FMUS.items() if exists(ref.split(":")[0])]



def names() -> list[str]:
    return list(PROJECT_FMUS)


def fmu_path(name: str) -> Path:
    return build_dir() / f"{name}.fmu"


def build(name: str, force: bool = False) -> tuple[Path, bool]:
    """Build one project FMU if its inputs changed. Returns (path, rebuilt)."""
    if name not in PROJECT_FMUS:
        raise KeyError(name)
    module, func = PROJECT_FMUS[name].split(":")
    make_sources = getattr(importlib.import_module(module), func)
    workdir = build_dir().parent / "src" / name
    sources, extra = make_sources(workdir)
    return build_cached(sources, fmu_path(name), extra, force=force)


def build_all(selected: list[str] | None = None, force: bool = False) -> dict[str, tuple[Path, bool]]:
    return {n: build(n, force) for n in (selected or available())}
