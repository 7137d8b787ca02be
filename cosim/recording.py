"""Preallocated recording of chosen variables, written as CSV and as NumPy ``.npz`` columns.

The ``.npz`` file holds one float64 array per column (``time`` plus ``component.variable``),
so ``numpy.load(path)["plant.q[1]"]`` reads one signal without parsing text.

While a run goes, the recording can live in a file instead of memory (``backing``: a shared
memory map of ``recording.stream.f64``, little-endian float64, one row after the other, the
columns of ``time`` plus the recorded names as run.json's ``recording_stream`` lists them,
unwritten rows NaN). The stepping loops write the rows straight into the page cache, with no
copy and no system call, so that a killed process leaves every row it had written on disk;
:func:`read_stream` reads them back (the last one, which a kill may have cut short, dropped).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np


class Recording:
    """Rows are record instants; columns ``time`` then each recorded variable."""

    def __init__(self, names: list[str], n_rows: int, backing: Path | None = None):
        self.names = list(names)
        shape = (max(n_rows, 1), len(names) + 1)
        self.backing = Path(backing) if backing is not None else None
        if self.backing is None:
            self.data = np.full(shape, np.nan)
        else:  # the rows are in the page cache as they are written: a kill -9 keeps them
            self.data = np.memmap(self.backing, dtype=STREAM_DTYPE, mode="w+", shape=shape)
            self.data[:] = np.nan
        self.rows = 0
        self._index = {n: i + 1 for i, n in enumerate(self.names)}

    def detach(self) -> None:
        """The rows into memory and the backing file removed (the run's final files hold
        them now)."""
        if self.backing is None:
            return
        mapped, self.data = self.data, np.array(self.data)
        del mapped
        self.backing.unlink(missing_ok=True)
        self.backing = None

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


STREAM_DTYPE = "<f8"


def read_stream(path: Path, columns: list[str]) -> Recording:
    """The rows a killed run left in its file-backed recording (columns: run.json's list, time
    first): every row whose time was written, but the last one, which the kill may have cut
    short (rows are written time first)."""
    width = len(columns)
    raw = np.fromfile(path, dtype=STREAM_DTYPE)
    table = raw[: raw.size // width * width].reshape(-1, width)
    written = int(np.argmax(np.isnan(table[:, 0]))) if np.isnan(table[:, 0]).any() \
        else table.shape[0]
    rows = max(written - 1, 0)
    rec = Recording(list(columns[1:]), rows)
    rec.data[:rows] = table[:rows]
    rec.rows = rows
    return rec
