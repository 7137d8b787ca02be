"""A study folder's identity: what decides its results, written once as ``study.json``.

A study (sweep, campaign, tune) resumed in its folder must be the same problem: the scenario
file's bytes, every component's values (its ``parameters_file``s included), each FMU's SHA-256,
the variant and base ``--set`` values, the stop condition, the package version and, for a
tuning, what its study file says of the trials (ranges, objective, constraints, cases, seeds,
sampler: :func:`.tune.tuning_problem`). Runs are keyed by their
own content (:func:`.store.run_key`), so a changed problem never reuses a run; but an Optuna
study or a sweep.csv made of another problem's rows would silently mix two problems. So
:func:`claim` refuses a folder whose ``study.json`` names another problem, with one line that
says what changed, and ``force`` moves the old study aside (``superseded-<UTC time>/``) and
starts afresh: nothing is deleted.

What may change between runs without a new identity: the points of a sweep or campaign (a grid
extended, more samples: only the new points run) and the trial budget of a tuning.
"""

from __future__ import annotations

import fcntl
import hashlib
import json
import os
import shutil
import time
from pathlib import Path

from ..errors import UsageError
from .errors import InputError

FILE = "study.json"
LOCK = ".lock"  # flock()ed while a process works on the study; the kernel drops it on exit
#: the files a study writes into its folder (what ``force`` moves aside); a folder that has
#: any of them but no study.json holds a study of unknown identity
STUDY_FILES = ("runs.sqlite", "optuna.sqlite", "sweep.csv", "campaign.md", "tune.md")


def _sha(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def _json_sha(x) -> str:
    return _sha(json.dumps(x, sort_keys=True, default=str).encode())


def identity(kind: str, prep, stop: str | None = None, spec_bytes: bytes | None = None) -> dict:
    """The parts that decide a study's results, each as a digest (``prep``: a
    :class:`.prepare.Prepared`)."""
    from .worker_run import package_version

    parts = {
        "kind": kind,
        "scenario file": _sha(prep.scenario_bytes),
        "component values": {n: _json_sha(v) for n, v in sorted(prep.components_doc.items())},
        "FMUs": dict(sorted(prep.fmus.items())),
        "variant": prep.variant,
        "--set values": list(prep.base_sets),
        "stop": stop,
        "package version": package_version(),
    }
    if spec_bytes is not None:
        parts["study file (ranges, objective, cases, seeds)"] = _sha(spec_bytes)
    return {"digest": _json_sha(parts), "parts": parts}


def differences(old: dict, new: dict) -> list[str]:
    """What differs between two identities' parts, in words."""
    a, b = old.get("parts", {}), new.get("parts", {})
    out = []
    for key in b:
        if key in ("component values", "FMUs"):
            x, y = a.get(key) or {}, b[key] or {}
            changed = sorted(n for n in set(x) | set(y) if x.get(n) != y.get(n))
            if changed:
                out.append(f"{key} of {', '.join(changed)}")
        elif a.get(key) != b[key]:
            out.append(key if key != "kind" else f"kind ({a.get(key)} -> {b[key]})")
    return out or ["its identity"]


def claim(folder: Path, ident: dict, force: bool = False) -> None:
    """Make ``folder`` this study's: write study.json in a new folder, accept the same
    identity, refuse another one (InputError, exit 2) unless ``force`` moves it aside."""
    folder = Path(folder)
    path = folder / FILE
    old = None
    if path.is_file():
        try:
            old = json.loads(path.read_text())
        except (OSError, ValueError):
            old = {"digest": None, "parts": {}}
        if old.get("digest") == ident["digest"]:
            return
        why = (f"{folder}: holds a {old.get('parts', {}).get('kind', 'study')} of another problem "
               f"(changed: {'; '.join(differences(old, ident))})")
    elif any((folder / f).exists() for f in STUDY_FILES):
        why = f"{folder}: holds a study without a {FILE} (made by an older version)"
    else:
        why = None
    if why is not None:
        if not force:
            raise InputError(f"{why}; give another --out, or --force to move it aside and "
                             "start afresh")
        aside = supersede(folder)
        print(f"--force: the previous study moved to {aside}")
    folder.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".json.part")
    tmp.write_text(json.dumps({**ident, "created": time.strftime("%Y-%m-%dT%H:%M:%SZ",
                                                                  time.gmtime())},
                              indent=1) + "\n")
    tmp.replace(path)


def supersede(folder: Path) -> Path:
    """Move everything of ``folder`` but earlier superseded studies into
    ``superseded-<UTC time>/``; return that folder."""
    aside = folder / time.strftime("superseded-%Y%m%dT%H%M%SZ", time.gmtime())
    n = 1
    while aside.exists():
        n += 1
        aside = aside.with_name(aside.name.split("+")[0] + f"+{n}")
    aside.mkdir()
    for entry in folder.iterdir():
        if entry != aside and entry.name != LOCK and not entry.name.startswith("superseded-"):
            shutil.move(str(entry), aside / entry.name)
    return aside


_held: dict[Path, int] = {}


def lock(folder: Path) -> None:
    """Take the study folder for this process, or refuse in one line (exit 2) when another
    process works on it: two writers would tell Optuna the same trial twice and interleave
    their stores. Released by :func:`unlock` or when the process ends, however it ends."""
    folder = Path(folder).resolve()
    folder.mkdir(parents=True, exist_ok=True)
    if folder in _held:
        return
    fd = os.open(folder / LOCK, os.O_RDWR | os.O_CREAT, 0o644)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        other = os.pread(fd, 32, 0).decode(errors="replace").strip() or "?"
        os.close(fd)
        raise UsageError(f"{folder}: another cosim process (pid {other}) is working on this "
                         "study; wait for it to end or stop it, then run the command again") \
            from None
    os.ftruncate(fd, 0)
    os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
    _held[folder] = fd


def unlock(folder: Path) -> None:
    fd = _held.pop(Path(folder).resolve(), None)
    if fd is not None:
        os.close(fd)


PLAN = "plan.json"


def write_plan(folder: Path, **plan) -> None:
    """What the running study means to do (``runs``, or ``trials`` of a tuning), for
    ``cosim watch`` in another terminal."""
    path = Path(folder) / PLAN
    tmp = path.with_suffix(".json.part")
    tmp.write_text(json.dumps({**plan, "pid": os.getpid(), "started": time.time()}) + "\n")
    tmp.replace(path)
