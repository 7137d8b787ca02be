"""FMUs addressed by content: the client hashes each FMU once (SHA-256 of the file), ships
its bytes once per worker, and each worker keeps them in a folder of its own as
``<sha256>.fmu``. A worker on another machine thus needs no shared file system, and a
rebuilt FMU (new bytes, new hash) can never be confused with the old one.

Inside a worker process the FMU instances are then reused from run to run (an
InstancePool, cosim/pool.py: fmi2Reset instead of extracting and instantiating again).
"""

from __future__ import annotations

import hashlib
import os
import tempfile
from pathlib import Path

_HASHES: dict[tuple, str] = {}


def sha256_of(path: Path) -> str:
    """SHA-256 of a file (memoised on path, size and mtime)."""
    st = os.stat(path)
    key = (str(Path(path).resolve()), st.st_size, st.st_mtime_ns)
    h = _HASHES.get(key)
    if h is None:
        d = hashlib.sha256()
        with open(path, "rb") as f:
            for chunk in iter(lambda: f.read(1 << 20), b""):
                d.update(chunk)
        h = _HASHES[key] = d.hexdigest()
    return h


def cache_dir() -> Path:
    """This machine's FMU cache (``COSIM_FMU_CACHE``, default a folder under the temp dir)."""
    root = os.environ.get("COSIM_FMU_CACHE")
    d = Path(root) if root else Path(tempfile.gettempdir()) / f"cosim-fmu-cache-{os.getuid()}"
    d.mkdir(parents=True, exist_ok=True)
    return d


def materialise(sha: str, data: bytes | None) -> Path:
    """The local file of FMU ``sha``, written from ``data`` if this machine lacks it."""
    path = cache_dir() / f"{sha}.fmu"
    if path.exists():
        return path
    if data is None:
        raise FileNotFoundError(f"FMU {sha[:12]} is not in this worker's cache and was not sent")
    if hashlib.sha256(data).hexdigest() != sha:
        raise ValueError(f"FMU {sha[:12]}: the bytes received do not match their hash")
    tmp = path.with_name(f".{sha}.{os.getpid()}.part")
    tmp.write_bytes(data)
    tmp.replace(path)  # atomic: a concurrent worker sees the whole file or none
    return path
