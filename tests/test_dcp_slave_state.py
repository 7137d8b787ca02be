"""The DCP slave state machine (hardware/dcp/dcp_slave.c): the transitions the bench uses in
NRT and SRT, Table 63's not-allowed PDUs answered with the specified error code in every
state, the order of the checks of Table 107, the data path, the second-master refusal and the
link watchdog."""

from __future__ import annotations

import struct

import pytest

from hardware import protocol as P

UUID = bytes.fromhex("b5279485720d45429f29bee4d9a75ef9")
MASTER = ("127.0.0.1", 40001)
# vr, causality, type: inputs 1 (float64), 2 (int32), 3 (uint8 brake); outputs 10, 11;
# parameter 20
VARIABLES = [(1, "input", "float64"), (2, "input", "int32"), (3, "input", "uint8"),
             (10, "output", "float64"), (11, "output", "float64"), (20, "parameter", "float64")]
IN_ID, OUT_ID = 1, 2


class Driver:
    """A scripted master: numbered requests to one Slave, answers collected."""

    def __init__(self, mode="NRT", **slave_kw):
        slave_kw.setdefault("safe_values", {3: 1})
        self.slave = P.Slave(UUID, VARIABLES, **slave_kw)
        self.mode = mode
        self.seq = 0
        self.now = 0.0

    def send(self, type_name, sender=MASTER, **fields):
        fields.setdefault("seq", self.seq)
        fields.setdefault("node", 5)
        if type_name.startswith("STC_") and "state_id" not in fields:
            fields["state_id"] = P.STATE[self.slave.state]
        self.seq = (fields["seq"] + 1) & 0xFFFF
        raw = P.encode({"type_id": type_name, **fields})
        return self.feed(raw, sender)

    def feed(self, raw, sender=MASTER):
        result = self.slave.feed(raw, sender, self.now)
        return result, self.slave.outbox()

    def ok(self, type_name, **fields):
        result, out = self.send(type_name, **fields)
        assert result == "ok", (type_name, result, out)
        assert out[0][1]["type"] in ("RSP_ack", "RSP_state_ack", "RSP_error_ack"), out
        return out

    def nack(self, type_name, **fields) -> str:
        result, out = self.send(type_name, **fields)
        assert result == "nack" and len(out) == 1 and out[0][1]["type"] == "RSP_nack", out
        return P.ERROR_NAMES[out[0][1]["error_code"]]

    def data(self, seq, *values, data_id=IN_ID, sender=MASTER, payload=None):
        if payload is None:
            payload = struct.pack("<diB", *values)
        raw = P.encode({"type_id": "DAT_input_output", "seq": seq, "data_id": data_id,
                        "payload": payload})
        return self.slave.feed(raw, sender, self.now)

    # the bench's sequence, step by step
    def register(self):
        out = self.ok("STC_register", state_id=0, slave_uuid=UUID,
                      op_mode=P.OP_MODES[self.mode], major_version=1, minor_version=0)
        assert [m[1]["state_id"] for m in out[1:]] == [P.STATE["CONFIGURATION"]]
        return self

    def configure_io(self, steps=1):
        self.ok("CFG_time_res", numerator=1, denominator=1000)
        self.ok("CFG_scope", data_id=IN_ID, scope=0)
        for pos, (vr, t) in enumerate([(1, "float64"), (2, "int32"), (3, "uint8")]):
            self.ok("CFG_input", data_id=IN_ID, pos=pos, vr=vr,
                    source_data_type=P.DATA_TYPES[t])
        self.ok("CFG_source_network_information", data_id=IN_ID, transport_protocol=0,
                port=50000, ip_address=P.ip_to_int("127.0.0.1"))
        self.ok("CFG_scope", data_id=OUT_ID, scope=0)
        self.ok("CFG_output", data_id=OUT_ID, pos=0, vr=10)
        self.ok("CFG_output", data_id=OUT_ID, pos=1, vr=11)
        if self.mode != "NRT":
            self.ok("CFG_steps", data_id=OUT_ID, steps=steps)
        self.ok("CFG_target_network_information", data_id=OUT_ID, transport_protocol=0,
                port=MASTER[1], ip_address=P.ip_to_int(MASTER[0]))
        self.ok("CFG_parameter", vr=20, source_data_type=P.DATA_TYPES["float64"],
                payload=struct.pack("<d", 4.5))
        return self

    def to(self, type_name, *states, **fields):
        out = self.ok(type_name, **fields)
        ntf = [P.STATES[m[1]["state_id"]] for m in out if m[1]["type"] == "NTF_state_changed"]
        assert ntf == list(states), (type_name, ntf)
        assert self.slave.state == states[-1]
        return out

    def up_to(self, target):
        """Drive the slave from ALIVE to `target` along the bench's path."""
        path = [("CONFIGURATION", lambda: self.register().configure_io()),
                ("PREPARED", lambda: self.to("STC_prepare", "PREPARING", "PREPARED")),
                ("CONFIGURED", lambda: self.to("STC_configure", "CONFIGURING", "CONFIGURED")),
                ("INITIALIZED", lambda: self.to("STC_initialize", "INITIALIZING", "INITIALIZED")),
                ("SYNCHRONIZED", lambda: (self.to("STC_send_outputs", "SENDING_I", "CONFIGURED"),
                                          self.to("STC_run", "SYNCHRONIZING", "SYNCHRONIZED",
                                                  time=0))),
                ("RUNNING", lambda: self.to("STC_run", "RUNNING", time=0)),
                ("COMPUTED", lambda: (self.data(0, 1.0, 2, 0),
                                      self.to("STC_do_step", "COMPUTING", "COMPUTED", steps=1))),
                ("STOPPED", lambda: self.to("STC_stop", "STOPPING", "STOPPED"))]
        if target == "ALIVE":
            return self
        if target == "ERRORRESOLVED":
            self.up_to("RUNNING")
            self.slave.fail("PROTOCOL_ERROR_GENERIC")
            self.slave.outbox()
            return self
        for state, step in path:
            if self.mode == "SRT" and state == "COMPUTED":
                continue
            step()
            if state == target:
                return self
        raise AssertionError(target)


def test_nrt_sequence_the_bench_uses():
    d = Driver("NRT")
    d.up_to("CONFIGURATION")
    assert d.slave.values[20] == 4.5  # CFG_parameter delivered
    d.to("STC_prepare", "PREPARING", "PREPARED")
    d.to("STC_configure", "CONFIGURING", "CONFIGURED")
    assert d.data(0, 0.25, -3, 1) == "data"
    d.to("STC_initialize", "INITIALIZING", "INITIALIZED")
    assert d.slave.values[1] == 0.25 and d.slave.values[2] == -3 and d.slave.values[3] == 1
    d.slave.values.update({10: 1.5, 11: -7.0})
    out = d.to("STC_send_outputs", "SENDING_I", "CONFIGURED")
    dat = [m for m in out if m[1]["type"] == "DAT_input_output"]
    assert len(dat) == 1 and dat[0][0] == MASTER
    assert dat[0][1]["data_id"] == OUT_ID and struct.unpack("<dd", dat[0][1]["payload"]) == (1.5, -7.0)
    d.to("STC_run", "SYNCHRONIZING", "SYNCHRONIZED", time=0)
    d.to("STC_run", "RUNNING", time=0)
    for k in range(1, 4):
        assert d.data(k, 0.5 * k, k, 0) == "data"
        d.slave.values[10] = 10.0 * k
        d.to("STC_do_step", "COMPUTING", "COMPUTED", steps=1)
        assert d.slave.calls[-1] == ("do_step", 1) and d.slave.values[1] == 0.5 * k
        out = d.to("STC_send_outputs", "SENDING_D", "RUNNING")
        payloads = [m[1] for m in out if m[1]["type"] == "DAT_input_output"]
        assert [p["seq"] for p in payloads] == [k]  # seq 0 went out in SENDING_I
        assert struct.unpack("<dd", payloads[0]["payload"])[0] == 10.0 * k
    d.to("STC_stop", "STOPPING", "STOPPED")
    d.to("STC_reset", "CONFIGURATION")
    assert ("reset", P.STATE["CONFIGURATION"]) in d.slave.calls
    d.to("STC_deregister", "ALIVE")
    assert d.slave.counters()["nacks"] == 0


def test_do_step_from_synchronized_returns_there_history():
    d = Driver("NRT").up_to("SYNCHRONIZED")
    d.to("STC_do_step", "COMPUTING", "COMPUTED", steps=1)
    d.to("STC_send_outputs", "SENDING_D", "SYNCHRONIZED")


def test_srt_sequence_publishes_each_due_step_and_applies_inputs():
    d = Driver("SRT")
    d.register().configure_io(steps=2)
    d.to("STC_prepare", "PREPARING", "PREPARED")
    d.to("STC_configure", "CONFIGURING", "CONFIGURED")
    d.to("STC_run", "SYNCHRONIZING", "SYNCHRONIZED", time=0)
    d.to("STC_run", "RUNNING", time=0)
    assert d.nack("STC_do_step", steps=1) == "PROTOCOL_ERROR_PDU_NOT_ALLOWED_IN_THIS_STATE"
    sent = [d.slave.publish(tick) for tick in range(6)]
    assert sent == [1, 0, 1, 0, 1, 0]  # CFG_steps = 2: every second resolution step
    assert [m[1]["seq"] for m in d.slave.outbox()] == [0, 1, 2]
    assert d.data(0, 3.0, 4, 0) == "data"
    assert d.slave.apply_inputs() == 1 and d.slave.values[1] == 3.0


def test_srt_prepare_needs_steps_and_nrt_refuses_cfg_steps():
    d = Driver("SRT").register()
    d.ok("CFG_scope", data_id=OUT_ID, scope=0)
    d.ok("CFG_output", data_id=OUT_ID, pos=0, vr=10)
    d.ok("CFG_target_network_information", data_id=OUT_ID, transport_protocol=0, port=1,
         ip_address=1)
    assert d.nack("STC_prepare") == "INCOMPLETE_CONFIG_STEPS"
    n = Driver("NRT").register()
    assert n.nack("CFG_steps", data_id=OUT_ID, steps=1) == "PROTOCOL_ERROR_PDU_NOT_ALLOWED_IN_THIS_STATE"


# Table 63, written out independently of the C table: requests a slave may receive per state.
ALLOWED = {
    "ALIVE": {"STC_register", "INF_state"},
    "CONFIGURATION": {"STC_deregister", "STC_prepare", "INF_state", "CFG_time_res",
                      "CFG_input", "CFG_output", "CFG_clear", "CFG_target_network_information",
                      "CFG_source_network_information", "CFG_parameter", "CFG_scope"},
    "PREPARED": {"STC_configure", "STC_stop", "INF_state"},
    "CONFIGURED": {"STC_initialize", "STC_run", "STC_stop", "INF_state"},
    "INITIALIZED": {"STC_send_outputs", "STC_stop", "INF_state"},
    "SYNCHRONIZED": {"STC_run", "STC_do_step", "STC_stop", "INF_state"},
    "RUNNING": {"STC_do_step", "STC_stop", "INF_state"},
    "COMPUTED": {"STC_send_outputs", "STC_stop", "INF_state"},
    "STOPPED": {"STC_deregister", "STC_reset", "INF_state"},
    "ERRORRESOLVED": {"STC_deregister", "STC_reset", "INF_state", "INF_error"},
}
UNSUPPORTED = {"INF_log", "CFG_logging", "CFG_tunable_parameter", "CFG_param_network_information"}
REQUESTS = [n for n in P.TYPES if n[:3] in ("STC", "CFG", "INF")]


def _valid_request_fields(name):
    """Fields that make the request pass every semantic check but the state one."""
    return {"STC_register": dict(slave_uuid=UUID, op_mode=2, major_version=1),
            "STC_do_step": dict(steps=1), "CFG_steps": dict(steps=1, data_id=OUT_ID),
            "CFG_time_res": dict(numerator=1, denominator=1000),
            "CFG_input": dict(data_id=IN_ID, vr=1, source_data_type=9),
            "CFG_output": dict(data_id=OUT_ID, vr=10),
            "CFG_target_network_information": dict(port=1, ip_address=1),
            "CFG_source_network_information": dict(port=1),
            "CFG_parameter": dict(vr=20, source_data_type=9, payload=bytes(8))}.get(name, {})


@pytest.mark.parametrize("state", list(ALLOWED))
def test_not_allowed_pdus_get_the_specified_nack_in_every_state(state):
    for name in REQUESTS:
        d = Driver("NRT").up_to(state)
        assert d.slave.state == state
        before = d.slave.state
        fields = _valid_request_fields(name)
        if name == "STC_register" and state != "ALIVE":
            fields["state_id"] = P.STATE["ALIVE"]
        result, out = d.send(name, **fields)
        if name in UNSUPPORTED:
            expected = "NOT_SUPPORTED_PDU"
        elif name in ALLOWED[state]:
            assert result == "ok", (state, name, out)
            continue
        else:
            expected = "PROTOCOL_ERROR_PDU_NOT_ALLOWED_IN_THIS_STATE"
        assert result == "nack" and len(out) == 1, (state, name, out)
        to, nack = out[0]
        assert to == MASTER and nack["type"] == "RSP_nack"
        assert P.ERROR_NAMES[nack["error_code"]] == expected, (state, name)
        assert nack["seq"] == fields.get("seq", d.seq - 1)
        assert d.slave.state == before


def test_inf_error_answers_with_rsp_error_ack_only_in_the_error_superstate():
    d = Driver("NRT").up_to("ERRORRESOLVED")
    out = d.ok("INF_error")
    assert out[0][1]["type"] == "RSP_error_ack"
    assert P.ERROR_NAMES[out[0][1]["error_code"]] == "PROTOCOL_ERROR_GENERIC"
    r = Driver("NRT").up_to("RUNNING")
    assert r.nack("INF_error") == "PROTOCOL_ERROR_PDU_NOT_ALLOWED_IN_THIS_STATE"


def test_inf_state_reports_the_state_and_in_alive_signs_with_the_addressed_id():
    d = Driver("NRT")
    out = d.ok("INF_state", node=9)
    assert out[0][1]["type"] == "RSP_state_ack" and out[0][1]["node"] == 9
    assert out[0][1]["state_id"] == P.STATE["ALIVE"]
    d.up_to("RUNNING")
    assert d.ok("INF_state")[0][1]["state_id"] == P.STATE["RUNNING"]


def test_order_of_checks_receiver_sequence_support_length_state():
    d = Driver("NRT").register()
    # 1: wrong receiver -> dropped silently, counted
    result, out = d.send("STC_prepare", node=6)
    assert result == "drop_receiver" and out == []
    # 2: a wrong sequence id beats everything after it
    d.seq = 100
    raw = P.encode({"type_id": "STC_prepare", "seq": 100, "node": 5, "state_id": 1})
    result, out = d.feed(raw + b"\x00")
    assert P.ERROR_NAMES[out[0][1]["error_code"]] == "INVALID_SEQUENCE_ID"
    assert out[0][1]["exp_seq_id"] == 1  # the last valid (0, STC_register) + 1
    d.seq = 1
    # 3: support beats length
    raw = P.encode({"type_id": "CFG_logging", "seq": 1, "node": 5})
    assert P.ERROR_NAMES[d.feed(raw + b"\x00")[1][0][1]["error_code"]] == "NOT_SUPPORTED_PDU"
    # 4: length beats state (STC_configure is not allowed in CONFIGURATION either)
    raw = P.encode({"type_id": "STC_configure", "seq": 2, "node": 5, "state_id": 1})
    assert P.ERROR_NAMES[d.feed(raw[:-1])[1][0][1]["error_code"]] == "INVALID_LENGTH"
    # 5: state beats semantics (wrong state_id)
    raw = P.encode({"type_id": "STC_configure", "seq": 3, "node": 5, "state_id": 7})
    assert P.ERROR_NAMES[d.feed(raw)[1][0][1]["error_code"]] == \
        "PROTOCOL_ERROR_PDU_NOT_ALLOWED_IN_THIS_STATE"
    # 6: semantics
    d.seq = 4
    assert d.nack("STC_prepare", state_id=3) == "INVALID_STATE_ID"
    assert d.slave.counters()["dropped_receiver"] == 1


def test_register_error_codes_in_table_110_order():
    d = Driver("NRT")
    base = dict(state_id=0, slave_uuid=UUID, op_mode=2, major_version=1, minor_version=0)
    for change, code in [(dict(state_id=1, slave_uuid=bytes(16)), "INVALID_STATE_ID"),
                         (dict(slave_uuid=bytes(16), op_mode=0), "INVALID_UUID"),
                         (dict(op_mode=0, major_version=2), "INVALID_OP_MODE"),
                         (dict(major_version=2, minor_version=1), "INVALID_MAJOR_VERSION"),
                         (dict(minor_version=1), "INVALID_MINOR_VERSION")]:
        assert d.nack("STC_register", **{**base, **change}) == code
    assert d.slave.state == "ALIVE"
    result, _ = d.send("STC_register", node=0, **base)
    assert result == "drop_receiver"  # id 0 is the master's


def test_configuration_error_codes():
    d = Driver("NRT").register()
    assert d.nack("CFG_time_res", numerator=1, denominator=0) == "INVALID_TIME_RESOLUTION"
    assert d.nack("CFG_time_res", numerator=1, denominator=100) == "INVALID_TIME_RESOLUTION"
    d.ok("CFG_time_res", numerator=2, denominator=2000)  # the same resolution, fixed
    assert d.nack("CFG_input", data_id=1, vr=10, source_data_type=9) == "INVALID_VALUE_REFERENCE"
    assert d.nack("CFG_input", data_id=1, vr=2, source_data_type=9) == "INVALID_SOURCE_DATA_TYPE"
    assert d.nack("CFG_input", data_id=1, vr=1, source_data_type=10) == "INVALID_SOURCE_DATA_TYPE"
    assert d.nack("CFG_output", data_id=2, vr=1) == "INVALID_VALUE_REFERENCE"
    assert d.nack("CFG_scope", data_id=1, scope=3) == "INVALID_SCOPE"
    assert d.nack("CFG_source_network_information", data_id=1, transport_protocol=4,
                  port=1) == "INVALID_TRANSPORT_PROTOCOL"
    assert d.nack("CFG_target_network_information", data_id=1, port=0,
                  ip_address=1) == "INVALID_NETWORK_INFORMATION"
    assert d.nack("CFG_parameter", vr=1, source_data_type=9, payload=bytes(8)) == \
        "INVALID_VALUE_REFERENCE"
    assert d.nack("CFG_parameter", vr=20, source_data_type=9, payload=bytes(4)) == "INVALID_PAYLOAD"


@pytest.mark.parametrize("missing,code", [
    ("pos1", "INCOMPLETE_CONFIG_GAP_INPUT_POS"),
    ("source", "INCOMPLETE_CONFIG_NW_INFO_INPUT"),
    ("target", "INCOMPLETE_CONFIG_NW_INFO_OUTPUT"),
    ("scope", "INCOMPLETE_CONFIG_SCOPE")])
def test_prepare_refuses_an_incomplete_configuration(missing, code):
    d = Driver("NRT").register()
    if missing != "scope":
        d.ok("CFG_scope", data_id=IN_ID, scope=0)
        d.ok("CFG_scope", data_id=OUT_ID, scope=0)
    d.ok("CFG_input", data_id=IN_ID, pos=0, vr=1, source_data_type=9)
    if missing != "pos1":
        d.ok("CFG_input", data_id=IN_ID, pos=1, vr=2, source_data_type=6)
    d.ok("CFG_input", data_id=IN_ID, pos=2, vr=3, source_data_type=0)
    if missing != "source":
        d.ok("CFG_source_network_information", data_id=IN_ID, port=5)
    d.ok("CFG_output", data_id=OUT_ID, pos=0, vr=10)
    if missing != "target":
        d.ok("CFG_target_network_information", data_id=OUT_ID, port=5, ip_address=1)
    assert d.nack("STC_prepare") == code
    assert d.slave.state == "CONFIGURATION"


def test_run_and_do_step_semantics():
    d = Driver("SRT").register().configure_io()
    d.to("STC_prepare", "PREPARING", "PREPARED")
    d.to("STC_configure", "CONFIGURING", "CONFIGURED")
    d.slave.set_unix_time(1_800_000_000)
    assert d.nack("STC_run", time=1_799_999_999) == "INVALID_START_TIME"
    d.to("STC_run", "SYNCHRONIZING", "SYNCHRONIZED", time=1_800_000_005)
    assert d.slave.calls[-1] == ("run", 1_800_000_005, P.STATE["SYNCHRONIZING"])
    n = Driver("NRT").up_to("RUNNING")
    assert n.nack("STC_do_step", steps=0) == "INVALID_STEPS"
    n.to("STC_do_step", "COMPUTING", "COMPUTED", steps=1)
    n.to("STC_send_outputs", "SENDING_D", "RUNNING")
    assert n.nack("STC_do_step", steps=2) == "NOT_SUPPORTED_VARIABLE_STEPS"


def test_a_second_master_is_refused_until_deregistered():
    d = Driver("NRT").up_to("RUNNING")
    intruder = ("127.0.0.1", 40999)
    raw = P.encode({"type_id": "STC_register", "seq": 0, "node": 5, "slave_uuid": UUID,
                    "op_mode": 2, "major_version": 1})
    result, out = d.feed(raw, intruder)
    assert result == "refused_master" and out[0][0] == intruder
    assert P.ERROR_NAMES[out[0][1]["error_code"]] == "PROTOCOL_ERROR_PDU_NOT_ALLOWED_IN_THIS_STATE"
    # anything else from it is dropped, data included
    stop = P.encode({"type_id": "STC_stop", "seq": d.seq, "node": 5, "state_id": 0x0B})
    assert d.feed(stop, intruder) == ("drop_foreign", [])
    assert d.data(1, 1.0, 1, 1, sender=intruder) == "drop_foreign"
    assert d.slave.state == "RUNNING"
    c = d.slave.counters()
    assert c["refused_master"] == 1 and c["dropped_foreign"] == 2
    d.to("STC_stop", "STOPPING", "STOPPED")
    d.to("STC_deregister", "ALIVE")
    assert d.feed(raw, intruder)[0] == "ok"


def test_malformed_datagrams_are_dropped_and_counted():
    d = Driver("NRT").up_to("CONFIGURATION")
    before = d.slave.counters()
    assert d.feed(b"")[0] == "drop_short"
    assert d.feed(b"\x03\x00")[0] == "drop_short"        # no room for seq and receiver
    assert d.feed(bytes([0x30]) + bytes(10))[0] == "drop_type"
    assert d.feed(bytes([0xF0]) + bytes(P.MAX_PDU))[0] == "drop_oversize"
    assert d.feed(P.encode({"type_id": "RSP_ack", "seq": 1, "node": 5}))[0] == "drop_not_for_slave"
    assert d.feed(P.encode({"type_id": "NTF_state_changed", "node": 5}))[0] == "drop_not_for_slave"
    c = d.slave.counters()
    assert c["dropped_short"] - before["dropped_short"] == 2
    assert c["dropped_type"] == 1 and c["dropped_oversize"] == 1
    assert c["dropped_not_for_slave"] == 2
    assert d.slave.outbox() == [] and d.slave.state == "CONFIGURATION"


def test_data_sequence_lengths_and_ids_are_checked_and_counted():
    d = Driver("NRT").up_to("RUNNING")
    assert d.data(0, 1.0, 1, 0) == "data"
    assert d.data(0, 9.0, 9, 0) == "drop_data"      # duplicate
    assert d.data(3, 3.0, 3, 0) == "data"           # 1 and 2 lost
    assert d.data(2, 2.0, 2, 0) == "drop_data"      # older than the newest
    assert d.data(4, payload=b"abc") == "drop_data"  # 3 bytes, 13 expected
    assert d.data(5, 1.0, 1, 0, data_id=9) == "drop_data"
    assert d.data(0xFFFF, 5.0, 5, 0) == "drop_data"  # far behind (serial arithmetic)
    d.to("STC_do_step", "COMPUTING", "COMPUTED", steps=1)
    assert d.slave.values[1] == 3.0                 # the newest taken
    c = d.slave.counters()
    assert (c["data_accepted"], c["data_duplicate"], c["data_lost"], c["data_out_of_order"],
            c["data_bad_length"], c["data_unknown_id"]) == (2, 1, 2, 2, 1, 1)


def test_data_in_stopped_is_ignored():
    d = Driver("NRT").up_to("STOPPED")
    assert d.data(7, 1.0, 1, 0) == "drop_data"
    assert d.slave.counters()["data_ignored"] == 1


def test_wire_types_are_converted_to_the_variable_types():
    d = Driver("NRT").register()
    d.ok("CFG_scope", data_id=IN_ID, scope=0)
    d.ok("CFG_input", data_id=IN_ID, pos=0, vr=1, source_data_type=P.DATA_TYPES["float32"])
    d.ok("CFG_input", data_id=IN_ID, pos=1, vr=2, source_data_type=P.DATA_TYPES["int16"])
    d.ok("CFG_source_network_information", data_id=IN_ID, port=5)
    d.to("STC_prepare", "PREPARING", "PREPARED")
    raw = P.encode({"type_id": "DAT_input_output", "seq": 0, "data_id": IN_ID,
                    "payload": struct.pack("<fh", 0.75, -1234)})
    assert d.feed(raw)[0] == "drop_data"  # PREPARED: not yet considered
    d.to("STC_configure", "CONFIGURING", "CONFIGURED")
    assert d.feed(raw)[0] == "data"
    d.to("STC_initialize", "INITIALIZING", "INITIALIZED")
    assert d.slave.values[1] == 0.75 and d.slave.values[2] == -1234


def test_watchdog_sends_the_slave_to_safe_hold_until_reset():
    d = Driver("SRT", watchdog_s=0.05)
    d.up_to("RUNNING")
    d.now = 0.0
    assert d.data(0, 1.0, 1, 0) == "data"
    assert not d.slave.tick(0.04)
    d.now = 0.04
    assert d.data(1, 1.0, 1, 0) == "data" and not d.slave.tick(0.089)
    assert d.slave.tick(0.0901)                    # 50.1 ms after the last input
    out = d.slave.outbox()
    assert [P.STATES[m[1]["state_id"]] for m in out] == ["ERRORHANDLING", "ERRORRESOLVED"]
    assert all(m[0] == MASTER for m in out)
    assert d.slave.values[3] == 1                  # the configured hold value
    assert d.slave.watchdog_fired_s == pytest.approx(0.0901)
    assert d.slave.error_code == "PROTOCOL_ERROR_GENERIC"
    assert d.data(2, 5.0, 5, 0) == "drop_data"     # inputs no longer taken
    assert d.slave.publish(0) == 0                 # no outputs in the error superstate
    assert not d.slave.tick(10.0)
    assert d.nack("STC_stop") == "PROTOCOL_ERROR_PDU_NOT_ALLOWED_IN_THIS_STATE"
    d.to("STC_reset", "CONFIGURATION")


def test_watchdog_is_not_armed_before_running_and_off_when_zero():
    d = Driver("SRT", watchdog_s=0.05).up_to("SYNCHRONIZED")
    assert not d.slave.tick(100.0)
    off = Driver("SRT", watchdog_s=0).up_to("RUNNING")
    assert not off.slave.tick(100.0) and off.slave.state == "RUNNING"


def test_max_consecutive_missed_data_pdus_is_a_property_violation():
    d = Driver("NRT", max_consec_missed=2).up_to("RUNNING")
    assert d.data(0, 1.0, 1, 0) == "data"
    assert d.data(3, 1.0, 1, 0) == "data" and d.slave.state == "RUNNING"   # 2 missed
    assert d.data(7, 1.0, 1, 0) == "data"                                  # 3 missed
    assert d.slave.state == "ERRORRESOLVED"
    assert d.slave.error_code == "PROTOCOL_ERROR_PROPERTY_VIOLATED"


def test_a_failing_host_step_is_an_error_of_the_slave():
    d = Driver("NRT").up_to("RUNNING")
    d.slave.failing.add("do_step")
    out = d.ok("STC_do_step", state_id=P.STATE["RUNNING"], steps=1)
    states = [P.STATES[m[1]["state_id"]] for m in out[1:]]
    assert states == ["COMPUTING", "ERRORHANDLING", "ERRORRESOLVED"]
