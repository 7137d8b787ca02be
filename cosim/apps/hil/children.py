"""The bench's child processes (emulator, fault relay): started, awaited until ready, and
stopped whatever happens.

Stray processes are ruled out two ways: ``Children`` stops every child on the way out of
its ``with`` block (an error, Ctrl-C, SIGTERM: the bench ends its run between two chunks of
the stepping loop, then stops them in order); each child gets SIGTERM from the kernel if the
bench itself dies (``PR_SET_PDEATHSIG``, Linux). A child that died on its own is told by
``Child.died()`` (its exit status while the bench still needed it).
"""

from __future__ import annotations

import ctypes
import signal
import subprocess
import time
from pathlib import Path

from ...errors import CosimError

_PR_SET_PDEATHSIG = 1


def _die_with_parent() -> None:  # runs in the child between fork and exec
    try:
        ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_PDEATHSIG, signal.SIGTERM, 0, 0, 0)
    except (OSError, AttributeError):
        pass


class Child:
    """One child process whose stdout announces ``ready ...`` once it serves."""

    def __init__(self, name: str, argv: list[str], stderr_path: Path):
        self.name = name
        self.stderr_path = Path(stderr_path)
        self._stderr = open(self.stderr_path, "w")
        # its own process group: a Ctrl-C at the terminal reaches the bench alone, which then
        # stops its children in order (the emulator must not drop the link under a running step)
        self.proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=self._stderr,
                                     text=True, preexec_fn=_die_with_parent, process_group=0)
        self.banner: list[str] = []
        self.died_with: int | None = None  # its return code, when it exited before stop()
        self.ready = False  # it announced that it serves

    @property
    def pid(self) -> int:
        return self.proc.pid

    def wait_ready(self, timeout: float = 30.0) -> str:
        """The ``ready`` line; CosimError with the child's own one-line reason if it exits."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            line = self.proc.stdout.readline()
            if not line:
                break
            self.banner.append(line.rstrip("\n"))
            if line.startswith("ready"):
                self.ready = True
                return line.strip()
        self.stop()  # the child's stderr is complete once it has exited
        raise CosimError(f"{self.name}: {self.reason() or 'did not start'}")

    def reason(self) -> str:
        """The last line the child wrote on stderr (its one-line error), without its prefix."""
        lines = [ln for ln in self.stderr_path.read_text().splitlines() if ln.strip()]
        if not lines:
            return ""
        return lines[-1].split(": ", 1)[1] if lines[-1].startswith(("dcp_slave:", "hardware.")) \
            else lines[-1]

    def died(self) -> str | None:
        """How the child ended if it ended on its own, e.g. "signal 9", "status 1"; None
        while it runs (or once stop() stopped it)."""
        if self.died_with is None and not self._stderr.closed:
            self.died_with = self.proc.poll()
        rc = self.died_with
        if rc is None:
            return None
        return f"signal {-rc}" if rc < 0 else f"status {rc}"

    def stop(self, timeout: float = 10.0) -> int | None:
        """SIGTERM (the child writes its summary and exits), SIGKILL if it does not."""
        self.died()  # an exit before this one is the child's own
        if self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(timeout)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        if self.proc.stdout:
            self.proc.stdout.close()
        self._stderr.close()
        return self.proc.returncode


class Children:
    """The running children; stopped in reverse order of start (the relay before the
    emulator, so that the relay's counts are final and the emulator's summary is the last
    word) on the way out of the ``with`` block. Signals are not handled here: the bench defers
    SIGINT and SIGTERM until its stepping loop is between two chunks (cosim/run_files.py), then
    leaves this block in order."""

    def __init__(self):
        self.started: list[Child] = []

    def start(self, name: str, argv: list[str], stderr_path: Path) -> Child:
        child = Child(name, argv, stderr_path)
        self.started.append(child)
        return child

    def get(self, name: str) -> Child | None:
        return next((c for c in self.started if c.name == name), None)

    def stop_all(self) -> None:
        for c in reversed(self.started):
            c.stop()

    def __enter__(self) -> "Children":
        return self

    def __exit__(self, *exc) -> None:
        self.stop_all()
