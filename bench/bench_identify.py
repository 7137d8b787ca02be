"""The identification campaign on the HIL bench, end to end, with its targets checked.

1. A copy of plant.fmu with hidden parameter changes in its modelDescription (link masses
   +20 %, gear stiffness K1..K3 -30 %, motor-side friction x2, command delay 3 ms, another
   noise seed): ``cosim.identify.start_values``. Only this script knows them; the identifier
   reads the logs.
2. ``cosim hil run scenarios/identification/hil_excitation.yaml --serve HIDDEN`` for the
   variants ``fit`` (still water) and ``heldout`` (another motion, 0.5 m/s current with
   turbulence): the emulator serves the hidden plant over DCP in real time.
3. ``cosim identify`` of scenarios/identification/plant.identify.yaml with those two logs
   (wall time measured, 2 workers).
4. The point inspection (contact) with the scenario's gains: ``cosim hil run
   scenarios/hil/point_inspection.yaml --serve HIDDEN`` against ``cosim run
   scenarios/paper/point_inspection.yaml`` on the identified plant (its sets) and on the
   nominal one, each simulated on 7 seeds: contact losses against their median, the peak force
   against the range they span (the first touch is chaotic).
5. ``--tune``: ``cosim tune scenarios/identification/point_gains_identified.tune.yaml`` (the
   small tuning on the identified plant), then the best gains on the emulator (HIL) and in
   simulation on the identified plant, compared as in 4.

Prints each number beside its target, PASS or FAIL; writes results/identification/bench.json.

Run:  python bench/bench_identify.py [--out results/identification] [--tune [--tune-trials N]]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

TRUTH_FACTORS = {"arm_mass_scale": 1.2, "gear_K1": 0.7, "gear_K2": 0.7, "gear_K3": 0.7,
                 "motor_friction_coulomb": 2.0, "motor_friction_viscous": 2.0}
TRUTH_DELAY = 0.003
TRUTH = {"mass": 1.2, "stiffness": 0.7, "motor_friction": 2.0, "command_delay": TRUTH_DELAY}
POINT_VARIANT = "proposed_flow0.0"


#: a real-time HIL run on this shared machine can end in the safe hold when the host stalls
#: the loop past the link watchdog (README, "Speed"); such a run is repeated, and counted
HIL_ATTEMPTS = 3
RETRIES: list[str] = []


def cosim(*args: str) -> subprocess.CompletedProcess:
    cmd = [sys.executable, "-m", "cosim.cli", *args]
    attempts = HIL_ATTEMPTS if args[0] == "hil" else 1
    for attempt in range(attempts):
        print("$", " ".join(cmd[2:]), flush=True)
        done = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)
        if done.returncode == 0:
            return done
        stalled = "watchdog" in done.stderr or "(safe hold)" in done.stderr
        if stalled and attempt + 1 < attempts:
            RETRIES.append(f"{' '.join(args[:4])}: {done.stderr.strip().splitlines()[-1]}")
            print("  the link's watchdog ended the run (host stall): again", flush=True)
            continue
        break
    sys.exit(f"failed ({done.returncode}): {' '.join(args)}\n{done.stdout}\n{done.stderr}")


def hidden_fmu(out: Path) -> Path:
    from fmpy import read_model_description

    from cosim import registry
    from cosim.identify.start_values import write_with_start_values

    plant = registry.build("plant")[0]
    values = {}
    for v in read_model_description(str(plant)).modelVariables:
        f = TRUTH_FACTORS.get(v.name.split("[")[0])
        if f is not None:
            values[v.name] = float(v.start) * f
    values.update(command_delay=TRUTH_DELAY, seed=7)
    return write_with_start_values(plant, out / "hidden_plant.fmu", values)


def metrics(folder: Path) -> dict:
    return json.loads((folder / "metrics.json").read_text())


def point_metrics(folder: Path, variant: str = POINT_VARIANT) -> dict:
    m = metrics(folder)
    m = m.get(variant, m)
    return {k: m.get(k) for k in ("contact_losses", "peak_force_true_N",
                                  "peak_force_sensor200Hz_N", "steady_error_sensor200Hz_N")}


def within(sim, bench, rel) -> bool:
    """|sim - bench| <= rel |bench|: the bench (the emulator) is the reference."""
    if sim is None or bench is None:
        return False
    return abs(sim - bench) <= rel * abs(bench)


def verdict(ok: bool) -> str:
    return "PASS" if ok else "FAIL"


#: the simulations a HIL run is compared with: the scenario's own seeds, then these (flow.seed,
#: plant.seed). The first touch's peak is chaotic (the dry friction's stick-slip): over these
#: seeds the simulated peak spans 12-19 N, and two HIL runs of the same set-up gave 12.4 and
#: 18.4 N (the link's tick timing moves it as a seed does). So a HIL run's peak is held against
#: the range the simulations span (widened by the 20 % tolerance), with their median shown.
SIM_SEEDS = [None, (101, 11), (102, 12), (103, 13), (104, 14), (105, 15), (106, 16)]


def sim_points(out: Path, name: str, sets: list[str]) -> list[dict]:
    """The point inspection simulated with ``sets`` on each of SIM_SEEDS."""
    runs = []
    for i, seeds in enumerate(SIM_SEEDS):
        extra = [] if seeds is None else [f"--set=flow.seed={seeds[0]}",
                                          f"--set=plant.seed={seeds[1]}"]
        folder = out / (name if seeds is None else f"{name}_seed{i}")
        cosim("run", "scenarios/paper/point_inspection.yaml", "--variant", POINT_VARIANT,
              "--out", str(folder), *sets, *extra)
        runs.append(point_metrics(folder))
    return runs


def _median(runs: list[dict], key: str):
    vals = sorted(r[key] for r in runs if r[key] is not None)
    return float(np.median(vals)) if vals else None


def compare_point(label: str, hil: dict, sims: list[dict], report: list) -> None:
    loss, peak = _median(sims, "contact_losses"), _median(sims, "peak_force_true_N")
    losses_ok = hil["contact_losses"] == loss or within(loss, hil["contact_losses"], 0.2)
    peaks = [r["peak_force_true_N"] for r in sims if r["peak_force_true_N"] is not None]
    report.append((f"{label}: contact losses HIL {hil['contact_losses']:.0f} / sim median "
                   f"{loss:.0f} of {len(sims)} seeds (within 20 % of the HIL's)", losses_ok))
    h = hil["peak_force_true_N"]
    inside = h is not None and bool(peaks) and 0.8 * min(peaks) <= h <= 1.2 * max(peaks)
    report.append((f"{label}: peak force HIL {h:.2f} N / sim {min(peaks):.2f}-{max(peaks):.2f} "
                   f"N over {len(sims)} seeds (median {peak:.2f}, the scenario's seed "
                   f"{sims[0]['peak_force_true_N']:.2f}) (within that range +-20 %)", inside))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=ROOT / "results" / "identification")
    ap.add_argument("--tune", action="store_true", help="also tune on the identified plant")
    ap.add_argument("--tune-trials", type=int, default=None,
                    help="trials of that tuning (default: the tune file's)")
    args = ap.parse_args()
    out = args.out.resolve()
    out.mkdir(parents=True, exist_ok=True)
    cosim("build")
    hidden = hidden_fmu(out)
    hil = out / "hil"
    for variant in ("fit", "heldout"):
        cosim("hil", "run", "scenarios/identification/hil_excitation.yaml", "--variant",
              variant, "--serve", str(hidden), "--out", str(hil))
    spec_text = (ROOT / "scenarios/identification/plant.identify.yaml").read_text()
    spec_text = spec_text.replace("scenario: excitation.yaml",
                                  f"scenario: {ROOT / 'scenarios/identification/excitation.yaml'}")
    spec_lines = []
    for line in spec_text.splitlines():
        if line.startswith("logs:"):
            line = f"logs: [{hil / 'fit' / 'recording.npz'}]"
        elif line.startswith("validate:"):
            line = f"validate: [{hil / 'heldout' / 'recording.npz'}]"
        spec_lines.append(line)
    spec = out / "hil.identify.yaml"
    spec.write_text("\n".join(spec_lines) + "\n")
    t0 = time.perf_counter()
    cosim("identify", str(spec), "--out", str(out / "identified"), "--workers", "2")
    wall = time.perf_counter() - t0
    res = json.loads((out / "identified" / "identified.json").read_text())
    report = []
    for label, truth in TRUTH.items():
        p = res["parameters"][label]
        if label == "command_delay":
            ok = abs(p["value"] - truth) <= 0.001
            report.append((f"{label}: {1e3 * p['value']:.3g} ms [{1e3 * p['low95']:.3g}, "
                           f"{1e3 * p['high95']:.3g}] truth {1e3 * truth:.3g} ms (within 1 ms)",
                           ok))
        else:
            ok = abs(p["value"] / truth - 1) <= 0.10
            report.append((f"{label}: {p['value']:.5g} [{p['low95']:.5g}, {p['high95']:.5g}] "
                           f"truth {truth:.5g} ({100 * (p['value'] / truth - 1):+.2f} %, "
                           "within 10 %)", ok))
        inside = p["low95"] <= truth <= p["high95"]
        report.append((f"{label}: the 95 % interval contains the truth", inside))
    report.append((f"residual at the optimum: s^2 {res['s2']:.4g} (noise units), "
                   f"autocorrelation time {res['tau_samples']:.4g} samples (for the record)", True))
    for c in res["checks"]:
        report.append((f"{c['kind']} log: {c.get('replay', '')} (for the record)", True))
    held = next(c for c in res["checks"] if c["kind"] == "held out")
    q_id, q_nom = held["identified"]["q"]["worst"], held["nominal"]["q"]["worst"]
    report.append((f"held-out q NRMSE identified {100 * q_id:.3f} % (<= 5 %)", q_id <= 0.05))
    report.append((f"held-out q NRMSE nominal {100 * q_nom:.3f} % (> 20 %)", q_nom > 0.20))
    for sig in ("q_motor", "tau_motor"):
        report.append((f"held-out {sig} NRMSE identified "
                       f"{100 * held['identified'][sig]['worst']:.3f} %, nominal "
                       f"{100 * held['nominal'][sig]['worst']:.3f} % (for the record)", True))
    report.append((f"identification of the 20 s log: {wall:.1f} s wall, {res['wall_time_s']:.1f}"
                   f" s fit, {res['evaluations']} replays (< 120 s on 2 cores)", wall < 120))
    # the contact task with the scenario's gains: bench (hidden plant) vs simulations
    cosim("hil", "run", "scenarios/hil/point_inspection.yaml", "--variant", POINT_VARIANT,
          "--serve", str(hidden), "--out", str(out / "point_hil"))
    sets = [f"--set={s}" for s in res["sets"]]
    p_hil = point_metrics(out / "point_hil")
    p_id = sim_points(out, "point_identified", sets)
    p_nom = sim_points(out, "point_nominal", [])
    compare_point("scenario gains, identified plant", p_hil, p_id, report)
    compare_point("scenario gains, nominal plant", p_hil, p_nom, report)
    summary = {"identified": res["parameters"], "truth": TRUTH, "wall_time_s": wall,
               "s2": res["s2"], "tau_samples": res["tau_samples"],
               "replays": {c["log"]: c.get("replay") for c in res["checks"]},
               "held_out": held, "point": {"hil": p_hil, "identified": p_id, "nominal": p_nom}}
    if args.tune:
        summary["tune"] = tune_loop(out, hidden, report, args.tune_trials)
    print()
    for text, ok in report:
        print(f"{verdict(ok)}  {text}")
    summary["report"] = [{"check": t, "pass": ok} for t, ok in report]
    summary["hil_retries"] = RETRIES
    if RETRIES:
        print(f"({len(RETRIES)} HIL run(s) repeated after a watchdog stop)")
    (out / "bench.json").write_text(json.dumps(summary, indent=1) + "\n")
    print(f"written: {out / 'bench.json'}")
    return 0


def tune_loop(out: Path, hidden: Path, report: list, trials: int | None) -> dict:
    tune_file = ROOT / "scenarios/identification/point_gains_identified.tune.yaml"
    folder = out / "tune"
    extra = ["--trials", str(trials)] if trials else []
    cosim("tune", str(tune_file), "--out", str(folder), "--workers", "2", "--no-progress",
          "--force", *extra)
    from cosim.studies.worker_run import format_value

    best = json.loads((folder / "best.json").read_text())
    report.append((f"tuning on the identified plant: best trial {best['number']}, "
                   f"{'feasible' if best['feasible'] else 'violates a constraint (none met all)'}",
                   bool(best["feasible"])))
    sets = [f"--set={k}={format_value(v)}" for k, v in best["values"].items()]
    cosim("hil", "run", "scenarios/hil/point_inspection.yaml", "--variant", POINT_VARIANT,
          "--serve", str(hidden), "--out", str(out / "tuned_hil"), *sets)
    res = json.loads((out / "identified" / "identified.json").read_text())
    h = point_metrics(out / "tuned_hil")
    s = sim_points(out, "tuned_identified", sets + [f"--set={x}" for x in res["sets"]])
    compare_point("gains tuned on the identified plant", h, s, report)
    return {"best": best["values"], "hil": h, "identified": s}


if __name__ == "__main__":
    sys.exit(main())
