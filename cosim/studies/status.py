"""``cosim status FOLDER`` (``--follow``): a running (or finished) study seen from another
runs (or trials) are done of the planned ones, by status, at what rate, and whether a process
is still working on it. Reads the study's files only (the store in read-only mode)."""

from __future__ import annotations

import json
import os
import sqlite3
import time
from pathlib import Path

from ..errors import UsageError
from .identity import PLAN


def _alive(pid) -> bool:
    try:
        os.kill(int(pid), 0)
    except (OSError, TypeError, ValueError):
        return False
    return True


def status(folder: Path) -> dict:
    """Counts of the study in ``folder`` now."""
    folder = Path(folder)
    db = folder / "runs.sqlite"
    if not db.is_file():
        raise UsageError(f"{folder}: no runs.sqlite (expected the folder of a cosim sweep or "
                         "cosim tune; it appears when the first run is stored)")
    plan = json.loads((folder / PLAN).read_text()) if (folder / PLAN).is_file() else {}
    with sqlite3.connect(f"file:{db}?mode=ro", uri=True, timeout=30) as c:
        by_status = dict(c.execute("SELECT status, COUNT(*) FROM runs GROUP BY status"))
        first_last = c.execute("SELECT MIN(finished_at), MAX(finished_at) FROM runs "
                               "WHERE finished_at >= ?", (plan.get("started", 0),)).fetchone()
    out = {"runs": sum(by_status.values()), "by_status": by_status, "plan": plan,
           "running": _alive(plan.get("pid")) if plan else False}
    if first_last and first_last[0] is not None and plan.get("started"):
        elapsed = max(first_last[1] - plan["started"], 1e-9)
        with sqlite3.connect(f"file:{db}?mode=ro", uri=True, timeout=30) as c:
            since = c.execute("SELECT COUNT(*) FROM runs WHERE finished_at >= ?",
                              (plan["started"],)).fetchone()[0]
        out["rate_per_min"] = 60.0 * since / elapsed
    if (folder / "optuna.sqlite").is_file():
        with sqlite3.connect(f"file:{folder / 'optuna.sqlite'}?mode=ro", uri=True,
                             timeout=30) as c:
            out["trials"] = dict(c.execute("SELECT state, COUNT(*) FROM trials GROUP BY state"))
    return out


def describe(s: dict) -> str:
    """One line of a study's status."""
    plan = s["plan"]
    parts = []
    if "trials" in s:
        done = sum(v for k, v in s["trials"].items() if k in ("COMPLETE", "FAIL", "PRUNED"))
        parts.append(f"trials {done}" + (f" of {plan['trials']}" if plan.get("trials") else "")
                     + f" ({', '.join(f'{k.lower()} {v}' for k, v in sorted(s['trials'].items()))})")
    total = plan.get("runs")
    parts.append(f"runs stored {s['runs']}" + (f" of {total}" if total else "") + " ("
                 + ", ".join(f"{k} {v}" for k, v in sorted(s["by_status"].items())) + ")")
    if s.get("rate_per_min"):
        parts.append(f"{s['rate_per_min']:.1f} runs/min")
        left = (total - s["runs"]) if total else None
        if left and left > 0 and s["running"]:
            parts.append(f"about {left / s['rate_per_min']:.1f} min to go")
    parts.append("running (pid %s)" % plan["pid"] if s["running"] else "no process on it")
    return "; ".join(parts)


def watch(folder: Path, every: float = 2.0, once: bool = False, out=print) -> int:
    """Print the status line every ``every`` s until no process works on the study."""
    while True:
        s = status(folder)
        out(time.strftime("%H:%M:%S ") + describe(s))
        if once or not s["running"]:
            return 0
        time.sleep(every)
