"""The slave-side fault matrix over real sockets and the real emulator serving the sample FMU:
forged datagrams from the owner's own address (raw IPv4 socket), a sequence jump, a second
master, replays under the authenticated mode, the emulator's own faults (SIGTERM, SIGINT, its
parent's death) and a dead slave as the master sees it. Counts, states and data only."""

from __future__ import annotations

import os
import signal
import socket
import struct
import time
from pathlib import Path

import pytest

from hardware import protocol as P
import hil_sample as sample
from libdcp_master import AUTH_MISMATCH, PORT_CLOSED, DcpMaster, DcpMasterError
from hil_helpers import emulator, wait_gone

pytestmark = pytest.mark.hil

ROOT = os.geteuid() == 0
needs_root = pytest.mark.skipif(not ROOT, reason="forging the owner's address needs a raw "
                                                 "socket (CAP_NET_RAW): run as root")
NRT = ("--mode", "NRT", "--watchdog-ms", "0", "--hold", "brake=1")


@pytest.fixture(scope="module")
def sample_fmu() -> Path:
    return sample.build()


@pytest.fixture()
def key_file(tmp_path) -> Path:
    path = tmp_path / "bench.key"
    path.write_bytes(b"0123456789abcdef0123456789abcdef\n")
    return path


# ---- raw IPv4 on loopback: send as anyone, see what anyone sends ----

def forge(src: tuple[str, int], dst: tuple[str, int], payload: bytes) -> None:
    """One UDP datagram with any source address (IP_HDRINCL; UDP checksum 0 = none)."""
    udp = struct.pack("!HHHH", src[1], dst[1], 8 + len(payload), 0) + payload
    ip = struct.pack("!BBHHHBBH4s4s", 0x45, 0, 20 + len(udp), 0x4242, 0, 64,
                     socket.IPPROTO_UDP, 0, socket.inet_aton(src[0]), socket.inet_aton(dst[0]))
    with socket.socket(socket.AF_INET, socket.SOCK_RAW, socket.IPPROTO_RAW) as s:
        s.sendto(ip + udp, (dst[0], 0))


class Sniffer:
    """UDP payloads on the loopback interface from one port to another (AF_PACKET).

    It sees every datagram on the interface from the moment it is made: made just before the
    datagram it waits for, with a large buffer, other traffic on the host (another HIL run)
    cannot fill the buffer first and push the one it waits for out."""

    def __init__(self):
        self.sock = socket.socket(socket.AF_PACKET, socket.SOCK_DGRAM, socket.htons(0x0800))
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4 << 20)
        self.sock.bind(("lo", 0x0800))
        self.sock.settimeout(2.0)

    def next_payload(self, sport: int, dport: int, type_id: int) -> bytes:
        deadline = time.monotonic() + 5
        while time.monotonic() < deadline:
            pkt, addr = self.sock.recvfrom(65535)
            if addr[2] == socket.PACKET_OUTGOING:   # loopback shows each packet twice
                continue
            ihl = (pkt[0] & 0x0F) * 4
            if pkt[9] != socket.IPPROTO_UDP:
                continue
            s, d = struct.unpack("!HH", pkt[ihl:ihl + 4])
            if (s, d) == (sport, dport) and pkt[ihl + 8] == type_id:
                return pkt[ihl + 8:]
        raise AssertionError(f"no datagram {sport} -> {dport}")

    def close(self):
        self.sock.close()


def data_pdu(seq: int, force: float, brake: int = 0) -> bytes:
    return P.encode({"type_id": "DAT_input_output", "seq": seq, "data_id": 1,
                     "payload": struct.pack("<dB", force, brake)})


def started(m: DcpMaster, steps: int = 3) -> int:
    """RUNNING after `steps` NRT steps; the sequence id of the master's newest input PDU."""
    m.start("NRT", initial_inputs={"F": 0.0, "brake": 0})
    for _ in range(steps):
        m.do_step({"F": 1.0, "brake": 0})
    return steps          # the initial inputs were 0, each step's 1, 2, ...


def step_without_inputs(m: DcpMaster) -> dict:
    m.transition("STC_do_step", "COMPUTED", steps=1)
    count = m._out_count
    m.transition("STC_send_outputs", "RUNNING")
    return m.wait_outputs(count)


def limit_events(emu) -> list[dict]:
    return [kv for ev, kv in emu.events() if ev == "limit"]


# ---- forged and replayed datagrams ----

@needs_root
def test_forged_in_window_command_from_the_owners_address_is_clamped_and_counted(sample_fmu,
                                                                               tmp_path):
    with emulator(sample_fmu, tmp_path, *NRT, "--limit", "F=-10:10", "--data-window", "8") as emu:
        assert emu.desc.variable("F").max == 10.0          # the .dcpx says so too
        with DcpMaster(emu.desc, ("127.0.0.1", emu.port)) as m:
            last = started(m)
            forge(m.local, ("127.0.0.1", emu.port), data_pdu(last + 2, 300.0))
            step_without_inputs(m)                          # the forged input, as the slave took it
            m.do_step({"F": 1.0, "brake": 0})               # seq last + 1: older than the forged
            m.stop()
            m.deregister()
        emu.proc.terminate()
        emu.proc.wait(timeout=20)
    s = emu.summary()
    c = s["counters"]
    assert (c["data_accepted"], c["data_lost"], c["data_out_of_order"]) == (5, 1, 1)
    # the forged value is the newest input for two steps (the master's next one was older):
    # clamped each time it was applied
    assert s["limits"]["F"] == {"clamped": 2, "refused": 0, "rate_limited": 0}
    (ev,) = limit_events(emu)                               # logged the first time
    assert (ev["name"], ev["what"], float(ev["sent"]), float(ev["applied"])) == \
        ("F", "clamped", 300.0, 10.0)


@needs_root
def test_forged_datagram_under_the_key_mode_is_dropped_and_counted(sample_fmu, tmp_path,
                                                                  key_file):
    with emulator(sample_fmu, tmp_path, *NRT, "--limit", "F=-10:10",
                  "--key-file", str(key_file)) as emu:
        with DcpMaster(emu.desc, ("127.0.0.1", emu.port), key_file=key_file) as m:
            last = started(m)
            forge(m.local, ("127.0.0.1", emu.port), data_pdu(last + 1, 300.0))
            forge(m.local, ("127.0.0.1", emu.port), data_pdu(last + 1, 300.0) + bytes(32))
            out = m.do_step({"F": 2.0, "brake": 0})          # the real one is taken
            m.stop()
            m.deregister()
            stats = m.stats()
        emu.proc.terminate()
        emu.proc.wait(timeout=20)
    s = emu.summary()
    c = s["counters"]
    assert s["authenticated"] is True
    assert (c["auth_rejected"], c["auth_replayed"], c["data_accepted"]) == (2, 0, 5)
    assert s["limits"]["F"]["clamped"] == 0 and limit_events(emu) == []
    assert stats["rx_auth_rejected"] == 0 and stats["rx_auth_replayed"] == 0
    assert out["x"] != 0.0                                   # stepped with the real input


@needs_root
def test_replayed_and_altered_pdus_under_the_key_mode_are_dropped(sample_fmu, tmp_path,
                                                                 key_file):
    sniffer = None
    try:
        with emulator(sample_fmu, tmp_path, *NRT, "--key-file", str(key_file)) as emu:
            with DcpMaster(emu.desc, ("127.0.0.1", emu.port), key_file=key_file) as m:
                started(m)
                sniffer = Sniffer()
                m.send_inputs({"F": 5.0, "brake": 0})
                sealed = sniffer.next_payload(m.local[1], emu.port, 0xF0)
                assert len(sealed) == 5 + 9 + 32           # header, F and brake, the trailer
                m.do_step({"F": 1.0, "brake": 0})
                forge(m.local, ("127.0.0.1", emu.port), sealed)          # replayed
                altered = bytearray(sealed)
                altered[6] ^= 0x40                                        # F changed
                forge(m.local, ("127.0.0.1", emu.port), bytes(altered))
                m.do_step({"F": 1.0, "brake": 0})
                m.stop()
                m.deregister()
            emu.proc.terminate()
            emu.proc.wait(timeout=20)
    finally:
        if sniffer is not None:
            sniffer.close()
    c = emu.summary()["counters"]
    assert (c["auth_replayed"], c["auth_rejected"]) == (1, 1)
    assert (c["data_accepted"], c["data_out_of_order"], c["data_duplicate"]) == (7, 0, 0)


@needs_root
def test_sequence_jump_is_dropped_and_the_real_master_keeps_control(sample_fmu, tmp_path):
    with emulator(sample_fmu, tmp_path, *NRT, "--data-window", "8") as emu:
        with DcpMaster(emu.desc, ("127.0.0.1", emu.port)) as m:
            last = started(m)
            forge(m.local, ("127.0.0.1", emu.port), data_pdu(last + 1000, 300.0))
            forge(m.local, ("127.0.0.1", emu.port), data_pdu(last + 32767, 300.0))
            for _ in range(3):
                m.do_step({"F": 1.0, "brake": 0})
            m.stop()
            m.deregister()
        emu.proc.terminate()
        emu.proc.wait(timeout=20)
    s = emu.summary()
    c = s["counters"]
    assert s["data_window"] == 8
    assert (c["data_out_of_window"], c["data_accepted"], c["data_out_of_order"],
            c["data_lost"]) == (2, 7, 0, 0)


def test_second_master_is_refused_and_its_nack_carries_none_of_the_owners_ids(sample_fmu,
                                                                            tmp_path):
    with emulator(sample_fmu, tmp_path, *NRT) as emu:
        with DcpMaster(emu.desc, ("127.0.0.1", emu.port)) as m:
            started(m)
            with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as other:
                other.bind(("127.0.0.1", 0))
                other.settimeout(2.0)
                other.sendto(P.encode({"type_id": "STC_register", "seq": 0, "node": 9,
                                       "state_id": 0, "slave_uuid": bytes(16), "op_mode": 2,
                                       "major_version": 1}), ("127.0.0.1", emu.port))
                nack = P.decode(other.recv(2048))
            m.do_step({"F": 1.0, "brake": 0})
            m.stop()
            m.deregister()
        emu.proc.terminate()
        emu.proc.wait(timeout=20)
    assert nack["type"] == "RSP_nack"
    assert P.ERROR_NAMES[nack["error_code"]] == "PROTOCOL_ERROR_PDU_NOT_ALLOWED_IN_THIS_STATE"
    assert (nack["exp_seq_id"], nack["node"], nack["seq"]) == (0, 9, 0)
    assert emu.summary()["counters"]["refused_master"] == 1


@pytest.mark.parametrize("master_key, slave_key", [(True, False), (False, True), ("other", True)])
def test_key_mode_mismatch_is_a_one_line_refusal(sample_fmu, tmp_path, key_file, master_key,
                                                 slave_key):
    other = tmp_path / "other.key"
    other.write_bytes(b"not the bench's key")
    args = ("--key-file", str(key_file)) if slave_key else ()
    with emulator(sample_fmu, tmp_path, *NRT, *args) as emu:
        mk = {True: key_file, False: None, "other": other}[master_key]
        with DcpMaster(emu.desc, ("127.0.0.1", emu.port), key_file=mk, timeout=1.0) as m:
            with pytest.raises(DcpMasterError) as err:
                m.register("NRT")
    if master_key is False:    # the keyed slave's plain nack
        assert P.ERROR_NAMES[err.value.code] == "PROTOCOL_ERROR_GENERIC"
    else:
        assert err.value.code == AUTH_MISMATCH
        assert "authenticated mode does not match" in str(err.value)
    assert "\n" not in str(err.value)


# ---- limits in the refuse mode, rate limits ----

def test_refused_and_rate_limited_commands_are_counted_and_never_applied_as_sent(sample_fmu,
                                                                                tmp_path):
    with emulator(sample_fmu, tmp_path, *NRT, "--limit", "F=-10:10", "--limit-mode", "refuse",
                  "--rate-limit", "F=100") as emu:
        h = emu.desc.step
        with DcpMaster(emu.desc, ("127.0.0.1", emu.port)) as m:
            m.start("NRT", initial_inputs={"F": 0.0, "brake": 0})
            m.do_step({"F": 50.0, "brake": 0})        # outside: refused, 0 stays
            m.do_step({"F": float("nan"), "brake": 0})  # never applied
            m.do_step({"F": 8.0, "brake": 0})         # inside, but faster than 100 N/s
            m.stop()
            m.deregister()
        emu.proc.terminate()
        emu.proc.wait(timeout=20)
    s = emu.summary()
    assert s["limit_mode"] == "refuse"
    assert s["limits"]["F"] == {"clamped": 0, "refused": 2, "rate_limited": 1}
    events = limit_events(emu)               # the first of each kind is logged
    assert [e["what"] for e in events] == ["refused", "rate_limited"]
    assert float(events[0]["applied"]) == 0.0
    assert float(events[1]["applied"]) == pytest.approx(100.0 * h)


# ---- the emulator's own faults: the safe hold before it exits ----

def _running_then(sample_fmu, tmp_path, end):
    """RUNNING (NRT), then `end(emu)`; the master's view and the emulator afterwards."""
    with emulator(sample_fmu, tmp_path, *NRT) as emu:
        with DcpMaster(emu.desc, ("127.0.0.1", emu.port)) as m:
            started(m)
            pid = emu.pid
            before = m.stats()["notifications"]
            end(emu, pid)
            wait_gone(pid)
            deadline = time.monotonic() + 2
            while m.slave_state != "ERRORRESOLVED" and time.monotonic() < deadline:
                m.poll(0.05)
            seen = (m.slave_state, m.stats()["notifications"] - before)
    return emu, seen


@pytest.mark.parametrize("how, signame", [
    ("SIGTERM to hardware.serve", "SIGTERM"),
    ("SIGINT to the emulator", "SIGINT"),
    ("SIGKILL of hardware.serve (parent death)", "SIGHUP"),
])
def test_emulator_faults_apply_the_safe_hold_before_exit(sample_fmu, tmp_path, how, signame):
    def end(emu, pid):
        if how.startswith("SIGTERM"):
            emu.proc.send_signal(signal.SIGTERM)
        elif how.startswith("SIGINT"):
            os.kill(pid, signal.SIGINT)
        else:
            emu.proc.kill()

    emu, (master_state, notifications) = _running_then(sample_fmu, tmp_path, end)
    events = emu.events()
    names = [e for e, _ in events]
    tail = names[names.index("shutdown"):]
    # the hold is applied first; the two NTF_state_changed go out (and are logged) after it
    assert tail == ["shutdown", "error", "hold_applied", "safe_hold", "state", "state", "exit"]
    shutdown = events[names.index("shutdown")][1]
    assert (shutdown["signal"], shutdown["state"]) == (signame, "RUNNING")
    assert shutdown["cause"] == ("parent_gone" if signame == "SIGHUP" else "signal")
    assert events[names.index("hold_applied")][1] == {"name": "brake", "value": "1"}
    s = emu.summary()
    assert (s["exit_signal"], s["state_at_signal"], s["state"]) == \
        (signame, "RUNNING", "ERRORRESOLVED")
    assert events[-1][1]["state"] == "ERRORRESOLVED"
    # the master heard ERRORHANDLING, ERRORRESOLVED
    assert (master_state, notifications) == ("ERRORRESOLVED", 2)


def test_a_signal_outside_a_run_needs_no_safe_hold(sample_fmu, tmp_path):
    with emulator(sample_fmu, tmp_path, *NRT) as emu:
        emu.proc.send_signal(signal.SIGTERM)
        emu.proc.wait(timeout=20)
    names = [e for e, _ in emu.events()]
    assert "safe_hold" not in names and names[-2:] == ["shutdown", "exit"]
    s = emu.summary()
    assert (s["exit_signal"], s["state_at_signal"], s["state"]) == ("SIGTERM", "ALIVE", "ALIVE")


# ---- a dead slave is not a cut link ----

def test_killed_slave_reads_as_port_closed_and_silence_as_a_timeout(sample_fmu, tmp_path):
    with emulator(sample_fmu, tmp_path, *NRT) as emu:
        with DcpMaster(emu.desc, ("127.0.0.1", emu.port), timeout=1.0) as m:
            started(m)
            pid = emu.pid
            os.kill(pid, signal.SIGKILL)
            wait_gone(pid)
            with pytest.raises(DcpMasterError) as dead:
                m.do_step({"F": 1.0, "brake": 0})
    assert dead.value.code == PORT_CLOSED
    assert "the slave's port is closed (ICMP port unreachable): the slave process is not " \
           "running" in str(dead.value)
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as silent:   # bound, never answers
        silent.bind(("127.0.0.1", 0))
        desc = emu.desc
        with DcpMaster(desc, silent.getsockname(), timeout=0.2) as m:
            with pytest.raises(DcpMasterError) as quiet:
                m.register("NRT")
    assert quiet.value.code == -1 and "no answer (timeout)" in str(quiet.value)


# ---- bad options: one line, exit 2, no traceback ----

@pytest.mark.parametrize("args, message", [
    (["--limit", "F=10:-10"], "--limit 'F=10:-10': expected NAME=MIN:MAX with numbers, MIN <= MAX"),
    (["--limit", "nothing=0:1"], "--limit nothing: the FMU has no input 'nothing' (inputs: F, brake)"),
    (["--rate-limit", "F=-3"], "--rate-limit 'F=-3': expected NAME=RATE, a positive number"),
    (["--key-file", "/nonexistent/key"], "--key-file /nonexistent/key: cannot read it"),
    (["--data-window", "40000"], "--data-window 40000 must be 0..32767"),
    (["--heartbeat-ms", "-1"], "--heartbeat-ms -1 must be >= 0"),
])
def test_bad_link_options_are_one_line_errors(sample_fmu, tmp_path, args, message):
    import subprocess
    import sys

    proc = subprocess.run([sys.executable, "-m", "hardware.serve", str(sample_fmu), "--port", "0",
                           *args], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("hardware.serve: " + message), proc.stderr


def test_an_empty_key_file_is_refused(sample_fmu, tmp_path):
    import subprocess
    import sys

    empty = tmp_path / "empty.key"
    empty.write_bytes(b"\n")
    proc = subprocess.run([sys.executable, "-m", "hardware.serve", str(sample_fmu), "--port", "0",
                           "--key-file", str(empty)], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2
    assert proc.stderr.strip() == f"hardware.serve: --key-file {empty}: expected a key of " \
                                  "1..64 bytes, found 0"


def test_a_run_starting_in_the_future_is_not_dropped_before_its_start(sample_fmu, tmp_path):
    """A master 2..3 s ahead sends nothing until its start; its first input 50 ms after the
    start is well inside the 200 ms watchdog counted from the start (the watchdog counted from
    STC_run would already have fired at the first tick)."""
    with emulator(sample_fmu, tmp_path, "--mode", "SRT", "--watchdog-ms", "200",
                  "--hold", "brake=1") as emu:
        with DcpMaster(emu.desc, ("127.0.0.1", emu.port)) as m:
            m.register("SRT")
            m.configure()
            m.transition("STC_prepare", "PREPARED")
            m.transition("STC_configure", "CONFIGURED")
            m.send_inputs({"F": 0.0, "brake": 0})
            m.transition("STC_initialize", "INITIALIZED")
            m.transition("STC_send_outputs", "CONFIGURED")
            m.transition("STC_run", "SYNCHRONIZED")
            start = int(time.time()) + 3                   # 2..3 s ahead
            m.transition("STC_run", "RUNNING", start_time=start)
            time.sleep(max(0.0, start + 0.05 - time.time()))
            for _ in range(20):                             # 0.2 s of inputs after the start
                m.send_inputs({"F": 1.0, "brake": 0})
                m.poll(0.01)
            assert m.slave_state == "RUNNING"
            m.stop()
            m.deregister()
        emu.proc.terminate()
        emu.proc.wait(timeout=20)
    s = emu.summary()
    assert (s["state"], s["watchdog_fired_ns"]) == ("ALIVE", -1)
    assert s["steps"] > 0 and s["counters"]["data_accepted"] == 21
    assert "safe_hold" not in [e for e, _ in emu.events()]


def test_a_missed_heartbeat_ends_in_the_safe_hold(sample_fmu, tmp_path):
    with emulator(sample_fmu, tmp_path, "--mode", "SRT", "--watchdog-ms", "0",
                  "--heartbeat-ms", "40", "--hold", "brake=1") as emu:
        assert emu.desc.heartbeat == (40, 1000)             # advertised in the .dcpx
        with DcpMaster(emu.desc, ("127.0.0.1", emu.port)) as m:
            m.start("SRT", initial_inputs={"F": 0.0, "brake": 0})
            for _ in range(10):                              # a heartbeat every 10 ms
                assert m.request({"type_id": "INF_state"})["type"] == "RSP_state_ack"
                m.send_inputs({"F": 1.0, "brake": 0})
                time.sleep(0.01)
            assert m.slave_state == "RUNNING"
            deadline = time.monotonic() + 2                  # inputs alone do not keep it
            while m.slave_state != "ERRORRESOLVED" and time.monotonic() < deadline:
                m.send_inputs({"F": 1.0, "brake": 0})
                m.poll(0.01)
            assert m.slave_state == "ERRORRESOLVED"
        emu.proc.terminate()
        emu.proc.wait(timeout=20)
    s = emu.summary()
    assert (s["state"], s["error"]) == ("ERRORRESOLVED", "PROTOCOL_ERROR_HEARTBEAT_MISSED")
    assert "safe_hold" in [e for e, _ in emu.events()]


def test_the_fmus_own_min_max_are_the_emulators_limits(sample_fmu, tmp_path):
    from test_dcpx_schema import _with_bounds

    bounded = _with_bounds(sample_fmu, tmp_path / "bounded.fmu", "F", "-5", "40")
    with emulator(bounded, tmp_path, *NRT) as emu:
        assert (emu.desc.variable("F").min, emu.desc.variable("F").max) == (-5.0, 40.0)
        with DcpMaster(emu.desc, ("127.0.0.1", emu.port)) as m:
            m.start("NRT", initial_inputs={"F": 0.0, "brake": 0})
            m.do_step({"F": 100.0, "brake": 0})
            m.do_step({"F": -7.0, "brake": 0})
            m.do_step({"F": 3.0, "brake": 0})
            m.stop()
            m.deregister()
        emu.proc.terminate()
        emu.proc.wait(timeout=20)
    assert emu.summary()["limits"]["F"] == {"clamped": 2, "refused": 0, "rate_limited": 0}
    (first,) = limit_events(emu)
    assert (float(first["sent"]), float(first["applied"])) == (100.0, 40.0)
