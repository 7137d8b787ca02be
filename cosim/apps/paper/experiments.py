"""Running the paper scenarios: every variant of every scenario as one :class:`cosim.studies.batch.Job`.

Writes ``OUT/runs/<scenario>/<variant>/`` (``recording.npz``, ``run.json``) and
``OUT/metrics.json`` (``{scenario: {variant: {metric: value}}}``). A scenario file that does not
exist is "not run"; one that cannot be loaded is a "load error" (and an error of the report).
"""

from __future__ import annotations

import json
import shutil
from dataclasses import dataclass, field
from pathlib import Path

from cosim.errors import CosimError

from .reference import SCENARIOS


@dataclass
class VariantResult:
    name: str
    out_dir: Path
    metrics: dict = field(default_factory=dict)
    error: str | None = None
    run: dict = field(default_factory=dict)  # run.json
    _rec: object = None

    def recording(self):
        """The run's Recording, or None if it wrote none."""
        if self._rec is None:
            from cosim.recording import Recording

            path = self.out_dir / "recording.npz"
            if not path.exists():
                return None
            self._rec = Recording.read_npz(path)
        return self._rec

    @property
    def real_time_factor(self):
        return self.run.get("real_time_factor")


@dataclass
class ScenarioResult:
    name: str
    file: Path
    status: str  # "run", "not run" (no file), "load error"
    description: str = ""
    problem: str | None = None
    metric_specs: dict = field(default_factory=dict)  # the scenario's metrics: declarations
    variants: dict[str, VariantResult] = field(default_factory=dict)
    variant_names: list = field(default_factory=list)  # to run (None: a scenario without any)
    stop_times: dict = field(default_factory=dict)  # variant -> simulated time (s)

    @property
    def ran(self) -> bool:
        return self.status == "run" and bool(self.variants)

    def metric(self, variant: str, name: str):
        v = self.variants.get(variant)
        return None if v is None else v.metrics.get(name)


def missing(sr: ScenarioResult | None) -> bool:
    """True when a scenario has no completed-or-failed run to show."""
    return sr is None or not sr.ran


def _prepare(paper_dir: Path, names, sets) -> dict[str, ScenarioResult]:
    """Load and check each scenario in this process (this also builds the FMUs once, before
    the workers start); a missing file is "not run", a broken one a "load error"."""
    from cosim.scenario import load_scenario, resolve

    results: dict[str, ScenarioResult] = {}
    for name in names:
        path = paper_dir / f"{name}.yaml"
        if not path.exists():
            results[name] = ScenarioResult(name, path, "not run",
                                           problem=f"{path.name} does not exist (yet)")
            continue
        try:
            sc = load_scenario(path, sets=sets)
            resolve(sc)
            variants = list(sc.variants) or [None]
            stop_times = {}
            for v in variants:  # a bad variant fails here, before any run
                stop_times[v] = load_scenario(path, variant=v, sets=sets).stop_time
        except CosimError as e:
            msg = "; ".join(getattr(e, "problems", None) or [str(e)])
            results[name] = ScenarioResult(name, path, "load error", problem=msg)
            continue
        results[name] = ScenarioResult(name, path, "run", description=" ".join(
            sc.description.split()), metric_specs={k: dict(v) for k, v in sc.metrics.items()},
            variant_names=variants, stop_times=stop_times)
    return results


def run_scenarios(paper_dir: Path, out_dir: Path, workers: int = 2, progress: bool = True,
                  sets: list[str] | None = None,
                  names=SCENARIOS) -> tuple[dict[str, ScenarioResult], list[str]]:
    """Run every variant of every existing paper scenario as one job each on ``workers``
    processes; write OUT/runs/<scenario>/<variant>/ and OUT/metrics.json."""
    from cosim.studies.batch import BatchInterrupted, Job, run_jobs

    results, errors = _prepare(paper_dir, names, sets), []
    runs_dir = out_dir / "runs"
    if runs_dir.exists():
        shutil.rmtree(runs_dir)  # stale runs of a scenario that no longer exists must not show
    jobs, length = [], {}
    for name, sr in results.items():
        if sr.status != "run":
            if sr.status == "load error":
                errors.append(f"{name}: cannot load {sr.file}: {sr.problem}")
            continue
        for v in sr.variant_names:
            label = f"{name}/{v or 'default'}"
            jobs.append(Job(str(sr.file), v, list(sets or []), str(runs_dir / label), label))
            length[label] = sr.stop_times.get(v, 0.0)
    # longest runs first, so that the workers finish together
    jobs.sort(key=lambda j: -length[j.label])
    interrupted = False
    try:
        done = run_jobs(jobs, workers=workers, progress=progress) if jobs else []
    except BatchInterrupted as e:  # Ctrl-C: keep what finished, then say so
        done, interrupted = e.results, True
    except Exception as e:  # a worker died (e.g. a crash inside an FMU): report, do not lose it
        errors.append(f"the worker pool failed: {type(e).__name__}: {e}")
        done = [{"label": j.label, "metrics": {}, "error": "not finished: the worker pool failed",
                 "real_time_factor": None} for j in jobs]
    for job, r in zip(jobs, done):
        name, vname = job.label.split("/", 1)
        vr = VariantResult(vname, Path(job.out_dir), r["metrics"] or {}, r["error"])
        # keep recording.npz and run.json; the CSV copy of each recording would be ~90 % of
        # the folder
        (vr.out_dir / "recording.csv").unlink(missing_ok=True)
        run_json = vr.out_dir / "run.json"
        if run_json.exists():
            vr.run = json.loads(run_json.read_text())
        results[name].variants[vname] = vr
        if vr.error:
            errors.append(f"{job.label}: {vr.error}")
    for sr in results.values():  # back to the order of the scenario file
        order = [v or "default" for v in sr.variant_names]
        sr.variants = {v: sr.variants[v] for v in order if v in sr.variants}
    doc = {n: {v: vr.metrics for v, vr in sr.variants.items()} for n, sr in results.items()
           if sr.variants}
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / "metrics.json").write_text(json.dumps(doc, indent=2) + "\n")
    if interrupted:
        raise RunsInterrupted(results, errors)
    return results, errors


class RunsInterrupted(KeyboardInterrupt):
    """Ctrl-C while the paper scenarios ran: ``results`` and ``errors`` of what finished (the
    unfinished runs say "not run: interrupted"); metrics.json is written."""

    def __init__(self, results: dict, errors: list[str]):
        super().__init__("interrupted")
        self.results, self.errors = results, errors
