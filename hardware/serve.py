"""Serve any FMI 2.0 Co-Simulation FMU as a DCP 1.0 slave over UDP/IPv4 (the emulator).

    python3 -m hardware.serve FMU [--port P] [--bind ADDR] [--master HOST[:PORT]]
        [--mode SRT|NRT|both] [--watchdog-ms 49] [--hold NAME=VALUE ...] [--step S]
        [--dcpx FILE] [--log FILE] [--timing FILE] [--summary FILE] [--workdir DIR]
        [--rt-priority N] [--cpu N] [--no-mlock] [--data-port P] [--data-window N]
        [--key-file FILE] [--limit NAME=MIN:MAX ...] [--limit-mode clamp|refuse]
        [--rate-limit NAME=UNITS_PER_S ...] [--heartbeat-ms N]

Python does the checking and the preparation (extract the FMU with fmpy, write its .dcpx and
the emulator's configuration); hardware/emulator/emulator.c does the serving. The emulator
listens on 127.0.0.1 unless --bind names another address (then --master is required), accepts
datagrams only from the master host, writes an event log (states, watchdog, safe hold), a tick
timing CSV in SRT and a JSON summary of its counters on exit (SIGTERM/SIGINT/SIGHUP, after
the safe hold). Inputs are kept within their min/max (the FMU's, or --limit) and --rate-limit.
"""

from __future__ import annotations

import argparse
import ipaddress
import os
import shutil
import signal
import subprocess
import sys
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import hardware.build as build
import hardware.dcpx as dcpx
from .protocol import DATA_TYPES


class ServeError(ValueError):
    """A bad option or FMU; one line."""


@dataclass
class ServeOptions:
    fmu: Path
    port: int = 8080
    bind: str = "127.0.0.1"
    master: str | None = None          # HOST or HOST:PORT; default: the loopback host
    modes: tuple[str, ...] = ("SRT", "NRT")
    watchdog_ms: int = 49  # + one 1 ms tick: the safe hold within 50 ms of the last input
    hold: dict[str, float] = field(default_factory=dict)
    step: float | None = None
    spin_us: int = 80
    rt_priority: int = 0               # SCHED_FIFO priority when permitted; 0: the normal scheduler
    cpu: int | None = None             # pin to this CPU
    mlock: bool = True                 # mlockall and a pre-faulted stack
    dcpx: Path | None = None
    log: Path | None = None
    timing: Path | None = None
    summary: Path | None = None
    data_port: int = 0                 # a separate port for input data (0: the control port)
    data_window: int = 0               # 0: derived from the watchdog (dcp_slave.h)
    heartbeat_ms: int = 0              # INF_state heartbeat monitored in Run (0: off)
    key_file: Path | None = None       # the authenticated mode's shared key
    limits: dict[str, tuple[float, float]] = field(default_factory=dict)  # beside the FMU's
    limit_mode: str = "clamp"
    rate_limits: dict[str, float] = field(default_factory=dict)           # units/s


def _ipv4(text: str, what: str) -> str:
    try:
        return str(ipaddress.IPv4Address(text))
    except ValueError:
        raise ServeError(f"{what} {text!r} is not an IPv4 address (a.b.c.d)") from None


def _master(opts: ServeOptions) -> tuple[str, int]:
    loopback = ipaddress.IPv4Address(opts.bind).is_loopback
    if opts.master is None:
        if not loopback:
            raise ServeError(f"--bind {opts.bind} listens on a network: name the master that may "
                             "register with --master HOST[:PORT]")
        return "127.0.0.1", 0
    host, _, port = opts.master.partition(":")
    host = _ipv4(host, "--master")
    if port and not (port.isdigit() and 0 < int(port) < 65536):
        raise ServeError(f"--master port {port!r} must be 1..65535")
    return host, int(port or 0)


def prepare(opts: ServeOptions, workdir: Path) -> tuple[Path, dcpx.SlaveDescription]:
    """Extract the FMU into workdir, write the .dcpx and the emulator's configuration."""
    from fmpy import extract, read_model_description

    fmu = Path(opts.fmu)
    if not fmu.is_file():
        raise ServeError(f"{fmu}: no such FMU")
    _ipv4(opts.bind, "--bind")
    master = _master(opts)
    if not 0 <= opts.port < 65536:
        raise ServeError(f"--port {opts.port} must be 0..65535")
    if opts.watchdog_ms < 0:
        raise ServeError("--watchdog-ms must be >= 0 (0 switches the watchdog off)")
    if not 0 <= opts.rt_priority <= 99:
        raise ServeError(f"--rt-priority {opts.rt_priority} must be 0..99 (0: no SCHED_FIFO)")
    if opts.cpu is not None and not 0 <= opts.cpu < (os.cpu_count() or 1):
        raise ServeError(f"--cpu {opts.cpu}: this machine has CPUs 0..{(os.cpu_count() or 1) - 1}")
    try:
        md = read_model_description(str(fmu), validate=False)
    except Exception as e:  # fmpy raises many kinds for a broken zip or XML
        raise ServeError(f"{fmu}: cannot read modelDescription.xml ({e})") from None
    if md.coSimulation is None or md.fmiVersion != "2.0":
        raise ServeError(f"{fmu}: not an FMI 2.0 Co-Simulation FMU")
    desc = dcpx.from_fmu(fmu, host=opts.bind, port=opts.port, step=opts.step,
                         op_modes=opts.modes)
    desc.data_port = opts.data_port or None
    if opts.heartbeat_ms:
        desc.heartbeat = (opts.heartbeat_ms, 1000)
    by_name = {v.name: v for v in desc.variables}
    _check_link_options(opts)
    _apply_limits(opts, desc)
    fmi_vars = {sv.name: sv for sv in md.modelVariables}
    for name in opts.hold:
        v = by_name.get(name)
        if v is None or v.causality != "input":
            inputs = ", ".join(x.name for x in desc.by_causality("input")) or "none"
            raise ServeError(f"--hold {name}: the FMU has no input {name!r} (inputs: {inputs})")
    unpacked = Path(extract(str(fmu), unzipdir=str(workdir / "fmu")))
    ident = md.coSimulation.modelIdentifier
    library = unpacked / "binaries" / "linux64" / f"{ident}.so"
    if not library.is_file():
        raise ServeError(f"{fmu}: no binaries/linux64/{ident}.so for this platform")
    if opts.dcpx:
        dcpx.write(desc, opts.dcpx)
    lines = [f"library {library}", f"instance {ident}", f"guid {md.guid}",
             f"resources {(unpacked / 'resources').as_uri()}",
             f"uuid {desc.uuid.replace('-', '')}",
             f"resolution {desc.resolution[0]} {desc.resolution[1]}",
             f"bind {opts.bind}", f"port {opts.port}", f"master {master[0]} {master[1]}",
             f"modes {','.join(opts.modes)}", f"watchdog_ms {opts.watchdog_ms}",
             f"spin_us {opts.spin_us}", f"rt_priority {opts.rt_priority}",
             f"cpu {-1 if opts.cpu is None else opts.cpu}", f"mlock {int(opts.mlock)}"]
    for key in ("log", "timing", "summary"):
        path = getattr(opts, key)
        if path:
            Path(path).parent.mkdir(parents=True, exist_ok=True)
            lines.append(f"{key} {Path(path).resolve()}")
    fmi_codes = {"Real": "R", "Integer": "I", "Enumeration": "I", "Boolean": "B"}
    for v in desc.variables:
        sv = fmi_vars[v.name]
        code = {"input": "i", "output": "o", "parameter": "p"}[v.causality]
        start = float(v.start) if v.start is not None else 0.0
        lines.append(f"var {v.value_reference} {code} {DATA_TYPES[v.data_type]} "
                     f"{fmi_codes[sv.type]} {sv.valueReference} {start!r} {v.name}")
    for name, value in opts.hold.items():
        lines.append(f"hold {by_name[name].value_reference} {float(value)!r}")
    lines += _limit_lines(opts, desc)
    config = workdir / "emulator.conf"
    config.write_text("\n".join(lines) + "\n")
    return config, desc


def _check_link_options(opts: ServeOptions) -> None:
    if not 0 <= opts.data_port < 65536:
        raise ServeError(f"--data-port {opts.data_port} must be 0..65535 (0: the control port)")
    if opts.data_window < 0 or opts.data_window > 32767:
        raise ServeError(f"--data-window {opts.data_window} must be 0..32767 (0: from the watchdog)")
    if opts.heartbeat_ms < 0:
        raise ServeError(f"--heartbeat-ms {opts.heartbeat_ms} must be >= 0 (0: not monitored)")
    if opts.limit_mode not in ("clamp", "refuse"):
        raise ServeError(f"--limit-mode {opts.limit_mode!r} must be clamp or refuse")
    if opts.key_file is not None:
        check_key_file(opts.key_file, "--key-file")


def check_key_file(path: Path, what: str) -> None:
    """A key file of the authenticated mode: 1..64 bytes (a trailing newline is not counted)."""
    try:
        key = Path(path).read_bytes().rstrip(b"\r\n")
    except OSError as e:
        raise ServeError(f"{what} {path}: cannot read it ({e.strerror})") from None
    if not 1 <= len(key) <= 64:
        raise ServeError(f"{what} {path}: expected a key of 1..64 bytes, found {len(key)}")


def _input(desc: dcpx.SlaveDescription, name: str, what: str) -> dcpx.Variable:
    for v in desc.by_causality("input"):
        if v.name == name:
            return v
    inputs = ", ".join(x.name for x in desc.by_causality("input")) or "none"
    raise ServeError(f"{what} {name}: the FMU has no input {name!r} (inputs: {inputs})")


def _apply_limits(opts: ServeOptions, desc: dcpx.SlaveDescription) -> None:
    """--limit replaces the FMU's min/max of an input (the .dcpx then says so too)."""
    for name, (lo, hi) in opts.limits.items():
        v = _input(desc, name, "--limit")
        v.min, v.max = (lo, hi) if v.data_type.startswith("float") else (int(lo), int(hi))
    for name in opts.rate_limits:
        _input(desc, name, "--rate-limit")


def _limit_lines(opts: ServeOptions, desc: dcpx.SlaveDescription) -> list[str]:
    lines = [f"limit_mode {opts.limit_mode}", f"data_window {opts.data_window}",
             f"heartbeat_ms {opts.heartbeat_ms}"]
    if opts.key_file is not None:
        lines.append(f"key_file {Path(opts.key_file).resolve()}")
    for v in desc.by_causality("input"):
        if v.min is not None or v.max is not None:
            lo = float(v.min) if v.min is not None else float("-inf")
            hi = float(v.max) if v.max is not None else float("inf")
            lines.append(f"limit {v.value_reference} {lo!r} {hi!r}")
    for name, rate in opts.rate_limits.items():
        lines.append(f"rate {_input(desc, name, '--rate-limit').value_reference} {float(rate)!r}")
    return lines


def _parse_limits(items: list[str]) -> dict[str, tuple[float, float]]:
    out = {}
    for item in items:
        name, sep, bounds = item.partition("=")
        lo, colon, hi = bounds.partition(":")
        try:
            pair = (float(lo), float(hi))
        except ValueError:
            pair = None
        if not sep or not name or not colon or pair is None or not pair[0] <= pair[1]:
            raise ServeError(f"--limit {item!r}: expected NAME=MIN:MAX with numbers, MIN <= MAX")
        out[name] = pair
    return out


def _parse_rates(items: list[str]) -> dict[str, float]:
    out = {}
    for item in items:
        name, sep, value = item.partition("=")
        try:
            rate = float(value)
        except ValueError:
            rate = 0.0
        if not sep or not name or not rate > 0:
            raise ServeError(f"--rate-limit {item!r}: expected NAME=RATE, a positive number of "
                             "the input's units per second")
        out[name] = rate
    return out


def _parse_hold(items: list[str]) -> dict[str, float]:
    out = {}
    for item in items:
        name, sep, value = item.partition("=")
        try:
            out[name] = float(value)
        except ValueError:
            raise ServeError(f"--hold {item!r}: expected NAME=VALUE with a number") from None
        if not sep or not name:
            raise ServeError(f"--hold {item!r}: expected NAME=VALUE")
    return out


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python3 -m hardware.serve",
                                description="Serve an FMI 2.0 CS FMU as a DCP 1.0 slave (UDP/IPv4)")
    p.add_argument("fmu", type=Path)
    p.add_argument("--port", type=int, default=8080, help="control port (0: any free one)")
    p.add_argument("--bind", default="127.0.0.1", help="listen address (default loopback)")
    p.add_argument("--master", help="HOST[:PORT] allowed to register (default 127.0.0.1)")
    p.add_argument("--mode", choices=["SRT", "NRT", "both"], default="both")
    p.add_argument("--watchdog-ms", type=int, default=49,
                   help="RUNNING without input data this long -> safe hold (0: off)")
    p.add_argument("--hold", action="append", default=[], metavar="NAME=VALUE",
                   help="input value applied in safe hold (repeatable), e.g. brake=1")
    p.add_argument("--step", type=float, help="communication step, s (default: the FMU's)")
    p.add_argument("--spin-us", type=int, default=80, help="SRT: busy-wait before each tick, us")
    p.add_argument("--rt-priority", type=int, default=0,
                   help="SCHED_FIFO priority 1..99 when permitted (default 0: normal scheduling)")
    p.add_argument("--cpu", type=int, help="pin the emulator to this CPU")
    p.add_argument("--no-mlock", action="store_true", help="do not lock the emulator's memory")
    p.add_argument("--dcpx", type=Path, help="write the slave description here")
    p.add_argument("--log", type=Path, help="event log (states, watchdog, safe hold)")
    p.add_argument("--timing", type=Path, help="SRT tick timing CSV")
    p.add_argument("--summary", type=Path, help="JSON counters written on exit")
    p.add_argument("--workdir", type=Path, help="where the FMU is extracted (default: a temp dir)")
    p.add_argument("--data-port", type=int, default=0,
                   help="declare a separate port for input data in the .dcpx (default: control)")
    p.add_argument("--data-window", type=int, default=0,
                   help="input data taken at most N sequence ids ahead (0: watchdog / step)")
    p.add_argument("--heartbeat-ms", type=int, default=0,
                   help="monitor the master's INF_state heartbeat in Run (.dcpx Heartbeat; "
                        "0: off)")
    p.add_argument("--key-file", type=Path,
                   help="authenticated mode (an extension of DCP 1.0): the shared key")
    p.add_argument("--limit", action="append", default=[], metavar="NAME=MIN:MAX",
                   help="command limits of an input, in its unit (default: the FMU's min/max)")
    p.add_argument("--limit-mode", choices=["clamp", "refuse"], default="clamp",
                   help="an input outside its limits: clamped (default) or refused")
    p.add_argument("--rate-limit", action="append", default=[], metavar="NAME=UNITS_PER_S",
                   help="the fastest change of an input, e.g. tau[1]=2000")
    return p


def options_from(args: argparse.Namespace) -> ServeOptions:
    modes = ("SRT", "NRT") if args.mode == "both" else (args.mode,)
    return ServeOptions(fmu=args.fmu, port=args.port, bind=args.bind, master=args.master,
                        modes=modes, watchdog_ms=args.watchdog_ms, hold=_parse_hold(args.hold),
                        step=args.step, spin_us=args.spin_us, rt_priority=args.rt_priority,
                        cpu=args.cpu, mlock=not args.no_mlock, dcpx=args.dcpx, log=args.log,
                        timing=args.timing, summary=args.summary, data_port=args.data_port,
                        data_window=args.data_window, key_file=args.key_file,
                        heartbeat_ms=args.heartbeat_ms,
                        limits=_parse_limits(args.limit), limit_mode=args.limit_mode,
                        rate_limits=_parse_rates(args.rate_limit))


def run(opts: ServeOptions, workdir: Path | None = None) -> int:
    """Prepare and run the emulator in the foreground until it is signalled; its exit code."""
    own_dir = workdir is None
    workdir = Path(tempfile.mkdtemp(prefix="dcp-serve-")) if own_dir else Path(workdir)
    try:
        config, _ = prepare(opts, workdir)
        exe = build.emulator()
        child = subprocess.Popen([str(exe), str(config)])

        def forward(sig, _frame):
            child.send_signal(sig)

        old = {s: signal.signal(s, forward) for s in (signal.SIGTERM, signal.SIGINT)}
        try:
            return child.wait()
        finally:
            for s, h in old.items():
                signal.signal(s, h)
    finally:
        if own_dir:
            shutil.rmtree(workdir, ignore_errors=True)


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    try:
        return run(options_from(args), args.workdir)
    except (ServeError, dcpx.DcpxError, build.BuildError) as e:
        print(f"hardware.serve: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
