"""The plots of an analysis: bode.png (every loop's L) and step.png (linear step responses)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from .blocks import python_control
from .loops import LoopAnalysis


def plots(res: LoopAnalysis, out_dir: Path) -> list[Path]:
    """bode.png (every loop's L) and step.png (force response to an F_d step; joints' q_c
    steps)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ct = python_control()
    out_dir.mkdir(parents=True, exist_ok=True)
    w = np.logspace(-1, math.log10(math.pi / res.T_s) - 1e-3, 500)
    fig, (am, ph) = plt.subplots(2, 1, figsize=(7.5, 6), sharex=True)
    loops = ([("force loop", res.force_loop)] if res.force_loop is not None else []) + \
        [(f"joint {j.joint}", j.loop) for j in res.joints]
    for name, loop in loops:
        fr = ct.frequency_response(loop, w).frdata[0, 0]
        am.semilogx(w, 20 * np.log10(np.abs(fr)), label=name)
        ph.semilogx(w, np.degrees(np.unwrap(np.angle(fr))), label=name)
    am.axhline(0, color="k", lw=0.6)
    ph.axhline(-180, color="k", lw=0.6)
    am.set_ylabel("|L| (dB)")
    ph.set_ylabel("phase (deg)")
    ph.set_xlabel("rad/s")
    am.legend(fontsize=7)
    am.set_title(f"{res.scenario} {res.variant or ''}: loop transfer functions")
    fig.tight_layout()
    bode = out_dir / "bode.png"
    fig.savefig(bode, dpi=90)
    plt.close(fig)
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.6))
    t = np.arange(0, 2000) * res.T_s
    if res.force_closed is not None:
        y = ct.forced_response(res.force_closed, T=t, U=np.ones_like(t)).outputs
        axes[0].plot(t, np.ravel(y))
        axes[0].set_title("force f_e after a 1 N step of F_d (linear)")
        axes[0].set_xlabel("s")
    for j in res.joints:
        if j.stable:  # an unstable linearised loop (ST chatter) has no step response to show
            y = ct.forced_response(j.closed, T=t[:1000], U=np.ones(1000)).outputs
            axes[1].plot(t[:1000], np.ravel(y), label=f"joint {j.joint}")
    axes[1].set_title("joint q after a 1 rad step of q_c (linear, stable loops)")
    axes[1].set_xlabel("s")
    axes[1].legend(fontsize=7)
    fig.tight_layout()
    step = out_dir / "step.png"
    fig.savefig(step, dpi=90)
    plt.close(fig)
    return [bode, step]
