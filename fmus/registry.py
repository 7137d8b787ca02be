"""Every FMU the project defines, and ``build()`` that makes ``build/fmus/NAME.fmu``.

An entry names a function ``f(workdir: Path) -> (FmuSources, extra_cache_keys)``, imported
only when that FMU is built, so that building the controllers needs no MuJoCo and vice versa.
"""

from __future__ import annotations

import functools
import hashlib
import importlib
import importlib.metadata
from pathlib import Path

from .cache import build_cached, compiler_version
from .packing import CC, CFLAGS
from .paths import PACKAGE_DIR, build_dir

_SOURCE_SUFFIXES = {".py", ".c", ".h", ".xml", ".csv"}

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


@functools.lru_cache(maxsize=None)
def _project_inputs_key() -> str:
    """A hash of everything an FMU's generated sources can depend on: the builders' files
    (fmus/, controllers/, incl. the MJCF), the versions of the libraries that generate or
    ship code, and the compiler. Unchanged, a built FMU needs no regeneration to be checked."""
    h = hashlib.sha256()
    for folder in (PACKAGE_DIR, PACKAGE_DIR.parent / "controllers"):
        for f in sorted(folder.rglob("*")):
            if f.suffix in _SOURCE_SUFFIXES and "__pycache__" not in f.parts and f.is_file():
                h.update(str(f.relative_to(folder)).encode())
                h.update(f.read_bytes())
    for dist in ("casadi", "mujoco", "fmpy", "numpy"):
        try:
            h.update(f"{dist} {importlib.metadata.version(dist)}".encode())
        except importlib.metadata.PackageNotFoundError:
            h.update(f"{dist} -".encode())
    h.update(" ".join([CC, *CFLAGS]).encode())
    h.update(compiler_version().encode())
    return h.hexdigest()


def build(name: str, force: bool = False) -> tuple[Path, bool]:
    """Build one project FMU if its inputs changed. Returns (path, rebuilt).

    Fast path: when the project's sources are the ones the FMU was last checked against, the
    FMU is taken as it is; otherwise its C is generated and the full build key decides."""
    if name not in PROJECT_FMUS:
        raise KeyError(name)
    path = fmu_path(name)
    stamp = path.with_name(path.name + ".inputs")
    key = _project_inputs_key()
    if not force and path.exists() and stamp.exists() and stamp.read_text().strip() == key:
        return path, False
    module, func = PROJECT_FMUS[name].split(":")
    make_sources = getattr(importlib.import_module(module), func)
    workdir = build_dir().parent / "src" / name
    sources, extra = make_sources(workdir)
    result = build_cached(sources, path, extra, force=force)
    stamp.write_text(key + "\n")
    return result


def build_all(selected: list[str] | None = None, force: bool = False) -> dict[str, tuple[Path, bool]]:
    return {n: build(n, force) for n in (selected or available())}
