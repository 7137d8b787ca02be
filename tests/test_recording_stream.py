"""The recording on disk while a run steps (cosim/recording.py, cosim/run_files.py): the rows a
kill -9 leaves are the rows the run had recorded, exactly, up to the kill; a run that ends in
any other way writes its final files and removes the file; SIGTERM and SIGINT of ``cosim run``
end the run between two chunks with 143 / 130 and its results written."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from cosim.recording import Recording, read_stream
from cosim.run_files import STREAM_FILE

ROOT = Path(__file__).resolve().parents[1]
# paced in real time, long enough to be killed in the middle; recorded every step
PACED = """\
name: paced
stop_time: 60.0
step: 0.001
realtime: true
components:
  plant: {fmu: msd_plant, parameters: {F: 1.0}}
record: {variables: [plant.pos, plant.vel]}
metrics:
  final: {type: final, signal: plant.pos}
"""


def test_a_file_backed_recording_leaves_its_rows_on_disk_and_a_torn_one_is_dropped(tmp_path):
    path = tmp_path / "s.f64"
    rec = Recording(["a", "b"], 10, backing=path)
    columns = ["time", "a", "b"]
    for k in range(7):  # as the loops write a row: its time first
        rec.data[k] = [k * 0.001, k, -k]
        rec.rows = k + 1
    # what another process (or this one after a kill) finds in the file, without a flush
    back = read_stream(path, columns)
    assert back.rows == 6 and back.names == ["a", "b"]  # the last one may be cut short
    assert np.array_equal(back.data[:6], rec.data[:6])
    rec.data[7, 0] = 0.007  # a kill after the time of row 7, before its values
    assert np.array_equal(read_stream(path, columns).data[:7], rec.data[:7])
    expected = rec.data[:7].copy()
    rec.detach()
    assert not path.exists() and np.array_equal(rec.data[:7], expected)


def _paced_run(tmp_path: Path, out: Path) -> subprocess.Popen:
    (tmp_path / "paced.yaml").write_text(PACED)
    return subprocess.Popen([sys.executable, "-m", "cosim", "run", str(tmp_path / "paced.yaml"),
                             "--out", str(out), "--no-progress"], cwd=ROOT,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _wait_for_rows(out: Path, rows: int, proc) -> Recording:
    """Until the run's file-backed recording holds `rows` rows; what it holds then."""
    deadline = time.monotonic() + 60
    while True:
        assert proc.poll() is None and time.monotonic() < deadline, proc.stderr.read()
        try:
            meta = json.loads((out / "run.json").read_text())["recording_stream"]
            got = read_stream(out / meta["file"], meta["columns"])
        except (OSError, KeyError, ValueError):
            got = None
        if got is not None and got.rows >= rows:
            return got
        time.sleep(0.02)


@pytest.mark.slow
def test_kill_9_of_cosim_run_leaves_the_rows_until_its_last_chunk(built_fmus, tmp_path):
    built_fmus["msd_plant"]
    out = tmp_path / "o"
    proc = _paced_run(tmp_path, out)
    stream = out / STREAM_FILE
    seen = _wait_for_rows(out, 1500, proc)
    status = json.loads((out / "run.json").read_text())
    assert status["complete"] is False and status["scenario"] == "paced"
    meta = status["recording_stream"]
    assert meta == {"file": STREAM_FILE, "dtype": "<f8", "rows": 60002,
                    "columns": ["time", "plant.pos", "plant.vel"]}
    time.sleep(0.5)
    os.kill(proc.pid, signal.SIGKILL)
    proc.communicate(timeout=30)
    got = read_stream(stream, meta["columns"])
    t_last = got.time[-1]
    assert got.rows >= seen.rows + 400  # rows went on being written until the kill
    # rows every 1 ms from 0 (the grid t_k = k h), none missing, none twice
    assert np.array_equal(got.time, np.arange(got.rows) * 0.001)
    # exact: the same rows as the same scenario run to that time unpaced, bit for bit
    (tmp_path / "ref.yaml").write_text(PACED.replace("stop_time: 60.0", f"stop_time: {t_last}")
                                       .replace("realtime: true\n", ""))
    ref_out = tmp_path / "ref"
    done = subprocess.run([sys.executable, "-m", "cosim", "run", str(tmp_path / "ref.yaml"),
                           "--out", str(ref_out), "--no-progress"], cwd=ROOT,
                          capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    ref = Recording.read_npz(ref_out / "recording.npz")
    assert ref.rows == got.rows
    assert np.array_equal(ref.data[:ref.rows], got.data[:got.rows])
    assert json.loads((out / "run.json").read_text())["complete"] is False  # never finished
    assert not (out / "recording.csv").exists()


@pytest.mark.parametrize("sig,code", [(signal.SIGTERM, 143), (signal.SIGINT, 130)])
def test_a_signal_ends_cosim_run_between_chunks_with_its_results(built_fmus, tmp_path, sig,
                                                                 code):
    built_fmus["msd_plant"]
    out = tmp_path / "o"
    proc = _paced_run(tmp_path, out)
    _wait_for_rows(out, 500, proc)
    os.kill(proc.pid, sig)
    _, err = proc.communicate(timeout=30)
    assert proc.returncode == code, err
    assert "Traceback" not in err and "interrupted at t = " in err
    info = json.loads((out / "run.json").read_text())
    assert info["complete"] is True and info["interrupted"] is True and info["error"] is None
    assert "recording_stream" not in info and not (out / STREAM_FILE).exists()
    rec = Recording.read_npz(out / "recording.npz")
    assert rec.time[-1] == pytest.approx(info["sim_time_s"], abs=0.0015)
    assert np.array_equal(rec.time, np.arange(rec.rows) * 0.001)
    assert json.loads((out / "metrics.json").read_text()) == {"final": None}  # not finished
