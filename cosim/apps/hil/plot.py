"""hil.png: the cycle-time histogram and the lateness over time with the deadline misses."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .timing import BenchFiles, read_steps


def summary_line(report: dict) -> str:
    """RTT, jitter, misses, losses and the longest gap in one line (the figure's footer)."""
    def three(s):
        return "-" if not s else "/".join(f"{s[k] * 1e6:.0f}" for k in ("p50", "p99", "max"))

    m = report["deadline_misses"]
    lost = ", ".join(f"{d} {v.get('lost', v.get('sequence_gaps'))}"
                     for d, v in report["losses"].items()) or "-"
    gap = report.get("longest_gap_s")
    return (f"RTT p50/p99/max {three(report['rtt_s'])} us   jitter {three(report['jitter_s'])} us"
            f"   misses {m['steps']} of {report['steps']}   lost {lost}   longest gap "
            f"{'-' if gap is None else f'{gap * 1e3:.1f} ms'}")


def plot_timing(files: BenchFiles, report: dict) -> Path | None:
    """Write the figure next to hil.json; None when the run made no step."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    steps = read_steps(files.steps)
    if steps["step"].size < 2:
        return None
    t = steps["t_s"]
    cycle_us = np.diff(steps["returned_ns"]) * 1e-3
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(8, 6.5), constrained_layout=True)
    ax1.hist(cycle_us, bins=200, color="tab:blue")
    ax1.set_yscale("log")
    if report.get("period_s"):
        ax1.axvline(report["period_s"] * 1e6, color="k", lw=0.8, ls="--", label="slave period")
        ax1.legend()
    ax1.set_xlabel("cycle time between fmi2DoStep returns (us)")
    ax1.set_ylabel("steps")
    ax1.set_title(f"{report.get('scenario')} {report.get('variant') or ''} ({report.get('mode')})\n"
                  f"{summary_line(report)}", fontsize=8)
    held = steps["held"] > 0
    if report.get("lateness_s"):
        late_ms = (steps["returned_ns"] - steps["due_ns"]) * 1e-6
        ax2.plot(t, late_ms, lw=0.6, color="tab:blue", label="lateness")
        ax2.plot(t[held], late_ms[held], "x", color="tab:red", ms=4,
                 label=f"deadline miss (held), {int(held.sum())}")
        ax2.set_ylabel("lateness after due time (ms)")
    else:  # NRT: no due time; the step's round trip instead
        ax2.plot(t, (steps["returned_ns"] - steps["sent_ns"]) * 1e-6, lw=0.6, label="step time")
        ax2.plot(t[held], np.zeros(int(held.sum())), "x", color="tab:red", ms=4,
                 label=f"outputs lost (held), {int(held.sum())}")
        ax2.set_ylabel("fmi2DoStep duration (ms)")
    ax2.set_xlabel("simulation time (s)")
    ax2.legend(loc="upper right", fontsize=8)
    fig.savefig(files.plot, dpi=110)
    plt.close(fig)
    return files.plot
