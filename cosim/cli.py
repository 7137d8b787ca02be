"""The ``cosim`` command (``cosim COMMAND --help`` for the options of each)::

    cosim build [NAME ...]             build the project's FMUs into build/fmus (cached)
    cosim run SCENARIO                 run a scenario: all its variants, or one
    cosim validate SCENARIO            check a scenario against its FMUs without running it
    cosim export SCENARIO --ssp F      write a scenario as an SSP 1.0 package
    cosim info FMU                     an FMU's variables (causality, units, dependencies, items)
    cosim sweep SCENARIO --grid ...    a grid or samples of parameter values, on Dask
    cosim tune STUDY                   tune gains (Optuna on Dask), validate, write tune.md
    cosim analyze SCENARIO             linearised loops: stability and margins before running
    cosim calibrate                    identify the F/T tool parameters gamma in co-simulation
    cosim report paper                 run the paper's experiments and write the report
    cosim hil run|serve|netem          hardware-in-the-loop: the bench, the DCP slave emulator, the fault relay

Errors are one line each on stderr with a non-zero exit code and no traceback
(``COSIM_DEBUG=1`` shows tracebacks for developers).
"""

from __future__ import annotations

import argparse
import logging
import os
import re
import signal
import sys
from pathlib import Path

from .errors import CosimError, InfrastructureError, ScenarioError, UsageError


def _cmd_build(args) -> int:
    from . import registry

    names = args.names or registry.available()
    if names == ["hil"] and args.dcpx:  # a HIL FMU for any DCP slave
        from hardware import dcpx
        from hardware.hil.build import build_for
        from hardware.hil.interface import HilInterfaceError

        try:
            path, rebuilt = build_for(Path(args.dcpx), args.name, force=args.force)
        except (dcpx.DcpxError, HilInterfaceError) as e:
            raise CosimError(str(e)) from None
        print(f"{'built ' if rebuilt else 'cached'} {path}")
        return 0
    if args.dcpx or args.name:
        raise CosimError("--dcpx and --name build a HIL FMU: cosim build hil --dcpx FILE "
                         "[--name NAME] (the plant's is cosim build hil_plant)")
    if names == ["hil"]:
        names = ["hil_plant"]
    for n in names:
        if n not in registry.PROJECT_FMUS:
            from .scenario import suggest

            raise CosimError(f"unknown FMU {n!r}{suggest(n, registry.PROJECT_FMUS)}; project "
                             f"FMUs: {', '.join(registry.names())}")
    for n in names:
        path, rebuilt = registry.build(n, force=args.force)
        print(f"{'built ' if rebuilt else 'cached'} {path}")
    return 0


def _fmt(x) -> str:
    if x is None:
        return "null"
    if isinstance(x, list):
        return "[" + ", ".join(_fmt(v) for v in x) + "]"
    if isinstance(x, float):
        return f"{x:.6g}"
    return str(x)


def _print_table(rows) -> None:
    """Columns padded to their widest cell, a rule under the header row, and what a null means
    when one is shown."""
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
    for j, r in enumerate(rows):
        print("  ".join(c.ljust(w) for c, w in zip(r, widths)))
        if j == 0:
            print("  ".join("-" * w for w in widths))
    if any(re.search(r"\bnull\b", c) for r in rows[1:] for c in r):
        print("null: no value (a settle time never reached, an empty metric window, or a run "
              "that did not finish)")


def _print_summary(outcomes, scenario=None) -> None:
    """The metrics table; then, when the scenario says what its runs should give (expect:),
    one verdict line per run, and what each column is (the metrics' descriptions)."""
    from .expectations import judge, line

    rows = []
    for o in outcomes:
        label = o.variant or "-"
        rt = o.stats.as_dict()["real_time_factor"]
        rows.append((label, o.metrics, rt, o.stats.error))
    names = sorted({k for _, m, _, _ in rows for k in m})
    header = ["variant", *names, "x real time"]
    table = [header] + [[label, *[_fmt(m.get(k)) for k in names], _fmt(rt)]
                        for label, m, rt, _ in rows]
    _print_table(table)
    if scenario is None:
        return
    if scenario.expect:
        print("\nagainst the targets (the scenario's expect:):")
        width = max(len(r[0]) for r in rows)
        for o in outcomes:
            text = line(judge(scenario, o.variant, o.metrics)) or "no target given"
            if o.stats.error:
                text = f"did not finish: {o.stats.error}"
            print(f"  {(o.variant or '-'):<{width}}  {text}")
    described = [(n, scenario.metrics[n]["description"]) for n in names
                 if "description" in scenario.metrics.get(n, {})]
    if described:
        print("\ncolumns:")
        width = max(len(n) for n, _ in described)
        for n, d in described:
            print(f"  {n:<{width}}  {d}")


def _cmd_run(args) -> int:
    """Exit 0: every run finished; 1: some run failed (the others still ran); 2: a scenario
    or --out problem, before anything ran; 130: Ctrl-C, 143: SIGTERM (the interrupted run is
    written)."""
    from .runner import RunInterrupted, run_file

    signum = None
    try:
        outcomes = run_file(args.scenario, variant=args.variant, sets=args.set,
                            out_dir=Path(args.out) if args.out else None,
                            progress=not args.no_progress, force=args.force)
    except RunInterrupted as e:
        outcomes, signum = e.outcomes, e.signum
    from .runner import base_twin
    from .scenario import load_scenario

    try:
        scenario = load_scenario(args.scenario, sets=args.set)
    except CosimError:  # an SSP package read once already: the table alone
        scenario = None
    _print_summary(outcomes, scenario)
    twin = None if args.variant or scenario is None else base_twin(args.scenario, args.set)
    if twin:
        print(f"(the scenario as written is variant {twin}: run once, not also as base)")
    out = outcomes[0].out_dir if len(outcomes) == 1 and not outcomes[0].variant \
        else outcomes[0].out_dir.parent
    print(f"results: {out}")
    failed = [o for o in outcomes if o.stats.error]
    for o in failed:
        label = f"{o.variant}: " if o.variant else ""
        print(f"error: {label}{o.stats.error} (results up to t = {o.stats.sim_time_s:g} s "
              f"written to {o.out_dir})", file=sys.stderr)
    if outcomes[-1].interrupted:
        o = outcomes[-1]
        print(f"interrupted at t = {o.stats.sim_time_s:g} s; what was recorded is written to "
              f"{o.out_dir}", file=sys.stderr)
        return 128 + int(signum or signal.SIGINT)
    return 1 if failed else 0


def _cmd_validate(args) -> int:
    from .runner import resolve_all, variants_to_run
    from .scenario.graph import feedthrough_order

    variants = variants_to_run(args.scenario, args.variant, args.set)
    for v, resolved in zip(variants, resolve_all(args.scenario, variants, args.set)):
        sc = resolved.scenario
        order = feedthrough_order(resolved) if sc.algorithm == "gauss-seidel" \
            else list(resolved.models)
        label = f" variant {v}" if v else ""
        print(f"{args.scenario}{label}: OK ({len(resolved.models)} components, "
              f"{len(resolved.connections)} scalar connections, order {' -> '.join(order)})")
    return 0


def _cmd_export(args) -> int:
    from .outputs import check_out_file
    from .scenario import load_scenario, resolve
    from .scenario.ssp import export_ssp

    out = check_out_file(args.ssp, option="--ssp")
    if out.exists():
        if not _is_ssp(out):
            raise UsageError(f"--ssp {out}: exists and is not an SSP package; refusing to "
                             "overwrite it (give another file name)")
        if not args.force:
            raise UsageError(f"--ssp {out}: exists; give --force to overwrite it")
    resolved = resolve(load_scenario(args.scenario, variant=args.variant, sets=args.set))
    export_ssp(resolved, out)
    sc = resolved.scenario
    print(f"written: {out} (SSP 1.0: {len(sc.components)} components, "
          f"{len(resolved.connections)} connections, stop time {sc.stop_time:g} s"
          f"{f', variant {sc.variant}' if sc.variant else ''})")
    return 0


def _is_ssp(path: Path) -> bool:
    import zipfile

    try:
        with zipfile.ZipFile(path) as z:
            return "SystemStructure.ssd" in z.namelist()
    except (zipfile.BadZipFile, OSError):
        return False


def _cmd_info(args) -> int:
    from cosim import registry

    from .fmu_instance import ModelInfo

    target = args.fmu
    path = Path(target)
    if not path.exists() and target in registry.PROJECT_FMUS:
        path, _ = registry.build(target)
    info = ModelInfo(path)
    md = info.md
    print(f"{md.modelName}  (FMI {md.fmiVersion} Co-Simulation, {path})")
    if md.description:
        print(f"  {md.description}")
    can = "yes" if info.can_get_set_state else "no"
    print(f"  GUID {md.guid}; get/set FMU state: {can}")
    rows = [("name", "causality", "type", "unit", "start", "depends on", "description")]
    for n, v in info.variables.items():
        deps = ""
        if v.causality == "output":
            d = info.dependencies.get(n, [])
            deps = ", ".join(d) if d else "-"
        start = "" if v.start is None else str(v.start)
        if v.enumeration and v.start is not None:  # the item's name, as a scenario writes it
            start = v.item_name(int(v.start)) or start
        rows.append((n, v.causality, v.enumeration or v.type, v.unit or "", start, deps,
                     v.description))
    widths = [min(40, max(len(r[i]) for r in rows)) for i in range(len(rows[0]) - 1)]
    for r in rows:
        print("  " + "  ".join(c.ljust(w) for c, w in zip(r[:-1], widths)) + "  " + r[-1])
    enums = [t for t in md.typeDefinitions if t.type == "Enumeration"]
    if enums:
        print("  enumerations (a scenario gives the item name or its value):")
    for t in enums:
        print(f"    {t.name}" + (f": {t.description}" if t.description else ""))
        width = max(len(item.name) for item in t.items)
        for item in t.items:
            print(f"      {item.name.ljust(width)} = {item.value}"
                  + (f"  {item.description}" if item.description else ""))
    return 0


def _cmd_sweep(args) -> int:
    from .scenario import load_scenario
    from .studies import samplers
    from .studies.errors import InputError
    from .studies.sweep import default_folder_name, sweep

    if args.study:
        return _sweep_campaign(args)
    if not args.scenario:
        raise InputError("sweep: give a scenario file (or --study FILE)")
    grid = samplers.parse_grid(args.grid)
    vary = samplers.parse_vary(args.vary)
    if not grid and not vary:
        raise InputError("sweep: give at least one --grid component.variable=v1,v2,... or "
                         "--vary component.variable=DIST(...) with --samples N")
    if args.workers is not None and args.workers < 1:
        raise InputError(f"--workers {args.workers}: expected a whole number >= 1")
    if vary and args.samples is None:
        raise InputError("--vary needs --samples N (N >= 1)")
    points = samplers.points(grid, vary, args.samples, args.sampler, args.seed)
    name = load_scenario(args.scenario, variant=args.variant).name
    if args.out:
        out = Path(args.out)
    else:
        from fmus.paths import project_root

        tag = default_folder_name(args.scenario, args.variant, args.set, {
            "grid": args.grid, "vary": args.vary, "samples": args.samples,
            "sampler": args.sampler, "seed": args.seed, "stop": args.stop})
        out = project_root() / "results" / f"{name}-sweep-{tag}"
    if out.exists() and not out.is_dir():
        raise InputError(f"--out {out}: is a file; expected a folder")
    try:
        res = sweep(args.scenario, points, out, variant=args.variant, sets=args.set,
                    workers=args.workers, scheduler=args.scheduler,
                    progress=not args.no_progress, stop=args.stop,
                    keep_recordings=not args.no_recordings, force=args.force)
    except KeyboardInterrupt:
        print(f"interrupted: finished runs kept in {out} (runs.sqlite, sweep.csv); run the "
              "same command to go on", file=sys.stderr)
        raise
    keys = res.param_names
    names = [m for m in sorted({m for _, _, r in res.rows if r for m in (r.metrics or {})})]
    table = [["point", *keys, *names, "status"]]
    for label, pt, r in res.rows:
        table.append([label, *[_fmt(pt.get(k)) for k in keys],
                      *[_fmt((r.metrics or {}).get(m)) if r else "" for m in names],
                      r.status if r else "not run"])
    if len(table) <= 41:
        widths = [max(len(row[i]) for row in table) for i in range(len(table[0]))]
        for j, row in enumerate(table):
            print("  ".join(c.ljust(w) for c, w in zip(row, widths)))
            if j == 0:
                print("  ".join("-" * w for w in widths))
    ok = sum(1 for _, _, r in res.rows if r and r.status == "ok")
    print(f"{len(res.rows)} runs: {ok} ok, {len(res.rows) - ok} failed or stopped"
          + (f" ({res.skipped} found in the store, not run again)" if res.skipped else ""))
    for label, _, r in res.rows:
        if r and r.error:
            print(f"error: {label}: {r.error}", file=sys.stderr)
    print(f"results: {out} (sweep.csv, runs.sqlite"
          + "".join(f", {p.name}" for p in res.plots) + ")")
    return 1 if res.failed else 0


def _sweep_campaign(args) -> int:
    from .studies import spec as study_spec
    from .studies.errors import InputError
    from .studies.sweep import campaign, rate_text

    if args.scenario or args.grid or args.vary:
        raise InputError("sweep --study FILE: the file gives the scenario, grid and samples "
                         "(no SCENARIO, --grid or --vary with it)")
    if args.workers is not None and args.workers < 1:
        raise InputError(f"--workers {args.workers}: expected a whole number >= 1")
    sp = study_spec.load_campaign(args.study)
    if args.out:
        out = Path(args.out)
    else:
        import hashlib

        from fmus.paths import project_root

        tag = hashlib.sha256(Path(args.study).read_bytes()).hexdigest()[:10]
        out = project_root() / "results" / f"{Path(args.study).stem}-campaign-{tag}"
    try:
        res, summary = campaign(sp, out, args.workers, args.scheduler, not args.no_progress,
                                force=args.force)
    except KeyboardInterrupt:
        print(f"interrupted: finished runs kept in {out}; run the same command to go on",
              file=sys.stderr)
        raise
    for g, s in summary.items():
        print(f"{g}: {s['runs']} runs, {s['ok']} ok, {s['stopped']} stopped, {s['failed']} "
              "failed" + ("" if s["pass_rate"] is None else f", pass rate {rate_text(s)}"))
    print(f"results: {out} (campaign.md, sweep.csv, runs.sqlite)"
          + (f"; {res.skipped} runs found in the store" if res.skipped else ""))
    return 0 if not any(s["failed"] for s in summary.values()) else 1


def _cmd_tune(args) -> int:
    from .studies import spec as study_spec
    from .studies.errors import InputError
    from .studies.tune import default_folder, tune

    if args.workers is not None and args.workers < 1:
        raise InputError(f"--workers {args.workers}: expected a whole number >= 1")
    if args.trials is not None and args.trials < 1:
        raise InputError(f"--trials {args.trials}: expected a whole number >= 1")
    sp = study_spec.load_tune(args.study)
    out = Path(args.out) if args.out else default_folder(sp)
    if out.exists() and not out.is_dir():
        raise InputError(f"--out {out}: is a file; expected a folder")
    try:
        res = tune(sp, out, trials=args.trials, workers=args.workers, scheduler=args.scheduler,
                   sampler=args.sampler, progress=not args.no_progress,
                   validate=not args.no_validation, force=args.force)
    except KeyboardInterrupt:
        print(f"interrupted: the study and the finished runs are kept in {out}; run the same "
              "command to go on", file=sys.stderr)
        raise
    print(f"{res.n_trials} trials: {res.n_complete} complete, {res.n_failed} failed, "
          f"{res.n_rejected} rejected by the loop pre-check before simulating"
          + (f" ({res.n_interrupted} interrupted ones asked again, not counted)"
             if res.n_interrupted else ""))
    if res.best:
        b = res.best
        print(f"best: trial {b['number']}, training score {_fmt(b['score'])}"
              + ("" if b["feasible"] else " (violates a constraint: no trial met all)"))
        for k, v in b["values"].items():
            print(f"  {k} = {_fmt(v)}")
    for name, v in res.validation.items():
        pr = v["pass_rate"]
        print(f"validation ({name}): score {_fmt(v['score'])}"
              + ("" if pr is None else f", pass rate {100 * pr:.0f} %")
              + (f", failed: {v['failed']}" if v["failed"] else ""))
    print(f"report: {res.report}" + (f"; best gains: {', '.join(str(f) for f in res.files)}"
                                     if res.files else ""))
    return 0 if res.best else 1


def _cmd_analyze(args) -> int:
    import json
    import warnings

    from controllers import analysis

    from .scenario import load_scenario, resolve

    if args.st_amplitude <= 0:
        from .studies.errors import InputError

        raise InputError(f"--st-amplitude {args.st_amplitude}: expected a positive number "
                         "(rad/s)")
    with warnings.catch_warnings():  # python-control's numerical notes are not the user's
        warnings.simplefilter("ignore")
        resolved = resolve(load_scenario(args.scenario, variant=args.variant, sets=args.set))
        try:
            res = analysis.analyze_resolved(resolved, st_amplitude=args.st_amplitude)
        except analysis.AnalysisError as e:
            raise CosimError(str(e)) from None
        for line in analysis.summary_lines(res):
            print(line)
        ok, why = res.ok(args.pm_limit)
        print(f"pre-check (phase margin >= {args.pm_limit:g} deg): "
              f"{'PASS' if ok else 'REJECT'}: {why}")
        if args.out:
            out = Path(args.out)
            files = analysis.plots(res, out)
            (out / "analysis.json").write_text(json.dumps(analysis.as_dict(res), indent=2)
                                               + "\n")
            print(f"written: {', '.join(str(f) for f in files)}, {out / 'analysis.json'}")
    return 0


def _cmd_calibrate(args) -> int:
    from .apps.paper.calibration import calibrate
    from .outputs import check_out_file

    check_out_file(args.out)
    poses = None
    if args.poses:
        from .scenario import yamlpos

        try:
            poses = [list(map(float, p)) for p in yamlpos.load(args.poses)]
        except (yamlpos.YamlError, OSError, TypeError, ValueError) as e:
            raise CosimError(f"--poses {args.poses}: expected a YAML list of 6-angle lists "
                             f"(rad): {e}") from None
    run = calibrate(Path(args.out), poses=poses, hold=args.hold, settle=args.settle,
                    flow_speed=args.flow, sets=args.set)
    print(f"gamma = [{', '.join(f'{g:.6g}' for g in run.gamma)}]")
    print(f"fit residual RMS: {run.residual_force_N:.3g} N, {run.residual_torque_Nm:.3g} N.m; "
          f"regressor condition {run.condition:.3g}")
    print(f"written: {run.parameter_file} (co-simulation: {run.scenario_file})")
    return 0


def _cmd_report(args) -> int:
    from .apps.paper.report import report_paper
    from .outputs import check_out_dir

    check_out_dir(args.out)
    rep = report_paper(Path(args.out), workers=args.workers, progress=not args.no_progress)
    for c in rep.checks + ([rep.speed] if rep.speed else []):
        print(f"{c.verdict:8s} {c.requirement}: {c.detail}")
    for e in rep.errors:
        print(f"error: {e}", file=sys.stderr)
    if rep.interrupted:
        print(f"interrupted: partial report of the runs that finished: {rep.paper_md}",
              file=sys.stderr)
    print(f"report: {rep.paper_md} ({rep.wall_time_s:.1f} s)")
    return rep.exit_code


def _cmd_hil_run(args) -> int:
    from .apps.hil.bench import (DEFAULT_MASTER_RT_PRIORITY, DEFAULT_RT_PRIORITY,
                                 BenchInterrupted, BenchOptions, run_bench)

    if args.faults and (args.faults_up or args.faults_down):
        raise CosimError("--faults is both ways; with --faults-up/--faults-down give each way")
    opts = BenchOptions(
        Path(args.scenario), variant=args.variant, sets=args.set,
        out=Path(args.out) if args.out else None,
        faults_up=args.faults or args.faults_up, faults_down=args.faults or args.faults_down,
        seed=args.seed, endpoint=args.endpoint, serve=args.serve, port=args.port,
        mode=args.mode, hold=args.hold,
        rt_priority=DEFAULT_RT_PRIORITY if args.rt_priority is None else args.rt_priority,
        master_rt_priority=DEFAULT_MASTER_RT_PRIORITY if args.master_rt_priority is None
        else args.master_rt_priority, spin_us=args.spin_us,
        mlock=not args.no_mlock, cpu=args.cpu, progress=not args.no_progress,
        key_file=Path(args.key_file) if args.key_file else None)
    signum = None
    try:
        outcomes = run_bench(opts)
    except BenchInterrupted as e:  # its results, and those before it, are written
        outcomes, signum = e.outcomes, e.signum
    rows = [("variant", "RTT p99", "jitter p99", "lateness p99", "misses", "lost up/down",
             "metrics")]
    us = (lambda s: "-" if not s else f"{s['p99'] * 1e6:.0f} us")
    for o in outcomes:
        r = o.report
        lost = "/".join(str(r["losses"].get(d, {}).get("lost", "-")) for d in ("up", "down"))
        mets = o.run.metrics if o.run is not None else {}
        rows.append((o.variant or "-", us(r["rtt_s"]), us(r["jitter_s"]), us(r["lateness_s"]),
                     str(r["deadline_misses"]["steps"]), lost,
                     ", ".join(f"{k} {_fmt(v)}" for k, v in sorted(mets.items()))))
    _print_table(rows)
    out = outcomes[0].out_dir if len(outcomes) == 1 and not outcomes[0].variant \
        else outcomes[0].out_dir.parent
    print(f"results: {out} (hil.json, hil.png)")
    for o in outcomes:
        if o.report.get("host_warning"):
            print(f"warning: {o.variant + ': ' if o.variant else ''}{o.report['host_warning']}",
                  file=sys.stderr)
    if signum is not None:
        o = outcomes[-1]
        print(f"interrupted at t = {o.report.get('sim_time_s') or 0:g} s; what was recorded is "
              f"written to {o.out_dir}", file=sys.stderr)
        return 128 + int(signum)
    failed = [o for o in outcomes if o.error]
    for o in failed:
        print(f"error: {o.error} (results so far in {o.out_dir})", file=sys.stderr)
    return 1 if failed else 0


def _cmd_status(args) -> int:
    from .studies.status import watch

    if args.every <= 0:
        raise UsageError(f"--every {args.every}: expected seconds > 0")
    return watch(Path(args.folder), every=args.every, once=not args.follow,
                 out=lambda line: print(line, flush=True))


def _cmd_replay(args) -> int:
    from .apps.replay.render import animation, load_run, still

    if args.mcap:
        from .apps.replay.mcap_export import write_mcap

        if not (Path(args.run) / "recording.npz").is_file():
            raise UsageError(f"{args.run}: no recording.npz (expected a run's folder)")
        counts = write_mcap(Path(args.run), Path(args.mcap))
        print(f"written: {args.mcap} ({len(counts)} topics, "
              f"{sum(counts.values())} messages; open it in Foxglove)")
        return 0
    run = load_run(Path(args.run))
    at = None
    if args.at:
        try:
            at = [float(x) for x in args.at.split(",") if x.strip()]
        except ValueError:
            raise UsageError(f"--at {args.at}: expected times in s, e.g. 2.4,2.6,3.0") from None
    if args.fps <= 0 or args.speed <= 0:
        raise UsageError("--fps and --speed must be > 0")
    out = Path(args.out) if args.out else run.folder / ("replay.gif" if args.gif else "replay.png")
    if args.gif or out.suffix.lower() == ".gif":
        animation(run, out, fps=args.fps, speed=args.speed, start=args.start, stop=args.stop)
    else:
        still(run, out, at)
    print(f"written: {out}")
    return 0


def _add_cluster_arguments(p: argparse.ArgumentParser) -> None:
    """Where a study's runs execute (cosim/studies/executor.py): the same for sweep and tune."""
    p.add_argument("--workers", type=int, default=None,
                   help="worker processes of the embedded cluster (default: all cores)")
    p.add_argument("--scheduler", metavar="tcp://HOST:8786",
                   help="run on this Dask cluster instead of an embedded one")


def make_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="cosim", description="FMI 2.0 co-simulation of an "
                                "underwater manipulator under robust admittance control")
    p.add_argument("-v", "--verbose", action="store_true", help="log FMU messages (INFO)")
    sub = p.add_subparsers(dest="command", required=True)

    b = sub.add_parser("build", help="build the project's FMUs into build/fmus (cached)")
    b.add_argument("names", nargs="*", help="FMUs to build (default: all)")
    b.add_argument("--force", action="store_true", help="rebuild even if unchanged")
    b.add_argument("--dcpx", help="with the name hil: build a HIL FMU for the DCP slave this "
                   ".dcpx describes")
    b.add_argument("--name", help="with --dcpx: the HIL FMU's name (default hil_<slave name>)")
    b.set_defaults(func=_cmd_build)

    r = sub.add_parser("run", help="run a scenario (as written and all its variants, or one)")
    r.add_argument("scenario", help="scenario YAML file or SSP 1.0 package (.ssp)")
    r.add_argument("--variant", help="run only this variant ('base': the scenario as written)")
    r.add_argument("--set", action="append", default=[], metavar="COMP.VAR=VALUE",
                   help="override a parameter or input value (repeatable)")
    r.add_argument("--out", help="output folder (default: results/<name>-<time>)")
    r.add_argument("--force", action="store_true",
                   help="write into an --out that holds another scenario's results")
    r.add_argument("--no-progress", action="store_true", help="no progress bar")
    r.set_defaults(func=_cmd_run)

    v = sub.add_parser("validate", help="check a scenario against its FMUs without running it")
    v.add_argument("scenario", help="scenario YAML file or SSP 1.0 package (.ssp)")
    v.add_argument("--variant", help="check only this variant (default: the scenario as "
                   "written and every variant)")
    v.add_argument("--set", action="append", default=[], metavar="COMP.VAR=VALUE",
                   help="override a parameter or input value (repeatable)")
    v.set_defaults(func=_cmd_validate)

    x = sub.add_parser("export", help="write a scenario as an SSP 1.0 package (FMUs, "
                       "connections, parameter values, default experiment)")
    x.add_argument("scenario", help="scenario YAML file")
    x.add_argument("--ssp", required=True, metavar="FILE.ssp", help="package to write")
    x.add_argument("--variant", help="export this variant (default: the scenario as written)")
    x.add_argument("--force", action="store_true", help="overwrite an existing SSP package")
    x.add_argument("--set", action="append", default=[], metavar="COMP.VAR=VALUE",
                   help="override a parameter or input value (repeatable)")
    x.set_defaults(func=_cmd_export)

    w = sub.add_parser("sweep", help="run a grid or samples of parameter values on Dask "
                       "(local cores or a cluster); stored as they finish, resumable")
    w.add_argument("scenario", nargs="?", help="scenario YAML file")
    w.add_argument("--study", metavar="FILE", help="a campaign study file instead (scenario, "
                   "grid, distributions, groups, pass; see cosim/studies/spec.py)")
    w.add_argument("--grid", action="append", default=[], metavar="COMP.VAR=V1,V2,...",
                   help="values of one parameter (repeatable: the grid is their product)")
    w.add_argument("--vary", action="append", default=[], metavar="COMP.VAR=DIST(...)",
                   help="a sampled parameter: uniform(lo,hi), loguniform(lo,hi), "
                   "normal(mean,std), lognormal(mu,sigma), choice(a,b,...) (repeatable)")
    w.add_argument("--samples", type=int, help="number of --vary samples")
    w.add_argument("--sampler", choices=["random", "lhs"], default="random",
                   help="random (Monte-Carlo) or lhs (Latin hypercube); default random")
    w.add_argument("--seed", type=int, default=0, help="sampler seed (default 0)")
    w.add_argument("--variant", help="sweep this variant of the scenario")
    w.add_argument("--set", action="append", default=[], metavar="COMP.VAR=VALUE",
                   help="override a value in every point (repeatable)")
    w.add_argument("--stop", metavar="EXPR", help="stop condition over recorded signals, "
                   "e.g. 'plant.contact_normal_force > 50': such runs are reported as stopped")
    _add_cluster_arguments(w)
    w.add_argument("--out", help="study folder (default: results/<name>-sweep-<hash of the "
                   "command>, so that the same command resumes)")
    w.add_argument("--force", action="store_true",
                   help="an --out holding a study of another problem: move it aside "
                   "(superseded-<time>/) and start afresh")
    w.add_argument("--no-recordings", action="store_true",
                   help="keep only the store and sweep.csv, no recording per point")
    w.add_argument("--no-progress", action="store_true", help="no progress bar")
    w.set_defaults(func=_cmd_sweep)

    t = sub.add_parser("tune", help="tune gains with Optuna (TPE or CMA-ES) on Dask: loop "
                       "pre-check, objective over cases and seeds, validation, tune.md")
    t.add_argument("study", help="study file (YAML: scenario, parameters, cases, seeds, "
                   "objective, constraints; see cosim/studies/spec.py)")
    t.add_argument("--trials", type=int, help="total trials of the study (default: the file's)")
    t.add_argument("--sampler", choices=["tpe", "cmaes"], help="override the file's sampler")
    _add_cluster_arguments(t)
    t.add_argument("--out", help="study folder (default: results/<file>-tune-<hash>; the "
                   "same folder resumes)")
    t.add_argument("--force", action="store_true",
                   help="an --out holding a study of another problem: move it aside "
                   "(superseded-<time>/) and start afresh")
    t.add_argument("--no-validation", action="store_true",
                   help="skip the held-out validation runs")
    t.add_argument("--no-progress", action="store_true", help="no progress bar")
    t.set_defaults(func=_cmd_tune)

    a = sub.add_parser("analyze", help="linearised discrete loops of a scenario: stability, "
                       "gain/phase/delay margins, Bode and step plots")
    a.add_argument("scenario", help="scenario YAML file")
    a.add_argument("--variant", help="analyse this variant")
    a.add_argument("--set", action="append", default=[], metavar="COMP.VAR=VALUE",
                   help="override a value (repeatable)")
    a.add_argument("--st-amplitude", type=float, default=1e-3, metavar="RAD_S",
                   help="amplitude of S at which the super-twisting terms are linearised "
                   "(default 1e-3 rad/s)")
    a.add_argument("--pm-limit", type=float, default=30.0, metavar="DEG",
                   help="phase margin the pre-check asks of the force loop (default 30)")
    a.add_argument("--out", help="folder for bode.png, step.png and analysis.json")
    a.set_defaults(func=_cmd_analyze)

    c = sub.add_parser("calibrate", help="identify the F/T tool parameters gamma (eqs. 7-12) "
                       "by holding the arm at static poses in co-simulation")
    c.add_argument("--out", default="build/calibration/gamma.yaml",
                   help="parameter file to write (default: %(default)s)")
    c.add_argument("--flow", type=float, default=0.0, help="current speed, m/s (default 0)")
    c.add_argument("--hold", type=float, default=3.0, help="seconds at each pose")
    c.add_argument("--settle", type=float, default=2.0,
                   help="seconds to wait at each pose before averaging")
    c.add_argument("--set", action="append", default=[], metavar="COMP.VAR=VALUE",
                   help="override in the calibration co-simulation (components plant, flow, hold)")
    c.add_argument("--poses", help="YAML file: list of joint vectors (6 angles, rad); "
                   "default: controllers.calibration.DEFAULT_POSES")
    c.set_defaults(func=_cmd_calibrate)

    rp = sub.add_parser("report", help="run the paper's experiments and write a report with "
                        "tables, shape checks and figures")
    rp.add_argument("which", choices=["paper"], help="which report (only: paper)")
    rp.add_argument("--out", default="reports/paper", help="output folder (default: %(default)s)")
    rp.add_argument("--workers", type=int, default=2, help="processes (default: %(default)s)")
    rp.add_argument("--no-progress", action="store_true", help="no progress bar")
    rp.set_defaults(func=_cmd_report)

    i = sub.add_parser("info", help="an FMU's variables: causality, type, unit, start, direct "
                       "dependencies, and the items of its Enumerations")
    i.add_argument("fmu", help="path to a .fmu file or a project FMU name")
    i.set_defaults(func=_cmd_info)

    wt = sub.add_parser("status", help="a running or finished sweep or tuning, from another "
                        "terminal: runs and trials done of the planned, by status, rate, time "
                        "to go")
    wt.add_argument("folder", help="the study's folder (its --out)")
    wt.add_argument("--follow", action="store_true", help="a line every --every s until no "
                    "process works on the study")
    wt.add_argument("--every", type=float, default=2.0, help="seconds between lines (--follow)")
    wt.set_defaults(func=_cmd_status)

    vw = sub.add_parser("replay", help="the arm of a recorded run drawn by MuJoCo: the moments "
                        "that matter above the contact force (PNG), or the run as a GIF")
    vw.add_argument("run", help="a run's folder (with recording.npz), e.g. "
                    "results/<name>-<time>/<variant>")
    vw.add_argument("--out", help="file to write (.png or .gif; default: replay.png or "
                    "replay.gif in the run's folder)")
    vw.add_argument("--at", help="times of the still's frames, s, comma-separated (default: "
                    "start, just before the touch, peak force, end)")
    vw.add_argument("--gif", action="store_true", help="an animated GIF of the run")
    vw.add_argument("--mcap", metavar="FILE", help="instead: every recorded signal as an MCAP "
                    "file for Foxglove (one topic per component)")
    vw.add_argument("--fps", type=float, default=15.0, help="GIF frames per second")
    vw.add_argument("--speed", type=float, default=1.0, help="GIF: seconds of the run per second")
    vw.add_argument("--start", type=float, help="GIF: from this time, s")
    vw.add_argument("--stop", type=float, help="GIF: until this time, s")
    vw.set_defaults(func=_cmd_replay)

    # hil: the bench (cosim/apps/hil) and the hardware-in-the-loop tools of hardware/
    from .identify.command import add_parser as add_identify_parser

    add_identify_parser(sub)
    hil = sub.add_parser("hil", help="hardware in the loop: bench run, DCP slave emulator, "
                         "fault relay")
    hil_sub = hil.add_subparsers(dest="hil_command", required=True)
    hr = hil_sub.add_parser("run", help="run a scenario with a HIL FMU against the emulator or "
                            "a real DCP slave, with a timing report (hil.json, hil.png)")
    hr.add_argument("scenario", help="scenario YAML file with one HIL component (e.g. "
                    "scenarios/hil/point_inspection.yaml)")
    hr.add_argument("--variant", help="run only this variant")
    hr.add_argument("--set", action="append", default=[], metavar="COMP.VAR=VALUE",
                    help="override a parameter or input value (repeatable)")
    hr.add_argument("--out", help="output folder (default: results/<name>-<time>)")
    hr.add_argument("--faults", help="faults of the relay both ways, e.g. loss=0.1,spike=5ms@0.01"
                    " (python3 -m hardware.netem --help lists them)")
    hr.add_argument("--faults-up", help="faults master -> slave only (instead of --faults)")
    hr.add_argument("--faults-down", help="faults slave -> master only (instead of --faults)")
    hr.add_argument("--seed", type=int, default=0, help="the relay's random seed")
    hr.add_argument("--endpoint", metavar="HOST:PORT", help="a real DCP slave (no emulator)")
    hr.add_argument("--serve", metavar="FMU", help="the FMU the emulator serves (default: the "
                    "one the HIL FMU's slave is named after, plant for hil_plant)")
    hr.add_argument("--port", type=int, default=0, help="the emulator's UDP port (0: a free one)")
    hr.add_argument("--mode", choices=["SRT", "NRT"], help="DCP operating mode (default: the "
                    "scenario's dcp_mode, SRT)")
    hr.add_argument("--hold", action="append", default=[], metavar="NAME=VALUE",
                    help="emulator safe-hold input (default: brake=1 if the FMU has brake)")
    hr.add_argument("--rt-priority", type=int, default=None, metavar="N",
                    help="the emulator's SCHED_FIFO priority when permitted (0: normal)")
    hr.add_argument("--master-rt-priority", type=int, default=None, metavar="N",
                    help="SCHED_FIFO priority of this process during an SRT run, when permitted "
                    "(0: normal)")
    hr.add_argument("--spin-us", type=int, default=80, help="the emulator's busy wait before "
                    "each tick, us")
    hr.add_argument("--cpu", type=int, help="pin the emulator to this CPU")
    hr.add_argument("--no-mlock", action="store_true", help="the emulator does not lock its memory")
    hr.add_argument("--key-file", metavar="FILE", help="the authenticated mode (a MAC on every "
                    "PDU, hardware/README.md): the key file, given to the emulator and the HIL "
                    "FMU (dcp_key_file); a real slave needs the same key")
    hr.add_argument("--no-progress", action="store_true", help="no progress bar")
    hr.set_defaults(func=_cmd_hil_run)
    for name, module, text in (
            ("serve", "hardware.serve", "serve an FMI 2.0 CS FMU as a DCP 1.0 slave over UDP"),
            ("netem", "hardware.netem", "UDP fault relay between a DCP master and its slave")):
        # no option prefix here: every word, options included, goes to the module's parser
        h = hil_sub.add_parser(name, help=text, add_help=False, prefix_chars="\0")
        h.add_argument("args", nargs="*")
        h.set_defaults(func=lambda a, m=module: __import__(m, fromlist=["main"]).main(a.args))
    return p


def _not_a_reported_error(record: logging.LogRecord) -> bool:
    return not (record.levelno >= logging.ERROR and record.name.startswith("cosim.fmu"))


def main(argv: list[str] | None = None) -> int:
    args = make_parser().parse_args(argv)
    logging.basicConfig(level=logging.INFO if args.verbose else logging.WARNING,
                        format="%(levelname)s %(name)s: %(message)s")
    if not args.verbose:
        # an FMU's error message is part of the run's error, which the command reports as its
        # one line; warnings still show (-v shows everything)
        for handler in logging.getLogger().handlers:
            if getattr(handler, "stream", None) is sys.stderr:  # the terminal's, not a capture
                handler.addFilter(_not_a_reported_error)
    try:
        return args.func(args)
    except ScenarioError as e:
        for line in e.problems:
            print(f"error: {line}", file=sys.stderr)
        return 2
    except UsageError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    except InfrastructureError as e:
        print(f"error: {e}", file=sys.stderr)
        return 4
    except CosimError as e:
        print(f"error: {e}", file=sys.stderr)
        return 1
    except KeyboardInterrupt as e:  # SIGINT, or SIGTERM deferred as one (cosim/runner.py)
        print("interrupted", file=sys.stderr)
        return 128 + int(getattr(e, "signum", None) or signal.SIGINT)
    except BrokenPipeError:  # output piped into e.g. head, which has closed it
        sys.stderr.close()
        return 0
    except Exception as e:  # a bug of ours: still one line, unless debugging
        if os.environ.get("COSIM_DEBUG"):
            raise
        print(f"error: internal error: {type(e).__name__}: {e} (set COSIM_DEBUG=1 for the "
              "traceback)", file=sys.stderr)
        return 3


if __name__ == "__main__":
    sys.exit(main())
