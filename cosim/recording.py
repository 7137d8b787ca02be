"""Preallocated recording of chosen variables, written as CSV and as NumPy ``.npz`` columns.

The ``.npz`` file holds one float64 array per column (``time`` plus ``component.variable``),
so ``numpy.load(path)["plant.q[1]"]`` reads one signal without parsing text.

While a run goes, :class:`RecordingStream` appends the new rows to a raw file
(``recording.stream.f64``: little-endian float64, one row after the other, the columns of
``time`` plus the recorded names, as listed in run.json's ``recording_stream``), so that a
killed process leaves every row written until its last chunk on disk;
:func:`read_stream` reads it back (a row cut short by the kill is dropped).
"""

from __future__ import annotations

import os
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


STREAM_DTYPE = "<f8"


class RecordingStream:
    """Appends the rows a recording gained since the last ``flush`` to a raw float64 file.

    Unbuffered: each flush is one write(2), so the rows are in the kernel's hands (and survive
    a kill -9 of this process) when it returns; a flush of ~100 rows costs a few microseconds,
    where formatting them as CSV would cost milliseconds inside the stepping loop."""

    def __init__(self, path: Path, recording: Recording):
        self.path = Path(path)
        self.recording = recording
        self.written = 0
        self._file = open(self.path, "wb", buffering=0)

    @property
    def columns(self) -> list[str]:
        return ["time", *self.recording.names]

    def flush(self) -> None:
        rows = self.recording.rows
        if rows > self.written:  # fewer rows (a stop condition cut them): the final files say
            self._file.write(self.recording.data[self.written:rows].astype(STREAM_DTYPE)
                             .tobytes())
            self.written = rows

    def close(self, remove: bool = False) -> None:
        if not self._file.closed:
            self._file.close()
        if remove:
            try:
                os.unlink(self.path)
            except FileNotFoundError:
                pass


def read_stream(path: Path, columns: list[str]) -> Recording:
    """A streamed recording's whole rows as a Recording (columns: run.json's list, time first)."""
    width = len(columns)
    raw = np.fromfile(path, dtype=STREAM_DTYPE)
    rows = raw.size // width
    rec = Recording(list(columns[1:]), rows)
    rec.data[:rows] = raw[: rows * width].reshape(rows, width)
    rec.rows = rows
    return rec
