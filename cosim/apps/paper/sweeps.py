"""The surface-planning error as a swept parameter: the point inspection at 0 m/s with X_d
placed ``depth`` inside the pipe, for the traditional and the proposed law.

The traditional law (eq. 3) regulates position: its force follows where X_d lies relative to
the surface. The proposed law (eqs. 21-24) has no stiffness on the force axis and should not
care. The paper's Fig. 12a does not say where its X_d was; this table shows what the
comparison depends on. Runs go through :mod:`cosim.studies.batch` like the scenarios, into
``OUT/runs/depth_sweep/<law>_depth<mm>mm/``.
"""

from __future__ import annotations

import shutil
from dataclasses import dataclass, field
from pathlib import Path

from cosim.errors import CosimError

from .reference import DEPTHS_MM, POINT_METRICS

#: the variants swept (point_inspection.yaml, 0 m/s, the documented gains)
LAWS = (("traditional", "traditional_flow0.0"), ("proposed", "proposed_flow0.0"))


@dataclass
class DepthSweep:
    scenario: Path
    depths_mm: tuple[float, ...]
    #: (law, depth_mm) -> metrics of that run ({} when it failed)
    metrics: dict[tuple[str, float], dict] = field(default_factory=dict)
    errors: dict[tuple[str, float], str] = field(default_factory=dict)

    def value(self, law: str, depth_mm: float, metric: str):
        return self.metrics.get((law, depth_mm), {}).get(metric)

    def ratio(self, depth_mm: float):
        """Traditional over proposed peak force (sensor) at one depth."""
        t = self.value("traditional", depth_mm, POINT_METRICS["peak"])
        p = self.value("proposed", depth_mm, POINT_METRICS["peak"])
        return t / p if t is not None and p else None


def run_depth_sweep(paper_dir: Path, out_dir: Path, workers: int = 2, progress: bool = False,
                    sets: list[str] | None = None,
                    depths_mm=DEPTHS_MM) -> tuple[DepthSweep | None, list[str]]:
    """Run the sweep; None (and no error) when point_inspection.yaml does not exist or lacks
    the swept variants."""
    from cosim.studies.batch import Job, run_jobs
    from cosim.scenario import load_scenario

    path = Path(paper_dir) / "point_inspection.yaml"
    if not path.exists():
        return None, []
    try:
        variants = load_scenario(path, sets=sets).variants
    except CosimError:  # the scenario's own load error is reported by the scenario runs
        return None, []
    if not all(v in variants for _, v in LAWS):
        return None, []
    folder = Path(out_dir) / "runs" / "depth_sweep"
    if folder.exists():
        shutil.rmtree(folder)
    jobs, keys = [], []
    for law, variant in LAWS:
        for d in depths_mm:
            label = f"depth_sweep/{law}_depth{d:g}mm"
            jobs.append(Job(str(path), variant, [*(sets or []), f"task.depth={d / 1000.0:g}"],
                            str(folder / f"{law}_depth{d:g}mm"), label))
            keys.append((law, float(d)))
    sweep, errors = DepthSweep(path, tuple(float(d) for d in depths_mm)), []
    try:
        done = run_jobs(jobs, workers=workers, progress=progress)
    except Exception as e:  # a worker died: report it, keep the rest of the report
        return sweep, [f"depth sweep: the worker pool failed: {type(e).__name__}: {e}"]
    for job, key, r in zip(jobs, keys, done):
        (Path(job.out_dir) / "recording.csv").unlink(missing_ok=True)
        sweep.metrics[key] = r["metrics"] or {}
        if r["error"]:
            sweep.errors[key] = r["error"]
            errors.append(f"{job.label}: {r['error']}")
    return sweep, errors
