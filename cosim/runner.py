"""Run scenario files and write their results.

Output folder (``--out``, default ``results/<name>-<date>-<time>/``)::

    recording.csv, recording.npz, run.json      # a scenario without variants
    <variant>/recording.csv, ..., run.json     # one folder per variant run
    metrics.json                               # metrics; {variant: {...}} when variants exist

Results recorded before a failure are written all the same, and run.json carries the error.
"""

from __future__ import annotations

import datetime as _dt
import json
import platform
from dataclasses import dataclass
from pathlib import Path

from . import metrics as metrics_mod
from .master import Master, RunStats
from .recording import Recording
from .scenario import load_scenario, resolve


@dataclass
class RunOutcome:
    variant: str | None
    out_dir: Path
    recording: Recording | None
    stats: RunStats
    metrics: dict


def default_out_dir(name: str, root: Path | None = None) -> Path:
    from fmus.paths import project_root

    stamp = _dt.datetime.now().strftime("%Y%m%d-%H%M%S-%f")
    return (root or project_root() / "results") / f"{name}-{stamp}"


def run_one(path, variant: str | None = None, sets: list[str] | None = None,
            out_dir: Path | None = None, progress: bool = False) -> RunOutcome:
    """Load, check, run and write one scenario (one variant)."""
    scenario = load_scenario(path, variant=variant, sets=sets)
    resolved = resolve(scenario)
    out_dir = Path(out_dir) if out_dir else default_out_dir(scenario.name)
    master = Master(resolved, progress=progress)
    rec, stats = master.run()
    out_dir.mkdir(parents=True, exist_ok=True)
    mets = {}
    if rec is not None:
        rec.write_csv(out_dir / "recording.csv")
        rec.write_npz(out_dir / "recording.npz")
        if rec.rows:
            mets = metrics_mod.compute(scenario.metrics, rec)
    run_info = {
        "scenario": scenario.name, "file": str(Path(path).resolve()), "variant": variant,
        "algorithm": scenario.algorithm, "step_s": scenario.step, "stop_time_s": scenario.stop_time,
        "components": {n: {"fmu": str(spec.fmu_path), "step_s": resolved.steps[n]}
                       for n, spec in scenario.components.items()},
        **stats.as_dict(),
        "host": platform.node(), "python": platform.python_version(),
    }
    (out_dir / "run.json").write_text(json.dumps(run_info, indent=2) + "\n")
    return RunOutcome(variant, out_dir, rec, stats, mets)


def run_file(path, variant: str | None = None, sets: list[str] | None = None,
             out_dir: Path | None = None, progress: bool = False) -> list[RunOutcome]:
    """Run a scenario file: one variant, all its variants, or the plain scenario."""
    scenario = load_scenario(path, variant=variant, sets=sets)  # checks before any run
    out_dir = Path(out_dir) if out_dir else default_out_dir(scenario.name)
    names = [variant] if variant else list(scenario.variants)
    outcomes = []
    if not names:
        outcomes.append(run_one(path, None, sets, out_dir, progress))
        metrics_doc = outcomes[0].metrics
    else:
        metrics_doc = {}
        for v in names:
            o = run_one(path, v, sets, out_dir / v, progress)
            outcomes.append(o)
            metrics_doc[v] = o.metrics
            (out_dir / "metrics.json").write_text(json.dumps(metrics_doc, indent=2) + "\n")
            if o.stats.error:
                break
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / "metrics.json").write_text(json.dumps(metrics_doc, indent=2) + "\n")
    return outcomes
