"""The FMI 2.0 Co-Simulation state machine of one FMU instance, as the importer must follow it.

Every call the master makes on an instance goes through :meth:`Lifecycle.allows` (may it be
called now?) and :meth:`Lifecycle.after` (what state does its status lead to?), so that no
call is made that the standard forbids in the instance's state, e.g. ``fmi2Terminate`` on an
instance that never initialised or that returned ``fmi2Error`` (such FMUs log "Illegal call
sequence").

States (FMI 2.0, section 4.2.4, co-simulation):

* ``instantiated``: after fmi2Instantiate or fmi2Reset;
* ``initializing``: between fmi2EnterInitializationMode and fmi2ExitInitializationMode;
* ``running``: initialised, stepping (the standard's stepComplete);
* ``step_failed``: fmi2DoStep returned fmi2Discard (the standard's stepFailed): only status
  inquiries, fmi2Terminate, fmi2Reset and fmi2FreeInstance are allowed;
* ``terminated``: after fmi2Terminate;
* ``error``: a call returned fmi2Error: only fmi2Reset or fmi2FreeInstance;
* ``fatal``: a call returned fmi2Fatal: the instance is beyond repair; the master frees it and
  calls nothing else (the standard allows no call at all; freeing releases its memory);
* ``freed``: after fmi2FreeInstance.
"""

from __future__ import annotations

OK, WARNING, DISCARD, ERROR, FATAL, PENDING = range(6)

# the states from which each call is allowed
_ALLOWED = {
    "fmi2SetupExperiment": {"instantiated"},
    "fmi2EnterInitializationMode": {"instantiated"},
    "fmi2ExitInitializationMode": {"initializing"},
    "fmi2Set": {"instantiated", "initializing", "running"},
    "fmi2Get": {"initializing", "running", "step_failed", "terminated"},
    "fmi2DoStep": {"running"},
    "fmi2GetStatus": {"running", "step_failed"},
    "fmi2Terminate": {"running", "step_failed"},
    "fmi2Reset": {"instantiated", "initializing", "running", "step_failed", "terminated",
                  "error"},
    "fmi2FreeInstance": {"instantiated", "initializing", "running", "step_failed",
                         "terminated", "error", "fatal"},
}
# the state a call leads to when it succeeds (fmi2OK or fmi2Warning); None: unchanged
_NEXT = {
    "fmi2EnterInitializationMode": "initializing",
    "fmi2ExitInitializationMode": "running",
    "fmi2Terminate": "terminated",
    "fmi2Reset": "instantiated",
    "fmi2FreeInstance": "freed",
}


def call_family(call: str) -> str:
    """'fmi2SetReal' -> 'fmi2Set', 'fmi2GetBooleanStatus' -> 'fmi2GetStatus'."""
    if call.endswith("Status"):
        return "fmi2GetStatus"
    for family in ("fmi2Set", "fmi2Get"):
        if call.startswith(family) and call != "fmi2SetupExperiment" and \
                call != "fmi2SetDebugLogging":
            return family
    return call


class Lifecycle:
    """The state of one instance; starts ``instantiated`` (fmi2Instantiate succeeded)."""

    def __init__(self):
        self.state = "instantiated"

    def allows(self, call: str) -> bool:
        return self.state in _ALLOWED.get(call_family(call), ())

    def after(self, call: str, status: int) -> None:
        """Record that ``call`` returned ``status``."""
        if call == "fmi2FreeInstance":
            self.state = "freed"
        elif status == FATAL:
            self.state = "fatal"
        elif status in (ERROR, PENDING):  # we never ask for asynchronous steps
            self.state = "error"
        elif status == DISCARD and call == "fmi2DoStep":
            self.state = "step_failed"
        elif status <= WARNING:
            self.state = _NEXT.get(call, self.state)

    @property
    def initialized(self) -> bool:
        """Whether fmi2Terminate is due before the instance is freed or reused."""
        return self.state in ("running", "step_failed")

    @property
    def reusable(self) -> bool:
        """Whether fmi2Reset may bring it back for another run."""
        return self.state not in ("fatal", "freed")
