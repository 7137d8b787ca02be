"""Build FMUs only when their inputs change.

The key of an FMU is a SHA-256 over its model description, the bytes of its C sources and
project headers, its resources, the compiler command line, the compiler's version and any
extra strings the builder adds (e.g. the CasADi version). It is stored next to the FMU as
``NAME.fmu.sha256``; an FMU whose stored key matches is not rebuilt.
"""

from __future__ import annotations

import functools
import hashlib
import subprocess
from pathlib import Path

from .packing import CC, FmuSources, pack_fmu


@functools.lru_cache(maxsize=None)
def compiler_version() -> str:
    try:
        return subprocess.run([CC, "--version"], capture_output=True, text=True).stdout
    except OSError:
        return "no compiler"


def _file_digest(path: Path, h) -> None:
    h.update(str(path.name).encode())
    h.update(Path(path).read_bytes())


def build_key(sources: FmuSources, extra: tuple[str, ...] = ()) -> str:
    h = hashlib.sha256()
    h.update(sources.interface.to_xml().encode())
    for c in sources.c_files:
        _file_digest(c, h)
    for d in sources.include_dirs:
        if Path(d).is_dir() and not str(d).startswith(("/usr", "/lib")) and "site-packages" not in str(d):
            for hdr in sorted(Path(d).glob("*.h")):
                _file_digest(hdr, h)
    for name, src in sorted(sources.resources.items()):
        h.update(name.encode())
        _file_digest(src, h)
    for lib in sources.libraries:  # big binaries: name and size identify the wheel's build
        h.update(f"{lib.name}:{lib.stat().st_size}".encode())
    h.update(" ".join(sources.compile_command(Path("OUT"))).encode())
    h.update(compiler_version().encode())
    for s in extra:
        h.update(s.encode())
    return h.hexdigest()


def build_cached(sources: FmuSources, fmu_path: Path, extra: tuple[str, ...] = (),
                 force: bool = False) -> tuple[Path, bool]:
    """Build ``fmu_path`` unless an identical build is there. Returns (path, rebuilt)."""
    fmu_path = Path(fmu_path)
    key = build_key(sources, extra)
    stamp = fmu_path.with_name(fmu_path.name + ".sha256")
    if not force and fmu_path.exists() and stamp.exists() and stamp.read_text().strip() == key:
        return fmu_path, False
    pack_fmu(sources, fmu_path)
    stamp.write_text(key + "\n")
    return fmu_path, True
