"""One FMI 3.0 Co-Simulation FMU loaded through fmpy (``fmpy.fmi3.FMU3Slave``), with the same
interface as the FMI 2.0 instance (cosim/fmu_instance.py: FmuInstance), so that the master,
the pool and both stepping loops take either.

The loops call the FMI 2.0-shaped functions of the adapter (cosim/fmi3_adapter.c) with the
adapter of this instance as their component; everything else goes through :meth:`call`,
checked against the FMI 3.0 state machine (cosim/fmi3_lifecycle.py). fmi3DoStep's event,
early return and termination reports are handled by :meth:`handle_step_event`.
"""

from __future__ import annotations

import logging
import tempfile
from ctypes import (POINTER, addressof, byref, c_bool, c_char_p, c_double, c_int, c_size_t,
                    c_ubyte, c_uint, c_void_p, cast)

import fmpy
import numpy as np
from fmpy.fmi3 import FMU3Slave

import cosim.fmi3_adapter as fmi3_adapter
from .errors import FmuLoadError, SimulationError
from .fmi3_adapter import A3, A3_EVENT, TYPES, A3Var
from .fmi3_lifecycle import Lifecycle3
from .instance_base import InstanceBase
from .fmi3_model import TYPE_CODES, Fmi3ModelInfo

STATUS = {0: "fmi3OK", 1: "fmi3Warning", 2: "fmi3Discard", 3: "fmi3Error", 4: "fmi3Fatal"}
_LOG_LEVEL = {0: logging.DEBUG, 1: logging.WARNING, 2: logging.WARNING, 3: logging.ERROR,
              4: logging.CRITICAL}
#: the loops' FMI 2.0 names of the adapter's calls -> the FMI 3.0 family they stand for
_LOOP_CALLS = {"fmi2DoStep": "fmi3DoStep", "fmi2GetReal": "fmi3Get", "fmi2GetInteger": "fmi3Get",
               "fmi2GetBoolean": "fmi3Get", "fmi2SetReal": "fmi3Set",
               "fmi2SetInteger": "fmi3Set", "fmi2SetBoolean": "fmi3Set"}
_SIGNATURES = {
    "fmi3EnterInitializationMode": [c_bool, c_double, c_double, c_bool, c_double],
    "fmi3ExitInitializationMode": [],
    "fmi3EnterEventMode": [],
    "fmi3UpdateDiscreteStates": [POINTER(c_bool)] * 5 + [POINTER(c_double)],
    "fmi3EnterStepMode": [],
    "fmi3Terminate": [],
    "fmi3Reset": [],
    "fmi3FreeInstance": [],
    "fmi3SetString": [POINTER(c_uint), c_size_t, POINTER(c_char_p), c_size_t],
    "fmi3SetBinary": [POINTER(c_uint), c_size_t, POINTER(c_size_t), POINTER(POINTER(c_ubyte)),
                      c_size_t],
}
#: event iterations at one instant before the FMU is taken to loop forever
MAX_EVENT_ITERATIONS = 1000


class Fmi3Instance(InstanceBase):
    """An instantiated FMI 3.0 FMU: fmpy's FMU3Slave, its adapter for the loops, its log
    messages and its place in the FMI 3.0 state machine."""

    TERMINATION_REPORT = "terminateSimulation"  # how it says it ends the simulation
    PREFIX, VERSION, STATUS = "fmi3", "3.0", STATUS

    def __init__(self, info: Fmi3ModelInfo, instance_name: str, logging_on: bool = False):
        self.info = info
        self.name = instance_name
        self.logging_on = logging_on
        self.messages: list[str] = []
        self.lifecycle = Lifecycle3(event_mode=info.event_mode)
        self.used = False
        self.slave = None
        self._log = logging.getLogger(f"cosim.fmu.{instance_name}")
        self._start_time, self._stop_time = 0.0, None
        self._tmp = tempfile.mkdtemp(prefix=f"cosim-{instance_name}-")
        try:
            lib = fmi3_adapter.library()
        except FmuLoadError:
            self.close()
            raise
        self._load_slave(FMU3Slave, fmpy.platform_tuple)
        try:
            self.slave.instantiate(loggingOn=logging_on, eventModeUsed=info.event_mode,
                                   earlyReturnAllowed=info.early_return,
                                   logMessage=self._on_log)
        except Exception:
            msg = self.messages[-1] if self.messages else \
                "fmi3InstantiateCoSimulation returned NULL"
            self.slave.freeLibrary()
            self.slave = None
            self.close()
            raise FmuLoadError(f"{info.path}: instantiation failed: {msg}") from None
        dll = self.slave.dll
        self._fn = {}
        for name, args in _SIGNATURES.items():
            f = dll[name]
            f.argtypes = [c_void_p, *args]
            f.restype = None if name == "fmi3FreeInstance" else c_int
            self._fn[name] = f
        self._build_adapter(dll, lib)

    def _on_log(self, env, status, category, message) -> None:
        text = message.decode("utf-8", "replace") if message else ""
        if status >= 2:
            self.messages.append(text)
        self._log.log(_LOG_LEVEL.get(status, logging.INFO), "[%s] %s",
                      category.decode() if category else "", text)

    def _build_adapter(self, dll, lib) -> None:
        table = self.info.table
        self._vars = (A3Var * max(1, len(table)))()
        shadow_of: dict[int, int] = {}
        n_shadow = 0
        for e, (vr, type_, elem, size, _) in zip(self._vars, table):
            e.vr, e.type, e.elem, e.size = vr, TYPE_CODES.get(type_, -1), elem, size
            if size > 1:
                if vr not in shadow_of:
                    shadow_of[vr] = n_shadow
                    n_shadow += size
                e.shadow = shadow_of[vr]
        self._shadow = np.zeros(max(1, n_shadow))
        self._build_shadow_starts()
        scratch, n_vr = fmi3_adapter.scratch_sizes(table)
        self._scratch = (c_ubyte * scratch)()
        self._vr_scratch = (c_uint * n_vr)()
        a = self.a3 = A3()
        a.instance = self.slave.component
        for i, t in enumerate(TYPES):
            a.get[i] = cast(dll[f"fmi3Get{t}"], c_void_p).value
            a.set[i] = cast(dll[f"fmi3Set{t}"], c_void_p).value
        a.do_step = cast(dll["fmi3DoStep"], c_void_p).value
        a.vars = cast(self._vars, POINTER(A3Var))
        a.shadow = self._shadow.ctypes.data_as(POINTER(c_double))
        a.scratch = cast(self._scratch, POINTER(c_ubyte))
        a.vr_scratch = cast(self._vr_scratch, POINTER(c_uint))
        self.component = c_void_p(addressof(a))
        self.c_get_real, self.c_set_real = lib.a3_get_real, lib.a3_set_real
        self.c_get_integer, self.c_set_integer = lib.a3_get_integer, lib.a3_set_integer
        self.c_get_boolean, self.c_set_boolean = lib.a3_get_boolean, lib.a3_set_boolean
        self.c_do_step = lib.a3_do_step

    # ------------------------------------------------------------------ calls

    def _handle(self):
        return self.slave.component

    def setup(self, stop_time: float) -> None:
        """FMI 3.0 has no fmi2SetupExperiment: the times go with fmi3EnterInitializationMode."""
        self._start_time, self._stop_time = 0.0, stop_time

    def enter_initialization(self) -> None:
        stop = self._stop_time
        self.checked("fmi3EnterInitializationMode", self._start_time, False, 0.0,
                     self._start_time, stop is not None, stop if stop is not None else 0.0)

    def exit_initialization(self) -> None:
        """With event mode, initialisation ends in Event Mode: its discrete states are
        brought up to date, then Step Mode."""
        t = self._start_time
        self.checked("fmi3ExitInitializationMode", t)
        if self.lifecycle.state == "event":
            if self.update_discrete_states(t):
                raise SimulationError(f"component {self.name!r} asked to terminate during "
                                      "initialisation", time=t)
            self.checked("fmi3EnterStepMode", t)

    def update_discrete_states(self, t: float) -> bool:
        """fmi3UpdateDiscreteStates until no more updates are needed; whether the FMU asked
        to terminate."""
        flags = [c_bool() for _ in range(5)]
        next_time = c_double()
        for _ in range(MAX_EVENT_ITERATIONS):
            self.checked("fmi3UpdateDiscreteStates", t, *[byref(f) for f in flags],
                         byref(next_time))
            again, terminate = flags[0].value, flags[1].value
            if terminate:
                return True
            if not again:
                return False
        raise SimulationError(f"component {self.name!r}: fmi3UpdateDiscreteStates still needs "
                              f"updates after {MAX_EVENT_ITERATIONS} iterations at t = {t:.6g} s",
                              time=t)

    def handle_step_event(self, t: float, h: float) -> bool:
        """After a do-step from t by h returned A3_EVENT: event mode where the FMU asked for
        it, then, after an early return, the rest of the step to t + h (so that it meets the
        others on the grid). Returns whether the FMU asked to end the simulation."""
        a = self.a3
        end = t + h
        for _ in range(MAX_EVENT_ITERATIONS):
            t_ev = a.last_time if a.early else end
            if a.event:
                self.checked("fmi3EnterEventMode", t_ev)
                if self.update_discrete_states(t_ev):
                    return True
                self.checked("fmi3EnterStepMode", t_ev)
            if a.terminate:
                return True
            rest = end - a.last_time
            if not a.early or rest <= 1e-12 * max(1.0, abs(end)):
                return False
            st = self.c_do_step(self.component, c_double(a.last_time), c_double(rest), c_int(1))
            if st == A3_EVENT:
                continue
            if st > 1:
                self.loop_failed("fmi2DoStep", st)
                raise self.call_failed("fmi2DoStep", st, a.last_time)
            return False
        raise SimulationError(f"component {self.name!r}: still returning early after "
                              f"{MAX_EVENT_ITERATIONS} tries in the step from t = {t:.6g} s",
                              time=t)

    def loop_failed(self, call: str, status: int) -> None:
        """A loop's call through the adapter returned ``status``; an inexact value is the
        adapter's refusal, which leaves the FMU as it was."""
        if call in _LOOP_CALLS and self.a3.failed_reason == 1:
            return
        self.lifecycle.after(_LOOP_CALLS.get(call, call), status)

    def set_values(self, type_: str, vrs: list[int], values: list) -> int:
        """Values of one kind (Real, Integer, Boolean through the adapter; String, Binary)
        on the adapter's value references ``vrs``; the status."""
        n = len(vrs)
        if type_ in ("String", "Binary"):
            return self._set_text(type_, vrs, values)
        fn = {"Real": self.c_set_real, "Integer": self.c_set_integer,
              "Boolean": self.c_set_boolean}[type_]
        if not self.lifecycle.allows("fmi3Set"):
            raise SimulationError(f"component {self.name!r}: fmi3Set is not allowed in state "
                                  f"{self.lifecycle.state} (FMI 3.0 state machine)")
        buf = (c_double * n)(*[float(v) for v in values]) if type_ == "Real" else \
            (c_int * n)(*[int(v) for v in values])
        status = fn(self.component, (c_uint * n)(*vrs), c_size_t(n), buf)
        if status > 1:
            self.loop_failed(f"fmi2Set{type_}", status)
        return status

    def _set_text(self, type_: str, vrs: list[int], values: list) -> int:
        table = self.info.table
        refs = [table[v][0] for v in vrs]
        n = len(refs)
        vr = (c_uint * n)(*refs)
        if type_ == "String":
            return self.call("fmi3SetString", vr, n,
                             (c_char_p * n)(*[str(v).encode("utf-8") for v in values]), n)
        data = [bytes(v) for v in values]
        bufs = [(c_ubyte * max(1, len(d))).from_buffer_copy(d or b"\0") for d in data]
        ptrs = (POINTER(c_ubyte) * n)(*[cast(b, POINTER(c_ubyte)) for b in bufs])
        return self.call("fmi3SetBinary", vr, n, (c_size_t * n)(*[len(d) for d in data]),
                         ptrs, n)

    def set_rounding(self, vrs) -> None:
        """The inputs (adapter value references) that a connection named ``rounded`` feeds:
        set to the nearest Float32; every other value stays exact."""
        chosen = set(vrs)
        for i, e in enumerate(self._vars):
            e.round = int(i in chosen)

    def terminated_by_itself(self) -> bool:
        """Whether the last fmi3DoStep said terminateSimulation."""
        return bool(self.a3.terminate)

    # ------------------------------------------------------------------ end of a run

    def _after_reset(self) -> None:
        self._build_shadow_starts()  # the arrays' start values again

    def _build_shadow_starts(self) -> None:
        for e, vi in zip(self._vars, self.info.variables.values()):
            if e.size > 1 and isinstance(vi.start, (int, float)):
                self._shadow[e.shadow + e.elem] = float(vi.start)

    def _failed_call_name(self, call: str) -> str:
        if call not in _LOOP_CALLS:
            return call
        a = self.a3
        if call == "fmi2DoStep" or a.failed_type < 0:
            return "fmi3DoStep"
        return f"fmi3{'Set' if a.failed_set else 'Get'}{TYPES[a.failed_type]}"

    def call_failed(self, call: str, status: int, t: float) -> SimulationError:
        a = self.a3
        if call in _LOOP_CALLS and a.failed_reason == 1:
            name = list(self.info.variables)[a.failed_vr]
            vi = self.info.variables[name]
            what = "read" if not a.failed_set else "set"
            return SimulationError(
                f"component {self.name!r}: {name} ({vi.fmi_type}) {what} at t = {t:.6g} s: "
                "a value the connection cannot carry exactly (an integer beyond 2^53 in "
                "magnitude, or out of the type's range)", time=t)
        return super().call_failed(call, status, t)
