"""DCP 1.0 codec (hardware/dcp/dcp_codec.c): the reference library's datagrams decode to the
fields the captures list and re-encode to the same bytes; every PDU type's byte layout matches
the specification's table; round trips; truncated, oversized and unknown datagrams rejected."""

from __future__ import annotations

import random
import re
import struct
import uuid as uuidlib
from pathlib import Path

import pytest

from hardware import protocol as P

# the reference library's datagrams, copied into the repository (its header says from where)
CAPTURES = Path(__file__).resolve().parent / "data" / "dcp_pdu_captures.txt"

# capture field name -> the decoded dict's key
_ALIASES = {"pdu_seq_id": "seq", "resp_seq_id": "seq", "receiver": "node", "sender": "node",
            "target_vr": "vr", "source_vr": "vr", "start_time": "time"}


def _captures() -> list[tuple[bytes, str]]:
    lines = CAPTURES.read_text().splitlines()
    out = []
    for i, line in enumerate(lines):
        m = re.match(r"^\S+ -> \S+\s+((?:[0-9a-f]{2} ?)+)$", line.strip())
        if m:
            out.append((bytes.fromhex(m.group(1)), lines[i + 1].strip()))
    return out


def _expected_fields(decoded_line: str) -> tuple[str, int, dict]:
    tokens = decoded_line.split()
    assert tokens[0].startswith("type_id=")
    type_id = int(tokens[0].split("=")[1], 16)
    name = tokens[1]
    fields: dict = {}
    length = None
    rest = " ".join(tokens[2:])
    # "key=value" pairs; payload may hold spaces (hex bytes) until the next key
    for m in re.finditer(r"(\w+(?:\([^)]*\))?)=((?:[0-9a-fA-F]{2}(?: |$))+|\S+)", rest):
        key, value = m.group(1), m.group(2).strip()
        base = key.split("(")[0]
        if base == "len":
            length = int(value)
        elif base == "slave_uuid":
            fields["slave_uuid"] = uuidlib.UUID(value).bytes
        elif base == "state_id":
            fields["state_id"] = P.STATE[value]
        elif base == "op_mode":
            fields["op_mode"] = P.OP_MODES[value]
        elif base == "scope":
            fields["scope"] = P.SCOPES[value]
        elif base == "source_data_type":
            fields["source_data_type"] = P.DATA_TYPES[value]
        elif base == "ip_address":
            fields["ip_address"] = int(value, 16)
        elif base == "error_code":
            fields["error_code"] = int(value, 16)
        elif base == "payload":
            fields["payload"] = bytes.fromhex(value)
        elif base == "payload_as_float64":
            fields["payload_as_float64"] = float(value)
        else:
            fields[_ALIASES.get(base, base)] = int(value, 0)
    return name, type_id, {"len": length, **fields}


CAPTURED = _captures()


def test_captures_file_has_one_datagram_of_each_kind():
    names = {_expected_fields(line)[0] for _, line in CAPTURED}
    assert {"STC_register", "RSP_ack", "NTF_state_changed", "CFG_scope", "CFG_input",
            "CFG_output", "CFG_steps", "CFG_time_res", "CFG_source_network_information",
            "CFG_target_network_information", "STC_prepare", "STC_configure", "STC_run",
            "DAT_input_output", "STC_stop", "STC_deregister", "RSP_nack"} <= names


@pytest.mark.parametrize("raw,line", CAPTURED, ids=[f"{i}-{l.split()[1]}" for i, (_, l) in
                                                     enumerate(CAPTURED)])
def test_capture_decodes_to_its_listed_fields_and_reencodes_to_the_same_bytes(raw, line):
    name, type_id, fields = _expected_fields(line)
    decoded = P.decode(raw)
    assert decoded["type"] == name and decoded["type_id"] == type_id
    length = fields.pop("len")
    if length is not None:
        assert len(raw) == length
    as_float = fields.pop("payload_as_float64", None)
    if as_float is not None:
        assert struct.unpack("<d", decoded["payload"])[0] == as_float
    for key, value in fields.items():
        assert decoded[key] == value, f"{name}: {key}"
    again = {k: v for k, v in decoded.items() if k != "type"}
    assert P.encode(again) == raw


# Each PDU's fields at the byte positions of its table in section 3.3.7 (first byte, size,
# field, value); the value's bytes are written little-endian (section 3.1.11).
UUID = bytes(range(0xA0, 0xB0))
LAYOUTS = {
    "STC_register": [(1, 2, "seq", 0x1234), (3, 1, "node", 7), (4, 1, "state_id", 0),
                     (5, 16, "slave_uuid", UUID), (21, 1, "op_mode", 2),
                     (22, 1, "major_version", 1), (23, 1, "minor_version", 0)],
    "STC_deregister": [(1, 2, "seq", 0xBEEF), (3, 1, "node", 9), (4, 1, "state_id", 0x10)],
    "STC_prepare": [(1, 2, "seq", 2), (3, 1, "node", 3), (4, 1, "state_id", 1)],
    "STC_configure": [(1, 2, "seq", 3), (3, 1, "node", 3), (4, 1, "state_id", 3)],
    "STC_initialize": [(1, 2, "seq", 4), (3, 1, "node", 3), (4, 1, "state_id", 5)],
    "STC_run": [(1, 2, "seq", 5), (3, 1, "node", 3), (4, 1, "state_id", 5),
                (5, 8, "time", 0x0102030405060708)],
    "STC_do_step": [(1, 2, "seq", 6), (3, 1, "node", 3), (4, 1, "state_id", 0x0B),
                    (5, 4, "steps", 0xA1B2C3D4)],
    "STC_send_outputs": [(1, 2, "seq", 7), (3, 1, "node", 3), (4, 1, "state_id", 0x0D)],
    "STC_stop": [(1, 2, "seq", 8), (3, 1, "node", 3), (4, 1, "state_id", 0x0B)],
    "STC_reset": [(1, 2, "seq", 9), (3, 1, "node", 3), (4, 1, "state_id", 0x12)],
    "INF_state": [(1, 2, "seq", 10), (3, 1, "node", 3)],
    "INF_error": [(1, 2, "seq", 11), (3, 1, "node", 3)],
    "INF_log": [(1, 2, "seq", 12), (3, 1, "node", 3), (4, 1, "log_category", 4),
                (5, 1, "log_max_num", 20)],
    "CFG_time_res": [(1, 2, "seq", 13), (3, 1, "node", 3), (4, 4, "numerator", 1),
                     (8, 4, "denominator", 1000)],
    "CFG_steps": [(1, 2, "seq", 14), (3, 1, "node", 3), (4, 4, "steps", 5),
                  (8, 2, "data_id", 0x0302)],
    "CFG_input": [(1, 2, "seq", 15), (3, 1, "node", 3), (4, 2, "data_id", 2), (6, 2, "pos", 7),
                  (8, 8, "vr", 0x1122334455667788), (16, 1, "source_data_type", 9)],
    "CFG_output": [(1, 2, "seq", 16), (3, 1, "node", 3), (4, 2, "data_id", 2),
                   (6, 2, "pos", 1), (8, 8, "vr", 0x8877665544332211)],
    "CFG_clear": [(1, 2, "seq", 17), (3, 1, "node", 3)],
    "CFG_target_network_information": [(1, 2, "seq", 18), (3, 1, "node", 3),
                                       (4, 2, "data_id", 4), (6, 1, "transport_protocol", 0),
                                       (7, 2, "port", 50001), (9, 4, "ip_address", 0xC0A80102)],
    "CFG_source_network_information": [(1, 2, "seq", 19), (3, 1, "node", 3),
                                       (4, 2, "data_id", 4), (6, 1, "transport_protocol", 0),
                                       (7, 2, "port", 50002), (9, 4, "ip_address", 0x7F000001)],
    "CFG_parameter": [(1, 2, "seq", 20), (3, 1, "node", 3), (4, 8, "vr", 42),
                      (12, 1, "source_data_type", 9), (13, 8, "payload", struct.pack("<d", 2.5))],
    "CFG_tunable_parameter": [(1, 2, "seq", 21), (3, 1, "node", 3), (4, 2, "param_id", 6),
                              (6, 2, "pos", 2), (8, 8, "vr", 77), (16, 1, "source_data_type", 6)],
    "CFG_param_network_information": [(1, 2, "seq", 22), (3, 1, "node", 3),
                                      (4, 2, "param_id", 6), (6, 1, "transport_protocol", 0),
                                      (7, 2, "port", 50003), (9, 4, "ip_address", 0x0A000001)],
    "CFG_logging": [(1, 2, "seq", 23), (3, 1, "node", 3), (4, 1, "log_category", 1),
                    (5, 1, "log_level", 2), (6, 1, "log_mode", 1)],
    "CFG_scope": [(1, 2, "seq", 24), (3, 1, "node", 3), (4, 2, "data_id", 5), (6, 1, "scope", 2)],
    "RSP_ack": [(1, 2, "seq", 25), (3, 1, "node", 3)],
    "RSP_nack": [(1, 2, "seq", 26), (3, 1, "node", 3), (4, 2, "exp_seq_id", 27),
                 (6, 2, "error_code", 0x2013)],
    "RSP_state_ack": [(1, 2, "seq", 28), (3, 1, "node", 3), (4, 1, "state_id", 0x0B)],
    "RSP_error_ack": [(1, 2, "seq", 29), (3, 1, "node", 3), (4, 2, "error_code", 0x1001)],
    "RSP_log_ack": [(1, 2, "seq", 30), (3, 1, "node", 3), (4, 5, "payload", b"\x01\x02\x03\x04\x05")],
    "NTF_state_changed": [(1, 1, "node", 3), (2, 1, "state_id", 0x12)],
    "NTF_log": [(1, 1, "node", 3), (2, 8, "time", 1700000000), (10, 1, "log_template_id", 9),
                (11, 3, "payload", b"xyz")],
    "DAT_input_output": [(1, 2, "seq", 0xFFFF), (3, 2, "data_id", 0x0A0B),
                         (5, 16, "payload", struct.pack("<dd", 1.5, -2.25))],
    "DAT_parameter": [(1, 2, "seq", 31), (3, 2, "param_id", 6), (5, 4, "payload", b"\x00\x01\x02\x03")],
}


def _layout_bytes(type_name: str) -> tuple[dict, bytes]:
    spec = LAYOUTS[type_name]
    size = max(first + n for first, n, _, _ in spec)
    raw = bytearray(size)
    raw[0] = P.TYPES[type_name]
    fields = {"type_id": type_name}
    for first, n, name, value in spec:
        fields[name] = value
        raw[first:first + n] = value if isinstance(value, bytes) else value.to_bytes(n, "little")
    return fields, bytes(raw)


def test_every_pdu_type_has_a_layout_test():
    assert set(LAYOUTS) == set(P.TYPES)


@pytest.mark.parametrize("type_name", sorted(LAYOUTS))
def test_byte_layout_matches_the_specification_table(type_name):
    fields, raw = _layout_bytes(type_name)
    assert P.encode(fields) == raw
    decoded = P.decode(raw)
    for key, value in fields.items():
        if key != "type_id":
            assert decoded[key] == value, key
    assert P.encode({k: v for k, v in decoded.items() if k != "type"}) == raw


@pytest.mark.parametrize("type_name", sorted(LAYOUTS))
def test_truncated_and_extended_datagrams_are_rejected(type_name):
    _, raw = _layout_bytes(type_name)
    minimum = P.library().dcp_min_length(P.TYPES[type_name])
    for n in range(1, minimum):
        assert P.decode_status(raw[:n]) == -3, n  # truncated
    variable = type_name in {"CFG_parameter", "RSP_log_ack", "NTF_log", "DAT_input_output",
                             "DAT_parameter"}
    if not variable:
        assert len(raw) == (minimum if "network" not in type_name else minimum + 6)
        assert P.decode_status(raw + b"\x00") == -4  # longer than the fixed layout


def test_empty_oversized_and_unknown_type_datagrams_are_rejected():
    assert P.decode_status(b"") == -1
    big = bytes([0xF0]) + bytes(P.MAX_PDU)
    assert P.decode_status(big) == -5
    assert P.decode_status(big[:P.MAX_PDU]) == 0  # the largest DAT still fits
    for t in range(256):
        if t not in P.TYPE_NAMES:
            assert P.decode_status(bytes([t]) + bytes(30)) == -2, hex(t)


def test_network_information_of_other_transports_keeps_its_bytes():
    raw = bytes([0x25, 1, 0, 1, 4, 0, 0x01]) + b"\x11\x22\x33\x44\x55\x66\x77\x88\x99"
    d = P.decode(raw)
    assert d["transport_protocol"] == 1 and d["payload"] == raw[7:]
    assert P.encode({k: v for k, v in d.items() if k != "type"}) == raw
    assert P.decode_status(raw[:12]) == 0  # Bluetooth layouts are not checked, only kept
    udp_short = bytes([0x25, 1, 0, 1, 4, 0, 0x00, 0x90, 0x1F, 1, 0, 0])
    assert P.decode_status(udp_short) == -3


def test_round_trip_of_random_field_values_for_every_type():
    rng = random.Random(11)
    for type_name, spec in LAYOUTS.items():
        for _ in range(50):
            fields = {"type_id": type_name}
            for _, n, name, value in spec:
                if isinstance(value, bytes):
                    fields[name] = bytes(rng.randrange(256) for _ in range(rng.randrange(0, 40)))
                    if name == "slave_uuid":
                        fields[name] = bytes(rng.randrange(256) for _ in range(16))
                elif name == "transport_protocol":
                    fields[name] = rng.choice([0, 4])
                elif name == "time":
                    fields[name] = rng.randrange(-2**63, 2**63)
                else:
                    fields[name] = rng.randrange(0, 256 ** n)
            raw = P.encode(fields)
            back = P.decode(raw)
            for key, value in fields.items():
                if key != "type_id":
                    assert back[key] == value, (type_name, key)


def test_encoder_refuses_a_pdu_larger_than_the_maximum_or_its_buffer():
    with pytest.raises(P.CodecError, match="maximum"):
        P.encode({"type_id": "DAT_input_output", "payload": bytes(P.MAX_PDU)})
    p, _keep = P._to_struct({"type_id": "STC_register"})
    import ctypes

    small = ctypes.create_string_buffer(23)
    assert P.library().dcp_encode(ctypes.byref(p), small, 23) == -6
    assert small.raw == bytes(23)  # nothing written


def test_conversions_follow_table_11():
    allowed = P.library().dcp_conversion_allowed
    T = P.DATA_TYPES
    assert allowed(T["uint8"], T["int16"]) and not allowed(T["uint8"], T["int8"])
    assert allowed(T["int32"], T["float64"]) and not allowed(T["int32"], T["float32"])
    assert allowed(T["float32"], T["float64"]) and not allowed(T["float64"], T["float32"])
    assert not allowed(T["uint64"], T["int64"]) and allowed(T["uint64"], T["uint64"])
    assert allowed(T["string"], T["string"]) and not allowed(T["string"], T["binary"])
    widening = sum(allowed(a, b) for a in range(10) for b in range(10))
    assert widening == 9 + 7 + 4 + 1 + 6 + 5 + 3 + 1 + 2 + 1
