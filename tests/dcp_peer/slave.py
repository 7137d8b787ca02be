"""A minimal DCP 1.0 slave over UDP/IPv4 serving the mass-spring-damper of model.py, in a
thread: the state machine of section 3.2 for the PDUs a master of one slave sends, the
validity checks of section 3.4.7 in the order of Table 107, data exchange of section 3.4.5,
NRT stepping (STC_do_step) and SRT ticks on its own clock.

What it records for the tests: ``states`` (every state entered, in order), ``journal`` (per
request: its name, the state it came in, "ack" or the error code's name) and ``counters``.

Readings of the standard where it is not explicit: ``pos`` numbers values (no gaps, Table 104
INCOMPLETE_CONFIG_GAP_*), not bytes (3.3.3.20 says bytes); STC_run is accepted in CONFIGURED
(-> SYNCHRONIZING, Table 52) and in SYNCHRONIZING/SYNCHRONIZED (-> RUNNING: 3.3.7.6 and
3.2.3.4, where the master starts the experiment); Table 11 conversions other than identity are
refused (INVALID_SOURCE_DATA_TYPE); the model has no transient: SYNCHRONIZED at once.
"""

from __future__ import annotations

import select
import socket
import threading
import time
import uuid as uuidlib

from . import pdu
from .dcpx import Description
from .model import MassSpringDamper

S = pdu.STATE_IDS
INITIALIZATION = {"CONFIGURED", "INITIALIZING", "INITIALIZED", "SENDING_I"}   # 3.2.3.3
RUN = {"SYNCHRONIZING", "SYNCHRONIZED", "RUNNING"}                            # 3.2.3.4
NON_REAL_TIME = {"COMPUTING", "COMPUTED", "SENDING_D"}                        # 3.2.3.5

# section 3.2.5: every transition of the state machine (from, to)
TRANSITIONS = {
    ("ALIVE", "CONFIGURATION"), ("CONFIGURATION", "PREPARING"), ("PREPARING", "PREPARED"),
    ("CONFIGURATION", "ALIVE"), ("STOPPED", "ALIVE"), ("ERRORRESOLVED", "ALIVE"),
    ("PREPARED", "CONFIGURING"), ("CONFIGURING", "CONFIGURED"),
    ("CONFIGURED", "INITIALIZING"), ("INITIALIZING", "INITIALIZED"),
    ("INITIALIZED", "SENDING_I"), ("SENDING_I", "CONFIGURED"),
    ("CONFIGURED", "RUNNING"), ("CONFIGURED", "SYNCHRONIZING"),
    ("SYNCHRONIZING", "SYNCHRONIZED"), ("SYNCHRONIZING", "RUNNING"),
    ("SYNCHRONIZED", "RUNNING"),
    ("SYNCHRONIZING", "COMPUTING"), ("SYNCHRONIZED", "COMPUTING"), ("RUNNING", "COMPUTING"),
    ("COMPUTING", "COMPUTED"), ("COMPUTED", "SENDING_D"),
    ("SENDING_D", "RUNNING"), ("SENDING_D", "SYNCHRONIZING"), ("SENDING_D", "SYNCHRONIZED"),
    ("STOPPING", "STOPPED"), ("STOPPED", "CONFIGURATION"), ("ERRORRESOLVED", "CONFIGURATION"),
    ("ERRORHANDLING", "ERRORRESOLVED"),
} | {(s, "STOPPING") for s in ("PREPARING", "PREPARED", "CONFIGURING", "CONFIGURED",
                               "SYNCHRONIZING", "SYNCHRONIZED", "RUNNING", "INITIALIZING",
                               "INITIALIZED", "SENDING_I", "COMPUTING", "COMPUTED",
                               "SENDING_D")} \
  | {(s, "ERRORHANDLING") for s in pdu.STATES[1:17]}

# Table 63 (receiving), with the readings above
ALLOWED = {
    "STC_register": {"ALIVE"},
    "STC_deregister": {"CONFIGURATION", "STOPPED", "ERRORRESOLVED"},
    "STC_prepare": {"CONFIGURATION"},
    "STC_configure": {"PREPARED"},
    "STC_initialize": {"CONFIGURED"},
    "STC_run": {"CONFIGURED", "SYNCHRONIZING", "SYNCHRONIZED"},
    "STC_do_step": RUN,                               # NRT only (Table 64 key 1)
    "STC_send_outputs": {"INITIALIZED", "COMPUTED"},
    "STC_stop": {a for a, b in TRANSITIONS if b == "STOPPING"},
    "STC_reset": {"STOPPED", "ERRORRESOLVED"},
    "INF_state": set(pdu.STATES),
    "INF_error": {"ERRORHANDLING", "ERRORRESOLVED"},  # else RSP_nack (section 3.4.8)
}
for _cfg in ("CFG_time_res", "CFG_steps", "CFG_input", "CFG_output", "CFG_clear",
             "CFG_target_network_information", "CFG_source_network_information",
             "CFG_parameter", "CFG_scope"):
    ALLOWED[_cfg] = {"CONFIGURATION"}                 # CFG_steps: SRT/HRT only (key 2)
DATA_CONSIDERED = INITIALIZATION | RUN | NON_REAL_TIME   # Table 63 DAT_input_output, keys 3, 6, 7


class Refusal(Exception):
    """A request answered by RSP_nack with this error code's name."""


class PeerSlave:
    def __init__(self, desc: Description, host: str = "127.0.0.1", port: int = 0,
                 model=MassSpringDamper):
        self.desc = desc
        self.model_class = model
        self.control = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.control.bind((host, port))
        self.host, self.port = self.control.getsockname()
        self.uuid = uuidlib.UUID(desc.uuid).bytes   # RFC 4122 byte order (3.3.3.22)
        self.states: list[str] = ["ALIVE"]
        self.journal: list[tuple[str, str, str]] = []
        self.counters = {"data_accepted": 0, "data_dropped": 0, "data_lost": 0,
                         "data_sent": 0, "ticks": 0, "dropped_foreign": 0, "dropped_invalid": 0}
        self.data_sources: dict[int, int] = {}      # data_id -> accepting socket's port
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._forget_master()

    # ---- life ----
    def __enter__(self) -> "PeerSlave":
        self._thread = threading.Thread(target=self._serve, name="dcp-peer-slave", daemon=True)
        self._thread.start()
        return self

    def __exit__(self, *exc) -> None:
        self._stop.set()
        self._thread.join(timeout=10)
        for s in [self.control, *self._data_sockets.values()]:
            s.close()

    @property
    def state(self) -> str:
        return self.states[-1]

    def _forget_master(self) -> None:
        self.master = None
        self.slave_id = 0
        self.last_seq = 0
        self.op_mode = None
        self._clear_configuration()

    def _clear_configuration(self) -> None:
        for s in getattr(self, "_data_sockets", {}).values():
            s.close()
        self._data_sockets: dict[int, socket.socket] = {}
        self.resolution = self.desc.resolution
        self.inputs: dict[int, dict[int, tuple[int, int]]] = {}   # data_id -> pos -> (vr, type)
        self.outputs: dict[int, dict[int, int]] = {}              # data_id -> pos -> vr
        self.scopes: dict[int, int] = {}
        self.steps: dict[int, int] = {}
        self.sources: dict[int, int] = {}                         # data_id -> port
        self.targets: dict[int, list[tuple[str, int]]] = {}
        self.parameters: dict[int, float] = {}
        self.input_values = {v.vr: v.start for v in self.desc.of("input")}
        self.data_seq_out: dict[int, int] = {}
        self.data_seq_in: dict[int, int] = {}
        self.model = None
        self.error_code = "NONE"
        self._history = None
        self._run_start = None

    # ---- the loop ----
    def _serve(self) -> None:
        while not self._stop.is_set():
            timeout = 0.05
            if self._run_start is not None:
                due = self._run_start + (self.counters["ticks"] + 1) * self.desc.dt
                timeout = max(0.0, min(timeout, due - time.monotonic()))
            readable, _, _ = select.select([self.control, *self._data_sockets.values()],
                                           [], [], timeout)
            if self.control in readable:
                self._drain_data()   # inputs sent before a request are taken in before it
                try:
                    data, addr = self.control.recvfrom(65535)
                    self._datagram(self.control, data, addr)
                except OSError:
                    pass
            self._drain_data()
            if self._run_start is not None and time.monotonic() >= \
                    self._run_start + (self.counters["ticks"] + 1) * self.desc.dt:
                self._tick()

    def _drain_data(self) -> None:
        """Every datagram waiting on the data ports (a master's inputs and its next request
        travel to different sockets here; their order is the master's)."""
        while self._data_sockets:
            ready, _, _ = select.select(list(self._data_sockets.values()), [], [], 0)
            if not ready:
                return
            for s in ready:
                try:
                    data, addr = s.recvfrom(65535)
                except OSError:
                    continue
                self._datagram(s, data, addr)

    def _datagram(self, sock, data: bytes, addr) -> None:
        if data and data[0] == pdu.TYPE_IDS["DAT_input_output"]:
            self._data(sock, data)
        elif sock is self.control:
            self._request(data, addr)
        else:
            self.counters["dropped_invalid"] += 1   # a data port carries data only

    # ---- data (section 3.4.5.1, checks of Table 109) ----
    def _data(self, sock, data: bytes) -> None:
        port = sock.getsockname()[1]
        try:
            p = pdu.decode(data)
        except pdu.PduError:
            self.counters["data_dropped"] += 1
            return
        layout = self.inputs.get(p["data_id"])
        if layout is None or self.sources.get(p["data_id"]) != port or \
                self.state not in DATA_CONSIDERED or not self._in_scope(p["data_id"]):
            self.counters["data_dropped"] += 1
            return
        entries = [layout[i] for i in range(len(layout))]
        try:
            values = pdu.unpack_values([pdu.DATA_TYPE_IDS[t] for _, t in entries], p["payload"])
        except pdu.PduError:
            self.counters["data_dropped"] += 1
            return
        last = self.data_seq_in.get(p["data_id"])
        if last is not None:
            gap = (p["pdu_seq_id"] - last) % 65536
            if gap == 0 or gap > 32768:          # repeated or older than the newest: dropped
                self.counters["data_dropped"] += 1
                return
            self.counters["data_lost"] += gap - 1
        self.data_seq_in[p["data_id"]] = p["pdu_seq_id"]
        for (vr, _), value in zip(entries, values):
            self.input_values[vr] = value
        self.data_sources[p["data_id"]] = port
        self.counters["data_accepted"] += 1

    def _in_scope(self, data_id: int) -> bool:
        scope = self.scopes.get(data_id, 0)        # Table 102
        initializing = self.state in INITIALIZATION
        return scope == 0 or (scope == 1) == initializing

    def _send_outputs(self) -> None:
        for data_id, layout in self.outputs.items():
            if not self._in_scope(data_id):
                continue
            by_vr = self.desc.by_vr()
            values = self.model.outputs()
            vrs = [layout[i] for i in range(len(layout))]
            payload = pdu.pack_values([by_vr[vr].data_type for vr in vrs],
                                      [values[by_vr[vr].name] for vr in vrs])
            seq = self.data_seq_out.get(data_id, 0)
            self.data_seq_out[data_id] = (seq + 1) % 65536
            datagram = pdu.encode("DAT_input_output", payload, pdu_seq_id=seq, data_id=data_id)
            for target in self.targets[data_id]:
                self.control.sendto(datagram, target)
                self.counters["data_sent"] += 1

    def _model_inputs(self) -> dict:
        return {v.name: self.input_values[v.vr] for v in self.desc.of("input")}

    def _tick(self) -> None:
        """SRT: one resolution step on the slave's clock, outputs every CFG_steps ticks."""
        self.counters["ticks"] += 1
        self.model.step(self._model_inputs(), 1)
        if all(self.counters["ticks"] % self.steps.get(d, 1) == 0 for d in self.outputs):
            self._send_outputs()

    # ---- control (Table 107) ----
    def _request(self, data: bytes, addr) -> None:
        header = pdu.request_header(data)
        if header is None or not pdu.is_request(header[0]) or \
                (header[0] not in pdu.LAYOUTS and header[0] not in pdu.UNSUPPORTED_REQUESTS):
            self.counters["dropped_invalid"] += 1                    # order 1: type id
            return
        type_id, seq, receiver = header
        name = pdu.LAYOUTS[type_id][0] if type_id in pdu.LAYOUTS else \
            pdu.UNSUPPORTED_REQUESTS[type_id]
        if self.master is not None and addr != self.master:           # 4.2.1: one master
            self.counters["dropped_foreign"] += 1
            return
        if (self.master is None and receiver == 0) or \
                (self.master is not None and receiver != self.slave_id):
            self.counters["dropped_invalid"] += 1                    # order 1: receiver
            return
        sender = self.slave_id if self.master is not None else receiver
        came_in = self.state
        if self.master is not None:                                   # order 2 (3.4.1.1)
            expected = (self.last_seq + 1) % 65536
            if seq != expected:
                self._reply(addr, "RSP_nack", resp_seq_id=seq, sender=sender,
                            exp_seq_id=expected, error_code=pdu.ERRORS["INVALID_SEQUENCE_ID"])
                self.journal.append((name, came_in, "INVALID_SEQUENCE_ID"))
                return
            self.last_seq = seq
        try:
            if type_id in pdu.UNSUPPORTED_REQUESTS:                   # order 3
                raise Refusal("NOT_SUPPORTED_PDU")
            try:
                p = pdu.decode(data)                                  # order 4
            except pdu.PduError:
                raise Refusal("INVALID_LENGTH") from None
            if self.state not in ALLOWED[name] or \
                    (name == "CFG_steps" and self.op_mode == pdu.OP_MODES["NRT"]) or \
                    (name == "STC_do_step" and self.op_mode != pdu.OP_MODES["NRT"]):
                raise Refusal("PROTOCOL_ERROR_PDU_NOT_ALLOWED_IN_THIS_STATE")  # order 5
            if name.startswith("STC_") and p["state_id"] != S[self.state]:
                raise Refusal("INVALID_STATE_ID")                     # order 6 (Tables 110-119)
            after = getattr(self, "_" + name)(p, addr)                # semantics, then act
        except Refusal as r:
            self._reply(addr, "RSP_nack", resp_seq_id=seq, sender=sender,
                        exp_seq_id=(self.last_seq + 1) % 65536, error_code=pdu.ERRORS[str(r)])
            self.journal.append((name, came_in, str(r)))
            return
        self.journal.append((name, came_in, "ack"))
        if name == "INF_state":
            self._reply(addr, "RSP_state_ack", resp_seq_id=seq, sender=sender,
                        state_id=S[self.state])
        elif name == "INF_error":
            self._reply(addr, "RSP_error_ack", resp_seq_id=seq, sender=sender,
                        error_code=pdu.ERRORS[self.error_code])
        else:
            self._reply(addr, "RSP_ack", resp_seq_id=seq, sender=sender)
        if after:
            after()                                                   # 3.4.3: ack, then move

    def _reply(self, addr, name: str, **fields) -> None:
        self.control.sendto(pdu.encode(name, **fields), addr)

    def _enter(self, state: str) -> None:
        """A transition, reported by NTF_state_changed (section 3.4.4)."""
        assert (self.state, state) in TRANSITIONS, (self.state, state)
        self.states.append(state)
        if self.master is not None:
            self._reply(self.master, "NTF_state_changed", sender=self.slave_id,
                        state_id=S[state])

    def _fail(self, error: str) -> None:
        """SIG_error, then the error resolved at once (section 3.4.10.2): a safe state."""
        self.error_code = error
        self._run_start = None
        self._enter("ERRORHANDLING")
        self._enter("ERRORRESOLVED")

    # ---- requests: check the semantics, return what to do after the answer ----
    def _INF_state(self, p, addr):
        return None

    def _INF_error(self, p, addr):
        return None

    def _STC_register(self, p, addr):
        if p["slave_uuid"] != self.uuid:                         # Table 110
            raise Refusal("INVALID_UUID")
        modes = {pdu.OP_MODES[m] for m in self.desc.op_modes}
        if p["op_mode"] not in modes:
            raise Refusal("INVALID_OP_MODE")
        if p["major_version"] != 1:
            raise Refusal("INVALID_MAJOR_VERSION")
        if p["minor_version"] != 0:
            raise Refusal("INVALID_MINOR_VERSION")
        self.master, self.slave_id = addr, p["receiver"]
        self.last_seq, self.op_mode = p["pdu_seq_id"], p["op_mode"]
        return lambda: self._enter("CONFIGURATION")

    def _STC_deregister(self, p, addr):
        def leave():
            self._enter("ALIVE")
            self._forget_master()
        return leave

    def _STC_reset(self, p, addr):
        def reset():
            self._clear_configuration()
            self._enter("CONFIGURATION")
        return reset

    def _CFG_clear(self, p, addr):
        self._clear_configuration()

    def _CFG_time_res(self, p, addr):
        if (p["numerator"], p["denominator"]) != self.desc.resolution:   # fixed (Table 162)
            raise Refusal("INVALID_TIME_RESOLUTION")

    def _CFG_steps(self, p, addr):
        if p["steps"] != 1:     # peer.dcpx: defaultSteps 1, fixedSteps true (Table 100, 2c)
            raise Refusal("INVALID_STEPS")
        self.steps[p["data_id"]] = p["steps"]

    def _CFG_input(self, p, addr):
        var = self.desc.by_vr().get(p["target_vr"])
        if var is None or var.causality != "input":              # Table 123
            raise Refusal("INVALID_VALUE_REFERENCE")
        if pdu.DATA_TYPE_IDS.get(p["source_data_type"]) != var.data_type:
            raise Refusal("INVALID_SOURCE_DATA_TYPE")
        self.inputs.setdefault(p["data_id"], {})[p["pos"]] = (var.vr, p["source_data_type"])

    def _CFG_output(self, p, addr):
        var = self.desc.by_vr().get(p["source_vr"])
        if var is None or var.causality != "output":             # Table 124
            raise Refusal("INVALID_VALUE_REFERENCE")
        self.outputs.setdefault(p["data_id"], {})[p["pos"]] = var.vr

    def _CFG_scope(self, p, addr):
        if p["scope"] not in pdu.SCOPES.values():                # Table 131
            raise Refusal("INVALID_SCOPE")
        self.scopes[p["data_id"]] = p["scope"]

    def _CFG_source_network_information(self, p, addr):
        if p["transport_protocol"] != pdu.UDP_IPV4:              # Table 126
            raise Refusal("INVALID_TRANSPORT_PROTOCOL")
        if p["port"] == 0 or not self.desc.accepts_data_port(p["port"]):   # 4.2.1.3
            raise Refusal("INVALID_NETWORK_INFORMATION")
        self.sources[p["data_id"]] = p["port"]

    def _CFG_target_network_information(self, p, addr):
        if p["transport_protocol"] != pdu.UDP_IPV4:              # Table 125
            raise Refusal("INVALID_TRANSPORT_PROTOCOL")
        if p["port"] == 0 or p["ip_address"] == 0:
            raise Refusal("INVALID_NETWORK_INFORMATION")
        self.targets.setdefault(p["data_id"], []).append((pdu.u32_to_ip(p["ip_address"]),
                                                          p["port"]))

    def _CFG_parameter(self, p, addr):
        var = self.desc.by_vr().get(p["parameter_vr"])
        if var is None or var.causality != "parameter":          # Table 127
            raise Refusal("INVALID_VALUE_REFERENCE")
        if pdu.DATA_TYPE_IDS.get(p["source_data_type"]) != var.data_type:
            raise Refusal("INVALID_SOURCE_DATA_TYPE")
        if len(p["payload"]) != pdu.size_of(var.data_type):
            raise Refusal("INVALID_LENGTH")
        self.parameters[var.vr] = pdu.unpack_value(var.data_type, p["payload"])

    def _STC_prepare(self, p, addr):
        for layouts, gap in ((self.inputs, "INCOMPLETE_CONFIG_GAP_INPUT_POS"),
                             (self.outputs, "INCOMPLETE_CONFIG_GAP_OUTPUT_POS")):  # Table 112
            if any(sorted(lay) != list(range(len(lay))) for lay in layouts.values()):
                raise Refusal(gap)
        if any(d not in self.sources for d in self.inputs):
            raise Refusal("INCOMPLETE_CONFIG_NW_INFO_INPUT")
        if any(d not in self.targets for d in self.outputs):
            raise Refusal("INCOMPLETE_CONFIG_NW_INFO_OUTPUT")
        if self.op_mode != pdu.OP_MODES["NRT"] and any(d not in self.steps for d in self.outputs):
            raise Refusal("INCOMPLETE_CONFIG_STEPS")
        if any(d not in self.scopes for d in [*self.inputs, *self.outputs]):
            raise Refusal("INCOMPLETE_CONFIG_SCOPE")

        def prepare():
            self._enter("PREPARING")
            try:                     # Table 16: a receiving port per source network information
                for port in set(self.sources.values()):
                    if port == self.port:
                        continue     # inputs on the control port: that socket receives them
                    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
                    self._data_sockets[port] = s
                    s.bind((self.desc.data_host or self.host, port))
            except OSError:
                self._fail("INVALID_NETWORK_INFORMATION")
                return
            self._enter("PREPARED")
        return prepare

    def _STC_configure(self, p, addr):
        def configure():
            self._enter("CONFIGURING")
            names = {v.vr: v.name for v in self.desc.of("parameter")}
            self.model = self.model_class(self.desc.dt, {names[vr]: value for vr, value
                                                         in self.parameters.items()})
            self._enter("CONFIGURED")
        return configure

    def _STC_initialize(self, p, addr):
        def initialize():     # the model has no algebraic part: its start outputs stand
            self._enter("INITIALIZING")
            self._enter("INITIALIZED")
        return initialize

    def _STC_send_outputs(self, p, addr):
        def send():
            if self.state == "INITIALIZED":
                self._enter("SENDING_I")
                self._send_outputs()
                self._enter("CONFIGURED")
            else:
                self._enter("SENDING_D")
                self._send_outputs()
                self._enter(self._history)        # Run is re-entered where it was left
        return send

    def _STC_run(self, p, addr):
        nrt = self.op_mode == pdu.OP_MODES["NRT"]
        if not nrt and p["time"] != 0 and p["time"] < time.time():   # 3.3.7.6
            raise Refusal("INVALID_START_TIME")

        def run():
            if self.state == "CONFIGURED":
                self._enter("SYNCHRONIZING")
                self._enter("SYNCHRONIZED")
                return
            self._enter("RUNNING")
            if not nrt:        # the experiment starts at time (Unix seconds), or now
                wait = max(0.0, p["time"] - time.time()) if p["time"] else 0.0
                self._run_start = time.monotonic() + wait
        return run

    def _STC_do_step(self, p, addr):
        if p["steps"] < 1 or p["steps"] > 100:      # peer.dcpx NonRealTime min/max
            raise Refusal("INVALID_STEPS")

        def step():
            self._history = self.state
            self._enter("COMPUTING")
            self.model.step(self._model_inputs(), p["steps"])
            self._enter("COMPUTED")
        return step

    def _STC_stop(self, p, addr):
        def stop():
            self._run_start = None
            self._enter("STOPPING")
            self._enter("STOPPED")
        return stop
