"""DCP 1.0 PDUs as bytes: encode and decode, from the byte layouts of section 3.3.7 (Tables
65-99) and, for UDP/IPv4 network information, section 4.2.1.2 (Tables 133, 135).

Every multi-byte field is little-endian (section 3.1.11); a UDP datagram is one PDU, without
length prefix (section 4.2.2). A decoded PDU is a dict: ``type`` (the PDU's name), ``type_id``
and its fields by the names of Table 57; ``payload`` (bytes) for the PDUs with a tail.
"""

from __future__ import annotations

import ipaddress
import struct

# Table 57: field -> struct code (little-endian)
FIELD_CODES = {
    "pdu_seq_id": "H", "resp_seq_id": "H", "exp_seq_id": "H", "sender": "B", "receiver": "B",
    "data_id": "H", "pos": "H", "target_vr": "Q", "source_vr": "Q", "parameter_vr": "Q",
    "source_data_type": "B", "transport_protocol": "B", "state_id": "B", "numerator": "I",
    "denominator": "I", "steps": "I", "op_mode": "B", "error_code": "H", "major_version": "B",
    "minor_version": "B", "scope": "B", "slave_uuid": "16s", "time": "q", "port": "H",
    "ip_address": "I",
}

_STC = ("pdu_seq_id", "receiver", "state_id")   # Tables 66-69, 72-74
_NET = ("pdu_seq_id", "receiver", "data_id", "transport_protocol", "port", "ip_address")

# type_id -> (name, fields after type_id in order, has a payload tail)
LAYOUTS: dict[int, tuple[str, tuple[str, ...], bool]] = {
    0x01: ("STC_register", _STC + ("slave_uuid", "op_mode", "major_version", "minor_version"),
           False),                                                            # Table 65
    0x02: ("STC_deregister", _STC, False),                                    # Table 66
    0x03: ("STC_prepare", _STC, False),                                       # Table 67
    0x04: ("STC_configure", _STC, False),                                     # Table 68
    0x05: ("STC_initialize", _STC, False),                                    # Table 69
    0x06: ("STC_run", _STC + ("time",), False),                               # Table 70
    0x07: ("STC_do_step", _STC + ("steps",), False),                          # Table 71
    0x08: ("STC_send_outputs", _STC, False),                                  # Table 72
    0x09: ("STC_stop", _STC, False),                                          # Table 73
    0x0A: ("STC_reset", _STC, False),                                         # Table 74
    0x80: ("INF_state", ("pdu_seq_id", "receiver"), False),                   # Table 75
    0x81: ("INF_error", ("pdu_seq_id", "receiver"), False),                   # Table 76
    0x20: ("CFG_time_res", ("pdu_seq_id", "receiver", "numerator", "denominator"),
           False),                                                            # Table 78
    0x21: ("CFG_steps", ("pdu_seq_id", "receiver", "steps", "data_id"), False),  # Table 79
    0x22: ("CFG_input", ("pdu_seq_id", "receiver", "data_id", "pos", "target_vr",
                         "source_data_type"), False),                         # Table 80
    0x23: ("CFG_output", ("pdu_seq_id", "receiver", "data_id", "pos", "source_vr"),
           False),                                                            # Table 81
    0x24: ("CFG_clear", ("pdu_seq_id", "receiver"), False),                   # Table 82
    0x25: ("CFG_target_network_information", _NET, False),                   # Tables 83, 133
    0x26: ("CFG_source_network_information", _NET, False),                   # Tables 84, 135
    0x27: ("CFG_parameter", ("pdu_seq_id", "receiver", "parameter_vr", "source_data_type"),
           True),                                                             # Table 85
    0x2B: ("CFG_scope", ("pdu_seq_id", "receiver", "data_id", "scope"), False),  # Table 89
    0xB0: ("RSP_ack", ("resp_seq_id", "sender"), False),                      # Table 90
    0xB1: ("RSP_nack", ("resp_seq_id", "sender", "exp_seq_id", "error_code"), False),  # 91
    0xB2: ("RSP_state_ack", ("resp_seq_id", "sender", "state_id"), False),    # Table 92
    0xB3: ("RSP_error_ack", ("resp_seq_id", "sender", "error_code"), False),  # Table 93
    0xE0: ("NTF_state_changed", ("sender", "state_id"), False),               # Table 96
    0xF0: ("DAT_input_output", ("pdu_seq_id", "data_id"), True),              # Table 98
}
TYPE_IDS = {name: type_id for type_id, (name, _, _) in LAYOUTS.items()}
# defined by section 3.3.7 but not served by this peer (answered NOT_SUPPORTED_PDU)
UNSUPPORTED_REQUESTS = {0x82: "INF_log", 0x28: "CFG_tunable_parameter",
                        0x29: "CFG_param_network_information", 0x2A: "CFG_logging"}

# Table 13
STATES = ["ALIVE", "CONFIGURATION", "PREPARING", "PREPARED", "CONFIGURING", "CONFIGURED",
          "INITIALIZING", "INITIALIZED", "SENDING_I", "SYNCHRONIZING", "SYNCHRONIZED",
          "RUNNING", "COMPUTING", "COMPUTED", "SENDING_D", "STOPPING", "STOPPED",
          "ERRORHANDLING", "ERRORRESOLVED"]
STATE_IDS = {name: i for i, name in enumerate(STATES)}

OP_MODES = {"HRT": 0, "SRT": 1, "NRT": 2}                         # Table 9
SCOPES = {"Initialization_Run_NonRealTime": 0, "Initialization": 1,
          "Run_NonRealTime": 2}                                    # Table 102
UDP_IPV4 = 0                                                       # Table 12

# Table 104 (the codes this peer sends or expects)
ERRORS = {
    "NONE": 0x0000, "PROTOCOL_ERROR_GENERIC": 0x1001,
    "PROTOCOL_ERROR_PDU_NOT_ALLOWED_IN_THIS_STATE": 0x1003,
    "PROTOCOL_ERROR_STATE_TRANSITION_IN_PROGRESS": 0x1005,
    "INVALID_LENGTH": 0x2001, "INVALID_MAJOR_VERSION": 0x2005, "INVALID_MINOR_VERSION": 0x2006,
    "INVALID_NETWORK_INFORMATION": 0x2007, "INVALID_OP_MODE": 0x2008, "INVALID_PAYLOAD": 0x2009,
    "INVALID_SCOPE": 0x200A, "INVALID_SOURCE_DATA_TYPE": 0x200B, "INVALID_START_TIME": 0x200C,
    "INVALID_STATE_ID": 0x200D, "INVALID_STEPS": 0x200E, "INVALID_TIME_RESOLUTION": 0x200F,
    "INVALID_TRANSPORT_PROTOCOL": 0x2010, "INVALID_UUID": 0x2011,
    "INVALID_VALUE_REFERENCE": 0x2012, "INVALID_SEQUENCE_ID": 0x2013,
    "INCOMPLETE_CONFIG_GAP_INPUT_POS": 0x3001, "INCOMPLETE_CONFIG_GAP_OUTPUT_POS": 0x3002,
    "INCOMPLETE_CONFIG_NW_INFO_INPUT": 0x3004, "INCOMPLETE_CONFIG_NW_INFO_OUTPUT": 0x3005,
    "INCOMPLETE_CONFIG_SCOPE": 0x3007, "INCOMPLETE_CONFIG_STEPS": 0x3008,
    "NOT_SUPPORTED_PDU": 0x4005, "NOT_SUPPORTED_PDU_SIZE": 0x4006,
}
ERROR_NAMES = {code: name for name, code in ERRORS.items()}

# Table 2 / Table 169: data type id, element name, struct code of one value
DATA_TYPES = {
    "uint8": (0x0, "Uint8", "B"), "uint16": (0x1, "Uint16", "H"), "uint32": (0x2, "Uint32", "I"),
    "uint64": (0x3, "Uint64", "Q"), "int8": (0x4, "Int8", "b"), "int16": (0x5, "Int16", "h"),
    "int32": (0x6, "Int32", "i"), "int64": (0x7, "Int64", "q"), "float32": (0x8, "Float32", "f"),
    "float64": (0x9, "Float64", "d"),
}
DATA_TYPE_IDS = {tid: name for name, (tid, _, _) in DATA_TYPES.items()}


class PduError(ValueError):
    """A datagram that is no valid PDU: ``kind`` is "type" (unknown type_id: dropped,
    Table 107 order 1) or "length" (INVALID_LENGTH)."""

    def __init__(self, kind: str, message: str):
        super().__init__(message)
        self.kind = kind


def _struct(fields: tuple[str, ...]) -> struct.Struct:
    return struct.Struct("<B" + "".join(FIELD_CODES[f] for f in fields))


_STRUCTS = {type_id: _struct(fields) for type_id, (_, fields, _) in LAYOUTS.items()}


def encode(name: str, payload: bytes = b"", **fields) -> bytes:
    """The PDU ``name`` with ``fields`` (every field of its layout is required)."""
    type_id = TYPE_IDS[name]
    _, order, tail = LAYOUTS[type_id]
    missing = [f for f in order if f not in fields]
    if missing or set(fields) - set(order):
        raise TypeError(f"{name}: fields {order}, got {sorted(fields)}")
    if payload and not tail:
        raise TypeError(f"{name} has no payload")
    return _STRUCTS[type_id].pack(type_id, *(fields[f] for f in order)) + bytes(payload)


def decode(data: bytes) -> dict:
    """The fields of one datagram; PduError for an unknown type or a wrong length."""
    if not data:
        raise PduError("length", "empty datagram")
    layout = LAYOUTS.get(data[0])
    if layout is None:
        raise PduError("type", f"type_id 0x{data[0]:02X} is none of this peer's PDUs")
    name, order, tail = layout
    st = _STRUCTS[data[0]]
    if len(data) < st.size or (not tail and len(data) != st.size):
        raise PduError("length", f"{name}: {len(data)} bytes, its layout has "
                       f"{st.size}{' or more' if tail else ''}")
    values = st.unpack_from(data)
    pdu = {"type": name, "type_id": values[0], **dict(zip(order, values[1:]))}
    if tail:
        pdu["payload"] = bytes(data[st.size:])
    return pdu


def request_header(data: bytes) -> tuple[int, int, int] | None:
    """(type_id, pdu_seq_id, receiver) of a request PDU (CFG, STC, INF all begin so), read
    before the length check as Table 107 orders: receiver and sequence id come first."""
    if len(data) < 4:
        return None
    return data[0], data[1] | data[2] << 8, data[3]


def is_request(type_id: int) -> bool:
    """STC 0x01-0x1F, CFG 0x20-0x7F, INF 0x80-0xAF (Table 61)."""
    return 0x01 <= type_id <= 0xAF


# ---- IPv4 addresses in network information: a uint32, little-endian like every field ----

def ip_to_u32(host: str) -> int:
    return int(ipaddress.IPv4Address(host))


def u32_to_ip(value: int) -> str:
    return str(ipaddress.IPv4Address(value))


# ---- values in payloads ----

def pack_value(data_type: str, value) -> bytes:
    code = DATA_TYPES[data_type][2]
    return struct.pack("<" + code, float(value) if code in "fd" else int(value))


def unpack_value(data_type: str, data: bytes, offset: int = 0):
    code = DATA_TYPES[data_type][2]
    return struct.unpack_from("<" + code, data, offset)[0]


def size_of(data_type: str) -> int:
    return struct.calcsize("<" + DATA_TYPES[data_type][2])


def pack_values(types: list[str], values: list) -> bytes:
    """A payload: the values one after another in the order of their pos (section 3.4.5.1)."""
    return b"".join(pack_value(t, v) for t, v in zip(types, values))


def unpack_values(types: list[str], payload: bytes) -> list:
    """The values of a payload laid out as ``types``; PduError when the length differs."""
    if len(payload) != sum(size_of(t) for t in types):
        raise PduError("length", f"payload of {len(payload)} bytes for {len(types)} values "
                       f"({sum(size_of(t) for t in types)} bytes)")
    out, offset = [], 0
    for t in types:
        out.append(unpack_value(t, payload, offset))
        offset += size_of(t)
    return out
