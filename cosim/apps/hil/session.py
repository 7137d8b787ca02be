"""``cosim hil run``: a scenario with a HIL FMU run end to end against the emulator (started
here) or a real DCP slave (``--endpoint``), through the fault relay when faults are asked for,
with a timing report next to the usual results.

Per run (each variant, or the scenario as written): the emulator serves the FMU the HIL FMU was
built for (hil_plant: plant.fmu) on a free loopback port, after checking that its ``.dcpx`` is
the one inside the HIL FMU; the relay, when there are faults, sits between them; the HIL
component gets their addresses as ``--set`` values; the scenario runs through the master
(``cosim.run_files``); the children are stopped (relay first, so that its counts are final) and
``hil.json`` and ``hil.png`` are written. Whatever fails or interrupts, the children are
stopped (``children.py``) and what was recorded is kept.

Nothing is lost on a crash either: cosim/run_files.py streams the recording
(``recording.stream.f64``, run.json ``"complete": false``), and ``hil.json`` is written before the run starts and
rewritten about every :data:`PROGRESS_INTERVAL_S` with the HIL component's link counters as its
outputs give them (``"complete": false``, ``progress``); the end rewrites it whole. SIGINT and
SIGTERM are deferred over the whole run (``cosim.run_files.StopSignals``): the stepping loop ends
between two chunks, the HIL FMU is terminated (it stops and deregisters the slave), then the
relay and the emulator get SIGTERM in that order and their summaries are read.
"""

from __future__ import annotations

import ipaddress
import json
import os
import re
import shutil
import socket
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

from hardware import build as hw_build
from hardware import dcpx, serve
from hardware.netem import Faults, NetemError

from ...errors import CosimError
from ...run_files import RunOutcome, StopSignals, default_out_dir, interrupt_signal, run_one
from ...scenario import load_scenario, resolve
from .children import Children
from .plot import plot_timing
from .timing import BenchFiles, HostLoad, read_json, timing_report, write_report
from .target import MODES, HilComponent, hil_component, mismatch, served_fmu

#: SCHED_FIFO priorities of the emulator and of this process in SRT runs, when permitted:
#: on the shared 2-core machine they take the tick jitter p99 from ~2 ms to ~10-80 us and the
#: round trip p99 from ~3 ms to ~0.1 ms under load (bench/bench_hil.py, hardware/README.md)
DEFAULT_RT_PRIORITY = 50
DEFAULT_MASTER_RT_PRIORITY = 40
#: wall time between two rewrites of hil.json while the run goes
PROGRESS_INTERVAL_S = 0.5
#: the HIL FMU's outputs that count what happened to the link (hardware/hil/interface.py)
LINK_OUTPUTS = ("link_lost", "link_late", "link_duplicate", "link_out_of_order", "link_missed")


@dataclass
class BenchOptions:
    scenario: Path
    variant: str | None = None
    sets: list[str] = field(default_factory=list)
    out: Path | None = None
    faults_up: str | None = None      # netem fault specs (hardware/netem.py), per direction
    faults_down: str | None = None
    seed: int = 0
    endpoint: str | None = None       # HOST:PORT of a real slave: no emulator
    serve: str | None = None          # FMU the emulator serves (default: the HIL FMU's slave)
    port: int = 0                     # the emulator's port (0: a free one)
    mode: str | None = None           # SRT or NRT (default: the scenario's dcp_mode)
    hold: list[str] = field(default_factory=list)  # emulator safe-hold inputs NAME=VALUE
    rt_priority: int = DEFAULT_RT_PRIORITY  # the emulator's; 0: normal scheduling
    master_rt_priority: int = DEFAULT_MASTER_RT_PRIORITY  # this process's in SRT; 0: none
    spin_us: int = 80
    mlock: bool = True                # the emulator locks its memory
    cpu: int | None = None            # the emulator's CPU
    progress: bool = False
    key_file: Path | None = None      # the authenticated mode's key, given to both sides


@dataclass
class BenchOutcome:
    variant: str | None
    out_dir: Path
    run: RunOutcome | None
    report: dict

    @property
    def error(self) -> str | None:
        return self.report.get("error")


def _hostport(text: str, what: str) -> tuple[str, int]:
    host, sep, port = text.rpartition(":")
    try:
        host = str(ipaddress.IPv4Address(host))
    except ValueError:
        sep = ""
    if not sep or not (port.isdigit() and 0 < int(port) < 65536):
        raise CosimError(f"{what} {text!r}: expected an IPv4 address and a port, a.b.c.d:PORT")
    return host, int(port)


def _local_address_towards(host: str) -> str:
    """This machine's address on the route to host (a relay must be reachable from there)."""
    if host.startswith("127."):
        return "127.0.0.1"
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        try:
            s.connect((host, 9))
        except OSError as e:
            raise CosimError(f"--endpoint {host}: no route from this machine ({e.strerror})") \
                from None
        return s.getsockname()[0]


def check_options(opts: BenchOptions) -> None:
    """Bad options as one line each, before anything starts."""
    for spec, what in ((opts.faults_up, "up"), (opts.faults_down, "down")):
        try:
            Faults.parse(spec)
        except NetemError as e:
            raise CosimError(f"faults ({what}): {e}") from None
    if opts.endpoint:
        _hostport(opts.endpoint, "--endpoint")
    if opts.mode and opts.mode not in MODES:
        raise CosimError(f"--mode {opts.mode!r}: expected SRT or NRT")
    if not 0 <= opts.port < 65536:
        raise CosimError(f"--port {opts.port}: expected 0..65535 (0: a free port)")
    for item in opts.hold:
        name, sep, value = item.partition("=")
        try:
            float(value)
        except ValueError:
            sep = ""
        if not sep or not name:
            raise CosimError(f"--hold {item!r}: expected NAME=VALUE with a number, e.g. brake=1")


def _mode(hil: HilComponent, opts: BenchOptions) -> str:
    if opts.mode:
        return opts.mode
    value = hil.value("dcp_mode", MODES["SRT"])
    return next((m for m, v in MODES.items() if v == value or m == value), "SRT")


def _holds(opts: BenchOptions, served: dcpx.SlaveDescription) -> dict[str, float]:
    """--hold values, else brake=1 when the served FMU has an input named brake."""
    if opts.hold:
        return {n: float(v) for n, _, v in (h.partition("=") for h in opts.hold)}
    inputs = {v.name for v in served.by_causality("input")}
    return {"brake": 1.0} if "brake" in inputs else {}


class _MasterPriority:
    """SCHED_FIFO for this process while an SRT run steps (its thread then wakes on the slave's
    datagrams ahead of the machine's ordinary processes); restored afterwards."""

    def __init__(self, priority: int):
        self.priority = priority
        self.previous = None
        self.applied = None

    def __enter__(self):
        if self.priority > 0 and hasattr(os, "sched_setscheduler"):
            try:
                self.previous = (os.sched_getscheduler(0), os.sched_getparam(0))
                os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(self.priority))
                self.applied = f"FIFO:{self.priority}"
            except OSError as e:
                self.applied = f"refused ({e.strerror})"
        return self

    def __exit__(self, *exc):
        if self.previous is not None:
            try:
                os.sched_setscheduler(0, self.previous[0], self.previous[1])
            except OSError:
                pass


def _start_emulator(kids: Children, hil: HilComponent, opts: BenchOptions, files: BenchFiles,
                    workdir: Path) -> int:
    """The emulator serving the HIL FMU's slave; its port. CosimError if it does not match."""
    fmu = served_fmu(hil.slave, opts.serve)
    watchdog_ms = int(round(float(hil.value("dcp_watchdog", 0.049)) * 1000))
    so = serve.ServeOptions(fmu=fmu, port=opts.port, modes=("SRT", "NRT"),
                            watchdog_ms=watchdog_ms, spin_us=opts.spin_us,
                            rt_priority=opts.rt_priority, mlock=opts.mlock, cpu=opts.cpu,
                            log=files.emulator_log,
                            timing=files.emulator_timing, summary=files.emulator,
                            dcpx=files.out_dir / "slave.dcpx", key_file=opts.key_file)
    try:
        workdir.mkdir(parents=True, exist_ok=True)
        config, desc = serve.prepare(so, workdir)   # checks the FMU and the options
        so.hold = _holds(opts, desc)
        if so.hold:
            config, desc = serve.prepare(so, workdir)
        exe = hw_build.emulator()
    except (serve.ServeError, dcpx.DcpxError, hw_build.BuildError) as e:
        raise CosimError(f"emulator: {e}") from None
    why = mismatch(hil.slave, desc)
    if why:
        raise CosimError(f"{hil.fmu_path} was built for another slave than the emulator serves "
                         f"({fmu}): {why}; rebuild it (cosim build {hil.fmu_path.stem} or cosim "
                         "build hil --dcpx FILE)")
    emu = kids.start("emulator", [str(exe), str(config)], files.out_dir / "emulator.stderr")
    line = emu.wait_ready()
    return int(re.search(r"port=(\d+)", line).group(1))


def _start_relay(kids: Children, slave: tuple[str, int], opts: BenchOptions,
                 files: BenchFiles) -> tuple[str, int, int]:
    """The fault relay in front of the slave: (its host, listen port, slave-side port)."""
    host = _local_address_towards(slave[0])
    # the master is this process's socket (the HIL FMU binds an ephemeral port, known only
    # once it sends): the relay accepts nothing else
    argv = [sys.executable, "-m", "hardware.netem", "--slave", f"{slave[0]}:{slave[1]}",
            "--bind", host, "--master", host, "--master-pid", str(os.getpid()),
            "--seed", str(opts.seed), "--summary", str(files.relay)]
    for flag, spec in (("--up", opts.faults_up), ("--down", opts.faults_down)):
        if spec:
            argv += [flag, spec]
    relay = kids.start("relay", argv, files.out_dir / "relay.stderr")
    m = re.search(r"listen=(\d+) slave_side=(\d+)", relay.wait_ready())
    return host, int(m.group(1)), int(m.group(2))


def _quoted(value) -> str:
    return json.dumps(str(value))  # a YAML string, whatever the path holds


class _Progress:
    """hil.json while the run goes: the context and the HIL component's link counters (its
    outputs, read from the co-simulation's signals), rewritten every PROGRESS_INTERVAL_S."""

    def __init__(self, files: BenchFiles, context: dict, component: str):
        self.files, self.context, self.component = files, context, component
        self.next_write = 0.0

    def write(self, progress: dict | None) -> None:
        write_report(self.files, {**self.context, "complete": False, "progress": progress})

    def __call__(self, read, t: float) -> None:
        now = time.monotonic()
        if now < self.next_write:
            return
        self.next_write = now + PROGRESS_INTERVAL_S
        counters = {n: read(f"{self.component}.{n}") for n in LINK_OUTPUTS}
        self.write({"sim_time_s": t, "link": {k: None if v is None else int(v)
                                              for k, v in counters.items()}})


def _relay_cuts(relay: dict | None) -> list[str]:
    """The directions the relay cut, e.g. ["up at 5 s"] (from its summary)."""
    out = []
    for way in ("up", "down"):
        d = (relay or {}).get(way) or {}
        if d.get("cut_at_ns") is not None and d.get("first_data_ns") is not None:
            out.append(f"{way} at {(d['cut_at_ns'] - d['first_data_ns']) * 1e-9:.3g} s")
    return out


def _diagnosis(run_error: str | None, kids: Children, relay: dict | None) -> str | None:
    """The run's error line as the bench knows it, once the children are stopped: a dead
    emulator, a link the relay cut, else the run's own line."""
    if run_error is None:
        return None
    emu = kids.get("emulator")
    how = emu.died() if emu is not None and emu.ready else None  # else its own line says why
    if how:
        ended = "died" if how.startswith("signal") else "exited"
        return f"the emulator (pid {emu.pid}) {ended}: {how} (the run stopped on it: {run_error})"
    cuts = _relay_cuts(relay)
    if cuts and "DCP slave" in run_error:
        return f"the fault relay cut the link ({', '.join(cuts)} of its data): {run_error}"
    return run_error


def _start_children(kids: Children, hil: HilComponent, opts: BenchOptions, files: BenchFiles,
                    workdir: Path) -> list[str]:
    """The emulator (unless --endpoint) and the relay (with faults); the HIL component's
    --set values that point it at them."""
    if opts.endpoint:
        slave = _hostport(opts.endpoint, "--endpoint")
        data_port = slave[1]
    else:
        port = _start_emulator(kids, hil, opts, files, workdir)
        slave, data_port = ("127.0.0.1", port), port
    host, port, reply_port = slave[0], slave[1], 0
    if opts.faults_up or opts.faults_down:
        host, port, reply_port = _start_relay(kids, slave, opts, files)
    c = hil.name
    sets = [f"{c}.dcp_host={_quoted(host)}", f"{c}.dcp_port={port}",
            f"{c}.dcp_data_port={data_port}", f"{c}.dcp_mode={MODES[_mode(hil, opts)]}",
            f"{c}.dcp_log={_quoted(files.hil_prefix)}"]
    if reply_port:
        sets += [f"{c}.dcp_reply_host={_quoted(host)}", f"{c}.dcp_reply_port={reply_port}"]
    if opts.key_file is not None:
        sets.append(f"{c}.dcp_key_file={_quoted(str(Path(opts.key_file).resolve()))}")
    return sets


def _final_report(files: BenchFiles, context: dict, host: HostLoad, emulated: bool) -> dict:
    """hil.json (``"complete": true``) and hil.png of a run that ended, however it ended."""
    report = timing_report(files, context, host, emulated=emulated)
    write_report(files, report)
    try:
        plot_timing(files, report)
    except Exception as e:  # a figure must not hide the run's results
        report["plot_error"] = str(e)
        write_report(files, report)
    _still_of_arm(files, report)
    return report


def _still_of_arm(files: BenchFiles, report: dict) -> None:
    """replay.png: the arm of what the slave did (cosim replay), when the joints were recorded."""
    from ..replay.render import load_run, still

    if not (files.out_dir / "recording.npz").exists():
        return
    try:
        still(load_run(files.out_dir), files.out_dir / "replay.png")
        report["still"] = "replay.png"
    except Exception as e:  # no joints recorded, no EGL: said in hil.json, nothing lost
        report["still_error"] = str(e).splitlines()[0]
    write_report(files, report)


def _run_one(opts: BenchOptions, variant: str | None, out_dir: Path) -> BenchOutcome:
    resolved = resolve(load_scenario(opts.scenario, variant=variant, sets=opts.sets))
    hil = hil_component(resolved)
    mode = _mode(hil, opts)
    out_dir.mkdir(parents=True, exist_ok=True)
    files = BenchFiles(out_dir)
    for stale in (files.steps, files.link, files.emulator, files.emulator_log,
                  files.emulator_timing, files.relay):
        stale.unlink(missing_ok=True)
    host = HostLoad.now()
    context = {"scenario": resolved.scenario.name, "variant": variant, "component": hil.name,
               "hil_fmu": str(hil.fmu_path), "slave": hil.slave.name, "mode": mode,
               "endpoint": opts.endpoint, "faults": {"up": opts.faults_up,
                                                     "down": opts.faults_down},
               "seed": opts.seed, "load_average": list(os.getloadavg()), "error": None,
               "interrupted": False}
    progress = _Progress(files, context, hil.name)
    progress.write(None)
    run = None
    signum = None
    run_error = None
    kids = Children()
    with StopSignals() as signals:
        try:
            # the FMU the emulator serves is extracted into the run's folder, removed afterwards
            # (a killed command leaves it there, where it belongs, not in /tmp)
            workdir = out_dir / "emulator-fmu"
            with kids:
                try:
                    sets = [*opts.sets, *_start_children(kids, hil, opts, files, workdir)]
                    signals.check()
                    master_prio = opts.master_rt_priority if mode == "SRT" else 0
                    with _MasterPriority(master_prio) as prio:
                        context["master_realtime"] = prio.applied
                        run = run_one(opts.scenario, variant, sets, out_dir, opts.progress,
                                      signals=signals, on_chunk=progress)
                    run_error = run.stats.error
                except KeyboardInterrupt as e:
                    signum = interrupt_signal(e)
                    run = getattr(e, "outcome", run)  # the runner's partial outcome
                    run_error = "interrupted"
                except CosimError as e:
                    run_error = str(e)
                finally:
                    kids.stop_all()  # relay first (started last): its counts are then final
                    shutil.rmtree(workdir, ignore_errors=True)
                    context["error"] = _diagnosis(run_error, kids, read_json(files.relay))
        finally:
            if signum is None and signals.signum is not None:  # came after the loop ended
                signum = signals.signum
            context.update(interrupted=signum is not None, run_error=run_error,
                           children={c.name: {"pid": c.pid, "died": c.died()}
                                     for c in kids.started})
            if signum is not None and context["error"] is None:
                context["error"] = "interrupted"
            report = _final_report(files, context, host, emulated=not opts.endpoint)
    outcome = BenchOutcome(variant, out_dir, run, report)
    if signum is not None:
        raise BenchInterrupted(outcome, signum)
    return outcome


class BenchInterrupted(KeyboardInterrupt):
    """SIGINT or SIGTERM (``signum``) during a bench run, after its results were written."""

    def __init__(self, outcome: BenchOutcome, signum: int):
        super().__init__()
        self.outcome, self.signum = outcome, signum
        self.outcomes = [outcome]


def run_bench(opts: BenchOptions) -> list[BenchOutcome]:
    """Every variant (or the scenario as written), each with its own emulator and relay."""
    check_options(opts)
    scenario = load_scenario(opts.scenario, variant=opts.variant, sets=opts.sets)
    names = [opts.variant] if opts.variant else list(scenario.variants) or [None]
    out = Path(opts.out) if opts.out else default_out_dir(scenario.name)
    outcomes, metrics = [], {}

    def keep(o: BenchOutcome) -> None:
        outcomes.append(o)
        metrics[o.variant] = o.run.metrics if o.run is not None else {}
        out.mkdir(parents=True, exist_ok=True)
        doc = metrics if names != [None] else metrics[None]
        (out / "metrics.json").write_text(json.dumps(doc, indent=2) + "\n")

    for v in names:
        try:
            o = _run_one(opts, v, out / v if v else out)  # variants in sub-folders, as cosim run
        except BenchInterrupted as e:
            keep(e.outcome)  # what was run is written before the command stops
            e.outcomes = outcomes
            raise
        keep(o)
    return outcomes
