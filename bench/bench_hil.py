"""The HIL bench's timing: SRT at 1 kHz on loopback with the point-inspection controllers.

Runs ``cosim hil run scenarios/hil/point_inspection.yaml --variant proposed_flow0.0`` for
``--seconds`` of simulated (= wall) time, ``--repeats`` times per configuration, and prints the
medians over the repeats of: the emulator's tick jitter (wake-up after the scheduled tick),
the link's round trip (INF_state probes), deadline misses (steps that held their outputs, and
emulator ticks later than one period), the steps' lateness on the slave's clock, the SRT steps
that used a stale input, and beside the miss rate the host's load during the run (the larger
1-min load average of its start and end) and the CPU time the hypervisor took from this VM
(steal, ms per second of run, from /proc/stat), both as hil.json records them, with the count
of runs hil.json flagged "host too busy". Targets on the 2-core shared machine: jitter p99 <=
100 us, RTT p99 <= 300 us, misses <= 0.1 %.

Configurations (the fixes, one at a time; ``--configs`` picks some):
  plain     normal scheduling, no memory locking          (timer slack 1 ns is always on)
  mlock     + mlockall and a pre-faulted stack in the emulator
  fifo      + SCHED_FIFO 50 for the emulator
  fifo+m    + SCHED_FIFO 40 for the master process too: cosim hil run's defaults
  spin300   fifo+m with a 300 us final spin instead of 80 us
  pinned    fifo+m with the emulator on CPU 1
``--load N`` runs N busy processes (nice 0) meanwhile, as the other engineers' builds do.

Run:  python bench/bench_hil.py [--seconds 60] [--repeats 3] [--configs plain,fifo+m] [--load 2]
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SCENARIO = ROOT / "scenarios" / "hil" / "point_inspection.yaml"
VARIANT = "proposed_flow0.0"
FIFO_M = ["--rt-priority", "50", "--master-rt-priority", "40"]
NO_MASTER_RT = ["--master-rt-priority", "0"]
CONFIGS = {
    "plain": ["--rt-priority", "0", "--no-mlock", *NO_MASTER_RT],
    "mlock": ["--rt-priority", "0", *NO_MASTER_RT],
    "fifo": ["--rt-priority", "50", *NO_MASTER_RT],
    "fifo+m": FIFO_M,
    "spin300": [*FIFO_M, "--spin-us", "300"],
    "pinned": [*FIFO_M, "--cpu", "1"],
}
BUSY = "while True: pass"


def one_run(config: str, seconds: float, out: Path) -> dict:
    """One run's numbers; a run the link watchdog stopped keeps its numbers and its error."""
    proc = subprocess.run([sys.executable, "-m", "cosim", "hil", "run", str(SCENARIO),
                           "--variant", VARIANT, "--set", f"scenario.stop_time={seconds}",
                           "--out", str(out), "--no-progress", *CONFIGS[config]],
                          capture_output=True, text=True, cwd=ROOT)
    report = out / VARIANT / "hil.json"
    if not report.exists():
        raise SystemExit(f"{config}: cosim hil run failed: {proc.stderr.strip()}")
    r = json.loads(report.read_text())
    m = r["machine"]
    us = lambda s, k: s[k] * 1e6 if s else float("nan")  # noqa: E731
    return {
        "jitter_p50_us": us(r["jitter_s"], "p50"), "jitter_p99_us": us(r["jitter_s"], "p99"),
        "jitter_max_us": us(r["jitter_s"], "max"),
        "rtt_p50_us": us(r["rtt_s"], "p50"), "rtt_p99_us": us(r["rtt_s"], "p99"),
        "rtt_max_us": us(r["rtt_s"], "max"),
        "lateness_p99_us": us(r["lateness_s"], "p99"),
        "miss_pct": 100.0 * (r["deadline_misses"]["fraction"] or 0.0),
        "load": max(m["load_average_start"][0], m["load_average_end"][0]),
        "steal_ms_s": m["steal_ms_per_s"] if m["steal_ms_per_s"] is not None else float("nan"),
        "busy": 1 if m.get("warning") else 0,
        "emulator_late_ticks": r["deadline_misses"]["emulator_ticks"] or 0,
        "stale_input_pct": 100.0 * (r["stale_input_ticks"] or 0) / max(1, r["steps"]),
        "stopped": 0 if proc.returncode == 0 else 1,  # by the link watchdog: the slave starved
        "realtime": r["machine"]["emulator_realtime"], "master": r.get("master_realtime"),
        "error": r.get("error"),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=60.0)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--configs", default="plain,mlock,fifo,fifo+m",
                    help=f"comma-separated, of {', '.join(CONFIGS)}")
    ap.add_argument("--load", type=int, default=0, help="busy processes meanwhile")
    ap.add_argument("--json", type=Path, help="write every run's numbers here")
    args = ap.parse_args()
    configs = args.configs.split(",")
    for c in configs:
        if c not in CONFIGS:
            raise SystemExit(f"--configs: unknown {c!r} (of {', '.join(CONFIGS)})")
    subprocess.run([sys.executable, "-m", "cosim", "build"], check=True, capture_output=True,
                   cwd=ROOT)
    hogs = [subprocess.Popen([sys.executable, "-c", BUSY]) for _ in range(args.load)]
    runs: dict[str, list[dict]] = {c: [] for c in configs}
    try:
        with tempfile.TemporaryDirectory() as tmp:
            for i in range(args.repeats):  # interleaved: the machine's load drifts
                for c in configs:
                    runs[c].append(one_run(c, args.seconds, Path(tmp) / f"{c}-{i}"))
    finally:
        for h in hogs:
            h.kill()
    print(f"{SCENARIO.name} --variant {VARIANT}, SRT 1 kHz, {args.seconds:g} s, median of "
          f"{args.repeats}, {args.load} busy processes")
    keys = [k for k, v in runs[configs[0]][0].items() if isinstance(v, (int, float))]
    heads = [k.replace("_us", "").replace("_pct", " %") for k in keys]
    widths = [max(8, len(h) + 1) for h in heads]
    print("  (jitter, RTT, lateness in us)")
    print("  " + "config".ljust(9) + "".join(h.rjust(w) for h, w in zip(heads, widths)))
    for c in configs:
        med = {k: statistics.median(r[k] for r in runs[c]) for k in keys}
        med["stopped"] = sum(r["stopped"] for r in runs[c])  # runs, not a median
        med["busy"] = sum(r["busy"] for r in runs[c])
        print("  " + c.ljust(9) + "".join(f"{med[k]:{w}.1f}" for k, w in zip(keys, widths)))
    print(f"  (emulator: {runs[configs[-1]][0]['realtime']}; master: "
          f"{runs[configs[-1]][0]['master']}; stopped: runs the link watchdog ended; busy: runs "
          "hil.json flagged 'host too busy')")
    for c in configs:
        for r in runs[c]:
            if r["error"]:
                print(f"  {c}: {r['error']}")
    if args.json:
        args.json.write_text(json.dumps(runs, indent=1) + "\n")


if __name__ == "__main__":
    main()
