"""A recorded run as arrays: ``recording.npz`` of ``cosim run`` / ``cosim hil run`` (one array
per column, ``time`` first) or a CSV with a header row (a ``time`` column in s and one column
per signal, as a real robot's logger writes it; the identification file maps the names)."""

from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..studies.errors import InputError


@dataclass
class Log:
    path: Path
    time: np.ndarray                 # s
    columns: dict[str, np.ndarray]   # name -> samples at ``time``

    def column(self, name: str, size: int | None, where: str) -> np.ndarray:
        """Samples x elements of a column: ``name`` itself, or ``name[1]``..``name[size]``."""
        if name in self.columns and (size in (None, 1)):
            return self.columns[name][:, None]
        names = [f"{name}[{i + 1}]" for i in range(size or 0)]
        missing = [n for n in names if n not in self.columns]
        if size is None or missing:
            from ..scenario.problems import suggest

            shown = (missing or [name])[0]
            raise InputError(f"{where}: log {self.path} has no column {shown!r}"
                             f"{suggest(shown, self.columns)}")
        return np.stack([self.columns[n] for n in names], axis=1)


def read_log(path: Path) -> Log:
    path = Path(path)
    if path.suffix == ".npz":
        try:
            with np.load(path) as z:
                cols = {k: np.asarray(z[k], dtype=float) for k in z.files}
        except (OSError, ValueError) as e:
            raise InputError(f"{path}: cannot read the recording ({e})") from None
    else:
        try:
            with open(path, newline="", encoding="utf-8") as f:
                rows = list(csv.reader(f))
        except OSError as e:
            raise InputError(f"{path}: cannot read the log ({e.strerror})") from None
        if len(rows) < 2:
            raise InputError(f"{path}:1:1: expected a header row and samples")
        header = [h.strip() for h in rows[0]]
        try:
            data = np.array([[float(x) for x in r] for r in rows[1:] if r], dtype=float)
        except ValueError as e:
            raise InputError(f"{path}: a sample is not a number ({e})") from None
        if data.ndim != 2 or data.shape[1] != len(header):
            raise InputError(f"{path}: every row must have {len(header)} numbers")
        cols = {h: data[:, i] for i, h in enumerate(header)}
    if "time" not in cols:
        raise InputError(f"{path}: no 'time' column (s)")
    time = cols.pop("time")
    if time.size < 2 or not np.all(np.diff(time) > 0):
        raise InputError(f"{path}: 'time' must increase, with at least two samples")
    return Log(path, time, cols)
