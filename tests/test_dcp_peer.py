"""Our DCP side against an independent DCP 1.0 implementation written from the specification
(tests/dcp_peer/, sharing nothing with hardware/dcp/), in both roles, over real UDP sockets:

1. the peer's codec against known answers (captured datagrams, section 3.1.12's tables);
2. our master (the HIL FMU, through fmpy) stepping the peer's slave: NRT exactly its model,
   SRT on its ticks, the full life cycle in a valid order;
3. the peer's master stepping our emulator: NRT exactly the FMU in process; refusals;
4. where our side deviates from the standard: a test of the standard's behaviour, strict xfail
   with the reason we keep the deviation (an XPASS fails, so a change is noticed).

Counts, states and data only, never latencies."""

from __future__ import annotations

import dataclasses
import math
import re
import socket
import struct
import subprocess
import sys
import time
import uuid
from pathlib import Path

import pytest

from dcp_peer import dcpx, model, pdu
from dcp_peer.master import DcpRefused, PeerMaster
from dcp_peer.slave import TRANSITIONS, PeerSlave
import hil_sample as sample
from hil_helpers import HilDriver, run_in_process, serving

pytestmark = pytest.mark.hil
DATA = Path(__file__).with_name("data") / "dcp_peer"
OUTPUTS = ["x", "v", "n"]


@pytest.fixture(scope="session")
def peer_desc() -> dcpx.Description:
    return dcpx.read(DATA / "peer.dcpx")


def _cosim_build_hil(dcpx_file: Path, name: str) -> Path:
    """Our HIL FMU for a slave's .dcpx, as a user builds it: cosim build hil --dcpx --name."""
    done = subprocess.run([sys.executable, "-m", "cosim.cli", "build", "hil", "--dcpx",
                           str(dcpx_file), "--name", name], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    return Path(done.stdout.split()[-1])


@pytest.fixture(scope="session")
def hil_peer() -> Path:
    return _cosim_build_hil(DATA / "peer.dcpx", "hil_peer")


@pytest.fixture(scope="session")
def sample_fmu() -> Path:
    return sample.build()


def _free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


# ---------------------------------------------------------------- 1. the peer's codec

def _captured() -> list[tuple[bytes, str]]:
    """(datagram, its decoded description) of every capture in data/dcp_pdu_captures.txt."""
    lines = (DATA.parent / "dcp_pdu_captures.txt").read_text().splitlines()
    out = []
    for i, line in enumerate(lines):
        m = re.match(r"\S+ -> \S+\s+((?:[0-9a-f]{2} )*[0-9a-f]{2})$", line.strip())
        if m:
            out.append((bytes.fromhex(m.group(1)), lines[i + 1].strip()))
    return out


def _expected_fields(description: str) -> dict:
    """The capture's decoded fields in Table 57's names and numbers."""
    named = {"state_id": pdu.STATE_IDS, "op_mode": pdu.OP_MODES, "scope": pdu.SCOPES,
             "source_data_type": {n: t[0] for n, t in pdu.DATA_TYPES.items()}}
    out = {}
    for key, value in re.findall(r"([a-z_0-9]+)(?:\([^)]*\))?=(\S+)", description):
        if key in ("payload", "len"):
            continue
        if key == "slave_uuid":
            out[key] = uuid.UUID(value).bytes
        elif key == "payload_as_float64":
            out[key] = float(value)
        elif key in named:
            out[key] = named[key][value]
        else:
            out["time" if key == "start_time" else key] = int(value, 0)
    return out


def test_peer_codec_reads_and_rewrites_every_captured_datagram():
    captured = _captured()
    assert len(captured) == 28
    seen = set()
    for datagram, description in captured:
        p = pdu.decode(datagram)
        seen.add(p["type"])
        expected = _expected_fields(description)
        assert f" {p['type']} " in description
        assert f"len={len(datagram)}" in description or "len=" not in description
        if "payload_as_float64" in expected:
            assert struct.unpack("<d", p["payload"]) == (expected.pop("payload_as_float64"),)
        assert {k: p[k] for k in expected} == expected, description
        fields = {k: v for k, v in p.items() if k not in ("type", "type_id", "payload")}
        assert pdu.encode(p["type"], p.get("payload", b""), **fields) == datagram
    assert seen == {"STC_register", "RSP_ack", "NTF_state_changed", "CFG_scope", "CFG_input",
                    "CFG_output", "CFG_steps", "CFG_time_res", "CFG_source_network_information",
                    "CFG_target_network_information", "STC_prepare", "STC_configure",
                    "STC_run", "DAT_input_output", "STC_stop", "STC_deregister", "RSP_nack"}
    net = next(p for p in map(pdu.decode, (d for d, _ in captured))
               if p["type"] == "CFG_source_network_information")   # a little-endian uint32
    assert pdu.u32_to_ip(net["ip_address"]) == "127.0.0.1" and net["port"] == 8080


def test_peer_codec_number_encodings_of_section_3_1_12():
    # Table 3: the bytes 0x7E 0x5C 0xAA 0xFA (its text says 89498498; the bytes are -89498498)
    assert pdu.pack_value("int32", -89498498) == bytes([0x7E, 0x5C, 0xAA, 0xFA])
    # Table 4: 7256.2568359375 as float32 is 0x45E2C20E, sent 0E C2 E2 45
    assert pdu.pack_value("float32", 7256.2568359375) == bytes([0x0E, 0xC2, 0xE2, 0x45])
    assert pdu.unpack_values(["uint8", "int32", "float64"],
                             pdu.pack_values(["uint8", "int32", "float64"], [1, -7, 0.1])) == \
        [1, -7, 0.1]


def test_peer_codec_refuses_unknown_types_and_wrong_lengths():
    with pytest.raises(pdu.PduError) as e:
        pdu.decode(bytes([0x42, 0, 0, 1]))
    assert e.value.kind == "type"
    good = pdu.encode("STC_do_step", pdu_seq_id=7, receiver=1, state_id=11, steps=3)
    assert good == bytes([0x07, 7, 0, 1, 11, 3, 0, 0, 0])      # Table 71
    for bad in (good[:-1], good + b"\0"):
        with pytest.raises(pdu.PduError) as e:
            pdu.decode(bad)
        assert e.value.kind == "length"
    assert pdu.request_header(good[:5]) == (0x07, 7, 1)    # read before the length (Table 107)


# ---------------------------------------------------------------- 2. our master, the peer's slave

def _stimulus(k: int) -> dict:
    return {"F": 2.0 * math.sin(0.05 * k), "hold": 1 if 60 <= k < 75 else 0}


def _hil_nrt_run(fmu: Path, port: int, params: dict, steps: int, h: float, **link) -> list:
    d = HilDriver(fmu).init({"dcp_port": port, "dcp_mode": 2, **link, **params})
    try:
        d.set(_stimulus(0))
        rows = [d.get(OUTPUTS)]           # read in initialization mode: the slave comes up
        d.start()
        for k in range(1, steps + 1):
            d.set(_stimulus(k))
            d.step(h)
            rows.append(d.get(OUTPUTS))
    finally:
        d.close()
    return rows


def _assert_valid_life_cycle(slave: PeerSlave) -> None:
    """Every state change is a transition of section 3.2.5, from ALIVE back to ALIVE."""
    path = slave.states
    assert path[0] == path[-1] == "ALIVE"
    assert [(a, b) for a, b in zip(path, path[1:]) if (a, b) not in TRANSITIONS] == []


def test_our_hil_fmu_steps_the_peer_slave_exactly_as_its_model_nrt(hil_peer, peer_desc):
    params, steps = {"k": 30.0, "x0": 0.2}, 150
    with PeerSlave(peer_desc) as slave:
        wire = _hil_nrt_run(hil_peer, slave.port, params, steps, 3 * peer_desc.dt)
    ref = model.trajectory(peer_desc.dt, params, _stimulus, 3, steps)
    assert wire == ref                              # every float equal; Int32 n, Uint8 hold
    assert wire[70]["v"] == 0.0 and wire[-1]["n"] == 3 * steps     # the hold held it
    _assert_valid_life_cycle(slave)
    assert all(outcome == "ack" for _, _, outcome in slave.journal), slave.journal
    stc = [name for name, _, _ in slave.journal if name.startswith("STC_")]
    assert stc == ["STC_register", "STC_prepare", "STC_configure", "STC_initialize",
                   "STC_send_outputs", "STC_run", "STC_run",
                   *["STC_do_step", "STC_send_outputs"] * steps, "STC_stop", "STC_deregister"]
    cfg = [name for name, _, _ in slave.journal if name.startswith("CFG_")]
    assert cfg.count("CFG_input") == 2 and cfg.count("CFG_output") == 3
    assert cfg.count("CFG_parameter") == 2 and "CFG_steps" not in cfg     # NRT (Table 64, 2)
    assert slave.counters["data_accepted"] == steps + 2      # initial, at run, one per step
    assert slave.counters["data_lost"] == slave.counters["data_dropped"] == 0


def test_our_hil_fmu_in_srt_takes_the_peer_slaves_ticks(hil_peer, peer_desc):
    steps = 100
    with PeerSlave(peer_desc) as slave:
        d = HilDriver(hil_peer).init({"dcp_port": slave.port, "dcp_mode": 1, "F": 1.5,
                                      "dcp_watchdog": 2.0, "dcp_step_timeout": 0.05})
        try:
            rows = [d.get(OUTPUTS)]
            d.start()
            for _ in range(steps):
                d.step(peer_desc.dt)
                rows.append(d.get([*OUTPUTS, "link_lost", "link_duplicate",
                                   "link_out_of_order"]))
        finally:
            d.close()
    # constant inputs: the slave's outputs at tick i are its model after i steps, whenever
    ref = model.trajectory(peer_desc.dt, {}, lambda k: {"F": 1.5, "hold": 0}, 1,
                           slave.counters["ticks"])
    ticks = [r["n"] for r in rows]
    assert ticks == sorted(ticks) and ticks[-1] >= 1
    assert all({k: r[k] for k in OUTPUTS} == ref[r["n"]] for r in rows)
    assert slave.counters["ticks"] >= ticks[-1]
    assert rows[-1]["link_lost"] == rows[-1]["link_duplicate"] == 0    # consecutive ids
    assert rows[-1]["link_out_of_order"] == 0
    assert slave.counters["data_sent"] == slave.counters["ticks"] + 1  # + the initial ones
    assert slave.counters["data_accepted"] >= steps
    _assert_valid_life_cycle(slave)
    assert "CFG_steps" in [name for name, _, _ in slave.journal]
    assert all(outcome == "ack" for _, _, outcome in slave.journal), slave.journal


# ---------------------------------------------------------------- 3. the peer's master, our slave

def _sample_stimulus(k: int) -> dict:
    return {"F": 3.0 * math.sin(0.01 * k), "brake": 1 if 150 <= k < 180 else 0}


def test_peer_master_steps_our_emulator_exactly_as_the_fmu_in_process(sample_fmu, tmp_path):
    params, steps = {"k": 35.0, "c": 0.25}, 300
    port = _free_udp_port()
    with serving(sample_fmu, tmp_path, "--port", str(port), "--mode", "NRT",
                 "--watchdog-ms", "0") as (_, _desc, files):
        desc = dcpx.read(files["dcpx"])       # the peer reads our .dcpx itself
        assert desc.control == ("127.0.0.1", port)
        with PeerMaster(desc, desc.control) as m:
            m.register("NRT")
            m.configure(params)
            wire = [m.initialize({n: _sample_stimulus(0)[n] for n in ("F", "brake")})]
            m.run()
            for k in range(1, steps + 1):
                wire.append(m.do_step(_sample_stimulus(k)))
            m.stop()
            m.deregister()
            states = m.states
    ref = run_in_process(sample_fmu, params, _sample_stimulus, steps, desc.dt, ["F", "brake"],
                         ["x", "v", "n"])
    assert wire == ref                                       # bit for bit
    assert wire[170]["v"] == 0.0 and wire[-1]["n"] == steps
    assert states[:5] == ["CONFIGURATION", "PREPARING", "PREPARED", "CONFIGURING", "CONFIGURED"]
    assert states[-3:] == ["STOPPING", "STOPPED", "ALIVE"]
    assert states.count("COMPUTED") == states.count("SENDING_D") == steps
    s = files["summary_json"]
    assert s["state"] == "ALIVE" and s["steps"] == steps
    assert s["counters"]["data_accepted"] == steps + 1 and s["counters"]["nacks"] == 0


def test_peer_master_hears_our_emulator_refuse_as_the_standard_says(sample_fmu, tmp_path):
    port = _free_udp_port()
    with serving(sample_fmu, tmp_path, "--port", str(port), "--mode", "NRT",
                 "--watchdog-ms", "0") as (_, _desc, files):
        desc = dcpx.read(files["dcpx"])
        with PeerMaster(desc, desc.control) as m:
            wrong = PeerMaster(dataclasses.replace(desc, uuid=str(uuid.uuid4())), desc.control)
            with wrong, pytest.raises(DcpRefused) as e:
                wrong.register("NRT")
            assert e.value.error == "INVALID_UUID"           # Table 110
            m.register("NRT")
            assert m.query_state() == "CONFIGURATION"
            m.seq += 1                                       # one request "lost"
            with pytest.raises(DcpRefused) as e:
                m.request("CFG_time_res", numerator=1, denominator=1000)
            assert e.value.error == "INVALID_SEQUENCE_ID" and e.value.exp_seq_id == m.seq - 2
            m.seq -= 2
            # a short STC_prepare: the length is checked after the sequence id (Table 107)
            short = pdu.encode("STC_prepare", pdu_seq_id=m.seq, receiver=1, state_id=1)[:-1]
            m.seq += 1
            r = m.exchange(short, m.seq - 1)
            assert r["type"] == "RSP_nack" and pdu.ERROR_NAMES[r["error_code"]] == "INVALID_LENGTH"
            with pytest.raises(DcpRefused) as e:             # not in CONFIGURATION (Table 63)
                m.transition("STC_configure", "CONFIGURED")
            assert e.value.error == "PROTOCOL_ERROR_PDU_NOT_ALLOWED_IN_THIS_STATE"
            with pytest.raises(DcpRefused) as e:             # CFG_steps: SRT/HRT only
                m.request("CFG_steps", steps=1, data_id=2)
            assert e.value.error == "PROTOCOL_ERROR_PDU_NOT_ALLOWED_IN_THIS_STATE"
            m.deregister()


# (request, its fields, the error code of Tables 104 and 121-131) in CONFIGURATION
CONFIGURATION_REFUSALS = [
    ("INF_error", {}, "PROTOCOL_ERROR_PDU_NOT_ALLOWED_IN_THIS_STATE"),      # section 3.4.8
    ("CFG_time_res", {"numerator": 1, "denominator": 100}, "INVALID_TIME_RESOLUTION"),
    ("CFG_input", {"data_id": 1, "pos": 0, "target_vr": 999, "source_data_type": 9},
     "INVALID_VALUE_REFERENCE"),
    ("CFG_input", {"data_id": 1, "pos": 0, "target_vr": 0, "source_data_type": 9},  # x: output
     "INVALID_VALUE_REFERENCE"),
    ("CFG_input", {"data_id": 1, "pos": 0, "target_vr": 2, "source_data_type": 3},  # uint64->F
     "INVALID_SOURCE_DATA_TYPE"),
    ("CFG_scope", {"data_id": 1, "scope": 3}, "INVALID_SCOPE"),
    ("CFG_source_network_information", {"data_id": 1, "transport_protocol": 4, "port": 1,
                                        "ip_address": 0}, "INVALID_TRANSPORT_PROTOCOL"),
    ("STC_deregister", {"state_id": 5}, "INVALID_STATE_ID"),
]


def test_peer_master_hears_our_emulator_check_its_configuration(sample_fmu, tmp_path):
    port = _free_udp_port()
    with serving(sample_fmu, tmp_path, "--port", str(port), "--mode", "SRT",
                 "--watchdog-ms", "0") as (_, _desc, files):
        desc = dcpx.read(files["dcpx"])
        with PeerMaster(desc, desc.control) as m:
            m.register("SRT")
            for name, fields, error in CONFIGURATION_REFUSALS:
                with pytest.raises(DcpRefused) as e:
                    m.request(name, **fields)
                assert (name, e.value.error, e.value.exp_seq_id) == (name, error, m.seq)
            m.request("CFG_output", data_id=2, pos=1, source_vr=0)   # pos 0 never comes
            with pytest.raises(DcpRefused) as e:
                m.transition("STC_prepare", "PREPARED")
            assert e.value.error == "INCOMPLETE_CONFIG_GAP_OUTPUT_POS"         # Table 112
            m.request("CFG_clear")                                   # and it is forgotten
            m.configure()
            m.initialize({"F": 0.0, "brake": 0})
            with pytest.raises(DcpRefused) as e:                     # SRT: in the past
                m.request("STC_run", state_id=pdu.STATE_IDS["CONFIGURED"],
                          time=int(time.time()) - 100)
            assert e.value.error == "INVALID_START_TIME"                       # 3.3.7.6
            assert m.query_state() == "CONFIGURED"
            m.transition("STC_stop", "STOPPED")
            m.deregister()


# ---------------------------------------------------------------- 4. deviations from the standard

@pytest.fixture(scope="session")
def hil_peer_data() -> Path:
    """Our HIL FMU for the peer variant that receives inputs only on its own data ports."""
    return _cosim_build_hil(DATA / "peer_data_port.dcpx", "hil_peer_data")


def test_the_peers_master_and_slave_agree_on_a_data_port_of_the_dcpx():
    """What deviation (a)'s tests ask of our master, done by the peer's: the port comes from
    the .dcpx (section 4.2.1.3), the slave opens it in PREPARING (Table 16), data go there."""
    desc = dcpx.read(DATA / "peer_data_port.dcpx")
    (low, high), = desc.data_ports
    steps = 20
    with PeerSlave(desc) as slave, PeerMaster(desc, ("127.0.0.1", slave.port)) as m:
        m.data_port = next(p for p in range(low, high + 1) if _port_is_free(p))
        m.register("NRT")
        m.configure({"c": 0.8})
        wire = [m.initialize(_stimulus(0))]
        m.run()
        wire += [m.do_step(_stimulus(k)) for k in range(1, steps + 1)]
        m.stop()
        m.deregister()
    assert wire == model.trajectory(desc.dt, {"c": 0.8}, _stimulus, 1, steps)
    assert slave.data_sources == {1: m.data_port} and slave.port != m.data_port
    assert slave.counters["data_accepted"] == steps + 1
    with PeerSlave(desc) as slave, PeerMaster(desc, ("127.0.0.1", slave.port)) as m:
        m.data_port = slave.port              # the control port is none of its data ports
        m.register("NRT")
        with pytest.raises(DcpRefused) as e:
            m.configure()
    assert e.value.error == "INVALID_NETWORK_INFORMATION"


def test_hil_fmu_gives_the_slave_a_data_port_of_its_dcpx_by_default(hil_peer_data):
    """Section 4.2.1.3: DAT_input_output may only be received over the .dcpx's ports; section
    4.2.1.2: CFG_source_network_information names the port the slave receives them on."""
    desc = dcpx.read(DATA / "peer_data_port.dcpx")
    params, steps = {"c": 0.8}, 40
    with PeerSlave(desc) as slave:
        wire = _hil_nrt_run(hil_peer_data, slave.port, params, steps, desc.dt)
    assert wire == model.trajectory(desc.dt, params, _stimulus, 1, steps)
    (low, high), = desc.data_ports
    assert low <= slave.data_sources[1] <= high
    assert slave.counters["data_accepted"] == steps + 2


@pytest.mark.xfail(strict=True, reason="a deviation we keep: an explicit dcp_data_port is the "
                   "relay set-up (hardware/README.md, 'The HIL FMU'): the slave is told that "
                   "port (CFG_source_network_information) while the inputs go to "
                   "dcp_host:dcp_port, the relay, which forwards them; section 4.2.1.2 has the "
                   "master send to the configured port. A slave's own data port from its .dcpx "
                   "(dcp_data_port = 0) is used both ways")
def test_hil_fmu_sends_inputs_to_the_port_it_configured(hil_peer_data):
    desc = dcpx.read(DATA / "peer_data_port.dcpx")
    (low, high), = desc.data_ports
    free = next(p for p in range(low, high + 1) if _port_is_free(p))
    params, steps = {"c": 0.8}, 40
    with PeerSlave(desc) as slave:
        wire = _hil_nrt_run(hil_peer_data, slave.port, params, steps, desc.dt,
                            dcp_data_port=free)
        sources = dict(slave.data_sources)
    assert sources == {1: free}
    assert wire == model.trajectory(desc.dt, params, _stimulus, 1, steps)


def _port_is_free(port: int) -> bool:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        try:
            s.bind(("127.0.0.1", port))
        except OSError:
            return False
    return True


def test_the_output_step_assertion_tells_good_from_bad(tmp_path, peer_desc):
    assert dcpx.output_step_violations(DATA / "peer.dcpx") == []
    text = (DATA / "peer.dcpx").read_text()
    bad = tmp_path / "bad.dcpx"
    bad.write_text(text.replace('<Output defaultSteps="1" fixedSteps="true"><Int32/>',
                                '<Output fixedSteps="false" minSteps="2" maxSteps="2"><Int32/>'))
    assert dcpx.output_step_violations(bad) == [
        'n: <Output fixedSteps="false" minSteps="2" maxSteps="2">']


def test_our_dcpx_outputs_satisfy_the_schemas_step_assertion(sample_fmu, tmp_path):
    """The DCP 1.0 schema's assertion on <Output> (data/dcp_peer/output_steps_assertion.txt),
    on the .dcpx our emulator writes for the FMU it serves (and the HIL FMU is built from)."""
    with serving(sample_fmu, tmp_path, "--mode", "NRT") as (_, _desc, files):
        written = files["dcpx"]
        assert [v.name for v in dcpx.read(written).of("output")] == ["x", "v", "n"]
    assert dcpx.output_step_violations(written) == []


def test_our_emulator_waits_for_the_start_time_before_its_watchdog(sample_fmu, tmp_path):
    """Section 3.3.7.6 / Table 44: STC_run with a time in the future: RUNNING at once, the
    experiment (and with it the data exchange the watchdog watches) starts at that time."""
    port = _free_udp_port()
    with serving(sample_fmu, tmp_path, "--port", str(port), "--mode", "SRT",
                 "--watchdog-ms", "500") as (_, _desc, files):
        desc = dcpx.read(files["dcpx"])
        with PeerMaster(desc, desc.control) as m:
            m.register("SRT")
            m.configure()
            m.initialize({"F": 0.0, "brake": 0})
            start = int(time.time()) + 2                  # 1 to 2 s ahead (whole seconds)
            m.run(start_time=start)
            m.drain(0.3)
            assert m.query_state() == "RUNNING"           # at once (Table 44), no inputs yet
            m.drain(max(0.0, start + 0.1 - time.time()))
            while time.time() < start + 0.8:              # inputs from 0.1 s after the start,
                m.send_inputs({"F": 0.0, "brake": 0})     # every 20 ms: well within 0.5 s
                m.drain(0.02)
            assert m.query_state() == "RUNNING"
            m.drain(1.0)                                  # then none: the watchdog's turn
            assert m.query_state() in ("ERRORHANDLING", "ERRORRESOLVED")
