"""The emulator (hardware/serve.py + hardware/emulator/emulator.c) over real UDP sockets,
driven by the C master link: NRT stepping equals the same FMU stepped in process bit for bit,
the link watchdog (a cut made by the fault relay) puts it in safe hold until STC_reset, a
second master is refused, foreign hosts are dropped, and the relay's counts add up."""

from __future__ import annotations

import math
import time
from pathlib import Path

import pytest

from hardware import dcpx

import hil_sample as sample
from libdcp_master import DcpMaster, DcpMasterError
from hil_helpers import relaying, run_in_process, serving

pytestmark = pytest.mark.hil


@pytest.fixture(scope="session")
def sample_fmu() -> Path:
    return sample.build()


@pytest.fixture(scope="session")
def msd_plant_fmu(built_fmus) -> Path:
    """The project's mass-spring-damper plant (the registry call lives in conftest)."""
    return built_fmus["msd_plant"]


def _log_events(path: Path) -> list[tuple[int, str, dict]]:
    events = []
    for line in path.read_text().splitlines():
        t, event, *rest = line.split()
        events.append((int(t), event, dict(kv.split("=", 1) for kv in rest if "=" in kv)))
    return events


def _inputs(k: int) -> dict:
    return {"F": 3.0 * math.sin(0.01 * k), "brake": 1 if 300 <= k < 350 else 0}


def _over_the_wire(master: DcpMaster, parameters, inputs, steps, input_names):
    rows = [master.start("NRT", parameters=parameters,
                         initial_inputs={n: inputs(0)[n] for n in input_names})]
    for k in range(1, steps + 1):
        rows.append(master.do_step({n: inputs(k)[n] for n in input_names}))
    master.stop()
    master.deregister()
    return rows


def test_nrt_over_the_wire_equals_in_process_bit_for_bit(sample_fmu, tmp_path):
    params = {"k": 35.0, "c": 0.25}
    with serving(sample_fmu, tmp_path, "--mode", "NRT", "--watchdog-ms", "0") as (port, desc, files):
        assert [v.name for v in desc.by_causality("input")] == ["F", "brake"]
        with DcpMaster(desc, ("127.0.0.1", port)) as m:
            wire = _over_the_wire(m, params, _inputs, 500, ["F", "brake"])
            stats = m.stats()
    ref = run_in_process(sample_fmu, params, _inputs, 500, desc.step, ["F", "brake"],
                      ["x", "v", "n"])
    assert len(wire) == len(ref) == 501
    for k, (a, b) in enumerate(zip(wire, ref)):
        assert a == b, f"step {k}: {a} != {b}"   # exact equality of every float
    assert wire[320]["v"] == 0.0 and wire[-1]["n"] == 500      # the brake held it
    assert stats["nacks"] == 0 and stats["data_lost"] == 0
    s = files["summary_json"]
    assert s["steps"] == 500 and s["counters"]["data_accepted"] == 501
    assert s["state"] == "ALIVE"


def test_project_msd_plant_nrt_over_the_wire_equalsrun_in_process(msd_plant_fmu, tmp_path):
    desc = dcpx.from_fmu(msd_plant_fmu)
    inputs = [v.name for v in desc.by_causality("input")]
    outputs = [v.name for v in desc.by_causality("output")]
    assert inputs and outputs

    def stimulus(k):
        return {n: 0.5 * math.cos(0.02 * k + i) for i, n in enumerate(inputs)}

    with serving(msd_plant_fmu, tmp_path, "--mode", "NRT", "--watchdog-ms", "0") as (port, d, _):
        with DcpMaster(d, ("127.0.0.1", port)) as m:
            wire = _over_the_wire(m, {}, stimulus, 300, inputs)
    ref = run_in_process(msd_plant_fmu, {}, stimulus, 300, d.step, inputs, outputs)
    assert wire == ref


def _srt_feed(master: DcpMaster, seconds: float, until=None):
    """Send inputs about every millisecond and take outputs, as an SRT master does."""
    end = time.monotonic() + seconds
    k = 0
    while time.monotonic() < end:
        master.send_inputs({"F": 0.5, "brake": 0})
        k += 1
        t_next = time.monotonic() + 0.001
        while time.monotonic() < t_next:
            master.poll(0.0005)
        if until is not None and until():
            break
    return k


def test_watchdog_cut_puts_the_emulator_in_safe_hold_until_reset(sample_fmu, tmp_path):
    with serving(sample_fmu, tmp_path, "--mode", "SRT", "--watchdog-ms", "50",
                 "--hold", "brake=1") as (port, desc, files):
        with relaying(port, tmp_path, "--up", "cut=0.3s+1s") as relay:
            with DcpMaster(desc, ("127.0.0.1", relay["listen"]),
                           reply=("127.0.0.1", relay["slave_side"])) as m:
                m.start("SRT")
                _srt_feed(m, 3.0, until=lambda: m.slave_state == "ERRORRESOLVED")
                assert m.slave_state == "ERRORRESOLVED"     # reported by NTF_state_changed
                time.sleep(1.2)                             # the cut ends; the link is back
                m.send_inputs({"F": 0.5, "brake": 0})
                info = m.request({"type_id": "INF_error"})
                assert info["type"] == "RSP_error_ack" and info["error"] == "PROTOCOL_ERROR_GENERIC"
                assert m.request({"type_id": "INF_state"})["state_id"] == 0x12  # still held
                m.reset()                                    # only the reset leaves it
                assert m.slave_state == "CONFIGURATION"
                m.deregister()
    events = _log_events(files["log"])
    names = [e[1] for e in events]
    assert names.index("error") < names.index("hold_applied") < names.index("safe_hold")
    error = next(e for e in events if e[1] == "error")
    hold = next(e for e in events if e[1] == "hold_applied")
    assert hold[2] == {"name": "brake", "value": "1"}
    fired_ns = int(error[2]["watchdog_fired_ns"])
    last_input_ns = relay["up"]["last_forwarded_before_cut_ns"]
    assert relay["up"]["cut"] > 0 and last_input_ns is not None
    # the watchdog fired after 50 ms without input data, checked once per 1 ms tick; the hold
    # was applied in the same tick (the log's order and times)
    assert 50e6 <= fired_ns - last_input_ns
    assert fired_ns - last_input_ns <= 50e6 + 50e6, "watchdog later than one watchdog period"
    assert fired_ns <= hold[0]
    log = files["log"].read_text()
    assert "state ERRORHANDLING" in log and "state ERRORRESOLVED" in log
    assert log.index("state ERRORRESOLVED") < log.index("state CONFIGURATION", log.index("safe_hold"))
    s = files["summary_json"]
    assert s["watchdog_fired_ns"] == fired_ns and s["counters"]["data_ignored"] >= 1


def test_a_second_master_is_refused_until_the_first_deregisters(sample_fmu, tmp_path):
    with serving(sample_fmu, tmp_path, "--mode", "NRT") as (port, desc, files):
        with DcpMaster(desc, ("127.0.0.1", port)) as first, \
                DcpMaster(desc, ("127.0.0.1", port), timeout=0.5) as second:
            first.register("NRT")
            with pytest.raises(DcpMasterError, match="PDU_NOT_ALLOWED_IN_THIS_STATE"):
                second.register("NRT")
            first.deregister()
            with DcpMaster(desc, ("127.0.0.1", port)) as wrong:
                with pytest.raises(DcpMasterError, match="INVALID_UUID"):
                    wrong.register("NRT", uuid="00000000-0000-0000-0000-000000000001")
            second.register("NRT")
            second.deregister()
    assert files["summary_json"]["counters"]["refused_master"] == 1


def test_datagrams_from_other_hosts_are_dropped_and_counted(sample_fmu, tmp_path):
    with serving(sample_fmu, tmp_path, "--mode", "NRT", "--master", "127.0.0.1:9") as (port, desc, files):
        with DcpMaster(desc, ("127.0.0.1", port), timeout=0.3) as m:
            with pytest.raises(DcpMasterError, match="timeout"):
                m.register("NRT")
    assert files["summary_json"]["rejected_hosts"] >= 1


def test_relay_counts_match_what_both_ends_received(sample_fmu, tmp_path):
    faults = "loss=0.1,dup=0.05,reorder=0.05,jitter=0.3ms,spike=3ms@0.02"
    with serving(sample_fmu, tmp_path, "--mode", "SRT", "--watchdog-ms", "0") as (port, desc, files):
        with relaying(port, tmp_path, "--seed", "5", "--up", faults, "--down", faults) as relay:
            with DcpMaster(desc, ("127.0.0.1", relay["listen"]),
                           reply=("127.0.0.1", relay["slave_side"])) as m:
                m.start("SRT")
                _srt_feed(m, 1.0)
                m.stop()                     # control PDUs pass the faults untouched
                while m.poll(0.05):          # take what is still in flight
                    pass
                link = m.stats()
                m.deregister()
    up, down = relay["up"], relay["down"]
    c = files["summary_json"]["counters"]
    assert up["lost"] > 0 and up["duplicated"] > 0 and up["reordered"] > 0 and up["spiked"] > 0
    assert up["data_received"] - up["lost"] + up["duplicated"] == up["data_forwarded"]
    slave_got = sum(c[k] for k in ("data_accepted", "data_duplicate", "data_out_of_order",
                                   "data_bad_length", "data_unknown_id", "data_ignored"))
    assert slave_got == up["data_forwarded"]
    assert c["data_duplicate"] + c["data_out_of_order"] >= 1 and c["data_lost"] >= 1
    master_got = sum(link[k] for k in ("data_rx", "data_duplicate", "data_out_of_order",
                                       "data_bad"))
    assert master_got == down["data_forwarded"]
    assert c["data_sent"] == down["data_received"]
