"""The results store of a study: one SQLite database in the study's folder, one row per run.

A row is written (and committed) as soon as its run finishes, so a study killed with
``kill -9`` loses at most the runs in flight, and running the same command again skips every
run whose key is already stored. The key hashes what decides a run's result: the scenario
file's bytes, the parsed values of every component (which covers ``parameters_file``s), the
FMUs' SHA-256, the variant and the ``--set`` values (:func:`run_key`). sweep.csv and the
plots are exported from here, never from memory.
"""

from __future__ import annotations

import csv
import hashlib
import json
import math
import sqlite3
import time
from dataclasses import dataclass
from pathlib import Path

SCHEMA = """
CREATE TABLE IF NOT EXISTS runs (
    key TEXT PRIMARY KEY,        -- sha256 of what decides the result (run_key)
    study TEXT NOT NULL,         -- 'sweep', 'tune', 'validation', ...
    label TEXT NOT NULL,         -- point0007, trial12/flow0.5-seed3, ...
    position INTEGER,            -- order of the run in its study (for sweep.csv)
    variant TEXT,
    sets TEXT NOT NULL,          -- JSON list of every --set of the run
    params TEXT NOT NULL,        -- JSON object: the swept/tuned values of this run
    metrics TEXT,                -- JSON object; null metrics are null, never 0
    status TEXT NOT NULL,        -- ok | failed | stopped
    error TEXT,
    ended_by TEXT,
    wall_time_s REAL,            -- the whole run on its worker
    loop_time_s REAL,            -- the master's stepping loop alone
    real_time_factor REAL,
    worker TEXT,
    version TEXT,                -- package version that made the row
    finished_at REAL             -- Unix time
);
"""


def _json(x) -> str:
    return json.dumps(x, sort_keys=True, allow_nan=True)


def run_key(scenario_bytes: bytes, components: dict, fmu_hashes: dict[str, str],
            variant: str | None, sets: list[str], extra: str = "") -> str:
    """sha256 over everything that decides a run's result."""
    h = hashlib.sha256()
    h.update(scenario_bytes)
    for part in (_json(components), _json(sorted(fmu_hashes.items())), _json(variant),
                 _json(list(sets)), extra):
        h.update(b"\0")
        h.update(part.encode())
    return h.hexdigest()


@dataclass
class RunRow:
    key: str
    study: str
    label: str
    position: int | None
    variant: str | None
    sets: list[str]
    params: dict
    metrics: dict | None
    status: str
    error: str | None = None
    ended_by: str | None = None
    wall_time_s: float | None = None
    loop_time_s: float | None = None
    real_time_factor: float | None = None
    worker: str | None = None
    version: str | None = None
    finished_at: float | None = None


class Store:
    """The runs table of one study folder (``runs.sqlite``)."""

    FILE = "runs.sqlite"

    def __init__(self, folder: Path):
        folder = Path(folder)
        folder.mkdir(parents=True, exist_ok=True)
        self.path = folder / self.FILE
        self.db = sqlite3.connect(self.path, timeout=30.0)
        # WAL: a reader (export, a second terminal) never blocks the writer; synchronous=NORMAL
        # in WAL mode keeps every committed row through a process kill
        self.db.execute("PRAGMA journal_mode=WAL")
        self.db.execute("PRAGMA synchronous=NORMAL")
        self.db.executescript(SCHEMA)
        self.db.commit()

    def close(self) -> None:
        self.db.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def done_keys(self) -> set[str]:
        return {k for (k,) in self.db.execute("SELECT key FROM runs")}

    def get(self, key: str) -> RunRow | None:
        cur = self.db.execute("SELECT * FROM runs WHERE key = ?", (key,))
        row = cur.fetchone()
        return self._row(cur, row) if row else None

    def put(self, row: RunRow) -> None:
        if row.finished_at is None:
            row.finished_at = time.time()
        self.db.execute(
            "INSERT OR REPLACE INTO runs VALUES (?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?)",
            (row.key, row.study, row.label, row.position, row.variant, _json(row.sets),
             _json(row.params), None if row.metrics is None else _json(row.metrics),
             row.status, row.error, row.ended_by, row.wall_time_s, row.loop_time_s,
             row.real_time_factor, row.worker, row.version, row.finished_at))
        self.db.commit()

    def rows(self, study: str | None = None) -> list[RunRow]:
        q = "SELECT * FROM runs" + (" WHERE study = ?" if study else "") + \
            " ORDER BY position, label"
        cur = self.db.execute(q, (study,) if study else ())
        return [self._row(cur, r) for r in cur.fetchall()]

    @staticmethod
    def _row(cur, r) -> RunRow:
        d = dict(zip([c[0] for c in cur.description], r))
        for k in ("sets", "params"):
            d[k] = json.loads(d[k])
        d["metrics"] = None if d["metrics"] is None else json.loads(d["metrics"])
        return RunRow(**d)

    def export_csv(self, path: Path, entries: list[tuple[str, str, dict]],
                   param_names: list[str]) -> list[tuple[str, RunRow | None]]:
        """sweep.csv: one row per (label, key, params) of ``entries``, in that order, with the
        stored result of each (a run not in the store yet: status 'not run')."""
        rows = [(label, self.get(key), params) for label, key, params in entries]
        metric_names = sorted({m for _, r, _ in rows if r for m in (r.metrics or {})})
        tmp = Path(path).with_suffix(".csv.part")
        with open(tmp, "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(["point", *param_names, *metric_names, "status", "real_time_factor",
                        "wall_time_s", "worker", "error"])
            for label, r, params in rows:
                m = (r.metrics or {}) if r else {}
                w.writerow([label, *[_cell(params.get(k)) for k in param_names],
                            *[_cell(m.get(n)) for n in metric_names],
                            r.status if r else "not run",
                            _cell(r.real_time_factor) if r else "",
                            _cell(r.wall_time_s) if r else "", (r.worker or "") if r else "",
                            ((r.error or "") + (f" ({r.ended_by})" if r.ended_by else ""))
                            if r else ""])
        tmp.replace(path)
        return [(label, r) for label, r, _ in rows]


def _cell(v):
    """A CSV cell: numbers as Python writes them, vectors as YAML-style lists, None empty."""
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return ""
    if isinstance(v, list):
        return "[" + ", ".join(str(_cell(x)) for x in v) + "]"
    return v
