"""Run scenario files and write their results.

Output folder (``--out``, default ``results/<name>-<date>-<time>/``)::

    recording.csv, recording.npz, run.json      # a scenario without variants
    base/recording.csv, ..., run.json          # a file with variants: the scenario as written,
    <variant>/recording.csv, ..., run.json     # then one folder per variant
    metrics.json                               # metrics; {variant: {...}} when variants exist

Nothing is lost: the output folder is checked before anything runs; every variant is checked
against its FMUs before the first one runs; a run that fails, or is interrupted (Ctrl-C),
writes what it recorded until then, and run.json says why it ended; a failed variant does not
stop the others. Metrics of a run that did not finish are null.
"""

from __future__ import annotations

import datetime as _dt
import json
import platform
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import metrics as metrics_mod
from .errors import ScenarioError
from .master import Master, RunStats
from .outputs import check_not_another_scenarios, check_out_dir
from .provenance import provenance
from .recording import Recording
from .scenario import BASE, ResolvedScenario, load_scenario, resolve


@dataclass
class RunOutcome:
    variant: str | None
    out_dir: Path
    recording: Recording | None
    stats: RunStats
    metrics: dict
    interrupted: bool = False  # stopped by Ctrl-C; recording holds the rows until then


class RunInterrupted(KeyboardInterrupt):
    """Ctrl-C during a run, after its partial results were written (``outcome``). A
    KeyboardInterrupt, so that every caller that stops on Ctrl-C still stops."""

    def __init__(self, outcome: RunOutcome):
        super().__init__()
        self.outcome = outcome
        self.outcomes = [outcome]  # run_file: every run so far, this one last


def default_out_dir(name: str, root: Path | None = None) -> Path:
    from fmus.paths import project_root

    stamp = _dt.datetime.now().strftime("%Y%m%d-%H%M%S-%f")
    return (root or project_root() / "results") / f"{name}-{stamp}"


def compute_metrics(metric_defs: dict, rec: Recording | None, finished: bool) -> dict:
    """The scenario's metrics of a finished run; null for every metric of a run that did not
    finish (a value over part of a run would read as a result). Empty windows give null, not
    a numpy RuntimeWarning on the terminal."""
    if not finished or rec is None or not rec.rows:
        return {name: None for name in metric_defs}
    with warnings.catch_warnings(), np.errstate(all="ignore"):
        warnings.simplefilter("ignore", RuntimeWarning)
        return metrics_mod.compute(metric_defs, rec)


def run_one(path, variant: str | None = None, sets: list[str] | None = None,
            out_dir: Path | None = None, progress: bool = False) -> RunOutcome:
    """Load, check, run and write one scenario (one variant)."""
    resolved = resolve(load_scenario(path, variant=variant, sets=sets))
    out_dir = Path(out_dir) if out_dir else default_out_dir(resolved.scenario.name)
    return run_resolved(resolved, out_dir, sets=sets, progress=progress)


def run_resolved(resolved: ResolvedScenario, out_dir: Path, sets: list[str] | None = None,
                 progress: bool = False) -> RunOutcome:
    """Run a checked scenario and write its results into ``out_dir``. Ctrl-C writes what was
    recorded and raises :class:`RunInterrupted`."""
    scenario = resolved.scenario
    master = Master(resolved, progress=progress)
    # Ctrl-C and FMU errors end the run inside Master.run, which closes its FMUs and returns
    # what it recorded
    rec, stats = master.run()
    interrupted = stats.interrupted
    finished = not interrupted and not stats.error
    outcome = RunOutcome(scenario.variant, Path(out_dir), rec, stats,
                         compute_metrics(scenario.metrics, rec, finished), interrupted)
    _write(outcome, resolved, sets)
    if interrupted:
        raise RunInterrupted(outcome)
    return outcome


def _write(o: RunOutcome, resolved: ResolvedScenario, sets: list[str] | None) -> None:
    scenario = resolved.scenario
    o.out_dir.mkdir(parents=True, exist_ok=True)
    if o.recording is not None:
        o.recording.write_csv(o.out_dir / "recording.csv")
        o.recording.write_npz(o.out_dir / "recording.npz")
    run_info = {
        "scenario": scenario.name, "file": str(Path(scenario.path).resolve()),
        "variant": scenario.variant, "algorithm": scenario.algorithm, "step_s": scenario.step,
        "stop_time_s": scenario.stop_time,
        "components": {n: {"fmu": str(spec.fmu_path), "step_s": resolved.steps[n]}
                       for n, spec in scenario.components.items()},
        **o.stats.as_dict(),
        "interrupted": o.interrupted,
        **provenance(scenario, resolved, sets),
        "host": platform.node(), "python": platform.python_version(),
    }
    (o.out_dir / "run.json").write_text(json.dumps(run_info, indent=2) + "\n")


def variants_to_run(path, variant: str | None, sets: list[str] | None) -> list[str | None]:
    """The variant given; else the scenario as written (``base``) and then every variant; a
    file without variants is one run (None)."""
    if variant:
        return [variant]
    scenario = load_scenario(path, sets=sets)
    return [BASE, *scenario.variants] if scenario.variants else [None]


def resolve_all(path, names: list[str | None], sets: list[str] | None) -> list[ResolvedScenario]:
    """Every run checked against its FMUs before the first one starts; the problems of all of
    them in one ScenarioError (each line once: the base's problems repeat in every variant)."""
    resolved, problems = [], []
    for v in names:
        try:
            resolved.append(resolve(load_scenario(path, variant=v, sets=sets)))
        except ScenarioError as e:
            problems += [line for line in e.problems if line not in problems]
    if problems:
        raise ScenarioError(problems)
    return resolved


def run_file(path, variant: str | None = None, sets: list[str] | None = None,
             out_dir: Path | None = None, progress: bool = False,
             force: bool = False) -> list[RunOutcome]:
    """Run a scenario file: one variant, or the scenario and all its variants.

    Stops at Ctrl-C (the outcomes so far are on the RunInterrupted's ``outcomes``)."""
    if out_dir is not None:
        check_out_dir(out_dir)
    names = variants_to_run(path, variant, sets)
    runs = resolve_all(path, names, sets)
    if out_dir is None:
        out_dir = check_out_dir(default_out_dir(runs[0].scenario.name))
    out_dir = Path(out_dir)
    check_not_another_scenarios(out_dir, runs[0].scenario.name, Path(path), force)
    single = names == [None]
    outcomes: list[RunOutcome] = []
    metrics_doc: dict = {}

    def keep(o: RunOutcome) -> None:
        nonlocal metrics_doc
        outcomes.append(o)
        metrics_doc = o.metrics if single else {**metrics_doc, o.variant or BASE: o.metrics}
        _write_metrics(out_dir, metrics_doc)

    for v, resolved in zip(names, runs):
        try:
            o = run_resolved(resolved, out_dir if single else out_dir / (v or BASE), sets,
                             progress)
        except RunInterrupted as e:
            keep(e.outcome)
            e.outcomes = outcomes
            raise
        keep(o)
    return outcomes


def _write_metrics(out_dir: Path, doc: dict) -> None:
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / "metrics.json").write_text(json.dumps(doc, indent=2) + "\n")
