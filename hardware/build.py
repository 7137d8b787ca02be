"""Compile the DCP C sources with the system C compiler, cached by a hash of the sources.

Products go to ``build/hardware/`` (next to ``build/fmus``), named by a hash of the sources
and the compiler command, so that an unchanged source is never recompiled and a changed one
never loads a stale binary:

- ``libdcp_<hash>.so``: codec, slave state machine, UDP helpers, master link (ctypes);
- ``dcp_slave_<hash>``: the emulator, serving an FMI 2.0 CS FMU as a DCP slave;
- ``dcp_fuzz_<hash>``: the codec/state-machine fuzzer, optionally with sanitizers.
"""

from __future__ import annotations

import functools
import hashlib
import os
import subprocess
import tempfile
from pathlib import Path

HARDWARE_DIR = Path(__file__).resolve().parent
DCP_DIR = HARDWARE_DIR / "dcp"
EMULATOR_DIR = HARDWARE_DIR / "emulator"
LIBRARY_SOURCES = ["dcp_codec.c", "dcp_types.c", "dcp_auth.c", "dcp_slave.c", "dcp_udp.c",
                   "dcp_master.c"]
BASE_FLAGS = ["-O2", "-std=c99", "-Wall", "-Wextra", "-Wno-unused-parameter"]
SANITIZE_FLAGS = ["-O1", "-g", "-fno-omit-frame-pointer", "-fsanitize=address,undefined",
                  "-fno-sanitize-recover=undefined"]


class BuildError(RuntimeError):
    """The C compiler failed; the message names the product and the first error."""


def _cc() -> str:
    return os.environ.get("CC", "cc")


def out_dir() -> Path:
    from fmus.paths import build_dir

    return build_dir().parent / "hardware"


def _library_sources() -> list[Path]:
    return [DCP_DIR / name for name in LIBRARY_SOURCES]


def _headers() -> list[Path]:
    return sorted(DCP_DIR.glob("*.h"))


def _compile(name: str, sources: list[Path], flags: list[str], extra_inputs: list[Path] = (),
             libs: list[str] = ()) -> Path:
    cmd = [_cc(), *flags, f"-I{DCP_DIR}"]
    h = hashlib.sha256(" ".join(cmd + list(libs)).encode())
    for f in [*sources, *_headers(), *extra_inputs]:
        h.update(f.name.encode())
        h.update(f.read_bytes())
    suffix = ".so" if "-shared" in flags else ""
    out = out_dir() / f"{name}_{h.hexdigest()[:16]}{suffix}"
    if out.exists():
        return out
    out.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.NamedTemporaryFile(dir=out.parent, prefix=f".{name}.", delete=False) as tmp:
        tmp_path = Path(tmp.name)
    proc = subprocess.run(cmd + ["-o", str(tmp_path), *map(str, sources), *libs],
                          capture_output=True, text=True)
    if proc.returncode != 0:
        tmp_path.unlink(missing_ok=True)
        errors = [ln for ln in proc.stderr.splitlines() if "error" in ln] or proc.stderr.splitlines()
        raise BuildError(f"building {name} with {_cc()} failed: {errors[0] if errors else 'no output'}")
    os.chmod(tmp_path, 0o755)
    os.replace(tmp_path, out)
    return out


def library(sanitize: bool = False) -> Path:
    """The shared DCP library (for ctypes)."""
    flags = ["-shared", "-fPIC", *BASE_FLAGS] + (SANITIZE_FLAGS if sanitize else [])
    return _compile("libdcp_asan" if sanitize else "libdcp", _library_sources(), flags)


def emulator() -> Path:
    """The emulator program (hardware/emulator/emulator.c and its parts)."""
    from fmus.paths import fmi2_headers

    sources = [EMULATOR_DIR / "emulator.c", *_library_sources()]
    flags = [*BASE_FLAGS, f"-I{fmi2_headers()}", "-D_POSIX_C_SOURCE=200809L"]
    return _compile("dcp_slave", sources, flags, extra_inputs=sorted(EMULATOR_DIR.glob("*.h")),
                    libs=["-ldl", "-lm"])


def fuzzer(sanitize: bool) -> Path:
    """The fuzzer program (hardware/dcp/fuzz.c) over codec and state machine."""
    sources = [DCP_DIR / "fuzz.c", *_library_sources()]
    flags = [*BASE_FLAGS] + (SANITIZE_FLAGS if sanitize else [])
    return _compile("dcp_fuzz_asan" if sanitize else "dcp_fuzz", sources, flags)


@functools.lru_cache(maxsize=1)
def sanitizers_available() -> bool:
    """Whether the compiler builds and runs -fsanitize=address,undefined programs here."""
    with tempfile.TemporaryDirectory() as tmp:
        src = Path(tmp) / "probe.c"
        src.write_text("int main(void) { return 0; }\n")
        exe = Path(tmp) / "probe"
        try:
            proc = subprocess.run([_cc(), *SANITIZE_FLAGS, "-o", str(exe), str(src)],
                                  capture_output=True)
            return proc.returncode == 0 and subprocess.run([str(exe)]).returncode == 0
        except OSError:
            return False
