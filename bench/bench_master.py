"""Master overhead per macro step per component, against a naive fmpy loop.

A chain ramp -> gain -> gain -> ... of N trivial CasADi FMUs (1 ms steps) runs
  (a) through cosim's master (Gauss-Seidel) with its C stepping loop,
  (b) the same with its Python stepping loop (use_c_loop=False), and
  (c) through a naive loop on fmpy's FMU2Slave API: per step and component, look each
      connected variable up by name, getReal/setReal one variable per call, doStep.
Reported (medians over repeats): wall time of the stepping loop per component per step, for
both loops, and their ratio. The master's figure includes the FMU calls themselves (ctypes
call and the trivial C body), so it is an upper bound of the master's own overhead.

Run:  python bench/bench_master.py [--n 10] [--steps 20000] [--repeats 5]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

import yaml

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from cosim.fmu_instance import FmuInstance, ModelInfo  # noqa: E402
from cosim.master import Master  # noqa: E402
from cosim.scenario import load_scenario, resolve  # noqa: E402
from cosim import registry  # noqa: E402


def chain_scenario(folder: Path, n: int, steps: int) -> Path:
    comps = {"c0": {"fmu": "ramp"}}
    conns = []
    for i in range(1, n):
        comps[f"c{i}"] = {"fmu": "gain", "parameters": {"k": 1.0}}
        src = "c0.y" if i == 1 else f"c{i - 1}.y"
        conns.append(f"{src} -> c{i}.u")
    doc = {"name": "chain", "stop_time": steps * 1e-3, "step": 1e-3, "components": comps,
           "connections": conns, "record": {"interval": 1.0, "variables": [f"c{n - 1}.y"]}}
    path = folder / "chain.yaml"
    path.write_text(yaml.safe_dump(doc))
    return path


def run_master(path: Path, use_c_loop: bool = True) -> float:
    master = Master(resolve(load_scenario(path)), use_c_loop=use_c_loop)
    _, stats = master.run()
    assert stats.error is None, stats.error
    return stats.wall_time_s


def run_naive(n: int, steps: int) -> float:
    """The loop a first fmpy script would write: names looked up, one variable per call."""
    insts = [FmuInstance(ModelInfo(registry.fmu_path("ramp" if i == 0 else "gain")), f"n{i}")
             for i in range(n)]
    for inst in insts:
        inst.slave.setupExperiment(startTime=0.0)
        inst.slave.enterInitializationMode()
        inst.slave.exitInitializationMode()
    links = [(i - 1, "y", i, "u") for i in range(1, n)]
    t0 = time.perf_counter()
    t = 0.0
    for _ in range(steps):
        for src, out, dst, inp in links:
            vars_src = {v.name: v for v in insts[src].info.md.modelVariables}
            vars_dst = {v.name: v for v in insts[dst].info.md.modelVariables}
            value = insts[src].slave.getReal([vars_src[out].valueReference])[0]
            insts[dst].slave.setReal([vars_dst[inp].valueReference], [value])
        for inst in insts:
            inst.slave.doStep(currentCommunicationPoint=t, communicationStepSize=1e-3)
        t += 1e-3
    wall = time.perf_counter() - t0
    for inst in insts:
        inst.close()
    return wall


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=10, help="components in the chain")
    ap.add_argument("--steps", type=int, default=20000)
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()
    registry.build("ramp")
    registry.build("gain")
    per = 1e6 / (args.n * args.steps)  # seconds -> us per component-step
    with tempfile.TemporaryDirectory() as tmp:
        path = chain_scenario(Path(tmp), args.n, args.steps)
        run_master(path)  # warm-up
        ours, ours_py, naive = [], [], []
        for _ in range(args.repeats):
            ours.append(run_master(path) * per)
            ours_py.append(run_master(path, use_c_loop=False) * per)
            naive.append(run_naive(args.n, args.steps) * per)
    m_ours, m_py, m_naive = (statistics.median(x) for x in (ours, ours_py, naive))
    print(f"chain of {args.n} FMUs, {args.steps} steps of 1 ms, median of {args.repeats}")
    print(f"  cosim master, C loop      : {m_ours:6.3f} us per component per step "
          "(incl. the FMU calls)")
    print(f"  cosim master, Python loop : {m_py:6.3f} us per component per step")
    print(f"  naive fmpy                : {m_naive:6.2f} us per component per step")
    print(f"  speed-up vs naive         : {m_naive / m_ours:6.1f}x (C), {m_naive / m_py:.1f}x "
          "(Python)")


if __name__ == "__main__":
    main()
