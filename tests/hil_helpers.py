"""Helpers of the HIL tests: the emulator and the fault relay as child processes on free
loopback ports, stopped (SIGTERM: they write their summaries) when the block ends."""

from __future__ import annotations

import contextlib
import dataclasses
import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

from hardware import dcpx


def _read_ready(proc, what: str) -> str:
    lines = []
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline:
        line = proc.stdout.readline()
        if not line:
            break
        lines.append(line)
        if line.startswith("ready"):
            return "".join(lines)
    proc.kill()
    raise AssertionError(f"{what} did not start: {''.join(lines)} {proc.stderr.read()}")


@contextlib.contextmanager
def serving(fmu: Path, tmp: Path, *args: str):
    """The emulator on a free loopback port: (port, description, files)."""
    files = {k: tmp / f"emulator.{k}" for k in ("log", "summary", "dcpx", "timing")}
    proc = subprocess.Popen(
        [sys.executable, "-m", "hardware.serve", str(fmu), "--port", "0",
         "--log", str(files["log"]), "--summary", str(files["summary"]),
         "--dcpx", str(files["dcpx"]), "--timing", str(files["timing"]), *args],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        banner = _read_ready(proc, "the emulator")
        assert "loopback only" in banner
        port = int(re.search(r"ready port=(\d+)", banner).group(1))
        desc = dataclasses.replace(dcpx.read(files["dcpx"]), port=port)
        yield port, desc, files
    finally:
        proc.terminate()
        proc.wait(timeout=20)
    files["summary_json"] = json.loads(files["summary"].read_text())


@dataclasses.dataclass
class Emulator:
    """A running emulator: hardware.serve (proc) and its C child (pid), its port and files."""
    proc: subprocess.Popen
    port: int
    desc: dcpx.SlaveDescription
    files: dict

    @property
    def pid(self) -> int:
        """The C emulator's process (hardware.serve's child)."""
        kids = children_of(self.proc.pid)
        assert len(kids) == 1, kids
        return kids[0]

    def summary(self) -> dict:
        return json.loads(self.files["summary"].read_text())

    def events(self) -> list[tuple[str, dict]]:
        out = []
        for line in self.files["log"].read_text().splitlines():
            _t, event, *rest = line.split()
            out.append((event, dict(kv.split("=", 1) for kv in rest if "=" in kv)))
        return out


@contextlib.contextmanager
def emulator(fmu: Path, tmp: Path, *args: str):
    """Like serving, for tests that end the emulator themselves (signals, kills): an
    Emulator; whatever still runs at the end is killed."""
    files = {k: tmp / f"emulator.{k}" for k in ("log", "summary", "dcpx")}
    proc = subprocess.Popen(
        [sys.executable, "-m", "hardware.serve", str(fmu), "--port", "0",
         "--log", str(files["log"]), "--summary", str(files["summary"]),
         "--dcpx", str(files["dcpx"]), *args],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    kids: list[int] = []
    try:
        banner = _read_ready(proc, "the emulator")
        port = int(re.search(r"ready port=(\d+)", banner).group(1))
        desc = dataclasses.replace(dcpx.read(files["dcpx"]), port=port)
        kids = children_of(proc.pid)
        yield Emulator(proc, port, desc, files)
    finally:
        for pid in kids:
            if alive(pid):
                os.kill(pid, signal.SIGKILL)
        if proc.poll() is None:
            proc.kill()
        proc.wait(timeout=20)


def wait_gone(pid: int, timeout: float = 10.0) -> None:
    deadline = time.monotonic() + timeout
    while alive(pid):
        assert time.monotonic() < deadline, f"process {pid} still running"
        time.sleep(0.01)


@contextlib.contextmanager
def relaying(slave_port: int, tmp: Path, *args: str):
    summary = tmp / "relay.json"
    proc = subprocess.Popen([sys.executable, "-m", "hardware.netem", "--slave",
                             f"127.0.0.1:{slave_port}", "--summary", str(summary), *args],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    result = {}
    try:
        banner = _read_ready(proc, "the relay")
        m = re.search(r"ready listen=(\d+) slave_side=(\d+)", banner)
        result["listen"], result["slave_side"] = int(m.group(1)), int(m.group(2))
        yield result
    finally:
        proc.terminate()
        proc.wait(timeout=20)
    result.update(json.loads(summary.read_text()))


class HilDriver:
    """One instance of an FMU driven by fmpy, variables by name, its log messages (warnings
    and errors) in ``messages``; left instantiated: ``init(params)``, then ``start()``."""

    _unzipped: dict[str, str] = {}

    def __init__(self, path: Path, name: str = "hil"):
        from fmpy import extract, read_model_description
        from fmpy.fmi2 import FMU2Slave

        from cosim.fmu_instance import make_callbacks

        self.md = read_model_description(str(path))
        self.vars = {v.name: v for v in self.md.modelVariables}
        key = str(path)
        if key not in self._unzipped:
            self._unzipped[key] = extract(key)
        self.messages: list[str] = []
        self._cb = make_callbacks(name, self.messages)
        self.fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=self._unzipped[key],
                             modelIdentifier=self.md.coSimulation.modelIdentifier,
                             instanceName=name)
        self.fmu.instantiate(callbacks=self._cb)
        self.t = 0.0
        self.k = 0

    def set(self, values: dict) -> None:
        for name, value in values.items():
            v = self.vars[name]
            if v.type == "Real":
                self.fmu.setReal([v.valueReference], [float(value)])
            elif v.type in ("Integer", "Enumeration"):
                self.fmu.setInteger([v.valueReference], [int(value)])
            elif v.type == "Boolean":
                self.fmu.setBoolean([v.valueReference], [bool(value)])
            else:
                self.fmu.setString([v.valueReference], [str(value)])

    def get(self, names: list[str]) -> dict:
        out = {}
        for n in names:
            v = self.vars[n]
            get = {"Real": self.fmu.getReal, "Boolean": self.fmu.getBoolean}.get(
                v.type, self.fmu.getInteger)
            x = get([v.valueReference])[0]
            out[n] = int(x) if v.type == "Boolean" else x
        return out

    def init(self, params: dict | None = None) -> "HilDriver":
        self.fmu.setupExperiment(startTime=0.0)
        self.set(params or {})
        self.fmu.enterInitializationMode()
        return self

    def start(self) -> "HilDriver":
        self.fmu.exitInitializationMode()
        return self

    def step(self, h: float) -> None:
        # t_k = k h, as the project's master keeps the time
        self.fmu.doStep(currentCommunicationPoint=self.k * h, communicationStepSize=h)
        self.k += 1

    def close(self) -> None:
        for call in (self.fmu.terminate, self.fmu.freeInstance):
            try:
                call()
            except Exception:
                pass


def run_in_process(fmu: Path, parameters: dict, inputs, steps: int, h: float, input_names,
                   output_names) -> list[dict]:
    """An FMU stepped by fmpy in this process as the emulator steps it: outputs after
    initialization, then after each step."""
    d = HilDriver(fmu, "ref").init(parameters)
    d.set({n: inputs(0)[n] for n in input_names})
    d.start()
    rows = [d.get(output_names)]
    for k in range(1, steps + 1):
        d.set({n: inputs(k)[n] for n in input_names})
        d.step(h)
        rows.append(d.get(output_names))
    d.close()
    return rows


def children_of(pid: int) -> list[int]:
    """The processes whose parent is pid (from /proc)."""
    out = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == pid:
            out.append(int(stat.parent.name))
    return out


def alive(pid: int) -> bool:
    """Running (not gone, not a zombie)."""
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"
