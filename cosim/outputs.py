"""Where results go: ``--out`` checked before anything runs, and never mixed with another
scenario's results.

A run that ends in ``internal error`` after an hour because its output folder is a file is a
lost run; so every command that writes checks its ``--out`` first (:func:`check_out_dir`,
:func:`check_out_file`), by writing a probe file where the results will go (permission bits
say nothing for root or on read-only mounts). Nothing is created by the check.
"""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path

from .errors import UsageError


def _nearest_existing(path: Path) -> Path:
    p = path
    while not p.exists() and p != p.parent:
        p = p.parent
    return p


def _probe(folder: Path, option: str, path: Path) -> None:
    """Create and remove a file in ``folder``; a failure is one line naming the option."""
    try:
        fd, name = tempfile.mkstemp(prefix=".cosim-probe-", dir=folder)
    except OSError as e:
        where = "" if folder == path else f" ({folder})"
        raise UsageError(f"{option} {path}: cannot write in this folder{where}: "
                         f"{e.strerror or e}") from None
    os.close(fd)
    os.unlink(name)


def check_out_dir(path, option: str = "--out") -> Path:
    """``path`` is, or can be made, a folder this process can write into."""
    path = Path(path)
    existing = _nearest_existing(path)
    if existing == path and not path.is_dir():
        raise UsageError(f"{option} {path}: is a file; expected a folder for the results")
    _check_folder(existing, option, path)
    return path


def check_out_file(path, option: str = "--out") -> Path:
    """``path`` names a file (not a folder) in a folder that can be written or made."""
    path = Path(path)
    if path.is_dir():
        raise UsageError(f"{option} {path}: is a folder; expected a file name")
    _check_folder(_nearest_existing(path.parent), option, path)
    return path


def _check_folder(existing: Path, option: str, path: Path) -> None:
    """``existing``, the nearest existing ancestor of ``path`` (or itself), takes new files."""
    if not existing.is_dir():
        raise UsageError(f"{option} {path}: {existing} is a file, so no folder can be made "
                         "under it")
    _probe(existing, option, path)


def previous_owner(out_dir: Path) -> tuple[str, str | None] | None:
    """(scenario name, file) of the results already in ``out_dir`` (its run.json or those of
    its sub-folders), or None when it holds no results."""
    out_dir = Path(out_dir)
    if not out_dir.is_dir():
        return None
    candidates = [out_dir / "run.json"] + sorted(out_dir.glob("*/run.json"))
    for f in candidates:
        try:
            info = json.loads(f.read_text())
        except (OSError, ValueError):
            continue
        if isinstance(info, dict) and "scenario" in info:
            return str(info["scenario"]), info.get("file")
    return None


def check_not_another_scenarios(out_dir: Path, name: str, file: Path, force: bool) -> None:
    """Refuse to write into a folder that holds another scenario's results, unless forced."""
    owner = previous_owner(out_dir)
    if owner is None or force:
        return
    other_name, other_file = owner
    if other_name == name and (other_file is None or Path(other_file) == Path(file).resolve()):
        return
    raise UsageError(f"--out {out_dir}: holds the results of scenario {other_name!r}"
                     f"{f' ({other_file})' if other_file else ''}; choose another folder or "
                     "add --force to write over them")
