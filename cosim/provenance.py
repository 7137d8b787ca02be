"""How a run was made, for run.json: the files it read and their hashes, the FMUs' hashes, the
``--set`` overrides, the package version and the git revision of the checkout.

With these a result can be traced to exactly what produced it, and two result folders can be
told apart without re-running them.
"""

from __future__ import annotations

import functools
import hashlib
import subprocess
from pathlib import Path


@functools.lru_cache(maxsize=256)
def _sha256_cached(path: str, size: int, mtime_ns: int) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def file_sha256(path) -> str | None:
    """The SHA-256 of a file (hex), or None if it cannot be read. Cached per size and mtime."""
    try:
        st = Path(path).stat()
        return _sha256_cached(str(Path(path).resolve()), st.st_size, st.st_mtime_ns)
    except OSError:
        return None


@functools.lru_cache(maxsize=1)
def package_version() -> str | None:
    from importlib import metadata

    try:
        return metadata.version("underwater-cosim")
    except metadata.PackageNotFoundError:
        return None


@functools.lru_cache(maxsize=4)
def git_revision(root: str) -> dict | None:
    """{"revision": commit, "dirty": tracked files changed} of the checkout at ``root``, or
    None when it is not a git checkout (an installed package) or git is missing."""
    def git(*args):
        return subprocess.run(["git", "-C", root, *args], capture_output=True, text=True,
                              timeout=10)
    try:
        head = git("rev-parse", "HEAD")
        if head.returncode != 0:
            return None
        status = git("status", "--porcelain", "--untracked-files=no")
    except (OSError, subprocess.SubprocessError):
        return None
    return {"revision": head.stdout.strip(),
            "dirty": bool(status.stdout.strip()) if status.returncode == 0 else None}


def provenance(scenario, resolved, sets: list[str] | None) -> dict:
    """The run.json entries that say how the run was made."""
    from fmus.paths import project_root

    git = git_revision(str(project_root()))
    return {
        "sets": list(sets or []),
        "scenario_sha256": file_sha256(scenario.path),
        "files_sha256": {str(Path(f).resolve()): file_sha256(f) for f in scenario.files},
        "fmus_sha256": {n: file_sha256(spec.fmu_path)
                        for n, spec in scenario.components.items()},
        "package_version": package_version(),
        "git_revision": git["revision"] if git else None,
        "git_dirty": git["dirty"] if git else None,
    }
