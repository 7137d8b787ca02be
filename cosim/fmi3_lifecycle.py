"""The FMI 3.0 Co-Simulation state machine of one FMU instance, as the importer must follow it
(the FMI 2.0 one is cosim/lifecycle.py; the same interface, so the master treats both alike).

States (FMI 3.0, section 4.2.1, co-simulation; named as the FMI 2.0 machine's where they mean
the same):

* ``instantiated``: after fmi3InstantiateCoSimulation or fmi3Reset;
* ``initializing``: Initialization Mode;
* ``running``: Step Mode;
* ``event``: Event Mode (after fmi3ExitInitializationMode when event mode is used, or after
  fmi3EnterEventMode), left by fmi3EnterStepMode;
* ``step_failed``: fmi3DoStep returned fmi3Discard: only getters, fmi3Terminate, fmi3Reset and
  fmi3FreeInstance;
* ``terminated``, ``error``, ``fatal``, ``freed``: as for FMI 2.0.
"""

from __future__ import annotations

from .lifecycle import DISCARD, ERROR, FATAL, WARNING

_ALLOWED = {
    "fmi3EnterInitializationMode": {"instantiated"},
    "fmi3ExitInitializationMode": {"initializing"},
    "fmi3Set": {"instantiated", "initializing", "running", "event"},
    "fmi3Get": {"initializing", "running", "event", "step_failed", "terminated"},
    "fmi3DoStep": {"running"},
    "fmi3EnterEventMode": {"running"},
    "fmi3UpdateDiscreteStates": {"event"},
    "fmi3EnterStepMode": {"event"},
    "fmi3Terminate": {"running", "event", "step_failed"},
    "fmi3Reset": {"instantiated", "initializing", "running", "event", "step_failed",
                  "terminated", "error"},
    "fmi3FreeInstance": {"instantiated", "initializing", "running", "event", "step_failed",
                         "terminated", "error", "fatal"},
}
_NEXT = {
    "fmi3EnterInitializationMode": "initializing",
    "fmi3EnterEventMode": "event",
    "fmi3EnterStepMode": "running",
    "fmi3Terminate": "terminated",
    "fmi3Reset": "instantiated",
    "fmi3FreeInstance": "freed",
}


def call_family(call: str) -> str:
    """'fmi3SetFloat64' -> 'fmi3Set', 'fmi3GetBinary' -> 'fmi3Get'."""
    for family in ("fmi3Set", "fmi3Get"):
        if call.startswith(family) and call != "fmi3SetDebugLogging":
            return family
    return call


class Lifecycle3:
    """The state of one FMI 3.0 instance; starts ``instantiated``. ``event_mode``: whether it
    was instantiated with eventModeUsed (then initialisation ends in Event Mode)."""

    def __init__(self, event_mode: bool = False):
        self.state = "instantiated"
        self.event_mode = event_mode

    def allows(self, call: str) -> bool:
        return self.state in _ALLOWED.get(call_family(call), ())

    def after(self, call: str, status: int) -> None:
        if call == "fmi3FreeInstance":
            self.state = "freed"
        elif status == FATAL:
            self.state = "fatal"
        elif status >= ERROR:
            self.state = "error"
        elif status == DISCARD and call == "fmi3DoStep":
            self.state = "step_failed"
        elif status <= WARNING:
            if call == "fmi3ExitInitializationMode":
                self.state = "event" if self.event_mode else "running"
            else:
                self.state = _NEXT.get(call, self.state)

    @property
    def initialized(self) -> bool:
        return self.state in ("running", "event", "step_failed")

    @property
    def reusable(self) -> bool:
        return self.state not in ("fatal", "freed")
