"""What an FMU instance does the same way in FMI 2.0 and FMI 3.0: every call outside the
stepping loops checked against the version's state machine, the end of a run (terminate,
reset for another run, free and unload), the FMU's last message and the error of a failed call.

The version's class (cosim/fmu_instance.py: FmuInstance, cosim/fmi3_instance.py:
Fmi3Instance) sets ``PREFIX`` ("fmi2" / "fmi3"), ``VERSION``, ``STATUS`` (status names) and
fills ``self._fn`` (the calls with their argument types), ``self.slave`` (fmpy's slave),
``self.lifecycle``, ``self.messages``, ``self.used`` and ``self._tmp``.
"""

from __future__ import annotations

import shutil
from abc import ABC, abstractmethod

import fmpy

from .errors import FmuLoadError, SimulationError


class InstanceBase(ABC):
    PREFIX = ""
    VERSION = ""
    STATUS: dict[int, str] = {}

    @abstractmethod
    def _handle(self):
        """The FMU's instance pointer, as its functions take it."""

    def _load_slave(self, slave_class, platform: str):
        """Unpack the FMU into this instance's folder and load its binary with fmpy's
        ``slave_class`` (FMU2Slave / FMU3Slave) into ``self.slave``; on failure the instance is
        closed and the error is one line that says which step failed."""
        info = self.info
        try:
            unzipdir = fmpy.extract(str(info.path), unzipdir=self._tmp)
        except Exception as e:
            self.close()
            raise FmuLoadError(f"{info.path}: cannot extract the FMU: {e}") from None
        try:
            self.slave = slave_class(guid=info.md.guid, unzipDirectory=unzipdir,
                                     modelIdentifier=info.model_identifier,
                                     instanceName=self.name)
        except Exception as e:
            self.close()
            raise FmuLoadError(f"{info.path}: cannot load its binary for this platform "
                               f"({platform}): {str(e).splitlines()[0]}") from None

    def call(self, name: str, *args) -> int:
        """``name`` (an FMI function of this version) on this instance; its status. Raises
        SimulationError if the state machine does not allow the call now."""
        if not self.lifecycle.allows(name):
            raise SimulationError(f"component {self.name!r}: {name} is not allowed in state "
                                  f"{self.lifecycle.state} (FMI {self.VERSION} state machine)")
        if name == f"{self.PREFIX}FreeInstance":
            self._fn[name](self._handle())
            status = 0
        else:
            status = self._fn[name](self._handle(), *args)
        self.lifecycle.after(name, status)
        return status

    def checked(self, name: str, t: float, *args) -> int:
        """:meth:`call`, raising the SimulationError of ``call_failed`` above Warning."""
        status = self.call(name, *args)
        if status > 1:
            raise self.call_failed(name, status, t)
        return status

    def terminate(self) -> None:
        """Terminate if the instance is initialised (never after Error or before
        initialisation); a failure only changes its state."""
        if self.lifecycle.initialized:
            self.call(f"{self.PREFIX}Terminate")

    def reset(self) -> bool:
        """Back to the state right after instantiation (Reset), for another run; False when
        that is not possible (Fatal, or Reset failed)."""
        if getattr(self, "slave", None) is None or not self.lifecycle.reusable:
            return False
        self.terminate()
        if not self.lifecycle.reusable:
            return False
        if not self.used:
            return True
        ok = self.call(f"{self.PREFIX}Reset") <= 1
        self.messages.clear()
        self.used = not ok
        if ok:
            self._after_reset()
        return ok

    def _after_reset(self) -> None:
        """What the version keeps beside the FMU that a reset must also set back."""

    def last_message(self) -> str:
        return self.messages[-1] if self.messages else ""

    def _failed_call_name(self, call: str) -> str:
        return call

    def call_failed(self, call: str, status: int, t: float) -> SimulationError:
        """The error to raise when ``call`` returned ``status`` at time t (s)."""
        msg = self.last_message()
        return SimulationError(
            f"component {self.name!r}: {self._failed_call_name(call)} returned "
            f"{self.STATUS.get(status, status)} at t = {t:.6g} s" + (f": {msg}" if msg else ""),
            time=t)

    def close(self) -> None:
        """Terminate (when initialised) and free the instance, then unload its library."""
        slave = getattr(self, "slave", None)
        if slave is not None:
            try:
                self.terminate()
            except Exception:
                pass
            if self.lifecycle.state != "freed":
                try:
                    self.call(f"{self.PREFIX}FreeInstance")
                except Exception:
                    pass
            try:
                slave.freeLibrary()
            except Exception:
                pass
            self.slave = None
        shutil.rmtree(self._tmp, ignore_errors=True)
