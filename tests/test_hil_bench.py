"""``cosim hil run`` end to end on loopback: the paper's point inspection with hil_plant against
the emulator serving plant.fmu. Checked are counts, states and data, never latencies (this is
a shared 2-core machine): NRT over the wire equals the in-process run bit for bit; SRT stays
within a stated tolerance of it; with loss and spikes the run completes and the report's counts
are the relay's; a link cut ends the run naming the component and the time, with the emulator
in safe hold within the watchdog time and everything recorded until then written; bad setups
are one line each; the children never outlive the command."""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

from hardware import dcpx
from libdcp_master import DcpMaster
from hil_helpers import alive, children_of, serving

pytestmark = [pytest.mark.hil, pytest.mark.slow]
ROOT = Path(__file__).resolve().parents[1]
HIL = ROOT / "scenarios" / "hil" / "point_inspection.yaml"
PAPER = ROOT / "scenarios" / "paper" / "point_inspection.yaml"
VARIANT = "proposed_flow0.0"


def cosim(*args, timeout=180) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "cosim", *map(str, args)], capture_output=True,
                          text=True, timeout=timeout, cwd=ROOT)


def bench(out: Path, stop: float, *args) -> tuple[subprocess.CompletedProcess, Path, dict]:
    proc = cosim("hil", "run", HIL, "--variant", VARIANT, "--set", f"scenario.stop_time={stop}",
                 "--out", out, "--no-progress", *args)
    run_dir = out / VARIANT
    report = json.loads((run_dir / "hil.json").read_text()) if (run_dir / "hil.json").exists() \
        else None
    return proc, run_dir, report


@pytest.fixture(scope="module")
def built(built_fmus):
    for name in ("plant", "hil_plant", "task", "admittance", "ik", "position_controller",
                 "ft_estimator", "flow", "gauge"):
        built_fmus[name]


def in_process(tmp_path: Path, stop: float, *args) -> tuple[dict, dict]:
    proc = cosim("run", PAPER, "--variant", VARIANT, "--set", f"scenario.stop_time={stop}",
                 "--out", tmp_path / "ref", "--no-progress", *args)
    assert proc.returncode == 0, proc.stderr
    rec = np.load(tmp_path / "ref" / VARIANT / "recording.npz")
    return {k: rec[k] for k in rec.files}, json.loads((tmp_path / "ref" / "metrics.json")
                                                      .read_text())[VARIANT]


def test_the_hil_scenario_is_the_papers_with_hil_plant_for_plant():
    paper, hil = yaml.safe_load(PAPER.read_text()), yaml.safe_load(HIL.read_text())
    assert hil["components"]["plant"]["fmu"] == "hil_plant"
    assert hil["components"]["est"]["parameters_file"] == "../paper/calibration/gamma_flow0.0.yaml"
    for doc in (paper, hil):
        doc.pop("name"), doc.pop("description")
        doc["components"]["plant"].pop("fmu")
        doc["components"]["est"].pop("parameters_file")
    assert hil == paper


def test_nrt_over_the_wire_equals_the_in_process_run_bit_for_bit(built, tmp_path):
    ref, ref_metrics = in_process(tmp_path, 4.0)
    proc, run_dir, report = bench(tmp_path / "nrt", 4.0, "--mode", "NRT")
    assert proc.returncode == 0, proc.stderr
    rec = np.load(run_dir / "recording.npz")
    assert sorted(rec.files) == sorted(ref)
    for k in ref:
        assert np.array_equal(rec[k], ref[k]), k
    assert json.loads((tmp_path / "nrt" / "metrics.json").read_text())[VARIANT] == ref_metrics
    assert report["mode"] == "NRT" and report["steps"] == 4000
    assert report["deadline_misses"]["steps"] == 0 and report["losses"]["down"]["lost"] == 0
    assert (run_dir / "hil.png").stat().st_size > 0
    assert report["still"] == "replay.png" and (run_dir / "replay.png").stat().st_size > 0


def test_the_authenticated_mode_runs_the_bench_bit_for_bit(built, tmp_path):
    """--key-file: the emulator and the HIL FMU share the key, every PDU carries its MAC,
    and the NRT run is still the in-process one."""
    ref, _ = in_process(tmp_path, 2.5)
    key = tmp_path / "link.key"
    key.write_bytes(bytes(range(32)))
    proc, run_dir, report = bench(tmp_path / "keyed", 2.5, "--mode", "NRT", "--key-file", key)
    assert proc.returncode == 0, proc.stderr
    rec = np.load(run_dir / "recording.npz")
    assert all(np.array_equal(rec[k], ref[k]) for k in ref)
    summary = json.loads((run_dir / "emulator.json").read_text())
    assert summary["authenticated"] is True and report["emulator"]["authenticated"] is True
    assert summary["counters"]["auth_rejected"] == 0 and summary["counters"]["auth_replayed"] == 0


def test_srt_without_faults_is_within_tolerance_of_the_in_process_run(built, tmp_path):
    """Tolerance: the SRT run's inputs reach the slave one step late whenever the machine
    delays the master past a tick (counted as stale_input_ticks); the probe's contact is made
    at about 2.5 s. Stated bounds: peak force within 1.5 N, steady-state force error within
    0.5 N, settling time within 0.25 s, contact losses within one of the in-process run's and
    one more for each input that reached the slave late (the first touch bounces for 1-2 ms,
    and one late input can split that bounce in two; a quiet host still has a dozen late
    inputs in 6000 ticks, which once gave 3 losses against 1). On the
    ideal plant: the realistic plant's contact bounces (docs/paper/contact.md), so any two runs
    of it that differ by one late input part by far more than the link's own effect; with the
    gains these bounds were measured with (the per-millimetre admittance, T1 = 40 / 3 N.m, the
    printed law), whose touch on the ideal plant is the one described."""
    gains = ["adm.Md=[10000.0, 10000.0, 10000.0, 1.0, 1.0, 1.0]",
             "adm.Bd=[400000.0, 400000.0, 400000.0, 40.0, 40.0, 40.0]", "adm.Kp=120.0",
             "adm.Kv=10.0", "adm.beta=40000.0", "pos.T1=[40.0, 40.0, 40.0, 3.0, 3.0, 3.0]",
             "pos.T2=[48.0, 48.0, 48.0, 6.0, 6.0, 6.0]", "pos.k=0.1", "pos.control_law=ctc_usde_st"]
    ideal = ("--set", "plant.preset=ideal", *[a for g in gains for a in ("--set", g)])
    _, ref = in_process(tmp_path, 6.0, *ideal)
    proc, run_dir, report = bench(tmp_path / "srt", 6.0, *ideal)
    assert proc.returncode == 0, proc.stderr
    got = json.loads((tmp_path / "srt" / "metrics.json").read_text())[VARIANT]
    assert abs(got["peak_force_true_N"] - ref["peak_force_true_N"]) <= 1.5
    assert abs(got["steady_error_sensor200Hz_N"] - ref["steady_error_sensor200Hz_N"]) <= 0.5
    assert abs(got["settle_time_sensor200Hz_s"] - ref["settle_time_sensor200Hz_s"]) <= 0.25
    late_inputs = report["stale_input_ticks"]
    assert abs(got["contact_losses"] - ref["contact_losses"]) <= 1 + late_inputs
    assert report["mode"] == "SRT" and report["steps"] == 6000 and report["error"] is None
    assert report["rtt_s"]["n"] > 1000 and report["jitter_s"]["n"] >= 6000
    assert report["losses"]["up"]["lost"] == report["losses"]["down"]["lost"] == 0
    assert report["slave_state"] == "ALIVE"  # stopped and deregistered


def test_loss_and_spikes_complete_and_the_counts_are_the_relays(built, tmp_path):
    proc, run_dir, report = bench(tmp_path / "faults", 3.0, "--faults", "loss=0.1,spike=5ms@0.01",
                                  "--seed", "3")
    assert proc.returncode == 0, proc.stderr
    assert report["error"] is None and report["steps"] == 3000
    relay = report["relay"]
    for way in ("up", "down"):
        r, ours = relay[way], report["losses"][way]
        assert r["lost"] > 100 and r["spiked"] > 5
        assert ours["sent"] == r["data_received"]            # what one end sent reached the relay
        assert ours["received"] == r["data_forwarded"]       # what it forwarded reached the other
        data = r["data"]  # the relay's data PDUs alone: control PDUs are no data loss
        assert ours["lost"] == data["lost"] + data["cut"] + data["pending"]
        assert ours["relay"] == {k: data[k] for k in ("lost", "cut", "pending")}
        assert ours["accounted"] is True
    assert report["deadline_misses"]["steps"] > 0 and report["late_outputs"] > 0
    # the gaps the HIL FMU saw: every loss but those after the last datagram it got
    down = relay["down"]
    assert report["link"]["data_lost"] == down["lost"] - down["data_lost_after_last_forwarded"]
    rec = np.load(run_dir / "recording.npz")
    assert rec["time"][-1] == pytest.approx(3.0)


def test_a_link_cut_stops_the_run_naming_the_component_and_time(built, tmp_path):
    proc, run_dir, report = bench(tmp_path / "cut", 8.0, "--faults", "cut=5s")
    assert proc.returncode == 1
    error, run_error = report["error"], report["run_error"]
    assert run_error.startswith("component 'plant': fmi2DoStep returned fmi2Error at t = 5.")
    assert "DCP slave 'plant' at 127.0.0.1:" in run_error and "link watchdog" in run_error
    # the bench knows the relay cut it, and says so before the link's own line
    assert error.startswith("the fault relay cut the link (up at 5 s, down at 5 s of its data)")
    assert error.endswith(run_error)
    assert f"error: {error}" in proc.stderr and "Traceback" not in proc.stderr
    t_stop = float(run_error.split("at t = ")[1].split(" s")[0])
    assert 5.0 <= t_stop <= 5.2
    # everything recorded until then is written
    rec = np.load(run_dir / "recording.npz")
    assert t_stop - 0.01 <= rec["time"][-1] <= t_stop
    run_info = json.loads((run_dir / "run.json").read_text())
    assert run_info["error"] == run_error and run_info["complete"] is True
    assert not (run_dir / "recording.stream.f64").exists()  # the final files replace it
    # the emulator is in its safe hold after the watchdog time (49 ms) and at most one 1 ms
    # tick more, i.e. within 50 ms of the last input (9 ms of margin for this shared machine),
    # by its own log
    hold = report["safe_hold"]
    assert report["slave_state"] == "ERRORRESOLVED"
    assert 0.049 <= hold["hold_after_last_input_s"] <= 0.050 + 0.009
    assert hold["watchdog_fired_ns"] <= hold["safe_hold_ns"]
    if "brake" in {v.name for v in dcpx.read(run_dir / "slave.dcpx").by_causality("input")}:
        assert hold["held_inputs"] == {"brake": 1.0}


def test_consecutive_misses_beyond_the_limit_lose_the_link(built, tmp_path):
    # the limit (40 steps, the watchdog above it) is far beyond the few ms a shared machine may
    # stall the bench for, so it is the cut that ends the run (5 missed in a row once did)
    proc, run_dir, report = bench(tmp_path / "misses", 2.0, "--faults-down", "cut=0.5s",
                                  "--set", "plant.dcp_max_missed=40",
                                  "--set", "plant.dcp_watchdog=0.2")
    assert proc.returncode == 1
    assert "41 steps in a row without the slave's outputs (dcp_max_missed = 40)" in report["error"]
    assert report["deadline_misses"]["max_consecutive"] == 41
    assert 0.5 <= np.load(run_dir / "recording.npz")["time"][-1] <= 0.6


def test_bad_setups_are_one_line_each_and_keep_what_there_is(built, tmp_path):
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as busy:
        busy.bind(("127.0.0.1", 0))
        port = busy.getsockname()[1]
        proc, run_dir, report = bench(tmp_path / "busy", 2.0, "--port", port)
        assert proc.returncode == 1
        assert proc.stderr.strip().splitlines()[-1].startswith(
            f"error: emulator: cannot listen on 127.0.0.1:{port} (UDP)")
        assert report["error"].startswith("emulator: cannot listen")
        # nobody answering at an endpoint: the HIL FMU's one line, the run's files written
        proc, run_dir, report = bench(tmp_path / "silent", 2.0, "--endpoint", f"127.0.0.1:{port}")
    assert proc.returncode == 1
    assert f"DCP slave 'plant' at 127.0.0.1:{port}: no answer to STC_register" in proc.stderr
    assert (run_dir / "run.json").exists() and "Traceback" not in proc.stderr
    # a .dcpx that does not match the FMU: the emulator serves another FMU than hil_plant's
    proc, _, report = bench(tmp_path / "other", 2.0, "--serve", "msd_plant")
    assert proc.returncode == 1
    assert "was built for another slave than the emulator serves" in report["error"]
    assert "rebuild it" in proc.stderr
    proc = cosim("hil", "run", HIL, "--faults", "loss=2")
    assert proc.returncode == 1 and proc.stderr.count("\n") == 1 and "probability" in proc.stderr


def test_a_slave_that_refuses_is_one_line_naming_it(built, built_fmus, tmp_path):
    with serving(built_fmus["plant"], tmp_path, "--mode", "both") as (port, desc, _):
        with DcpMaster(desc, ("127.0.0.1", port)) as holder:
            holder.register("SRT")
            proc, _, report = bench(tmp_path / "nack", 2.0, "--endpoint", f"127.0.0.1:{port}")
            holder.deregister()
    assert proc.returncode == 1
    assert f"127.0.0.1:{port}: refused STC_register: RSP_nack " \
           "PROTOCOL_ERROR_PDU_NOT_ALLOWED_IN_THIS_STATE" in report["error"]


def test_a_real_endpoint_runs_without_an_emulator(built, built_fmus, tmp_path):
    with serving(built_fmus["plant"], tmp_path, "--mode", "both") as (port, _, files):
        proc, run_dir, report = bench(tmp_path / "ep", 2.0, "--endpoint", f"127.0.0.1:{port}")
    assert proc.returncode == 0, proc.stderr
    assert report["endpoint"] == f"127.0.0.1:{port}" and report["steps"] == 2000
    assert report["emulator"] is None and report["jitter_s"] is None  # not ours to measure
    assert report["losses"] == {"down": {"sequence_gaps": 0}}
    assert files["summary_json"]["state"] == "ALIVE"  # stopped and deregistered


def _start_and_wait_running(out: Path, *args) -> tuple[subprocess.Popen, list[int]]:
    proc = subprocess.Popen([sys.executable, "-m", "cosim", "hil", "run", str(HIL), "--variant",
                             VARIANT, "--set", "scenario.stop_time=30", "--out", str(out),
                             "--no-progress", *args], cwd=ROOT, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    log = out / VARIANT / "emulator.log"
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        if log.exists() and "state RUNNING" in log.read_text():
            break
        time.sleep(0.05)
    else:
        proc.kill()
        pytest.fail(f"the bench did not start: {proc.communicate()[1]}")
    time.sleep(0.3)
    kids = children_of(proc.pid)
    return proc, kids


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGKILL])
def test_no_child_outlives_the_command(built, tmp_path, sig):
    proc, kids = _start_and_wait_running(tmp_path / "int", "--faults", "delay=0.1ms")
    assert len(kids) == 2 and all(alive(k) for k in kids)  # the emulator and the relay
    os.kill(proc.pid, sig)
    _, err = proc.communicate(timeout=30)
    deadline = time.monotonic() + 10
    while any(alive(k) for k in kids) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not any(alive(k) for k in kids)
    if sig == signal.SIGINT:  # Ctrl-C: stopped at once, what was recorded is kept
        assert proc.returncode == 130 and "interrupted" in err
        report = json.loads((tmp_path / "int" / VARIANT / "hil.json").read_text())
        assert report["interrupted"] and 0 < report["steps"] < 30000
