"""The bench's child processes (emulator, fault relay): started, awaited until ready, and
stopped whatever happens.

Stray processes are ruled out three ways: ``Children`` stops every child on the way out of
its ``with`` block (an error, Ctrl-C); each child gets SIGTERM from the kernel if the bench
itself dies (``PR_SET_PDEATHSIG``, Linux); and a watcher thread stops them as soon as SIGINT
or SIGTERM reaches the bench, even while its main thread is inside the C stepping loop (where
Python runs no signal handler until the loop returns: stopping the emulator makes the HIL FMU
fail within its link watchdog, so the loop returns).
"""

from __future__ import annotations

import ctypes
import signal
import socket
import subprocess
import threading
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
        self.proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=self._stderr,
                                     text=True, preexec_fn=_die_with_parent)
        self.banner: list[str] = []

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

    def stop(self, timeout: float = 10.0) -> int | None:
        """SIGTERM (the child writes its summary and exits), SIGKILL if it does not."""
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
    """The running children; stopped in reverse order of start on exit, and at once on SIGINT
    or SIGTERM (from a watcher thread)."""

    def __init__(self):
        self.started: list[Child] = []
        self.interrupted = threading.Event()
        self._lock = threading.Lock()
        self._wake_r = self._wake_w = None
        self._old_fd = None
        self._thread = None
        self._closing = False
        self._old_handlers = {}

    def start(self, name: str, argv: list[str], stderr_path: Path) -> Child:
        child = Child(name, argv, stderr_path)
        with self._lock:
            self.started.append(child)
        return child

    def stop_all(self) -> None:
        with self._lock:
            children = list(reversed(self.started))
        for c in children:
            c.stop()

    def _watch(self) -> None:
        while True:
            try:
                data = self._wake_r.recv(16)
            except OSError:
                return
            if not data or self._closing:
                return
            if any(b in (signal.SIGINT, signal.SIGTERM) for b in data):
                self.interrupted.set()
                self.stop_all()

    def __enter__(self) -> "Children":
        if threading.current_thread() is threading.main_thread():
            self._wake_r, self._wake_w = socket.socketpair()
            self._wake_w.setblocking(False)
            self._old_fd = signal.set_wakeup_fd(self._wake_w.fileno(), warn_on_full_buffer=False)
            # SIGTERM as Ctrl-C: the run unwinds and writes what it has
            self._old_handlers[signal.SIGTERM] = signal.signal(signal.SIGTERM, _raise_interrupt)
            self._thread = threading.Thread(target=self._watch, name="hil-children", daemon=True)
            self._thread.start()
        return self

    def __exit__(self, *exc) -> None:
        self.stop_all()
        if self._wake_w is not None:
            signal.set_wakeup_fd(self._old_fd if self._old_fd is not None else -1)
            for sig, handler in self._old_handlers.items():
                signal.signal(sig, handler)
            self._closing = True
            self._wake_w.send(b"\0")  # wakes the watcher, which then returns
            self._thread.join(timeout=2)
            self._wake_w.close()
            self._wake_r.close()


def _raise_interrupt(_sig, _frame):
    raise KeyboardInterrupt

