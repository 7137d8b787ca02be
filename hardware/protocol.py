"""The DCP 1.0 C library (hardware/dcp/) from Python through ctypes: names and numbers of the
PDU types, states and error codes; encode/decode of PDUs as dicts; the slave state machine.

The C structs are mirrored here field by field; `library()` builds the library on first use
(cached under build/hardware by a hash of the sources).
"""

from __future__ import annotations

import ctypes
import functools
import ipaddress
from ctypes import (CFUNCTYPE, POINTER, Structure, c_char_p, c_int, c_int64, c_long, c_size_t,
                    c_uint8, c_uint16, c_uint32, c_uint64, c_void_p)

import hardware.build as build

TYPES = {
    "STC_register": 0x01, "STC_deregister": 0x02, "STC_prepare": 0x03, "STC_configure": 0x04,
    "STC_initialize": 0x05, "STC_run": 0x06, "STC_do_step": 0x07, "STC_send_outputs": 0x08,
    "STC_stop": 0x09, "STC_reset": 0x0A,
    "CFG_time_res": 0x20, "CFG_steps": 0x21, "CFG_input": 0x22, "CFG_output": 0x23,
    "CFG_clear": 0x24, "CFG_target_network_information": 0x25,
    "CFG_source_network_information": 0x26, "CFG_parameter": 0x27,
    "CFG_tunable_parameter": 0x28, "CFG_param_network_information": 0x29, "CFG_logging": 0x2A,
    "CFG_scope": 0x2B,
    "INF_state": 0x80, "INF_error": 0x81, "INF_log": 0x82,
    "RSP_ack": 0xB0, "RSP_nack": 0xB1, "RSP_state_ack": 0xB2, "RSP_error_ack": 0xB3,
    "RSP_log_ack": 0xB4,
    "NTF_state_changed": 0xE0, "NTF_log": 0xE1,
    "DAT_input_output": 0xF0, "DAT_parameter": 0xF1,
}
TYPE_NAMES = {v: k for k, v in TYPES.items()}

STATES = ["ALIVE", "CONFIGURATION", "PREPARING", "PREPARED", "CONFIGURING", "CONFIGURED",
          "INITIALIZING", "INITIALIZED", "SENDING_I", "SYNCHRONIZING", "SYNCHRONIZED", "RUNNING",
          "COMPUTING", "COMPUTED", "SENDING_D", "STOPPING", "STOPPED", "ERRORHANDLING",
          "ERRORRESOLVED"]
STATE = {name: i for i, name in enumerate(STATES)}

OP_MODES = {"HRT": 0, "SRT": 1, "NRT": 2}
DATA_TYPES = {"uint8": 0, "uint16": 1, "uint32": 2, "uint64": 3, "int8": 4, "int16": 5,
              "int32": 6, "int64": 7, "float32": 8, "float64": 9, "string": 10, "binary": 11}
DATA_TYPE_NAMES = {v: k for k, v in DATA_TYPES.items()}
SCOPES = {"Initialization_Run_NonRealTime": 0, "Initialization": 1, "Run_NonRealTime": 2}

ERRORS = {
    "NONE": 0x0000, "PROTOCOL_ERROR_GENERIC": 0x1001, "PROTOCOL_ERROR_HEARTBEAT_MISSED": 0x1002,
    "PROTOCOL_ERROR_PDU_NOT_ALLOWED_IN_THIS_STATE": 0x1003,
    "PROTOCOL_ERROR_PROPERTY_VIOLATED": 0x1004,
    "PROTOCOL_ERROR_STATE_TRANSITION_IN_PROGRESS": 0x1005,
    "INVALID_LENGTH": 0x2001, "INVALID_LOG_CATEGORY": 0x2002, "INVALID_LOG_LEVEL": 0x2003,
    "INVALID_LOG_MODE": 0x2004, "INVALID_MAJOR_VERSION": 0x2005,
    "INVALID_MINOR_VERSION": 0x2006, "INVALID_NETWORK_INFORMATION": 0x2007,
    "INVALID_OP_MODE": 0x2008, "INVALID_PAYLOAD": 0x2009, "INVALID_SCOPE": 0x200A,
    "INVALID_SOURCE_DATA_TYPE": 0x200B, "INVALID_START_TIME": 0x200C,
    "INVALID_STATE_ID": 0x200D, "INVALID_STEPS": 0x200E, "INVALID_TIME_RESOLUTION": 0x200F,
    "INVALID_TRANSPORT_PROTOCOL": 0x2010, "INVALID_UUID": 0x2011,
    "INVALID_VALUE_REFERENCE": 0x2012, "INVALID_SEQUENCE_ID": 0x2013,
    "INCOMPLETE_CONFIG_GAP_INPUT_POS": 0x3001, "INCOMPLETE_CONFIG_GAP_OUTPUT_POS": 0x3002,
    "INCOMPLETE_CONFIG_GAP_TUNABLE_POS": 0x3003, "INCOMPLETE_CONFIG_NW_INFO_INPUT": 0x3004,
    "INCOMPLETE_CONFIG_NW_INFO_OUTPUT": 0x3005, "INCOMPLETE_CONFIG_NW_INFO_TUNABLE": 0x3006,
    "INCOMPLETE_CONFIG_SCOPE": 0x3007, "INCOMPLETE_CONFIG_STEPS": 0x3008,
    "INCOMPLETE_CONFIG_TIME_RESOLUTION": 0x3009, "INCOMPLETE_CONFIGURATION": 0x300A,
    "NOT_SUPPORTED_LOG_ON_NOTIFICATION": 0x4001, "NOT_SUPPORTED_LOG_ON_REQUEST": 0x4002,
    "NOT_SUPPORTED_VARIABLE_STEPS": 0x4003, "NOT_SUPPORTED_TRANSPORT_PROTOCOL": 0x4004,
    "NOT_SUPPORTED_PDU": 0x4005, "NOT_SUPPORTED_PDU_SIZE": 0x4006,
}
ERROR_NAMES = {v: k for k, v in ERRORS.items()}

CODEC_ERRORS = {0: "ok", -1: "empty", -2: "unknown type_id", -3: "truncated",
                -4: "length does not match the type", -5: "larger than the maximum PDU",
                -6: "buffer too small", -7: "bad argument"}
MAX_PDU = 1472
CAUSALITY = {"input": 1, "output": 2, "parameter": 3}


class Pdu(Structure):
    _fields_ = [("type_id", c_uint8), ("node", c_uint8), ("seq", c_uint16),
                ("state_id", c_uint8), ("op_mode", c_uint8), ("major_version", c_uint8),
                ("minor_version", c_uint8), ("source_data_type", c_uint8),
                ("transport_protocol", c_uint8), ("scope", c_uint8), ("log_category", c_uint8),
                ("log_level", c_uint8), ("log_mode", c_uint8), ("log_max_num", c_uint8),
                ("log_template_id", c_uint8), ("exp_seq_id", c_uint16),
                ("error_code", c_uint16), ("data_id", c_uint16), ("param_id", c_uint16),
                ("pos", c_uint16), ("port", c_uint16), ("ip_address", c_uint32),
                ("numerator", c_uint32), ("denominator", c_uint32), ("steps", c_uint32),
                ("time", c_int64), ("vr", c_uint64), ("slave_uuid", c_uint8 * 16),
                ("payload", c_void_p), ("payload_len", c_uint32)]


_INT_FIELDS = [name for name, _ in Pdu._fields_
               if name not in ("type_id", "slave_uuid", "payload", "payload_len")]


class Endpoint(Structure):
    _fields_ = [("ip", c_uint32), ("port", c_uint16)]


class Var(Structure):
    _fields_ = [("vr", c_uint64), ("causality", c_uint8), ("type", c_uint8)]


CHECK_PREPARE = CFUNCTYPE(c_uint16, c_void_p, c_void_p)
HOOK = CFUNCTYPE(c_int, c_void_p)
RUN = CFUNCTYPE(c_int, c_void_p, c_int64, c_uint8)
DO_STEP = CFUNCTYPE(c_int, c_void_p, c_uint32)
RESET = CFUNCTYPE(None, c_void_p, c_uint8)
SET_VALUE = CFUNCTYPE(c_int, c_void_p, c_uint64, c_uint8, c_void_p)
GET_VALUE = CFUNCTYPE(c_int, c_void_p, c_uint64, c_uint8, c_void_p)
ERROR = CFUNCTYPE(c_int, c_void_p, c_uint16)


class SlaveOps(Structure):
    _fields_ = [("ctx", c_void_p), ("check_prepare", CHECK_PREPARE), ("prepare", HOOK),
                ("configure", HOOK), ("initialize", HOOK), ("run", RUN), ("do_step", DO_STEP),
                ("stop", HOOK), ("reset", RESET), ("set_value", SET_VALUE),
                ("get_value", GET_VALUE), ("error", ERROR)]


AUTH_TRAILER = 32  # session (8) + counter (8) + tag (16), dcp_auth.h


class AuthKey(Structure):
    """dcp_auth_key: the authenticated mode's shared key (hardware/dcp/dcp_auth.h)."""
    _fields_ = [("enabled", c_uint8), ("len", c_uint8), ("key", c_uint8 * 64)]


class SlaveConfig(Structure):
    _fields_ = [("uuid", c_uint8 * 16), ("op_modes", c_uint8), ("res_numerator", c_uint32),
                ("res_denominator", c_uint32), ("res_fixed", c_uint8),
                ("nrt_min_steps", c_uint32), ("nrt_max_steps", c_uint32),
                ("variable_steps", c_uint8), ("max_consec_missed", c_uint32),
                ("watchdog_ns", c_int64), ("n_vars", c_uint32), ("vars", POINTER(Var)),
                ("ops", SlaveOps), ("data_window", c_uint32), ("auth", AuthKey),
                ("heartbeat_ns", c_int64)]


SLAVE_COUNTERS = ["rx", "dropped_short", "dropped_oversize", "dropped_type",
                  "dropped_not_for_slave", "dropped_receiver", "dropped_foreign",
                  "refused_master", "acks", "nacks", "data_accepted", "data_lost",
                  "data_duplicate", "data_out_of_order", "data_bad_length", "data_unknown_id",
                  "data_ignored", "data_sent", "tx_overflow", "data_out_of_window",
                  "auth_rejected", "auth_replayed"]


class SlaveCounters(Structure):
    _fields_ = [(name, c_uint64) for name in SLAVE_COUNTERS]


LINK_STATS = ["rx", "rx_foreign", "rx_invalid", "requests", "retransmits", "timeouts", "nacks",
              "stale_responses", "notifications", "data_sent", "data_rx", "data_lost",
              "data_duplicate", "data_out_of_order", "data_bad", "probes", "probes_answered",
              "probes_lost", "rx_auth_rejected", "rx_auth_replayed"]


class LinkStats(Structure):
    _fields_ = [(name, c_uint64) for name in LINK_STATS]


class LinkIo(Structure):
    _fields_ = [("in_data_id", c_uint16), ("n_in", c_uint32), ("in_vr", POINTER(c_uint64)),
                ("in_type", POINTER(c_uint8)), ("out_data_id", c_uint16), ("n_out", c_uint32),
                ("out_vr", POINTER(c_uint64)), ("out_type", POINTER(c_uint8)),
                ("res_numerator", c_uint32), ("res_denominator", c_uint32), ("steps", c_uint32),
                ("slave_data", Endpoint), ("reply", Endpoint), ("data_to", Endpoint)]


RX_RESULTS = {0: "ok", 1: "nack", 2: "data", 3: "refused_master", -1: "drop_short",
              -2: "drop_oversize", -3: "drop_type", -4: "drop_not_for_slave",
              -5: "drop_receiver", -6: "drop_foreign", -7: "drop_data", -8: "drop_auth"}


def _declare(lib: ctypes.CDLL) -> ctypes.CDLL:
    sig = {
        "dcp_decode": (c_int, [c_char_p, c_size_t, POINTER(Pdu)]),
        "dcp_encode": (c_int, [POINTER(Pdu), c_void_p, c_size_t]),
        "dcp_min_length": (c_size_t, [c_uint8]),
        "dcp_conversion_allowed": (c_int, [c_uint8, c_uint8]),
        "dcp_type_name": (c_char_p, [c_uint8]),
        "dcp_slave_new": (c_void_p, [POINTER(SlaveConfig)]),
        "dcp_slave_free": (None, [c_void_p]),
        "dcp_slave_handle": (c_int, [c_void_p, c_char_p, c_size_t, Endpoint, c_int64]),
        "dcp_slave_pop": (c_int, [c_void_p, c_void_p, c_size_t, POINTER(Endpoint)]),
        "dcp_slave_tick": (c_int, [c_void_p, c_int64]),
        "dcp_slave_apply_inputs": (c_int, [c_void_p]),
        "dcp_slave_publish": (c_int, [c_void_p, c_uint64]),
        "dcp_slave_fail": (None, [c_void_p, c_uint16]),
        "dcp_slave_set_unix_time": (None, [c_void_p, c_int64]),
        "dcp_slave_state": (c_uint8, [c_void_p]),
        "dcp_slave_id": (c_uint8, [c_void_p]),
        "dcp_slave_error_code": (c_uint16, [c_void_p]),
        "dcp_slave_get_counters": (None, [c_void_p, POINTER(SlaveCounters)]),
        "dcp_slave_watchdog_fired_ns": (c_int64, [c_void_p]),
        "dcp_link_new": (c_void_p, [c_char_p, c_uint16, c_char_p, c_uint16, c_uint8, c_char_p,
                                    c_size_t]),
        "dcp_link_free": (None, [c_void_p]),
        "dcp_link_local": (c_int, [c_void_p, POINTER(Endpoint)]),
        "dcp_link_slave_state": (c_uint8, [c_void_p]),
        "dcp_link_last_nack": (c_uint16, [c_void_p]),
        "dcp_link_poll": (c_int, [c_void_p, c_long]),
        "dcp_link_request": (c_int, [c_void_p, POINTER(Pdu), c_long, c_int, POINTER(Pdu)]),
        "dcp_link_wait_state": (c_int, [c_void_p, c_uint8, c_long]),
        "dcp_link_register": (c_int, [c_void_p, c_void_p, c_uint8, c_long]),
        "dcp_link_transition": (c_int, [c_void_p, c_uint8, c_uint32, c_int64, c_uint8, c_long]),
        "dcp_link_configure": (c_int, [c_void_p, POINTER(LinkIo), c_long]),
        "dcp_link_set_parameter": (c_int, [c_void_p, c_uint64, c_uint8, c_void_p, c_long]),
        "dcp_link_expect_data": (c_int, [c_void_p, c_uint16, c_uint32]),
        "dcp_link_send_data": (c_int, [c_void_p, c_uint16, c_char_p, c_uint32]),
        "dcp_link_data": (c_int, [c_void_p, c_uint16, c_void_p, c_uint32, POINTER(c_uint64),
                                  POINTER(c_int64)]),
        "dcp_link_wait_data": (c_int, [c_void_p, c_uint16, c_uint64, c_long]),
        "dcp_link_get_stats": (None, [c_void_p, POINTER(LinkStats)]),
        "dcp_link_load_key": (c_int, [c_void_p, c_char_p, c_char_p, c_size_t]),
        "dcp_slave_data_window": (c_uint32, [c_void_p]),
        "dcp_sha256": (None, [c_char_p, c_size_t, c_void_p]),
        "dcp_hmac_sha256": (None, [c_char_p, c_size_t, POINTER(c_char_p), POINTER(c_size_t),
                                   c_int, c_void_p]),
    }
    for name, (res, args) in sig.items():
        fn = getattr(lib, name)
        fn.restype, fn.argtypes = res, args
    return lib


@functools.lru_cache(maxsize=2)
def library(sanitize: bool = False) -> ctypes.CDLL:
    """The loaded C library (built on first use)."""
    return _declare(ctypes.CDLL(str(build.library(sanitize))))


class CodecError(ValueError):
    """A datagram the decoder rejects, or a PDU the encoder cannot write."""

    def __init__(self, code: int):
        super().__init__(CODEC_ERRORS.get(code, f"codec error {code}"))
        self.code = code


def ip_to_int(text: str) -> int:
    return int(ipaddress.IPv4Address(text))


def int_to_ip(value: int) -> str:
    return str(ipaddress.IPv4Address(value))


def _to_struct(fields: dict) -> tuple[Pdu, object]:
    p = Pdu()
    t = fields["type_id"]
    p.type_id = TYPES[t] if isinstance(t, str) else t
    keep = None
    for key, value in fields.items():
        if key == "type_id":
            continue
        if key == "slave_uuid":
            raw = bytes(value)
            if len(raw) != 16:
                raise ValueError("slave_uuid must be 16 bytes")
            p.slave_uuid[:] = raw
        elif key == "payload":
            keep = ctypes.create_string_buffer(bytes(value), max(1, len(value)))
            p.payload = ctypes.cast(keep, c_void_p)
            p.payload_len = len(value)
        elif key in _INT_FIELDS:
            setattr(p, key, value)
        else:
            raise KeyError(f"unknown PDU field {key!r}")
    return p, keep


def encode(fields: dict) -> bytes:
    """Bytes of the PDU given as {"type_id": name or number, field: value, ...}."""
    p, _keep = _to_struct(fields)
    buf = ctypes.create_string_buffer(MAX_PDU)
    n = library().dcp_encode(ctypes.byref(p), buf, MAX_PDU)
    if n < 0:
        raise CodecError(n)
    return buf.raw[:n]


def decode(data: bytes) -> dict:
    """Every field of the PDU type, by name; raises CodecError on a rejected datagram."""
    data = bytes(data)
    buf = ctypes.create_string_buffer(data, max(1, len(data)))
    p = Pdu()
    rc = library().dcp_decode(buf, len(data), ctypes.byref(p))
    if rc != 0:
        raise CodecError(rc)
    out = {"type": TYPE_NAMES[p.type_id]}
    for name in _INT_FIELDS:
        out[name] = getattr(p, name)
    out["type_id"] = p.type_id
    out["slave_uuid"] = bytes(p.slave_uuid)
    if p.payload:
        start = p.payload - ctypes.addressof(buf)
        out["payload"] = data[start:start + p.payload_len]
    else:
        out["payload"] = b""
    return out


def decode_status(data: bytes) -> int:
    """The decoder's result code alone (0, or a negative CODEC_ERRORS key)."""
    p = Pdu()
    return library().dcp_decode(data, len(data), ctypes.byref(p))


class Slave:
    """The C slave state machine with Python host callbacks (for tests and tools).

    `values` holds every input/parameter value the state machine delivered and is read for the
    outputs; `calls` records the callbacks in order; `failing` names callbacks that should fail.
    """

    def __init__(self, uuid: bytes, variables: list[tuple[int, str, str]], *,
                 op_modes=("SRT", "NRT"), resolution=(1, 1000), resolution_fixed=True,
                 nrt_steps=(1, 0), variable_steps=False, watchdog_s=0.0, max_consec_missed=0,
                 safe_values: dict | None = None, data_window: int = 0,
                 key: bytes | None = None, heartbeat_s: float = 0.0):
        self.lib = library()
        self.values: dict[int, float] = {}
        self.types = {vr: DATA_TYPES[t] for vr, _, t in variables}
        self.calls: list[tuple] = []
        self.failing: set[str] = set()
        self.safe_values = safe_values or {}
        self._vars = (Var * max(1, len(variables)))(
            *[Var(vr, CAUSALITY[c], DATA_TYPES[t]) for vr, c, t in variables])
        cfg = SlaveConfig()
        cfg.uuid[:] = bytes(uuid)
        cfg.op_modes = sum(1 << OP_MODES[m] for m in op_modes)
        cfg.res_numerator, cfg.res_denominator = resolution
        cfg.res_fixed = int(resolution_fixed)
        cfg.nrt_min_steps, cfg.nrt_max_steps = nrt_steps
        cfg.variable_steps = int(variable_steps)
        cfg.max_consec_missed = max_consec_missed
        cfg.watchdog_ns = int(watchdog_s * 1e9)
        cfg.n_vars = len(variables)
        cfg.vars = self._vars
        cfg.data_window = data_window
        cfg.heartbeat_ns = int(heartbeat_s * 1e9)
        if key:
            cfg.auth.enabled, cfg.auth.len = 1, len(key)
            cfg.auth.key[:len(key)] = key
        self._ops = self._make_ops()
        cfg.ops = self._ops
        self.handle_ptr = self.lib.dcp_slave_new(ctypes.byref(cfg))
        if not self.handle_ptr:
            raise MemoryError("dcp_slave_new failed")

    def _make_ops(self) -> SlaveOps:
        def hook(name):
            def f(*args):
                self.calls.append((name, *args[1:]))
                return 1 if name in self.failing else 0
            return f

        def set_value(_ctx, vr, type_, ptr):
            self.values[vr] = _read_native(type_, ptr)
            return 0

        def get_value(_ctx, vr, type_, ptr):
            _write_native(type_, ptr, self.values.get(vr, 0))
            return 0

        def error(_ctx, code):
            self.calls.append(("error", code))
            self.values.update(self.safe_values)
            return 1 if "error" in self.failing else 0

        def reset(_ctx, to_state):
            self.calls.append(("reset", to_state))

        self._callbacks = [
            CHECK_PREPARE(lambda ctx, s: 0), HOOK(hook("prepare")), HOOK(hook("configure")),
            HOOK(hook("initialize")), RUN(hook("run")), DO_STEP(hook("do_step")),
            HOOK(hook("stop")), RESET(reset), SET_VALUE(set_value), GET_VALUE(get_value),
            ERROR(error)]
        return SlaveOps(None, *self._callbacks)

    def close(self):
        if self.handle_ptr:
            self.lib.dcp_slave_free(self.handle_ptr)
            self.handle_ptr = None

    def __del__(self):
        self.close()

    def feed(self, datagram: bytes, sender=("127.0.0.1", 9000), now_s: float = 0.0) -> str:
        """Hand one datagram to the state machine; its RX_RESULTS name."""
        ep = Endpoint(ip_to_int(sender[0]), sender[1])
        rc = self.lib.dcp_slave_handle(self.handle_ptr, datagram, len(datagram), ep,
                                       int(now_s * 1e9))
        return RX_RESULTS[rc]

    def outbox(self) -> list[tuple[tuple[str, int], dict]]:
        """Every queued datagram, decoded, with its destination."""
        return [(to, decode(raw)) for to, raw in self.outbox_raw()]

    def outbox_raw(self) -> list[tuple[tuple[str, int], bytes]]:
        """Every queued datagram as sent (with its MAC trailer in the authenticated mode)."""
        out = []
        cap = MAX_PDU + AUTH_TRAILER
        buf = ctypes.create_string_buffer(cap)
        ep = Endpoint()
        while (n := self.lib.dcp_slave_pop(self.handle_ptr, buf, cap, ctypes.byref(ep))) > 0:
            out.append(((int_to_ip(ep.ip), ep.port), buf.raw[:n]))
        return out

    def tick(self, now_s: float) -> bool:
        return bool(self.lib.dcp_slave_tick(self.handle_ptr, int(now_s * 1e9)))

    def apply_inputs(self) -> int:
        return self.lib.dcp_slave_apply_inputs(self.handle_ptr)

    def publish(self, tick: int) -> int:
        return self.lib.dcp_slave_publish(self.handle_ptr, tick)

    def fail(self, error_name: str):
        """A fault of the host (SIG_error)."""
        self.lib.dcp_slave_fail(self.handle_ptr, ERRORS[error_name])

    def set_unix_time(self, seconds: int):
        self.lib.dcp_slave_set_unix_time(self.handle_ptr, seconds)

    @property
    def state(self) -> str:
        return STATES[self.lib.dcp_slave_state(self.handle_ptr)]

    @property
    def error_code(self) -> str:
        return ERROR_NAMES[self.lib.dcp_slave_error_code(self.handle_ptr)]

    @property
    def watchdog_fired_s(self) -> float | None:
        ns = self.lib.dcp_slave_watchdog_fired_ns(self.handle_ptr)
        return None if ns < 0 else ns / 1e9

    @property
    def data_window(self) -> int:
        return self.lib.dcp_slave_data_window(self.handle_ptr)

    def counters(self) -> dict[str, int]:
        c = SlaveCounters()
        self.lib.dcp_slave_get_counters(self.handle_ptr, ctypes.byref(c))
        return {name: getattr(c, name) for name in SLAVE_COUNTERS}


_CTYPE = {0: c_uint8, 1: c_uint16, 2: c_uint32, 3: c_uint64, 4: ctypes.c_int8,
          5: ctypes.c_int16, 6: ctypes.c_int32, 7: c_int64, 8: ctypes.c_float,
          9: ctypes.c_double}


def hmac_sha256(key: bytes, message: bytes) -> bytes:
    """The C HMAC-SHA-256 of the authenticated mode (for its test vectors)."""
    out = ctypes.create_string_buffer(32)
    parts = (c_char_p * 1)(message)
    lens = (c_size_t * 1)(len(message))
    library().dcp_hmac_sha256(key, len(key), parts, lens, 1, out)
    return out.raw


def sha256(data: bytes) -> bytes:
    out = ctypes.create_string_buffer(32)
    library().dcp_sha256(data, len(data), out)
    return out.raw


def _read_native(type_: int, ptr: int):
    return ctypes.cast(ptr, POINTER(_CTYPE[type_]))[0]


def _write_native(type_: int, ptr: int, value):
    ct = _CTYPE[type_]
    ctypes.cast(ptr, POINTER(ct))[0] = ct(value).value
