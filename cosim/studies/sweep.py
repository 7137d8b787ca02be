"""Parameter sweeps: the points of a sampler (:mod:`.samplers`) run on Dask (:mod:`.executor`)
and stored as they finish (:mod:`.store`).

``cosim sweep SCENARIO --grid ctrl.kp=100,200,400 --grid ctrl.kd=10,20`` runs the Cartesian
product; ``--vary K=DIST --samples N --sampler random|lhs --seed S`` runs N seeded draws (at
every grid point, if both are given). The study folder (``--out``; by default one named after
the scenario and a hash of the command, so the same command finds it again) holds
``runs.sqlite`` (one row per finished run), ``sweep.csv`` and the plots exported from it, and
``pointNNNN/`` (``run.json``, ``recording.npz``) per point unless ``--no-recordings``.
Running the same command again runs only what is not in the store.
"""

from __future__ import annotations

import hashlib
import json
import sys
from dataclasses import dataclass, field
from pathlib import Path

from ..errors import InfrastructureError
from .executor import NOT_RUN, Executor
from .identity import claim, identity, lock, unlock, write_plan
from .prepare import check_points, prepare
from .rates import wilson_interval
from .worker_run import package_version, write_files
from .store import RunRow, Store

STUDY = "sweep"


@dataclass
class SweepResult:
    out_dir: Path
    param_names: list[str]
    rows: list[tuple[str, dict, RunRow | None]]  # label, point, stored row
    skipped: int = 0  # runs found in the store, not run again
    interrupted: bool = False
    not_run: list[dict] = field(default_factory=list)  # what the machinery did not finish
    plots: list[Path] = field(default_factory=list)

    @property
    def failed(self) -> list:
        return [r for _, _, r in self.rows if r is None or r.status != "ok"]


def default_folder_name(scenario: str, variant, sets, options: dict) -> str:
    """<scenario>-sweep-<hash of the command>: the same command finds its store again."""
    doc = json.dumps({"scenario": str(Path(scenario).resolve()), "variant": variant,
                      "sets": list(sets or []), **options}, sort_keys=True, default=str)
    return hashlib.sha256(doc.encode()).hexdigest()[:10]


def keep_stored_labels(specs: list, store: Store) -> None:
    """A point already in the store keeps its stored label; a new point whose label a stored
    run already has gets the next free number of its prefix (``pointNNNN``, ``group/pointNNNN``),
    so that extending a grid never overwrites a recording or names two rows alike."""
    stored = {r.key: r.label for r in store.rows()}
    used = set(stored.values())
    next_free: dict[str, int] = {}
    for s in specs:
        if s.key in stored:
            s.label = stored[s.key]
    used |= {s.label for s in specs if s.key in stored}
    for s in specs:
        if s.key in stored or s.label not in used:
            used.add(s.label)
            continue
        prefix = s.label[:-4]  # '<group>/point' or 'point' before the 4 digits
        n = next_free.get(prefix, 0)
        while f"{prefix}{n:04d}" in used:
            n += 1
        s.label = f"{prefix}{n:04d}"
        next_free[prefix] = n + 1
        used.add(s.label)


def store_result(store: Store, result: dict, spec, position: int, study: str,
                 out_dir: Path | None) -> RunRow:
    """Write one finished run: its files (if kept) and its row, at once."""
    if out_dir is not None and result.get("files"):
        write_files(out_dir / result["label"], result["files"])
    row = RunRow(key=spec.key, study=study, label=spec.label, position=position,
                 variant=spec.scenario.variant, sets=spec.sets, params=spec.params,
                 metrics=result.get("metrics"), status=result["status"],
                 error=result.get("error"), ended_by=result.get("ended_by"),
                 wall_time_s=result.get("wall_time_s"), loop_time_s=result.get("loop_time_s"),
                 real_time_factor=result.get("real_time_factor"), worker=result.get("worker"),
                 version=package_version())
    store.put(row)
    return row


def sweep(scenario, points: list[dict], out_dir: Path, variant: str | None = None,
          sets: list[str] | None = None, workers: int | None = None,
          scheduler: str | None = None, progress: bool = True, stop: str | None = None,
          keep_recordings: bool = True, plot: bool = True,
          groups: dict[str, list[str]] | None = None, force: bool = False,
          kind: str = "sweep", origins: dict[str, str] | None = None) -> SweepResult:
    """Run every point not yet in the store of ``out_dir``; export sweep.csv (and plots).
    ``groups`` (name -> extra --set values) runs every point once per group (labels
    ``<group>/pointNNNN``, a ``group`` column). A folder holding another problem's study is
    refused unless ``force`` moves it aside (:mod:`.identity`); points already stored keep
    their labels, new ones get labels no stored run has."""
    prep = prepare(scenario, variant, sets)
    for extra in (groups or {}).values():
        check_points(prep, [], extra_sets=extra, origins=origins)
    check_points(prep, points, stop=stop)
    param_names = list(dict.fromkeys(k for p in points for k in p))
    if groups:
        param_names = ["group"] + param_names
        specs = []
        for g, extra in groups.items():
            for i, p in enumerate(points):
                s = prep.spec(f"{g}/point{i:04d}", p, extra_sets=extra, stop=stop,
                              keep_files=keep_recordings)
                s.params = {"group": g, **p}
                specs.append(s)
    else:
        specs = [prep.spec(f"point{i:04d}", p, stop=stop, keep_files=keep_recordings)
                 for i, p in enumerate(points)]
    out_dir = Path(out_dir)
    lock(out_dir)
    try:
        claim(out_dir, identity(kind, prep, stop), force)
        return _run_sweep(specs, prep, out_dir, param_names, workers, scheduler, progress,
                          keep_recordings, plot)
    finally:
        unlock(out_dir)


def _run_sweep(specs: list, prep, out_dir: Path, param_names: list[str], workers, scheduler,
               progress: bool, keep_recordings: bool, plot: bool) -> SweepResult:
    first: dict[str, tuple[int, object]] = {}
    for i, s in enumerate(specs):  # a point drawn twice is run once
        first.setdefault(s.key, (i, s))
    store = Store(out_dir)
    keep_stored_labels(specs, store)
    done = store.done_keys()
    todo = [s for _, s in first.values() if s.key not in done]
    result = SweepResult(out_dir, param_names, [], skipped=len(first) - len(todo))
    write_plan(out_dir, runs=len(first))

    def keep(r: dict) -> None:
        if r["status"] == NOT_RUN:  # not the model's result: run again on resume
            result.not_run.append(r)
            return
        store_result(store, r, first[r["key"]][1], first[r["key"]][0], STUDY,
                     out_dir if keep_recordings else None)

    try:
        if todo:
            if progress:
                print(f"{len(todo)} runs to go ({result.skipped} already stored); starting the "
                      "cluster", file=sys.stderr, flush=True)
            with Executor(scheduler, workers, announce=progress) as ex:
                ex.run(todo, prep.fmu_files, keep, progress=progress)
    except KeyboardInterrupt:
        result.interrupted = True
        raise
    finally:
        entries = [(s.label, s.key, s.params) for s in specs]
        stored = store.export_csv(out_dir / "sweep.csv", entries, param_names)
        result.rows = [(label, s.params, r) for (label, r), s in zip(stored, specs)]
        if plot and not result.interrupted:
            from .plots import sweep_plots

            result.plots = sweep_plots(out_dir, param_names, result.rows)
        store.close()
    if result.not_run:
        raise InfrastructureError(
            f"{len(result.not_run)} of {len(todo)} runs were not finished by the cluster "
            f"({result.not_run[0]['error']}); the {len(todo) - len(result.not_run)} finished "
            f"ones are stored in {out_dir}: run the same command to run the rest")
    return result


def campaign(spec, out_dir: Path, workers: int | None = None, scheduler: str | None = None,
             progress: bool = True, force: bool = False) -> tuple[SweepResult, dict]:
    """A campaign study file (``cosim sweep --study``): its samples once per group, then the
    pass rate of each group (``pass``) and campaign.md with histograms per group."""
    from . import samplers
    from .expressions import Expression

    from ..scenario import load_scenario
    from .spec import check_metric_names

    vary = [(k, samplers.parse_distribution(v, f"vary.{k}")) for k, v in spec.vary]
    check_metric_names(spec, set(load_scenario(spec.scenario, variant=spec.variant).metrics))
    points = samplers.points(spec.grid, vary, spec.samples, spec.sampler, spec.seed)
    res = sweep(spec.scenario, points, out_dir, spec.variant, spec.sets,
                workers or spec.workers, scheduler, progress, spec.stop, spec.keep_recordings,
                plot=False, groups=spec.groups, force=force, kind="campaign",
                origins=spec.origins)
    passes = Expression(spec.passes, "pass") if spec.passes else None
    summary = {}
    for g in spec.groups:
        # final runs only: a run the machinery did not finish is not in the store (None here)
        rows = [r for _, p, r in res.rows if p.get("group") == g and r is not None]
        ok = [r for r in rows if r.status == "ok"]
        n_pass = 0
        if passes is not None:
            for r in ok:
                env = {n: (r.metrics or {}).get(n) for n in passes.names}
                if all(isinstance(v, (int, float)) for v in env.values()) and \
                        bool(passes.evaluate(env)):
                    n_pass += 1
        summary[g] = {"runs": len(rows), "ok": len(ok),
                      "stopped": sum(1 for r in rows if r.status == "stopped"),
                      "failed": sum(1 for r in rows if r.status == "failed"),
                      "passed": n_pass if passes else None,
                      "pass_rate": n_pass / len(rows) if passes and rows else None,
                      "pass_interval_95": list(wilson_interval(n_pass, len(rows)))
                      if passes and rows else None}
    _campaign_md(spec, out_dir, res, summary)
    return res, summary


def rate_text(group: dict) -> str:
    """'40.0 % (29.3-51.7 %)' of a campaign group's summary, '-' without a pass rule."""
    pr, ci = group["pass_rate"], group.get("pass_interval_95")
    if pr is None:
        return "-"
    return f"{100 * pr:.1f} % ({100 * ci[0]:.1f}-{100 * ci[1]:.1f} %)"


def _campaign_md(spec, out_dir: Path, res: SweepResult, summary: dict) -> None:
    from .plots import histograms, scalar_metrics

    metrics = scalar_metrics(res.rows)[:6]
    groups = {g: [r for _, p, r in res.rows if r is not None and p.get("group") == g]
              for g in spec.groups}
    h = histograms(out_dir / "campaign_histograms.png", groups, metrics)
    lines = [f"# Campaign: {Path(spec.file).name}", "",
             f"Scenario `{Path(spec.scenario).name}`" + (f", variant `{spec.variant}`"
                                                        if spec.variant else "") +
             f": {spec.samples or 1} sample(s) ({spec.sampler}, seed {spec.seed}) of " +
             (", ".join(f"`{k}` ~ {v}" for k, v in spec.vary) or "no distribution") +
             (", grid " + ", ".join(f"`{k}`" for k, _ in spec.grid) if spec.grid else "") +
             f", once per group ({', '.join(spec.groups)}).", "",
             f"Pass: `{spec.passes}`." if spec.passes else "No pass condition given.", "",
             "| group | runs | ok | stopped | failed | passed | pass rate (95 % Wilson interval) |",
             "| --- | --- | --- | --- | --- | --- | --- |"]
    for g, s in summary.items():
        lines.append(f"| {g} | {s['runs']} | {s['ok']} | {s['stopped']} | {s['failed']} | "
                     f"{'-' if s['passed'] is None else s['passed']} | {rate_text(s)} |")
    lines += ["", "Every run: `sweep.csv` (and `runs.sqlite`)."]
    if h:
        lines += ["", f"![metrics per group]({h.name})"]
    (out_dir / "campaign.md").write_text("\n".join(lines) + "\n")
