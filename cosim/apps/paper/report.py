"""``cosim report paper``: run every paper scenario, compare with the paper, write a report.

Output folder (``--out``, default ``reports/paper/``)::

    runs/<scenario>/<variant>/recording.npz, run.json   # one folder per variant run
    speed/<variant>/                                  # the benchmark run, repeated alone
    runs/depth_sweep/<law>_depth<mm>mm/                # the surface-planning error swept
    metrics.json                                      # {scenario: {variant: {metric: value}}}
    paper.md                                          # tables, shape checks, disagreements, speed
    fig*.png                                          # analogues of the paper's figures

Every number of ours in ``paper.md`` comes from the runs this command has just made; the
paper's numbers are those of :mod:`.reference` (Sec. V of the paper, Tables I and II). A
scenario file that does not exist is reported as "not run"; one that cannot be loaded or a run
that stops on an error is reported and makes the command exit non-zero. Shape checks that fail
are findings, not errors. Ctrl-C cancels the runs not yet started and writes a report of what
finished, marked partial at its top (exit 130).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

from .checks import Check, shape_checks
from .markdown import write_paper_md
from .experiments import RunsInterrupted, ScenarioResult, run_scenarios
from .speed import run_speed_benchmark, speed_check
from .sweeps import DepthSweep, run_depth_sweep


@dataclass
class ReportOutcome:
    out_dir: Path
    paper_md: Path
    scenarios: dict[str, ScenarioResult]
    checks: list[Check]
    figures: dict[str, Path | None]
    wall_time_s: float
    errors: list[str]
    speed: Check | None = None
    depth_sweep: DepthSweep | None = None
    interrupted: bool = False  # Ctrl-C: a partial report of the runs that finished

    @property
    def exit_code(self) -> int:
        if self.interrupted:
            return 130
        ran = sum(len(s.variants) for s in self.scenarios.values())
        return 1 if self.errors or ran == 0 else 0


def report_paper(out_dir: Path, paper_dir: Path | None = None, workers: int = 2,
                 progress: bool = True, sets: list[str] | None = None) -> ReportOutcome:
    """Run, check, draw and write the whole paper report (see the module docstring)."""
    from fmus.paths import project_root

    from . import figures  # matplotlib: only after the worker processes have forked

    t0 = time.perf_counter()
    out_dir = Path(out_dir)
    paper_dir = Path(paper_dir) if paper_dir else project_root() / "scenarios" / "paper"
    out_dir.mkdir(parents=True, exist_ok=True)
    interrupted, sweep, speed = False, None, None
    try:
        results, errors = run_scenarios(paper_dir, out_dir, workers, progress, sets)
    except RunsInterrupted as e:  # Ctrl-C: report what finished, start nothing more
        results, errors, interrupted = e.results, e.errors, True
    try:
        if not interrupted:
            sweep, sweep_errors = run_depth_sweep(paper_dir, out_dir, workers, progress, sets)
            errors += sweep_errors
            speed = run_speed_benchmark(results, out_dir, sets)
    except KeyboardInterrupt:
        interrupted = True
    if speed is not None and speed["error"]:
        errors.append(f"speed benchmark run: {speed['error']}")
    checks = shape_checks(results)
    drawn, fig_notes = figures.draw_all(results, out_dir)
    wall = time.perf_counter() - t0
    paper_md = write_paper_md(out_dir, paper_dir, results, checks, drawn, fig_notes, workers,
                              wall, errors, speed, sweep, partial=interrupted)
    return ReportOutcome(out_dir, paper_md, results, checks, drawn, wall, errors,
                         speed_check(results, speed), sweep, interrupted)
