"""Preallocated recording of chosen variables, written as CSV and as NumPy ``.npz`` columns.

The ``.npz`` file holds one float64 array per column (``time`` plus ``component.variable``),
so ``numpy.load(path)["plant.q[1]"]`` reads one signal without parsing text.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np


class Recording:
    """Rows are record instants; columns ``time`` then each recorded variable."""

    def __init__(self, names: list[str], n_rows: int):
        self.names = list(names)
        self.data = np.full((max(n_rows, 1), len(names) + 1), np.nan)
        self.rows = 0
        self._index = {n: i + 1 for i, n in enumerate(self.names)}

    @property
    def time(self) -> np.ndarray:
        return self.data[: self.rows, 0]

    def __getitem__(self, name: str) -> np.ndarray:
        return self.data[: self.rows, self._index[name]]

    def __contains__(self, name: str) -> bool:
        return name in self._index

    def write_csv(self, path: Path) -> None:
        header = ",".join(["time"] + self.names)
        np.savetxt(path, self.data[: self.rows], delimiter=",", header=header, comments="",
                   fmt="%.17g")

    def write_npz(self, path: Path) -> None:
        cols = {"time": self.time.copy()}
        cols.update({n: self[n].copy() for n in self.names})
        np.savez(path, **cols)

    @classmethod
    def read_npz(cls, path: Path) -> "Recording":
        with np.load(path) as z:
            names = [n for n in z.files if n != "time"]
            rec = cls(names, len(z["time"]))
            rec.data[:, 0] = z["time"]
            for n in names:
                rec.data[:, rec._index[n]] = z[n]
            rec.rows = len(z["time"])
        return rec
