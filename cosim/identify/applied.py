"""What the plant was actually stepped with on the HIL bench, tick by tick, from the records
``cosim hil run`` writes next to the recording.

In soft real time the emulator steps the plant on its own clock and takes the newest input
that has arrived: at a deadline miss a tick applies an older input (held) or skips one, and
the master takes the outputs of a later tick (shifted) or keeps the last ones (held). A
replay of the rows as the master sent them then differs from the bench in bursts. Two
records say what happened:

- ``emulator_timing.csv``: per tick ``stepped``, ``input_seq`` (the master's data sequence id
  of the input applied, -1 none or the safe hold) and ``output_seq`` (the id of the outputs
  it published, -1 none);
- ``hil.steps.csv``: per master step ``t_s``, ``position`` (the id of the outputs the step
  took, -1 held) and ``input_seq`` (the id of the inputs it sent).

From them a :class:`Schedule`: the row whose inputs each tick applied, and the tick whose
outputs each row holds. Ids sent before the first step (initialization) carry the first
row's values. Logs without these columns (older runs, a real robot's CSV) have no schedule:
the replay then feeds the rows as sent, and says so.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..studies.errors import InputError

TIMING = "emulator_timing.csv"
STEPS = "hil.steps.csv"


@dataclass
class Schedule:
    rows: np.ndarray      # per tick, in order: the log row whose inputs the plant stepped with
    ticks: np.ndarray     # per log row: the tick whose outputs it holds (-1: the initial ones)
    held_inputs: int      # ticks that applied the previous tick's input again
    skipped_inputs: int   # rows whose inputs no tick applied
    shifted_rows: int     # rows not holding the tick after the previous row's

    def clean_windows(self, width: int = 4) -> np.ndarray:
        """Per run of ``width`` consecutive rows (the k-th: rows k..k+width-1), whether the
        link left it alone: each row holds the tick after the previous row's, and each of
        those ticks applied the input after the previous tick's. The noise estimate's third
        differences use only these (a held or shifted row is the link's, not the sensor's)."""
        ticks = self.ticks
        ok_tick = np.zeros(self.rows.size, dtype=bool)
        ok_tick[1:] = np.diff(self.rows) == 1
        ok_row = np.zeros(ticks.size, dtype=bool)
        ok_row[1:] = (ticks[1:] == ticks[:-1] + 1) & (ticks[1:] >= 1)
        ok_row[1:] &= ok_tick[np.clip(ticks[1:], 0, self.rows.size - 1)]
        n = ticks.size - width + 1
        if n <= 0:
            return np.zeros(0, dtype=bool)
        # every row after the window's first must be clean
        good = np.ones(n, dtype=bool)
        for k in range(1, width):
            good &= ok_row[k:k + n]
        return good

    def summary(self) -> str:
        return (f"replayed the inputs the emulator applied, tick by tick ({self.rows.size} "
                f"ticks: {self.held_inputs} held an input, {self.skipped_inputs} rows' inputs "
                f"never applied, {self.shifted_rows} rows from a shifted or held tick)")


def _table(path: Path, need: list[str]) -> dict[str, np.ndarray] | str:
    """The named numeric columns of a CSV with a header, or why not (a reason to fall back)."""
    try:
        lines = path.read_text().splitlines()
    except OSError:
        return f"no {path.name}"
    if not lines:
        return f"{path.name} is empty"
    header = lines[0].split(",")
    missing = [c for c in need if c not in header]
    if missing:
        return f"{path.name} has no column {missing[0]!r} (a log of an older bench)"
    idx = [header.index(c) for c in need]
    rows = [ln.split(",") for ln in lines[1:]]
    rows = [r for r in rows if len(r) == len(header)]  # a row cut short by a kill: dropped
    try:
        data = np.array([[float(r[i]) for i in idx] for r in rows], dtype=float)
    except ValueError as e:
        raise InputError(f"{path}: a value is not a number ({e})") from None
    data = data.reshape(-1, len(need))
    return {c: data[:, k] for k, c in enumerate(need)}


def read_schedule(folder: Path, time: np.ndarray, step: float) -> tuple[Schedule | None, str]:
    """The schedule of the run recorded in ``folder`` with rows at ``time`` (s, one per
    ``step``), or None and why (the replay then feeds the rows as sent)."""
    ticks = _table(folder / TIMING, ["stepped", "input_seq", "output_seq"])
    if isinstance(ticks, str):
        return None, ticks
    steps = _table(folder / STEPS, ["t_s", "position", "held", "input_seq"])
    if isinstance(steps, str):
        return None, steps
    where = f"{folder / TIMING} with {folder / STEPS}"
    stepped = ticks["stepped"] > 0
    in_seq, out_seq = ticks["input_seq"][stepped], ticks["output_seq"][stepped]
    if in_seq.size == 0 or steps["t_s"].size == 0:
        return None, f"{TIMING} has no stepped tick (an NRT run: the rows are what was applied)"
    # the safe hold steps with the hold values and publishes nothing: the run ends before it
    hold = np.flatnonzero(in_seq < 0)
    if hold.size:
        in_seq, out_seq = in_seq[:hold[0]], out_seq[:hold[0]]
    n = time.size
    row_of_step = np.rint((steps["t_s"] - time[0]) / step).astype(np.int64)
    if np.any(row_of_step < 0) or np.any(row_of_step >= n) or np.any(np.diff(row_of_step) != 1):
        raise InputError(f"{where}: the steps' times do not match the recording's rows")
    first_seq = int(steps["input_seq"][0])
    sent = steps["input_seq"].astype(np.int64)
    if np.any(np.diff(sent) != 1):
        raise InputError(f"{where}: the steps' input_seq are not consecutive")
    # a row's outputs: those of the tick that published the id the step took
    tick_of_out = {int(o): j for j, o in enumerate(out_seq) if o >= 0}
    row_ticks = np.full(n, -1, dtype=np.int64)
    for r, pos, held in zip(row_of_step, steps["position"], steps["held"]):
        if r + 1 >= n:
            break
        if held > 0 or pos < 0:
            row_ticks[r + 1] = row_ticks[r]
            continue
        j = tick_of_out.get(int(pos))
        if j is None:
            raise InputError(f"{where}: the step at t = {time[r]:.6g} s took outputs "
                             f"{int(pos)}, which no tick published")
        row_ticks[r + 1] = j
    last = int(row_ticks.max())
    if last < 0:
        return None, f"{STEPS} took no outputs of a stepped tick"
    # the ticks up to the last one a row holds (later ones: a run cut short, not recorded);
    # a tick's id -> the row sent with it (ids before the first step: initialization, row 0)
    k = in_seq[:last + 1].astype(np.int64) - first_seq
    if np.any(k >= sent.size):
        raise InputError(f"{where}: a tick applied an input id no step sent")
    rows = np.where(k < 0, row_of_step[0], row_of_step[np.maximum(k, 0)])
    d = np.diff(rows)
    # from the second row that took outputs on, each should hold the tick after the previous
    taken = row_ticks[1:] >= 0
    shifted = (row_ticks[2:] != row_ticks[1:-1] + 1) & taken[1:] & taken[:-1]
    return Schedule(rows=rows, ticks=row_ticks, held_inputs=int(np.sum(d == 0)),
                    skipped_inputs=int(np.sum(np.maximum(d - 1, 0))),
                    shifted_rows=int(np.sum(shifted))), ""
