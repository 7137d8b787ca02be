"""A minimal DCP 1.0 master of one slave over UDP/IPv4, and that slave's data peer: register,
configure inputs/outputs/parameters, initialize, run, step (NRT) or let it tick (SRT), stop,
deregister. Requests follow the patterns of sections 3.4.2 and 3.4.3 (answer, then
NTF_state_changed); the slave's data port is taken from its .dcpx (section 4.2.1.3)."""

from __future__ import annotations

import socket
import time
import uuid as uuidlib

from . import pdu
from .dcpx import Description

IN_DATA_ID, OUT_DATA_ID = 1, 2


class DcpRefused(RuntimeError):
    def __init__(self, request: str, error: str, exp_seq_id: int):
        super().__init__(f"{request}: RSP_nack {error} (exp_seq_id {exp_seq_id})")
        self.request, self.error, self.exp_seq_id = request, error, exp_seq_id


class PeerMaster:
    def __init__(self, desc: Description, slave: tuple[str, int], slave_id: int = 1,
                 timeout: float = 3.0, first_seq: int = 0):
        self.desc = desc
        self.slave = slave
        self.slave_id = slave_id
        self.timeout = timeout
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.seq = first_seq                  # 3.4.1: the master sets the first one
        self.state: str | None = None
        self.states: list[str] = []           # from NTF_state_changed, in order
        self.outputs: dict | None = None      # the newest outputs, by name
        self.data_received = 0
        self.data_seq = 0
        self.inputs = desc.of("input")
        self.output_vars = desc.of("output")
        ports = desc.data_ports
        self.data_port = ports[0][0] if ports else slave[1]

    def close(self) -> None:
        self.sock.close()

    def __enter__(self) -> "PeerMaster":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # ---- receiving ----
    def _receive(self, deadline: float) -> dict | None:
        """One PDU from the slave (NTF and DAT are taken in as they come), None at deadline."""
        self.sock.settimeout(max(1e-4, deadline - time.monotonic()))
        try:
            data, addr = self.sock.recvfrom(65535)
        except socket.timeout:
            return None
        try:
            p = pdu.decode(data)
        except pdu.PduError:
            return {"type": "invalid"}
        if p["type"] == "NTF_state_changed":
            self.state = pdu.STATES[p["state_id"]]
            self.states.append(self.state)
        elif p["type"] == "DAT_input_output" and p["data_id"] == OUT_DATA_ID:
            values = pdu.unpack_values([v.data_type for v in self.output_vars], p["payload"])
            self.outputs = {v.name: x for v, x in zip(self.output_vars, values)}
            self.data_received += 1
        return p

    def drain(self, seconds: float = 0.0) -> None:
        deadline = time.monotonic() + seconds
        # stop at the deadline even while data keeps coming (an SRT slave streams at its rate)
        while self._receive(deadline) is not None and time.monotonic() < deadline:
            pass

    def request(self, name: str, payload: bytes = b"", **fields) -> dict:
        """Send a request with the next sequence id; its response (RSP_*)."""
        seq = self.seq
        self.seq = (self.seq + 1) % 65536
        datagram = pdu.encode(name, payload, pdu_seq_id=seq, receiver=self.slave_id, **fields)
        p = self.exchange(datagram, seq)
        if p["type"] == "RSP_nack":
            raise DcpRefused(name, pdu.ERROR_NAMES.get(p["error_code"], hex(p["error_code"])),
                             p["exp_seq_id"])
        return p

    def exchange(self, datagram: bytes, seq: int) -> dict:
        """Send any datagram to the control port; the response carrying resp_seq_id seq."""
        self.sock.sendto(datagram, self.slave)
        deadline = time.monotonic() + self.timeout
        while True:
            p = self._receive(deadline)
            if p is None:
                raise TimeoutError(f"no answer to request {seq} within {self.timeout} s")
            if p["type"].startswith("RSP_") and p["resp_seq_id"] == seq:
                return p

    def wait_for(self, condition, what: str) -> None:
        deadline = time.monotonic() + self.timeout
        while not condition():
            if self._receive(deadline) is None:
                raise TimeoutError(f"{what} not within {self.timeout} s (state {self.state})")

    def transition(self, name: str, to: str, **fields) -> None:
        """A state change request (3.4.3): RSP_ack, then NTF_state_changed(to)."""
        before = len(self.states)
        self.request(name, state_id=pdu.STATE_IDS[self.state], **fields)
        self.wait_for(lambda: to in self.states[before:], f"{name}: state {to}")

    def query_state(self) -> str:
        p = self.request("INF_state")
        return pdu.STATES[p["state_id"]]

    # ---- the life cycle ----
    def register(self, op_mode: str) -> None:
        self.state = "ALIVE"
        self.transition("STC_register", "CONFIGURATION",
                        slave_uuid=uuidlib.UUID(self.desc.uuid).bytes,
                        op_mode=pdu.OP_MODES[op_mode], major_version=1, minor_version=0)
        self.op_mode = op_mode

    def configure(self, parameters: dict | None = None) -> None:
        me = self.sock.getsockname()
        self.request("CFG_time_res", numerator=self.desc.resolution[0],
                     denominator=self.desc.resolution[1])
        if self.inputs:
            self.request("CFG_scope", data_id=IN_DATA_ID, scope=0)
            for pos, v in enumerate(self.inputs):
                self.request("CFG_input", data_id=IN_DATA_ID, pos=pos, target_vr=v.vr,
                             source_data_type=pdu.DATA_TYPES[v.data_type][0])
            self.request("CFG_source_network_information", data_id=IN_DATA_ID,
                         transport_protocol=pdu.UDP_IPV4, port=self.data_port,
                         ip_address=pdu.ip_to_u32(self.slave[0]))
        self.request("CFG_scope", data_id=OUT_DATA_ID, scope=0)
        for pos, v in enumerate(self.output_vars):
            self.request("CFG_output", data_id=OUT_DATA_ID, pos=pos, source_vr=v.vr)
        if self.op_mode != "NRT":
            self.request("CFG_steps", data_id=OUT_DATA_ID, steps=1)
        self.request("CFG_target_network_information", data_id=OUT_DATA_ID,
                     transport_protocol=pdu.UDP_IPV4, port=me[1], ip_address=pdu.ip_to_u32(me[0]))
        by_name = {v.name: v for v in self.desc.of("parameter")}
        for name, value in (parameters or {}).items():
            v = by_name[name]
            self.request("CFG_parameter", pdu.pack_value(v.data_type, value), parameter_vr=v.vr,
                         source_data_type=pdu.DATA_TYPES[v.data_type][0])
        self.transition("STC_prepare", "PREPARED")
        self.transition("STC_configure", "CONFIGURED")

    def send_inputs(self, values: dict) -> None:
        payload = pdu.pack_values([v.data_type for v in self.inputs],
                                  [values[v.name] for v in self.inputs])
        self.sock.sendto(pdu.encode("DAT_input_output", payload, pdu_seq_id=self.data_seq,
                                    data_id=IN_DATA_ID), (self.slave[0], self.data_port))
        self.data_seq = (self.data_seq + 1) % 65536

    def _send_outputs(self, back_to: str) -> dict:
        """STC_send_outputs: the outputs (DAT_input_output) and the state it returns to."""
        count, before = self.data_received, len(self.states)
        self.request("STC_send_outputs", state_id=pdu.STATE_IDS[self.state])
        self.wait_for(lambda: self.data_received > count and back_to in self.states[before:],
                      "the outputs after STC_send_outputs")
        return dict(self.outputs)

    def initialize(self, inputs: dict) -> dict:
        """Initial inputs, STC_initialize, STC_send_outputs: the initial outputs."""
        self.send_inputs(inputs)
        self.transition("STC_initialize", "INITIALIZED")
        return self._send_outputs("CONFIGURED")

    def run(self, start_time: int = 0) -> None:
        """STC_run twice: SYNCHRONIZING/SYNCHRONIZED, then RUNNING (at start_time, Unix s)."""
        self.transition("STC_run", "SYNCHRONIZED", time=0)
        self.transition("STC_run", "RUNNING", time=start_time)

    def do_step(self, inputs: dict, steps: int = 1) -> dict:
        """NRT: inputs, STC_do_step -> COMPUTED, STC_send_outputs: the outputs."""
        self.send_inputs(inputs)
        self.transition("STC_do_step", "COMPUTED", steps=steps)
        return self._send_outputs("RUNNING")

    def stop(self) -> None:
        self.transition("STC_stop", "STOPPED")

    def deregister(self) -> None:
        self.transition("STC_deregister", "ALIVE")
