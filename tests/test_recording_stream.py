"""The recording streamed to disk while a run steps (cosim/recording.py, cosim/runner.py): the
rows a kill -9 leaves are the rows the run had recorded, exactly, up to its last chunk; a run
that ends in any other way writes its final files and removes the stream; SIGTERM and SIGINT
of ``cosim run`` end the run between two chunks with 143 / 130 and its results written."""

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

from cosim.recording import Recording, RecordingStream, read_stream
from cosim.runner import STREAM_FILE, STREAM_INTERVAL_S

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


def test_the_stream_holds_every_flushed_row_and_drops_a_torn_one(tmp_path):
    rec = Recording(["a", "b"], 10)
    stream = RecordingStream(tmp_path / "s.f64", rec)
    for k in range(7):
        rec.data[k] = [k * 0.001, k, -k]
        rec.rows = k + 1
        if k in (2, 6):
            stream.flush()
    stream.flush()  # nothing new: nothing written twice
    stream.close()
    with open(tmp_path / "s.f64", "ab") as f:  # a row cut short by a kill
        f.write(np.float64(1.0).tobytes())
    back = read_stream(tmp_path / "s.f64", stream.columns)
    assert back.rows == 7 and back.names == ["a", "b"]
    assert np.array_equal(back.data[:7], rec.data[:7])


def _paced_run(tmp_path: Path, out: Path) -> subprocess.Popen:
    (tmp_path / "paced.yaml").write_text(PACED)
    return subprocess.Popen([sys.executable, "-m", "cosim", "run", str(tmp_path / "paced.yaml"),
                             "--out", str(out), "--no-progress"], cwd=ROOT,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _wait_for_rows(path: Path, rows: int, width: int, proc) -> None:
    deadline = time.monotonic() + 60
    while not path.exists() or path.stat().st_size < rows * width * 8:
        assert proc.poll() is None and time.monotonic() < deadline, proc.stderr.read()
        time.sleep(0.02)


def test_kill_9_of_cosim_run_leaves_the_rows_until_its_last_chunk(built_fmus, tmp_path):
    built_fmus["msd_plant"]
    out = tmp_path / "o"
    proc = _paced_run(tmp_path, out)
    stream = out / STREAM_FILE
    _wait_for_rows(stream, 1500, 3, proc)
    status = json.loads((out / "run.json").read_text())
    assert status["complete"] is False and status["scenario"] == "paced"
    meta = status["recording_stream"]
    assert meta == {"file": STREAM_FILE, "dtype": "<f8", "interval_s": STREAM_INTERVAL_S,
                    "columns": ["time", "plant.pos", "plant.vel"]}
    time.sleep(0.5)
    os.kill(proc.pid, signal.SIGKILL)
    proc.communicate(timeout=30)
    got = read_stream(stream, meta["columns"])
    t_last = got.time[-1]
    assert got.rows >= 2000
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
    _wait_for_rows(out / STREAM_FILE, 500, 3, proc)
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
