"""The C stepping loop's cost per component and step for FMI 3.0 FMUs against FMI 2.0 ones of
the same model.

A chain of N mass-spring-damper FMUs (c_{i-1}.x -> c_i.F, 1 ms steps) runs through cosim's
master (Gauss-Seidel, C loop) once with the FMI 2.0 build of the model (tests/fmus/msd2) and
once with the FMI 3.0 build (tests/fmi3/msd3): the same C model (tests/fmi3/msd_core.h, an
RK4 step), the same scenario. The FMI 3.0 path adds the adapter (cosim/fmi3_adapter.c) to
every get, set and step. Reported (medians over repeats): wall time of the stepping loop per
component per step for each, and their ratio (FMI 3.0 / FMI 2.0); the two recordings are
checked bit-identical.

A second pair: the chain of bench/bench_master.py (a ramp, then gains: trivial CasADi blocks)
as the project builds them (FMI 2.0) and as their FMI 3.0 builds (fmus/fmi3_wrap.py: the
same C behind fmi3* functions).

Run:  python bench/bench_fmi3.py [--n 10] [--steps 20000] [--repeats 15]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
from pathlib import Path

import numpy as np
import yaml

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))

from cosim.master import Master  # noqa: E402
from cosim.scenario import load_scenario, resolve  # noqa: E402


def build_models(folder: Path) -> tuple[Path, Path]:
    import conformance_fmus
    import fmi3_fmus

    return (conformance_fmus.build("msd2", folder),
            fmi3_fmus.build(fmi3_fmus.msd3(), folder))


def build_blocks(folder: Path) -> dict[str, dict[str, Path]]:
    """{"FMI 2.0": {"ramp": path, "gain": path}, "FMI 3.0": {...}} of the CasADi blocks."""
    from cosim import registry
    from fmus.fmi3_wrap import pack_fmi3

    out = {"FMI 2.0": {}, "FMI 3.0": {}}
    for name in ("ramp", "gain"):
        out["FMI 2.0"][name] = registry.build(name)[0]
        sources, _ = registry.PROJECT_FMUS[name].sources(name, folder / "src" / name)
        out["FMI 3.0"][name] = pack_fmi3(sources, folder / f"{name}3.fmu")
    return out


def block_chain(folder: Path, fmus: dict[str, Path], tag: str, n: int, steps: int) -> Path:
    comps = {"c0": {"fmu": str(fmus["ramp"])}}
    comps.update({f"c{i}": {"fmu": str(fmus["gain"]), "parameters": {"k": 1.0}}
                  for i in range(1, n)})
    conns = [f"c{i - 1}.y -> c{i}.u" for i in range(1, n)]
    doc = {"name": "chain", "stop_time": steps * 1e-3, "step": 1e-3, "components": comps,
           "connections": conns, "record": {"interval": 1.0, "variables": [f"c{n - 1}.y"]}}
    path = folder / f"blocks_{tag}.yaml"
    path.write_text(yaml.safe_dump(doc))
    return path


def chain_scenario(folder: Path, fmu: Path, n: int, steps: int) -> Path:
    comps = {f"c{i}": {"fmu": str(fmu)} for i in range(n)}
    comps["c0"]["parameters"] = {"F": 1.0}
    conns = [f"c{i - 1}.x -> c{i}.F" for i in range(1, n)]
    doc = {"name": "chain", "stop_time": steps * 1e-3, "step": 1e-3, "components": comps,
           "connections": conns, "record": {"interval": 0.1, "variables": [f"c{n - 1}.x"]}}
    path = folder / f"chain_{fmu.stem}.yaml"
    path.write_text(yaml.safe_dump(doc))
    return path


def run(path: Path):
    master = Master(resolve(load_scenario(path)))
    rec, stats = master.run()
    assert stats.error is None, stats.error
    assert master.used_c_loop, "the C loop did not run"
    return stats.wall_time_s, rec


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=10)
    ap.add_argument("--steps", type=int, default=20000)
    ap.add_argument("--repeats", type=int, default=15)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        fmi2, fmi3 = build_models(folder)
        blocks = build_blocks(folder)
        pairs = {
            f"chain of {args.n} mass-spring-damper FMUs (tests/fmus/msd2, tests/fmi3/msd3)": {
                "FMI 2.0": chain_scenario(folder, fmi2, args.n, args.steps),
                "FMI 3.0": chain_scenario(folder, fmi3, args.n, args.steps)},
            f"chain of {args.n} CasADi blocks, ramp -> gain (the project's, and their FMI 3.0 "
            "builds)": {tag: block_chain(folder, blocks[tag], tag[4], args.n, args.steps)
                        for tag in ("FMI 2.0", "FMI 3.0")}}
        ok = True
        for title, paths in pairs.items():
            per = {k: [] for k in paths}
            recs = {}
            run(paths["FMI 2.0"])  # warm-up: the C loop and the adapter are built
            for _ in range(args.repeats):
                for name, path in paths.items():  # interleaved: drift hits both alike
                    wall, recs[name] = run(path)
                    per[name].append(wall / (args.n * args.steps) * 1e6)
            a, b = recs["FMI 2.0"], recs["FMI 3.0"]
            same = a.names == b.names and np.array_equal(a.data[:a.rows], b.data[:b.rows])
            m2, m3 = statistics.median(per["FMI 2.0"]), statistics.median(per["FMI 3.0"])
            print(f"{title}, {args.steps} steps of 1 ms, C loop, median of {args.repeats}:")
            l2, l3 = min(per["FMI 2.0"]), min(per["FMI 3.0"])
            print(f"  FMI 2.0: {m2:.3f} us per component per step (fastest run {l2:.3f})")
            print(f"  FMI 3.0: {m3:.3f} us per component per step (fastest run {l3:.3f})")
            print(f"  ratio FMI 3.0 / FMI 2.0: {m3 / m2:.2f} (fastest runs {l3 / l2:.2f}); "
                  f"recordings bit-identical: {same}")
            ok = ok and same
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
