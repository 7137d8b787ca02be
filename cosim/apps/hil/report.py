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
- longest gap: the longest time without an output PDU from the slave.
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


def stats(x, scale: float = 1.0) -> dict | None:
    """p50, p99, max and mean of x (times `scale`), or None without samples."""
    x = np.asarray(x, dtype=float)
    if x.size == 0:
        return None
    p50, p99 = np.percentile(x, [50, 99])
    return {"p50": p50 * scale, "p99": p99 * scale, "max": float(x.max()) * scale,
            "mean": float(x.mean()) * scale, "n": int(x.size)}


def _json(path: Path) -> dict | None:
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return None


def read_table(path: Path, columns: int) -> np.ndarray:
    """The numeric rows of a CSV with a header (a last row cut short by a kill is dropped)."""
    try:
        lines = path.read_text().splitlines()[1:]
    except OSError:
        return np.empty((0, columns))
    rows = [ln.split(",") for ln in lines]
    rows = [r for r in rows if len(r) == columns]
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


def _losses(link: dict | None, emulator: dict | None) -> dict:
    """Per direction: sent, received (all arrivals), duplicates, lost = sent - (received - dup)."""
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
    last_in = ((relay or {}).get("up") or {}).get("last_forwarded_before_cut_ns")
    if last_in and hold:
        out["last_input_ns"] = last_in
        out["hold_after_last_input_s"] = (hold[0] - last_in) * 1e-9
    return out


def timing_report(files: BenchFiles, context: dict) -> dict:
    """hil.json's content for one run; `context` (scenario, variant, mode, faults, the run's
    error, ...) is copied in first."""
    steps = read_steps(files.steps)
    link = _json(files.link)
    emulator = _json(files.emulator)
    relay = _json(files.relay)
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
        "losses": _losses(link, emulator),
        "longest_gap_s": (link or {}).get("longest_gap_s"),
        "link_error": (link or {}).get("error"),
        "slave_state": (emulator or {}).get("state") or (link or {}).get("slave_state"),
        "safe_hold": _safe_hold(events, relay),
        "link": (link or {}).get("link"),
        "emulator": emulator,
        "relay": relay,
        "machine": {"cpus": os.cpu_count(), "emulator_realtime": rt_line},
    })
    return report


def write_report(files: BenchFiles, report: dict) -> Path:
    files.report.write_text(json.dumps(report, indent=1) + "\n")
    return files.report
