"""A minimal DCP master for one slave, on the C master link (hardware/dcp/dcp_master.c).

It registers the slave described by a .dcpx, wires all its inputs and outputs through itself
(the master is the data peer, as the HIL FMU will be), takes it to RUNNING, steps it (NRT) or
exchanges data with it (SRT), and stops and deregisters it. Each call waits at most `timeout`
seconds; a refusal raises DcpMasterError naming the request and the slave's error code.
"""

from __future__ import annotations

import ctypes
import struct
import uuid as uuidlib

import hardware.protocol as P
from hardware.dcpx import SlaveDescription

_STRUCT = {"uint8": "B", "uint16": "H", "uint32": "I", "uint64": "Q", "int8": "b",
           "int16": "h", "int32": "i", "int64": "q", "float32": "f", "float64": "d"}
LINK_RESULTS = {-1: "no answer (timeout)", -2: "socket error",
                -3: "the slave reported an error state", -4: "bad argument",
                -5: "the slave's port is closed (ICMP port unreachable): the slave process is "
                    "not running",
                -6: "the authenticated mode does not match: the slave answered without a valid "
                    "MAC or refused ours (give both sides the same key file, or neither)"}
PORT_CLOSED, AUTH_MISMATCH = -5, -6
IN_DATA_ID, OUT_DATA_ID = 1, 2


class DcpMasterError(RuntimeError):
    """A request the slave refused or did not answer; the message is one line."""

    def __init__(self, what: str, code: int, link=None):
        reason = LINK_RESULTS.get(code) or P.ERROR_NAMES.get(code, f"error code 0x{code:04x}")
        state = f" (slave state {link.slave_state})" if link is not None else ""
        super().__init__(f"{what}: {reason}{state}")
        self.code = code


class DcpMaster:
    """The master of the slave `desc` at slave_addr (host, port)."""

    def __init__(self, desc: SlaveDescription, slave_addr: tuple[str, int], *,
                 local: tuple[str, int] = ("127.0.0.1", 0), reply: tuple[str, int] | None = None,
                 slave_id: int = 1, timeout: float = 2.0, key_file=None):
        self.lib = P.library()
        self.desc = desc
        self.timeout_us = int(timeout * 1e6)
        err = ctypes.create_string_buffer(256)
        self.link = self.lib.dcp_link_new(local[0].encode(), local[1], slave_addr[0].encode(),
                                          slave_addr[1], slave_id, err, 256)
        if not self.link:
            raise DcpMasterError("opening the link", -2) from OSError(err.value.decode())
        if key_file is not None and self.lib.dcp_link_load_key(
                self.link, str(key_file).encode(), err, 256) != 0:
            self.close()
            raise DcpMasterError(f"the key file ({err.value.decode()})", -4)
        self.inputs = desc.by_causality("input")
        self.outputs = desc.by_causality("output")
        self._in_fmt = "<" + "".join(_STRUCT[v.data_type] for v in self.inputs)
        self._out_fmt = "<" + "".join(_STRUCT[v.data_type] for v in self.outputs)
        self.reply = reply
        self.mode = None
        self._out_count = 0

    def close(self):
        if self.link:
            self.lib.dcp_link_free(self.link)
            self.link = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    @property
    def local(self) -> tuple[str, int]:
        ep = P.Endpoint()
        self.lib.dcp_link_local(self.link, ctypes.byref(ep))
        return P.int_to_ip(ep.ip), ep.port

    @property
    def slave_state(self) -> str:
        return P.STATES[self.lib.dcp_link_slave_state(self.link)]

    def _check(self, what: str, rc: int):
        if rc != 0:
            raise DcpMasterError(what, rc, self)

    def stats(self) -> dict[str, int]:
        s = P.LinkStats()
        self.lib.dcp_link_get_stats(self.link, ctypes.byref(s))
        return {name: getattr(s, name) for name in P.LINK_STATS}

    # ---- setup ----

    def register(self, mode: str = "NRT", uuid: str | None = None):
        self.mode = mode
        raw = (ctypes.c_uint8 * 16)(*uuidlib.UUID(uuid or self.desc.uuid).bytes)
        self._check("STC_register", self.lib.dcp_link_register(
            self.link, raw, P.OP_MODES[mode], self.timeout_us))

    def configure(self, parameters: dict[str, float] | None = None, steps: int = 1):
        """CFG_* for every input and output of the .dcpx, and the given parameter values."""
        n_in, n_out = len(self.inputs), len(self.outputs)
        self._keep = [
            (ctypes.c_uint64 * max(1, n_in))(*[v.value_reference for v in self.inputs]),
            (ctypes.c_uint8 * max(1, n_in))(*[P.DATA_TYPES[v.data_type] for v in self.inputs]),
            (ctypes.c_uint64 * max(1, n_out))(*[v.value_reference for v in self.outputs]),
            (ctypes.c_uint8 * max(1, n_out))(*[P.DATA_TYPES[v.data_type] for v in self.outputs])]
        io = P.LinkIo()
        io.in_data_id, io.n_in = IN_DATA_ID, n_in
        io.in_vr, io.in_type = self._keep[0], self._keep[1]
        io.out_data_id, io.n_out = OUT_DATA_ID, n_out
        io.out_vr, io.out_type = self._keep[2], self._keep[3]
        io.res_numerator, io.res_denominator = self.desc.resolution
        io.steps = steps if self.mode != "NRT" else 0
        # the slave takes its inputs on its declared data port, else on its control port
        io.slave_data = P.Endpoint(0, self.desc.input_data_port)
        if self.desc.input_data_port != self.desc.port:
            io.data_to = P.Endpoint(0, self.desc.input_data_port)
        if self.reply:
            io.reply = P.Endpoint(P.ip_to_int(self.reply[0]), self.reply[1])
        self._check("configuring inputs and outputs",
                    self.lib.dcp_link_configure(self.link, ctypes.byref(io), self.timeout_us))
        for name, value in (parameters or {}).items():
            v = self.desc.variable(name)
            ct = P._CTYPE[P.DATA_TYPES[v.data_type]]
            native = ct(value)
            self._check(f"CFG_parameter {name}", self.lib.dcp_link_set_parameter(
                self.link, v.value_reference, P.DATA_TYPES[v.data_type], ctypes.byref(native),
                self.timeout_us))

    def transition(self, type_name: str, final_state: str, steps: int = 0, start_time: int = 0):
        rc = self.lib.dcp_link_transition(self.link, P.TYPES[type_name], steps, start_time,
                                          P.STATE[final_state], self.timeout_us)
        self._check(type_name, rc)

    def start(self, mode: str = "NRT", parameters: dict | None = None, initial_inputs=None,
              steps: int = 1):
        """ALIVE -> RUNNING along register, configure, prepare, configure, initialize,
        send_outputs, run, run; returns the initial outputs."""
        self.register(mode)
        self.configure(parameters, steps)
        self.transition("STC_prepare", "PREPARED")
        self.transition("STC_configure", "CONFIGURED")
        if initial_inputs is not None:
            self.send_inputs(initial_inputs)
        self.transition("STC_initialize", "INITIALIZED")
        count = self._out_count
        self.transition("STC_send_outputs", "CONFIGURED")
        initial = self.wait_outputs(count)
        self.transition("STC_run", "SYNCHRONIZED")
        self.transition("STC_run", "RUNNING")
        return initial

    # ---- data ----

    def send_inputs(self, values: dict[str, float] | list[float]):
        if isinstance(values, dict):
            values = [values.get(v.name, v.start if v.start is not None else 0)
                      for v in self.inputs]
        payload = struct.pack(self._in_fmt, *[
            int(x) if _STRUCT[v.data_type] not in "fd" else float(x)
            for x, v in zip(values, self.inputs)])
        self._check("sending DAT_input_output", self.lib.dcp_link_send_data(
            self.link, IN_DATA_ID, payload, len(payload)))

    def outputs_now(self) -> tuple[int, dict[str, float] | None]:
        """(how many output PDUs were taken, the newest outputs by name or None)."""
        buf = ctypes.create_string_buffer(P.MAX_PDU)
        count = ctypes.c_uint64()
        n = self.lib.dcp_link_data(self.link, OUT_DATA_ID, buf, P.MAX_PDU, ctypes.byref(count),
                                   None)
        if n <= 0:
            return count.value, None
        values = struct.unpack(self._out_fmt, buf.raw[:n])
        return count.value, {v.name: x for v, x in zip(self.outputs, values)}

    def wait_outputs(self, after_count: int) -> dict[str, float]:
        self._check("waiting for DAT_input_output", self.lib.dcp_link_wait_data(
            self.link, OUT_DATA_ID, after_count, self.timeout_us))
        self._out_count, values = self.outputs_now()
        return values

    def poll(self, timeout: float = 0.0) -> int:
        return self.lib.dcp_link_poll(self.link, int(timeout * 1e6))

    def do_step(self, inputs, steps: int = 1) -> dict[str, float]:
        """NRT: send the inputs, STC_do_step, STC_send_outputs; the outputs after the step."""
        self.send_inputs(inputs)
        run_state = self.slave_state
        self.transition("STC_do_step", "COMPUTED", steps=steps)
        count = self._out_count
        self.transition("STC_send_outputs", run_state)
        return self.wait_outputs(count)

    def stop(self):
        self.transition("STC_stop", "STOPPED")

    def reset(self):
        self.transition("STC_reset", "CONFIGURATION")

    def deregister(self):
        self.transition("STC_deregister", "ALIVE")

    def wait_state(self, state: str, timeout: float) -> bool:
        return self.lib.dcp_link_wait_state(self.link, P.STATE[state], int(timeout * 1e6)) == 0

    def request(self, fields: dict) -> dict:
        """Any request PDU; its response, decoded (for tests of refusals)."""
        p, _keep = P._to_struct(fields)
        resp = P.Pdu()
        rc = self.lib.dcp_link_request(self.link, ctypes.byref(p), self.timeout_us, 1,
                                       ctypes.byref(resp))
        if rc < 0:
            raise DcpMasterError(f"{fields['type_id']}", rc, self)
        return {"type": P.TYPE_NAMES[resp.type_id], "error_code": resp.error_code,
                "error": P.ERROR_NAMES.get(resp.error_code), "state_id": resp.state_id,
                "node": resp.node}
