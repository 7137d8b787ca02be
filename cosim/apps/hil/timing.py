"""The bench's timing report (``hil.json``): what the HIL FMU, the emulator and the relay
each recorded about one run, put together.

Sources (all in the run's folder): ``hil.steps.csv`` and ``hil.link.json`` from the HIL FMU
(``dcp_log``), ``emulator_timing.csv``, ``emulator.json`` and ``emulator.log`` from the
emulator, ``relay.json`` from the fault relay. Times are CLOCK_MONOTONIC of this machine in
all of them, so that they can be compared (loopback; with a real slave only the FMU's exist).

- cycle time: between the returns of consecutive fmi2DoStep calls (the co-simulation's period);
- lateness (SRT): a step's return after its due time on the slave's clock (hardware/hil/hil.c);
- RTT: INF_state -> RSP_state_ack probes (SRT), STC_do_step -> COMPUTED (NRT);
- jitter: the emulator's tick wake-up after its scheduled time (after the final spin);
- deadline misses: steps that ended without new outputs (held), and emulator ticks more than
  one period late;
- losses per direction: datagrams sent that never arrived, sent - (received - duplicates),
  counted by the two ends (the relay's own counts are beside them);
- stale input ticks: SRT steps of the emulator with no new input since its previous tick (the
  master's came after the tick: the slave stepped with the previous one, a step of delay);
- longest gap: the longest time without an output PDU from the slave;
- the host: the load average and the hypervisor's steal time over the run (``/proc/stat``),
  with a warning when either says the timing numbers are not meaningful;
- the slave's final state: the emulator's own summary (written on SIGTERM), or, if it died
  without one, "unknown (...)"; a real slave's as the HIL FMU last saw it.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

STEP_COLUMNS = ["step", "t_s", "target", "position", "sent_ns", "returned_ns", "due_ns", "held",
                "rtt_ns"]


@dataclass(frozen=True)
class BenchFiles:
    """The files of one run (in ``out_dir``): what each part writes, where the report goes."""

    out_dir: Path

    @property
    def hil_prefix(self) -> Path:  # the HIL FMU's dcp_log
        return self.out_dir / "hil"

    @property
    def steps(self) -> Path:
        return self.out_dir / "hil.steps.csv"

    @property
    def link(self) -> Path:
        return self.out_dir / "hil.link.json"

    @property
    def emulator_log(self) -> Path:
        return self.out_dir / "emulator.log"

    @property
    def emulator_timing(self) -> Path:
        return self.out_dir / "emulator_timing.csv"

    @property
    def emulator(self) -> Path:
        return self.out_dir / "emulator.json"

    @property
    def relay(self) -> Path:
        return self.out_dir / "relay.json"

    @property
    def report(self) -> Path:
        return self.out_dir / "hil.json"

    @property
    def plot(self) -> Path:
        return self.out_dir / "hil.png"


#: above these the host's timing is not the bench's: a 1-min load average above the number
#: of CPUs (every runnable task waits for a CPU), or more than 20 ms/s of steal (the
#: hypervisor kept a vCPU away for 2 % of the time: a 1 ms tick then misses every few seconds)
LOAD_PER_CPU_LIMIT = 1.0
STEAL_MS_PER_S_LIMIT = 20.0


def _steal_jiffies() -> int | None:
    """The machine's total steal time so far (all CPUs), in clock ticks; None without it."""
    try:
        fields = Path("/proc/stat").read_text().split("\n", 1)[0].split()
        return int(fields[8])
    except (OSError, IndexError, ValueError):
        return None


@dataclass(frozen=True)
class HostLoad:
    """The host's counters at one instant: monotonic time, steal ticks, load average."""

    t: float
    steal: int | None
    load: tuple[float, float, float]

    @classmethod
    def now(cls) -> "HostLoad":
        import time

        return cls(time.monotonic(), _steal_jiffies(), os.getloadavg())

    def since(self, start: "HostLoad") -> dict:
        """Load and steal over [start, self], and the warning line when above the limits."""
        seconds = max(self.t - start.t, 1e-9)
        tick = os.sysconf("SC_CLK_TCK") if hasattr(os, "sysconf") else 100
        steal_ms = None if self.steal is None or start.steal is None \
            else (self.steal - start.steal) * 1000.0 / tick
        per_s = None if steal_ms is None else steal_ms / seconds
        cpus = os.cpu_count() or 1
        load = max(start.load[0], self.load[0])
        busy = load > LOAD_PER_CPU_LIMIT * cpus or (per_s or 0.0) > STEAL_MS_PER_S_LIMIT
        warning = None
        if busy:
            steal_text = "?" if per_s is None else f"{per_s:.1f}"
            warning = (f"host too busy: load {load:.2f}, steal {steal_text} ms/s: timing "
                       "numbers are not meaningful")
        return {"cpus": cpus, "load_average_start": list(start.load),
                "load_average_end": list(self.load), "steal_ms": steal_ms,
                "steal_ms_per_s": per_s, "seconds": seconds,
                "limits": {"load_per_cpu": LOAD_PER_CPU_LIMIT,
                           "steal_ms_per_s": STEAL_MS_PER_S_LIMIT},
                "warning": warning}


def stats(x, scale: float = 1.0) -> dict | None:
    """p50, p99, max and mean of x (times `scale`), or None without samples."""
    x = np.asarray(x, dtype=float)
    if x.size == 0:
        return None
    p50, p99 = np.percentile(x, [50, 99])
    return {"p50": p50 * scale, "p99": p99 * scale, "max": float(x.max()) * scale,
            "mean": float(x.mean()) * scale, "n": int(x.size)}


def read_json(path: Path) -> dict | None:
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return None


def read_table(path: Path, columns: int) -> np.ndarray:
    """The first ``columns`` numbers of each row of a CSV with a header (a last row cut short
    by a kill is dropped; columns added after them, e.g. the applied inputs' ids, are not
    read here)."""
    try:
        lines = path.read_text().splitlines()[1:]
    except OSError:
        return np.empty((0, columns))
    rows = [ln.split(",") for ln in lines]
    rows = [r[:columns] for r in rows if len(r) >= columns and r[columns - 1]]
    return np.array(rows, dtype=float) if rows else np.empty((0, columns))


def read_steps(path: Path) -> dict[str, np.ndarray]:
    t = read_table(path, len(STEP_COLUMNS))
    return {c: t[:, i] for i, c in enumerate(STEP_COLUMNS)}


def read_events(path: Path) -> list[tuple[int, str, dict]]:
    """The emulator's event log: (monotonic ns, event, {key: value})."""
    try:
        text = path.read_text()
    except OSError:
        return []
    out = []
    for line in text.splitlines():
        parts = line.split()
        if len(parts) >= 2 and parts[0].lstrip("-").isdigit():
            out.append((int(parts[0]), parts[1], dict(p.split("=", 1) for p in parts[2:]
                                                      if "=" in p)))
    return out


def _relay_data(relay: dict | None, way: str) -> dict | None:
    """The relay's data-PDU counts of one direction (lost, cut, pending, ...)."""
    d = ((relay or {}).get(way) or {}).get("data")
    return dict(d) if d else None


def _losses(link: dict | None, emulator: dict | None, relay: dict | None = None) -> dict:
    """Per direction: sent, received (all arrivals), duplicates, lost = sent - (received - dup);
    beside them the relay's data counts, whose lost + cut + pending is the same number."""
    out = _losses_by_ends(link, emulator)
    for way, d in out.items():
        r = _relay_data(relay, way)
        if r is not None and "lost" in d:
            d["relay"] = {k: r[k] for k in ("lost", "cut", "pending")}
            d["accounted"] = d["lost"] == r["lost"] + r["cut"] + r["pending"]
    return out


def _losses_by_ends(link: dict | None, emulator: dict | None) -> dict:
    out = {}
    lk = (link or {}).get("link", {})
    ec = (emulator or {}).get("counters", {})
    if lk and ec:
        got = sum(ec.get(k, 0) for k in ("data_accepted", "data_duplicate", "data_out_of_order",
                                         "data_bad_length", "data_unknown_id", "data_ignored"))
        out["up"] = {"sent": lk["data_sent"], "received": got, "duplicates": ec["data_duplicate"],
                     "lost": lk["data_sent"] - (got - ec["data_duplicate"])}
        got = sum(lk.get(k, 0) for k in ("data_rx", "data_duplicate", "data_out_of_order",
                                         "data_bad"))
        out["down"] = {"sent": ec["data_sent"], "received": got,
                       "duplicates": lk["data_duplicate"],
                       "lost": ec["data_sent"] - (got - lk["data_duplicate"])}
    elif lk:  # a real slave: only its sequence gaps are known here
        out["down"] = {"sequence_gaps": lk["data_lost"]}
    return out


def _safe_hold(events, relay: dict | None) -> dict | None:
    fired = next((e for e in events if e[1] == "error"), None)
    if fired is None:
        return None
    hold = next((e for e in events if e[1] == "safe_hold" and e[0] >= fired[0]), None)
    out = {"error": fired[2].get("name"),
           "watchdog_fired_ns": int(fired[2].get("watchdog_fired_ns", -1)),
           "safe_hold_ns": hold[0] if hold else None,
           "held_inputs": {e[2]["name"]: float(e[2]["value"]) for e in events
                           if e[1] == "hold_applied"}}
    # the last input data the slave got (its watchdog counts from it; probes do not reset it)
    up = (relay or {}).get("up") or {}
    last_in = up.get("last_data_forwarded_before_cut_ns") or up.get("last_forwarded_before_cut_ns")
    if last_in and hold:
        out["last_input_ns"] = last_in
        out["hold_after_last_input_s"] = (hold[0] - last_in) * 1e-9
    return out


def final_slave_state(emulator: dict | None, link: dict | None, emulated: bool,
                      died: str | None) -> str | None:
    """What the slave's state was at the end: the emulator's own summary; without one, never
    the state the master last saw (a dead emulator is in no state)."""
    if emulator and emulator.get("state"):
        return emulator["state"]
    if emulated:
        how = f"the emulator exited with {died}" if died else "the emulator wrote none"
        return f"unknown ({how}, no summary)"
    seen = (link or {}).get("slave_state")
    return f"{seen} (as the master last saw it)" if seen else None


def timing_report(files: BenchFiles, context: dict, host: HostLoad | None = None,
                  emulated: bool = True) -> dict:
    """hil.json's content for one run; `context` (scenario, variant, mode, faults, the run's
    error, ...) is copied in first. ``host``: the host's counters when the run started;
    ``emulated``: the slave was our emulator (else a real one)."""
    steps = read_steps(files.steps)
    link = read_json(files.link)
    emulator = read_json(files.emulator)
    relay = read_json(files.relay)
    events = read_events(files.emulator_log)
    n = int(steps["step"].size)
    returned = steps["returned_ns"]
    srt = n > 0 and bool(np.all(steps["due_ns"] >= 0))
    held = steps["held"] > 0
    rtt = steps["rtt_ns"][steps["rtt_ns"] > 0]
    ticks = read_table(files.emulator_timing, 5)
    jitter = ticks[:, 2] - ticks[:, 1] if ticks.size else np.empty(0)
    rt_line = next((" ".join(f"{k}={v}" for k, v in e[2].items()) for e in events
                    if e[1] == "realtime"), None)
    report = dict(context)
    report.update({
        "steps": n,
        "sim_time_s": float(steps["t_s"][-1]) if n else None,  # the last step the FMU logged
        "period_s": (link or {}).get("period_s"),
        "cycle_time_s": stats(np.diff(returned), 1e-9),
        "lateness_s": stats(returned - steps["due_ns"], 1e-9) if srt else None,
        "rtt_s": stats(rtt, 1e-9),
        "jitter_s": stats(jitter, 1e-9),
        "deadline_misses": {
            "steps": int(held.sum()), "fraction": float(held.mean()) if n else None,
            "max_consecutive": (link or {}).get("max_consecutive_missed"),
            "emulator_ticks": (emulator or {}).get("deadline_misses"),
            "emulator_ticks_total": int(ticks.shape[0])},
        "late_outputs": (link or {}).get("late"),
        # SRT ticks that stepped with the previous input (this step's came after the tick)
        "stale_input_ticks": (emulator or {}).get("stale_input_ticks"),
        "losses": _losses(link, emulator, relay),
        "longest_gap_s": (link or {}).get("longest_gap_s"),
        "link_error": (link or {}).get("error"),
        "slave_state": final_slave_state(
            emulator, link, emulated,
            ((context.get("children") or {}).get("emulator") or {}).get("died")),
        "safe_hold": _safe_hold(events, relay),
        "link": (link or {}).get("link"),
        "emulator": emulator,
        "relay": relay,
        "machine": {"cpus": os.cpu_count(), "emulator_realtime": rt_line,
                    **(HostLoad.now().since(host) if host else {})},
        "complete": True,
    })
    report["host_warning"] = report["machine"].get("warning")
    return report


def write_report(files: BenchFiles, report: dict) -> Path:
    """hil.json, whole or not at all (it is rewritten while the run goes)."""
    tmp = files.report.with_name(f".{files.report.name}.{os.getpid()}.tmp")
    tmp.write_text(json.dumps(report, indent=1) + "\n")
    os.replace(tmp, files.report)
    return files.report
