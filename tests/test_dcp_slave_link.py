"""The slave's side of the link without sockets (hardware/dcp/dcp_slave.c, dcp_auth.c): the
data sequence window, what a non-owner's nack carries, the watchdog counted from the run's
start time, and the authenticated mode (HMAC-SHA-256 against its published test vectors; the
trailer made here independently with Python's hmac module)."""

from __future__ import annotations

import hashlib
import hmac
import struct

import pytest

from hardware import protocol as P
from test_dcp_slave_state import MASTER, UUID, Driver

KEY = b"a shared key of the bench, 32 B."


# ---- HMAC-SHA-256: FIPS 180-4 and RFC 4231 test vectors ----

@pytest.mark.parametrize("data, digest", [
    (b"abc", "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"),
    (b"", "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855"),
    (b"abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq",
     "248d6a61d20638b8e5c026930c3e6039a33ce45964ff2167f6ecedd419db06c1"),
])
def test_sha256_fips_180_4_vectors(data, digest):
    assert P.sha256(data).hex() == digest


@pytest.mark.parametrize("key, data, mac", [
    (b"\x0b" * 20, b"Hi There",
     "b0344c61d8db38535ca8afceaf0bf12b881dc200c9833da726e9376c2e32cff7"),      # RFC 4231 case 1
    (b"Jefe", b"what do ya want for nothing?",
     "5bdcc146bf60754e6a042426089575c75a003f089d2739839dec58b964ec3843"),      # case 2
    (b"\xaa" * 20, b"\xdd" * 50,
     "773ea91e36800e46854db8ebd09181a72959098b3ef8c122d9635514ced565fe"),      # case 3
    (b"\xaa" * 131, b"Test Using Larger Than Block-Size Key - Hash Key First",
     "60e431591ee0b67f0d8a26aacbf5b77f8e0bc6213728c5140546040f0ee37f54"),      # case 6
])
def test_hmac_sha256_rfc_4231_vectors(key, data, mac):
    assert P.hmac_sha256(key, data).hex() == mac


def test_sha256_across_block_boundaries_equals_hashlib():
    for n in (55, 56, 63, 64, 65, 119, 120, 1000):
        data = bytes(range(256)) * 4
        assert P.sha256(data[:n]) == hashlib.sha256(data[:n]).digest(), n


# ---- the data sequence window ----

def test_default_window_is_the_watchdog_in_resolution_steps():
    d = Driver("SRT", watchdog_s=0.05).up_to("RUNNING")   # 50 ms at 1 ms resolution
    assert d.slave.data_window == 50
    assert Driver("NRT", watchdog_s=0).up_to("RUNNING").slave.data_window == 256
    assert Driver("NRT", data_window=8).up_to("RUNNING").slave.data_window == 8


def test_a_jump_beyond_the_window_is_dropped_and_the_expected_id_kept():
    d = Driver("NRT", data_window=8).up_to("RUNNING")
    assert d.data(0, 1.0, 1, 0) == "data"
    assert d.data(9, 300.0, 1, 0) == "drop_data"           # 9 ahead of 0: beyond 8
    assert d.data(32767, 300.0, 1, 0) == "drop_data"
    assert d.data(1, 2.0, 1, 0) == "data"                  # the master's next one is taken
    assert d.data(9, 3.0, 1, 0) == "data"                  # 8 ahead: inside, 7 lost
    c = d.slave.counters()
    assert (c["data_out_of_window"], c["data_accepted"], c["data_lost"],
            c["data_out_of_order"]) == (2, 3, 7, 0)
    d.slave.apply_inputs()
    assert d.slave.values[1] == 3.0


def test_a_second_masters_nack_carries_nothing_of_the_owners_session():
    d = Driver("NRT").up_to("RUNNING")
    owner_next = d.seq
    assert owner_next > 1
    other = ("127.0.0.1", 40999)
    raw = P.encode({"type_id": "STC_register", "seq": 0, "node": 9, "state_id": 0,
                    "slave_uuid": UUID, "op_mode": 2, "major_version": 1})
    assert d.slave.feed(raw, other, 0.0) == "refused_master"
    (to, nack), = d.slave.outbox()
    assert to == other and nack["type"] == "RSP_nack"
    assert P.ERROR_NAMES[nack["error_code"]] == "PROTOCOL_ERROR_PDU_NOT_ALLOWED_IN_THIS_STATE"
    assert (nack["exp_seq_id"], nack["node"], nack["seq"]) == (0, 9, 0)  # its own id, not 5
    # the owner still gets its expected id when it is out of step
    assert d.nack("STC_stop", seq=owner_next + 3) == "INVALID_SEQUENCE_ID"


# ---- the watchdog from the run's start ----

def test_watchdog_counts_from_a_start_time_in_the_future():
    d = Driver("SRT", watchdog_s=0.05).up_to("SYNCHRONIZED")
    d.slave.set_unix_time(1_000_000)
    d.to("STC_run", "RUNNING", time=1_000_002)              # starts 2 s from now
    assert not d.slave.tick(1.9) and d.slave.state == "RUNNING"
    assert not d.slave.tick(2.049)
    d.to("STC_stop", "STOPPING", "STOPPED")                 # a stop before the start is taken
    d2 = Driver("SRT", watchdog_s=0.05).up_to("SYNCHRONIZED")
    d2.slave.set_unix_time(1_000_000)
    d2.to("STC_run", "RUNNING", time=1_000_002)
    assert d2.slave.tick(2.0501)                            # 50.1 ms after the start
    assert d2.slave.state == "ERRORRESOLVED"


# ---- the authenticated mode ----

def seal(direction: bytes, pdu: bytes, session: int, counter: int, key: bytes = KEY) -> bytes:
    """The trailer of hardware/dcp/dcp_auth.h, written from its definition."""
    sc = struct.pack("<QQ", session, counter)
    return pdu + sc + hmac.new(key, b"DCP1MAC" + direction + pdu + sc, "sha256").digest()[:16]


def opened(raw: bytes, key: bytes = KEY) -> tuple[dict, int, int]:
    pdu, sc, tag = raw[:-32], raw[-32:-16], raw[-16:]
    assert hmac.new(key, b"DCP1MAC" + b"S" + pdu + sc, "sha256").digest()[:16] == tag
    session, counter = struct.unpack("<QQ", sc)
    return P.decode(pdu), session, counter


class KeyedMaster:
    """A scripted master of a slave in the authenticated mode."""

    def __init__(self, **kw):
        self.slave = P.Slave(UUID, [(1, "input", "float64"), (10, "output", "float64")],
                             key=KEY, **kw)
        self.seq = 0
        self.counter = 0
        self.session = 0

    def send(self, fields, counter=None, session=None, key=KEY):
        fields = {"seq": self.seq, "node": 5, **fields}
        if counter is None:
            self.counter += 1
            counter = self.counter
        raw = seal(b"M", P.encode(fields), self.session if session is None else session,
                   counter, key)
        result = self.slave.feed(raw, MASTER, 0.0)
        if result != "drop_auth":  # a dropped PDU never reached the sequence check
            self.seq = (fields["seq"] + 1) & 0xFFFF
        return result, raw

    def hello_and_register(self):
        assert self.send({"type_id": "INF_state"}, session=0)[0] == "ok"
        (_, raw), = self.slave.outbox_raw()
        pdu, self.session, counter = opened(raw)
        assert pdu["type"] == "RSP_state_ack" and self.session != 0
        result, _ = self.send({"type_id": "STC_register", "state_id": 0, "slave_uuid": UUID,
                               "op_mode": 2, "major_version": 1})
        assert result == "ok"
        replies = [opened(raw) for _, raw in self.slave.outbox_raw()]
        assert [p["type"] for p, _, _ in replies] == ["RSP_ack", "NTF_state_changed"]
        assert [c for _, _, c in replies] == [counter + 1, counter + 2]   # one per PDU
        assert {s for _, s, _ in replies} == {self.session}
        return self


def test_keyed_session_replay_alteration_and_plain_pdus_are_dropped_and_counted():
    m = KeyedMaster().hello_and_register()
    ok, raw = m.send({"type_id": "CFG_time_res", "numerator": 1, "denominator": 1000})
    assert ok == "ok"
    m.slave.outbox_raw()
    assert m.slave.feed(raw, MASTER, 0.0) == "drop_auth"              # replayed as is
    altered = bytearray(raw)
    altered[5] ^= 1
    assert m.slave.feed(bytes(altered), MASTER, 0.0) == "drop_auth"   # one bit flipped
    plain = P.encode({"type_id": "CFG_time_res", "seq": m.seq, "node": 5, "numerator": 1,
                      "denominator": 1000})
    assert m.slave.feed(plain, MASTER, 0.0) == "drop_auth"             # no MAC (registered:
    assert m.slave.outbox_raw() == []                                  # no answer)
    other_key = m.send({"type_id": "CFG_time_res", "numerator": 1, "denominator": 1000},
                       key=b"another key")[0]
    assert other_key == "drop_auth"
    old_session = m.send({"type_id": "INF_state"}, session=m.session ^ 1)[0]
    assert old_session == "drop_auth"
    # reordered by the network, still new: taken once (the 64-counter window)
    late = m.counter + 1
    m.counter += 2
    assert m.send({"type_id": "INF_state"})[0] == "ok"                   # counter late + 1
    assert m.send({"type_id": "INF_state"}, counter=late)[0] == "ok"     # older, never seen
    assert m.send({"type_id": "INF_state"}, counter=late)[0] == "drop_auth"  # now a replay
    m.slave.outbox_raw()
    c = m.slave.counters()
    assert (c["auth_rejected"], c["auth_replayed"]) == (3, 3)


def test_keyed_slave_refuses_a_master_without_the_key_in_one_plain_nack():
    m = KeyedMaster()
    plain = P.encode({"type_id": "STC_register", "seq": 0, "node": 5, "state_id": 0,
                      "slave_uuid": UUID, "op_mode": 2, "major_version": 1})
    assert m.slave.feed(plain, MASTER, 0.0) == "drop_auth"
    (to, raw), = m.slave.outbox_raw()
    nack = P.decode(raw)                                   # no trailer: the master can read it
    assert to == MASTER and nack["type"] == "RSP_nack"
    assert P.ERROR_NAMES[nack["error_code"]] == "PROTOCOL_ERROR_GENERIC"
    assert m.slave.state == "ALIVE" and m.slave.counters()["auth_rejected"] == 1


def test_keyed_session_changes_when_the_slave_returns_to_alive():
    m = KeyedMaster().hello_and_register()
    first = m.session
    assert m.send({"type_id": "STC_deregister", "state_id": P.STATE["CONFIGURATION"]})[0] == "ok"
    m.slave.outbox_raw()
    # a PDU of the old session (a recorded STC_register) no longer registers anyone
    replay = m.send({"type_id": "STC_register", "state_id": 0, "slave_uuid": UUID,
                     "op_mode": 2, "major_version": 1})[0]
    assert replay == "drop_auth" and m.slave.state == "ALIVE"
    m.slave.outbox_raw()
    m.hello_and_register()
    assert m.session != first and m.slave.state == "CONFIGURATION"


# ---- the heartbeat (section 3.4.9.2) ----

def test_heartbeat_missed_in_run_ends_in_the_safe_hold():
    d = Driver("SRT", heartbeat_s=0.02).up_to("RUNNING")
    assert not d.slave.tick(10.0)                           # no INF_state yet: not armed
    d.now = 10.0
    d.ok("INF_state")
    d.now = 10.015
    d.ok("INF_state")
    assert not d.slave.tick(10.035)
    assert d.slave.tick(10.0351)                            # 20.1 ms after the last one
    assert d.slave.state == "ERRORRESOLVED"
    assert d.slave.error_code == "PROTOCOL_ERROR_HEARTBEAT_MISSED"
    off = Driver("SRT").up_to("RUNNING")
    off.ok("INF_state")
    assert not off.slave.tick(100.0) and off.slave.state == "RUNNING"
