"""The HIL bench's fault matrix: ``cosim hil run`` (a subprocess) against the emulator, with the
master or the emulator killed (SIGKILL), terminated (SIGTERM) or interrupted (SIGINT), the link
cut, or 10 % loss with delay spikes. Each ends with every recorded sample up to the fault on
disk (the streamed recording after a kill -9, the final one otherwise: its time grid whole, its
last time within a small margin of the fault), the right exit code, the ``interrupted`` and
``complete`` flags, and hil.json's final state of the slave as it was. Counts, states and
data, never latencies: the margins are chunks of the stream (0.1 s) and the link watchdog
(50 ms), with room for this shared 2-core machine."""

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
from hil_helpers import alive, children_of

pytestmark = [pytest.mark.hil, pytest.mark.slow]
ROOT = Path(__file__).resolve().parents[1]
HIL = ROOT / "scenarios" / "hil" / "point_inspection.yaml"
PAPER = ROOT / "scenarios" / "paper" / "point_inspection.yaml"
VARIANT = "proposed_flow0.0"
# how far the last row on disk may be from the fault: rows are on disk as they are written,
# the HIL FMU's own step log is buffered (a few tens of ms), a signal is looked at between two
# chunks of the loop (50 ms of wall time, = simulated time in SRT), and this machine stalls
MARGIN = 0.25


@pytest.fixture(scope="module")
def built(built_fmus):
    for name in ("plant", "hil_plant", "task", "admittance", "ik", "position_controller",
                 "ft_estimator", "flow", "gauge"):
        built_fmus[name]


def start(out: Path, stop: float, *args) -> subprocess.Popen:
    """The bench in its own session, as from a terminal: a killpg reaches it alone (its
    children have their own process groups)."""
    return subprocess.Popen([sys.executable, "-m", "cosim", "hil", "run", str(HIL), "--variant",
                             VARIANT, "--set", f"scenario.stop_time={stop}", "--out", str(out),
                             "--no-progress", *map(str, args)], cwd=ROOT,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)


def streamed(run_dir: Path) -> Recording:
    meta = json.loads((run_dir / "run.json").read_text())["recording_stream"]
    return read_stream(run_dir / meta["file"], meta["columns"])


def wait_streamed(proc, run_dir: Path, seconds: float) -> float:
    """Until the stream holds rows up to `seconds` of simulated time; its last time then."""
    deadline = time.monotonic() + 90
    while time.monotonic() < deadline:
        assert proc.poll() is None, proc.communicate()[1]
        try:
            rec = streamed(run_dir)
        except (OSError, KeyError, ValueError):
            rec = None
        if rec is not None and rec.rows and rec.time[-1] >= seconds:
            return float(rec.time[-1])
        time.sleep(0.02)
    proc.kill()
    pytest.fail(f"the bench did not reach t = {seconds} s: {proc.communicate()[1]}")


def emulator_pid(proc) -> int:
    for pid in children_of(proc.pid):
        if "dcp_slave" in Path(f"/proc/{pid}/cmdline").read_bytes().decode(errors="replace"):
            return pid
    raise AssertionError("no emulator among the bench's children")


def finish(proc) -> str:
    _, err = proc.communicate(timeout=60)
    assert "Traceback" not in err, err
    return err


def reports(run_dir: Path) -> tuple[dict, dict]:
    return (json.loads((run_dir / "hil.json").read_text()),
            json.loads((run_dir / "run.json").read_text()))


def last_step_t(run_dir: Path) -> float:
    """The simulated time of the last step the HIL FMU logged (hil.steps.csv)."""
    rows = [ln.split(",") for ln in (run_dir / "hil.steps.csv").read_text().splitlines()[1:]]
    return max(float(r[1]) for r in rows if len(r) >= 9)  # later columns: the input ids


def assert_whole_grid(t: np.ndarray) -> None:
    """Rows every 1 ms from 0: none missing, none twice."""
    assert np.array_equal(t, np.arange(t.size) * 0.001)


def in_process(tmp_path: Path, stop: float) -> dict:
    proc = subprocess.run([sys.executable, "-m", "cosim", "run", str(PAPER), "--variant",
                           VARIANT, "--set", f"scenario.stop_time={stop}", "--out",
                           str(tmp_path / "ref"), "--no-progress"], cwd=ROOT,
                          capture_output=True, text=True, timeout=180)
    assert proc.returncode == 0, proc.stderr
    with np.load(tmp_path / "ref" / VARIANT / "recording.npz") as z:
        return {k: z[k] for k in z.files}


def test_kill_9_of_the_master_leaves_every_sample_exact_on_disk(built, tmp_path):
    """NRT, so that the rows over the wire are bit for bit the in-process run's."""
    out, run_dir = tmp_path / "k", tmp_path / "k" / VARIANT
    proc = start(out, 30.0, "--mode", "NRT")
    wait_streamed(proc, run_dir, 1.5)
    kids = children_of(proc.pid)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.communicate(timeout=30)
    deadline = time.monotonic() + 10  # the children follow their parent (PR_SET_PDEATHSIG)
    while any(alive(k) for k in kids) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert kids and not any(alive(k) for k in kids)
    report, info = reports(run_dir)
    assert info["complete"] is False and report["complete"] is False
    assert not (run_dir / "recording.npz").exists()
    rec = streamed(run_dir)
    assert_whole_grid(rec.time)
    # the last row is at the fault, as the last step the FMU logged tells it (its log is
    # buffered: it may be the one behind)
    assert abs(last_step_t(run_dir) - rec.time[-1]) <= MARGIN
    # (a stop time the scenario accepts: whole 10 ms steps of the flow, 2 s of metric window)
    ref = in_process(tmp_path, max(2.0, np.ceil(rec.time[-1] * 100 + 1) / 100))
    assert sorted(ref) == sorted(["time", *rec.names]) and ref["time"].size >= rec.rows
    for name in rec.names:
        assert np.array_equal(rec[name], ref[name][:rec.rows]), name
    # hil.json as it went: the HIL FMU's link counters from its outputs
    progress = report["progress"]
    assert 0 < progress["sim_time_s"] <= rec.time[-1] + MARGIN
    assert progress["link"] == {"link_lost": 0, "link_late": 0, "link_duplicate": 0,
                                "link_out_of_order": 0, "link_missed": 0}  # NRT: nothing lost


@pytest.mark.parametrize("sig,code", [(signal.SIGTERM, 143), (signal.SIGINT, 130)])
def test_a_signal_to_the_master_ends_the_run_cleanly(built, tmp_path, sig, code):
    out, run_dir = tmp_path / "s", tmp_path / "s" / VARIANT
    proc = start(out, 30.0, "--faults", "delay=0.1ms")
    t_signal = wait_streamed(proc, run_dir, 1.0)
    os.killpg(proc.pid, sig)  # SIGINT as a terminal's Ctrl-C sends it
    err = finish(proc)
    assert proc.returncode == code, err
    assert "fmi2Error" not in err and "interrupted at t = " in err
    report, info = reports(run_dir)
    assert report["interrupted"] is True and report["complete"] is True
    assert report["error"] == report["run_error"] == "interrupted"
    assert info["interrupted"] is True and info["error"] is None and info["complete"] is True
    # the slave's final state is what its emulator said when it was stopped (SIGTERM, after
    # the HIL FMU had stopped and deregistered it), not what the link last saw
    emulator = json.loads((run_dir / "emulator.json").read_text())
    assert report["slave_state"] == emulator["state"] != "RUNNING"
    assert report["children"]["emulator"]["died"] is None  # stopped by the bench
    rec = Recording.read_npz(run_dir / "recording.npz")
    assert_whole_grid(rec.time)
    assert t_signal <= rec.time[-1] == pytest.approx(info["sim_time_s"], abs=0.0015)
    assert rec.time[-1] - t_signal <= MARGIN + 0.25  # the loop ends at the next chunk
    assert not (run_dir / "recording.stream.f64").exists()
    metrics = json.loads((out / "metrics.json").read_text())
    assert set(metrics) == {VARIANT} and all(v is None for v in metrics[VARIANT].values())


@pytest.mark.parametrize("sig,how", [(signal.SIGKILL, "died: signal 9"),
                                     (signal.SIGTERM, "exited: status"),
                                     (signal.SIGINT, "exited: status")])
def test_the_emulator_ending_is_named_and_its_state_is_what_it_said(built, tmp_path, sig, how):
    out, run_dir = tmp_path / "e", tmp_path / "e" / VARIANT
    proc = start(out, 30.0)
    t_fault = wait_streamed(proc, run_dir, 1.0)
    pid = emulator_pid(proc)
    os.kill(pid, sig)
    err = finish(proc)
    assert proc.returncode == 1, err
    report, info = reports(run_dir)
    assert report["error"].startswith(f"the emulator (pid {pid}) {how}")
    assert report["run_error"] in report["error"] and f"error: {report['error']}" in err
    assert info["error"] == report["run_error"] and info["complete"] is True
    assert report["interrupted"] is False and report["complete"] is True
    summary = run_dir / "emulator.json"
    if sig == signal.SIGKILL:
        assert not summary.exists()
        assert report["slave_state"] == "unknown (the emulator exited with signal 9, no summary)"
    else:  # it wrote its summary on the way out: that is the state
        assert report["slave_state"] == json.loads(summary.read_text())["state"]
    # everything until the link was declared lost (50 ms without data) is written
    rec = Recording.read_npz(run_dir / "recording.npz")
    assert_whole_grid(rec.time)
    assert t_fault <= rec.time[-1] <= t_fault + MARGIN + 0.25
    assert rec.time[-1] == pytest.approx(info["sim_time_s"], abs=0.0015)


def test_a_cut_link_is_named_and_the_slave_is_left_in_its_safe_hold(built, tmp_path):
    out, run_dir = tmp_path / "c", tmp_path / "c" / VARIANT
    proc = start(out, 3.0, "--faults", "cut=1s")
    err = finish(proc)
    assert proc.returncode == 1, err
    report, info = reports(run_dir)
    assert report["error"].startswith("the fault relay cut the link (up at 1 s, down at 1 s")
    assert report["slave_state"] == "ERRORRESOLVED"  # the emulator's own word: the safe hold
    assert report["safe_hold"] is not None
    rec = Recording.read_npz(run_dir / "recording.npz")
    assert_whole_grid(rec.time)
    assert 1.0 <= rec.time[-1] <= 1.2 and info["complete"] is True
    # the data losses per direction are exactly the relay's data PDUs lost, cut or pending
    relay = report["relay"]
    for way in ("up", "down"):
        ours, data = report["losses"][way], relay[way]["data"]
        assert data["cut"] > 0 and relay[way]["control"]["cut"] >= 0
        assert ours["lost"] == data["lost"] + data["cut"] + data["pending"]
        assert ours["accounted"] is True


def test_loss_and_delay_spikes_complete_with_every_sample(built, tmp_path):
    out, run_dir = tmp_path / "l", tmp_path / "l" / VARIANT
    proc = start(out, 2.0, "--faults", "loss=0.1,spike=5ms@0.01", "--seed", "7")
    err = finish(proc)
    assert proc.returncode == 0, err
    report, info = reports(run_dir)
    assert report["error"] is None and report["complete"] is True and info["complete"] is True
    assert report["steps"] == 2000 and report["slave_state"] == "ALIVE"
    rec = Recording.read_npz(run_dir / "recording.npz")
    assert_whole_grid(rec.time)
    assert rec.time[-1] == pytest.approx(2.0)
    for way in ("up", "down"):
        data = report["relay"][way]["data"]
        assert data["lost"] > 50 and report["losses"][way]["accounted"] is True
    assert report["relay"]["foreign"] == 0
    machine = report["machine"]
    assert machine["steal_ms_per_s"] is not None and len(machine["load_average_end"]) == 3
