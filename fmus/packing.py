"""Compile an FMU's C sources with the system compiler and pack the ``.fmu`` zip.

An FMU here is: ``modelDescription.xml``, ``binaries/linux64/<modelIdentifier>.so`` (plus any
shared libraries it bundles, found through rpath ``$ORIGIN``), and ``resources/``.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import tempfile
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

from .model_description import ModelInterface
from .paths import fmi2_headers

CC = os.environ.get("CC", "cc")
# -O2 and no host-specific flag (-march=native would make an FMU that only runs on CPUs like the
# build machine's). -fno-math-errno: nothing reads errno, and without it the compiler may merge
# sin(x), cos(x) into one sincos(x) and inline sqrt; the results are the same bits. Not
# -ffast-math: it reorders floating-point sums, which changes trajectories (docs/speed.md: the
# point inspection's settle time went from 0.64 to 5.33 s).
CFLAGS = ["-O2", "-fno-math-errno", "-fPIC", "-shared", "-std=c99", "-fvisibility=hidden",
          "-Wall", "-Wno-unused-function", "-Wno-unused-variable", "-Wno-unused-but-set-variable"]


class BuildError(RuntimeError):
    """The C compiler or the packer failed; the message says which FMU and why."""


@dataclass
class FmuSources:
    """Everything needed to build one FMU: its interface and its C translation units."""

    interface: ModelInterface
    c_files: list[Path]
    include_dirs: list[Path] = field(default_factory=list)
    defines: dict[str, str] = field(default_factory=dict)
    libraries: list[Path] = field(default_factory=list)  # shared libs to bundle and link
    link_flags: list[str] = field(default_factory=list)
    resources: dict[str, Path] = field(default_factory=dict)  # name in resources/ -> file
    binaries: str = "linux64"  # the platform folder: FMI 2.0's name; FMI 3.0's is x86_64-linux

    def compile_command(self, out: Path) -> list[str]:
        cmd = [CC, *CFLAGS, "-o", str(out)]
        cmd += [f"-I{d}" for d in [fmi2_headers(), *self.include_dirs]]
        cmd += [f"-D{k}={v}" for k, v in sorted(self.defines.items())]
        cmd += [str(c) for c in self.c_files]
        for lib in self.libraries:
            cmd += [str(lib)]
        if self.libraries:
            cmd += ["-Wl,-rpath,$ORIGIN"]
        cmd += [*self.link_flags, "-lm"]
        return cmd


def pack_fmu(sources: FmuSources, fmu_path: Path) -> Path:
    """Compile ``sources`` and write the FMU at ``fmu_path`` (atomically replaced)."""
    ident = sources.interface.model_identifier
    fmu_path = Path(fmu_path)
    fmu_path.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix=f"fmu-{ident}-") as tmp:
        tmp = Path(tmp)
        bindir = tmp / "binaries" / sources.binaries
        bindir.mkdir(parents=True)
        so = bindir / f"{ident}.so"
        cmd = sources.compile_command(so)
        proc = subprocess.run(cmd, capture_output=True, text=True)
        if proc.returncode != 0:
            raise BuildError(f"compiling {ident}.so failed:\n{' '.join(cmd)}\n{proc.stderr}")
        for lib in sources.libraries:
            shutil.copy2(lib, bindir / lib.name)
        (tmp / "modelDescription.xml").write_text(sources.interface.to_xml())
        resdir = tmp / "resources"
        resdir.mkdir()
        for name, src in sources.resources.items():
            dst = resdir / name
            dst.parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, dst)
        # a unique partial file: two processes may build the same FMU at once (sweeps)
        fd, partial = tempfile.mkstemp(prefix=f".{fmu_path.name}.", suffix=".part",
                                       dir=fmu_path.parent)
        os.close(fd)
        os.chmod(partial, 0o644)
        with zipfile.ZipFile(partial, "w", zipfile.ZIP_DEFLATED) as zf:
            for f in sorted(tmp.rglob("*")):
                rel = f.relative_to(tmp).as_posix()
                if f.is_dir():
                    zf.writestr(rel + "/", "")
                else:
                    zf.write(f, rel)
        os.replace(partial, fmu_path)
    return fmu_path
